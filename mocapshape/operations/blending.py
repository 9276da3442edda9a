"""Elastic blending: points on the SRV geodesic between two motions (docs/METHOD.md section 4, the seed's eq. 5).

``alpha(s) = R^-1((1 - s) R(c0 o theta) + s R(c1 o phi))`` with (theta, phi) the optimal warp path (the identity
when the metric does not align), started at the group geodesic between the start poses. Both motions are
reparametrized by the path's own parameter lambda, so that where the warp pauses one motion (phi flat) or passes
over part of the other (a vertical piece), both are still followed frame by frame: the lambda grid has a node at
every frame of each, so each is exactly its piecewise-geodesic self between nodes, and the blend interpolates their
right-trivialized SRVs on that (non-uniform) grid. The warp is found on the analysis curves; the blend acts on the
raw motions, so it keeps the capture's detail.

With a free heading (the default metric's), the second motion is first turned about the up axis by the angle
the comparison found and shifted along the floor so that both bodies start at one place (registration): a blend of
a walk north with a walk east then walks north, rather than averaging where each was captured going.

The fraction s is a float, or varies over the blend's time line: an array sampled uniformly over it, or a function
of the blend's time in seconds (:class:`Transition`, :class:`WeightCurve`).

Transitions (:class:`Transition`: 0 until ``start`` seconds, a smoothstep up to 1 over ``length`` seconds, then 1)
play c0, move along the elastic geodesic into c1 with the time-varying weights on the aligned grid, then play c1.
They begin as c0 and end as c1 exactly: before the window the curve is c0's, after it c1's (registered), and what
integrating the blended SRV leaves over at the window's end (a right translation of each rotation, the turn of each
bone direction, the root's height) is spread over the window by the same ease, except the root's horizontal place:
c1 is put where the transition lands, so the root path is continuous. The time line is shifted within the window by
less than one frame so that, with equal frame rates, the frames after it are c1's own frames.

Contacts and footplants (:mod:`mocapshape.feet.contacts`, :mod:`mocapshape.feet.footplant`). Both motions' foot contacts
are found once per plan. Landmarks (``landmarks="auto"``, the default) pin the warp through both motions'
footstrikes of the same foot, paired in order, when both show footstrikes (:mod:`mocapshape.feet.landmarks`); None
turns that off. Footplant enforcement (``footplants=True``, the default) then holds the blend's feet: a foot is
planted where the fraction-weighted mean of the two inputs' signed distances (along the warp path) to their own
plants is positive, so plant boundaries are interpolated like everything else; its target lift above the ground,
the floor and the ground clearances are the inputs' interpolated too. Corrections act only where the fraction is
strictly between 0 and 1 (fading out towards frames where it is 0 or 1 over half the stretch where it is not, at
least :data:`~mocapshape.feet.footplant.RAMP_SECONDS`), so a weight of 0 still gives c0 exactly, 1 gives c1, and a
transition's ends are untouched.

Timing rule (a design choice, as in registration-curve blending): the timing is interpolated too. The pose at path
parameter lambda is shown at time ``tau = ((1 - s) T0 + s T1) ((1 - s) theta + s phi)`` seconds (T0, T1 the
durations); a varying s generalizes this by its rate, ``dtau = ((1 - s) T0 + s T1)((1 - s) dtheta + s dphi)``,
which is the constant rule where s is constant. The frame time is c0's unless given; the frame count is
``round(duration / frame_time) + 1`` unless given. So s = 0 gives c0 (its channel values, unchanged), and s = 1 gives
c1 with its own timing, resampled to the blend's frames.

Public names: blend, blend_series, BlendPlan, plan_blend, blend_with_plan, BlendResult, blend_report, Transition,
WeightCurve, read_weight_curve, BLEND_METRIC.
"""

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..easing import smoothstep
from ..elastic import Warp
from ..errors import ArgumentError, MotionDataError
from ..feet.contacts import Contacts, detect_contacts
from ..feet.correction import Footplants
from ..feet.footplant import RAMP_SECONDS, enforce_footplants
from ..feet.footskate import measure_feet
from ..feet.landmarks import Landmark, LandmarkSpec, landmark_parameters, residuals, resolve_landmarks
from ..feet.release import input_bounds
from ..feet.targets import carried_target
from ..geometry import so3
from ..geometry.manifold import Curve, Directions
from ..geometry.srv import srv_inverse_on_grid, srv_on_grid
from ..io.bvh import as_motion
from ..io.output import REPORT_VERSION
from ..io.tables import read_number_pairs
from ..limits import MAX_FRAME_TIME, MIN_FRAME_TIME, check_frame_count
from ..model.configuration import body_root
from ..model.correspondence import Matching, in_layout
from ..model.metric import Metric
from ..model.motion import Motion
from .comparison import JointMap, compare_prepared, corresponding
from .pose import nearest_frames, pose_report
from .prepared import PreparedMotion, configuration_for, prepare


