"""Proven lower bounds on the elastic distance that need no dynamic program (docs/METHOD.md section 14).

Each motion gets a short vector of numbers that no time warp and no turn about the up axis can change
(:func:`bound_vector`); the Euclidean distance between two motions' vectors is at most their distance, whatever the
geometry, the heading and the DP's settings (:func:`lower_bound`, proof below). Nearest-neighbour search
(:mod:`mocapshape.batch.nearest`) computes a pair only where this bound cannot rule it out.

The vector (the *signed energy* summary)
    For an SRV q (node values, linear between nodes, on [0, 1]) with weights w (``Configuration.diagonal``):

    - each *fixed coordinate* c (every coordinate with a fixed heading; with a free heading, the up coordinate of
      the factors a turn moves and every coordinate of the others): ``sqrt(w_c int (q_c^+)^2)`` and
      ``sqrt(w_c int (q_c^-)^2)``, the norms of its positive and negative parts;
    - each *turning plane* p (free heading: the two horizontal coordinates of a factor a turn moves, of equal weight
      w_p, since the weights repeat per factor): ``sqrt(w_p int |q_p|^2)``.

    The integrals are exact for the piecewise-linear node SRV: on an interval of length h from a to b,
    ``int (x^+)^2 = h (a^2 + a b + b^2) / 3`` where a, b >= 0, 0 where a, b <= 0, and ``h a^3 / (3 (a - b))``
    (or ``h b^3 / (3 (b - a))``) where the interval crosses 0.

The bound: ``d(q0, q1)^2 >= |v(q0) - v(q1)|^2``
    *What is bounded.* Every distance the library reports for a pair matched whole against whole (fixed ends) is the
    exact cost of some warp and some turn R about the up axis (the identity for a fixed heading):
    ``D^2 = sum_c w_c int_0^L (Q0_c - (R Q1)_c)^2 ds``, where a non-decreasing path (a, b): [0, L] -> [0, 1]^2
    from (0, 0) to (1, 1) is the warp, with its flat and vertical pieces (pauses, passed-over stretches), and
    ``Q0 = (q0 o a) sqrt(a')``, ``Q1 = (q1 o b) sqrt(b')``. That is what :func:`~mocapshape.elastic.warp_cost`
    evaluates, exactly (each piece's integrand is a quadratic it integrates in closed form), for the DP's optimum,
    the banded optimum, the identity fallback, every angle of the free heading's search and d_P (the identity
    warp); so the bound holds for every one of them, and for the infimum d_S itself.

    *Invariance.* For g(x) = x^+, x^- or |x| (g(0) = 0, positively homogeneous: g(r x) = r g(x) for r >= 0),
    ``int_0^L g(Q0_c)^2 ds = int_0^L g(q0_c(a(s)))^2 a'(s) ds = int_0^1 g(q0_c(t))^2 dt`` (a is monotone from 0
    onto 1), and likewise for Q1 and for the norm of a plane. A turn about the up axis rotates each turning plane
    (the norm |.|_p is unchanged pointwise, its two weights being equal) and leaves up coordinates alone. So
    ``|| g((R Q1)_c) ||_{L^2[0, L]}`` equals the corresponding entry of v(q1) / sqrt(w_c).

    *Pointwise.* For reals x, y: ``(x - y)^2 >= (x^+ - y^+)^2 + (x^- - y^-)^2`` (equal where the signs agree; for
    x >= 0 >= y, ``(x + |y|)^2 >= x^2 + y^2``); for vectors of a plane, ``|x - y| >= | |x| - |y| |``.

    *Integrated.* Integrating the pointwise inequalities over s and applying the reverse triangle inequality of
    L^2, ``int (f - g)^2 >= (||f|| - ||g||)^2``, term by term (f = Q0_c^+, g = (R Q1)_c^+, and so on), then summing
    with the weights w_c >= 0: ``D^2 >= |v(q0) - v(q1)|^2``.  QED.

    The split into signs and planes makes the bound tighter than one norm per factor (on the 4,950 Bandai-2 pairs
    under the default metric, a mean of 72 % of the distance against 70 %; at most 96 %); it is no bound for
    window matching (free ends: only a window of the longer curve is matched), where search computes the pair.

Rounding: ``warp_cost`` sums a few thousand rounded terms, so a computed D^2 can fall short of the exact one by
about 1e-13 of the energies. :func:`lower_bound` subtracts :data:`SLACK` ``* (E0 + E1)`` (the two weighted SRV
energies) from the squared bound, far beyond that and far below any distance that matters.

Bounds tried and not kept (measured on the 100 Bandai-2 clips): energies over time segments (the cut points of one
curve against cells of the other's cumulative energy, with a small DP over the cells) are weaker than the whole-curve
bound unless the cells are very fine (4 segments x 16 cells: 70 % mean, 143 us a pair); projections of each turning
plane on several axes, minimized over the turn, gain under 2 points of the mean ratio even before the slack that
their grid of angles needs.

Public names: SLACK, bound_vector, bound_vectors, lower_bound, lower_bounds.
"""

