"""Elastic blending: points on the SRV geodesic between two motions (METHOD.md section 4, the seed's eq. 5).

``alpha(s) = R^-1((1 - s) R(c0) + s R(c1 o phi*))`` with phi* the optimal warp of c1 onto c0 (identity when
alignment is off), started at the group geodesic ``exp(s log(c1(0) c0(0)^-1)) c0(0)``. The SRVs live on c0's frame
grid subdivided r times (each frame interval split in r), with r just large enough that the grid is at least as fine
as c1's frames where phi* runs fastest: so no frame of c1 is lost, and c0 is unchanged (a piecewise geodesic curve is
the same curve on a finer grid).

Timing rule (a design choice, as in registration-curve blending): the timing is interpolated too. The pose the
blend has at c0's parameter theta is shown at ``(1 - s) theta + s phi*(theta)`` of the blend's own time line, and
the duration is ``(1 - s) T0 + s T1`` seconds. The frame time is c0's unless given; the frame count is
``round(duration / frame_time) + 1`` unless given. So weight 0 gives c0 exactly, and weight 1 gives c1 with its own
timing, resampled to the blend's frames (c1's duration at c0's frame rate).

Public names: blend_series, BlendPlan, plan_blend.
"""

from dataclasses import dataclass

import numpy as np

from . import so3
from .analysis import MotionCurve, Settings, check_same_skeleton, motion_curve
from .elastic import Warp, elastic_distance
from .errors import MotionDataError
from .groupcurve import GroupCurve, sample
from .motion import Motion
from .srv import srv_inverse, srv_transform


MAX_SUBDIVISION = 8


@dataclass(frozen=True, eq=False)
class BlendPlan:
    """What every weight of a blend shares: both curves and SRVs on the (subdivided) grid, and the warp used."""

    first: MotionCurve
    second: Motion
    first_fine: GroupCurve
    q_first_fine: np.ndarray
    second_on_first: GroupCurve
    q_second_on_first: np.ndarray
    warp: Warp
    subdivision: int


def plan_blend(first: Motion, second: Motion, settings: Settings) -> BlendPlan:
    """Prepare blends of ``first`` and ``second``: SRVs, and the optimal warp of the second onto the first."""
    check_same_skeleton(first, second)
    a = motion_curve(first, settings)
    b = motion_curve(second, settings, skeleton=first.skeleton)
    warp = elastic_distance(a.q, b.q, a.coordinate_weights, max_step=settings.max_step,
                            coarse_to_fine=settings.coarse_to_fine, band=settings.band).warp if settings.align \
        else Warp.identity()
    pieces = first.frame_count - 1
    fastest = float(np.max(np.diff(warp.phi) / np.maximum(np.diff(warp.t), 1e-300)))
    subdivision = int(np.clip(np.ceil(fastest * (second.frame_count - 1) / pieces), 1, MAX_SUBDIVISION))
    fine = np.arange(pieces * subdivision + 1) / (pieces * subdivision)
    first_fine = sample(a.curve, fine * pieces)
    on_first = sample(b.curve, warp(fine) * (second.frame_count - 1))
    return BlendPlan(a, second, first_fine, np.repeat(a.q, subdivision, axis=0), on_first,
                     srv_transform(on_first, a.coordinate_weights), warp, subdivision)


def blend_series(first: Motion, second: Motion, weights, settings: Settings = Settings(), *,
                 frames: int | None = None, frame_time: float | None = None) -> list[Motion]:
    """One blended motion per weight s (0 gives ``first``, 1 ``second`` retimed onto it); see the module docstring."""
    if frames is not None and frames < 2:
        raise MotionDataError("a blend needs at least 2 frames")
    plan = plan_blend(first, second, settings)
    return [_blend_one(plan, float(s), frames, frame_time) for s in weights]


def _blend_one(plan: BlendPlan, weight: float, frames: int | None, frame_time: float | None) -> Motion:
    first = plan.first.motion
    a, b = plan.first_fine, plan.second_on_first
    q = (1 - weight) * plan.q_first_fine + weight * plan.q_second_on_first
    start = GroupCurve(a.positions[:1] + weight * (b.positions[:1] - a.positions[:1]),
                       so3.geodesic(a.rotations[:1], b.rotations[:1], weight))
    curve = srv_inverse(q, start, plan.first.coordinate_weights)
    step = first.frame_time if frame_time is None else frame_time
    duration = (1 - weight) * first.duration + weight * plan.second.duration
    count = frames if frames is not None else max(int(round(duration / step)) + 1, 2)
    theta = np.arange(curve.frame_count) / (curve.frame_count - 1)
    shown_at = (1 - weight) * theta + weight * plan.warp(theta)  # strictly increasing: warp slopes are positive
    output_times = np.linspace(0, 1, count)
    parameters = np.interp(output_times, shown_at, theta)
    curve = sample(curve, parameters * (curve.frame_count - 1))
    return first.with_pose(curve.positions, curve.rotations, frame_time=step,
                           reference_frames=np.rint(parameters * (first.frame_count - 1)))
