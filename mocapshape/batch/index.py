"""A persistent index of a motion library: the prepared SRVs, their bound summaries, the metric and the package
version in one file, and queries that find a clip's nearest neighbours in it without preparing the library again.

The format (``mocapshape index LIB... -o lib.msi``) is a NumPy ``.npz`` archive (a zip of ``.npy`` arrays, read
without pickle), :data:`FORMAT_VERSION` 1:

=================  =========================================================================================
``format``         the text ``"mocapshape index"``
``format_version``  1
``package``        the mocapshape version that built it (a query by another version is refused: SRVs change)
``metric``         :meth:`Metric.to_json` (a query under another metric is refused)
``layout``         JSON: the joint map (a preset, "auto", a file name or an object) and --common-joints
``frame_range``    JSON: the frames of every input used (null: all)
``reference``      the BVH text of the motion the configuration was built from (its skeleton, up axis and the
                   joints that carry the body), so a query clip is matched and prepared exactly as in a batch
``names``          (n,) the clips (file or ``archive::member`` names); ``labels`` (n,) and ``labelled`` (n,)
``frames``, ``spans``, ``frame_times``, ``body_heights``  (n,)
``q``, ``q_offsets``   the node SRVs, stacked (sum of nodes, d), and where each starts (n + 1,)
``anchors``, ``anchor_offsets``   the heading anchors, stacked (sum, 3), and their starts (n + 1,)
``bounds``, ``energies``   the bound summaries (n, m) and weighted energies (n,) (:mod:`~mocapshape.operations.bounds`)
``diagonal``       (d,) the inner product's weights, checked against the configuration rebuilt from ``reference``
=================  =========================================================================================

A query's distances are those a batch over the library and the query clip would give (the same SRVs, the same
configuration, each pair computed in the same order).

Public names: LibraryIndex, build_index, index_from, write_index, load_index, query_index, FORMAT, FORMAT_VERSION.
"""

import io
import json
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Unpack

import numpy as np

from ..errors import InputNotFoundError, MocapshapeError, MotionDataError
from ..io.bvh import format_bvh, read_many
from ..io.bvh_parse import parse_bvh
from ..io.output import atomic_write
from ..model.configuration import Configuration
from ..model.metric import Metric
from ..model.motion import Motion
from ..operations.bounds import bound_vectors
from ..operations.comparison import JointMap, corresponding
from ..operations.prepared import configuration_for, prepare
from ..operations.windows import analysis_span
from ..version import __version__
from .backends import Workload
from .inputs import BatchInputError
from .nearest import Neighbours, assemble
from .preparation import Input, Reading, prepare_library
from .search import Domain, search

FORMAT = "mocapshape index"
FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class LibraryIndex:
    """A library prepared once (:func:`build_index`, :func:`load_index`): what queries need, in memory.

    Attributes
    ----------
    names, labels, frames : list, (clips,)
    qs, anchors : list of ndarray, (clips,)
        Node SRVs (nodes, d) and heading anchors (k, 3).
    spans, frame_times : list of float, (clips,)
    vectors, energies : ndarray, shapes (clips, m) and (clips,)
        The bound summaries.
    configuration : Configuration
    reference : Motion
        The motion the configuration was built from.
    joint_map : dict, str or None
    common_joints : bool
    frame_range : (int or None, int or None) or None
    package : str
        The mocapshape version that built it.
    """

    names: list[str]
    labels: list[str | None]
    frames: list[int]
    qs: list[np.ndarray]
    anchors: list[np.ndarray]
    spans: list[float]
    frame_times: list[float]
    vectors: np.ndarray
    energies: np.ndarray
    configuration: Configuration
    reference: Motion
    joint_map: Any = None
    common_joints: bool = False
    frame_range: tuple[int | None, int | None] | None = None
    package: str = __version__

    @property
    def metric(self) -> Metric:
        """The metric the library was prepared under."""
        return self.configuration.metric

    def to_dict(self) -> dict[str, Any]:
        """What the index holds, JSON-ready (not the arrays): clips, labels, metric, version, sizes."""
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "package": self.package,
            "clips": len(self.names),
            "files": self.names,
            "labels": self.labels,
            "settings": self.configuration.to_dict(),
            "nodes": int(sum(len(q) for q in self.qs)),
            "dimension": int(self.configuration.diagonal.size),
        }

    def __repr__(self) -> str:
        return (
            f"LibraryIndex({len(self.names)} clips, geometry={self.configuration.geometry!r}, "
            f"heading={self.metric.heading!r}, package {self.package})"
        )


