"""The one comparison path: elastic and parametrized distances between two motions' SRVs.

:func:`compare_srvs` works on arrays and is what every caller uses: :func:`distance` (the library's pair
distance), the batch workers, :mod:`~mocapshape.operations.alignment` and :mod:`~mocapshape.operations.blending`. Warps
act on the second
motion: the forward result finds phi with ``b o phi`` nearest ``a``; the backward result warps ``a`` onto ``b``, and
the two agree (the DP's steps and costs are symmetric), so the distance is the forward one.

Public names: Comparison, compare_srvs, compare_prepared, PairResult, pair_result, distance, PairOptions,
pair_options, corresponding, prepare_pair.
"""

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict, Unpack

import numpy as np

from ..elastic import FIXED, ElasticResult, Ends, Warp, elastic_distance, pinned, warp_cost, warp_pieces
from ..errors import ArgumentError, MocapshapeError, SkeletonMismatchError
from ..feet.landmarks import Landmark, LandmarkSpec, landmark_parameters, landmark_rows, residuals, resolve_landmarks
from ..geometry.heading import Heading, anchor_angle, best_angle, rotate, search
from ..io.bvh import as_motion
from ..model.configuration import Configuration
from ..model.correspondence import Matching, read_through
from ..model.joint_maps import resolve_joint_map
from ..model.metric import Metric
from ..model.motion import Motion
from .prepared import PreparedMotion, configuration_for, prepare

# Above this ratio of node counts the full table is solved even where coarse-to-fine is allowed: the half-resolution
# guides (slopes <= 4 and <= 2) follow such warps poorly. On Bandai-2 pairs the banded optimum was up to 1.9 % above
# the full table's at ratios over 4 and up to 1.02 % at 3 to 4 (at most 0.65 % below 3), while the full table cost
# only 1.2 to 1.4 times the banded one there (4.7 against 4.0 ms over 4, 5.7 against 4.1 ms at 3 to 3.5; the tables
# are thin). About a fifth of the Bandai-2 pairs are over 3.
LOPSIDED = 3

if TYPE_CHECKING:
    from .windows import Window