@dataclass(frozen=True)
class Transition:
    """A blend fraction over the blend's time (seconds): 0 until ``start``, then the smoothstep ``3 x^2 - 2 x^3``
    (x the share of the window gone) up to 1 at ``start + length``, then 1; continuous with its first derivative."""

    start: float
    length: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start) and self.start >= 0 and math.isfinite(self.length) and self.length > 0):
            raise ArgumentError(
                f"a transition needs a start >= 0 and a length > 0 (seconds), got {self.start!r} and {self.length!r}"
            )

    def __call__(self, seconds: np.ndarray) -> np.ndarray:
        return smoothstep((np.asarray(seconds, dtype=float) - self.start) / self.length)

    def describe(self) -> dict[str, Any]:
        """JSON-ready description for reports."""
        return {"transition": {"start_seconds": self.start, "length_seconds": self.length, "ease": "smoothstep"}}


@dataclass(frozen=True, eq=False)
class WeightCurve:
    """A blend fraction over the blend's time: knots (``seconds``, ``weights``), linear between them, constant
    before the first and after the last; weights in [0, 1], seconds strictly increasing."""

    seconds: np.ndarray
    weights: np.ndarray
    source: str | None = None

    def __post_init__(self) -> None:
        seconds, weights = np.asarray(self.seconds, dtype=float), np.asarray(self.weights, dtype=float)
        where = f"{self.source}: " if self.source else ""
        if seconds.ndim != 1 or seconds.shape != weights.shape or not len(seconds):
            raise ArgumentError(f"{where}a weight curve needs as many times as weights, at least one")
        if not (np.all(np.isfinite(seconds)) and np.all(np.isfinite(weights))):
            raise ArgumentError(f"{where}weight-curve times and weights must be finite numbers")
        if np.any(np.diff(seconds) <= 0):
            raise ArgumentError(f"{where}weight-curve times must increase strictly")
        if np.any((weights < 0) | (weights > 1)):
            raise ArgumentError(f"{where}weights must be in [0, 1]")
        object.__setattr__(self, "seconds", seconds)
        object.__setattr__(self, "weights", weights)

    def __call__(self, seconds: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(seconds, dtype=float), self.seconds, self.weights)

    def describe(self) -> dict[str, Any]:
        """JSON-ready description for reports."""
        return {
            "weight_curve": {"source": self.source, "seconds": self.seconds.tolist(), "weights": self.weights.tolist()}
        }


def read_weight_curve(path: str | Path) -> WeightCurve:
    """A :class:`WeightCurve` from JSON ``[[seconds, weight], ...]`` or CSV lines ``seconds,weight`` (a header
    line and ``#`` comments allowed); bad files raise :class:`MotionDataError` naming the line."""
    knots = read_number_pairs(path, what="weight curve", columns=("seconds", "weight"), item="knot")
    try:
        return WeightCurve(np.array([k[0] for k in knots]), np.array([k[1] for k in knots]), str(path))
    except ArgumentError as error:
        raise MotionDataError(str(error)) from None


Fraction = float | np.ndarray | Transition | WeightCurve
BLEND_METRIC = Metric(geometry="rotations")  # blends and loops interpolate joint rotations unless told otherwise


@dataclass(frozen=True, eq=False)
class BlendPlan:
    """What every fraction of a blend shares: the warp path and both raw curves on its lambda grid.

    Attributes
    ----------
    first, second : PreparedMotion
    warp : Warp
        The optimal warp path (theta, phi) of the second motion onto the first, on [0, 1].
    theta, phi : ndarray, shape (nodes,)
        Both motions' parameters at the nodes of the lambda grid (every frame of each is a node).
    lengths : ndarray, shape (nodes - 1,)
        The lambda length of each interval (positive).
    first_on_path, second_on_path : Curve
        The raw curves at the nodes.
    q_first, q_second : ndarray, shape (nodes - 1, dimension)
        Their SRVs on the lambda grid.
    contacts : (Contacts or None, Contacts or None)
        Both motions' foot contacts (None where the skeleton has no feet).
    landmarks : tuple of Landmark
        The frame pairs the warp passes through.
    residuals : tuple of float
        Per landmark, where the warp sends its frame of the first motion, minus its frame of the second.
    matching : Matching
        How the second motion's joints were read against the first's (with ``common_joints``, the joints left out).
    """

    first: PreparedMotion
    second: PreparedMotion
    warp: Warp
    theta: np.ndarray
    phi: np.ndarray
    lengths: np.ndarray
    first_on_path: Curve
    second_on_path: Curve
    q_first: np.ndarray
    q_second: np.ndarray
    contacts: tuple[Contacts | None, Contacts | None] = (None, None)
    landmarks: tuple[Landmark, ...] = ()
    residuals: tuple[float, ...] = ()
    matching: Matching = field(default_factory=Matching)


