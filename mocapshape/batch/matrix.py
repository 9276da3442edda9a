"""Distance matrices over many motions: each input prepared once, pairs on a backend, resumable, with 1-NN.

A run: collect inputs (:mod:`.inputs`) -> prepare each motion once (read, SRV; optionally from the on-disk cache,
:mod:`.cache`) -> compute the pairs in chunks on a backend (:mod:`.backends`) -> stream each finished pair to a JSON
Lines log (:mod:`.pairlog`) -> a :class:`DistanceMatrix` (arrays, names, labels; JSON and CSV reports).

Only distances are kept per pair, never warps: a run of N motions holds its N SRVs and three N x N float64 matrices.
The result depends only on the inputs and the metric, not on the backend or worker count.

Public names: DistanceMatrix, distance_matrix, prepare_all.
"""

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ArgumentError, InputNotFoundError, MocapshapeError, MotionDataError
from ..io.bvh import read_bvh
from ..io.output import REPORT_VERSION, json_text
from ..model.configuration import Configuration
from ..model.correspondence import Matching, restricted
from ..model.joint_maps import resolve_joint_map
from ..model.metric import Metric
from ..model.motion import Motion
from ..operations.comparison import JointMap, PairResult, corresponding, pair_result
from ..operations.prepared import configuration_for, prepare
from ..operations.windows import BATCH_MATCHES, MINIMUM_WINDOW, WINDOW_RATIO, Window, analysis_span, compare_matched
from ..version import __version__
from .backends import Row, Workload, run_pairs, single_threaded, worker_pool
from .cache import SrvCache
from .classification import nearest_lists, nearest_neighbour_summary
from .inputs import BatchInputError, Entry
from .pairlog import PairLog

Input = Motion | str | Path | Entry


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


@dataclass(frozen=True, eq=False)
class _Prepared:
    """What the pairs need of an input: its SRV (pieces, dimension), heading anchors (k, 3), frame count."""

    q: np.ndarray
    anchors: np.ndarray
    frames: int
    body_height: float = 1.0
    matching: Matching = field(default_factory=Matching)
    span: float = 0.0  # seconds the analysis curve covers
    frame_time: float = 1.0


@dataclass(frozen=True)
class _Source:
    name: str
    label: str | None
    motion: Motion | None  # in memory; else read from ``name``


def _sources(items: Sequence[Input], labels: Sequence[str | None] | None) -> list[_Source]:
    if labels is not None and len(labels) != len(items):
        raise MotionDataError(f"{len(labels)} labels for {len(items)} motions")
    sources = []
    for k, item in enumerate(items):
        label = labels[k] if labels is not None else None
        if isinstance(item, Entry):
            sources.append(_Source(item.path, item.label if label is None else label, None))
        elif isinstance(item, Motion):
            sources.append(_Source(item.source or f"motion {k}", label, item))
        else:
            sources.append(_Source(str(item), label, None))
    return sources


