"""Exact k-nearest-neighbour search over prepared SRVs: pairs taken in the order of their lower bounds, each computed
only where its bound does not rule it out (docs/METHOD.md section 14).

Every pair of the search's domain has a proven lower bound on its distance (:mod:`mocapshape.operations.bounds`;
0 for a pair matched by window, which the bound does not cover). The pairs are taken in increasing order of their
bounds; each query keeps its k best (distance, index) so far, and its k-th best distance U (infinite until it has k).
A pair is computed only where its bound is at most the U of a query it serves, on local workers, a few pairs at a
time so that each result tightens U before the next pairs are chosen. The search ends when the next bound exceeds
every U. Exact: a pair left out has a bound, hence a distance, above the U of each query it serves at that moment,
and U only decreases, so it is not among any query's k nearest; a pair whose distance ties the final k-th best has
a bound no higher, so it is computed, and ties go to the lower index as in the full matrix. The distances are those
of the full matrix, bit for bit: the same workers compute each pair in the same order (i < j).

Public names: Domain, SearchResult, search, CHUNK.
"""

import bisect
import math
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field

import numpy as np

from ..operations.bounds import lower_bounds
from ..operations.windows import uses_window
from .backends import Workload, pair_workers

CHUNK = 4  # pairs per task: small, so that results tighten the bounds before the next pairs are chosen
IN_FLIGHT = 2  # tasks per worker


@dataclass(frozen=True)
class Domain:
    """Which pairs a search may compute: every pair among ``queries`` (``candidates`` None), or each query against
    each candidate (disjoint index lists)."""

    queries: tuple[int, ...]
    candidates: tuple[int, ...] | None = None

    def pairs(
        self, vectors: np.ndarray, energies: np.ndarray, windowed: Callable[[int, int], bool] | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(first, second, bound) of every pair, first < second, as arrays; a pair ``windowed(i, j)`` says is
        matched by window gets the bound 0."""
        firsts, seconds, bounds = [], [], []
        queries = np.array(sorted(self.queries), dtype=np.int64)
        for a, i in enumerate(queries):
            others = queries[a + 1 :] if self.candidates is None else np.array(self.candidates, dtype=np.int64)
            if not len(others):
                continue
            found = lower_bounds(vectors, energies, int(i), others)
            if windowed is not None:
                found[[windowed(int(i), int(j)) for j in others]] = 0.0
            firsts.append(np.minimum(i, others))
            seconds.append(np.maximum(i, others))
            bounds.append(found)
        if not firsts:
            empty = np.zeros(0, np.int64)
            return empty, empty, np.zeros(0)
        return np.concatenate(firsts), np.concatenate(seconds), np.concatenate(bounds)


@dataclass
class SearchResult:
    """Per query (index), its k best ``(distance, other index)``, nearest first; the pairs computed (this search's
    and those it was given), their rows ``(distance, angle, fallback, bound)`` by pair (i, j), i < j."""

    best: dict[int, list[tuple[float, int]]]
    computed: dict[tuple[int, int], tuple[float, float, bool, float]] = field(default_factory=dict)
    total: int = 0
    examined: int = 0


def search(
    work: Workload,
    vectors: np.ndarray,
    energies: np.ndarray,
    domain: Domain,
    k: int,
    *,
    jobs: int = 1,
    known: dict[tuple[int, int], tuple[float, float, bool, float]] | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> SearchResult:
    """The exact ``k`` nearest neighbours of each query of ``domain`` (module docstring).

    Parameters
    ----------
    work : Workload
        The SRVs and the metric; its pairs are computed by :meth:`Workload.rows`.
    vectors, energies : ndarray, shapes (motions, m) and (motions,)
        :func:`~mocapshape.operations.bounds.bound_vectors` of the same SRVs.
    domain : Domain
    k : int
        Neighbours per query (all the others where there are fewer).
    jobs : int
        Local worker processes (1: in this process).
    known : dict, optional
        Pairs already computed (by another search on the same work): used, not recomputed.
    on_progress : callable, optional
        ``on_progress(pairs passed in the order of the bounds, pairs)``.
    """
    spans = work.spans or [1.0] * len(work.qs)
    windows = work.metric.align and work.match != "whole"
    windowed = (lambda i, j: uses_window(work.match, (spans[i], spans[j]))) if windows else None
    firsts, seconds, bounds = domain.pairs(vectors, energies, windowed)
    order = np.argsort(bounds, kind="stable")
    queries = set(domain.queries)
    symmetric = domain.candidates is None
    best: dict[int, list[tuple[float, int]]] = {q: [] for q in domain.queries}
    limit = dict.fromkeys(domain.queries, math.inf)
    computed = dict(known or {})
    result = SearchResult(best, computed, len(order))

    def serves(i: int, j: int) -> list[tuple[int, int]]:
        """(query, other) of each query the pair serves."""
        if symmetric:
            return [(i, j), (j, i)]
        return [(i, j)] if i in queries else [(j, i)]

    def record(i: int, j: int, distance: float) -> None:
        for query, other in serves(i, j):
            kept = best[query]
            entry = (distance, other)
            if len(kept) < k or entry < kept[-1]:
                bisect.insort(kept, entry)
                del kept[k:]
                if len(kept) == k:
                    limit[query] = kept[-1][0]

    def needed(position: int) -> bool:
        i, j, bound = int(firsts[position]), int(seconds[position]), float(bounds[position])
        return any(bound <= limit[query] for query, _ in serves(i, j))

    position = 0
    highest = math.inf
    with pair_workers(work, jobs) as submit:
        running: dict = {}  # future -> the bounds of its pairs
        while True:
            while len(running) < IN_FLIGHT * max(jobs, 1) and position < len(order):
                chunk: dict[tuple[int, int], float] = {}
                while len(chunk) < (CHUNK if jobs > 1 else 1) and position < len(order):
                    pick = int(order[position])
                    if position % 1024 == 0:
                        highest = max(limit.values(), default=math.inf)
                    if bounds[pick] > highest:
                        position = len(order)  # every later bound is higher still
                        break
                    position += 1
                    i, j = int(firsts[pick]), int(seconds[pick])
                    if (i, j) in computed:
                        record(i, j, computed[(i, j)][0])
                    elif needed(pick):
                        chunk[(i, j)] = float(bounds[pick])
                if chunk:
                    running[submit(list(chunk))] = chunk
                if on_progress:
                    on_progress(position, len(order))
            if not running:
                break
            done, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for future in done:
                chunk_bounds = running.pop(future)
                for i, j, distance, _, angle, fallback, *_ in future.result():
                    computed[(i, j)] = (float(distance), float(angle), bool(fallback), chunk_bounds[(i, j)])
                    record(i, j, float(distance))
    result.examined = position
    return result
