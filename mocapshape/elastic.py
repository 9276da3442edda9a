"""Elastic (reparametrization-invariant) distances between SRVs, by dynamic programming.

Setting (METHOD.md sections 3 and 8): an SRV is given by its values at N + 1 nodes t_k = k / N of [0, 1] and is
linear between them (node values, shape (N + 1, d); see :func:`mocapshape.geometry.srv.srv_nodes`). Sampled
piecewise-linear
SRVs keep the error of a reparametrization O(h^2) in the node spacing h, where piecewise-constant ones (one value per
frame interval) leave an O(h) floor: two piecewise-constant functions whose breakpoints are shifted differ by their
jumps, which at 30 Hz costs about as much as the retiming being measured. The inner product has per-coordinate
weights ``diagonal``. The elastic distance is

    d_S = inf over warps phi of || q0 - (q1 o phi) sqrt(phi') ||_L2,

the infimum over the closure of Diff+(I): non-decreasing absolutely continuous warps, which may pause (Bruveris
2016; Lahiri, Robinson and Klassen 2015). The dynamic program (DP) searches warps through grid points
(i / N0, j / N1) made of steps (a, b) with gcd(a, b) = 1 and a, b <= max_step (max_step 7 gives 35 slopes), plus
the flat steps (1, 0) (phi stays: that stretch of q0 is matched to nothing and costs ``int |q0|^2``) and (0, 1)
(phi jumps: a stretch of q1 is passed over at the cost ``int |q1|^2``). So a hold in one motion costs only its own
(near zero) energy, and frame counts of any ratio are aligned.

Edge costs are exact: ``int |q0|^2 + int |q1|^2 - 2 sqrt(m) int <q0, q1 o phi>``. The first two are prefix sums;
the cross term of a step is a fixed stencil of weighted entries of the node Gram matrix ``G = Q0 W Q1^T`` (the
integrals of products of hat functions over the step, by Simpson's rule, which is exact for them), so the cost of
the table does not grow with the dimension. Steps and costs are symmetric under (a, b) -> (b, a), so the full DP
gives d_S(q0, q1) = d_S(q1, q0) and the warp acts on q1 (the second argument) without loss.

Long curves use a coarse-to-fine scheme that ends at the optimum of its band: solve on curves with half the
nodes, then the full problem in a band of ``band`` cells around the coarse path; wherever the optimal path touches
the band's edge, the band is doubled around it and the problem solved again, until the path is inside it (or the
band is the whole table). Landmarks (pairs of grid points the warp must pass through) split the problem into
independent pieces.

Public names: Warp, ElasticResult, slopes, elastic_distance, warp_cost, warp_distance, parametrized_distance,
warp_pieces, turning_sums, interpolate, pinned, FULL_TABLE_CELLS, BAND.
"""

from dataclasses import dataclass
from functools import cache
from math import gcd

import numpy as np
from threadpoolctl import ThreadpoolController

from .errors import ArgumentError
from .jit import cached_njit

FULL_TABLE_CELLS = 160 * 160  # above this many grid cells the coarse-to-fine scheme is used (when allowed)
COARSE_MAX_STEP = 4  # slopes of the half-resolution levels of a guide too large to solve whole
GUIDE_MAX_STEP = 2  # slopes of the guide solved whole (3 slopes and the flat steps: about 20 stencil terms a cell)
GUIDE_TABLE_CELLS = 1500 * 1500  # the largest table solved whole for a guide (its tables take 10 bytes a cell)
MAX_REFINEMENTS = 8  # band doublings before the full table is solved
# Half-width of the first band around the guides, in grid cells. 16 rather than 12: on the 511 real pairs of the
# exactness sweep (tests/test_real_capture.py) the band needed fewer widenings (124 pairs against 171) and the excess
# over the full table fell (mean 0.022 % against 0.035 %, worst 0.61 % against 0.92 %); on the 250- to 1000-node pairs
# of bench/bench_align.py none is widened (each was once at 12), which took 40 % off the time at 500 nodes. Wider is
# not better everywhere: at 18 and 20 the mean excess falls further but one pair ends 1.11 % above the full table.
BAND = 16


@dataclass(frozen=True)
class Warp:
    """A non-decreasing piecewise-linear path from (0, 0) to (1, 1) through knots (t[k], phi[k]).

    ``t`` and ``phi`` are both non-decreasing; a flat piece (phi constant) pauses the second curve, a vertical
    piece (t constant) passes over part of it. As a map, ``warp(t)`` is phi at t (at a vertical piece, either end).
    """

    t: np.ndarray
    phi: np.ndarray

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """phi at the parameters ``t`` (any shape), by linear interpolation between knots."""
        return np.interp(t, self.t, self.phi)

    @classmethod
    def identity(cls) -> "Warp":
        """phi(t) = t."""
        return cls(np.array([0.0, 1.0]), np.array([0.0, 1.0]))

    def inverse(self) -> "Warp":
        """The inverse path phi^-1, through the knots (phi[k], t[k])."""
        return Warp(self.phi, self.t)


@dataclass(frozen=True)
class ElasticResult:
    """The elastic distance with its warp.

    Attributes
    ----------
    distance : float
        ``|| q0 - (q1 o phi) sqrt(phi') ||`` for ``warp``, evaluated exactly.
    warp : Warp
        The optimal warp found, acting on the second curve.
    per_coordinate : ndarray, shape (d,)
        The squared distance split by coordinate (it sums to ``distance ** 2``).
    refinements : int
        How many times the coarse-to-fine band was widened because the path touched its edge.
    fallback : bool
        The identity warp (off the grid when the frame counts differ) was cheaper than every grid path, so it is
        the warp returned; reports say so.
    """

    distance: float
    warp: Warp
    per_coordinate: np.ndarray
    refinements: int = 0
    fallback: bool = False


@cache
def slopes(max_step: int) -> tuple[tuple[int, int], ...]:
    """Steps (a, b) with gcd(a, b) = 1 and 1 <= a, b <= max_step."""
    return tuple((a, b) for a in range(1, max_step + 1) for b in range(1, max_step + 1) if gcd(a, b) == 1)


def _hats(position: np.ndarray, intervals: int) -> tuple[np.ndarray, np.ndarray]:
    """The interval k (left node) holding each ``position`` (in node units, 0..intervals) and the fraction f in it:
    a piecewise-linear function there is ``(1 - f) Q[k] + f Q[k + 1]``."""
    node = np.clip(np.floor(position).astype(np.int64), 0, max(intervals - 1, 0))
    return node, position - node


