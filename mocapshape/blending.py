"""Elastic blending: points on the SRV geodesic between two motions (METHOD.md section 4, the seed's eq. 5).

``alpha(s) = R^-1((1 - s) R(c0) + s R(c1 o phi*))`` with phi* the optimal warp of c1 onto c0 (the identity when the
metric does not align), started at the group geodesic between the start poses. The SRVs live on c0's frame grid
subdivided r times (each frame interval split in r), with r just large enough that the grid is at least as fine as
c1's frames where phi* runs fastest: so no frame of c1 is lost, and c0 is unchanged (a piecewise geodesic curve is
the same curve on a finer grid).

The fraction s is a float, or varies over the blend's time line (a transition from c0 into c1).

Timing rule (a design choice, as in registration-curve blending): the timing is interpolated too. For a constant
s, the pose the blend has at c0's parameter theta is shown at ``(1 - s) theta + s phi*(theta)`` of the blend's own
time line, and the duration is ``(1 - s) T0 + s T1`` seconds. A varying s(theta) generalizes this by its rate:
``dtau/dtheta = ((1 - s) T0 + s T1)((1 - s) + s phi*')`` seconds per unit of theta, which is the constant rule
where s is constant. The frame time is c0's unless given; the frame count is ``round(duration / frame_time) + 1``
unless given. So s = 0 gives c0 exactly, and s = 1 gives c1 with its own timing, resampled to the blend's frames.

Public names: blend, blend_series, BlendPlan, plan_blend.
"""

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .bvh import as_motion
from .comparison import compare_srvs, prepare_pair
from .configuration import PreparedMotion
from .elastic import Warp
from .errors import ArgumentError, MotionDataError
from .manifold import Curve
from .metric import Metric
from .motion import Motion
from .srv import srv_inverse, srv_transform

MAX_SUBDIVISION = 8
Fraction = float | np.ndarray


@dataclass(frozen=True, eq=False)
class BlendPlan:
    """What every fraction of a blend shares: both curves and SRVs on the (subdivided) grid, and the warp used."""

    first: PreparedMotion
    second: PreparedMotion
    first_fine: Curve
    q_first_fine: np.ndarray
    second_on_first: Curve
    q_second_on_first: np.ndarray
    warp: Warp
    subdivision: int


def plan_blend(first: Motion, second: Motion, metric: Metric | None = None) -> BlendPlan:
    """Prepare blends of ``first`` and ``second``: SRVs, and the optimal warp of the second onto the first."""
    a, b = prepare_pair(first, second, metric)
    configuration = a.configuration
    space, diagonal = configuration.space, configuration.diagonal
    warp = compare_srvs(a.q, b.q, diagonal, configuration.metric, both_directions=False).forward.warp
    pieces = first.frame_count - 1
    fastest = float(np.max(np.diff(warp.phi) / np.maximum(np.diff(warp.t), 1e-300)))
    subdivision = int(np.clip(np.ceil(fastest * (second.frame_count - 1) / pieces), 1, MAX_SUBDIVISION))
    fine = np.arange(pieces * subdivision + 1) / (pieces * subdivision)
    first_fine = space.sample(a.curve, fine * pieces)
    on_first = space.sample(b.curve, warp(fine) * (second.frame_count - 1))
    return BlendPlan(
        a,
        b,
        first_fine,
        np.repeat(a.q, subdivision, axis=0),
        on_first,
        srv_transform(on_first, space, diagonal),
        warp,
        subdivision,
    )


