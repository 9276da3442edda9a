"""The one comparison path: elastic and parametrized distances between two motions' SRVs.

:func:`compare_srvs` works on arrays and is what every caller uses: :func:`distance` (the library's pair
distance), the batch workers, :mod:`~mocapshape.operations.alignment` and :mod:`~mocapshape.operations.blending`. Warps
act on the second
motion: the forward result finds phi with ``b o phi`` nearest ``a``; the backward result warps ``a`` onto ``b``, and
the two agree (the DP's steps and costs are symmetric), so the distance is the forward one.

Public names: Comparison, compare_srvs, compare_prepared, PairResult, pair_result, distance, corresponding,
prepare_pair.
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..elastic import ElasticResult, Warp, elastic_distance, pinned, warp_cost, warp_pieces
from ..errors import ArgumentError, MocapshapeError, SkeletonMismatchError
from ..feet.landmarks import Landmark, LandmarkSpec, landmark_parameters, residuals, resolve_landmarks
from ..geometry.heading import Heading, anchor_angle, best_angle, rotate
from ..io.bvh import as_motion
from ..model.configuration import Configuration
from ..model.correspondence import Matching, read_through
from ..model.joint_maps import resolve_joint_map
from ..model.metric import Metric
from ..model.motion import Motion
from .prepared import PreparedMotion, configuration_for, prepare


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
) -> Comparison:
    """Elastic distances (both warp directions) and the parametrized distance d_P between two SRVs.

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
        Each motion's anchors (k, 3) (:attr:`PreparedMotion.anchors`), for the free heading's starting angle;
        without them the search starts from the angle that fits the unwarped SRVs.
    both_directions : bool
        Also warp a onto b (a check of symmetry; the full DP is symmetric exactly, the coarse-to-fine one to its
        refinement's precision).
    landmarks : sequence of (float, float), optional
        Parameters (t_a, t_b) in [0, 1] the forward warp must pass through, ``phi(t_a) = t_b`` (the backward warp
        through the swapped pairs): the DP is pinned at the nearest grid points, then each piece between pins is
        mapped affinely onto the exact landmarks (:func:`~mocapshape.elastic.pinned`), so the warp passes through
        them exactly; the distance is that warp's, evaluated exactly. Needs ``metric.align``.
    """
    heading = heading if heading is not None else Heading(np.zeros(q_a.shape[1] // 3, bool), 1)
    free = metric.heading == "free" and bool(np.any(heading.factors))
    identity_pieces = warp_pieces(len(q_a) - 1, len(q_b) - 1, Warp.identity())
    angle = best_angle(q_a, q_b, diagonal, Warp.identity(), heading, pieces=identity_pieces) if free else 0.0
    identity = warp_cost(q_a, rotate(q_b, heading, angle), diagonal, Warp.identity(), pieces=identity_pieces)
    unaligned = float(np.sqrt(max(identity.sum(), 0.0)))
    marks = sorted((float(a), float(b)) for a, b in landmarks) if landmarks else None
    if not metric.align:
        if marks:
            raise ArgumentError("landmarks pin the time warp: they need elastic alignment (align=True)")
        result = ElasticResult(unaligned, Warp.identity(), identity)
        return Comparison(result, result if both_directions else None, unaligned, angle)

    def solve(q0: np.ndarray, q1: np.ndarray, known: np.ndarray | None, swapped: bool = False) -> ElasticResult:
        exact = [(b, a) for a, b in marks] if marks and swapped else marks
        n0, n1 = len(q0) - 1, len(q1) - 1
        grid = [(round(a * n0), round(b * n1)) for a, b in exact] if exact else None
        result = elastic_distance(
            q0,
            q1,
            diagonal,
            max_step=metric.max_step,
            coarse_to_fine=metric.coarse_to_fine,
            band=metric.band,
            identity_cost=known,
            landmarks=grid,
        )
        if not exact or not grid:
            return result
        warp = pinned(result.warp, [(i / n0, j / n1) for i, j in grid], exact)
        cost = warp_cost(q0, q1, diagonal, warp)
        return ElasticResult(float(np.sqrt(max(cost.sum(), 0.0))), warp, cost, result.refinements)

    def fit(q0: np.ndarray, q1: np.ndarray, start: float, swapped: bool = False) -> tuple[ElasticResult, float]:
        """The DP at the starting angle, then the best angle for its warp (which can only lower the cost; more
        alternations were measured not to change any 1-NN result); never worse than d_P at its own angle (unless
        landmarks pin the warp)."""
        result = solve(q0, rotate(q1, heading, start), identity_at_start, swapped)
        pieces = warp_pieces(len(q0) - 1, len(q1) - 1, result.warp)
        turn = best_angle(q0, q1, diagonal, result.warp, heading, pieces=pieces)
        cost = warp_cost(q0, rotate(q1, heading, turn), diagonal, result.warp, pieces=pieces)
        if cost.sum() > result.per_coordinate.sum():
            cost, turn = result.per_coordinate, start
        if identity.sum() < cost.sum() and not marks:
            return ElasticResult(unaligned, Warp.identity(), identity, result.refinements, True), angle
        return ElasticResult(float(np.sqrt(max(cost.sum(), 0.0))), result.warp, cost, result.refinements), turn

    if not free:
        forward = solve(q_a, q_b, identity)
        backward = solve(q_b, q_a, identity, swapped=True) if both_directions else None
        return Comparison(forward, backward, unaligned)
    start = anchor_angle(*anchors, heading.up) if anchors is not None else angle
    identity_at_start = np.full(len(diagonal), np.inf)  # d_P at its own angle is the fallback, in fit
    forward, turn = fit(q_a, q_b, start)
    backward = fit(q_b, q_a, -turn, swapped=True)[0] if both_directions else None
    return Comparison(forward, backward, unaligned, turn)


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

    @property
    def per_joint(self) -> list[dict[str, Any]]:
        """Each factor's share of the squared forward distance, largest first: rows ``joint, squared, share``."""
        total = float(np.sum(list(self.joint_squared.values())))
        rows = [
            {"joint": name, "squared": value, "share": value / total if total > 0 else 0.0}
            for name, value in self.joint_squared.items()
        ]
        return sorted(rows, key=lambda row: -row["squared"])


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
    squared = np.bincount(configuration.space.coordinate_factors, forward.per_coordinate)  # per factor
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


def distance(
    a: Motion | str | Path,
    b: Motion | str | Path,
    metric: Metric | None = None,
    *,
    joint_map: JointMap = None,
    common_joints: bool = False,
    landmarks: LandmarkSpec = None,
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
    joint_map : dict, str or path, optional
        Renames b's joints into a's names: ``{"theirs": "ours"}``, a preset (``"cmu-mb"``, ...), ``"auto"`` or a
        JSON/CSV file (:mod:`mocapshape.model.joint_maps`).
    common_joints : bool
        Compare on the joints both have (the rest are dropped; ``result.matching`` lists them).
    landmarks : "contacts", sequence of (frame of a, frame of b), or None
        Frame pairs the warp must map onto each other (:mod:`mocapshape.feet.landmarks`); "contacts" pairs both
        motions' footstrikes. The distance is then the least over the warps through them.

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
    first, second, matching = prepare_pair(
        as_motion(a), as_motion(b), metric, joint_map=joint_map, common_joints=common_joints
    )
    configuration = first.configuration
    frames = first.motion.frame_count, second.motion.frame_count
    marks = resolve_landmarks(landmarks, first.motion, second.motion)
    comparison = compare_prepared(first, second, both_directions=True, landmarks=landmark_parameters(marks, *frames))
    backward = comparison.backward.distance if comparison.backward is not None else comparison.forward.distance
    result = pair_result(comparison.forward, backward, comparison.unaligned, configuration, comparison.angle, matching)
    if not marks:
        return result
    return replace(result, landmarks=tuple(marks), residuals=tuple(residuals(result.warp, marks, *frames)))
