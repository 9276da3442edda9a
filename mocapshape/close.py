"""Loop closing: project an open motion onto the closed curves by gradient flow on the SRV (METHOD.md section 5).

With ``r(u)`` the end of the curve with SRV u started at the identity (so ``r = c(1) c(0)^-1``), the closure
error is ``phi(u) = 1/2 |log r(u)|^2`` over the closed factors, with the inner product of
:mod:`mocapshape.analysis` (rotations weight 1, translations 1/L^2). Its L2 gradient is the seed's
``|u| a + <a, u/|u|> u`` with ``a = W^-1 (dphi/dstep)``; on SO(3) ``dphi/dstep_i = J_l(step_i)^T P_i^T log R``, P_i the
product of the later factors, which is exact for the discrete curve. Steps: ``2 phi / <grad phi, grad>`` (exact
for a linear isotropic residual; the minimum is 0), halved until Armijo's condition holds.

What is closed (``root``): every joint rotation always, and for joints with position channels:
``"travel"`` (default) the vertical component only, so a walking loop walks on when repeated;
``"closed"`` the whole translation (a loop in place); ``"free"`` none.

Public names: close_loop, CloseResult, closure_errors, closure_error_and_gradient, ROOT_MODES.
"""

from dataclasses import dataclass

import numpy as np

from . import so3
from .analysis import Settings, factor_names, motion_curve
from .errors import MotionDataError
from .groupcurve import cumulative_product
from .motion import Motion
from .srv import srv_inverse, weighted_norm

ROOT_MODES = ("travel", "closed", "free")


def _closed_mask(skeleton, root: str, up: int) -> np.ndarray:
    """Which algebra coordinates are closed, shape (3P + 3J,)."""
    if root not in ROOT_MODES:
        raise ValueError(f"root must be one of {ROOT_MODES}, got {root!r}")
    translation = np.zeros((len(skeleton.position_joints), 3), bool)
    if root == "closed":
        translation[:] = True
    elif root == "travel":
        translation[:, up] = True
    return np.concatenate([translation.ravel(), np.ones(3 * len(skeleton.rotation_joints), bool)])