def prepare_all(
    sources: list[_Source],
    metric: Metric,
    *,
    frame_range: tuple | None = None,
    cache_dir: str | None = None,
    skip_bad: bool = False,
    strict: bool = False,
    warnings: list | None = None,
    jobs: int = 1,
    joint_map: JointMap = None,
    common_joints: bool = False,
    keep_first: bool = False,
) -> tuple[list[_Prepared], list[_Source], list[dict[str, str]], Configuration]:
    """Read and transform every input once: (prepared, the sources kept, skipped, the configuration).

    The configuration comes from the skeleton most readable inputs share (ties: the earliest; with
    ``keep_first``, the first input's, e.g. a reference); an input whose skeleton differs, or that cannot be read,
    is a problem: all problems are collected first, then raised together (before any pair work) or, with
    ``skip_bad``, reported as skipped. Inputs are read here and transformed in ``jobs`` processes.
    """
    motions, problems, codes = [], [], []
    for source in sources:
        try:
            motion = source.motion or read_bvh(
                source.name, strict=strict, warnings=warnings if warnings is not None else []
            )
            motions.append((source, motion.frames(*frame_range) if frame_range else motion))
        except MocapshapeError as error:
            problems.append((source.name, str(error)))
            codes.append(error.exit_code)
    if not motions:
        raise BatchInputError(problems or [("", "no inputs")], codes)
    whole, which = _reference_skeleton([motion for _, motion in motions], joint_map, common_joints, keep_first)
    first = next(k for k, (_, motion) in enumerate(motions) if motion is whole)
    reference = whole
    if common_joints:
        reference = _on_shared_joints(whole, [m for k, (_, m) in enumerate(motions) if k != first], joint_map)
        motions[first] = (motions[first][0], reference)
    configuration = configuration_for(reference, metric)
    layout = json.dumps([reference.skeleton.joint_names, str(joint_map), common_joints])
    cache = (
        SrvCache(cache_dir, metric.to_json() + layout, __version__, frame_range, configuration.diagonal)
        if cache_dir is not None
        else None
    )
    usable, prepared, matchings = [], {}, {}
    for k, (source, motion) in enumerate(motions):
        if k == first:  # the reference: what --common-joints left out of it (as the "second" of no pair)
            dropped = tuple(n for n in whole.skeleton.joint_names if n not in reference.skeleton.joint_names)
            matchings[k] = Matching(dropped_second=dropped)
        try:
            if k != first:
                _, motion, matchings[k] = corresponding(reference, motion, joint_map, common_joints)
        except MocapshapeError as error:
            problems.append(
                (
                    source.name,
                    f"{source.name}: its joints do not match those of {reference.source} ({which}): "
                    + str(error).split("do not share a skeleton: ", 1)[-1],
                )
            )
            codes.append(error.exit_code)
            continue
        motions[k] = (source, motion)
        cached = cache.load(_content(source.name), warnings) if cache is not None and source.motion is None else None
        if cached is not None:
            span = analysis_span(cached[0], metric.analysis_rate, motion.duration)
            prepared[k] = _Prepared(
                cached[0], cached[1], motion.frame_count, motion.body_height(), matchings[k], span, motion.frame_time
            )
        usable.append(k)
    todo = [k for k in usable if k not in prepared]
    transformed = _transform_all(configuration, [motions[k][1] for k in todo], jobs)
    for k, outcome in zip(todo, transformed):
        source, motion = motions[k]
        if isinstance(outcome, MocapshapeError):
            problems.append((source.name, str(outcome)))
            codes.append(outcome.exit_code)
            continue
        q, anchors = outcome
        span = analysis_span(q, metric.analysis_rate, motion.duration)
        prepared[k] = _Prepared(
            q, anchors, motion.frame_count, motion.body_height(), matchings[k], span, motion.frame_time
        )
        if cache is not None and source.motion is None:
            cache.store(_content(source.name), q, anchors)
    if problems and not skip_bad:
        raise BatchInputError(problems, codes)
    order = [k for k in usable if k in prepared]
    skipped = [{"file": path, "error": message} for path, message in problems]
    return [prepared[k] for k in order], [motions[k][0] for k in order], skipped, configuration


def _on_shared_joints(reference: Motion, others: list[Motion], joint_map: JointMap) -> Motion:
    """The reference restricted to the joints that every other motion also has (after the joint map)."""
    shared = set(reference.skeleton.joint_names)
    for motion in others:
        try:
            mapping, _ = resolve_joint_map(joint_map, reference.skeleton, motion.skeleton, common_joints=True)
        except MocapshapeError:
            continue  # reported with the motion
        shared &= {mapping.get(n, n) for n in motion.skeleton.joint_names}
    return restricted(reference, [n for n in reference.skeleton.joint_names if n in shared])