@cache
def _stencil(a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cross-term stencil of one step (a, b) on node SRVs: (node offset in q0, node offset in q1, weight).

    The step spans a intervals of q0 and b of q1; over its normalized length tau in [0, 1] both are linear between
    the breakpoints {p / a} and {r / b}, so ``int_0^1 <q0, q1> dtau = sum weight <Q0[dk], Q1[dl]>``, with each
    sub-interval integrated by Simpson's rule (exact: the integrand is quadratic there).
    """
    points = np.union1d(np.arange(a + 1) / a, np.arange(b + 1) / b)
    weights: dict[tuple[int, int], float] = {}
    for start, stop in zip(points[:-1], points[1:]):
        middle = 0.5 * (start + stop)
        left, low = min(int(middle * a), a - 1), min(int(middle * b), b - 1)  # the intervals this piece lies in
        for tau, simpson in ((start, 1.0), (middle, 4.0), (stop, 1.0)):
            lam, mu = tau * a - left, tau * b - low
            for dk, hat0 in ((left, 1.0 - lam), (left + 1, lam)):
                for dl, hat1 in ((low, 1.0 - mu), (low + 1, mu)):
                    weights[(dk, dl)] = weights.get((dk, dl), 0.0) + (stop - start) / 6 * simpson * hat0 * hat1
    keys = sorted(key for key, weight in weights.items() if abs(weight) > 1e-15)
    return np.array([k[0] for k in keys]), np.array([k[1] for k in keys]), np.array([weights[k] for k in keys])


@cached_njit
def _prefix_energy(q, diagonal):
    """``E[k] = int_0^{t_k} |q|^2`` of node values q (N + 1, d), shape (N + 1,): on an interval of length h,
    ``h / 3 (|Q_k|^2 + <Q_k, Q_k+1> + |Q_k+1|^2)``, exactly, compiled. Each weighted product is summed over the
    coordinates in order and the intervals are accumulated from the start."""
    nodes, dimension = q.shape
    squares = np.empty(nodes)
    for r in range(nodes):
        total = 0.0
        for k in range(dimension):
            total += q[r, k] * diagonal[k] * q[r, k]
        squares[r] = total
    energy = np.empty(nodes)
    energy[0] = 0.0
    accumulated = 0.0
    for r in range(nodes - 1):
        product = 0.0
        for k in range(dimension):
            product += q[r, k] * diagonal[k] * q[r + 1, k]
        accumulated += (squares[r] + product + squares[r + 1]) / (3 * (nodes - 1))
        energy[r + 1] = accumulated
    return energy


@cache
def _stencil_terms(max_step: int):
    """Slopes and their stencils as flat term lists for the kernel: (steps (S, 2), start (S + 1,), row, column,
    weight). Slope s has the terms start[s]:start[s + 1]; term t adds ``weight[t] <Q0[pi + row[t]], Q1[pj +
    column[t]]>`` to the cross term of the step from (pi, pj), in the order of :func:`_stencil` (by row, then
    column), which is the order the kernel sums them in."""
    steps = slopes(max_step)
    start, rows, columns, weights = [0], [], [], []
    for a, b in steps:
        dk, dl, weight = _stencil(a, b)
        rows += list(dk)
        columns += list(dl)
        weights += list(weight)
        start.append(len(rows))
    return (
        np.array(steps, dtype=np.int64),
        np.array(start, dtype=np.int64),
        np.array(rows, dtype=np.int64),
        np.array(columns, dtype=np.int64),
        np.array(weights, dtype=float),
    )


@cached_njit
def _gram_columns(lower, upper, reach, n1):
    """For each node row r of q0, the columns first[r]..last[r] of the Gram matrix that the band's stencils read:
    row r is read by steps ending at rows r .. r + reach, at columns down to ``reach`` before their band."""
    rows = lower.shape[0]
    first = np.empty(rows, np.int64)
    last = np.empty(rows, np.int64)
    for r in range(rows):
        low, high = lower[r], upper[r]
        for ahead in range(r + 1, min(r + reach, rows - 1) + 1):
            low, high = min(low, lower[ahead]), max(high, upper[ahead])
        first[r] = min(max(low - reach, 0), n1)
        last[r] = min(max(high, 0), n1)
    return first, last


@cached_njit
def _gram_band(q0w, q1t, first, last):
    """Entries ``<Q0_r, Q1_c>`` (q0w = Q0 W, q1t = Q1^T) for columns first[r]..last[r] of each node row r, at
    gram[r, c - first[r]]; shape (N0 + 1, max width).

    Each entry is the sum over coordinates k = 0, 1, ... in order from 0.0, as in a plain dot product; the
    coordinates are taken four at a time over the row's columns (vectorized), which keeps that order.
    """
    rows, dimension = q0w.shape
    width = 1
    for r in range(rows):
        width = max(width, last[r] - first[r] + 1)
    gram = np.zeros((rows, width))
    for r in range(rows):
        count = last[r] - first[r] + 1
        out = gram[r, :count]
        k = 0
        while k + 4 <= dimension:
            x0, x1, x2, x3 = q0w[r, k], q0w[r, k + 1], q0w[r, k + 2], q0w[r, k + 3]
            y0 = q1t[k, first[r] : first[r] + count]
            y1 = q1t[k + 1, first[r] : first[r] + count]
            y2 = q1t[k + 2, first[r] : first[r] + count]
            y3 = q1t[k + 3, first[r] : first[r] + count]
            for c in range(count):
                out[c] = (((out[c] + x0 * y0[c]) + x1 * y1[c]) + x2 * y2[c]) + x3 * y3[c]
            k += 4
        while k < dimension:
            x0 = q0w[r, k]
            y0 = q1t[k, first[r] : first[r] + count]
            for c in range(count):
                out[c] = out[c] + x0 * y0[c]
            k += 1
    return gram


CHUNK_LANES = 2048  # lanes (cells plus margins) of the rows whose cross terms the kernel computes at once


@cached_njit
def _add_terms(out, windows, offsets, weights, t, count, lanes, fresh):
    """``out[L] = (out[L], or 0 when fresh) + weights[t] windows[offsets[t] + L] + ...`` for L < lanes, with the
    ``count`` (an even number up to 12, or 1) terms from t added one after another in that order, in one pass over
    the lanes. Up to twelve at once (their weights and window pointers still fit in registers), so that a stencil
    of n terms takes ceil(n / 12) passes over ``out``: the kernel took about 5 % less time on the full 500-node
    table than with passes of 8, 4, 2 or 1 terms."""
    if count == 12:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        w4, w5, w6, w7 = weights[t + 4], weights[t + 5], weights[t + 6], weights[t + 7]
        w8, w9, w10, w11 = weights[t + 8], weights[t + 9], weights[t + 10], weights[t + 11]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        e4, e5, e6, e7 = (
            windows[offsets[t + 4] :],
            windows[offsets[t + 5] :],
            windows[offsets[t + 6] :],
            windows[offsets[t + 7] :],
        )
        e8, e9, e10, e11 = (
            windows[offsets[t + 8] :],
            windows[offsets[t + 9] :],
            windows[offsets[t + 10] :],
            windows[offsets[t + 11] :],
        )
        if fresh:  # a sum without parentheses is added from the left, term by term
            for k in range(lanes):
                out[k] = (
                    0.0
                    + w0 * e0[k]
                    + w1 * e1[k]
                    + w2 * e2[k]
                    + w3 * e3[k]
                    + w4 * e4[k]
                    + w5 * e5[k]
                    + w6 * e6[k]
                    + w7 * e7[k]
                    + w8 * e8[k]
                    + w9 * e9[k]
                    + w10 * e10[k]
                    + w11 * e11[k]
                )
        else:
            for k in range(lanes):
                out[k] = (
                    out[k]
                    + w0 * e0[k]
                    + w1 * e1[k]
                    + w2 * e2[k]
                    + w3 * e3[k]
                    + w4 * e4[k]
                    + w5 * e5[k]
                    + w6 * e6[k]
                    + w7 * e7[k]
                    + w8 * e8[k]
                    + w9 * e9[k]
                    + w10 * e10[k]
                    + w11 * e11[k]
                )
    elif count == 10:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        w4, w5, w6, w7 = weights[t + 4], weights[t + 5], weights[t + 6], weights[t + 7]
        w8, w9 = weights[t + 8], weights[t + 9]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        e4, e5, e6, e7 = (
            windows[offsets[t + 4] :],
            windows[offsets[t + 5] :],
            windows[offsets[t + 6] :],
            windows[offsets[t + 7] :],
        )
        e8, e9 = (
            windows[offsets[t + 8] :],
            windows[offsets[t + 9] :],
        )
        if fresh:
            for k in range(lanes):
                out[k] = (
                    0.0
                    + w0 * e0[k]
                    + w1 * e1[k]
                    + w2 * e2[k]
                    + w3 * e3[k]
                    + w4 * e4[k]
                    + w5 * e5[k]
                    + w6 * e6[k]
                    + w7 * e7[k]
                    + w8 * e8[k]
                    + w9 * e9[k]
                )
        else:
            for k in range(lanes):
                out[k] = (
                    out[k]
                    + w0 * e0[k]
                    + w1 * e1[k]
                    + w2 * e2[k]
                    + w3 * e3[k]
                    + w4 * e4[k]
                    + w5 * e5[k]
                    + w6 * e6[k]
                    + w7 * e7[k]
                    + w8 * e8[k]
                    + w9 * e9[k]
                )
    elif count == 8:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        w4, w5, w6, w7 = weights[t + 4], weights[t + 5], weights[t + 6], weights[t + 7]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        e4, e5, e6, e7 = (
            windows[offsets[t + 4] :],
            windows[offsets[t + 5] :],
            windows[offsets[t + 6] :],
            windows[offsets[t + 7] :],
        )
        if fresh:
            for k in range(lanes):
                out[k] = (
                    ((((((0.0 + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]) + w4 * e4[k]) + w5 * e5[k])
                    + w6 * e6[k]
                ) + w7 * e7[k]
        else:
            for k in range(lanes):
                out[k] = (
                    ((((((out[k] + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]) + w4 * e4[k]) + w5 * e5[k])
                    + w6 * e6[k]
                ) + w7 * e7[k]
    elif count == 6:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        w4, w5 = weights[t + 4], weights[t + 5]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        e4, e5 = (
            windows[offsets[t + 4] :],
            windows[offsets[t + 5] :],
        )
        if fresh:
            for k in range(lanes):
                out[k] = 0.0 + w0 * e0[k] + w1 * e1[k] + w2 * e2[k] + w3 * e3[k] + w4 * e4[k] + w5 * e5[k]
        else:
            for k in range(lanes):
                out[k] = out[k] + w0 * e0[k] + w1 * e1[k] + w2 * e2[k] + w3 * e3[k] + w4 * e4[k] + w5 * e5[k]
    elif count == 4:
        w0, w1, w2, w3 = weights[t], weights[t + 1], weights[t + 2], weights[t + 3]
        e0, e1, e2, e3 = (
            windows[offsets[t] :],
            windows[offsets[t + 1] :],
            windows[offsets[t + 2] :],
            windows[offsets[t + 3] :],
        )
        if fresh:
            for k in range(lanes):
                out[k] = (((0.0 + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]
        else:
            for k in range(lanes):
                out[k] = (((out[k] + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]
    elif count == 2:
        w0, w1 = weights[t], weights[t + 1]
        e0, e1 = windows[offsets[t] :], windows[offsets[t + 1] :]
        if fresh:
            for k in range(lanes):
                out[k] = (0.0 + w0 * e0[k]) + w1 * e1[k]
        else:
            for k in range(lanes):
                out[k] = (out[k] + w0 * e0[k]) + w1 * e1[k]
    else:
        w0 = weights[t]
        e0 = windows[offsets[t] :]
        if fresh:
            for k in range(lanes):
                out[k] = 0.0 + w0 * e0[k]
        else:
            for k in range(lanes):
                out[k] = out[k] + w0 * e0[k]


@cached_njit
def _fill_windows(windows, plane, gram, gram_first, lower, first_row, window_start, rows, reach):
    """Gram rows laid out along the band rows first_row .. first_row + rows - 1: plane d (d = 0..reach), window of
    row i (lanes window_start[i - first_row] + k) holds ``G[i - d, lower[i] - reach + k]``, 0 outside the Gram
    band. A stencil term of slope (a, b) then reads plane a - row at one fixed lane offset for every cell."""
    for d in range(reach + 1):
        for row in range(rows):
            i = first_row + row
            begin, end = d * plane + window_start[row], d * plane + window_start[row + 1]
            r = i - d
            column0 = lower[i] - reach  # the window's first column
            low, high = column0, column0 + end - begin - 1  # the columns held, clipped to the Gram band's
            if r >= 0:
                low, high = max(low, gram_first[r]), min(high, gram_first[r] + gram.shape[1] - 1)
            if r < 0 or low > high:
                windows[begin:end] = 0.0
                continue
            windows[begin : begin + low - column0] = 0.0
            windows[begin + low - column0 : begin + high - column0 + 1] = gram[
                r, low - gram_first[r] : high - gram_first[r] + 1
            ]
            windows[begin + high - column0 + 1 : end] = 0.0


@cached_njit
def _dp_kernel(
    gram, gram_first, energy0, energy1, steps, term_start, term_row, term_column, term_weight, lower, upper, chunk_lanes
):
    """The DP table inside the band lower[i] <= j <= upper[i], compiled.

    cost[i, j - lower[i]] is the least cost of a path from (0, 0) to (i, j); choice holds its last step: s < S is
    slope s, S the flat step (1, 0), S + 1 the step (0, 1). Row by row (a row depends on earlier rows and, through
    (0, 1), on itself from left to right); within a row, slope by slope in order, a step's cost is
    ``cost[pi, pj] + E0 + E1 - scale * cross`` and replaces the best so far only when strictly lower.

    The cross terms do not depend on the table, so they are computed ahead for chunks of rows: the Gram rows are
    copied into windows along the band rows (:func:`_fill_windows`), which makes every stencil term one fixed
    offset for all cells of a chunk, so each pass runs over all of the chunk's lanes (:func:`_add_terms`). Each
    cross term is the sum of its stencil's terms in stencil order from 0.0, as a plain loop would add them.
    O(cells * stencil terms).
    """
    n0, n1 = energy0.shape[0] - 1, energy1.shape[0] - 1
    slope_count = steps.shape[0]
    reach = 1
    for s in range(slope_count):
        reach = max(reach, steps[s, 0], steps[s, 1])
    width = 1
    for i in range(n0 + 1):
        width = max(width, upper[i] - lower[i] + 1)
    cost = np.full((n0 + 1, width), np.inf)
    choice = np.full((n0 + 1, width), -1, dtype=np.int16)
    cost[0, 0] = 0.0
    for k in range(1, upper[0] + 1):  # row 0 (lower[0] == 0): passing over the start of q1
        cost[0, k] = cost[0, k - 1] + energy1[k] - energy1[k - 1]
        choice[0, k] = slope_count + 1
    scales = np.empty(slope_count)
    for s in range(slope_count):
        a, b = steps[s, 0], steps[s, 1]
        scales[s] = 2.0 * np.sqrt(b * n0 / (a * n1)) * a / n0
    plane = max(chunk_lanes, width + reach) + reach + 1
    windows = np.empty((reach + 1) * plane)
    cross = np.empty((slope_count, plane))
    window_start = np.empty(n0 + 2, np.int64)
    offsets = np.empty(term_row.shape[0], np.int64)
    best = np.empty(width)
    first_row = 1
    while first_row <= n0:
        rows, lanes = 0, 0  # the chunk: rows first_row .. first_row + rows - 1, a window of width + reach each
        while first_row + rows <= n0:
            span = upper[first_row + rows] - lower[first_row + rows] + 1 + reach
            if rows > 0 and lanes + span > chunk_lanes:
                break
            window_start[rows] = lanes
            lanes += span
            rows += 1
        window_start[rows] = lanes
        _fill_windows(windows, plane, gram, gram_first, lower, first_row, window_start, rows, reach)
        for s in range(slope_count):
            a, b = steps[s, 0], steps[s, 1]
            t, last = term_start[s], term_start[s + 1]
            for term in range(t, last):
                offsets[term] = (a - term_row[term]) * plane + reach - b + term_column[term]
            while t < last:
                count = min(last - t, 12)
                count -= count % 2 if count > 1 else 0  # even, or 1
                _add_terms(cross[s], windows, offsets, term_weight, t, count, lanes, t == term_start[s])
                t += count
        for i in range(first_row, first_row + rows):
            low, high = lower[i], upper[i]
            best[:] = np.inf
            row_choice = choice[i]
            window = window_start[i - first_row]
            for s in range(slope_count):
                a, b = steps[s, 0], steps[s, 1]
                pi = i - a
                if pi < 0:
                    continue
                j_low = max(low, lower[pi] + b)
                j_high = min(high, upper[pi] + b)
                if j_low > j_high:
                    continue
                count = j_high - j_low + 1
                accumulated = cross[s, window + j_low - low : window + j_low - low + count]
                scale = scales[s]
                e0 = energy0[i] - energy0[pi]
                offset = j_low - b - lower[pi]
                previous = cost[pi, offset : offset + count]
                ends, starts = energy1[j_low : j_low + count], energy1[j_low - b : j_low - b + count]
                target = best[j_low - low : j_low - low + count]
                picks = row_choice[j_low - low : j_low - low + count]
                for k in range(count):
                    total = previous[k] + e0 + ends[k] - starts[k] - scale * accumulated[k]
                    if total < target[k]:
                        target[k] = total
                        picks[k] = s
            pi = i - 1  # the flat step (1, 0): q1 pauses while q0 moves on
            e0 = energy0[i] - energy0[pi]
            for j in range(max(low, lower[pi]), min(high, upper[pi]) + 1):
                total = cost[pi, j - lower[pi]] + e0
                if total < best[j - low]:
                    best[j - low] = total
                    row_choice[j - low] = slope_count
            for k in range(1, high - low + 1):  # the step (0, 1): a stretch of q1 passed over
                total = best[k - 1] + energy1[low + k] - energy1[low + k - 1]
                if total < best[k]:
                    best[k] = total
                    row_choice[k] = slope_count + 1
            for k in range(high - low + 1):
                cost[i, k] = best[k]
        first_row += rows
    return cost, choice


@cache
def _all_steps(max_step: int) -> np.ndarray:
    """The DP's steps in choice order: the slopes, then (1, 0) and (0, 1); shape (S + 2, 2)."""
    return np.array(slopes(max_step) + ((1, 0), (0, 1)), dtype=np.int64)


@dataclass(frozen=True, eq=False)
class _Curves:
    """What the DP tables of one pair of node SRVs share: q0 weighted by the inner product (N0 + 1, d), q1
    (N1 + 1, d) and its transpose, and both prefix energies (:func:`_prefix_energy`)."""

    q0w: np.ndarray
    q1: np.ndarray
    q1t: np.ndarray
    energy0: np.ndarray
    energy1: np.ndarray

    @classmethod
    def of(cls, q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray) -> "_Curves":
        contiguous = np.ascontiguousarray(q1)
        return cls(
            np.ascontiguousarray(q0 * diagonal),
            contiguous,
            np.ascontiguousarray(contiguous.T),
            _prefix_energy(q0, diagonal),
            _prefix_energy(q1, diagonal),
        )


def _dp_cost_table(q0, q1, diagonal, max_step, lower, upper):
    """Cost and choice tables of the DP in the band (see :func:`_dp_kernel`), with the steps in choice order.

    ``q0``, ``q1`` are node values (N0 + 1, d), (N1 + 1, d).
    """
    return _dp_table(_Curves.of(q0, q1, diagonal), max_step, lower, upper)


def _dp_table(curves: _Curves, max_step, lower, upper):
    """:func:`_dp_cost_table` on prepared curves. Only the Gram entries the band's stencils touch are computed
    (:func:`_gram_columns`); a full band uses one matrix product instead."""
    n1 = len(curves.q1) - 1
    slope_steps, *stencils = _stencil_terms(max_step)
    lower, upper = lower.astype(np.int64), upper.astype(np.int64)
    first, last = _gram_columns(lower, upper, int(slope_steps.max()), n1)
    if first.max() == 0 and last.min() == n1:  # the whole matrix: one BLAS product, on this thread only
        with _blas_threads().limit(limits=1, user_api="blas"):
            gram = curves.q0w @ curves.q1.T
    else:
        gram = _gram_band(curves.q0w, curves.q1t, first, last)
    energies = curves.energy0, curves.energy1
    bounds = lower, upper
    cost, choice = _dp_kernel(gram, first, *energies, slope_steps, *stencils, *bounds, CHUNK_LANES)  # type: ignore[call-arg]
    return cost, choice, _all_steps(max_step)


@cache
def _blas_threads() -> ThreadpoolController:
    """The BLAS thread pools, for running the Gram product on the calling thread alone: a DP is one thread's
    work (batches run one per worker process), and BLAS threads on busy cores only slow it down."""
    return ThreadpoolController()


@cached_njit
def _backtrack(choice, lower, steps):
    """Grid points (i, j) of the optimal path from (0, 0) to the table's last cell (N0, N1)."""
    i = choice.shape[0] - 1
    j = lower[i] + choice.shape[1] - 1
    while j - lower[i] >= choice.shape[1] or choice[i, j - lower[i]] < 0:  # N1 is the last cell of row N0
        j -= 1
    path_i = np.empty(choice.shape[0] + j + 1, np.int64)
    path_j = np.empty(choice.shape[0] + j + 1, np.int64)
    count = 0
    path_i[0], path_j[0] = i, j
    while i > 0 or j > 0:
        s = choice[i, j - lower[i]]
        i, j = i - steps[s, 0], j - steps[s, 1]
        count += 1
        path_i[count], path_j[count] = i, j
    return path_i[count::-1].copy(), path_j[count::-1].copy()


@cached_njit
def _coarsen(q):
    """Node values (ceil(N / 2) + 1, d) of the piecewise-linear q (N + 1, d) at half as many evenly spaced nodes,
    compiled: node m sits at position m N / M (node units) in the interval k with fraction f, ``(1 - f) Q[k] + f
    Q[k + 1]``."""
    n = q.shape[0] - 1
    coarse = (n + 1) // 2
    spacing = n / coarse
    half = np.empty((coarse + 1, q.shape[1]))
    for m in range(coarse + 1):
        position = m * spacing
        node = min(max(int(np.floor(position)), 0), max(n - 1, 0))
        fraction = position - node
        for k in range(q.shape[1]):
            half[m, k] = (1 - fraction) * q[node, k] + fraction * q[node + 1, k]
    return half


def _band_around(path_t, path_phi, n0, n1, band):
    """For rows 0..n0, the column range within ``band`` cells of the path (t, phi) scaled to the grid.

    The bounds are non-decreasing and consecutive rows overlap, so the band always holds a path of flat steps from
    (0, 0) to (n0, n1).
    """
    centre = np.interp(np.arange(n0 + 1) / n0, path_t, path_phi) * n1
    # the path between rows can move faster than one column per row: widen by the local slope too
    spread = np.abs(np.gradient(centre)) + band
    lower = np.clip(np.floor(centre - spread), 0, n1).astype(np.int64)
    upper = np.clip(np.ceil(centre + spread), 0, n1).astype(np.int64)
    lower, upper = np.minimum.accumulate(lower[::-1])[::-1], np.maximum.accumulate(upper)
    lower[0], upper[-1] = 0, n1
    lower[1:] = np.minimum(lower[1:], upper[:-1])
    return lower, upper


def _touches_edge(path_i, path_j, lower, upper, n1) -> bool:
    """Whether the path meets a band edge that is not the table's own (so the band may have constrained it)."""
    low, high = lower[path_i], upper[path_i]
    return bool(np.any((path_j == low) & (low > 0)) or np.any((path_j == high) & (high < n1)))


def _guides(q0, q1, diagonal, band):
    """Paths (t, phi) to build the band on, from the curves with half the nodes, found in two ways that fail
    differently: with the slopes of the coarse levels, coarse-to-fine again (recursively); and over the whole
    half-size table with the guide's few steps (slopes with a, b <= ``GUIDE_MAX_STEP`` and the flat steps), which
    cannot be misled by a coarser level. The band is the union of the bands around both, so it holds the optimum's
    basin when either finds it (on the 511 real pairs of the exactness sweep, band 16, the worst excess over the full
    table is 2.0 % with the first guide alone, 3.6 % with the second alone and 0.61 % with both)."""
    half0, half1 = _coarsen(q0), _coarsen(q1)
    curves = _Curves.of(half0, half1, diagonal)
    coarse_i, coarse_j, _ = _solve(half0, half1, diagonal, COARSE_MAX_STEP, band, True, curves)
    m0, m1 = len(half0) - 1, len(half1) - 1
    guides = [(coarse_i / m0, coarse_j / m1)]
    if (m0 + 1) * (m1 + 1) <= GUIDE_TABLE_CELLS:
        full = np.zeros(m0 + 1, np.int64), np.full(m0 + 1, m1, np.int64)
        _, choice, steps = _dp_table(curves, GUIDE_MAX_STEP, *full)
        guide_i, guide_j = _backtrack(choice, full[0], steps)
        guides.append((guide_i / m0, guide_j / m1))
    return guides


def _solve(q0, q1, diagonal, max_step, band, coarse_to_fine, curves=None):
    """Grid path (i, j) of the optimal warp and the number of band refinements.

    Small tables (or ``coarse_to_fine`` off) are solved whole. Large ones: guide paths (:func:`_guides`), then the
    full problem in the band around them; where the optimum touches the band's edge, the band is widened around it (its
    half-width doubled) and solved again. ``curves``: the pair's :class:`_Curves`, if already made.
    """
    n0, n1 = len(q0) - 1, len(q1) - 1
    curves = curves or _Curves.of(q0, q1, diagonal)
    full = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, n1, np.int64)
    if not coarse_to_fine or (n0 + 1) * (n1 + 1) <= FULL_TABLE_CELLS or min(n0, n1) <= 4 * max_step:
        _, choice, steps = _dp_table(curves, max_step, *full)
        return (*_backtrack(choice, full[0], steps), 0)
    bands = [_band_around(t, phi, n0, n1, band) for t, phi in _guides(q0, q1, diagonal, band)]
    lower, upper = np.min([b[0] for b in bands], axis=0), np.max([b[1] for b in bands], axis=0)
    width = band
    for refinements in range(MAX_REFINEMENTS + 1):
        _, choice, steps = _dp_table(curves, max_step, lower, upper)
        path_i, path_j = _backtrack(choice, lower, steps)
        whole = np.all(lower == 0) and np.all(upper == n1)
        if whole or not _touches_edge(path_i, path_j, lower, upper, n1):
            return path_i, path_j, refinements
        width *= 2
        wider = _band_around(path_i / n0, path_j / n1, n0, n1, width)
        lower, upper = np.minimum(lower, wider[0]), np.maximum(upper, wider[1])
    _, choice, steps = _dp_table(curves, max_step, *full)
    return (*_backtrack(choice, full[0], steps), MAX_REFINEMENTS + 1)