def blend(
    first: Motion | str | Path,
    second: Motion | str | Path,
    s: Fraction = 0.5,
    metric: Metric | None = None,
    *,
    frames: int | None = None,
    frame_time: float | None = None,
) -> Motion:
    """The motion a fraction ``s`` of the way from ``first`` to ``second`` on the elastic SRV geodesic.

    Parameters
    ----------
    first, second : Motion or path
        Motions of one skeleton; the result has the first one's skeleton, channel orders and frame time.
    s : float or ndarray, shape (samples,)
        The fraction in [0, 1] (0 gives ``first``, 1 ``second`` retimed), or fractions sampled uniformly over the
        blend's time line from its first frame to its last (interpolated linearly in between), for a blend that
        varies over time.
    metric : Metric, optional
        How the warp is found (``Metric(align=False)``: the plain geodesic).
    frames : int, optional
        Frame count of the result (default from the interpolated duration).
    frame_time : float, optional
        Seconds per frame of the result (default ``first``'s).

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:300]
    >>> hop = mocapshape.read("data/fixtures/cmu_131_03_hop.bvh")[1:300]
    >>> half = mocapshape.blend(walk, hop, 0.5)
    >>> half.skeleton is walk.skeleton and half.frame_time == walk.frame_time
    True
    """
    return blend_series(first, second, [s], metric, frames=frames, frame_time=frame_time)[0]


def blend_series(
    first: Motion | str | Path,
    second: Motion | str | Path,
    fractions: Iterable[Fraction],
    metric: Metric | None = None,
    *,
    frames: int | None = None,
    frame_time: float | None = None,
) -> list[Motion]:
    """One blend per fraction (see :func:`blend`), sharing the alignment."""
    if frames is not None and frames < 2:
        raise MotionDataError("a blend needs at least 2 frames")
    checked = [_checked_fraction(s) for s in fractions]
    plan = plan_blend(as_motion(first), as_motion(second), metric)
    return [_blend_one(plan, s, frames, frame_time) for s in checked]


def _checked_fraction(s: Fraction) -> Fraction:
    values = np.asarray(s, dtype=float)
    if values.ndim > 1 or values.size == 0 or not np.all(np.isfinite(values)) or np.any((values < 0) | (values > 1)):
        raise ArgumentError(f"a blend fraction must be a number or a 1-D array of numbers in [0, 1], got {s!r}")
    return float(values) if values.ndim == 0 else values


def _blend_one(plan: BlendPlan, fraction: Fraction, frames: int | None, frame_time: float | None) -> Motion:
    first = plan.first.motion
    configuration = plan.first.configuration
    theta = np.arange(plan.first_fine.frame_count) / (plan.first_fine.frame_count - 1)
    if isinstance(fraction, float):
        duration = (1 - fraction) * first.duration + fraction * plan.second.motion.duration
        node_fractions = np.full(len(theta), fraction)
        shown_at = (1 - fraction) * theta + fraction * plan.warp(theta)  # strictly increasing: warp slopes > 0
    else:
        samples = np.linspace(0.0, 1.0, len(fraction))
        node_fractions, times = _varying_timing(plan, theta, lambda tau: np.interp(tau / tau[-1], samples, fraction))
        duration, shown_at = float(times[-1]), times / times[-1]
    piece_fractions = 0.5 * (node_fractions[:-1] + node_fractions[1:])[:, None]
    q = (1 - piece_fractions) * plan.q_first_fine + piece_fractions * plan.q_second_on_first
    space, diagonal = configuration.space, configuration.diagonal
    start = space.geodesic(
        plan.first_fine.frames(slice(0, 1)), plan.second_on_first.frames(slice(0, 1)), float(node_fractions[0])
    )
    curve = srv_inverse(q, start, space, diagonal)
    step = first.frame_time if frame_time is None else frame_time
    count = frames if frames is not None else max(round(duration / step) + 1, 2)
    parameters = np.interp(np.linspace(0, 1, count), shown_at, theta)
    curve = space.sample(curve, parameters * (curve.frame_count - 1))
    positions, rotations = configuration.pose(curve)
    return first.with_pose(
        positions, rotations, frame_time=step, reference_frames=np.rint(parameters * (first.frame_count - 1))
    )


def _varying_timing(
    plan: BlendPlan, theta: np.ndarray, fraction_at: Callable[[np.ndarray], np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Fractions and blend times (seconds) at the fine nodes ``theta`` for fractions given over the blend's time.

    The time line depends on the fractions (through the timing rate) and the fractions on the time line, so the
    pair is found by fixed-point iteration from the first motion's own timing.
    """
    durations = plan.first.motion.duration, plan.second.motion.duration
    d_theta, d_phi = np.diff(theta), np.diff(plan.warp(theta))
    times = durations[0] * theta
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
