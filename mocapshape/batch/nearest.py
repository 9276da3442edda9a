"""The k nearest neighbours of every motion of a library (or of one reference), exactly, without the full matrix.

The inputs are prepared as for :func:`~mocapshape.batch.matrix.distance_matrix` (read, matched to one skeleton,
transformed once); then :func:`~mocapshape.batch.search.search` computes only the pairs whose proven lower bound
(:mod:`mocapshape.operations.bounds`) does not rule them out. The neighbours and their distances are those of the
full matrix (the same pairs, computed the same way; ties to the lower index), and leave-one-out 1-NN accuracy comes
from the nearest labelled neighbour of each labelled motion (a second search among the labelled motions, reusing the
pairs already computed, where some motions have no label).

Public names: Neighbours, nearest, neighbours_from, assemble.
"""

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Unpack

import numpy as np

from ..errors import ArgumentError, MotionDataError
from ..io.output import REPORT_VERSION, json_text
from ..model.configuration import Configuration
from ..model.metric import Metric
from ..operations.bounds import bound_vectors
from ..operations.windows import BATCH_MATCHES
from .backends import Workload
from .classification import classification_summary
from .preparation import Input, Reading, prepare_library
from .search import Domain, SearchResult, search

BOUND_NAME = "signed energies (docs/METHOD.md section 14)"


@dataclass(frozen=True, eq=False)
class Neighbours:
    """The k nearest neighbours of each query motion, found exactly with the pairs the bounds could not rule out.

    Attributes
    ----------
    names : list of str, (files,)
        The motions (file names or member names), in input order; the reference, if any, is not among them.
    labels : list of str or None, (files,)
    frames : list of int, (files,)
    k : int
        Neighbours asked for per query (each list has ``min(k, candidates)``).
    queries : list of str, (queries,)
        Whose neighbours: every motion, or the reference.
    indices : list of list of int, (queries, <= k)
        Each query's neighbours, indices into ``names``, nearest first (ties: the lower index).
    distances : list of list of float, (queries, <= k)
        Their elastic distances, as the full matrix has them.
    angles : list of list of float, (queries, <= k)
        With a free heading, the turn (radians, about the up axis) of each neighbour onto its query.
    configuration : Configuration
    computed, total : int
        Pairs computed (DPs run) and pairs in the search's domain (all pairs, or one per candidate).
    bound_ratio : float
        Over the pairs computed, the mean of (lower bound / distance): how tight the bound was.
    classification : dict or None
        Leave-one-out 1-NN summary (as :meth:`DistanceMatrix.classification`'s "elastic") where there are labels.
    reference : str or None
    skipped : tuple of dict
    fallbacks : tuple of (int, int)
        Computed pairs (indices of ``names``; -1 for the reference) that kept the identity warp.
    """

    names: list[str]
    labels: list[str | None]
    frames: list[int]
    k: int
    queries: list[str]
    indices: list[list[int]]
    distances: list[list[float]]
    angles: list[list[float]]
    configuration: Configuration
    computed: int
    total: int
    bound_ratio: float = math.nan
    classification: dict[str, Any] | None = None
    reference: str | None = None
    skipped: tuple[dict[str, str], ...] = ()
    fallbacks: tuple[tuple[int, int], ...] = ()

    @property
    def fraction(self) -> float:
        """The share of the domain's pairs that were computed."""
        return self.computed / self.total if self.total else 0.0

    def to_dict(self) -> dict[str, Any]:
        """The JSON report: files, settings, each query's neighbours, the pairs computed, and 1-NN with labels."""
        free = self.configuration.metric.heading == "free"
        nearest = []
        for query, indices, distances, angles in zip(self.queries, self.indices, self.distances, self.angles):
            rows = []
            for j, d, turn in zip(indices, distances, angles):
                row: dict[str, Any] = {"file": self.names[j], "distance": d}
                if self.labels[j] is not None:
                    row["label"] = self.labels[j]
                if free:
                    row["heading_angle_degrees"] = math.degrees(turn)
                rows.append(row)
            nearest.append({"file": query, "neighbours": rows})
        report: dict[str, Any] = {
            "version": REPORT_VERSION,
            "files": self.names,
            "frames": self.frames,
            "settings": self.configuration.to_dict(),
            "skipped": list(self.skipped),
            "k": self.k,
            "nearest": nearest,
            "pairs": {
                "computed": self.computed,
                "total": self.total,
                "fraction": self.fraction,
                "bound": BOUND_NAME,
                "mean_bound_over_distance": None if math.isnan(self.bound_ratio) else self.bound_ratio,
            },
            "fallbacks": [{"i": i, "j": j, "warp": "identity (no grid path was cheaper)"} for i, j in self.fallbacks],
        }
        if self.reference is not None:
            report["reference"] = self.reference
        if self.classification is not None:
            report["labels"] = self.labels
            report["classification"] = {"elastic": self.classification}
        return report

    def to_json(self) -> str:
        """:meth:`to_dict` as indented JSON text with a final newline."""
        return json_text(self.to_dict())

    def __repr__(self) -> str:
        accuracy = "" if self.classification is None else f", 1-NN {100 * self.classification['accuracy']:.1f}%"
        return (
            f"Neighbours({len(self.queries)} queries, k={self.k}, among {len(self.names)} motions, "
            f"{self.computed} of {self.total} pairs computed ({100 * self.fraction:.1f}%){accuracy})"
        )