def _pins(landmarks, n0: int, n1: int) -> list[tuple[int, int]]:
    """(0, 0), the landmark grid points sorted, (n0, n1); they must rise in both coordinates (ties allowed)."""
    points = sorted({(int(i), int(j)) for i, j in (landmarks or ())})
    pins = [(0, 0)] + [p for p in points if p not in ((0, 0), (n0, n1))] + [(n0, n1)]
    for (ia, ja), (ib, jb) in zip(pins[:-1], pins[1:]):
        if not (0 <= ia <= ib <= n0 and 0 <= ja <= jb <= n1):
            raise ArgumentError(f"landmarks {(ia, ja)} and {(ib, jb)} cross: a warp cannot pass through both")
    return pins


def _solve_piece(q0, q1, diagonal, n0, n1, max_step, band, coarse_to_fine):
    """The optimal path through one piece between landmarks, in the piece's grid, and its refinements.

    A piece spanning m0 of q0's n0 intervals and m1 of q1's n1 is the whole problem for its own curves with q1
    scaled by ``sqrt((m1 / n1) / (m0 / n0))`` (the cost scales by m0 / n0), so it is solved like one; ``q0`` and
    ``q1`` are the piece's node values (m0 + 1, d) and (m1 + 1, d).
    """
    m0, m1 = len(q0) - 1, len(q1) - 1
    if m0 == 0 or m1 == 0:  # a pure pause or pass-over
        return (
            np.zeros(m1 + 1, np.int64) if m0 == 0 else np.arange(m0 + 1),
            np.arange(m1 + 1) if m0 == 0 else np.zeros(m0 + 1, np.int64),
            0,
        )
    ratio = (m1 / n1) / (m0 / n0)
    return _solve(q0, q1 if ratio == 1.0 else q1 * np.sqrt(ratio), diagonal, max_step, band, coarse_to_fine)


