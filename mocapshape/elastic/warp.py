"""Warps and their exact pricing: the Warp type, pinning a warp to exact points, the pieces on which a warp and both
curves are linear, and the exact cost of any warp (so every warp the DP finds, or a caller builds, is priced the same).

Public names: Warp, Ends, FIXED, pinned, warp_pieces, warp_cost, warp_distance, parametrized_distance, turning_sums,
interpolate.
"""

from dataclasses import dataclass

import numpy as np

from ..jit import cached_njit


@dataclass(frozen=True)
class Warp:
    """A non-decreasing piecewise-linear path through knots (t[k], phi[k]), from (0, 0) to (1, 1) unless its ends
    were free (:class:`Ends`): then from (t[0], phi[0]) to (t[-1], phi[-1]), a window of either curve.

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

    def window(self, axis: int = 1) -> tuple[float, float]:
        """The part of one curve's parameter the warp spans: (t[0], t[-1]) for ``axis`` 0 (the first curve),
        (phi[0], phi[-1]) for 1 (the second); (0, 1) where that curve's ends are fixed."""
        knots = self.t if axis == 0 else self.phi
        return float(knots[0]), float(knots[-1])


@dataclass(frozen=True)
class Ends:
    """The boundary conditions of a warp: which ends are free, per axis (0: the first curve's t, 1: the second's phi).

    All fixed (the default) is phi(0) = 0 and phi(1) = 1: whole curve against whole curve. A free start on an axis
    lets the path begin anywhere on that axis at cost 0 (the part of that curve before it is matched to nothing and
    costs nothing), a free end lets it stop anywhere on it. Window matching (docs/METHOD.md section 13) frees both
    ends of the longer curve's axis, :meth:`window`: for the second curve, phi(0) = a and phi(1) = b with
    0 <= a <= b <= 1, found by the DP and returned as the warp's :meth:`Warp.window`.

    The window's length is not bounded by the DP: the least cost of reaching a cell does not record where its path
    began, so "b - a >= L" is not a condition on cells. A caller that needs a minimum window (docs/METHOD.md suggests
    0.5x to 2x the query's duration, since a window's distance depends on its length) checks ``warp.window(axis)`` of
    the result, and where it is too short, solves the windows it allows with fixed ends (slices of the longer curve's
    nodes, ``q1[a : b + 1]``) and keeps the cheapest.

    Free ends on both axes are allowed, but a free start on one axis with a free end on the other (or everything
    free) admits the empty match: the corner (0, N1) or (N0, 0) is a start and an end cell, a path of no steps at
    cost 0, which the DP returns (its warp is that single knot). Overlaps of that kind need a bound on the matched
    part that the DP does not impose either.
    """

    start_free: tuple[bool, bool] = (False, False)
    end_free: tuple[bool, bool] = (False, False)

    @classmethod
    def window(cls, axis: int = 1) -> "Ends":
        """Both ends of ``axis`` free, the other axis's fixed: the best window of that curve for the other one."""
        free = (axis == 0, axis == 1)
        return cls(free, free)

    @property
    def fixed(self) -> bool:
        """Whether every end is fixed (the default)."""
        return not any(self.start_free) and not any(self.end_free)

    def piece(self, first: bool, last: bool) -> "Ends":
        """The ends of one piece between landmarks: the start's freedoms on the first piece, the end's on the last."""
        return Ends(self.start_free if first else (False, False), self.end_free if last else (False, False))


FIXED = Ends()


def _hats(position: np.ndarray, intervals: int) -> tuple[np.ndarray, np.ndarray]:
    """The interval k (left node) holding each ``position`` (in node units, 0..intervals) and the fraction f in it:
    a piecewise-linear function there is ``(1 - f) Q[k] + f Q[k + 1]``."""
    node = np.clip(np.floor(position).astype(np.int64), 0, max(intervals - 1, 0))
    return node, position - node


def pinned(warp: Warp, grid: list[tuple[float, float]], exact: list[tuple[float, float]]) -> Warp:
    """``warp`` moved to pass exactly through the points ``exact`` instead of the grid points ``grid`` it passes.

    ``grid`` and ``exact`` are matching lists of (t, phi) in [0, 1], both non-decreasing in each coordinate, without
    the warp's ends ((0, 0) and (1, 1) unless they were free, which stay where they are); each grid point must be a
    knot of ``warp`` (as the landmark pins of :func:`elastic_distance` are). Between consecutive points each
    coordinate is mapped affinely from the grid span onto the exact span (where the grid span is empty, by the
    fraction of the piece's L1 length), so the warp stays non-decreasing.
    """
    t, phi = np.asarray(warp.t, float), np.asarray(warp.phi, float)
    knots = np.column_stack([t, phi])
    first, last = [(float(t[0]), float(phi[0]))], [(float(t[-1]), float(phi[-1]))]  # (0, 0), (1, 1) if fixed
    anchors_grid = np.array(first + list(grid) + last, dtype=float)
    anchors_exact = np.array(first + list(exact) + last, dtype=float)
    positions, start = [0], 0
    for point in anchors_grid[1:-1]:  # the knot index of each grid point, in path order
        hits = np.flatnonzero(np.all(np.abs(knots[start:] - point) <= 1e-12, axis=1))
        if not len(hits):
            raise ValueError(f"the warp does not pass through the grid point {tuple(float(v) for v in point)}")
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
    """The pieces of t in [t[0], t[-1]] (all of [0, 1] unless the ends were free) on which q0 (n0 intervals) and
    q1 o phi (n1 intervals) are linear and phi' constant.

    Breakpoints are q0's nodes, the pullbacks of q1's nodes and the warp's knots. Returns (lengths (P,), q0's
    position at each piece's ends (P, 2) and q1's at phi of them (P, 2), both in node units, and sqrt(phi') (P,)).
    Vertical parts of the warp have no length in t and are not among them (see :func:`warp_cost`).
    """
    t, phi = np.asarray(warp.t, float), np.asarray(warp.phi, float)
    grid1_pullback = np.interp(np.arange(n1 + 1) / n1, phi, t)  # phi^-1 of q1's nodes
    points = np.unique(np.concatenate([np.arange(n0 + 1) / n0, t, grid1_pullback]))
    points = points[(points >= t[0]) & (points <= t[-1])]  # all of them unless the first curve's ends were free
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
    inverting the warp gives the same cost. A warp with free ends is priced over its window: the parts of the
    curves outside it cost nothing. ``pieces`` are the warp's :func:`warp_pieces`, if already known.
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
