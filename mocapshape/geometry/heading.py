"""Free heading: the rotation of the second motion about the up axis that best fits the first (2-D Procrustes).

A rotation Q of a whole motion about the up axis turns the algebra vectors of some factors (all of them for bone
directions and the root path; the root's for joint rotations) and leaves the others alone
(:attr:`mocapshape.model.configuration.Configuration.heading_factors`). For a fixed warp, ``|| q0 - Q (q1 o phi)
sqrt(phi') ||^2`` depends on the angle only through the cross term ``int sqrt(phi') <q0, Q q1 o phi>``, which in
the horizontal plane (axes h1, h2 following the up axis cyclically) is ``A cos(angle) + B sin(angle)`` with
``A = sum w (a0 a1 + b0 b1)`` and ``B = sum w (b0 a1 - a0 b1)``: the best angle is ``atan2(B, A)``. A shift of the
root path along the floor changes no SRV (velocities do not see it), so it needs no search.

For a fixed warp the whole cost is ``c(angle) = c(0) + 2 A - 2 (A cos(angle) + B sin(angle))``, so one warp prices
every angle. The joint problem (warp and angle) is not convex in the angle: the alternation of the DP with the
closed-form angle only lowers the cost and stops in the basin it starts in (from one start it ended above the fixed
heading on 916 of 4,950 Bandai-2 pairs). :func:`search` is the global minimum over the heading (METHOD.md section
11): a coarse set of starts (a grid of :data:`GRID` angles, angle 0 among them, plus the anchors' angle of
:func:`anchor_angle` and the Procrustes angle of the identity warp), each refined by the alternation on curves with
a quarter of the nodes (:data:`SCREEN_FACTOR`; slopes <= 2), which is cheap; then the best basin is refined at full
resolution by the caller's DP. Angle 0 is solved at full resolution, from exactly 0, wherever the screen puts the
best angle within :data:`NEAR_ZERO` of it or the cost at 0 within :data:`ZERO_MARGIN` of the best, or the best
run's warp costs within :data:`FLAT_MARGIN` of its own at angle 0; then the free distance is at most the fixed one
by construction. Elsewhere 0 is not solved again (measured, not guaranteed: ``bench/bench_heading.py`` finds no
pair among 5,132 where that misjudges).

Public names: Heading, rotate, best_angle, anchor_angle, screen, search, GRID, SCREEN_FACTOR, SCREEN_ROUNDS, PRUNE,
ZERO_MARGIN, SAME_BASIN, NEAR_ZERO, FLAT_MARGIN, ANGLE_TOLERANCE, FULL_ROUNDS, FULL_TOLERANCE.
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..elastic import ElasticResult, Warp, interpolate, turning_sums, warp_cost, warp_pieces
from ..jit import cached_njit

GRID = 8  # starting angles every 45 degrees, 0 among them
SCREEN_FACTOR = 4  # the screen's curves have a quarter of the nodes
SCREEN_ROUNDS = 4  # alternations per start on the screen, at most
PRUNE = 0.25  # after one round, only starts within 25 % of the best are alternated further
ZERO_MARGIN = 0.02  # angle 0 is refined at full resolution when its screened cost is within 2 % of the best
SAME_BASIN = np.radians(3.0)  # screened angles closer than this are one basin
NEAR_ZERO = np.radians(15.0)  # a best screened angle nearer 0 than this is reached by the run from 0
FLAT_MARGIN = 0.05  # and 0 is run too where the best run's warp costs within 5 % of its own at angle 0
ANGLE_TOLERANCE = np.radians(2.0)  # the screen stops a start when its angle moves less than this
FULL_ROUNDS = 1  # full-resolution DPs per run (then the closed-form angle for its warp)
FULL_TOLERANCE = np.radians(10.0)  # at full resolution, a further DP only where the refit turned more than this


@dataclass(frozen=True, eq=False)
class Heading:
    """Which coordinates a heading rotation turns: ``factors`` (factors,) of bool, about axis ``up`` (0, 1, 2)."""

    factors: np.ndarray
    up: int

    def planes(self) -> tuple[np.ndarray, np.ndarray]:
        """Coordinate indices (turning factors,) of the two horizontal axes h1 = up + 1, h2 = up + 2 (mod 3)."""
        base = 3 * np.flatnonzero(self.factors)
        return base + (self.up + 1) % 3, base + (self.up + 2) % 3


def rotate(q: np.ndarray, heading: Heading, angle: float) -> np.ndarray:
    """``q`` (pieces, dimension) with the turning factors rotated by ``angle`` radians about the up axis
    (right-handed: counter-clockwise seen from above)."""
    first, second = heading.planes()
    return _rotated(np.asarray(q, dtype=float), first, second, float(np.cos(angle)), float(np.sin(angle)))


@cached_njit
def _rotated(q, first, second, cos, sin):
    """A copy of q with each coordinate pair (first[m], second[m]) (x, y) turned to (cos x - sin y, sin x + cos y),
    compiled."""
    turned = q.copy()
    for r in range(q.shape[0]):
        for m in range(first.shape[0]):
            x, y = q[r, first[m]], q[r, second[m]]
            turned[r, first[m]] = cos * x - sin * y
            turned[r, second[m]] = sin * x + cos * y
    return turned


def best_angle(
    q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray, warp: Warp, heading: Heading, *, pieces: tuple | None = None
) -> float:
    """The angle (radians) of the rotation of ``q1`` about the up axis that minimizes the cost of ``warp``
    (``pieces``: the warp's :func:`~mocapshape.elastic.warp_pieces`, if already known)."""
    along, across = turning_sums(q0, q1, diagonal, warp, *heading.planes(), pieces=pieces)
    return float(np.arctan2(across, along)) if along or across else 0.0


def anchor_angle(anchors_a: np.ndarray, anchors_b: np.ndarray, up: int) -> float:
    """The rotation (radians) about the up axis that best turns anchors b (k, 3) onto anchors a (k, 3)."""
    first, second = (up + 1) % 3, (up + 2) % 3
    a0, b0 = anchors_a[:, first], anchors_a[:, second]
    a1, b1 = anchors_b[:, first], anchors_b[:, second]
    along, across = float(np.sum(a0 * a1 + b0 * b1)), float(np.sum(b0 * a1 - a0 * b1))
    return float(np.arctan2(across, along)) if along or across else 0.0


def _wrapped(angle: float) -> float:
    """``angle`` in [-pi, pi)."""
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def _coarse(q: np.ndarray, nodes: int) -> np.ndarray:
    """The piecewise-linear node function q resampled at ``nodes`` + 1 evenly spaced nodes (q itself if that many)."""
    n = len(q) - 1
    return q if nodes == n else interpolate(q, np.linspace(0.0, n, nodes + 1))


def screen_nodes(n0: int, n1: int) -> int:
    """Intervals of both curves on the screen: the geometric mean of theirs over :data:`SCREEN_FACTOR` (at least 8),
    the same for both, so that the screen's few slopes can follow a warp whatever the ratio of the frame counts."""
    return max(8, -(-int(np.sqrt(n0 * n1)) // SCREEN_FACTOR))


def screen(
    q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray, heading: Heading, starts: Sequence[float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per start angle, the squared cost and the angle where the alternation of a coarse DP and the closed-form angle
    ends, and the squared cost of the DP at the start itself, on both curves resampled at :func:`screen_nodes` nodes
    (about 1 / :data:`SCREEN_FACTOR` of theirs): three arrays (starts,).

    The screen's DP (:func:`_screen_dp`) has the steps (1, 0), (0, 1), (1, 1), (1, 2), (2, 1) and trapezoid edge
    costs from the three Gram matrices of the vertical part and of the two horizontal cross terms, so a turn costs
    no new product; the alternation is monotone (the path's cost as a function of the angle uses the same trapezoid
    sums as the DP) and stops when the angle moves less than :data:`ANGLE_TOLERANCE`, the cost stops falling, or
    after :data:`SCREEN_ROUNDS` DPs."""
    nodes = screen_nodes(len(q0) - 1, len(q1) - 1)
    c0, c1 = _coarse(q0, nodes), _coarse(q1, nodes)
    weighted = c0 * diagonal
    first, second = heading.planes()
    still = np.ones(c0.shape[1], bool)
    still[first], still[second] = False, False
    vertical = weighted[:, still] @ c1[:, still].T
    along = weighted[:, first] @ c1[:, first].T + weighted[:, second] @ c1[:, second].T
    across = weighted[:, second] @ c1[:, first].T - weighted[:, first] @ c1[:, second].T
    energy0, energy1 = (c0 * c0 * diagonal).sum(axis=1), (c1 * c1 * diagonal).sum(axis=1)
    return _screen(
        vertical,
        along,
        across,
        energy0,
        energy1,
        np.asarray(starts, float),
        SCREEN_ROUNDS,
        ANGLE_TOLERANCE,
        SAME_BASIN,
        PRUNE,
    )


@cached_njit
def _screen_dp(vertical, along, across, prefix0, prefix1, cos, sin):
    """The screen's DP at the turn (cos, sin): the optimal path's cost and its horizontal cross sums (A, B), so
    that the same path costs ``cost + 2 (A cos + B sin) - 2 (A cos' + B sin')`` at another turn, compiled. The
    cross term of a step (a, b) between nodes is ``sqrt(a b / (m0 m1)) (G_start + G_end) / 2`` (trapezoid)."""
    m0, m1 = vertical.shape[0] - 1, vertical.shape[1] - 1
    gram = vertical + cos * along + sin * across
    diagonal, slanted = np.sqrt(1.0 / (m0 * m1)), np.sqrt(2.0 / (m0 * m1))
    table = np.empty((m0 + 1, m1 + 1))
    choice = np.zeros((m0 + 1, m1 + 1), np.int8)
    table[0, 0] = 0.0
    for j in range(1, m1 + 1):
        table[0, j], choice[0, j] = table[0, j - 1] + prefix1[j] - prefix1[j - 1], 1
    for i in range(1, m0 + 1):
        e0 = prefix0[i] - prefix0[i - 1]
        table[i, 0], choice[i, 0] = table[i - 1, 0] + e0, 0
        for j in range(1, m1 + 1):
            g, e1 = gram[i, j], prefix1[j] - prefix1[j - 1]
            best, pick = table[i - 1, j] + e0, 0
            cost = table[i, j - 1] + e1
            if cost < best:
                best, pick = cost, 1
            cost = table[i - 1, j - 1] + e0 + e1 - diagonal * (g + gram[i - 1, j - 1])
            if cost < best:
                best, pick = cost, 2
            if j >= 2:
                cost = table[i - 1, j - 2] + e0 + prefix1[j] - prefix1[j - 2] - slanted * (g + gram[i - 1, j - 2])
                if cost < best:
                    best, pick = cost, 3
            if i >= 2:
                cost = table[i - 2, j - 1] + prefix0[i] - prefix0[i - 2] + e1 - slanted * (g + gram[i - 2, j - 1])
                if cost < best:
                    best, pick = cost, 4
            table[i, j], choice[i, j] = best, pick
    i, j, sum_along, sum_across = m0, m1, 0.0, 0.0
    while i > 0 or j > 0:
        s = choice[i, j]
        a, b = (1, 0) if s == 0 else (0, 1) if s == 1 else (1, 1) if s == 2 else (1, 2) if s == 3 else (2, 1)
        if a > 0 and b > 0:
            weight = diagonal if s == 2 else slanted
            sum_along += weight * (along[i, j] + along[i - a, j - b]) / 2.0
            sum_across += weight * (across[i, j] + across[i - a, j - b]) / 2.0
        i, j = i - a, j - b
    return table[m0, m1], sum_along, sum_across


@cached_njit
def _screen(vertical, along, across, energy0, energy1, starts, rounds, tolerance, merge, prune):
    """:func:`screen`'s alternation from each start, compiled (trapezoid energies of the coarse intervals): one round
    from every start, then further rounds only from those whose first refit is within ``prune`` of the best first
    refit (the others keep their first round's result)."""
    m0, m1 = vertical.shape[0] - 1, vertical.shape[1] - 1
    prefix0, prefix1 = np.zeros(m0 + 1), np.zeros(m1 + 1)
    for k in range(m0):
        prefix0[k + 1] = prefix0[k] + (energy0[k] + energy0[k + 1]) / (2.0 * m0)
    for k in range(m1):
        prefix1[k + 1] = prefix1[k] + (energy1[k] + energy1[k + 1]) / (2.0 * m1)
    count = starts.shape[0]
    costs, angles, at_start = np.empty(count), np.empty(count), np.empty(count)
    moves = np.empty(count)
    for k in range(count):  # the first round from every start
        angle = starts[k]
        cost, a, b = _screen_dp(vertical, along, across, prefix0, prefix1, np.cos(angle), np.sin(angle))
        at_start[k] = cost
        turn = np.arctan2(b, a) if a != 0.0 or b != 0.0 else angle
        costs[k] = cost + 2.0 * (a * np.cos(angle) + b * np.sin(angle)) - 2.0 * np.hypot(a, b)
        moves[k] = (turn - angle + np.pi) % (2 * np.pi) - np.pi
        angles[k] = turn
    first_best = costs.min()
    done = np.zeros(count, np.bool_)
    for k in range(count):
        angle, best = angles[k], costs[k]
        if abs(moves[k]) >= tolerance and best <= (1.0 + prune) * first_best:
            for _ in range(rounds - 1):
                joined = -1  # a basin a start already ended in: this one ends there too
                for other in range(count):
                    near = abs((angle - angles[other] + np.pi) % (2 * np.pi) - np.pi) < merge
                    if done[other] and near and costs[other] <= best:
                        joined = other
                if joined >= 0:
                    best, angle = costs[joined], angles[joined]
                    break
                cost, a, b = _screen_dp(vertical, along, across, prefix0, prefix1, np.cos(angle), np.sin(angle))
                turn = np.arctan2(b, a) if a != 0.0 or b != 0.0 else angle
                refit = cost + 2.0 * (a * np.cos(angle) + b * np.sin(angle)) - 2.0 * np.hypot(a, b)
                if refit >= best:
                    break
                moved = (turn - angle + np.pi) % (2 * np.pi) - np.pi
                best, angle = refit, turn
                if abs(moved) < tolerance:
                    break
        costs[k], angles[k], done[k] = best, (angle + np.pi) % (2 * np.pi) - np.pi, True
    return costs, angles, at_start


def search(
    q0: np.ndarray,
    q1: np.ndarray,
    diagonal: np.ndarray,
    heading: Heading,
    solve: Callable[[np.ndarray], ElasticResult],
    starts: Sequence[float] = (),
) -> tuple[ElasticResult, float, int]:
    """The global minimum over the turn of ``q1`` about the up axis and the warp: ``(result, angle, candidates)``.

    ``solve(turned q1)`` is the full-resolution DP (the caller's settings: coarse-to-fine or exact, landmarks).
    Candidates: :data:`GRID` angles (0 among them) and ``starts`` (the anchors' angle, the identity warp's), in this
    order for both directions of a pair, each run to the end of its alternation on the screen (:func:`screen`).
    At full resolution a run is :data:`FULL_ROUNDS` DP(s) at its start, each followed by the closed-form angle for
    its warp (priced exactly by ``warp_cost``; a further DP only where that turned more than
    :data:`FULL_TOLERANCE`). When the best screened angle is within :data:`NEAR_ZERO` of 0, one run from exactly 0
    (its refit turns toward it); else a run from the best screened angle, and one from exactly 0 too when the
    screen's cost at 0 (before any turn) is within :data:`ZERO_MARGIN` of the best, or where the best run's warp
    costs within :data:`FLAT_MARGIN` of its own at angle 0 (the landscape is flat there). A run from 0 starts with the
    fixed heading's DP, so the result is then at most the fixed distance. Which runs are made depends on the screen
    and that flatness, so the banded and the exact DP make nearly always the same ones. The least is kept.

    Tolerance: on 280 real pairs the result is at most 1.1 % (mean 0.03 %) above a dense search (24 angles, 6
    rounds, angle 0 always run). Cost: the screen (about 10 starts x 1-4 DPs on 1/16 of the table) is about a sixth
    of one full DP on 100 to 300 nodes; the full resolution about 1.1 DPs per pair on Bandai-2 (two where 0 is
    within the margin but in another basin).
    """
    candidates = [2 * np.pi * k / GRID for k in range(GRID)] + [float(s) for s in starts]
    costs, angles, at_start = screen(q0, q1, diagonal, heading, candidates)
    best = int(np.argmin(costs))
    aim = float(angles[best])
    runs = [0.0]  # chosen by the screen (and, for a second run from 0, by the flatness of the best run)
    if abs(aim) >= NEAR_ZERO:
        runs = [aim, 0.0] if at_start[0] <= (1 + ZERO_MARGIN) * costs[best] else [aim]
    kept: tuple[ElasticResult, float] | None = None
    for start in runs:
        found, turn, at_zero = _alternate(q0, q1, diagonal, heading, solve, start)
        if kept is None or found.distance < kept[0].distance:
            kept = found, turn
        if start != 0.0 and runs == [start] and at_zero <= (1 + FLAT_MARGIN) * found.distance**2:
            runs.append(0.0)  # the full-resolution cost is nearly flat between the best angle and 0: run 0 too
    assert kept is not None
    return kept[0], kept[1], len(candidates)


def _alternate(q0, q1, diagonal, heading, solve, start: float) -> tuple[ElasticResult, float, float]:
    """The alternation of ``solve`` and the closed-form angle from ``start`` at full resolution: the best result
    (priced exactly by ``warp_cost`` for its warp and angle), its angle, and the squared cost of the last warp at
    angle 0 (closed form)."""
    angle, kept, at_zero = float(start), None, np.inf
    for _ in range(FULL_ROUNDS):
        turned = rotate(q1, heading, angle)
        result = solve(turned)
        if kept is not None and result.distance >= kept[0].distance:
            break
        kept = result, angle
        pieces = warp_pieces(len(q0) - 1, len(q1) - 1, result.warp)
        along, across = turning_sums(q0, turned, diagonal, result.warp, *heading.planes(), pieces=pieces)
        level = float(result.per_coordinate.sum()) + 2.0 * along  # the warp's cost at a further turn g: level - 2 (A
        at_zero = level - 2.0 * (along * np.cos(-angle) + across * np.sin(-angle))  # cos g + B sin g)
        turn = float(np.arctan2(across, along)) if along or across else 0.0
        cost = warp_cost(q0, rotate(turned, heading, turn), diagonal, result.warp, pieces=pieces)
        if cost.sum() < result.per_coordinate.sum():
            priced = ElasticResult(
                float(np.sqrt(max(cost.sum(), 0.0))), result.warp, cost, result.refinements, result.fallback
            )
            kept = priced, angle + turn
        if abs(turn) < FULL_TOLERANCE:
            break
        angle += turn
    assert kept is not None
    return kept[0], _wrapped(kept[1]), at_zero
