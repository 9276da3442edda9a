"""One candidate of a search solved exactly: the best window of bounded length in a stretch of the take, and the
lower bound that lets a search skip a stretch without solving it.

:func:`best_window` solves the query against a stretch ``[lo, hi]`` of the take's nodes with the metric of
``distance`` (:func:`~mocapshape.operations.comparison.compare_srvs`: the elastic DP with the take's ends free,
``Ends.window``, and the free heading's global search, started from the anchors of the stretch). A window found
shorter than the shortest allowed (or longer than the longest) is not allowed; then the windows of exactly that
length in the stretch are compared at the angle found, every ``length / 8`` nodes and node by node around the best,
and the best of them is solved again with the free heading. The window returned always has a length within the
bounds, in whole nodes of the take's analysis curve.

:func:`stretch_bound` is a lower bound of the squared distance of every window that :func:`best_window` can return
for a stretch (docs/METHOD.md section 14). For a block f of coordinates on which warps and turns act block by block
(a bone's direction, a joint's rotation, the root path: three coordinates each), reparametrization and the turn
keep the block's norm, so for any warp and turn ``||q_f - (w_f o phi) sqrt(phi')||^2 + (what a pass-over costs)
>= (||q_f|| - ||w_f||)^2``, ||w_f|| the norm of the window's block (a pass-over of part of w only lowers the matched
norm p <= ||w_f|| and adds the rest, j^2 = ||w_f||^2 - p^2: (a - p)^2 + j^2 = a^2 - 2ap + ||w_f||^2 >= (a -
||w_f||)^2 for a >= 0). Summed over the blocks it bounds each window's distance; its least value over the windows
the bounds allow in the stretch bounds them all. The banded DP and the heading search only ever return costs of
actual warps and turns, so the bound holds for what they return too.

Public names: block_energies, best_window, stretch_bound.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..elastic import FIXED, ElasticResult, Ends, Warp
from ..geometry.heading import Heading, rotate
from ..jit import cached_njit
from ..model.metric import Metric
from ..operations.comparison import compare_srvs


def block_energies(q: np.ndarray, diagonal: np.ndarray) -> np.ndarray:
    """Prefix energies per block of three coordinates, ``E[k, f] = int_0^{t_k} sum_{c in f} w_c q_c^2``, of the
    node SRV q (N + 1, d) on [0, 1] (exact for nodes linear in between), shape (N + 1, d / 3)."""
    return _block_energies(np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(diagonal, dtype=float))


@cached_njit
def _block_energies(q, diagonal):
    """:func:`block_energies`, compiled (no temporaries the size of q): on each interval of length h,
    ``h / 3 (Q_k^2 + Q_k Q_k+1 + Q_k+1^2)`` per coordinate, summed within blocks and accumulated."""
    nodes, dimension = q.shape
    blocks = dimension // 3
    energies = np.zeros((nodes, blocks))
    scale = 1.0 / (3 * max(nodes - 1, 1))
    for k in range(nodes - 1):
        for f in range(blocks):
            total = 0.0
            for c in range(3 * f, 3 * f + 3):
                a, b = q[k, c], q[k + 1, c]
                total += diagonal[c] * (a * a + a * b + b * b)
            energies[k + 1, f] = energies[k, f] + total * scale
    return energies


@cached_njit
def _least_bound(norms, energies, lo, hi, shortest, longest):
    """``min over lo <= s < e <= hi, shortest <= e - s <= longest`` of ``sum_f (norms_f - sqrt(E[e, f] - E[s,
    f]))^2``, compiled."""
    blocks = norms.shape[0]
    best = np.inf
    for s in range(lo, hi - shortest + 1):
        for e in range(s + shortest, min(s + longest, hi) + 1):
            total = 0.0
            for f in range(blocks):
                gap = norms[f] - np.sqrt(max(energies[e, f] - energies[s, f], 0.0))
                total += gap * gap
                if total >= best:
                    break
            if total < best:
                best = total
    return best


def stretch_bound(norms: np.ndarray, energies: np.ndarray, lo: int, hi: int, shortest: int, longest: int) -> float:
    """A lower bound of the distance (not squared) of every window ``[s, e]`` of the take's nodes with ``lo <= s <
    e <= hi`` and ``shortest <= e - s <= longest``: the least over them of the block-norm bound (module docstring).

    ``norms`` (blocks,) are the query's block norms, ``energies`` the take's :func:`block_energies`."""
    value = _least_bound(norms, energies, int(lo), int(hi), int(shortest), int(longest))
    return math.sqrt(max(float(value), 0.0)) if np.isfinite(value) else math.inf


@dataclass(frozen=True)
class Solved:
    """A window solved exactly: nodes [start, stop] of the take (fractional only where the ends are), the distance,
    the turn of the window onto the query (radians) and the warp from the query's parameter onto the window's."""

    start: float
    stop: float
    distance: float
    angle: float
    warp: Warp


def _on_window(result: ElasticResult, low: float, high: float) -> Warp:
    """The warp of a result on a stretch [low, high] (as parameters of the stretch) rescaled onto the window."""
    t, phi = np.asarray(result.warp.t, float), np.asarray(result.warp.phi, float)
    span = high - low
    return Warp(t, np.clip((phi - low) / span, 0.0, 1.0) if span > 0 else np.zeros_like(phi))


def best_window(
    query: np.ndarray,
    query_anchors: np.ndarray,
    take: np.ndarray,
    anchors_of: Callable[[int, int], np.ndarray],
    lo: int,
    hi: int,
    shortest: int,
    longest: int,
    diagonal: np.ndarray,
    metric: Metric,
    heading: Heading,
) -> Solved:
    """The best window of ``take`` (node SRV (N + 1, d) on [0, 1]) within nodes ``[lo, hi]`` for ``query``, of
    ``shortest`` to ``longest`` nodes (see the module docstring); ``anchors_of(lo, hi)`` gives the heading anchors
    of a stretch."""
    n = len(take) - 1

    def piece(first: int, last: int) -> np.ndarray:
        return take[first : last + 1] * math.sqrt((last - first) / n)

    def solve(first: int, last: int, ends: Ends = FIXED, fixed_angle: float | None = None):
        settings: dict = {"heading": heading, "anchors": (query_anchors, anchors_of(first, last))}
        if fixed_angle is None:
            return compare_srvs(query, piece(first, last), diagonal, metric, ends=ends, **settings)
        turned = rotate(piece(first, last), heading, fixed_angle)
        return compare_srvs(query, turned, diagonal, replace(metric, heading="fixed"), ends=ends, heading=heading)

    free = solve(lo, hi, Ends.window(1))
    a, b = free.forward.warp.window(1)
    length = (b - a) * (hi - lo)
    if shortest - 1e-9 <= length <= longest + 1e-9:
        return Solved(lo + a * (hi - lo), lo + b * (hi - lo), free.distance, free.angle, _on_window(free.forward, a, b))
    size = min(shortest if length < shortest else longest, hi - lo)
    stride = max(1, size // 8)

    def at_angle(first: int) -> float:
        return solve(first, first + size, fixed_angle=free.angle).distance

    costs = {first: at_angle(first) for first in range(lo, hi - size + 1, stride)}
    best = min(costs, key=costs.__getitem__)
    for first in range(max(lo, best - stride + 1), min(hi - size, best + stride - 1) + 1):
        if first not in costs:
            costs[first] = at_angle(first)
    best = min(costs, key=costs.__getitem__)
    found = solve(best, best + size)
    return Solved(float(best), float(best + size), found.distance, found.angle, found.forward.warp)