def path_nodes(warp: Warp, frames0: int, frames1: int) -> tuple[np.ndarray, np.ndarray]:
    """(theta, phi) at the nodes of the lambda grid along the warp path: its knots and the crossings of every frame
    of both motions, in path order (``frames0``, ``frames1`` frames on [0, 1])."""
    t, phi = np.asarray(warp.t, float), np.asarray(warp.phi, float)
    along = np.concatenate([[0.0], np.cumsum(np.diff(t) + np.diff(phi))])  # an L1 length along the path
    grid0, grid1 = np.linspace(0, 1, frames0), np.linspace(0, 1, frames1)

    def crossings(values, grid):  # path positions where the coordinate ``values`` passes each grid value
        rising = np.flatnonzero(np.diff(values) > 0)
        segment = np.clip(np.searchsorted(values[rising + 1], grid, side="left"), 0, len(rising) - 1)
        k = rising[segment]
        fraction = (grid - values[k]) / (values[k + 1] - values[k])
        return along[k] + np.clip(fraction, 0.0, 1.0) * (along[k + 1] - along[k])

    nodes = np.unique(np.concatenate([along, crossings(t, grid0), crossings(phi, grid1)]))
    # crossings that land on a knot up to rounding (held frames) would make intervals of zero length: merge them
    tolerance = 1e-12 * max(float(along[-1]), 1.0)
    keep = np.concatenate([[True], np.diff(nodes) > tolerance])
    keep[-1] = True  # the path's end, in place of an interior node within the tolerance of it
    keep[1:-1] &= nodes[-1] - nodes[1:-1] > tolerance
    nodes = nodes[keep]
    return np.interp(nodes, along, t), np.interp(nodes, along, phi)


def _registered(a: PreparedMotion, b: PreparedMotion, angle: float) -> PreparedMotion:
    """b turned about the up axis by ``angle`` (radians, the free heading's) and shifted along the floor so that
    the joints carrying both bodies start at one place (as registration curves align coordinate frames); b's
    analysis curve and SRV are kept (they are what found the angle). Unchanged when b's root cannot be moved."""
    motion, up = b.motion, a.configuration.up
    skeleton = motion.skeleton
    root = int(np.flatnonzero(skeleton.parents < 0)[0])
    if root not in skeleton.position_joints or root not in skeleton.rotation_joints:
        return b
    turn = so3.axis_rotation("XYZ"[up], np.array(angle))
    carrier = body_root(a.motion)[-1]
    gap = a.motion.world_transforms()[0][0, carrier] - turn @ motion.world_transforms()[0][0, carrier]
    gap[up] = 0.0
    # a static reference root (Bandai-Namco's joint_Root) stays as it is: the body under it is moved
    movable = carrier in skeleton.position_joints and carrier in skeleton.rotation_joints
    moved = motion.moved(turn, gap, joint=carrier if movable and carrier in body_root(motion) else None)
    return replace(b, motion=moved, raw=b.configuration.curve(moved))


def _same_motion(a: Motion, b: Motion) -> bool:
    """Whether two motions of one layout are the same samples (a blend of a motion with itself is the motion)."""
    return (
        a.frame_time == b.frame_time
        and a.channel_values.shape == b.channel_values.shape
        and np.array_equal(a.channel_values, b.channel_values)
        and np.array_equal(a.skeleton.offsets, b.skeleton.offsets)
    )


def _contacts_or_none(motion: Motion) -> Contacts | None:
    try:
        return detect_contacts(motion)
    except MotionDataError:  # no two feet in the tree
        return None


def plan_blend(
    first: Motion,
    second: Motion,
    metric: Metric | None = None,
    *,
    joint_map: JointMap = None,
    common_joints: bool = False,
    landmarks: LandmarkSpec = "auto",
) -> BlendPlan:
    """Prepare blends of ``first`` and ``second``: the second read through the joint correspondence into the
    first's layout (its rotations by name, translations scaled by the ratio of leg lengths; with
    ``common_joints``, both restricted to the joints they share first), both motions' contacts,
    the optimal warp of the second onto the first (found on their analysis curves, through the landmarks: by
    default both motions' footstrikes when both show some), and both raw curves and their SRVs on the warp path's
    lambda grid."""
    first, second, matching = corresponding(first, second, joint_map, common_joints)
    second = in_layout(second, first)
    configuration = configuration_for(first, metric or BLEND_METRIC)
    a = prepare(first, configuration=configuration)
    b = prepare(second, configuration=configuration)
    space, diagonal = configuration.space, configuration.diagonal
    contacts = _contacts_or_none(first), _contacts_or_none(second)
    if not configuration.metric.align and landmarks == "auto":
        landmarks = None
    marks = resolve_landmarks(landmarks, first, second, contacts=contacts)
    frames = first.frame_count, second.frame_count
    comparison = compare_prepared(a, b, landmarks=landmark_parameters(marks, *frames))
    warp = comparison.forward.warp
    if configuration.metric.heading == "free" and not _same_motion(first, second):
        b = _registered(a, b, comparison.angle)
    theta, phi = path_nodes(warp, first.frame_count, second.frame_count)
    lengths = np.diff(theta) + np.diff(phi)
    on_path = (
        space.sample(a.raw, theta * (first.frame_count - 1)),
        space.sample(b.raw, phi * (second.frame_count - 1)),
    )
    q_first, q_second = (srv_on_grid(curve, space, lengths, diagonal) for curve in on_path)
    return BlendPlan(
        a,
        b,
        warp,
        theta,
        phi,
        lengths,
        *on_path,
        q_first,
        q_second,
        contacts,
        tuple(marks),
        tuple(residuals(warp, marks, *frames)),
        matching,
    )


