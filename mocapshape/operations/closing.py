"""Loop closing: project an open motion onto the closed curves by gradient flow on the SRV (docs/METHOD.md section 5).

With ``r(u)`` the end of the curve with SRV u started at the identity (so ``r = c(1) c(0)^-1``), the closure
error is ``phi(u) = 1/2 |log r(u)|^2`` over the closed factors, with the inner product of the metric
(:mod:`mocapshape.model.configuration`; by default rotations weigh 1, translations 1/L^2). Its L2 gradient is the seed's
``|u| a + <a, u/|u|> u`` with ``a = W^-1 (dphi/dstep)``; on SO(3) ``dphi/dstep_i = J_l(step_i)^T P_i^T log R``, P_i the
product of the later factors, which is exact for the discrete curve. Steps: ``2 phi / <grad phi, grad>`` (exact
for a linear isotropic residual; the minimum is 0), halved until Armijo's condition holds.

Footplants (``footplants=True``, the default): after closing, the input's planted feet are held still in the loop
and its feet put back at the input's heights and pitches (:mod:`mocapshape.feet.footplant`; the flow that closes the
rotations and the root's height lets feet float, sink and tilt). Near the seam (``SEAM_SECONDS`` at each end) the
closed motion is no longer the input, whose two ends need not be in one gait phase, so there every correction fades
to nothing: the seam is the closed curve's own, and the loop has no foot pop when it repeats.

Which frames (``window``): by default (``"auto"``) the loop window is found first
(:func:`~mocapshape.operations.looping.find_loop_window`: whole gait cycles, from a footstrike to a later footstrike
of the same foot, whose end continues best into its start; repetitions by self-similarity where there are no
contacts) and only that window is closed: a clip cut out of phase would otherwise have its whole end-to-start gap
spread over every frame. ``"whole"`` closes the whole clip.

What is closed (``root``): every joint rotation always, and for joints with position channels:
``"travel"`` (default) the vertical component only, so a walking loop walks on when repeated;
``"closed"`` the whole translation (a loop in place); ``"free"`` none. Factors the metric weighs 0 (excluded
joints) are left open, and as they were: they take no part in the SRV's speed, so they are the input's, frame for
frame.

Stopping: at the tolerance (converged), at ``max_iterations``, or when the flow stalls: when the largest closed gap
has not shrunk by ``STALL_FACTOR`` (to half) over the last ``STALL_ITERATIONS`` (20) iterations, or when no step
along the gradient lowers the error any more, as at the floating-point floor of a tolerance that cannot be reached
(``1e-300``; a converging flow shrinks the gap about fourfold every iteration). The best loop met (least largest gap) is
kept; a stop before the tolerance raises :class:`NotConvergedError` carrying it (the command line writes it, exit 1).

Public names: close, Closure, closure_errors, closure_error_and_gradient, ROOT_MODES, WINDOW_MODES, STALL_FACTOR,
STALL_ITERATIONS.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..easing import smoothstep
from ..errors import ArgumentError, MotionDataError, NotConvergedError, located
from ..feet.correction import Footplants
from ..feet.footskate import measure_feet
from ..feet.retimed import source_footplants
from ..geometry import so3
from ..geometry.manifold import Curve, ProductSpace
from ..geometry.srv import srv_inverse, srv_steps, srv_transform
from ..io.bvh import as_motion
from ..model.configuration import Configuration
from ..model.metric import Metric
from ..model.motion import Motion
from .looping import LoopWindow, find_loop_window, seam_cost, seam_report
from .pose import flexion_ranges, pose_change
from .prepared import configuration_for

ROOT_MODES = ("travel", "closed", "free")
WINDOW_MODES = ("auto", "whole")
STALL_ITERATIONS = 20  # the flow stalls when the largest gap has not shrunk by STALL_FACTOR over this many iterations
STALL_FACTOR = 0.5


def _closed_mask(configuration: Configuration, root: str, up: int) -> np.ndarray:
    """Which algebra coordinates are closed, shape (dimension,): translations by ``root``, every rotation, and only
    where the metric's weight is > 0."""
    masks = []
    for family in configuration.space.families:
        closed = np.ones((family.count, 3), bool)
        if family.translational and root != "closed":
            closed[:] = False
            if root == "travel":
                closed[:, up] = True
        masks.append(closed.ravel())
    return np.concatenate(masks) & (configuration.diagonal > 0)