from collections.abc import Sequence

import numpy as np

from ..geometry.heading import Heading

SLACK = 1e-9


def _positive_energy(x: np.ndarray) -> np.ndarray:
    """``int_0^1 (x^+)^2`` per column of a piecewise-linear node function x (N + 1, k), exactly."""
    n = len(x) - 1
    a, b = x[:-1], x[1:]
    whole = (a * a + a * b + b * b) / 3.0
    with np.errstate(divide="ignore", invalid="ignore"):
        crossing = np.where(a > 0, a**3 / (3.0 * (a - b)), b**3 / (3.0 * (b - a)))
    value = np.where((a >= 0) & (b >= 0), whole, np.where((a <= 0) & (b <= 0), 0.0, crossing))
    return value.sum(axis=0) / n


def _energy(x: np.ndarray) -> np.ndarray:
    """``int_0^1 x^2`` per column of a piecewise-linear node function x (N + 1, k), exactly."""
    a, b = x[:-1], x[1:]
    return ((a * a + a * b + b * b) / 3.0).sum(axis=0) / (len(x) - 1)


def _layout(dimension: int, heading: Heading | None, free: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(fixed coordinates, first and second coordinate of each turning plane)."""
    if not free or heading is None or not np.any(heading.factors):
        return np.arange(dimension), np.zeros(0, np.int64), np.zeros(0, np.int64)
    first, second = heading.planes()
    turning = np.zeros(dimension, bool)
    turning[first] = turning[second] = True
    return np.flatnonzero(~turning), first, second


def bound_vector(
    q: np.ndarray, diagonal: np.ndarray, heading: Heading | None = None, free: bool = False
) -> tuple[np.ndarray, float]:
    """The signed energy summary of one SRV and its weighted energy ``int |q|^2_w``.

    Parameters
    ----------
    q : ndarray, shape (N + 1, d)
        Node SRV (linear between nodes) on [0, 1].
    diagonal : ndarray, shape (d,)
        The inner product's weights (``Configuration.diagonal``).
    heading : Heading, optional
        Which factors a turn moves (``Configuration.heading``); used when ``free``.
    free : bool
        The metric's heading is free: the turning factors' horizontal planes enter by their norms only.

    Returns
    -------
    (ndarray, shape (2 F + P,), float)
        The vector (positive and negative norms of the F fixed coordinates, norms of the P turning planes) and the
        energy.
    """
    q = np.asarray(q, dtype=float)
    w = np.asarray(diagonal, dtype=float)
    fixed, first, second = _layout(q.shape[1], heading, free)
    columns = q[:, fixed]
    positive = w[fixed] * _positive_energy(columns)
    negative = w[fixed] * _positive_energy(-columns)
    planes = w[first] * (_energy(q[:, first]) + _energy(q[:, second]))
    vector = np.sqrt(np.maximum(np.concatenate([positive, negative, planes]), 0.0))
    return vector, float(np.sum(w * _energy(q)))


def bound_vectors(
    qs: Sequence[np.ndarray], diagonal: np.ndarray, heading: Heading | None = None, free: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bound_vector` of each SRV: vectors (motions, 2 F + P) and energies (motions,)."""
    found = [bound_vector(q, diagonal, heading, free) for q in qs]
    if not found:
        return np.zeros((0, 0)), np.zeros(0)
    return np.array([vector for vector, _ in found]), np.array([energy for _, energy in found])


def lower_bound(v0: np.ndarray, e0: float, v1: np.ndarray, e1: float) -> float:
    """A lower bound on the distance of two motions from their summaries (vector, energy): ``|v0 - v1|``, less the
    rounding :data:`SLACK` (module docstring)."""
    squared = float(np.sum((np.asarray(v0) - np.asarray(v1)) ** 2)) - SLACK * (e0 + e1)
    return float(np.sqrt(max(squared, 0.0)))


def lower_bounds(vectors: np.ndarray, energies: np.ndarray, i: int, among: np.ndarray | None = None) -> np.ndarray:
    """:func:`lower_bound` of motion ``i`` against each of ``among`` (indices; default all), shape (len(among),)."""
    among = np.arange(len(vectors)) if among is None else np.asarray(among, dtype=np.int64)
    squared = np.sum((vectors[among] - vectors[i]) ** 2, axis=1) - SLACK * (energies[among] + energies[i])
    return np.sqrt(np.maximum(squared, 0.0))
