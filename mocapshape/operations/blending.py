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

The plan is :mod:`.blend_plan`, the footplants :mod:`.blend_feet`, the results and report :mod:`.blend_results`
and the varying fractions :mod:`.transitions`.

Public names: blend, blend_series, blend_with_plan, BlendOptions.
"""

from collections.abc import Callable, Iterable
from dataclasses import replace
from pathlib import Path
from typing import TypedDict, Unpack

import numpy as np

from ..errors import ArgumentError, MotionDataError
from ..feet.landmarks import LandmarkSpec
from ..geometry import so3
from ..geometry.manifold import Curve
from ..geometry.srv import srv_inverse_on_grid
from ..io.bvh import as_motion
from ..limits import MAX_FRAME_TIME, MIN_FRAME_TIME, check_frame_count
from ..memory import BLEND_BYTES, check_memory
from ..model.configuration import body_root
from ..model.metric import Metric
from ..model.motion import Motion
from .blend_feet import blend_footplants
from .blend_plan import BlendPlan, plan_blend, same_motion
from .blend_results import BlendResult, BlendSeries
from .comparison import JointMap
from .transitions import Fraction, Transition, checked_fraction


class BlendOptions(TypedDict, total=False):
    """The keyword arguments of :func:`blend`, which it passes on to :func:`blend_series` (documented in
    ``blend``; the defaults are ``blend_series``'s)."""

    frames: int | None
    frame_time: float | None
    joint_map: JointMap
    common_joints: bool
    landmarks: LandmarkSpec
    footplants: bool


def blend(
    first: Motion | str | Path,
    second: Motion | str | Path,
    s: Fraction = 0.5,
    metric: Metric | None = None,
    **options: Unpack[BlendOptions],
) -> BlendResult:
    """The blend a fraction ``s`` of the way from ``first`` to ``second`` on the elastic SRV geodesic.

    Parameters
    ----------
    first, second : Motion or path
        Motions whose joints correspond; the result has the first one's skeleton, channel orders and frame time.
    s : float, ndarray of shape (samples,), Transition or WeightCurve
        The fraction in [0, 1] (0 gives ``first``, 1 ``second`` retimed); or fractions sampled uniformly over the
        blend's time line from its first frame to its last (interpolated linearly in between); or a function of
        the blend's time in seconds (:class:`~.transitions.Transition`, in seconds or frames of the blend: play
        ``first``, move into ``second``, play ``second``; or a :class:`~.transitions.WeightCurve`).
    metric : Metric, optional
        The geometry blended and how the warp is found; default ``BLEND_METRIC`` (joint rotations, the other
        fields as ``Metric()``); ``align=False`` gives the plain geodesic.
    **options : BlendOptions
        The keywords below.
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
    landmarks : "auto", "contacts", sequence of (file frame of first, file frame of second), or None
        Frame pairs the warp passes through (:mod:`mocapshape.feet.landmarks`); "auto" pairs both motions' footstrikes
        when both show some (else none); None pins nothing.
    footplants : bool
        Hold the blend's planted feet still and on the floor (:mod:`mocapshape.feet.footplant`); False gives the plain
        SRV blend.

    Returns
    -------
    BlendResult
        ``.motion`` is the blend; ``.to_dict()`` its report (landmarks, feet of inputs and output, footplants,
        pose change against both inputs); ``.warnings`` what the caller should hear.

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:300]
    >>> hop = mocapshape.read("data/fixtures/cmu_131_03_hop.bvh")[1:300]
    >>> half = mocapshape.blend(walk, hop, 0.5).motion
    >>> half.skeleton is walk.skeleton and half.frame_time == walk.frame_time
    True
    """
    return blend_series(first, second, [s], metric, **options)[0]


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
) -> BlendSeries:
    """One blend per fraction (see :func:`blend`), sharing the alignment; ``.to_dict(outputs)`` is their report."""
    _check_timing(frames, frame_time)
    checked = [checked_fraction(s) for s in fractions]
    first, second = as_motion(first), as_motion(second)
    plan = plan_blend(first, second, metric, joint_map=joint_map, common_joints=common_joints, landmarks=landmarks)
    return BlendSeries(
        plan,
        tuple(blend_with_plan(plan, s, frames=frames, frame_time=frame_time, footplants=footplants) for s in checked),
    )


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


def blend_with_plan(
    plan: BlendPlan,
    fraction: Fraction,
    *,
    frames: int | None = None,
    frame_time: float | None = None,
    footplants: bool = True,
) -> BlendResult:
    """The blend at ``fraction`` of a plan (see :func:`blend`), with what footplant enforcement did and the plan."""
    fraction = checked_fraction(fraction)
    _check_timing(frames, frame_time)
    if isinstance(fraction, Transition):
        fraction = fraction.in_seconds(plan.first.motion.frame_time if frame_time is None else frame_time)
    result = _blend_at(plan, fraction, frames, frame_time, footplants)
    return replace(result, plan=plan, warnings=_unfinished(fraction, result))


def _unfinished(fraction: Fraction, result: BlendResult) -> tuple[str, ...]:
    """A warning when a transition's blend ends before it reaches the second motion."""
    if not isinstance(fraction, Transition) or result.fractions.max() >= 1.0:
        return ()
    end = (result.motion.frame_count - 1) * result.motion.frame_time
    return (
        f"the blend ends at {end:.3g} s, before the transition ({fraction.start:.3g} s + {fraction.length:.3g} s) "
        f"reaches SECOND (weight {result.fractions.max():.3g} at the end)",
    )


def _blend_at(
    plan: BlendPlan, fraction: Fraction, frames: int | None, frame_time: float | None, footplants: bool
) -> BlendResult:
    first = plan.first.motion
    floors = [c.floor if c is not None else 0.0 for c in plan.contacts]
    second = plan.second.motion
    same = same_motion(first, second)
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
    joints = first.skeleton.joint_count
    check_memory(
        float(count) * joints * BLEND_BYTES,
        f"the blend of {joints} joints over {count:,} frames",
        by_option=frames is not None or frame_time is not None,
    )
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
        enforced = blend_footplants(plan, motion, nodes, position, theta, phi, shown_fraction, floor)
    return BlendResult(enforced.motion if enforced else motion, fraction, enforced, floor, shown_fraction, theta, phi)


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
        # the gap at the window's end is spread by the ease; the second motion is put where the transition lands
        # (the root's horizontal place: kept, not spread), so its frames after the window follow on from it
        gap = family.correction(blended[high], b[high])
        names = configuration.space.names[columns.start // 3 : columns.stop // 3]
        keep = np.zeros_like(gap)
        for k, name in enumerate(names):
            if name == f"{carrier} position":
                keep[k] = gap[k]
                keep[k, configuration.up] = 0.0
        result = family.corrected(blended, gap - keep, ease)
        result[high:] = family.moved(b[high:], keep)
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