def _per_factor(chosen: np.ndarray, ours: Curve, theirs: Curve, space: ProductSpace) -> Curve:
    """The curve whose factor k is ``ours``'s where ``chosen[k]`` (factors,) and ``theirs``'s elsewhere (one frame of
    either broadcasts over the other's frames)."""
    points, offset = [], 0
    for family, own, other in zip(space.families, ours.points, theirs.points):
        mask = chosen[offset : offset + family.count]
        offset += family.count
        points.append(np.where(mask.reshape((1, -1) + (1,) * (own.ndim - 2)), own, other))
    return Curve(tuple(points))


def _seam_midpoint(curve: Curve, space: ProductSpace, closed_factors: np.ndarray) -> Curve:
    """The loop's first frame: for every closed rotation or direction, halfway (on its geodesic) between the
    window's first and last frames, so closing splits the seam's gap between both ends of the loop instead of
    piling it on the last frame (each frame then moves at most about half the gap); translations and open factors
    start where the window does."""
    first, last = curve.frames(slice(0, 1)), curve.frames(slice(-1, None))
    rotational = np.concatenate([np.full(family.count, not family.translational) for family in space.families])
    return _per_factor(closed_factors & rotational, space.geodesic(first, last, 0.5), first, space)


def closure_errors(u: np.ndarray, start: Curve, space: ProductSpace, diagonal: np.ndarray) -> list[np.ndarray]:
    """End-to-start gaps of the curve with SRV u (N, dimension) from the one-frame curve ``start``, one array
    (count, 3) per family: translations in file units, rotation vectors in radians."""
    steps = srv_steps(u, diagonal)[1]
    return [
        family.end_gap(steps[:, columns].reshape(len(u), family.count, 3), points[0])
        for family, columns, points in zip(space.families, space.slices, start.points)
    ]


def closure_error_and_gradient(
    u: np.ndarray, start: Curve, space: ProductSpace, diagonal: np.ndarray, closed: np.ndarray
) -> tuple[float, np.ndarray]:
    """phi(u) and its Euclidean gradient d phi / d u, shape (N, dimension), closing the coordinates ``closed``.

    Each family gives phi and ``d phi / d steps`` (:meth:`~mocapshape.geometry.manifold.Rotations.closure`); the chain
    rule
    through ``step_i = u_i |u_i| / N`` gives ``d phi / d u_i = (|u_i| g_i + W u_i <u_i, g_i> / |u_i|) / N``.
    """
    n = len(u)
    norms, steps = srv_steps(u, diagonal)
    twice_phi, step_gradient = 0.0, np.empty_like(u)
    for family, columns, points in zip(space.families, space.slices, start.points):
        shape = (n, family.count, 3)
        _, part, gradient = family.closure(
            steps[:, columns].reshape(shape),
            points[0],
            diagonal[columns].reshape(shape[1:]),
            closed[columns].reshape(shape[1:]),
        )
        twice_phi += part
        step_gradient[:, columns] = gradient.reshape(n, -1)
    safe = np.where(norms > 0, norms, 1.0)
    along = np.einsum("nk,nk->n", u, step_gradient)
    gradient = (norms[:, None] * step_gradient + (diagonal * u) * (along / safe)[:, None]) / n
    return 0.5 * twice_phi, gradient


def _closed_rotations(rotations: np.ndarray) -> np.ndarray:
    """Rotations (frames, joints, 3, 3) ramped to end where they start: ``R_f exp(t_f log(R_last^T R_0))``,
    t_f = f / (frames - 1); the twist references of a loop on bone directions."""
    correction = so3.log(np.swapaxes(rotations[-1], -1, -2) @ rotations[0])
    ramp = np.linspace(0.0, 1.0, len(rotations))[:, None, None]
    return rotations @ so3.exp(ramp * correction)


def _line_search(evaluate, u: np.ndarray, direction: np.ndarray, phi: float, slope: float) -> tuple:
    """The step along ``-direction`` from u (``slope`` = <gradient, direction> > 0): the first of the steps
    ``2 phi / slope`` (which closes a linear, isotropic residual exactly), halved, that meets Armijo's condition
    ``phi(trial) <= phi - 1e-4 step slope``, or the last tried once the step is below 1e-12.
    Returns the trial point and ``evaluate``'s (phi, gradient) there."""
    step = 2 * phi / slope
    while True:
        trial = u - step * direction
        trial_phi, trial_gradient = evaluate(trial)
        if trial_phi <= phi - 1e-4 * step * slope or step < 1e-12:
            return trial, trial_phi, trial_gradient
        step *= 0.5


