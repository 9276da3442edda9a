"""Elastic (reparametrization-invariant) distances between piecewise-constant SRVs, by dynamic programming.

Setting (METHOD.md section 3): q0 has N0 pieces on [0, 1] (uniform), q1 has N1; the inner product has
per-coordinate ``weights``. The elastic distance is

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
from functools import lru_cache
from math import gcd

import numpy as np

FULL_TABLE_CELLS = 400 * 400  # above this many grid cells the coarse-to-fine scheme is used (when allowed)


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
        return Warp(self.phi, self.t)


@dataclass(frozen=True)
class ElasticResult:
    """``distance`` with the optimal ``warp`` (acting on the second curve) and the squared cost per coordinate."""

    distance: float
    warp: Warp
    per_coordinate: np.ndarray


@lru_cache(maxsize=None)
def slopes(max_step: int) -> tuple[tuple[int, int], ...]:
    """Steps (a, b) with gcd(a, b) = 1 and 1 <= a, b <= max_step."""
    return tuple((a, b) for a in range(1, max_step + 1) for b in range(1, max_step + 1) if gcd(a, b) == 1)


@lru_cache(maxsize=None)
def _stencil(a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pieces of one step (a, b): (index into q0 block, index into q1 block, length as a fraction of the step)."""
    points = np.union1d(np.arange(a + 1) * b, np.arange(b + 1) * a)  # breakpoints in units of 1 / (a b)
    middles = points[:-1] + points[1:]  # twice the midpoints
    return middles // (2 * b), middles // (2 * a), np.diff(points) / (a * b)


