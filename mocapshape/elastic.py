"""Elastic (reparametrization-invariant) distances between piecewise-constant SRVs, by dynamic programming.

Setting (METHOD.md section 3): q0 has N0 pieces on [0, 1] (uniform), q1 has N1; the inner product has
per-coordinate weights ``diagonal``. The elastic distance is

    d_S = min over warps phi of || q0 - (q1 o phi) sqrt(phi') ||_L2

with phi piecewise linear through grid points (i / N0, j / N1), each step (a, b) coprime with a, b <= max_step
(max_step 7 gives 35 slopes). Edge costs are exact: ``int |q0|^2 + int |q1|^2 - 2 sqrt(m) int <q0, q1 o phi>``, the
first two from prefix sums, the cross term a fixed stencil of a + b - 1 weighted entries of the Gram matrix
``G = q0 W q1^T``, so the cost of the table does not grow with the dimension. The warp acts on q1 (the second
argument): the result is not symmetric in its arguments; :func:`elastic_distance` can average both directions.

Long curves use a coarse-to-fine scheme: solve on curves averaged to half the pieces, then the full problem in a
band of ``band`` grid cells around the coarse path.

Public names: Warp, slopes, elastic_distance, warp_distance, parametrized_distance, ElasticResult.
"""

from dataclasses import dataclass
from functools import cache
from math import gcd

import numpy as np
from numba import njit
from numpy.lib.stride_tricks import sliding_window_view

FULL_TABLE_CELLS = 160 * 160  # above this many grid cells the coarse-to-fine scheme is used (when allowed)


@dataclass(frozen=True)
class Warp:
    """A piecewise-linear non-decreasing map phi of [0, 1] onto itself, through knots (t[k], phi[k])."""

    t: np.ndarray
    phi: np.ndarray

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return np.interp(t, self.t, self.phi)

    @classmethod
    def identity(cls) -> "Warp":
        return cls(np.array([0.0, 1.0]), np.array([0.0, 1.0]))

    def inverse(self) -> "Warp":
        """The inverse map phi^-1, through the knots (phi[k], t[k])."""
        return Warp(self.phi, self.t)


@dataclass(frozen=True)
class ElasticResult:
    """``distance`` with the optimal ``warp`` (acting on the second curve) and the squared cost per coordinate."""

    distance: float
    warp: Warp
    per_coordinate: np.ndarray


@cache
def slopes(max_step: int) -> tuple[tuple[int, int], ...]:
    """Steps (a, b) with gcd(a, b) = 1 and 1 <= a, b <= max_step."""
    return tuple((a, b) for a in range(1, max_step + 1) for b in range(1, max_step + 1) if gcd(a, b) == 1)


