"""Distance matrices over many motions: each input prepared once, pairs on a backend, resumable, with 1-NN.

A run: collect inputs (:mod:`.inputs`) -> prepare each motion once (read, SRV; optionally from the on-disk cache,
:mod:`.cache`) -> compute the pairs in chunks on a backend (:mod:`.backends`) -> stream each finished pair to a JSON
Lines log (:mod:`.pairlog`) -> a :class:`DistanceMatrix` (arrays, names, labels; JSON and CSV reports).

Only distances are kept per pair, never warps: a run of N motions holds its N SRVs and three N x N float64 matrices.
The result depends only on the inputs and the metric, not on the backend or worker count.

Reading, matching and transforming the inputs is in :mod:`.preparation`.

Public names: DistanceMatrix, distance_matrix.
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Unpack

import numpy as np

from ..errors import ArgumentError, MotionDataError
from ..io.output import REPORT_VERSION, json_text
from ..memory import BATCH_BYTES, check_memory
from ..model.configuration import Configuration
from ..model.correspondence import Matching
from ..model.metric import Metric
from ..operations.comparison import PairResult, pair_result
from ..operations.windows import BATCH_MATCHES, MINIMUM_WINDOW, WINDOW_RATIO, Window, compare_matched
from ..version import __version__
from .backends import Row, Workload, run_pairs
from .classification import nearest_lists, nearest_neighbour_summary
from .pairlog import PairLog, run_key
from .preparation import Input, Reading, prepare_library


@dataclass(frozen=True, eq=False)
class DistanceMatrix:
    """Distances between every pair of motions, or from one reference motion to each of the others.

    Attributes
    ----------
    names : list of str, (files,)
        The motions' sources (file paths), in input order; the reference is not among them.
    labels : list of str or None, (files,)
    frames : list of int, (files,)
    distance : ndarray, shape (files, files), or (files,) from the reference
        The elastic distance d_S: each pair (i, j), i < j, is computed once with motion j warped onto motion i (the
        DP is symmetric) and the matrix is symmetric. ``np.asarray(matrix)`` gives it, so a DistanceMatrix can be
        passed where scikit-learn expects a precomputed metric.
    unaligned : ndarray, same shape
        The parametrized distance d_P.
    configuration : Configuration
        The metric and the skeleton layout (the first input's).
    reference : str or None
    skipped : tuple of dict
        Inputs left out by ``skip_bad``: ``{"file", "error"}``.
    pair : PairResult or None
        For exactly two motions: the pair with its per-joint shares.
    angle : ndarray or None, same shape as ``distance``
        With a free heading, the rotation (radians, about the up axis) that turns motion j onto motion i.
    fallbacks : tuple of (int, int)
        Pairs (i, j) for which the identity warp was cheaper than every grid path (reported, never silent).
    body_heights : tuple of float, (files,)
        Each motion's body height (file units): its translations are measured in it.
    matchings : tuple of Matching, (files,)
        How each motion's joints were matched to the first input's (renamed, reordered, left out).
    match : str
        "auto" (window matching where one motion lasts more than ``WINDOW_RATIO`` times the other), "whole" or
        "window" (:mod:`~mocapshape.operations.windows`).
    windows : dict of (int, int) to Window
        The window-matched pairs (i, j) (indices of ``names``; i is -1 for the reference) and the window of the
        longer motion found.
    first_frame : int
        The first file frame used (``frame_range``), added to the windows' frames in reports.

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")
    >>> clips = [walk[1:200], walk[200:400], walk[400:600]]
    >>> matrix = mocapshape.distance_matrix(clips, labels=["a", "a", "b"])
    >>> matrix.distance.shape, bool(np.all(matrix.distance == matrix.distance.T))
    ((3, 3), True)
    """

    names: list[str]
    labels: list[str | None]
    frames: list[int]
    distance: np.ndarray
    unaligned: np.ndarray
    configuration: Configuration
    reference: str | None = None
    skipped: tuple[dict[str, str], ...] = ()
    pair: PairResult | None = None
    angle: np.ndarray | None = None
    fallbacks: tuple[tuple[int, int], ...] = ()
    body_heights: tuple[float, ...] = ()
    matchings: tuple[Matching, ...] = ()
    match: str = "whole"
    windows: dict[tuple[int, int], Window] = field(default_factory=dict)
    first_frame: int = 0

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> np.ndarray:
        return np.asarray(self.distance, dtype=dtype)

    def classification(self) -> dict[str, dict[str, Any]] | None:
        """Leave-one-out 1-NN summaries for the elastic and the unaligned distances (None without labels)."""
        if self.reference is not None or not any(label is not None for label in self.labels):
            return None
        return {
            name: nearest_neighbour_summary(matrix, self.labels)
            for name, matrix in (("elastic", self.distance), ("unaligned", self.unaligned))
        }

    def to_dict(self, nearest: int = 0) -> dict[str, Any]:
        """The JSON report: files, frames, settings, the matrices, labels and 1-NN, and ``nearest`` neighbours."""
        report: dict[str, Any] = {
            "version": REPORT_VERSION,
            "files": self.names,
            "frames": self.frames,
            "settings": self.configuration.to_dict(),
            "skipped": list(self.skipped),
            "translations": {
                "unit": "body heights of each motion (its own head-to-toe chain length, file units)",
                "body_heights": dict(zip(self.names, self.body_heights)),
            },
        }
        matched = {name: m.report() for name, m in zip(self.names, self.matchings) if m != Matching()}
        if matched:
            report["joints"] = matched
        if self.reference is not None:
            report["reference"] = self.reference
        report.update(distance=self.distance.tolist(), unaligned=self.unaligned.tolist())
        if self.configuration.metric.heading == "free" and self.angle is not None:
            report["heading_angle_degrees"] = np.degrees(self.angle).tolist()
        report["fallbacks"] = [
            {"i": i, "j": j, "warp": "identity (no grid path was cheaper)"} for i, j in self.fallbacks
        ]
        report["match"] = {"mode": self.match, "window_ratio": WINDOW_RATIO}
        report["windows"] = [
            {"i": i, "j": j, **window.to_dict(self.first_frame)} for (i, j), window in sorted(self.windows.items())
        ]
        if self.reference is not None:
            return report
        classification = self.classification()
        if classification is not None:
            report["labels"] = self.labels
            report["classification"] = classification
        if self.pair is not None:
            report["pair"] = {
                "distance": self.pair.distance,
                "fallback": self.pair.fallback,
                "heading_angle_degrees": float(np.degrees(self.pair.angle)),
                "per_joint": self.pair.per_joint,
            }
        if nearest:
            report["nearest"] = nearest_lists(self.names, self.distance, nearest)
        return report

    def __repr__(self) -> str:
        what = (
            f"from {self.reference!r} to {len(self.names)} motions" if self.reference else f"{len(self.names)} motions"
        )
        return (
            f"DistanceMatrix({what}, geometry={self.configuration.geometry!r}, match={self.match!r}, "
            f"skipped={len(self.skipped)}, fallbacks={len(self.fallbacks)})"
        )

    def to_json(self, nearest: int = 0) -> str:
        """:meth:`to_dict` as indented JSON text with a final newline."""
        return json_text(self.to_dict(nearest))

    def to_csv(self, key: str = "distance") -> str:
        """The ``key`` matrix ("distance" or "unaligned") as CSV, file names as header and first column (for a
        reference run, one row: the reference)."""
        matrix = np.atleast_2d(getattr(self, key))
        rows = [self.reference] if self.reference is not None else self.names
        lines = [",".join(["file"] + [_csv_quote(n) for n in self.names])]
        lines += [",".join([_csv_quote(name)] + [repr(float(v)) for v in row]) for name, row in zip(rows, matrix)]
        return "\n".join(lines) + "\n"


def _csv_quote(text: str) -> str:
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text


def distance_matrix(
    motions: Sequence[Input],
    metric: Metric | None = None,
    *,
    labels: Sequence[str | None] | None = None,
    reference: Input | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    jsonl: str | None = None,
    resume: bool = False,
    on_progress: Callable[[int, int], None] | None = None,
    match: str = "whole",
    **reading: Unpack[Reading],
) -> DistanceMatrix:
    """Elastic distances between all pairs of ``motions`` (or from ``reference`` to each).

    Parameters
    ----------
    motions : sequence of Motion, path or Entry
        In-memory motions, BVH paths, or :class:`~mocapshape.batch.inputs.Entry` (path and label).
    metric : Metric, optional
    labels : sequence of str or None, optional
        One class label per motion, for leave-one-out 1-NN (Entry labels otherwise).
    reference : Motion, path or Entry, optional
        Compare this one against each motion instead of all pairs.
    frame_range : (start, stop), optional
        Use these frames of every input.
    jobs : int
        Local worker processes (or Dask workers with ``scheduler="local"``).
    scheduler : str, optional
        ``"local"`` for an embedded Dask cluster, or the address of a Dask scheduler.
    jsonl : str, optional
        Stream every finished pair to this JSON Lines file; ``resume`` continues the run it logs.
    cache_dir : str, optional
        Keep SRVs on disk, keyed by file content, frame range, metric and package version.
    skip_bad : bool
        Leave out unreadable inputs and inputs of another skeleton (listed in ``skipped``) instead of failing.
    strict : bool
        Refuse files whose ``Frames:`` count disagrees with the rows.
    warnings : list, optional
        Reading warnings are appended here.
    on_progress : callable, optional
        ``on_progress(done, total)`` as pairs finish.
    joint_map : dict, str or path, optional
        Renames every motion's joints into the first's names (:func:`mocapshape.distance`); joints correspond by
        name and parent in any file order.
    common_joints : bool
        Compare on the joints every motion has (the first's restricted to them); the report lists what each drops.
    match : "auto", "whole" or "window"
        "whole" (default): every pair whole against whole. "window": every pair by window (the shorter against
        its best window of the longer, at least half its duration; :mod:`~mocapshape.operations.windows`).
        "auto": by window where the longer motion lasts more than ``WINDOW_RATIO`` (1.5) times the shorter, the
        others whole. Window distances are smaller for shorter clips, so mixing them in one ranking lowers
        whole-clip 1-NN (README, Method notes): use windows to find cuts in takes. Without alignment every pair is
        whole.

    ``frame_range``, ``cache_dir``, ``skip_bad``, ``strict``, ``warnings``, ``joint_map`` and ``common_joints`` are
    the :class:`~mocapshape.batch.preparation.Reading` keywords, shared with ``nearest`` and ``build_index``.
    """
    metric = metric or Metric()
    if match not in BATCH_MATCHES:
        raise ArgumentError(f"match must be one of {', '.join(BATCH_MATCHES)}, got {match!r}")
    if not metric.align:
        match = "whole"
    frame_range, joint_map = reading.get("frame_range"), reading.get("joint_map")
    count = len(motions) + (reference is not None)
    check_memory(
        float(count) ** 2 * BATCH_BYTES, f"a batch of {count:,} motions (its matrices and report)", by_option=False
    )
    prepared, kept, skipped, configuration, _ = prepare_library(
        motions,
        metric,
        labels=labels,
        reference=reference,
        jobs=jobs if scheduler is None else 1,
        **reading,
    )
    names = [p.name for p in kept]
    n = len(names)
    if n < 2:
        raise MotionDataError("distance needs at least two usable motions")
    pairs = (
        [(0, k) for k in range(1, n)] if reference is not None else [(i, j) for i in range(n) for j in range(i + 1, n)]
    )
    header = {
        "type": "mocapshape pair log",
        "version": REPORT_VERSION,
        "package": __version__,
        "files": names,
        "metric": metric.to_json(),
        "frame_range": list(frame_range) if frame_range else None,
        "reference": reference is not None,
        "joints": {"map": None if joint_map is None else str(joint_map), "common": reading.get("common_joints", False)},
        "match": match,
    }
    header["key"] = run_key(header, [p.digest for p in prepared])
    log = PairLog(jsonl, header, resume) if jsonl else None
    results: dict[tuple[int, int], tuple] = dict(log.done) if log else {}
    todo = [pair for pair in pairs if pair not in results]
    total, finished = len(pairs), len(pairs) - len(todo)
    detail: dict[tuple[int, int], Any] = {}
    spans, frame_times = [p.span for p in prepared], [p.frame_time for p in prepared]
    windows: dict[tuple[int, int], Window] = {}
    for (i, j), (axis, start, stop, searched) in (log.windows if log else {}).items():
        span, frame_time = (spans[i], spans[j])[axis], (frame_times[i], frame_times[j])[axis]
        windows[(i, j)] = Window(
            axis, start, stop, span, frame_time, searched, MINIMUM_WINDOW * min(spans[i], spans[j])
        )

    def collect(rows: list[Row]) -> None:
        nonlocal finished
        for i, j, *values in rows:
            results[(i, j)] = tuple(values[:4])
            if len(values) > 4 and values[4] is not None:
                windows[(i, j)] = values[4]
            if len(values) > 5:
                detail[(i, j)] = values[5]
        if log:
            log.add(rows, names)
        finished += len(rows)
        if on_progress:
            on_progress(finished, total)

    if on_progress:
        on_progress(finished, total)
    two = n == 2 and reference is None
    try:
        work = Workload(
            [p.q for p in prepared],
            [p.anchors for p in prepared],
            configuration.diagonal,
            configuration.heading,
            metric,
            detail=two,
            match=match,
            spans=spans,
            frame_times=frame_times,
        )
        run_pairs(work, todo, jobs=jobs, scheduler=scheduler, on_result=collect)
    finally:
        if log:
            log.close()
    matrix = _assemble(
        names, kept, prepared, results, detail if two else None, configuration, reference is not None, skipped, match
    )
    if reference is not None:  # indices as in the distances from the reference: the other motions from 0
        windows = {(i - 1, j - 1): window for (i, j), window in windows.items()}
    first_frame = frame_range[0] if frame_range and frame_range[0] is not None and frame_range[0] > 0 else 0
    return replace(matrix, match=match, windows=windows, first_frame=first_frame)


def _assemble(names, kept, prepared, results, detail, configuration, has_reference, skipped, match) -> DistanceMatrix:
    n = len(names)
    distance, unaligned, angle = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    fallbacks = []
    for (i, j), (d, u, turn, fallback) in sorted(results.items()):
        distance[i, j] = distance[j, i] = d
        unaligned[i, j] = unaligned[j, i] = u
        angle[i, j], angle[j, i] = turn, -turn
        if fallback:
            fallbacks.append((i - 1, j - 1) if has_reference else (i, j))
    frames = [p.frames for p in prepared]
    labels = [source.label for source in kept]
    heights, matchings = tuple(p.body_height for p in prepared), tuple(p.matching for p in prepared)
    if has_reference:
        return DistanceMatrix(
            names[1:],
            labels[1:],
            frames[1:],
            distance[0, 1:],
            unaligned[0, 1:],
            configuration,
            names[0],
            tuple(skipped),
            angle=angle[0, 1:],
            fallbacks=tuple(fallbacks),
            body_heights=heights[1:],
            matchings=matchings[1:],
        )
    pair = None
    if detail is not None:
        if (0, 1) not in detail:  # resumed from a log, which keeps distances only
            detail[(0, 1)] = compare_matched(
                prepared[0].q,
                prepared[1].q,
                configuration.diagonal,
                configuration.metric,
                match=match,
                spans=(prepared[0].span, prepared[1].span),
                frame_times=(prepared[0].frame_time, prepared[1].frame_time),
                heading=configuration.heading,
                anchors=(prepared[0].anchors, prepared[1].anchors),
            )[0].forward
        pair = pair_result(
            detail[(0, 1)], distance[0, 1], unaligned[0, 1], configuration, angle[0, 1], prepared[1].matching
        )
    return DistanceMatrix(
        names,
        labels,
        frames,
        distance,
        unaligned,
        configuration,
        None,
        tuple(skipped),
        pair,
        angle,
        tuple(fallbacks),
        heights,
        matchings,
    )