def blend(
    first: Motion | str | Path,
    second: Motion | str | Path,
    s: Fraction = 0.5,
    metric: Metric | None = None,
    *,
    frames: int | None = None,
    frame_time: float | None = None,
    joint_map: JointMap = None,
    common_joints: bool = False,
    landmarks: LandmarkSpec = "auto",
    footplants: bool = True,
) -> Motion:
    """The motion a fraction ``s`` of the way from ``first`` to ``second`` on the elastic SRV geodesic.

    Parameters
    ----------
    first, second : Motion or path
        Motions whose joints correspond; the result has the first one's skeleton, channel orders and frame time.
    s : float, ndarray of shape (samples,), Transition or WeightCurve
        The fraction in [0, 1] (0 gives ``first``, 1 ``second`` retimed); or fractions sampled uniformly over the
        blend's time line from its first frame to its last (interpolated linearly in between); or a function of
        the blend's time in seconds (:class:`Transition`: play ``first``, move into ``second``, play ``second``).
    metric : Metric, optional
        The geometry blended and how the warp is found; default ``BLEND_METRIC`` (joint rotations, the other
        fields as ``Metric()``); ``align=False`` gives the plain geodesic.
    frames : int, optional
        Frame count of the result (default from the interpolated duration).
    frame_time : float, optional
        Seconds per frame of the result (default ``first``'s).
    joint_map : dict, str or path, optional
        Renames the second motion's joints into the first's names (see :func:`mocapshape.distance`). Joints
        correspond by name and parent in any file order; the second is written with the first's skeleton, its
        root translation scaled by the ratio of leg lengths so that strides fit
        (:func:`~mocapshape.model.correspondence.in_layout`).
    common_joints : bool
        Blend on the joints both motions have (as :func:`mocapshape.distance`): both are restricted to them
        first (a dropped joint's motion composed into its kept children), so the result has the first one's
        skeleton without the joints the second lacks.
    landmarks : "auto", "contacts", sequence of (frame of first, frame of second), or None
        Frame pairs the warp passes through (:mod:`mocapshape.feet.landmarks`); "auto" pairs both motions' footstrikes
        when both show some (else none); None pins nothing.
    footplants : bool
        Hold the blend's planted feet still and on the floor (:mod:`mocapshape.feet.footplant`); False gives the plain
        SRV blend.

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:300]
    >>> hop = mocapshape.read("data/fixtures/cmu_131_03_hop.bvh")[1:300]
    >>> half = mocapshape.blend(walk, hop, 0.5)
    >>> half.skeleton is walk.skeleton and half.frame_time == walk.frame_time
    True
    """
    return blend_series(
        first,
        second,
        [s],
        metric,
        frames=frames,
        frame_time=frame_time,
        joint_map=joint_map,
        common_joints=common_joints,
        landmarks=landmarks,
        footplants=footplants,
    )[0]


def blend_series(
    first: Motion | str | Path,
    second: Motion | str | Path,
    fractions: Iterable[Fraction],
    metric: Metric | None = None,
    *,
    frames: int | None = None,
    frame_time: float | None = None,
    joint_map: JointMap = None,
    common_joints: bool = False,
    landmarks: LandmarkSpec = "auto",
    footplants: bool = True,
) -> list[Motion]:
    """One blend per fraction (see :func:`blend`), sharing the alignment."""
    _check_timing(frames, frame_time)
    checked = [_checked_fraction(s) for s in fractions]
    first, second = as_motion(first), as_motion(second)
    plan = plan_blend(first, second, metric, joint_map=joint_map, common_joints=common_joints, landmarks=landmarks)
    return [
        blend_with_plan(plan, s, frames=frames, frame_time=frame_time, footplants=footplants).motion for s in checked
    ]