@cache
def _stencil(a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pieces of one step (a, b): (index into q0 block, index into q1 block, length as a fraction of the step)."""
    points = np.union1d(np.arange(a + 1) * b, np.arange(b + 1) * a)  # breakpoints in units of 1 / (a b)
    middles = points[:-1] + points[1:]  # twice the midpoints
    return middles // (2 * b), middles // (2 * a), np.diff(points) / (a * b)


def _prefix_energy(q: np.ndarray, diagonal: np.ndarray) -> np.ndarray:
    """``E[i] = int_0^{i/N} |q|^2``, shape (N + 1,)."""
    return np.concatenate(([0.0], np.cumsum(np.einsum("nk,k,nk->n", q, diagonal, q)) / len(q)))


@cache
def _stencil_tables(max_step: int):
    """Slopes and their stencils as flat arrays for the kernel: stencil s is entries start[s]:start[s + 1]."""
    steps = slopes(max_step)
    alpha, beta, length, start = [], [], [], [0]
    for a, b in steps:
        pieces = _stencil(a, b)
        alpha += list(pieces[0])
        beta += list(pieces[1])
        length += list(pieces[2])
        start.append(len(alpha))
    return (
        np.array(steps, dtype=np.int64),
        np.array(start, dtype=np.int64),
        np.array(alpha, dtype=np.int64),
        np.array(beta, dtype=np.int64),
        np.array(length, dtype=float),
    )


@njit(cache=True)
def _gram_band(q0w, q1, first, last):
    """Entries ``<q0_r, q1_c>`` for columns first[r]..last[r] of each row r; shape (N0, max width)."""
    rows, dimension = q0w.shape
    width = 1
    for r in range(rows):
        width = max(width, last[r] - first[r] + 1)
    gram = np.zeros((rows, width))
    for r in range(rows):
        for c in range(first[r], last[r] + 1):
            total = 0.0
            for k in range(dimension):
                total += q0w[r, k] * q1[c, k]
            gram[r, c - first[r]] = total
    return gram


@njit(cache=True)
def _dp_kernel(gram, gram_first, energy0, energy1, steps, start, alpha, beta, length, lower, upper):
    """The DP table inside the band lower[i] <= j <= upper[i], compiled.

    cost[i, j - lower[i]] is the least cost of a warp from (0, 0) to (i, j); choice holds its last step's index.
    Row by row (a row depends only on earlier rows); within a row, slope by slope, the stencil's cross terms are
    accumulated over all the row's columns at once (contiguous, SIMD-friendly). O(cells * stencil terms).
    """
    n0, n1 = gram.shape[0], energy1.shape[0] - 1
    width = 1
    for i in range(n0 + 1):
        width = max(width, upper[i] - lower[i] + 1)
    cost = np.full((n0 + 1, width), np.inf)
    choice = np.full((n0 + 1, width), -1, dtype=np.int16)
    cost[0, 0] = 0.0
    best = np.empty(width)
    cross = np.empty(width)
    for i in range(1, n0 + 1):
        low, high = lower[i], upper[i]
        best[:] = np.inf
        for s in range(steps.shape[0]):
            a, b = steps[s, 0], steps[s, 1]
            pi = i - a
            if pi < 0:
                continue
            j_low = max(low, lower[pi] + b)
            j_high = min(high, upper[pi] + b)
            if j_low > j_high:
                continue
            count = j_high - j_low + 1
            cross[:count] = 0.0
            for t in range(start[s], start[s + 1]):
                r = pi + alpha[t]
                shift = j_low - b + beta[t] - gram_first[r]
                weight = length[t]
                for k in range(count):
                    cross[k] += weight * gram[r, shift + k]
            scale = 2.0 * np.sqrt(b * n0 / (a * n1)) * a / n0
            e0 = energy0[i] - energy0[pi]
            for k in range(count):
                j = j_low + k
                total = cost[pi, j - b - lower[pi]] + e0 + energy1[j] - energy1[j - b] - scale * cross[k]
                if total < best[j - low]:
                    best[j - low] = total
                    choice[i, j - low] = s
        for k in range(high - low + 1):
            cost[i, k] = best[k]
    return cost, choice


def _dp_cost_table(q0, q1, diagonal, max_step, lower, upper):
    """Cost and choice tables of the DP in the band (see :func:`_dp_kernel`), with the slopes used.

    Only the Gram entries the band's stencils touch are computed: rows r need columns from the band of rows
    r + 1 .. r + max_step, shifted by up to max_step. A full band uses one matrix product instead.
    """
    n0, n1 = len(q0), len(q1)
    steps, start, alpha, beta, length = _stencil_tables(max_step)
    reach = int(steps.max())
    # window over rows r + 1 .. r + reach (padded past the last row with its own values)
    padded_lower = np.concatenate([lower[1:], np.full(reach, lower[-1])])
    padded_upper = np.concatenate([upper[1:], np.full(reach, upper[-1])])
    ahead_lower = sliding_window_view(padded_lower, reach)[:n0].min(axis=1)
    ahead_upper = sliding_window_view(padded_upper, reach)[:n0].max(axis=1)
    first = np.clip(ahead_lower - reach, 0, n1 - 1).astype(np.int64)
    last = np.clip(ahead_upper - 1, 0, n1 - 1).astype(np.int64)
    q0w = np.ascontiguousarray(q0 * diagonal)
    if np.all(first == 0) and np.all(last == n1 - 1):  # the whole matrix: one BLAS product
        gram = q0w @ np.ascontiguousarray(q1).T
    else:
        gram = _gram_band(q0w, np.ascontiguousarray(q1), first, last)
    cost, choice = _dp_kernel(
        gram,
        first,
        _prefix_energy(q0, diagonal),
        _prefix_energy(q1, diagonal),
        steps,
        start,
        alpha,
        beta,
        length,
        lower.astype(np.int64),
        upper.astype(np.int64),
    )
    return cost, choice, steps


def _backtrack(choice, lower, steps):
    """Grid points (i, j) of the optimal path from (0, 0) to the table's last cell (which must be reachable)."""
    i = choice.shape[0] - 1
    j = int(lower[i] + np.flatnonzero(choice[i] >= 0)[-1])
    return _backtrack_kernel(choice, lower.astype(np.int64), steps, i, j)


@njit(cache=True)
def _backtrack_kernel(choice, lower, steps, i, j):
    path_i = np.empty(choice.shape[0], np.int64)
    path_j = np.empty(choice.shape[0], np.int64)
    count = 0
    path_i[0], path_j[0] = i, j
    while i > 0:
        s = choice[i, j - lower[i]]
        i, j = i - steps[s, 0], j - steps[s, 1]
        count += 1
        path_i[count], path_j[count] = i, j
    return path_i[count::-1].copy(), path_j[count::-1].copy()


def _coarsen(q: np.ndarray) -> np.ndarray:
    """Average a piecewise-constant q onto ceil(N / 2) uniform pieces (its L2 projection)."""
    n = len(q)
    coarse = (n + 1) // 2
    integral = np.concatenate([np.zeros((1, q.shape[1])), np.cumsum(q, axis=0) / n])
    knots = np.arange(coarse + 1) / coarse * n
    low = np.minimum(np.floor(knots).astype(int), n - 1)
    at_knots = integral[low] + (knots - low)[:, None] * (integral[low + 1] - integral[low])
    return np.diff(at_knots, axis=0) * coarse


def _band_around(path_t, path_phi, n0, n1, band):
    """Rows 0..n0 and, for each, the column range within ``band`` cells of the path (t, phi) scaled to the grid."""
    centre = np.interp(np.arange(n0 + 1) / n0, path_t, path_phi) * n1
    # the path between rows can move faster than one column per row: widen by the local slope too
    spread = np.abs(np.gradient(centre)) + band
    lower = np.clip(np.floor(centre - spread), 0, n1).astype(np.int64)
    upper = np.clip(np.ceil(centre + spread), 0, n1).astype(np.int64)
    lower, upper = np.minimum.accumulate(lower[::-1])[::-1], np.maximum.accumulate(upper)
    lower[0], upper[-1] = 0, n1
    return lower, upper


COARSE_MAX_STEP = 4  # slopes used on the coarse levels, which only guide the band (11 slopes instead of 35)


def _solve(q0, q1, diagonal, max_step, band, coarse_to_fine):
    """Grid path (i, j) of the optimal warp: coarse-to-fine in a band when the table is large, else the full table.

    If the band admits no path to the end, the full table is solved; if even that has none (frame counts further
    apart than the slopes allow), the straight path from (0, 0) to (N0, N1) is returned.
    """
    n0, n1 = len(q0), len(q1)
    full = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, n1, np.int64)
    bands = [full]
    if coarse_to_fine and (n0 + 1) * (n1 + 1) > FULL_TABLE_CELLS and min(n0, n1) > 4 * max_step:
        # fewer slopes on coarse levels, unless the frame counts differ so much that they need the steep ones
        coarse_step = max_step if max(n0, n1) > 0.5 * COARSE_MAX_STEP * min(n0, n1) else min(max_step, COARSE_MAX_STEP)
        coarse_i, coarse_j = _solve(_coarsen(q0), _coarsen(q1), diagonal, coarse_step, band, coarse_to_fine)
        bands.insert(0, _band_around(coarse_i / coarse_i[-1], coarse_j / coarse_j[-1], n0, n1, band))
    for lower, upper in bands:
        _, choice, steps = _dp_cost_table(q0, q1, diagonal, max_step, lower, upper)
        if choice[n0, n1 - lower[n0]] >= 0:
            return _backtrack(choice, lower, steps)
    return np.array([0, n0]), np.array([0, n1])


