"""The square-root-velocity (SRV) transform of discrete curves on a product space (docs/METHOD.md section 2).

For a curve with N + 1 frames at theta_i = i / N:
``eta_i = Log(c_i, c_{i+1}) * N`` (right-trivialized, :mod:`mocapshape.geometry.manifold`) and ``q_i = eta_i /
sqrt(|eta_i|)``
with the weighted norm ``|x| = sqrt(sum_k diagonal_k x_k^2)`` (``q_i = 0`` where the pose is still). The inverse is
``c_{i+1} = Exp_{c_i}(q_i |q_i| / N)``. q is piecewise constant on [0, 1], shape (N, dimension); rotation blocks are in
sqrt(rad) per unit parameter. The transform forgets the start pose (``R(c g) = R(c)``), so it is kept beside q.

Node SRVs: distances and warps use the SRV sampled at the frames and taken linear in between
(:func:`srv_nodes`): the velocity at frame k is the mean of its two neighbouring intervals' (the one interval at
either end), and the node value is ``v / sqrt(|v|)``. Reparametrizing a piecewise-linear function moves no jump,
so this representation keeps reparametrization errors O(h^2) in the frame spacing h (see :mod:`.elastic`).

Public functions: srv_transform, srv_inverse, srv_nodes, weighted_norm.
"""

import numpy as np

from ..errors import MotionDataError
from .manifold import Curve, ProductSpace


def weighted_norm(vectors: np.ndarray, diagonal: np.ndarray) -> np.ndarray:
    """``sqrt(sum_k diagonal_k v_k^2)`` over the last axis: vectors (..., dimension) -> (...)."""
    return np.sqrt(np.einsum("...k,k,...k->...", vectors, diagonal, vectors))


def srv_transform(curve: Curve, space: ProductSpace, diagonal: np.ndarray) -> np.ndarray:
    """SRV q, shape (frames - 1, dimension), of ``curve`` under the inner product ``diagonal`` (dimension,)."""
    if curve.frame_count < 2:
        raise MotionDataError("a curve needs at least two frames for its SRV")
    velocity = space.increments(curve) * (curve.frame_count - 1)
    speed = weighted_norm(velocity, diagonal)
    scale = np.divide(1.0, np.sqrt(speed), out=np.zeros_like(speed), where=speed > 0)
    return velocity * scale[:, None]


def srv_inverse(q: np.ndarray, start: Curve, space: ProductSpace, diagonal: np.ndarray) -> Curve:
    """The curve with SRV ``q`` (N, dimension) starting at the one-frame curve ``start``; N + 1 frames."""
    steps = q * weighted_norm(q, diagonal)[:, None] / len(q)
    return space.integrate(steps, start)


def srv_nodes(curve: Curve, space: ProductSpace, diagonal: np.ndarray) -> np.ndarray:
    """Node SRV, shape (frames, dimension): ``v_k / sqrt(|v_k|)`` with v_k the mean velocity of the intervals next
    to frame k (per unit parameter), 0 where the pose is still."""
    if curve.frame_count < 2:
        raise MotionDataError("a curve needs at least two frames for its SRV")
    pieces = space.increments(curve) * (curve.frame_count - 1)
    velocity = np.concatenate([pieces[:1], 0.5 * (pieces[:-1] + pieces[1:]), pieces[-1:]])
    speed = weighted_norm(velocity, diagonal)
    scale = np.divide(1.0, np.sqrt(speed), out=np.zeros_like(speed), where=speed > 0)
    return velocity * scale[:, None]