def _stopped_shrinking(gaps: list[float]) -> bool:
    """Whether the last of the largest gaps (one per iteration) is over ``STALL_FACTOR`` times the one
    ``STALL_ITERATIONS`` iterations before it (the stall rule of the module docstring)."""
    return len(gaps) > STALL_ITERATIONS and gaps[-1] > STALL_FACTOR * gaps[-1 - STALL_ITERATIONS]


SEAM_SECONDS = 0.35  # near the seam, a loop's feet pass from the input's targets to none


def _loop_footplants(loop: Motion, source: Motion) -> Footplants | None:
    """Footplants on ``loop`` from ``source``'s plants, foot heights and pitches, frame for frame, applied fully
    inside the clip and not at all at its two ends (see the module docstring); None when the skeleton has no feet."""
    frames = loop.frame_count
    index = np.arange(frames)
    return source_footplants(
        loop,
        source,
        np.arange(frames, dtype=float),  # the loop's frames are the input's, frame for frame
        target_weight=smoothstep(np.minimum(index, frames - 1 - index) * loop.frame_time / SEAM_SECONDS),
        free_ends=True,
    )


@dataclass(frozen=True)
class Closure:
    """The closed motion and how the flow went (:func:`close`).

    Attributes
    ----------
    motion : Motion
    iterations : int
    converged : bool
    errors_before, errors_after : dict of str to float
        End-to-start gap per factor: radians for rotations, file units for ``"<joint> position"`` (closed axes).
    relative_change : float
        ``||u - q0|| / ||q0||``: how far the SRV moved.
    phi_history : list of float
        The closure error phi after each iteration (the first is the input's).
    footplants : Footplants or None
        What footplant enforcement did (None when off, or when the skeleton has no feet).
    source : Motion or None
        The input frames closed (the loop window of the input; for the report's foot measurements).
    window : LoopWindow or None
        Which frames of the input were closed (:func:`~mocapshape.operations.looping.find_loop_window`).
    stalled : bool
        The flow stopped before the tolerance because the gap stopped shrinking (see the module docstring).
    gap_history : list of float
        The largest closed gap after each iteration (the first is the input's), in the tolerance's units: what the
        stall rule watches.
    """

    motion: Motion
    iterations: int
    converged: bool
    errors_before: dict[str, float]
    errors_after: dict[str, float]
    relative_change: float
    phi_history: list[float]
    footplants: Footplants | None = None
    source: Motion | None = None
    window: LoopWindow | None = None
    stalled: bool = False
    gap_history: list[float] = field(default_factory=list)

    def loop_report(self) -> dict[str, Any] | None:
        """The window (file frames and seconds), the seam before and after, and the pose change of the loop from
        the input frames it comes from (degrees); None without an input."""
        if self.source is None:
            return None
        seam = seam_report(self.motion, self.source, keep_last=self.motion.frame_count == self.source.frame_count)
        rotations = [v for k, v in self.errors_after.items() if "position" not in k]
        seam["gap_after_max_degrees"] = float(np.degrees(max(rotations))) if rotations else 0.0
        window = self.window or LoopWindow(0, self.source.frame_count, "whole", 0.0, 0.0)
        input_first_frame = self.source.first_frame - window.start  # the file frame of the input's frame 0
        return {
            "window": window.to_dict(self.source.frame_time, input_first_frame),
            "seam": seam,
            "pose_change": pose_change(self.motion, self.source[: self.motion.frame_count]).to_dict(),
            "flexion_degrees": {"output": flexion_ranges(self.motion), "input": flexion_ranges(self.source)},
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary of the closing; frames of the loop window are file frames."""
        return {
            **(self.loop_report() or {}),
            "iterations": self.iterations,
            "converged": self.converged,
            "relative_change": self.relative_change,
            "max_rotation_error_before": max(v for k, v in self.errors_before.items() if "position" not in k),
            "max_rotation_error_after": max(v for k, v in self.errors_after.items() if "position" not in k),
            "closure_error_before": self.errors_before,
            "closure_error_after": self.errors_after,
            "phi_history": self.phi_history,
            "gap_history": self.gap_history,
            "units": "radians for rotations and bone directions, body heights for '<joint> position' (closed axes)",
            "footplants": self.footplants.to_dict() if self.footplants is not None else None,
            "feet": self.feet(),
            **({"stalled": True} if self.stalled else {}),
        }

    report = to_dict  # the former name

    def __repr__(self) -> str:
        return (
            f"Closure({self.motion.frame_count} frames, converged={self.converged}, iterations={self.iterations}, "
            f"relative_change={self.relative_change:.3g})"
        )

    def feet(self) -> dict[str, Any] | None:
        """Foot-skate, penetration and contact time of the input and of the loop (against the input's floor);
        None without an input or without feet."""
        if self.source is None:
            return None
        try:
            before = measure_feet(self.source)
            return {"input": before.to_dict(), "output": measure_feet(self.motion, before.floor).to_dict()}
        except MotionDataError:
            return None


def close(
    motion: Motion | str | Path,
    metric: Metric | None = None,
    *,
    root: str = "travel",
    up: int | None = None,
    tolerance: float = 1e-7,
    max_iterations: int = 2000,
    keep_last: bool = False,
    footplants: bool = True,
    window: str = "auto",
) -> Closure:
    """Close ``motion`` into a loop by gradient flow on its SRV.

    Parameters
    ----------
    motion : Motion or path
    metric : Metric, optional
        The geometry closed and the inner product of the flow (joint weights, translation weight; excluded joints
        stay open); default joint rotations (``Metric(geometry="rotations")``).
    root : {"travel", "closed", "free"}
        What is closed of joints with position channels (see the module docstring).
    up : int, optional
        Up axis (0 X, 1 Y, 2 Z) for "travel"; default ``motion.up_axis()``.
    tolerance : float
        Stop when every closed joint's rotation gap is at most this (radians) and every closed translation gap at
        most ``tolerance`` body heights.
    max_iterations : int
    keep_last : bool
        Keep the last frame (equal to the first on closed factors); by default it is dropped, so that playing the
        frames in a loop repeats no pose.
    footplants : bool
        Hold the input's planted feet still in the loop (see the module docstring); False leaves the closed curve
        as the flow made it.
    window : {"auto", "whole"}
        "auto" closes the loop window found by :func:`~mocapshape.operations.looping.find_loop_window` (whole gait
        cycles, or repetitions, of least seam cost; the whole clip when none is found); "whole" closes every frame
        (slice the motion first for a window of your own).

    Returns
    -------
    Closure

    Raises
    ------
    NotConvergedError
        When the tolerance is not reached in ``max_iterations``; its ``result`` is the Closure reached.

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_12_01_walk.bvh")[1:]
    >>> loop = mocapshape.close(walk)
    >>> loop.converged and loop.window.method
    'contacts'
    >>> whole = mocapshape.close(walk, window="whole")
    >>> whole.motion.frame_count == walk.frame_count - 1
    True
    """
    motion = as_motion(motion)
    if window not in WINDOW_MODES:
        raise ArgumentError(f"window must be one of {', '.join(WINDOW_MODES)}, got {window!r}")
    if root not in ROOT_MODES:
        raise ArgumentError(f"root must be one of {', '.join(ROOT_MODES)}, got {root!r}")
    if up is not None and up not in (0, 1, 2):
        raise ArgumentError(f"up must be 0, 1 or 2 (X, Y, Z), got {up!r}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ArgumentError(f"tolerance must be a positive number of radians, got {tolerance!r}")
    if motion.frame_count < 3:
        raise MotionDataError(
            f"{located(motion.source)}closing a loop needs at least 3 frames, has {motion.frame_count}"
        )
    if window == "auto":
        chosen = find_loop_window(motion)
    else:
        cost = seam_cost(motion, 0, motion.frame_count - 1)
        chosen = LoopWindow(0, motion.frame_count, "whole", cost, cost, 1, reason="the whole clip, as asked")
    motion = motion[chosen.start : chosen.stop]
    configuration = configuration_for(motion, metric or Metric(geometry="rotations"))
    curve = configuration.curve(motion)
    space, diagonal = configuration.space, configuration.diagonal
    with np.errstate(all="ignore"):
        q0 = srv_transform(curve, space, diagonal)
    if not np.all(np.isfinite(q0)):
        raise MotionDataError(
            f"{located(motion.source)}position values too large to compute with (velocities overflow)"
        )
    if not any(family.kind != "R3" and family.count for family in space.families):
        raise MotionDataError(
            f"{located(motion.source)}nothing to close with geometry {configuration.metric.geometry!r}: the skeleton "
            "has no bone of non-zero length (close joint rotations instead)"
        )
    closed = _closed_mask(configuration, root, motion.up_axis() if up is None else up)
    closed_factors = closed.reshape(-1, 3).any(axis=1)
    start = curve.frames(slice(0, 1))
    metric_inverse = np.divide(1.0, diagonal, out=np.zeros_like(diagonal), where=diagonal > 0)

    def gaps(u):
        """Each factor's gap (factors,): the norm of its closed coordinates' gap."""
        vectors = np.concatenate([gap.reshape(-1) for gap in closure_errors(u, start, space, diagonal)])
        translation = np.concatenate([np.full(3 * f.count, f.translational) for f in space.families])
        vectors = np.where(translation & ~closed, 0.0, vectors)  # open translation axes are not gaps
        return np.linalg.norm(vectors.reshape(-1, 3), axis=1)

    def largest(u) -> float:
        """The largest closed gap, in units of the tolerance's (radians, body heights)."""
        closed_gaps = gaps(u)[closed_factors]  # rotations and directions in radians, translations in body heights
        return float(closed_gaps.max()) if closed_gaps.size else 0.0

    def done(u):
        return largest(u) <= tolerance

    u = q0.copy()
    if not done(u):  # an open loop starts halfway across its seam (a closed one is left as it is)
        start = _seam_midpoint(curve, space, np.asarray(closed_factors))

    def evaluate(u):
        return closure_error_and_gradient(u, start, space, diagonal, closed)

    phi, euclidean = evaluate(u)
    history, iterations, stalled = [float(phi)], 0, False
    worst = largest(u)
    worst_history, best = [worst], (worst, u)
    while worst > tolerance and iterations < max_iterations:
        direction = len(u) * metric_inverse * euclidean  # the L2 gradient
        slope = float(np.sum(euclidean * direction))
        if slope <= 0:  # the gradient vanishes above the tolerance: no step can lower the error
            stalled = True
            break
        trial, trial_phi, trial_euclidean = _line_search(evaluate, u, direction, phi, slope)
        if not trial_phi < phi:  # no step along the gradient lowers the error: the flow cannot go on
            stalled = True
            break
        u, phi, euclidean = trial, trial_phi, trial_euclidean
        history.append(float(phi))
        iterations += 1
        worst = largest(u)
        worst_history.append(worst)
        if worst < best[0]:
            best = (worst, u)
        if _stopped_shrinking(worst_history):
            stalled = worst > tolerance
            break
    u = best[1]  # the last iterate when converged (the first within the tolerance), else the least gap met
    # factors the metric weighs 0 take no part in the SRV's speed, so the flow would rescale their steps: they are
    # the input's, frame for frame
    weighted = diagonal.reshape(-1, 3).max(axis=1) > 0
    curve = _per_factor(weighted, srv_inverse(u, start, space, diagonal), curve, space)
    twists = _closed_rotations(motion.rotations())
    if not keep_last:
        curve, twists = curve.frames(slice(0, -1)), twists[:-1]
    closed_motion = configuration.to_motion(
        curve, motion, reference_frames=np.arange(curve.frame_count), reference_rotations=twists
    )
    enforced = _loop_footplants(closed_motion, motion) if footplants else None
    if enforced is not None:
        closed_motion = enforced.motion

    input_gaps = gaps(q0)

    def named(values):
        return {name: float(v) for name, v in zip(space.names, values)}

    before, after = named(input_gaps), named(np.where(weighted, gaps(u), input_gaps))  # unweighted: the input's

    moved, size = np.linalg.norm(np.sqrt(diagonal) * (u - q0)), np.linalg.norm(np.sqrt(diagonal) * q0)
    change = float(moved / max(float(size), 1e-300))
    result = Closure(
        closed_motion, iterations, bool(done(u)), before, after, change, history, enforced, motion, chosen, stalled,
        worst_history,
    )  # fmt: skip
    if stalled:
        raise NotConvergedError(
            f"{located(motion.source)}closing stalled above the tolerance {tolerance:g} rad after {iterations} "
            f"iterations: the largest gap, {best[0]:.3g}, stopped shrinking (by {STALL_FACTOR:g} over "
            f"{STALL_ITERATIONS} iterations, or at all along the gradient); the loop of least gap is kept",
            result,
        )
    if not result.converged:
        raise NotConvergedError(
            f"{located(motion.source)}closing did not reach the tolerance {tolerance:g} rad in {iterations} iterations",
            result,
        )
    return result