def elastic_distance(
    q0: np.ndarray,
    q1: np.ndarray,
    diagonal: np.ndarray,
    *,
    max_step: int = 7,
    coarse_to_fine: bool = True,
    band: int = 12,
    identity_cost: np.ndarray | None = None,
) -> ElasticResult:
    """The elastic distance from q0 (N0, d) to q1 (N1, d), the warp acting on q1.

    Parameters
    ----------
    q0, q1 : ndarray, shapes (N0, d) and (N1, d); piecewise-constant SRVs on [0, 1]
    diagonal : ndarray, shape (d,); the inner product
    max_step : int; steps (a, b) with a, b <= max_step
    coarse_to_fine : bool; use the banded coarse-to-fine DP on large tables (else always the full table)
    band : int; half-width, in grid cells, of the band around the coarse path
    identity_cost : ndarray, optional; ``warp_cost`` of the identity warp if already known (it is symmetric)

    Returns
    -------
    ElasticResult; its distance is evaluated exactly for the warp found, and is never more than d_P (the
    identity warp is the fallback when the grid's slopes cannot follow the diagonal).
    """
    path_i, path_j = _solve(np.asarray(q0, float), np.asarray(q1, float), diagonal, max_step, band, coarse_to_fine)
    found = Warp(path_i / len(q0), path_j / len(q1))
    # The straight warp is not on the grid's slope set when N0 != N1; never return worse than it.
    if identity_cost is None:
        identity_cost = warp_cost(q0, q1, diagonal, Warp.identity())
    candidates = [(warp_cost(q0, q1, diagonal, found), found), (identity_cost, Warp.identity())]
    per_coordinate, warp = min(candidates, key=lambda pair: pair[0].sum())
    return ElasticResult(float(np.sqrt(max(per_coordinate.sum(), 0.0))), warp, per_coordinate)