def _reference_skeleton(
    motions: list[Motion], joint_map: JointMap, common_joints: bool, keep_first: bool
) -> tuple[Motion, str]:
    """The motion whose skeleton the batch uses, and how it was chosen (for messages): the first with
    ``keep_first``, else one of the largest group of motions whose joints correspond (after ``joint_map``), the
    earliest on a tie."""
    if keep_first:
        return motions[0], "the reference"
    groups: list[list[int]] = []
    for k, motion in enumerate(motions):
        for group in groups:
            if _correspond(motions[group[0]], motion, joint_map, common_joints):
                group.append(k)
                break
        else:
            groups.append([k])
    largest = max(groups, key=len)  # max keeps the first of equal lengths: the earliest group
    if largest[0] == 0:
        return motions[0], "the first input"
    return motions[largest[0]], f"the skeleton of {len(largest)} of the {len(motions)} inputs read"


def _correspond(first: Motion, second: Motion, joint_map: JointMap, common_joints: bool) -> bool:
    """Whether ``second``'s joints correspond to ``first``'s (the same skeleton is the quick case)."""
    if first.skeleton.first_difference(second.skeleton) is None:
        return True
    try:
        corresponding(first, second, joint_map, common_joints)
    except MocapshapeError:
        return False
    return True


def _content(path: str) -> bytes:
    """A file's bytes again, for its cache key."""
    try:
        return Path(path).read_bytes()
    except OSError as error:
        raise InputNotFoundError(f"{path}: cannot read ({error.strerror or error})") from None


def _transform(configuration: Configuration, motion: Motion) -> tuple[np.ndarray, np.ndarray] | MocapshapeError:
    """One motion's node SRV and heading anchors, or the error that stops it (returned, so a pool can carry it)."""
    try:
        prepared = prepare(motion, configuration=configuration)
    except MocapshapeError as error:
        return error
    return prepared.q, prepared.anchors


def _transform_all(configuration: Configuration, motions: list[Motion], jobs: int) -> list:
    """:func:`_transform` of every motion, in ``jobs`` worker processes when there are several."""
    if jobs <= 1 or len(motions) < 4:
        return [_transform(configuration, motion) for motion in motions]
    with worker_pool(jobs, single_threaded) as pool:
        chunk = max(1, len(motions) // (4 * jobs))
        return list(pool.map(_transform, [configuration] * len(motions), motions, chunksize=chunk))


def distance_matrix(
    motions: Sequence[Input],
    metric: Metric | None = None,
    *,
    labels: Sequence[str | None] | None = None,
    reference: Input | None = None,
    frame_range: tuple[int | None, int | None] | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    jsonl: str | None = None,
    resume: bool = False,
    cache_dir: str | None = None,
    skip_bad: bool = False,
    strict: bool = False,
    warnings: list | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    joint_map: JointMap = None,
    common_joints: bool = False,
    match: str = "whole",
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
    """
    metric = metric or Metric()
    if match not in BATCH_MATCHES:
        raise ArgumentError(f"match must be one of {', '.join(BATCH_MATCHES)}, got {match!r}")
    if not metric.align:
        match = "whole"
    everything = _sources(
        ([reference] if reference is not None else []) + list(motions),
        None if labels is None else ([None] if reference is not None else []) + list(labels),
    )
    prepared, kept, skipped, configuration = prepare_all(
        everything,
        metric,
        frame_range=frame_range,
        cache_dir=cache_dir,
        skip_bad=skip_bad,
        strict=strict,
        warnings=warnings,
        jobs=jobs if scheduler is None else 1,
        joint_map=joint_map,
        common_joints=common_joints,
        keep_first=reference is not None,
    )
    if reference is not None and (not kept or kept[0] is not everything[0]):
        raise MotionDataError(f"{everything[0].name}: the reference cannot be used")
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
        "joints": {"map": None if joint_map is None else str(joint_map), "common": common_joints},
        "match": match,
    }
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