def build_index(
    motions: Sequence[Input],
    output: str | Path | None = None,
    metric: Metric | None = None,
    *,
    labels: Sequence[str | None] | None = None,
    jobs: int = 1,
    **reading: Unpack[Reading],
) -> LibraryIndex:
    """Prepare a library once and (with ``output``) write it as an index file (module docstring); the arguments are
    those of :func:`~mocapshape.batch.matrix.distance_matrix`. Returns the index in memory."""
    metric = metric or Metric()
    prepared, kept, _, configuration, reference = prepare_library(motions, metric, labels=labels, jobs=jobs, **reading)
    index = index_from(
        prepared,
        kept,
        configuration,
        reference,
        joint_map=reading.get("joint_map"),
        common_joints=reading.get("common_joints", False),
        frame_range=reading.get("frame_range"),
    )
    if output is not None:
        write_index(index, output)
    return index


def index_from(
    prepared: Sequence[Any],
    sources: Sequence[Any],
    configuration: Configuration,
    reference: Motion,
    *,
    joint_map: JointMap = None,
    common_joints: bool = False,
    frame_range: tuple[int | None, int | None] | None = None,
) -> LibraryIndex:
    """The index of motions already prepared by :func:`~mocapshape.batch.preparation.prepare_all` (its prepared
    motions, the sources kept, the configuration and the reference motion), with their bound summaries."""
    free = configuration.metric.heading == "free"
    vectors, energies = bound_vectors([p.q for p in prepared], configuration.diagonal, configuration.heading, free)
    return LibraryIndex(
        [s.name for s in sources],
        [s.label for s in sources],
        [p.frames for p in prepared],
        [p.q for p in prepared],
        [p.anchors for p in prepared],
        [p.span for p in prepared],
        [p.frame_time for p in prepared],
        vectors,
        energies,
        configuration,
        reference,
        dict(joint_map) if isinstance(joint_map, Mapping) else None if joint_map is None else str(joint_map),
        common_joints,
        frame_range,
    )


def write_index(index: LibraryIndex, path: str | Path) -> None:
    """Write ``index`` to ``path`` (atomically: a temporary file, then a rename), in the format of the module."""
    atomic_write(path, _encoded(index))


def _encoded(index: LibraryIndex) -> bytes:
    """The index file's bytes."""
    offsets = np.concatenate([[0], np.cumsum([len(q) for q in index.qs])]).astype(np.int64)
    anchor_offsets = np.concatenate([[0], np.cumsum([len(a) for a in index.anchors])]).astype(np.int64)
    buffer = io.BytesIO()
    np.savez(
        buffer,
        format=np.array(FORMAT),
        format_version=np.array(FORMAT_VERSION),
        package=np.array(index.package),
        metric=np.array(index.metric.to_json()),
        layout=np.array(json.dumps({"joint_map": index.joint_map, "common_joints": index.common_joints})),
        frame_range=np.array(json.dumps(list(index.frame_range) if index.frame_range else None)),
        reference=np.array(format_bvh(index.reference)),
        names=np.array(index.names, dtype=str),
        labels=np.array([label or "" for label in index.labels], dtype=str),
        labelled=np.array([label is not None for label in index.labels], dtype=bool),
        frames=np.array(index.frames, dtype=np.int64),
        spans=np.array(index.spans, dtype=float),
        frame_times=np.array(index.frame_times, dtype=float),
        q=np.concatenate(index.qs) if index.qs else np.zeros((0, index.configuration.diagonal.size)),
        q_offsets=offsets,
        anchors=np.concatenate(index.anchors) if index.anchors else np.zeros((0, 3)),
        anchor_offsets=anchor_offsets,
        bounds=index.vectors,
        energies=index.energies,
        diagonal=index.configuration.diagonal,
    )
    return buffer.getvalue()