def elastic_distance(
    q0: np.ndarray,
    q1: np.ndarray,
    diagonal: np.ndarray,
    *,
    max_step: int = 7,
    coarse_to_fine: bool = True,
    band: int = BAND,
    identity_cost: np.ndarray | None = None,
    landmarks: list[tuple[int, int]] | None = None,
) -> ElasticResult:
    """The elastic distance from q0 (N0, d) to q1 (N1, d), the warp acting on q1.

    Parameters
    ----------
    q0, q1 : ndarray, shapes (N0 + 1, d) and (N1 + 1, d)
        SRV node values at t_k = k / N, linear between nodes.
    diagonal : ndarray, shape (d,)
        The inner product.
    max_step : int
        Slopes (a, b) with a, b <= max_step, besides the flat steps.
    coarse_to_fine : bool
        Solve large tables coarse-to-fine in a band (refined until the optimum is inside it); else the full table.
    band : int
        Initial half-width, in grid cells, of the band around the coarse path.
    identity_cost : ndarray, shape (d,), optional
        ``warp_cost`` of the identity warp, if already known.
    landmarks : list of (i, j), optional
        Grid points (nodes i of q0 and j of q1) the warp must pass through.

    Returns
    -------
    ElasticResult
        Its distance is evaluated exactly for the warp found. Without landmarks it is never more than d_P (the
        identity warp, off the grid when N0 != N1, is taken where it is better).
    """
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    n0, n1 = len(q0) - 1, len(q1) - 1
    pins = _pins(landmarks, n0, n1)
    path_i, path_j, refinements = [np.zeros(1, np.int64)], [np.zeros(1, np.int64)], 0
    for (ia, ja), (ib, jb) in zip(pins[:-1], pins[1:]):
        piece = q0[ia : ib + 1], q1[ja : jb + 1]
        piece_i, piece_j, refined = _solve_piece(*piece, diagonal, n0, n1, max_step, band, coarse_to_fine)
        path_i.append(piece_i[1:] + ia)
        path_j.append(piece_j[1:] + ja)
        refinements += refined
    found = Warp(np.concatenate(path_i) / n0, np.concatenate(path_j) / n1)
    per_coordinate = warp_cost(q0, q1, diagonal, found)
    fallback = False
    if landmarks is None:
        if identity_cost is None:
            identity_cost = warp_cost(q0, q1, diagonal, Warp.identity())
        if identity_cost.sum() < per_coordinate.sum():
            found, per_coordinate, fallback = Warp.identity(), identity_cost, True
    return ElasticResult(float(np.sqrt(max(per_coordinate.sum(), 0.0))), found, per_coordinate, refinements, fallback)


