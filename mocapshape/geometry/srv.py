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

On a grid: a blend samples both motions along its warp path, on intervals of unequal lengths (:func:`srv_on_grid`,
``v_i = step_i / length_i``, and back with :func:`srv_inverse_on_grid`, ``step_i = q_i |q_i| length_i``).

Back from node SRVs (:func:`srv_nodes_inverse`): the velocity ``q |q|`` of the piecewise-linear SRV integrated over
each interval by Simpson's rule (ends and midpoint), then the curve's steps from the start pose; this is the ``R^-1``
of a mean or a mode of node SRVs (:mod:`mocapshape.statistics`).

Public functions: srv_transform, srv_inverse, srv_nodes, srv_nodes_inverse, srv_on_grid, srv_inverse_on_grid,
srv_of_velocity, srv_steps, weighted_norm.
"""

import numpy as np

from ..errors import MotionDataError
from .manifold import Curve, ProductSpace


def weighted_norm(vectors: np.ndarray, diagonal: np.ndarray) -> np.ndarray:
    """``sqrt(sum_k diagonal_k v_k^2)`` over the last axis: vectors (..., dimension) -> (...)."""
    return np.sqrt(np.einsum("...k,k,...k->...", vectors, diagonal, vectors))


def srv_of_velocity(velocity: np.ndarray, diagonal: np.ndarray) -> np.ndarray:
    """``v / sqrt(|v|)`` row by row of ``velocity`` (n, dimension), 0 where ``|v| = 0``, NaN where ``|v|``
    overflows (so callers that check for finite values see it, instead of a still pose)."""
    speed = weighted_norm(velocity, diagonal)
    scale = np.divide(1.0, np.sqrt(speed), out=np.zeros_like(speed), where=speed > 0)
    scale[np.isinf(speed)] = np.nan
    return velocity * scale[:, None]


def srv_transform(curve: Curve, space: ProductSpace, diagonal: np.ndarray) -> np.ndarray:
    """SRV q, shape (frames - 1, dimension), of ``curve`` under the inner product ``diagonal`` (dimension,)."""
    if curve.frame_count < 2:
        raise MotionDataError("a curve needs at least two frames for its SRV")
    return srv_of_velocity(space.increments(curve) * (curve.frame_count - 1), diagonal)


def srv_on_grid(curve: Curve, space: ProductSpace, lengths: np.ndarray, diagonal: np.ndarray) -> np.ndarray:
    """The SRV of ``curve`` on a grid of interval lengths ``lengths`` (frames - 1,): ``v / sqrt(|v|)`` with
    ``v = step / length`` (0 on an interval of zero length)."""
    with np.errstate(all="ignore"):
        increments = space.increments(curve)
        velocity = np.divide(increments, lengths[:, None], out=np.zeros_like(increments), where=lengths[:, None] > 0)
        return srv_of_velocity(velocity, diagonal)


def srv_steps(q: np.ndarray, diagonal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The norms |q_i| (N,) and the curve's steps ``q_i |q_i| / N`` (N, dimension) of an SRV on the uniform grid."""
    norms = weighted_norm(q, diagonal)
    return norms, q * norms[:, None] / len(q)


def srv_inverse(q: np.ndarray, start: Curve, space: ProductSpace, diagonal: np.ndarray) -> Curve:
    """The curve with SRV ``q`` (N, dimension) starting at the one-frame curve ``start``; N + 1 frames."""
    return space.integrate(srv_steps(q, diagonal)[1], start)


def srv_inverse_on_grid(
    q: np.ndarray, start: Curve, space: ProductSpace, diagonal: np.ndarray, lengths: np.ndarray
) -> Curve:
    """The curve with SRV ``q`` (N, dimension) on intervals of lengths ``lengths`` (N,), from ``start``."""
    return space.integrate(q * weighted_norm(q, diagonal)[:, None] * lengths[:, None], start)


def srv_nodes(curve: Curve, space: ProductSpace, diagonal: np.ndarray) -> np.ndarray:
    """Node SRV, shape (frames, dimension): ``v_k / sqrt(|v_k|)`` with v_k the mean velocity of the intervals next
    to frame k (per unit parameter), 0 where the pose is still."""
    if curve.frame_count < 2:
        raise MotionDataError("a curve needs at least two frames for its SRV")
    pieces = space.increments(curve) * (curve.frame_count - 1)
    return srv_of_velocity(np.concatenate([pieces[:1], 0.5 * (pieces[:-1] + pieces[1:]), pieces[-1:]]), diagonal)


def srv_nodes_inverse(q: np.ndarray, start: Curve, space: ProductSpace, diagonal: np.ndarray) -> Curve:
    """The curve (N + 1 frames) from the one-frame curve ``start`` whose node SRV (N + 1, dimension) is ``q``,
    linear between nodes: each interval's step is the integral of the velocity ``q |q|`` over it, by Simpson's rule
    (``(v_k + 4 v_mid + v_k+1) / 6 / N``, ``v_mid`` from the mean of the two node values). The inverse of
    :func:`srv_nodes` up to O(h^2) in the node spacing (that transform averages the intervals next to a node)."""
    if len(q) < 2:
        raise MotionDataError("a node SRV needs at least two nodes")
    middle = 0.5 * (q[:-1] + q[1:])

    def velocity(values: np.ndarray) -> np.ndarray:
        return values * weighted_norm(values, diagonal)[:, None]

    nodes = velocity(q)
    steps = (nodes[:-1] + 4.0 * velocity(middle) + nodes[1:]) / (6.0 * (len(q) - 1))
    return space.integrate(steps, start)