@dataclass(frozen=True, eq=False)
class BlendResult:
    """One blend of a plan (:func:`blend_with_plan`).

    Attributes
    ----------
    motion : Motion
    fraction : float, ndarray, Transition or WeightCurve
    footplants : Footplants or None
        What footplant enforcement did (None when it was off or the skeleton has no feet).
    floor : ndarray, shape (frames,)
        The blend's floor (file units along the up axis): the inputs' floors, interpolated by the fraction.
    fractions : ndarray, shape (frames,)
        The fraction at each frame.
    first_frames, second_frames : ndarray, shape (frames,)
        The (fractional) frames of the first and second motion each frame is made from (through the warp).
    """

    motion: Motion
    fraction: Fraction
    footplants: Footplants | None
    floor: np.ndarray
    fractions: np.ndarray = field(default_factory=lambda: np.zeros(0))
    first_frames: np.ndarray = field(default_factory=lambda: np.zeros(0))
    second_frames: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_dict(
        self, first: Motion | None = None, second: Motion | None = None, output: str | None = None
    ) -> dict[str, Any]:
        """JSON-ready entry of a blend report: its output's name, the fraction, frames and frame time, the foot
        quality against the interpolated floor, what footplant enforcement did and, given both inputs, the pose
        change against the input frames each frame comes from."""
        fraction = self.fraction
        if isinstance(fraction, float):
            described: Any = fraction
        elif isinstance(fraction, (Transition, WeightCurve)):
            described = fraction.describe()
        else:
            described = {"samples": np.asarray(fraction).tolist()}
        return {
            "output": output,
            "fraction": described,
            "frames": self.motion.frame_count,
            "frame_time": self.motion.frame_time,
            "feet": _feet(self.motion, self.floor),
            "footplants": self.footplants.to_dict() if self.footplants is not None else None,
            **(blend_pose_report(self, first, second) if first is not None and second is not None else {}),
        }

    def __repr__(self) -> str:
        fraction = self.fraction if isinstance(self.fraction, float) else type(self.fraction).__name__
        return f"BlendResult({self.motion.frame_count} frames at {self.motion.fps:.6g} fps, fraction={fraction})"


def _check_timing(frames: int | None, frame_time: float | None) -> None:
    """Refuse a frame count below 2 or above the limit, and a frame time outside the read bounds."""
    if frames is not None and frames < 2:
        raise MotionDataError("a blend needs at least 2 frames")
    if frames is not None:
        check_frame_count(frames, "the blend")
    if frame_time is not None and not MIN_FRAME_TIME <= frame_time <= MAX_FRAME_TIME:
        raise ArgumentError(
            f"a blend's frame time must be {MIN_FRAME_TIME:g} to {MAX_FRAME_TIME:g} s, got {frame_time!r}"
        )


def _checked_fraction(s: Fraction) -> Fraction:
    if isinstance(s, (Transition, WeightCurve)):
        return s
    values = np.asarray(s, dtype=float)
    if values.ndim > 1 or values.size == 0 or not np.all(np.isfinite(values)) or np.any((values < 0) | (values > 1)):
        raise ArgumentError(f"a blend fraction must be a number or a 1-D array of numbers in [0, 1], got {s!r}")
    return float(values) if values.ndim == 0 else values