def pinned(warp: Warp, grid: list[tuple[float, float]], exact: list[tuple[float, float]]) -> Warp:
    """``warp`` moved to pass exactly through the points ``exact`` instead of the grid points ``grid`` it passes.

    ``grid`` and ``exact`` are matching lists of (t, phi) in [0, 1], both non-decreasing in each coordinate, without
    (0, 0) and (1, 1); each grid point must be a knot of ``warp`` (as the landmark pins of :func:`elastic_distance`
    are). Between consecutive points each coordinate is mapped affinely from the grid span onto the exact span
    (where the grid span is empty, by the fraction of the piece's L1 length), so the warp stays non-decreasing.
    """
    t, phi = np.asarray(warp.t, float), np.asarray(warp.phi, float)
    knots = np.column_stack([t, phi])
    anchors_grid = np.array([(0.0, 0.0)] + list(grid) + [(1.0, 1.0)], dtype=float)
    anchors_exact = np.array([(0.0, 0.0)] + list(exact) + [(1.0, 1.0)], dtype=float)
    positions, start = [0], 0
    for point in anchors_grid[1:-1]:  # the knot index of each grid point, in path order
        hits = np.flatnonzero(np.all(np.abs(knots[start:] - point) <= 1e-12, axis=1))
        if not len(hits):
            raise ValueError(f"the warp does not pass through the grid point {tuple(point)}")
        start += int(hits[0])
        positions.append(start)
    positions.append(len(knots) - 1)
    pieces = []
    for k in range(len(positions) - 1):
        piece = knots[positions[k] : positions[k + 1] + 1]
        if len(piece) == 1:  # two anchors on one knot: a straight segment between their exact points
            piece = np.repeat(piece, 2, axis=0)
        low, high = anchors_grid[k], anchors_grid[k + 1]
        target_low, target_high = anchors_exact[k], anchors_exact[k + 1]
        along = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(piece, axis=0)).sum(axis=1))])
        fraction = along / along[-1] if along[-1] > 0 else np.linspace(0.0, 1.0, len(piece))
        mapped = np.empty_like(piece)
        for c in range(2):
            span = high[c] - low[c]
            share = (piece[:, c] - low[c]) / span if span > 0 else fraction
            mapped[:, c] = target_low[c] + share * (target_high[c] - target_low[c])
        pieces.append(mapped if k == 0 else mapped[1:])
    path = np.maximum.accumulate(np.clip(np.concatenate(pieces), 0.0, 1.0), axis=0)
    return Warp(path[:, 0], path[:, 1])