def nearest(
    motions: Sequence[Input],
    k: int = 1,
    metric: Metric | None = None,
    *,
    labels: Sequence[str | None] | None = None,
    reference: Input | None = None,
    jobs: int = 1,
    on_progress: Callable[[int, int], None] | None = None,
    match: str = "whole",
    **reading: Unpack[Reading],
) -> Neighbours:
    """The exact ``k`` nearest neighbours of each motion (or of ``reference`` among the motions), computing only
    the pairs that the lower bounds cannot rule out.

    The arguments are those of :func:`~mocapshape.batch.matrix.distance_matrix` (the inputs are read, matched and
    prepared the same way), with ``k`` neighbours per query. The neighbours, their distances and the leave-one-out
    1-NN accuracy are those the full matrix gives (tested against it); ``computed`` says how many pairs it took.
    Pairs matched by window (``match``) have no bound and are always computed.

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")
    >>> clips = [walk[1:120], walk[120:240], walk[240:360], walk[600:720]]
    >>> found = mocapshape.nearest(clips, k=1)
    >>> len(found.indices), found.computed <= found.total == 6
    (4, True)
    """
    metric = metric or Metric()
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ArgumentError(f"k must be a whole number of at least 1, got {k!r}")
    if match not in BATCH_MATCHES:
        raise ArgumentError(f"match must be one of {', '.join(BATCH_MATCHES)}, got {match!r}")
    prepared, kept, skipped, configuration, _ = prepare_library(
        motions, metric, labels=labels, reference=reference, jobs=jobs, **reading
    )
    if len(kept) < 2:
        raise MotionDataError("nearest neighbours need at least two usable motions")
    work = Workload(
        [p.q for p in prepared],
        [p.anchors for p in prepared],
        configuration.diagonal,
        configuration.heading,
        metric,
        match=match if metric.align else "whole",
        spans=[p.span for p in prepared],
        frame_times=[p.frame_time for p in prepared],
    )
    names = [source.name for source in kept]
    offset = 1 if reference is not None else 0
    return neighbours_from(
        work,
        configuration,
        names[offset:],
        [source.label for source in kept][offset:],
        [p.frames for p in prepared][offset:],
        k,
        reference=names[0] if reference is not None else None,
        jobs=jobs,
        skipped=tuple(skipped),
        on_progress=on_progress,
    )


def neighbours_from(
    work: Workload,
    configuration: Configuration,
    names: list[str],
    labels: list[str | None],
    frames: list[int],
    k: int,
    *,
    reference: str | None = None,
    jobs: int = 1,
    skipped: tuple[dict[str, str], ...] = (),
    on_progress: Callable[[int, int], None] | None = None,
    vectors: tuple[np.ndarray, np.ndarray] | None = None,
) -> Neighbours:
    """The :class:`Neighbours` of prepared motions: ``work`` holds the reference first (index 0) when there is one,
    then the motions ``names``; ``vectors`` are their bound summaries, if already known (an index holds them)."""
    free = configuration.metric.heading == "free"
    summary = vectors or bound_vectors(work.qs, configuration.diagonal, configuration.heading, free)
    offset = 1 if reference is not None else 0
    motions = tuple(range(offset, len(work.qs)))
    domain = Domain((0,), motions) if reference is not None else Domain(motions)
    found = search(work, *summary, domain, k, jobs=jobs, on_progress=on_progress)
    classification = None
    labelled = [m for m in motions if labels[m - offset] is not None]
    if reference is None and labelled:
        nearest_labelled = found
        if len(labelled) < len(motions):  # neighbours without a label do not classify
            nearest_labelled = search(work, *summary, Domain(tuple(labelled)), 1, jobs=jobs, known=found.computed)
            found.computed.update(nearest_labelled.computed)
        truth = [str(labels[m - offset]) for m in labelled if nearest_labelled.best[m]]
        guess = [str(labels[nearest_labelled.best[m][0][1] - offset]) for m in labelled if nearest_labelled.best[m]]
        classification = classification_summary(truth, guess) if truth else None
    queries = [reference] if reference is not None else names
    return assemble(
        found, configuration, names, labels, frames, k, queries, skipped, classification, domain, offset, reference
    )


def assemble(
    found: SearchResult,
    configuration: Configuration,
    names: list[str],
    labels: list[str | None],
    frames: list[int],
    k: int,
    query_names: list[str],
    skipped: tuple[dict[str, str], ...],
    classification: dict[str, Any] | None,
    domain: Domain,
    offset: int,
    reference: str | None = None,
) -> Neighbours:
    """The :class:`Neighbours` of a search: the motions ``names`` are the search's indices from ``offset``, the
    queries those of ``domain`` (named ``query_names``)."""
    indices, distances, angles = [], [], []
    for query in domain.queries:
        kept = found.best[query]
        indices.append([j - offset for _, j in kept])
        distances.append([d for d, _ in kept])
        # the angle of pair (i, j), i < j, turns j onto i; a neighbour of a later query turns the other way
        angles.append([found.computed[(min(query, j), max(query, j))][1] * (1 if j > query else -1) for _, j in kept])
    ratios = [bound / d for d, _, _, bound in found.computed.values() if d > 0]
    fallbacks = tuple(sorted((i - offset, j - offset) for (i, j), row in found.computed.items() if row[2]))
    return Neighbours(
        names,
        labels,
        frames,
        k,
        query_names,
        indices,
        distances,
        angles,
        configuration,
        len(found.computed),
        found.total,
        float(np.mean(ratios)) if ratios else math.nan,
        classification,
        reference,
        skipped,
        fallbacks,
    )