def load_index(path: str | Path, metric: Metric | None = None) -> LibraryIndex:
    """Read an index file. A file that is not an index, of another format version, built by another mocapshape
    version, or (with ``metric``) under another metric is one MotionDataError (exit 65) saying which."""
    try:
        with np.load(path, allow_pickle=False) as stored:
            arrays = {key: stored[key] for key in stored.files}
    except FileNotFoundError:
        raise InputNotFoundError(f"{path}: no such index file") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise MotionDataError(f"{path}: not a mocapshape index ({type(error).__name__})") from None
    if str(arrays.get("format", "")) != FORMAT:
        raise MotionDataError(f"{path}: not a mocapshape index (no '{FORMAT}' header)")
    if int(arrays["format_version"]) != FORMAT_VERSION:
        raise MotionDataError(
            f"{path}: index format version {int(arrays['format_version'])}; this mocapshape reads version "
            f"{FORMAT_VERSION}: rebuild it with 'mocapshape index'"
        )
    if str(arrays["package"]) != __version__:
        raise MotionDataError(
            f"{path}: built by mocapshape {arrays['package']}, this is {__version__} (prepared SRVs depend on the "
            "version): rebuild it with 'mocapshape index'"
        )
    stored_metric = Metric.from_json(str(arrays["metric"]))
    if metric is not None and metric != stored_metric:
        different = [
            f"{key} {value!r} there, {metric.to_dict()[key]!r} here"
            for key, value in stored_metric.to_dict().items()
            if metric.to_dict()[key] != value
        ]
        raise MotionDataError(
            f"{path}: built under another metric ({'; '.join(different)}); query with the index's options or rebuild it"
        )
    reference = parse_bvh(str(arrays["reference"]), source=f"{path} (reference)")
    configuration = configuration_for(reference, stored_metric)
    if not np.array_equal(configuration.diagonal, arrays["diagonal"]):
        raise MotionDataError(f"{path}: its reference motion does not give its configuration; rebuild it")
    layout = json.loads(str(arrays["layout"]))
    frame_range = json.loads(str(arrays["frame_range"]))
    offsets, anchor_offsets = arrays["q_offsets"], arrays["anchor_offsets"]
    q, anchors = arrays["q"], arrays["anchors"]
    count = len(arrays["names"])
    return LibraryIndex(
        [str(name) for name in arrays["names"]],
        [str(label) if has else None for label, has in zip(arrays["labels"], arrays["labelled"])],
        [int(f) for f in arrays["frames"]],
        [q[offsets[k] : offsets[k + 1]] for k in range(count)],
        [anchors[anchor_offsets[k] : anchor_offsets[k + 1]] for k in range(count)],
        [float(s) for s in arrays["spans"]],
        [float(t) for t in arrays["frame_times"]],
        arrays["bounds"],
        arrays["energies"],
        configuration,
        reference,
        layout["joint_map"],
        bool(layout["common_joints"]),
        tuple(frame_range) if frame_range else None,
        str(arrays["package"]),
    )


def query_index(
    index: LibraryIndex,
    clips: Sequence[Motion | str | Path],
    k: int = 5,
    *,
    jobs: int = 1,
    strict: bool = False,
    warnings: list | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> Neighbours:
    """The exact ``k`` nearest clips of the index to each of ``clips`` (motions or BVH inputs), each clip read
    through the index's joint correspondence and frame range and prepared in its configuration; only the pairs
    the bounds cannot rule out are computed. Clips that cannot be read or matched raise together, as a batch's."""
    configuration, reference = index.configuration, index.reference
    paths = [clip for clip in clips if not isinstance(clip, Motion)]
    read = iter(read_many([str(p) for p in paths], strict=strict, warnings=warnings if warnings is not None else []))
    prepared, names, problems, codes = [], [], [], []
    for number, clip in enumerate(clips):
        name = (clip.source or f"query {number}") if isinstance(clip, Motion) else str(clip)
        try:
            motion = clip if isinstance(clip, Motion) else next(read)[0]
            if isinstance(motion, MocapshapeError):
                raise motion
            if index.frame_range:
                motion = motion.frames(*index.frame_range)
            _, matched, _ = corresponding(reference, motion, index.joint_map, index.common_joints)
            ready = prepare(matched, configuration=configuration)
        except MocapshapeError as error:
            problems.append((name, str(error)))
            codes.append(error.exit_code)
            continue
        span = analysis_span(ready.q, configuration.metric.analysis_rate, matched.duration)
        prepared.append((ready.q, ready.anchors, span, matched.frame_time))
        names.append(name)
    if problems:
        raise BatchInputError(problems, codes)
    library = len(index.qs)
    work = Workload(
        index.qs + [p[0] for p in prepared],
        index.anchors + [p[1] for p in prepared],
        configuration.diagonal,
        configuration.heading,
        configuration.metric,
        spans=index.spans + [p[2] for p in prepared],
        frame_times=index.frame_times + [p[3] for p in prepared],
    )
    free = configuration.metric.heading == "free"
    query_vectors, query_energies = bound_vectors(
        work.qs[library:], configuration.diagonal, configuration.heading, free
    )
    vectors = np.vstack([index.vectors, query_vectors]) if len(query_vectors) else index.vectors
    energies = np.concatenate([index.energies, query_energies])
    domain = Domain(tuple(range(library, library + len(prepared))), tuple(range(library)))
    found = search(work, vectors, energies, domain, k, jobs=jobs, on_progress=on_progress)
    return assemble(found, configuration, index.names, index.labels, index.frames, k, names, (), None, domain, 0)
