"""Elastic blending: points on the SRV geodesic between two motions (METHOD.md section 4, the seed's eq. 5).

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

The fraction s is a float, or varies over the blend's time line (a transition from c0 into c1).

Timing rule (a design choice, as in registration-curve blending): the timing is interpolated too. The pose at path
parameter lambda is shown at time ``tau = ((1 - s) T0 + s T1) ((1 - s) theta + s phi)`` seconds (T0, T1 the
durations); a varying s generalizes this by its rate, ``dtau = ((1 - s) T0 + s T1)((1 - s) dtheta + s dphi)``,
which is the constant rule where s is constant. The frame time is c0's unless given; the frame count is
``round(duration / frame_time) + 1`` unless given. So s = 0 gives c0 (its channel values, unchanged), and s = 1 gives
c1 with its own timing, resampled to the blend's frames.

Public names: blend, blend_series, BlendPlan, plan_blend, BLEND_METRIC.
"""

from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import so3
from .bvh import as_motion
from .comparison import JointMap, compare_prepared, corresponding
from .configuration import body_root
from .correspondence import in_layout
from .elastic import Warp
from .errors import ArgumentError, MotionDataError
from .limits import MAX_FRAME_TIME, MIN_FRAME_TIME, check_frame_count
from .manifold import Curve, ProductSpace
from .metric import Metric
from .motion import Motion
from .prepared import PreparedMotion, configuration_for, prepare
from .srv import weighted_norm

Fraction = float | np.ndarray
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
    tolerance, kept = 1e-12 * max(float(along[-1]), 1.0), [float(nodes[0])]
    for node in nodes[1:-1]:
        if node - kept[-1] > tolerance:
            kept.append(float(node))
    if len(kept) > 1 and nodes[-1] - kept[-1] <= tolerance:
        kept.pop()
    nodes = np.array(kept + [float(nodes[-1])])
    return np.interp(nodes, along, t), np.interp(nodes, along, phi)


def _srv(space: ProductSpace, curve: Curve, lengths: np.ndarray, diagonal: np.ndarray) -> np.ndarray:
    """The SRV of ``curve`` on a grid of interval lengths ``lengths``: ``v / sqrt(|v|)``, v = step / length."""
    with np.errstate(all="ignore"):
        increments = space.increments(curve)
        velocity = np.divide(increments, lengths[:, None], out=np.zeros_like(increments), where=lengths[:, None] > 0)
        speed = weighted_norm(velocity, diagonal)
        scale = np.divide(1.0, np.sqrt(speed), out=np.zeros_like(speed), where=speed > 0)
    return velocity * scale[:, None]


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
    moved = motion.moved(turn, gap)
    return replace(b, motion=moved, raw=b.configuration.curve(moved))


def plan_blend(first: Motion, second: Motion, metric: Metric | None = None, *, joint_map: JointMap = None) -> BlendPlan:
    """Prepare blends of ``first`` and ``second``: the second read through the joint correspondence into the
    first's layout (its rotations by name, translations scaled by the ratio of leg lengths), the optimal warp of
    the second onto the first (found on their analysis curves), and both raw curves and their SRVs on the warp
    path's lambda grid."""
    first, second, _ = corresponding(first, second, joint_map)
    configuration = configuration_for(first, metric or BLEND_METRIC)
    a = prepare(first, configuration=configuration)
    b = prepare(in_layout(second, first), configuration=configuration)
    space, diagonal = configuration.space, configuration.diagonal
    comparison = compare_prepared(a, b)
    warp = comparison.forward.warp
    if configuration.metric.heading == "free":
        b = _registered(a, b, comparison.angle)
    theta, phi = path_nodes(warp, first.frame_count, second.frame_count)
    lengths = np.diff(theta) + np.diff(phi)
    on_path = (
        space.sample(a.raw, theta * (first.frame_count - 1)),
        space.sample(b.raw, phi * (second.frame_count - 1)),
    )
    q_first, q_second = (_srv(space, curve, lengths, diagonal) for curve in on_path)
    return BlendPlan(a, b, warp, theta, phi, lengths, *on_path, q_first, q_second)


def blend(
    first: Motion | str | Path,
    second: Motion | str | Path,
    s: Fraction = 0.5,
    metric: Metric | None = None,
    *,
    frames: int | None = None,
    frame_time: float | None = None,
    joint_map: JointMap = None,
) -> Motion:
    """The motion a fraction ``s`` of the way from ``first`` to ``second`` on the elastic SRV geodesic.

    Parameters
    ----------
    first, second : Motion or path
        Motions whose joints correspond; the result has the first one's skeleton, channel orders and frame time.
    s : float or ndarray, shape (samples,)
        The fraction in [0, 1] (0 gives ``first``, 1 ``second`` retimed), or fractions sampled uniformly over the
        blend's time line from its first frame to its last (interpolated linearly in between), for a blend that
        varies over time.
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
        (:func:`~mocapshape.correspondence.in_layout`).

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:300]
    >>> hop = mocapshape.read("data/fixtures/cmu_131_03_hop.bvh")[1:300]
    >>> half = mocapshape.blend(walk, hop, 0.5)
    >>> half.skeleton is walk.skeleton and half.frame_time == walk.frame_time
    True
    """
    return blend_series(first, second, [s], metric, frames=frames, frame_time=frame_time, joint_map=joint_map)[0]


