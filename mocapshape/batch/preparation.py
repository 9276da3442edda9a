"""The inputs of a batch, prepared once: read, matched to one skeleton and turned into SRVs.

Each input (a Motion, a BVH path or an :class:`~.inputs.Entry`) is read once; the batch uses the skeleton most
readable inputs share (or the reference's), and every other input's joints are matched to it by name and parent
(after a joint map, optionally on the joints all share). Each motion is then transformed once, in worker processes
when there are several, or its SRV is taken from the on-disk cache (:mod:`.cache`). What cannot be read or matched
is collected first and raised together, or skipped. Body heights are in file units, spans and frame times in
seconds.

Public names: prepare_library, prepare_all, Reading, Input.
"""

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypedDict, Unpack

import numpy as np

from ..errors import MocapshapeError, MotionDataError
from ..io.bvh import read_many
from ..model.configuration import Configuration
from ..model.correspondence import Matching, restricted
from ..model.joint_maps import resolve_joint_map
from ..model.metric import Metric
from ..model.motion import Motion
from ..operations.comparison import JointMap, corresponding
from ..operations.prepared import configuration_for, prepare
from ..operations.windows import analysis_span
from ..version import __version__
from .backends import single_threaded, worker_pool
from .cache import SrvCache
from .inputs import BatchInputError, Entry

Input = Motion | str | Path | Entry


class Reading(TypedDict, total=False):
    """How a batch reads and matches its inputs: the keyword arguments that
    :func:`~mocapshape.batch.matrix.distance_matrix`, :func:`~mocapshape.batch.nearest.nearest` and
    :func:`~mocapshape.batch.index.build_index` share (each documented in ``distance_matrix``)."""

    frame_range: tuple[int | None, int | None] | None
    cache_dir: str | None
    skip_bad: bool
    strict: bool
    warnings: list | None
    joint_map: JointMap
    common_joints: bool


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
    digest: str = ""  # of the input's contents as read (content_digest)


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


def _prepared(
    q: np.ndarray, anchors: np.ndarray, motion: Motion, metric: Metric, matching: Matching, digest: str
) -> _Prepared:
    span = analysis_span(q, metric.analysis_rate, motion.duration)
    return _Prepared(q, anchors, motion.frame_count, motion.body_height(), matching, span, motion.frame_time, digest)


def prepare_library(
    motions: Sequence[Input],
    metric: Metric,
    *,
    labels: Sequence[str | None] | None = None,
    reference: Input | None = None,
    jobs: int = 1,
    **reading: Unpack[Reading],
) -> tuple[list[_Prepared], list[_Source], list[dict[str, str]], Configuration, Motion]:
    """:func:`prepare_all` of ``motions`` (with their ``labels``), ``reference`` first when there is one; a
    reference that cannot be read or matched is an error even with ``skip_bad``."""
    first = [reference] if reference is not None else []
    sources = _sources(first + list(motions), None if labels is None else [None] * len(first) + list(labels))
    result = prepare_all(sources, metric, jobs=jobs, keep_first=reference is not None, **reading)
    if reference is not None and (not result[1] or result[1][0] is not sources[0]):
        raise MotionDataError(f"{sources[0].name}: the reference cannot be used")
    return result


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
) -> tuple[list[_Prepared], list[_Source], list[dict[str, str]], Configuration, Motion]:
    """Read and transform every input once: (prepared, the sources kept, skipped, the configuration, the motion it
    was built from).

    The configuration comes from the skeleton most readable inputs share (ties: the earliest; with
    ``keep_first``, the first input's, e.g. a reference); an input whose skeleton differs, or that cannot be read,
    is a problem: all problems are collected first, then raised together (before any pair work) or, with
    ``skip_bad``, reported as skipped. Inputs are read here and transformed in ``jobs`` processes.
    """
    motions, problems, codes = [], [], []
    from_files = [source.name for source in sources if source.motion is None]
    read = iter(read_many(from_files, strict=strict, warnings=warnings if warnings is not None else []))
    file_digests: dict[int, bytes | None] = {}  # sha256 of each file read (the cache key)
    content_digests: list[str] = []  # of each motion kept, in order (the pair log's key)
    for source in sources:
        outcome, digest = (source.motion, None) if source.motion is not None else next(read)
        try:
            if isinstance(outcome, MocapshapeError):
                raise outcome
            assert outcome is not None
            motion = outcome.frames(*frame_range) if frame_range else outcome
        except MocapshapeError as error:
            problems.append((source.name, str(error)))
            codes.append(error.exit_code)
            continue
        file_digests[id(source)] = digest
        motions.append((source, motion))
        content_digests.append(content_digest(motion))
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
        digest = file_digests.get(id(source))
        cached = cache.load(digest, warnings) if cache is not None and digest is not None else None
        if cached is not None:
            prepared[k] = _prepared(cached[0], cached[1], motion, metric, matchings[k], content_digests[k])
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
        prepared[k] = _prepared(q, anchors, motion, metric, matchings[k], content_digests[k])
        digest = file_digests.get(id(source))
        if cache is not None and digest is not None:
            cache.store(digest, q, anchors)
    if problems and not skip_bad:
        raise BatchInputError(problems, codes)
    order = [k for k in usable if k in prepared]
    skipped = [{"file": path, "error": message} for path, message in problems]
    return [prepared[k] for k in order], [motions[k][0] for k in order], skipped, configuration, reference


def content_digest(motion: Motion) -> str:
    """A SHA-256 of a motion's contents as read: joint names, parents, offsets, channels, End Sites, frame time and
    every channel value (so a file edited in place, or another file under the same name, gets another digest)."""
    skeleton = motion.skeleton
    digest = hashlib.sha256()
    layout = [skeleton.joint_names, skeleton.channels, [(e.parent, list(e.offset)) for e in skeleton.end_sites]]
    digest.update(json.dumps([layout, repr(float(motion.frame_time)), list(motion.channel_values.shape)]).encode())
    for array in (skeleton.parents.astype("<i8"), skeleton.offsets.astype("<f8"), motion.channel_values.astype("<f8")):
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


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
