"""Node SRVs as functions: the L2 inner product of piecewise-linear SRVs, and registered SRVs projected onto a grid.

A node SRV q, shape (M + 1, d), is the piecewise-linear function on [0, 1] with values q[k] at t_k = k / M (hat
functions; :func:`mocapshape.geometry.srv.srv_nodes`). Its inner product with another on the same grid is exact,
``<f, g> = sum_c w_c f_c^T G g_c`` with the mass matrix G of the hats (tridiagonal, ``h / 6 [1 4 1]``, ``h / 3`` on
the diagonal's ends, h = 1 / M) and the inner product's diagonal w.

A motion registered to a mean is ``r = Q (q o phi) sqrt(phi')``: its SRV turned by the heading Q and reparametrized
by the warp phi of the mean's parameter. r is linear on each piece of :func:`~mocapshape.elastic.warp_pieces` (the
mean's nodes, the pullbacks of the motion's nodes and the warp's knots), but it jumps where phi' does, so it is not
on the mean's grid. :func:`registered_projection` is its L2 projection onto the grid's hats: the loads
``int r hat_k`` integrated exactly piece by piece (Simpson weights of two linear functions), then the mass matrix
solved. A vertical piece of the warp (a stretch of the motion passed over) has no extent in t and adds nothing to the
loads (its energy ``int |q|^2`` stays in the residual ``r - P r``). Since the projection is orthogonal,
``|| m - r ||^2 = || m - P r ||^2 + || r - P r ||^2`` for every m on the grid: the mean of the projections minimizes
the sum of squared distances to the registered SRVs among the functions on the grid (docs/METHOD.md section 15).

Public names: mass_banded, inner, norm, registered_projection, reparametrized, composed.
"""

import numpy as np
from scipy.linalg import solve_banded

from ..elastic import Warp, warp_pieces
from ..jit import cached_njit


def mass_banded(nodes: int) -> np.ndarray:
    """The hats' mass matrix on ``nodes`` evenly spaced nodes of [0, 1] in banded form (3, nodes) for
    :func:`scipy.linalg.solve_banded` with ``(1, 1)``: rows the upper, main and lower diagonals."""
    h = 1.0 / (nodes - 1)
    banded = np.empty((3, nodes))
    banded[0], banded[2] = h / 6.0, h / 6.0
    banded[1] = 2.0 * h / 3.0
    banded[1, [0, -1]] = h / 3.0
    return banded


def inner(f: np.ndarray, g: np.ndarray, diagonal: np.ndarray) -> float:
    """``int <f, g>_w`` on [0, 1] of two node functions (M + 1, d) on one grid, exactly (hat functions)."""
    h = 1.0 / (len(f) - 1)
    same = np.einsum("kc,kc->c", f[:-1], g[:-1]) + np.einsum("kc,kc->c", f[1:], g[1:])
    cross = np.einsum("kc,kc->c", f[:-1], g[1:]) + np.einsum("kc,kc->c", f[1:], g[:-1])
    return float(np.dot(diagonal, h / 6.0 * (2.0 * same + cross)))


def norm(f: np.ndarray, diagonal: np.ndarray) -> float:
    """The L2 norm ``sqrt(int |f|_w^2)`` of a node function (M + 1, d)."""
    return float(np.sqrt(max(inner(f, f, diagonal), 0.0)))


@cached_njit
def _loads_kernel(q, lengths, mean_position, position, root, nodes):
    """``int r hat_k`` (nodes, d) summed over the pieces, compiled: on a piece r and the two hats nonzero there are
    linear, and ``int f g = l / 6 (2 f_a g_a + f_a g_b + f_b g_a + 2 f_b g_b)`` from their end values."""
    n, dimension = q.shape[0] - 1, q.shape[1]
    loads = np.zeros((nodes, dimension))
    for p in range(lengths.shape[0]):
        interval = min(max(int(np.floor(0.5 * (mean_position[p, 0] + mean_position[p, 1]))), 0), nodes - 2)
        up_a, up_b = mean_position[p, 0] - interval, mean_position[p, 1] - interval
        j_a = min(max(int(np.floor(position[p, 0])), 0), max(n - 1, 0))
        j_b = min(max(int(np.floor(position[p, 1])), 0), max(n - 1, 0))
        f_a, f_b = position[p, 0] - j_a, position[p, 1] - j_b
        scale = lengths[p] / 6.0
        for c in range(dimension):
            start = root[p] * ((1.0 - f_a) * q[j_a, c] + f_a * q[j_a + 1, c])
            stop = root[p] * ((1.0 - f_b) * q[j_b, c] + f_b * q[j_b + 1, c])
            both = scale * 3.0 * (start + stop)  # int r (hat_k + hat_k+1) = int r over the piece
            upper = scale * (2.0 * start * up_a + start * up_b + stop * up_a + 2.0 * stop * up_b)
            loads[interval + 1, c] += upper
            loads[interval, c] += both - upper
    return loads


def _loads(q: np.ndarray, warp: Warp, nodes: int) -> np.ndarray:
    """``int (q o phi) sqrt(phi') hat_k`` for the hats of ``nodes`` evenly spaced nodes, shape (nodes, d)."""
    pieces = warp_pieces(nodes - 1, len(q) - 1, warp)
    return _loads_kernel(np.ascontiguousarray(q, dtype=float), *pieces, nodes)


def registered_projection(q: np.ndarray, warp: Warp, nodes: int) -> np.ndarray:
    """The L2 projection of ``(q o phi) sqrt(phi')`` onto the hats of ``nodes`` evenly spaced nodes, shape
    (nodes, d): ``q`` a node SRV (N + 1, d) and ``warp`` phi from the grid's parameter to q's (fixed ends). Turn
    q first (:func:`~mocapshape.geometry.heading.rotate`) to register a heading too. A node function projected
    through the identity onto its own grid comes back unchanged."""
    return solve_banded((1, 1), mass_banded(nodes), _loads(np.asarray(q, dtype=float), warp, nodes))


def reparametrized(q: np.ndarray, warp: Warp) -> np.ndarray:
    """``(q o psi) sqrt(psi')`` projected back onto q's own grid (the same curve, retimed by ``warp`` psi)."""
    return registered_projection(q, warp, len(q))


def composed(outer: Warp, inner_warp: Warp) -> Warp:
    """The warp ``outer o inner_warp`` (first ``inner_warp``, then ``outer``), through the knots of both."""
    t = np.unique(np.concatenate([inner_warp.t, np.interp(outer.t, inner_warp.phi, inner_warp.t)]))
    phi = np.maximum.accumulate(np.interp(np.interp(t, inner_warp.t, inner_warp.phi), outer.t, outer.phi))
    return Warp(t, np.clip(phi, 0.0, 1.0))
