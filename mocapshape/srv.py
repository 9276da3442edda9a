"""The square-root-velocity (SRV) transform of discrete curves on (R^3)^P x SO(3)^J (METHOD.md section 2).

For a curve with N + 1 frames at theta_i = i / N:
``eta_i = log(c_{i+1} c_i^-1) * N`` and ``q_i = eta_i / sqrt(|eta_i|)`` with the weighted norm of
:mod:`mocapshape.groupcurve` (``q_i = 0`` where the pose is still). The inverse is ``c_{i+1} = exp(q_i |q_i| / N) c_i``.
q is piecewise constant on [0, 1], shape (N, 3P + 3J), units sqrt(rad) per unit parameter for rotation blocks.
The transform forgets the start pose (``R(c g) = R(c)``), so it is kept beside q.

Public functions: srv_transform, srv_inverse, weighted_norm.
"""

import numpy as np

from .groupcurve import GroupCurve, increments, integrate


def weighted_norm(vectors: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``sqrt(sum_k weights_k v_k^2)`` over the last axis."""
    return np.sqrt(np.einsum("...k,k,...k->...", vectors, weights, vectors))


def srv_transform(curve: GroupCurve, weights: np.ndarray) -> np.ndarray:
    """SRV q, shape (frames - 1, dimension), of ``curve`` under the inner product ``weights`` (dimension,)."""
    if curve.frame_count < 2:
        raise ValueError("a curve needs at least two frames for its SRV")
    velocity = increments(curve) * (curve.frame_count - 1)
    speed = weighted_norm(velocity, weights)
    scale = np.divide(1.0, np.sqrt(speed), out=np.zeros_like(speed), where=speed > 0)
    return velocity * scale[:, None]


def srv_inverse(q: np.ndarray, start: GroupCurve, weights: np.ndarray) -> GroupCurve:
    """The curve with SRV ``q`` (N, dimension) starting at the one-frame curve ``start``; N + 1 frames."""
    steps = q * weighted_norm(q, weights)[:, None] / len(q)
    return integrate(steps, start, start.positions.shape[1])