def _prefix_energy(q: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``E[i] = int_0^{i/N} |q|^2``, shape (N + 1,)."""
    return np.concatenate(([0.0], np.cumsum(np.einsum("nk,k,nk->n", q, weights, q)) / len(q)))


def _dp_cost_table(gram, energy0, energy1, max_step, lower, upper, block_rows=32):
    """Minimal costs of warps from (0, 0) to each cell, inside the band lower[i] <= j <= upper[i].

    One Python loop over rows (the DP recursion), vectorized over the band's columns and all slopes; the stencil
    cross terms are precomputed per block of rows with whole-array slices. O(N0 * band * slopes) time,
    O(N0 * band) memory. Returns (cost (N0 + 1, width), choice (N0 + 1, width) slope index, -1 unreachable).
    """
    n0, n1 = gram.shape
    steps = slopes(max_step)
    step_a = np.array([a for a, _ in steps])
    step_b = np.array([b for _, b in steps])
    root_m = np.sqrt(step_b * n0 / (step_a * n1))
    width = int(np.max(upper - lower)) + 1
    cost = np.full((n0 + 1, width), np.inf)
    choice = np.full((n0 + 1, width), -1, dtype=np.int8)
    cost[0, 0 - lower[0]] = 0.0
    pad = int(max(step_a.max(), step_b.max()))
    padded = np.zeros((n0 + pad, n1 + pad))
    padded[pad:, pad:] = gram
    widths = upper - lower + 1
    for r0 in range(1, n0 + 1, block_rows):
        r1 = min(r0 + block_rows, n0 + 1)
        c0, c1 = int(lower[r0:r1].min()), int(upper[r0:r1].max()) + 1
        rows, columns = np.arange(r0, r1), np.arange(c0, c1)
        edge = np.empty((len(steps), r1 - r0, c1 - c0))
        for s, (a, b) in enumerate(steps):
            cross = np.zeros((r1 - r0, c1 - c0))
            for alpha, beta, length in zip(*_stencil(a, b)):
                top, left = r0 - a + alpha + pad, c0 - b + beta + pad
                cross += length * padded[top:top + r1 - r0, left:left + c1 - c0]
            e0 = energy0[rows] - energy0[np.maximum(rows - a, 0)]
            e1 = energy1[columns] - energy1[np.maximum(columns - b, 0)]
            edge[s] = e0[:, None] + e1[None, :] - 2.0 * root_m[s] * (a / n0) * cross
        for i in rows:
            j = np.arange(lower[i], upper[i] + 1)
            previous = i - step_a
            usable = previous >= 0
            previous = np.maximum(previous, 0)
            column = j[None, :] - step_b[:, None] - lower[previous][:, None]
            valid = usable[:, None] & (column >= 0) & (column < widths[previous][:, None])
            before = np.where(valid, cost[previous[:, None], np.clip(column, 0, width - 1)], np.inf)
            total = before + edge[:, i - r0, j - c0]
            best = np.argmin(total, axis=0)
            cost[i, : len(j)] = total[best, np.arange(len(j))]
            choice[i, : len(j)] = np.where(np.isfinite(cost[i, : len(j)]), best, -1)
    return cost, choice


def _backtrack(choice, lower, max_step):
    steps = slopes(max_step)
    i, j = choice.shape[0] - 1, None
    path_i, path_j = [], []
    j = int(lower[i] + np.flatnonzero(choice[i] >= 0)[-1]) if np.any(choice[i] >= 0) else None
    while i > 0:
        path_i.append(i)
        path_j.append(j)
        a, b = steps[choice[i, j - lower[i]]]
        i, j = i - a, j - b
    path_i.append(0)
    path_j.append(0)
    return np.array(path_i[::-1]), np.array(path_j[::-1])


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


def _solve(q0, q1, weights, max_step, band, coarse_to_fine):
    n0, n1 = len(q0), len(q1)
    if coarse_to_fine and (n0 + 1) * (n1 + 1) > FULL_TABLE_CELLS and min(n0, n1) > 4 * max_step:
        coarse_i, coarse_j = _solve(_coarsen(q0), _coarsen(q1), weights, max_step, band, coarse_to_fine)
        lower, upper = _band_around(coarse_i / coarse_i[-1], coarse_j / coarse_j[-1], n0, n1, band)
    else:
        lower, upper = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, n1, np.int64)
    gram = (q0 * weights) @ q1.T
    _, choice = _dp_cost_table(gram, _prefix_energy(q0, weights), _prefix_energy(q1, weights), max_step, lower, upper)
    if choice[n0, n1 - lower[n0]] < 0:
        raise ValueError("no warp reaches the end; the band is too narrow")
    return _backtrack(choice, lower, max_step)


def elastic_distance(q0, q1, weights, *, max_step: int = 7, coarse_to_fine: bool = True, band: int = 12):
    """The elastic distance from q0 (N0, d) to q1 (N1, d), the warp acting on q1.

    Parameters
    ----------
    q0, q1 : ndarray, shapes (N0, d) and (N1, d); piecewise-constant SRVs on [0, 1]
    weights : ndarray, shape (d,); the inner product
    max_step : int; steps (a, b) with a, b <= max_step
    coarse_to_fine : bool; use the banded coarse-to-fine DP on large tables (else always the full table)
    band : int; half-width, in grid cells, of the band around the coarse path

    Returns
    -------
    ElasticResult; its distance is evaluated exactly for the warp found, and is never more than d_P (the
    identity warp is the fallback when the grid's slopes cannot follow the diagonal).
    """
    path_i, path_j = _solve(np.asarray(q0, float), np.asarray(q1, float), weights, max_step, band, coarse_to_fine)
    found = Warp(path_i / len(q0), path_j / len(q1))
    # The straight warp is not on the grid's slope set when N0 != N1; never return worse than it.
    candidates = [(warp_cost(q0, q1, weights, w), w) for w in (found, Warp.identity())]
    per_coordinate, warp = min(candidates, key=lambda pair: pair[0].sum())
    return ElasticResult(float(np.sqrt(max(per_coordinate.sum(), 0.0))), warp, per_coordinate)


def warp_cost(q0, q1, weights, warp: Warp) -> np.ndarray:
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
    return weights * np.einsum("n,nk->k", lengths, difference * difference)


def warp_distance(q0, q1, weights, warp: Warp) -> float:
    """``|| q0 - (q1 o phi) sqrt(phi') ||`` for the given warp, exactly."""
    return float(np.sqrt(max(warp_cost(q0, q1, weights, warp).sum(), 0.0)))


def parametrized_distance(q0, q1, weights) -> float:
    """d_P: ``|| q0 - q1 ||_L2`` on [0, 1], exact on the merged grid of the two frame counts."""
    return warp_distance(q0, q1, weights, Warp.identity())