def blend_with_plan(
    plan: BlendPlan,
    fraction: Fraction,
    *,
    frames: int | None = None,
    frame_time: float | None = None,
    footplants: bool = True,
) -> BlendResult:
    """The blend at ``fraction`` of a plan (see :func:`blend`), with what footplant enforcement did."""
    fraction = _checked_fraction(fraction)
    _check_timing(frames, frame_time)
    first = plan.first.motion
    floors = [c.floor if c is not None else 0.0 for c in plan.contacts]
    second = plan.second.motion
    same = _same_motion(first, second)
    if (  # the first motion itself, its channel values unchanged (so is any blend of a motion with itself)
        (same or (isinstance(fraction, float) and fraction == 0.0))
        and frames in (None, first.frame_count)
        and frame_time in (None, first.frame_time)
    ):
        count = first.frame_count
        own = np.arange(count, dtype=float)
        return BlendResult(first, fraction, None, np.full(count, floors[0]), np.zeros(count), own, own)
    if (  # the second motion itself (turned to the first's heading), where it plays at the first's frame rate
        isinstance(fraction, float)
        and fraction == 1.0
        and second.frame_time == first.frame_time
        and frames in (None, second.frame_count)
        and frame_time in (None, first.frame_time)
    ):
        count = second.frame_count
        own = np.arange(count, dtype=float)
        return BlendResult(second, fraction, None, np.full(count, floors[1]), np.ones(count), own, own)
    configuration = plan.first.configuration
    durations = first.duration, plan.second.motion.duration
    step = first.frame_time if frame_time is None else frame_time
    window = None
    if isinstance(fraction, float):
        nodes = np.full(len(plan.theta), fraction)
        times = ((1 - fraction) * durations[0] + fraction * durations[1]) * (
            (1 - fraction) * plan.theta + fraction * plan.phi
        )
    else:
        if isinstance(fraction, np.ndarray):
            samples, values = np.linspace(0.0, 1.0, len(fraction)), fraction
            nodes, times = _varying_timing(plan, lambda tau: np.interp(tau / tau[-1], samples, values))
        else:
            nodes, times = _varying_timing(plan, fraction)
            window = _window(nodes)
            if window is not None:
                times = _frame_aligned(plan, times, window, step)
    pieces = 0.5 * (nodes[:-1] + nodes[1:])[:, None]
    q = (1 - pieces) * plan.q_first + pieces * plan.q_second
    space, diagonal = configuration.space, configuration.diagonal
    start = space.geodesic(
        plan.first_on_path.frames(slice(0, 1)), plan.second_on_path.frames(slice(0, 1)), float(nodes[0])
    )
    curve = srv_inverse_on_grid(q, start, space, diagonal, plan.lengths)
    if window is not None:
        curve = _exact_ends(plan, curve, nodes, window)
    if frames is None:
        check_frame_count(float(times[-1]) / step + 1, f"the blend at weight {np.max(nodes):g}")
    count = frames if frames is not None else max(round(float(times[-1]) / step) + 1, 2)
    # where both motions' time stands still (one pauses at s = 0 or 1), keep the time line strictly increasing
    lam = np.concatenate([[0.0], np.cumsum(plan.lengths)])
    shown = np.maximum.accumulate(times) + 1e-12 * lam
    position = np.interp(np.linspace(shown[0], shown[-1], count), shown, np.arange(len(shown), dtype=float))
    curve = space.sample(curve, position)
    node_index = np.arange(len(plan.theta), dtype=float)
    theta = np.interp(position, node_index, plan.theta) * (first.frame_count - 1)
    phi = np.interp(position, node_index, plan.phi) * (plan.second.motion.frame_count - 1)
    shown_fraction = np.interp(position, node_index, nodes)
    # what the curve may not fix (a bone's twist, for directions): the geodesic between both motions' rotations
    twists = so3.geodesic(
        first.sample(theta).rotations(),
        plan.second.motion.sample(phi).rotations(),
        shown_fraction[:, None],
    )
    motion = configuration.to_motion(
        curve, first, frame_time=step, reference_frames=np.rint(theta), reference_rotations=twists
    )
    floor = (1 - shown_fraction) * floors[0] + shown_fraction * floors[1]
    enforced = None
    if footplants and plan.contacts[0] is not None and plan.contacts[1] is not None:
        enforced = _blend_footplants(plan, motion, nodes, position, theta, phi, shown_fraction, floor)
    return BlendResult(enforced.motion if enforced else motion, fraction, enforced, floor, shown_fraction, theta, phi)


def _signed_seconds(inside: np.ndarray, frame_time: float) -> np.ndarray:
    """Signed time (seconds, positive inside) from each frame to the nearest boundary of ``inside`` (frames,); a
    boundary sits midway between two frames that differ."""
    frames = np.arange(len(inside), dtype=float)
    change = np.flatnonzero(inside[1:] != inside[:-1])
    if not len(change):
        return np.where(inside, 1.0, -1.0) * (len(inside) + 1.0) * frame_time
    boundaries = change + 0.5
    k = np.clip(np.searchsorted(boundaries, frames), 0, len(boundaries) - 1)
    nearest = np.minimum(np.abs(frames - boundaries[k]), np.abs(frames - boundaries[np.maximum(k - 1, 0)]))
    return np.where(inside, nearest, -nearest) * frame_time