@dataclass(frozen=True)
class Comparison:
    """Array-level result of one pair: ``forward`` warps b onto a; ``backward``, when asked, a onto b.

    With a free heading, ``angle`` is the rotation (radians, about the up axis) applied to b in the forward
    direction (the backward direction applies about ``-angle`` to a), and d_P is taken at its own best angle.
    """

    forward: ElasticResult
    backward: ElasticResult | None
    unaligned: float
    angle: float = 0.0

    @property
    def distance(self) -> float:
        """The elastic distance d_S, b warped onto a (the DP is symmetric, so one direction is the distance)."""
        return self.forward.distance

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: both directions (:meth:`ElasticResult.to_dict`), d_P and the heading angle in degrees."""
        return {
            "forward": self.forward.to_dict(),
            "backward": self.backward.to_dict() if self.backward is not None else None,
            "unaligned": float(self.unaligned),
            "heading_angle_degrees": math.degrees(self.angle),
        }

    def __repr__(self) -> str:
        return (
            f"Comparison(distance={self.distance:.6g}, unaligned={self.unaligned:.6g}, "
            f"angle={math.degrees(self.angle):.3g} deg, backward={self.backward is not None})"
        )


def compare_srvs(
    q_a: np.ndarray,
    q_b: np.ndarray,
    diagonal: np.ndarray,
    metric: Metric,
    *,
    heading: Heading | None = None,
    anchors: tuple[np.ndarray, np.ndarray] | None = None,
    both_directions: bool = False,
    landmarks: Sequence[tuple[float, float]] | None = None,
    ends: Ends = FIXED,
) -> Comparison:
    """Elastic distances (both warp directions) and the parametrized distance d_P between two SRVs.

    The pair is solved in one canonical order (:func:`_in_order`) and read back for the other, so
    ``compare_srvs(a, b).distance == compare_srvs(b, a).distance`` (to rounding, 1e-12) whatever the DP's settings.
    With a free heading the distance is the global minimum over the turn of b about the up axis
    (:func:`~mocapshape.geometry.heading.search`: 10 candidate angles screened on curves with a quarter of the nodes,
    the best basin refined at full resolution, and angle 0 from exactly 0 wherever the screen cannot rule it out);
    on the 4,950 Bandai-2 pairs and the 120 fps windows of ``bench/bench_heading.py`` it is never above the fixed
    heading's, and it costs about 1.15 full DPs and a screen of about a sixth of one per pair. Pairs whose node
    counts differ more than :data:`LOPSIDED` times are solved on the full table.

    Parameters
    ----------
    q_a, q_b : ndarray, shapes (N_a + 1, d) and (N_b + 1, d)
        Node SRVs on [0, 1] (linear between nodes) in one configuration space.
    diagonal : ndarray, shape (d,)
        The inner product.
    metric : Metric
        Whether to align, how the warp is searched, and whether the heading is free.
    heading : Heading, optional
        Which coordinates a heading rotation turns; needed when ``metric.heading == "free"``.
    anchors : (ndarray, ndarray), optional
        Each motion's anchors (k, 3) (:attr:`PreparedMotion.anchors`): their angle is one of the free heading's
        candidates (the others are a grid and the angle that fits the unwarped SRVs).
    both_directions : bool
        Also warp a onto b at the angle found (a check of the DP's symmetry: the full DP is symmetric exactly, the
        coarse-to-fine one to its refinement's precision).
    landmarks : sequence of (float, float), optional
        Parameters (t_a, t_b) in [0, 1] the forward warp must pass through, ``phi(t_a) = t_b`` (the backward warp
        through the swapped pairs): the DP is pinned at the nearest grid points, then each piece between pins is
        mapped affinely onto the exact landmarks (:func:`~mocapshape.elastic.pinned`), so the warp passes through
        them exactly; the distance is that warp's, evaluated exactly. Needs ``metric.align``.
    ends : Ends
        The forward warp's boundary conditions (default fixed); ``Ends.window(axis)`` finds the best window of that
        motion's curve (:mod:`~mocapshape.operations.windows` adds the minimum window). The backward direction
        uses the same ends with the axes swapped. d_P stays whole against whole.
    """
    heading = heading if heading is not None else Heading(np.zeros(q_a.shape[1] // 3, bool), 1)
    if not _in_order(q_a, q_b):
        swapped = compare_srvs(
            q_b,
            q_a,
            diagonal,
            metric,
            heading=heading,
            anchors=(anchors[1], anchors[0]) if anchors is not None else None,
            both_directions=both_directions,
            landmarks=[(b, a) for a, b in landmarks] if landmarks else None,
            ends=Ends(ends.start_free[::-1], ends.end_free[::-1]),
        )
        return _mirrored(swapped, q_a, q_b, diagonal, heading)
    free = metric.heading == "free" and bool(np.any(heading.factors))
    identity_pieces = warp_pieces(len(q_a) - 1, len(q_b) - 1, Warp.identity())
    angle = best_angle(q_a, q_b, diagonal, Warp.identity(), heading, pieces=identity_pieces) if free else 0.0
    identity = warp_cost(q_a, rotate(q_b, heading, angle), diagonal, Warp.identity(), pieces=identity_pieces)
    unaligned = float(np.sqrt(max(identity.sum(), 0.0)))
    marks = sorted((float(a), float(b)) for a, b in landmarks) if landmarks else None
    if not metric.align:
        if marks or not ends.fixed:
            raise ArgumentError("landmarks and windows need elastic alignment (align=True): the time warp makes them")
        result = ElasticResult(unaligned, Warp.identity(), identity)
        return Comparison(result, result if both_directions else None, unaligned, angle)

    def solve(q0: np.ndarray, q1: np.ndarray, known: np.ndarray | None, swapped: bool = False) -> ElasticResult:
        exact = [(b, a) for a, b in marks] if marks and swapped else marks
        n0, n1 = len(q0) - 1, len(q1) - 1
        grid = [(round(a * n0), round(b * n1)) for a, b in exact] if exact else None
        flipped = Ends(ends.start_free[::-1], ends.end_free[::-1]) if swapped else ends
        result = elastic_distance(
            q0,
            q1,
            diagonal,
            max_step=metric.max_step,
            coarse_to_fine=metric.coarse_to_fine and max(n0, n1) <= LOPSIDED * min(n0, n1),
            band=metric.band,
            identity_cost=known,
            landmarks=grid,
            ends=flipped,
        )
        if not exact or not grid:
            return result
        warp = pinned(result.warp, [(i / n0, j / n1) for i, j in grid], exact)
        cost = warp_cost(q0, q1, diagonal, warp)
        return ElasticResult(float(np.sqrt(max(cost.sum(), 0.0))), warp, cost, result.refinements)

    if not free:
        forward = solve(q_a, q_b, identity)
        backward = solve(q_b, q_a, identity, swapped=True) if both_directions else None
        return Comparison(forward, backward, unaligned)
    identity_at_start = np.full(len(diagonal), np.inf)  # d_P at its own angle is the fallback, below
    starts = [angle] + ([anchor_angle(*anchors, heading.up)] if anchors is not None else [])
    found, turn, _ = search(q_a, q_b, diagonal, heading, lambda turned: solve(q_a, turned, identity_at_start), starts)
    if identity.sum() < found.per_coordinate.sum() and not marks:
        found, turn = ElasticResult(unaligned, Warp.identity(), identity, found.refinements, True), angle
    backward = solve(q_b, rotate(q_a, heading, -turn), identity_at_start, swapped=True) if both_directions else None
    return Comparison(found, backward, unaligned, turn)


def _in_order(q_a: np.ndarray, q_b: np.ndarray) -> bool:
    """Whether (q_a, q_b) is the canonical order of the pair (by node count, then bytes): a pair is solved in that
    order whichever way it is asked, so d(a, b) = d(b, a) exactly (the coarse-to-fine DP need not be symmetric)."""
    return (len(q_a), np.ascontiguousarray(q_a).tobytes()) <= (len(q_b), np.ascontiguousarray(q_b).tobytes())


def _mirrored(
    comparison: Comparison, q_a: np.ndarray, q_b: np.ndarray, diagonal: np.ndarray, heading: Heading
) -> Comparison:
    """The comparison of (b, a) read as one of (a, b): warps inverted, the angle negated, each warp repriced for
    the forward direction (the same cost up to rounding; the split by coordinate turns with the angle)."""

    def flipped(result: ElasticResult, q0: np.ndarray, q1: np.ndarray, turn: float) -> ElasticResult:
        warp = result.warp.inverse()
        cost = warp_cost(q0, rotate(q1, heading, turn), diagonal, warp)
        return ElasticResult(result.distance, warp, cost, result.refinements, result.fallback)

    angle = comparison.angle  # turns a (the canonical second) in the canonical forward direction
    forward = flipped(comparison.forward, q_a, q_b, -angle)
    backward = flipped(comparison.backward, q_b, q_a, angle) if comparison.backward is not None else None
    return Comparison(forward, backward, comparison.unaligned, -angle)


JointMap = Mapping[str, str] | str | Path | None


def compare_prepared(
    a: PreparedMotion,
    b: PreparedMotion,
    *,
    both_directions: bool = False,
    landmarks: Sequence[tuple[float, float]] | None = None,
) -> Comparison:
    """:func:`compare_srvs` of two motions prepared in one configuration (its metric, heading and anchors), the
    warp pinned through ``landmarks`` (parameter pairs in [0, 1]) when given."""
    configuration = a.configuration
    return compare_srvs(
        a.q,
        b.q,
        configuration.diagonal,
        configuration.metric,
        heading=configuration.heading,
        anchors=(a.anchors, b.anchors),
        both_directions=both_directions,
        landmarks=landmarks,
    )


def corresponding(
    a: Motion, b: Motion, joint_map: JointMap = None, common_joints: bool = False
) -> tuple[Motion, Motion, Matching]:
    """Both motions in one layout: b renamed by ``joint_map`` (a dict, preset, ``"auto"`` or file; see
    :mod:`~mocapshape.model.joint_maps`) and reordered into a's joint order
    (:func:`~mocapshape.model.correspondence.read_through`).

    Raises :class:`SkeletonMismatchError` naming both files when the joints do not correspond.
    """
    try:
        mapping, preset = resolve_joint_map(joint_map, a.skeleton, b.skeleton, common_joints=common_joints)
        return read_through(a, b, joint_map=mapping, common_joints=common_joints, preset=preset)
    except SkeletonMismatchError as error:
        raise SkeletonMismatchError(
            f"{a.source} and {b.source} do not share a skeleton: {error}{_map_hint(a, b, joint_map, common_joints)}"
        ) from None


def _map_hint(a: Motion, b: Motion, joint_map: JointMap, common_joints: bool) -> str:
    """A hint naming the preset that would make the joints correspond, when none was given and one would."""
    if joint_map is not None:
        return ""
    try:
        mapping, preset = resolve_joint_map("auto", a.skeleton, b.skeleton, common_joints=common_joints)
        read_through(a, b, joint_map=mapping, common_joints=common_joints)
    except MocapshapeError:
        return ""
    return f" (--map {preset} matches them)" if mapping else ""


def prepare_pair(
    a: Motion, b: Motion, metric: Metric | None, *, joint_map: JointMap = None, common_joints: bool = False
) -> tuple[PreparedMotion, PreparedMotion, Matching]:
    """Both motions prepared in the first one's configuration, the second read through the correspondence
    (:func:`corresponding`), and how it was read."""
    a, b, matching = corresponding(a, b, joint_map, common_joints)
    configuration = configuration_for(a, metric)
    return prepare(a, configuration=configuration), prepare(b, configuration=configuration), matching


@dataclass(frozen=True)
class PairResult:
    """Distances between two motions (:func:`distance`).

    Attributes
    ----------
    distance : float
        The elastic distance d_S (d_P when the metric does not align): ``forward``.
    forward, backward : float
        d_S with b warped onto a, and with a warped onto b; they agree (exactly on the full table, within the
        coarse-to-fine refinement's precision otherwise), and backward is computed only as that check.
    unaligned : float
        The parametrized distance d_P (no warp).
    warp : Warp
        The forward warp phi on [0, 1]: ``b o phi`` is aligned to a.
    joint_squared : dict of str to float
        Each factor's part of the squared forward distance, by factor name (``"<joint> position"`` for
        translations); the values sum to ``forward ** 2``.
    configuration : Configuration
        The configuration space and metric used.
    angle : float
        With a free heading, the rotation (radians, about the up axis) that turns b onto a; 0 otherwise.
    fallback : bool
        The identity warp was cheaper than every grid path (see :class:`~mocapshape.elastic.ElasticResult`).
    matching : Matching
        How b's joints were matched to a's (renamed, reordered, joints left out).
    landmarks : tuple of Landmark
        The frame pairs the warp was pinned through (:mod:`mocapshape.feet.landmarks`).
    residuals : tuple of float
        Per landmark, where the forward warp sends its frame of a, minus its frame of b, in frames of b.
    window : Window or None
        With window matching, the window of the longer motion the shorter was matched with
        (:mod:`~mocapshape.operations.windows`); the warp then spans it on that motion's axis.
    """

    distance: float
    forward: float
    backward: float
    unaligned: float
    warp: Warp
    joint_squared: dict[str, float]
    configuration: Configuration
    angle: float = 0.0
    fallback: bool = False
    matching: Matching = field(default_factory=Matching)
    landmarks: tuple[Landmark, ...] = ()
    residuals: tuple[float, ...] = ()
    window: "Window | None" = None
    first_frames: tuple[int, int] = (0, 0)

    @property
    def per_joint(self) -> list[dict[str, Any]]:
        """Each factor's share of the squared forward distance, largest first: rows ``joint, squared, share``."""
        total = float(np.sum(list(self.joint_squared.values())))
        rows = [
            {"joint": name, "squared": value, "share": value / total if total > 0 else 0.0}
            for name, value in self.joint_squared.items()
        ]
        return sorted(rows, key=lambda row: -row["squared"])

    def to_dict(self, files: Sequence[str] | None = None) -> dict[str, Any]:
        """JSON-ready report: the distances, the heading angle, the settings, the landmarks with their residuals
        (file frames) and the per-joint shares; with ``files``, their names first."""
        report: dict[str, Any] = {} if files is None else {"files": list(files)}
        report.update(
            {
                "distance": self.distance,
                "backward": self.backward,
                "unaligned": self.unaligned,
                "heading_angle_degrees": math.degrees(self.angle),
                "settings": self.configuration.to_dict(),
                "landmarks": landmark_rows(self.landmarks, self.residuals, self.first_frames),
                "landmark_units": "file frames of the first and second file; residual in frames of the second",
                "per_joint": self.per_joint,
            }
        )
        return report

    def __repr__(self) -> str:
        return (
            f"PairResult(distance={self.distance:.6g}, unaligned={self.unaligned:.6g}, "
            f"angle={math.degrees(self.angle):.3g} deg, landmarks={len(self.landmarks)}, fallback={self.fallback})"
        )


def pair_result(
    forward: ElasticResult,
    backward: float,
    unaligned: float,
    configuration: Configuration,
    angle: float = 0.0,
    matching: Matching | None = None,
) -> PairResult:
    """The :class:`PairResult` of a forward elastic result, the backward distance, d_P, the heading angle and the
    joint matching."""
    squared = forward.per_coordinate.reshape(-1, 3).sum(axis=1)
    return PairResult(
        forward.distance,
        forward.distance,
        backward,
        unaligned,
        forward.warp,
        dict(zip(configuration.space.names, squared.tolist())),
        configuration,
        angle,
        forward.fallback,
        matching or Matching(),
    )


class PairOptions(TypedDict, total=False):
    """How two motions are matched and compared: the keyword arguments :func:`distance` and
    :func:`~mocapshape.operations.alignment.align` share (documented in ``distance``; defaults in
    :func:`pair_options`)."""

    joint_map: JointMap
    common_joints: bool
    landmarks: LandmarkSpec
    match: str


def pair_options(options: PairOptions) -> tuple[JointMap, bool, LandmarkSpec, str]:
    """(joint_map, common_joints, landmarks, match) of ``options``, defaults None, False, None and "whole"; an
    unknown keyword is a TypeError, as for any function."""
    unknown = sorted(set(options) - set(PairOptions.__annotations__))
    if unknown:
        raise TypeError(f"unexpected keyword argument {unknown[0]!r}")
    return (
        options.get("joint_map"),
        options.get("common_joints", False),
        options.get("landmarks"),
        options.get("match", "whole"),
    )


def distance(
    a: Motion | str | Path,
    b: Motion | str | Path,
    metric: Metric | None = None,
    **options: Unpack[PairOptions],
) -> PairResult:
    """The elastic (reparametrization-invariant) distance between two motions whose joints correspond.

    Parameters
    ----------
    a, b : Motion or path
        Motions, or BVH files to read. Joints correspond by name and parent, in any file order; each motion is
        measured on its own skeleton (bone directions from its own rest pose, translations in its own body heights).
    metric : Metric, optional
        How to compare (default ``Metric()``: bone directions, 6 Hz Gaussian analysis curve at 60 Hz, free heading,
        elastic alignment).
    **options : PairOptions
        The keywords below.
    joint_map : dict, str or path, optional
        Renames b's joints into a's names: ``{"theirs": "ours"}``, a preset (``"cmu-mb"``, ...), ``"auto"`` or a
        JSON/CSV file (:mod:`mocapshape.model.joint_maps`).
    common_joints : bool
        Compare on the joints both have (the rest are dropped; ``result.matching`` lists them).
    landmarks : "contacts", sequence of (frame of a, frame of b), or None
        Frame pairs the warp must map onto each other (:mod:`mocapshape.feet.landmarks`); "contacts" pairs both
        motions' footstrikes. The distance is then the least over the warps through them.
    match : "whole", "window" or "auto"
        "whole": whole motion against whole motion. "window": the shorter motion (in seconds) against its best
        window of the longer, at least half the shorter's duration (``result.window``;
        :mod:`~mocapshape.operations.windows`). "auto": the window where one lasts more than 1.5 times the other.

    Returns
    -------
    PairResult

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:200]
    >>> later = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[200:400]
    >>> result = mocapshape.distance(walk, later)
    >>> 0 < result.distance < result.unaligned
    True
    >>> mocapshape.distance(walk, walk).distance
    0.0
    """
    joint_map, common_joints, landmarks, match = pair_options(options)
    first, second, matching = prepare_pair(
        as_motion(a), as_motion(b), metric, joint_map=joint_map, common_joints=common_joints
    )
    configuration = first.configuration
    frames = first.motion.frame_count, second.motion.frame_count
    first_frames = first.motion.first_frame, second.motion.first_frame
    marks = resolve_landmarks(landmarks, first.motion, second.motion)
    if match != "whole":
        from .windows import compare_prepared_matched

        if marks:
            raise ArgumentError("landmarks pin the whole warp: use them with match='whole'")
        comparison, window = compare_prepared_matched(first, second, match, both_directions=True)
        backward = comparison.backward.distance if comparison.backward is not None else comparison.forward.distance
        result = pair_result(comparison.forward, backward, comparison.unaligned, configuration, comparison.angle)
        return replace(result, matching=matching, window=window, first_frames=first_frames)
    comparison = compare_prepared(first, second, both_directions=True, landmarks=landmark_parameters(marks, *frames))
    backward = comparison.backward.distance if comparison.backward is not None else comparison.forward.distance
    result = pair_result(comparison.forward, backward, comparison.unaligned, configuration, comparison.angle, matching)
    if not marks:
        return replace(result, first_frames=first_frames)
    found = tuple(residuals(result.warp, marks, *frames))
    return replace(result, landmarks=tuple(marks), residuals=found, first_frames=first_frames)