def warp_cost(q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray, warp: Warp) -> np.ndarray:
    """Per coordinate k, ``weights_k int (q0_k - sqrt(phi') q1_k o phi)^2`` exactly, shape (d,)."""
    n0, n1 = len(q0), len(q1)
    grid1_pullback = np.interp(np.arange(n1 + 1) / n1, warp.phi, warp.t)  # phi^-1 of q1's breakpoints
    points = np.unique(np.concatenate([np.arange(n0 + 1) / n0, warp.t, grid1_pullback]))
    lengths = np.diff(points)
    middles = (points[:-1] + points[1:]) / 2
    segment = np.clip(np.searchsorted(warp.t, middles) - 1, 0, len(warp.t) - 2)
    slope = np.diff(warp.phi)[segment] / np.diff(warp.t)[segment]
    index0 = np.minimum((middles * n0).astype(np.int64), n0 - 1)
    index1 = np.minimum((warp(middles) * n1).astype(np.int64), n1 - 1)
    difference = q0[index0] - np.sqrt(slope)[:, None] * q1[index1]
    return diagonal * np.einsum("n,nk->k", lengths, difference * difference)


def warp_distance(q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray, warp: Warp) -> float:
    """``|| q0 - (q1 o phi) sqrt(phi') ||`` for the given warp, exactly."""
    return float(np.sqrt(max(warp_cost(q0, q1, diagonal, warp).sum(), 0.0)))


def parametrized_distance(q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray) -> float:
    """d_P: ``|| q0 - q1 ||_L2`` on [0, 1], exact on the merged grid of the two frame counts."""
    return warp_distance(q0, q1, diagonal, Warp.identity())