def _blend_footplants(
    plan: BlendPlan,
    motion: Motion,
    nodes: np.ndarray,
    position: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    fraction: np.ndarray,
    floor: np.ndarray,
) -> Footplants | None:
    """Footplants of a blend from both inputs' plants (each input's signed time to its plant boundaries, on its own
    clock, interpolated by the fraction along the warp), lifts and clearances; corrections only where the fraction
    is strictly between 0 and 1."""
    contacts_a, contacts_b = plan.contacts
    assert contacts_a is not None and contacts_b is not None
    motion_a, motion_b = plan.first.motion, plan.second.motion
    frames_a, frames_b = motion_a.frame_count, motion_b.frame_count
    node_index = np.arange(len(plan.theta), dtype=float)
    plants, lifts, plant_lifts, pitches, clearances = [], [], [], [], []
    weight = float(np.mean(fraction))
    partners = [next((f for f in contacts_b.feet if f.leg.ankle == foot.leg.ankle), None) for foot in contacts_a.feet]
    if any(partner is None for partner in partners):  # the legs found differ (extreme poses): nothing to pair
        return None
    for foot_a, foot_b in zip(contacts_a.feet, partners):
        assert foot_b is not None
        seconds_a = np.interp(
            plan.theta * (frames_a - 1), np.arange(frames_a), _signed_seconds(foot_a.planted, motion_a.frame_time)
        )
        seconds_b = np.interp(
            plan.phi * (frames_b - 1), np.arange(frames_b), _signed_seconds(foot_b.planted, motion_b.frame_time)
        )
        mixed = (1 - nodes) * seconds_a + nodes * seconds_b
        shown = np.interp(position, node_index, mixed) > 0
        # a gap between two plants that falls between two frames of the blend (where the warp runs fast) is kept
        lifted = np.concatenate([[0], np.cumsum(mixed <= 0)])
        low = np.floor(position[:-1]).astype(np.int64) + 1  # nodes strictly between consecutive frames
        high = np.maximum(np.ceil(position[1:]).astype(np.int64), low)
        shown[1:] &= lifted[np.minimum(high, len(mixed))] - lifted[np.minimum(low, len(mixed))] == 0
        plants.append(shown)
        lift_a = np.interp(theta, np.arange(frames_a), foot_a.lift)
        lift_b = np.interp(phi, np.arange(frames_b), foot_b.lift)
        lifts.append((1 - fraction) * lift_a + fraction * lift_b)
        plant_lifts.append(np.minimum(lift_a, lift_b))
        pitch_a = np.interp(theta, np.arange(frames_a), foot_a.pitch)
        pitch_b = np.interp(phi, np.arange(frames_b), foot_b.pitch)
        pitches.append((1 - fraction) * pitch_a + fraction * pitch_b)
        clearances.append((1 - weight) * foot_a.clearance + weight * foot_b.clearance)
    blending = (fraction > 0) & (fraction < 1)
    if not np.any(blending):
        return None
    # where the fraction reaches 0 or 1 (a transition's ends) the corrections fade in over half the blending
    # stretch (at least RAMP_SECONDS), so they grow no faster than the blend departs from its inputs
    index = np.arange(len(blending))
    outside = np.flatnonzero(~blending)
    ramp = max(round(RAMP_SECONDS / motion.frame_time), int(blending.sum()) // 2, 1)
    if len(outside):
        k = np.clip(np.searchsorted(outside, index), 0, len(outside) - 1)
        distance = np.minimum(np.abs(index - outside[k]), np.abs(index - outside[np.maximum(k - 1, 0)]))
        strength = np.where(blending, smoothstep(distance / ramp), 0.0)
    else:
        strength = np.ones(len(blending))
    # the target follows both inputs' own feet through the warp and the weights, so only added slide is removed
    targets = [
        carried_target(motion_a, foot_a, theta, motion.frame_time).mixed(
            carried_target(motion_b, foot_b, phi, motion.frame_time), fraction
        )
        for foot_a, foot_b in zip(contacts_a.feet, partners)
        if foot_b is not None
    ]
    legs = contacts_a.legs
    return enforce_footplants(
        motion,
        plants,
        floor=floor,
        clearances=clearances,
        lift=lifts,
        plant_lift=plant_lifts,
        pitch=pitches,
        strength=strength,
        legs=legs,
        targets=targets,
        bounds=input_bounds((motion_a, motion_b), legs, (contacts_a.floor, contacts_b.floor), weight),
    )


def _window(nodes: np.ndarray) -> tuple[int, int] | None:
    """The nodes (last at 0, first at 1 after it) around a transition, or None unless the fractions start at 0 and
    end at 1."""
    if nodes[0] != 0.0 or nodes[-1] != 1.0:
        return None
    last_zero = int(np.flatnonzero(nodes == 0.0)[-1])
    ones = np.flatnonzero(nodes == 1.0)
    first_one = int(ones[ones > last_zero][0])
    return last_zero, first_one


def _frame_aligned(plan: BlendPlan, times: np.ndarray, window: tuple[int, int], step: float) -> np.ndarray:
    """Times shifted within the window (by less than half a frame, linearly along it) so that after the window the
    second motion's frames fall on the blend's frame grid (exactly when both have one frame rate)."""
    low, high = window
    offset = times[high] - plan.phi[high] * plan.second.motion.duration
    shift = round(offset / step) * step - offset
    ramp = np.clip((np.arange(len(times)) - low) / max(high - low, 1), 0.0, 1.0)
    return times + shift * ramp


def _exact_ends(plan: BlendPlan, curve: Curve, nodes: np.ndarray, window: tuple[int, int]) -> Curve:
    """The transition's curve made the first motion's before the window and the second's after it, with the
    mismatch left at the window's end spread over the window (the root's horizontal place excepted)."""
    low, high = window
    configuration = plan.first.configuration
    ease = np.clip(nodes, 0.0, 1.0)
    carrier = configuration.skeleton.joint_names[body_root(plan.first.motion)[-1]]
    points = []
    for family, blended, a, b, columns in zip(
        configuration.space.families,
        curve.points,
        plan.first_on_path.points,
        plan.second_on_path.points,
        configuration.space.slices,
    ):
        result = np.array(blended, copy=True)
        r = ease[(slice(None),) + (None,) * (blended.ndim - 1)]
        if family.kind == "SO3":  # C_high = B_high g: C' = C exp(-r log g), so C'_high = B_high
            gap = so3.log(np.swapaxes(b[high], -1, -2) @ blended[high])
            result = blended @ so3.exp(-r[..., 0] * gap)
            result[high:] = b[high:]
        elif family.kind == "S2":  # each bone turned by the share r of the rotation taking C_high to B_high
            turn = Directions(family.count).log(blended[high][None], b[high][None])[0]
            result = np.einsum("fcij,fcj->fci", so3.exp(r * turn), blended)
            result[high:] = b[high:]
        else:  # R3: the second motion put where the transition lands (the root's horizontal place), the rest spread
            names = configuration.space.names[columns.start // 3 : columns.stop // 3]
            gap = blended[high] - b[high]
            keep = np.zeros_like(gap)
            for k, name in enumerate(names):
                if name == f"{carrier} position":
                    keep[k] = gap[k]
                    keep[k, configuration.up] = 0.0
            result = blended - r * (gap - keep)
            result[high:] = b[high:] + keep
        result[: low + 1] = a[: low + 1]
        points.append(result)
    return Curve(tuple(points))


def _varying_timing(plan: BlendPlan, fraction_at: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Fractions and blend times (seconds) at the lambda nodes for fractions given over the blend's time.

    The time line depends on the fractions (through the timing rate) and the fractions on the time line, so the
    pair is found by fixed-point iteration from the first motion's own timing.
    """
    durations = plan.first.motion.duration, plan.second.motion.duration
    d_theta, d_phi = np.diff(plan.theta), np.diff(plan.phi)
    times = durations[0] * plan.theta
    fractions = fraction_at(times)
    for _ in range(100):
        middle = 0.5 * (fractions[:-1] + fractions[1:])
        rate = ((1 - middle) * durations[0] + middle * durations[1]) * ((1 - middle) * d_theta + middle * d_phi)
        times = np.concatenate([[0.0], np.cumsum(rate)])
        updated = fraction_at(times)
        if np.max(np.abs(updated - fractions)) < 1e-12:
            break
        fractions = updated
    return updated, times


def blend_pose_report(result: BlendResult, first: Motion, second: Motion) -> dict[str, Any]:
    """Pose change of a blend against the frames of each input (``first``, ``second``: the plan's, the second in
    the first's layout and heading) it is made from (nearest, through the warp), and the knee and elbow flexion
    ranges of the blend and of both inputs (:func:`.pose.pose_report`)."""
    if not len(result.first_frames):
        return {}
    sources = {
        "first": nearest_frames(first, result.first_frames),
        "second": nearest_frames(second, result.second_frames),
    }
    return pose_report(result.motion, sources)


def _feet(motion: Motion, floor: Any = None) -> dict[str, Any] | None:
    """The foot quality of ``motion`` (:func:`~mocapshape.feet.footskate.measure_feet`), None without feet."""
    try:
        return measure_feet(motion, floor).to_dict()
    except MotionDataError:
        return None


def blend_report(plan: BlendPlan, results: list[BlendResult], outputs: list[str] | None = None) -> dict[str, Any]:
    """JSON-ready report of blends of one plan: landmarks and their residuals, the inputs' and each output's foot
    quality (:func:`~mocapshape.feet.footskate.measure_feet`; outputs against their interpolated floor) and what
    footplant enforcement did."""
    first, second = plan.first.motion, plan.second.motion
    entries = [result.to_dict(first, second, outputs[k] if outputs else None) for k, result in enumerate(results)]
    return {
        "version": REPORT_VERSION,
        "first": first.source,
        "second": second.source,
        "settings": plan.first.configuration.describe(),
        "landmarks": [m.to_dict(r) for m, r in zip(plan.landmarks, plan.residuals)],
        "landmark_units": "frames of the first and second motion; residual in frames of the second",
        "inputs": {"first": _feet(first), "second": _feet(second)},
        "blends": entries,
        "feet_definitions": "contact: a foot's lowest point within 2.5 % of body height of the floor; sliding: in "
        "contact and faster than 0.1 body heights/s horizontally; penetration: depth below the floor; outputs are "
        "measured against their inputs' floors interpolated by the fraction",
    }
