"""The DP's steps and one DP table: slopes, their exact cross-term stencils, the prepared curves of a pair and the
table in a band (computing only the Gram entries its stencils read).

Public names: slopes.
"""

from dataclasses import dataclass
from functools import cache
from math import gcd

import numpy as np
from threadpoolctl import ThreadpoolController

from ..memory import DP_CELL_BYTES, check_memory
from ._kernel import CHUNK_LANES, _backtrack, _dp_kernel, _gram_band, _gram_columns, _prefix_energy, _trace
from .warp import FIXED, Ends


@cache
def slopes(max_step: int) -> tuple[tuple[int, int], ...]:
    """Steps (a, b) with gcd(a, b) = 1 and 1 <= a, b <= max_step."""
    return tuple((a, b) for a in range(1, max_step + 1) for b in range(1, max_step + 1) if gcd(a, b) == 1)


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


def _dp_table(curves: _Curves, max_step, lower, upper, ends: Ends = FIXED):
    """:func:`_dp_cost_table` on prepared curves, with the start cells of ``ends``. Only the Gram entries the band's
    stencils touch are computed (:func:`_gram_columns`); a full band uses one matrix product instead."""
    n1 = len(curves.q1) - 1
    slope_steps, *stencils = _stencil_terms(max_step)
    lower, upper = lower.astype(np.int64), upper.astype(np.int64)
    cells = float(len(lower)) * float(np.max(upper - lower) + 1 + slope_steps.max())
    check_memory(
        cells * DP_CELL_BYTES,
        f"a time-warp table of {len(lower):,} x {n1 + 1:,} analysis frames",
        by_option=False,  # the inputs' lengths at the analysis rate make it
    )
    first, last = _gram_columns(lower, upper, int(slope_steps.max()), n1)
    if first.max() == 0 and last.min() == n1:  # the whole matrix: one BLAS product, on this thread only
        with _blas_threads().limit(limits=1, user_api="blas"):
            gram = curves.q0w @ curves.q1.T
    else:
        gram = _gram_band(curves.q0w, curves.q1t, first, last)
    energies = curves.energy0, curves.energy1
    bounds, starts = (lower, upper), ends.start_free
    cost, choice = _dp_kernel(gram, first, *energies, slope_steps, *stencils, *bounds, CHUNK_LANES, *starts)  # type: ignore[call-arg]
    return cost, choice, _all_steps(max_step)


def _optimal_path(curves: _Curves, max_step, lower, upper, ends: Ends = FIXED):
    """Grid points (i, j) of the optimal path in the band, from its start cell to its end cell (:func:`_end_cell`)."""
    cost, choice, steps = _dp_table(curves, max_step, lower, upper, ends)
    if not any(ends.end_free):
        return _backtrack(choice, lower, steps)
    return _trace(choice, lower, steps, *_end_cell(cost, lower, upper, len(curves.q1) - 1, ends))


def _end_cell(cost, lower, upper, n1: int, ends: Ends) -> tuple[int, int]:
    """The cell the optimal path ends in: (N0, N1), or with free ends the cheapest of row N0 (the second curve's
    end free) and of column N1 (the first's), the first of equal ones in that order."""
    n0 = len(cost) - 1
    cells = [(n0, n1)]
    if ends.end_free[1]:
        cells = [(n0, j) for j in range(lower[n0], upper[n0] + 1)]
    if ends.end_free[0]:
        cells += [(i, n1) for i in range(n0 + 1) if upper[i] == n1 and not (i == n0 and ends.end_free[1])]
    values = [cost[i, j - lower[i]] for i, j in cells]
    i, j = cells[int(np.argmin(values))]
    return int(i), int(j)


@cache
def _blas_threads() -> ThreadpoolController:
    """The BLAS thread pools, for running the Gram product on the calling thread alone: a DP is one thread's
    work (batches run one per worker process), and BLAS threads on busy cores only slow it down."""
    return ThreadpoolController()