def _left_jacobian_transpose_apply(rotvec: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``J_l(x)^T v = v - b x^ v + c x^ x^ v`` with b = (1 - cos t)/t^2, c = (t - sin t)/t^3, batched (..., 3)."""
    theta2 = np.einsum("...i,...i->...", rotvec, rotvec)
    theta = np.sqrt(theta2)
    small = theta2 < 1e-8
    safe = np.where(small, 1.0, theta)
    b = np.where(small, 0.5 - theta2 / 24, (1 - np.cos(safe)) / safe ** 2)
    c = np.where(small, 1 / 6 - theta2 / 120, (safe - np.sin(safe)) / safe ** 3)
    cross = np.cross(rotvec, vectors)
    return vectors - b[..., None] * cross + c[..., None] * np.cross(rotvec, cross)


def closure_errors(u: np.ndarray, weights: np.ndarray, position_count: int) -> tuple[np.ndarray, np.ndarray]:
    """End-to-start gaps of the curve with SRV u: translations (P, 3) file units, rotation vectors (J, 3) radians."""
    steps = u * weighted_norm(u, weights)[:, None] / len(u)
    split = 3 * position_count
    translation = steps[:, :split].sum(axis=0).reshape(position_count, 3)
    factors = so3.exp(steps[:, split:].reshape(len(u), -1, 3))
    return translation, so3.log(cumulative_product(factors)[-1])


def closure_error_and_gradient(u, weights, position_count, closed):
    """phi(u) and its Euclidean gradient d phi / d u, shape (N, d), for the closed coordinates ``closed`` (d,)."""
    n = len(u)
    norms = weighted_norm(u, weights)
    steps = u * norms[:, None] / n
    split = 3 * position_count
    # translations: phi_p = 1/2 w |sum of steps|^2 over closed coordinates
    gap_translation = np.where(closed[:split], steps[:, :split].sum(axis=0), 0.0)
    # rotations: R = E_{N-1} ... E_0; suffix products S_i = E_{N-1} ... E_{i+1}, from a prefix scan of transposes
    rotation_steps = steps[:, split:].reshape(n, -1, 3)
    factors = so3.exp(rotation_steps)
    total = cumulative_product(factors)[-1]
    gap_rotation = so3.log(total)  # (J, 3)
    reversed_transposes = np.swapaxes(factors[::-1], -1, -2)
    suffix_transposed = cumulative_product(reversed_transposes)  # [k] = (E_{N-1} ... E_{N-1-k})^T
    suffix = np.concatenate([suffix_transposed[:n - 1][::-1], np.broadcast_to(np.eye(3), (1,) + total.shape)])
    pulled_back = np.einsum("njab,jb->nja", suffix, gap_rotation)  # S_i^T log R (suffix holds S_i^T)
    rotation_weights = weights[split:].reshape(-1, 3)
    step_gradient = np.empty_like(u)
    step_gradient[:, :split] = weights[:split] * gap_translation
    step_gradient[:, split:] = (rotation_weights * _left_jacobian_transpose_apply(rotation_steps, pulled_back)
                                ).reshape(n, -1)
    phi = 0.5 * (np.sum(weights[:split] * gap_translation ** 2) + np.sum(rotation_weights * gap_rotation ** 2))
    # chain rule through step_i = u_i |u_i| / N
    safe = np.where(norms > 0, norms, 1.0)
    along = np.einsum("nk,nk->n", u, step_gradient)
    gradient = (norms[:, None] * step_gradient + (weights * u) * (along / safe)[:, None]) / n
    return phi, gradient


@dataclass(frozen=True)
class CloseResult:
    """The closed motion and how the flow went."""

    motion: Motion
    iterations: int
    converged: bool
    errors_before: dict
    errors_after: dict
    relative_change: float
    phi_history: list

    def report(self) -> dict:
        return {"iterations": self.iterations, "converged": self.converged,
                "relative_change": self.relative_change,
                "max_rotation_error_before": max(v for k, v in self.errors_before.items() if "position" not in k),
                "max_rotation_error_after": max(v for k, v in self.errors_after.items() if "position" not in k),
                "closure_error_before": self.errors_before, "closure_error_after": self.errors_after,
                "phi_history": self.phi_history,
                "units": "radians for joint rotations, file length unit for '<joint> position' (closed axes only)"}


def close_loop(motion: Motion, *, root: str = "travel", up: int | None = None, tolerance: float = 1e-7,
               max_iterations: int = 2000, keep_last: bool = False) -> CloseResult:
    """Close ``motion`` into a loop by gradient flow on its SRV.

    Parameters
    ----------
    root : "travel", "closed" or "free"; what is closed of joints with position channels (module docstring)
    up : int, optional; up axis (0 X, 1 Y, 2 Z) for "travel", default ``motion.up_axis()``
    tolerance : float; stop when every joint's rotation gap is at most this (radians) and every closed translation
        gap at most ``tolerance * L`` (L the rest-pose span)
    keep_last : bool; keep the last frame (equal to the first on closed factors); by default it is dropped so that
        playing the frames in a loop repeats no pose
    """
    settings = Settings()
    prepared = motion_curve(motion, settings)
    weights, q0 = prepared.coordinate_weights, prepared.q
    skeleton = motion.skeleton
    count = len(skeleton.position_joints)
    closed = _closed_mask(skeleton, root, motion.up_axis() if up is None else up)
    length = skeleton.characteristic_length()
    metric_inverse = np.divide(1.0, weights, out=np.zeros_like(weights), where=weights > 0)

    def gaps(u):
        translation, rotation = closure_errors(u, weights, count)
        translation = np.where(closed[: 3 * count].reshape(count, 3), translation, 0.0)
        return np.linalg.norm(translation, axis=1), np.linalg.norm(rotation, axis=1)

    def done(u):
        translation, rotation = gaps(u)
        return rotation.max(initial=0) <= tolerance and translation.max(initial=0) <= tolerance * length

    u = q0.copy()
    phi, euclidean = closure_error_and_gradient(u, weights, count, closed)
    history, iterations = [float(phi)], 0
    while not done(u) and iterations < max_iterations:
        direction = len(u) * metric_inverse * euclidean  # the L2 gradient
        slope = float(np.sum(euclidean * direction))
        if slope <= 0:
            break
        step = 2 * phi / slope  # closes a linear, isotropic residual in one step
        while True:
            trial = u - step * direction
            trial_phi, trial_euclidean = closure_error_and_gradient(trial, weights, count, closed)
            if trial_phi <= phi - 1e-4 * step * slope or step < 1e-12:
                break
            step *= 0.5
        u, phi, euclidean = trial, trial_phi, trial_euclidean
        history.append(float(phi))
        iterations += 1
    curve = srv_inverse(u, prepared.curve.frames(slice(0, 1)), weights)
    if not keep_last:
        curve = curve.frames(slice(0, -1))
    closed_motion = motion.with_pose(curve.positions, curve.rotations,
                                     reference_frames=np.arange(curve.frame_count))
    names = factor_names(skeleton)
    labels = names[:count] + names[count:]

    def named(u):
        translation, rotation = gaps(u)
        return {name: float(v) for name, v in zip(labels, np.concatenate([translation, rotation]))}

    change = float(np.linalg.norm(np.sqrt(weights) * (u - q0)) / max(np.linalg.norm(np.sqrt(weights) * q0), 1e-300))
    return CloseResult(closed_motion, iterations, bool(done(u)), named(q0), named(u), change, history)