def warp_pieces(n0: int, n1: int, warp: Warp) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pieces of t in [0, 1] on which q0 (n0 intervals) and q1 o phi (n1 intervals) are linear and phi' constant.

    Breakpoints are q0's nodes, the pullbacks of q1's nodes and the warp's knots. Returns (lengths (P,), q0's
    position at each piece's ends (P, 2) and q1's at phi of them (P, 2), both in node units, and sqrt(phi') (P,)).
    Vertical parts of the warp have no length in t and are not among them (see :func:`warp_cost`).
    """
    t, phi = np.asarray(warp.t, float), np.asarray(warp.phi, float)
    grid1_pullback = np.interp(np.arange(n1 + 1) / n1, phi, t)  # phi^-1 of q1's nodes
    points = np.unique(np.concatenate([np.arange(n0 + 1) / n0, t, grid1_pullback]))
    middles = (points[:-1] + points[1:]) / 2
    segment = np.clip(np.searchsorted(t, middles) - 1, 0, len(t) - 2)  # a proper or flat piece: dt > 0 there
    slope = np.diff(phi)[segment] / np.diff(t)[segment]
    ends = np.stack([points[:-1], points[1:]], axis=1)
    mapped = phi[segment][:, None] + slope[:, None] * (ends - t[segment][:, None])
    return np.diff(points), ends * n0, np.clip(mapped, 0.0, 1.0) * n1, np.sqrt(slope)


def turning_sums(
    q0: np.ndarray,
    q1: np.ndarray,
    diagonal: np.ndarray,
    warp: Warp,
    first: np.ndarray,
    second: np.ndarray,
    *,
    pieces: tuple | None = None,
) -> tuple[float, float]:
    """For the heading fit: ``A = sum_k w_k int sqrt(phi') (a0 a1 + b0 b1)`` and ``B = ... (b0 a1 - a0 b1)`` along
    ``warp``, with (a, b) the coordinate pairs (``first[m]``, ``second[m]``) of q0 and of q1 o phi."""
    q0, q1 = np.ascontiguousarray(q0, dtype=float), np.ascontiguousarray(q1, dtype=float)
    pieces = pieces or warp_pieces(len(q0) - 1, len(q1) - 1, warp)
    return _turning_sums(  # type: ignore[call-arg]  # numba's dispatcher hides the signature
        q0,
        q1,
        *pieces,
        first.astype(np.int64),
        second.astype(np.int64),
        np.ascontiguousarray(diagonal[first], dtype=float),
    )


def interpolate(q: np.ndarray, position: np.ndarray) -> np.ndarray:
    """The piecewise-linear node function q (N + 1, d) at ``position`` (node units, any shape), shape (..., d)."""
    node, fraction = _hats(position, len(q) - 1)
    return (1.0 - fraction)[..., None] * q[node] + fraction[..., None] * q[node + 1]


@cached_njit
def _squared_integral(q, starts, stops):
    """``sum_m int_{starts_m}^{stops_m} q^2`` per coordinate of the piecewise-linear node function q (N + 1, d),
    exactly, compiled: over the part [u0, u1] (fractions) of node interval k, with f = q_k and D = q_k+1 - q_k,
    ``int = h (F(u1) - F(u0))``, ``F(u) = f^2 u + f D u^2 + D^2 u^3 / 3``."""
    n, dimension = q.shape[0] - 1, q.shape[1]
    total = np.zeros(dimension)
    for m in range(starts.shape[0]):
        low, high = starts[m] * n, stops[m] * n
        k = min(max(int(np.floor(low)), 0), n - 1)
        while k < n and k < high:
            u0, u1 = max(low - k, 0.0), min(high - k, 1.0)
            if u1 > u0:
                for c in range(dimension):
                    f, step = q[k, c], q[k + 1, c] - q[k, c]
                    upper = f * f * u1 + f * step * u1 * u1 + step * step * u1 * u1 * u1 / 3.0
                    lower = f * f * u0 + f * step * u0 * u0 + step * step * u0 * u0 * u0 / 3.0
                    total[c] += (upper - lower) / n
            k += 1
    return total


@cached_njit
def _turning_sums(q0, q1, lengths, position0, position1, root, first, second, weights):
    """The heading fit's sums ``(sum w int (a0 a1 + b0 b1), sum w int (b0 a1 - a0 b1))`` over the warp's pieces,
    with a, b the coordinates ``first`` and ``second`` of q0 and of ``root`` times q1 o phi, compiled; on each
    piece ``int f g = l / 6 (2 f_a g_a + f_a g_b + f_b g_a + 2 f_b g_b)``."""
    n0, n1 = q0.shape[0] - 1, q1.shape[0] - 1
    along, across = 0.0, 0.0
    a0 = np.empty(2)
    b0 = np.empty(2)
    a1 = np.empty(2)
    b1 = np.empty(2)
    nodes = np.empty((2, 2), np.int64)  # per end of a piece: the intervals of q0 and q1 holding it
    fractions = np.empty((2, 2))
    for p in range(lengths.shape[0]):
        for end in range(2):
            x, y = position0[p, end], position1[p, end]
            nodes[end, 0] = min(max(int(np.floor(x)), 0), max(n0 - 1, 0))
            nodes[end, 1] = min(max(int(np.floor(y)), 0), max(n1 - 1, 0))
            fractions[end, 0], fractions[end, 1] = x - nodes[end, 0], y - nodes[end, 1]
        for m in range(first.shape[0]):
            c, d = first[m], second[m]
            for end in range(2):
                i, j = nodes[end, 0], nodes[end, 1]
                f, g = fractions[end, 0], fractions[end, 1]
                a0[end] = (1.0 - f) * q0[i, c] + f * q0[i + 1, c]
                b0[end] = (1.0 - f) * q0[i, d] + f * q0[i + 1, d]
                a1[end] = root[p] * ((1.0 - g) * q1[j, c] + g * q1[j + 1, c])
                b1[end] = root[p] * ((1.0 - g) * q1[j, d] + g * q1[j + 1, d])
            scale = weights[m] * lengths[p] / 6.0
            along += scale * (
                2 * a0[0] * a1[0]
                + a0[0] * a1[1]
                + a0[1] * a1[0]
                + 2 * a0[1] * a1[1]
                + 2 * b0[0] * b1[0]
                + b0[0] * b1[1]
                + b0[1] * b1[0]
                + 2 * b0[1] * b1[1]
            )
            across += scale * (
                2 * b0[0] * a1[0]
                + b0[0] * a1[1]
                + b0[1] * a1[0]
                + 2 * b0[1] * a1[1]
                - 2 * a0[0] * b1[0]
                - a0[0] * b1[1]
                - a0[1] * b1[0]
                - 2 * a0[1] * b1[1]
            )
    return along, across


@cached_njit
def _piece_costs(q0, q1, lengths, position0, position1, root):
    """``sum_pieces int (q0 - root q1 o phi)^2`` per coordinate, compiled: each piece's integrand is the square of a
    linear function, ``l / 3 (d_a^2 + d_a d_b + d_b^2)`` from its values d at the piece's ends."""
    dimension = q0.shape[1]
    n0, n1 = q0.shape[0] - 1, q1.shape[0] - 1
    cost = np.zeros(dimension)
    start = np.empty(dimension)
    for p in range(lengths.shape[0]):
        for end in range(2):
            x, y = position0[p, end], position1[p, end]
            i = min(max(int(np.floor(x)), 0), max(n0 - 1, 0))
            j = min(max(int(np.floor(y)), 0), max(n1 - 1, 0))
            f, g = x - i, y - j
            weight = lengths[p] / 3.0
            for k in range(dimension):
                value = (1.0 - f) * q0[i, k] + f * q0[i + 1, k] - root[p] * ((1.0 - g) * q1[j, k] + g * q1[j + 1, k])
                if end == 0:
                    start[k] = value
                else:
                    cost[k] += weight * (start[k] * start[k] + start[k] * value + value * value)
    return cost


def warp_cost(
    q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray, warp: Warp, *, pieces: tuple | None = None
) -> np.ndarray:
    """Per coordinate k, ``diagonal_k int (q0_k - sqrt(phi') q1_k o phi)^2``, exactly, shape (d,).

    ``q0``, ``q1`` are node values (N0 + 1, d), (N1 + 1, d). On the warp's proper and flat pieces
    (:func:`warp_pieces`) the integrand is the square of a linear function (a flat piece, phi' = 0, costs
    ``int |q0|^2``); its vertical pieces cost ``int |q1|^2`` over the part of q1 passed over. Swapping q0 and q1 and
    inverting the warp gives the same cost. ``pieces`` are the warp's :func:`warp_pieces`, if already known.
    """
    q0, q1 = np.ascontiguousarray(q0, dtype=float), np.ascontiguousarray(q1, dtype=float)
    cost = _piece_costs(q0, q1, *(pieces or warp_pieces(len(q0) - 1, len(q1) - 1, warp)))
    t, phi = np.asarray(warp.t, float), np.asarray(warp.phi, float)
    jumps = np.flatnonzero((np.diff(t) == 0) & (np.diff(phi) > 0))  # int |q1|^2 d phi over each
    if len(jumps):
        cost = cost + _squared_integral(q1, phi[jumps].copy(), phi[jumps + 1].copy())
    return diagonal * cost


def warp_distance(q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray, warp: Warp) -> float:
    """``|| q0 - (q1 o phi) sqrt(phi') ||`` for the given warp, exactly."""
    return float(np.sqrt(max(warp_cost(q0, q1, diagonal, warp).sum(), 0.0)))


def parametrized_distance(q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray) -> float:
    """d_P: ``|| q0 - q1 ||_L2`` on [0, 1] of node values (N0 + 1, d) and (N1 + 1, d), exactly."""
    return warp_distance(q0, q1, diagonal, Warp.identity())