def blend_series(
    first: Motion | str | Path,
    second: Motion | str | Path,
    fractions: Iterable[Fraction],
    metric: Metric | None = None,
    *,
    frames: int | None = None,
    frame_time: float | None = None,
    joint_map: JointMap = None,
) -> list[Motion]:
    """One blend per fraction (see :func:`blend`), sharing the alignment."""
    if frames is not None and frames < 2:
        raise MotionDataError("a blend needs at least 2 frames")
    if frames is not None:
        check_frame_count(frames, "the blend")
    if frame_time is not None and not MIN_FRAME_TIME <= frame_time <= MAX_FRAME_TIME:
        raise ArgumentError(
            f"a blend's frame time must be {MIN_FRAME_TIME:g} to {MAX_FRAME_TIME:g} s, got {frame_time!r}"
        )
    checked = [_checked_fraction(s) for s in fractions]
    plan = plan_blend(as_motion(first), as_motion(second), metric, joint_map=joint_map)
    return [_blend_one(plan, s, frames, frame_time) for s in checked]


def _checked_fraction(s: Fraction) -> Fraction:
    values = np.asarray(s, dtype=float)
    if values.ndim > 1 or values.size == 0 or not np.all(np.isfinite(values)) or np.any((values < 0) | (values > 1)):
        raise ArgumentError(f"a blend fraction must be a number or a 1-D array of numbers in [0, 1], got {s!r}")
    return float(values) if values.ndim == 0 else values


def _blend_one(plan: BlendPlan, fraction: Fraction, frames: int | None, frame_time: float | None) -> Motion:
    first = plan.first.motion
    if (
        isinstance(fraction, float)
        and fraction == 0.0
        and frames in (None, first.frame_count)
        and frame_time in (None, first.frame_time)
    ):
        return first  # the first motion itself, its channel values unchanged
    configuration = plan.first.configuration
    durations = first.duration, plan.second.motion.duration
    if isinstance(fraction, float):
        nodes = np.full(len(plan.theta), fraction)
        times = ((1 - fraction) * durations[0] + fraction * durations[1]) * (
            (1 - fraction) * plan.theta + fraction * plan.phi
        )
    else:
        samples = np.linspace(0.0, 1.0, len(fraction))
        nodes, times = _varying_timing(plan, lambda tau: np.interp(tau / tau[-1], samples, fraction))
    pieces = 0.5 * (nodes[:-1] + nodes[1:])[:, None]
    q = (1 - pieces) * plan.q_first + pieces * plan.q_second
    space, diagonal = configuration.space, configuration.diagonal
    start = space.geodesic(
        plan.first_on_path.frames(slice(0, 1)), plan.second_on_path.frames(slice(0, 1)), float(nodes[0])
    )
    curve = space.integrate(q * weighted_norm(q, diagonal)[:, None] * plan.lengths[:, None], start)
    step = first.frame_time if frame_time is None else frame_time
    if frames is None:
        check_frame_count(float(times[-1]) / step + 1, f"the blend at weight {np.max(fraction):g}")
    count = frames if frames is not None else max(round(float(times[-1]) / step) + 1, 2)
    # where both motions' time stands still (one pauses at s = 0 or 1), keep the time line strictly increasing
    lam = np.concatenate([[0.0], np.cumsum(plan.lengths)])
    shown = np.maximum.accumulate(times) + 1e-12 * lam
    position = np.interp(np.linspace(shown[0], shown[-1], count), shown, np.arange(len(shown), dtype=float))
    curve = space.sample(curve, position)
    node_index = np.arange(len(plan.theta), dtype=float)
    theta = np.interp(position, node_index, plan.theta) * (first.frame_count - 1)
    phi = np.interp(position, node_index, plan.phi) * (plan.second.motion.frame_count - 1)
    # what the curve may not fix (a bone's twist, for directions): the geodesic between both motions' rotations
    twists = so3.geodesic(
        first.sample(theta).rotations(),
        plan.second.motion.sample(phi).rotations(),
        np.interp(position, node_index, nodes)[:, None],
    )
    return configuration.to_motion(
        curve, first, frame_time=step, reference_frames=np.rint(theta), reference_rotations=twists
    )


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
