"""Elastic search: the K best windows of long takes for a query clip, by the elastic distance of ``distance``.

Per query and take (docs/METHOD.md section 17):

1. **Screen.** The distance profile of the query along the take (:func:`~mocapshape.elastic.profile.
   distance_profile`: open begin and open end on the take's axis, the query's ends fixed; linear memory) on both
   node SRVs resampled to about ``SCREEN_RATE`` Hz, with the slopes of ``SCREEN_STEP`` and, for a free heading, each
   Gram entry at its best turn (heading-invariant). For each take node it gives the cost of the best window ending
   there and where that window starts.
2. **Candidates.** The profile's least values, greedily: the cheapest end, then the cheapest whose screen window
   overlaps no chosen one by more than the overlap allowed, and so on, up to ``k + EXTRA_CANDIDATES`` windows.
3. **Solve.** Each candidate's stretch (its screen window widened by ``MARGIN`` of the query's duration on both
   sides) is solved exactly (:func:`~mocapshape.takes.refine.best_window`: the full metric, free heading, the window
   length within the bounds).
4. **Select.** The solved windows in order of distance (ties: the screen's order), each kept unless it overlaps a
   kept one by more than the overlap allowed (the exclusion zone), until K are kept. A window that does overlap is
   solved again on the part of its stretch beside the kept windows (where that is still long enough) and queued
   again.

**Pruning** (``prune=True``, the default) gives the same matches with fewer solves: the candidates wait in one queue
keyed by a lower bound of their distance (:func:`~mocapshape.takes.refine.stretch_bound`), solved ones by their
distance. The least is taken: a solved candidate is the next of step 4 (every other candidate's distance is at
least its key, which is at least this one's), an unsolved one is solved and queued again at its distance. Step 4
therefore keeps the same windows in the same order, and a candidate whose bound exceeds the K-th kept distance is
never solved. Takes searched one after another also stop at the first key above the K-th best distance kept in the
takes before (:func:`search_take`'s ``thresholds``): no later candidate of the take could be among the K best over
all takes. ``Matches.pruned`` is the share of candidates never solved.

Takes are searched in this process (one after another, with the thresholds), or on ``jobs`` local worker processes
or a Dask cluster (``scheduler``; :func:`~mocapshape.batch.backends.dask_client`), one take per task, every query
against it, as the batch does; each take is read and prepared where it is searched. A task has no thresholds (the
takes before it run at the same time), so it records each selection's steps; the takes are then counted in order,
each cut where the thresholds of the takes before it would have stopped it: the same matches, distances and counts
as one after another. Queries and takes are compared in the first query's configuration (its bones, as
``distance`` compares in its first motion's).

Public names: search, search_take, window_length, Plan, SCREEN_RATE, SCREEN_STEP, EXTRA_CANDIDATES, MARGIN,
OVERLAP, MIN_LENGTH, MAX_LENGTH.
"""

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..elastic.profile import distance_profile
from ..errors import ArgumentError, MotionDataError
from ..geometry.heading import _coarse
from ..io.bvh import as_motion
from ..model.configuration import Configuration
from ..model.metric import Metric
from ..model.motion import Motion
from ..operations.comparison import JointMap, corresponding
from ..operations.prepared import PreparedMotion, configuration_for, prepare
from ..operations.windows import prepared_span
from .matches import Match, Matches, TakeProfile
from .refine import Solved, best_window, block_energies, stretch_bound

SCREEN_RATE = 30.0  # Hz: the screen's node spacing (at most this rate, in whole multiples of the analysis nodes)
SCREEN_STEP = 3  # the screen's slopes: a, b <= 3 (7 slopes and the flat steps)
EXTRA_CANDIDATES = 8  # the screen proposes k + this many windows per query and take
MARGIN = 0.25  # a candidate is solved over its screen window widened by this share of the query's duration
OVERLAP = 0.1  # two matches in one take may share at most this share of the query's duration
MIN_LENGTH, MAX_LENGTH = 0.5, 2.0  # default window lengths, in multiples of the query's duration


@dataclass(frozen=True)
class Plan:
    """The settings of one search: K, the window lengths and the overlap allowed (seconds), and pruning."""

    k: int
    shortest: float
    longest: float
    overlap: float
    prune: bool = True

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, with the screen's constants."""
        return {
            "k": self.k,
            "min_length_seconds": self.shortest,
            "max_length_seconds": self.longest,
            "overlap_seconds": self.overlap,
            "prune": self.prune,
            "screen_rate_hz": SCREEN_RATE,
            "screen_max_step": SCREEN_STEP,
            "candidates_per_take": f"k + {EXTRA_CANDIDATES}",
            "margin_of_query": MARGIN,
        }


@dataclass(frozen=True)
class _Query:
    """What a take's search needs of one query: its SRV, anchors, duration (s) and name."""

    q: np.ndarray
    anchors: np.ndarray
    seconds: float
    source: str | None


def _screen_take(q: np.ndarray, factor: int) -> tuple[np.ndarray, int]:
    """The take's node SRV at every ``factor``-th node (its parameter kept: scaled for the nodes past the last whole
    screen interval, which are left out), and the analysis nodes per screen node."""
    n = len(q) - 1
    nodes = n // factor
    if factor == 1 or nodes < 2:
        return q, 1
    return q[::factor][: nodes + 1] * math.sqrt(nodes * factor / n), factor


def _screen_query(q: np.ndarray, factor: int) -> np.ndarray:
    """The query's node SRV at about one node in ``factor``, evenly spaced on [0, 1]."""
    return q if factor == 1 else _coarse(q, max(2, round((len(q) - 1) / factor)))


def _candidates(profile: np.ndarray, starts: np.ndarray, count: int, allow: float, first_end: int) -> list:
    """Up to ``count`` (start, end) windows of the screen, cheapest first, none sharing more than ``allow`` nodes
    with a chosen one (nor ending inside one), and none ending before node ``first_end``."""
    ends = np.arange(len(profile))
    masked = ~np.isfinite(profile) | (ends < first_end) | (starts < 0)
    chosen: list[tuple[int, int]] = []
    for end in np.argsort(profile, kind="stable"):
        if masked[end]:
            continue
        start = int(starts[end])
        chosen.append((start, int(end)))
        if len(chosen) == count:
            break
        masked |= np.minimum(ends, end) - np.maximum(starts, start) > allow
        masked[start : end + 1] = True
    return chosen


def _overlaps(window: Solved, kept: list[Solved], allow: float) -> bool:
    return any(min(window.stop, other.stop) - max(window.start, other.start) > allow for other in kept)


def _narrowed(stretch: tuple[int, int], centre: float, kept: list[Solved], allow: float) -> tuple[int, int]:
    """The part of a stretch on its candidate's side (``centre``, take nodes) of each kept window it overlaps by
    more than ``allow`` nodes: after a kept window whose middle is before the centre, else before it."""
    lo, hi = stretch
    for other in kept:
        if min(other.stop, hi) - max(other.start, lo) <= allow:
            continue
        if (other.start + other.stop) / 2 <= centre:
            lo = max(lo, math.ceil(other.stop - allow))
        else:
            hi = min(hi, math.floor(other.start + allow))
    return lo, hi


@dataclass(frozen=True, eq=False)
class _Take:
    """What every query's search of one prepared take shares: the take, its node spacing (s), where its frame 0
    lies in its file (s), the screen's SRV and nodes per screen node, and the block energies of the bound."""

    prepared: PreparedMotion
    index: int
    node_seconds: float
    origin: float
    screen: np.ndarray
    step: int
    energies: np.ndarray

    @classmethod
    def of(cls, take: PreparedMotion, index: int) -> "_Take":
        n = len(take.q) - 1
        node_seconds = prepared_span(take) / n
        factor = max(1, round(1.0 / (node_seconds * SCREEN_RATE)))
        screen, step = _screen_take(take.q, factor)
        origin = take.motion.first_frame * take.motion.frame_time
        return cls(take, index, node_seconds, origin, screen, step, block_energies(take.q, take.diagonal))

    def anchors_of(self, first: int, last: int) -> np.ndarray:
        """The heading anchors of the take's nodes first .. last."""
        return self.prepared.configuration.anchors(self.prepared.curve.frames(slice(first, last + 1)))

    def solve(self, query: _Query, stretch: tuple[int, int], shortest: int, longest: int) -> Solved:
        """The best window of the stretch for the query (:func:`~mocapshape.takes.refine.best_window`)."""
        lo, hi = stretch
        configuration = self.prepared.configuration
        return best_window(
            query.q, query.anchors, self.prepared.q, self.anchors_of, lo, hi, shortest, min(longest, hi - lo),
            configuration.diagonal, configuration.metric, configuration.heading,
        )  # fmt: skip


def search_take(
    queries: Sequence[_Query],
    plans: Sequence[Plan],
    take: PreparedMotion,
    take_index: int,
    thresholds: Sequence[float] | None = None,
) -> list[tuple[list[Match], TakeProfile]]:
    """Every query against one prepared take (module docstring), each with its plan: per query, its best
    ``plan.k`` matches in the take (ranks filled in later by :func:`search`) and the take's profile.

    ``thresholds`` (per query, default none): the k-th best distance among the matches already kept in other
    takes. The selection then stops at the first key above it: every later candidate's distance is at least its
    key, so none of them could be among the k best over all takes (the matches returned are the take's best up to
    there, and the k best over all takes are the same)."""
    return [(matches, profile) for matches, profile, _ in _traced_take(queries, plans, take, take_index, thresholds)]


_Trace = list[tuple[float, int, int]]  # per step of a selection: the least key, candidates solved and windows kept
_Traced = tuple[list[Match], TakeProfile, _Trace]


def _traced_take(queries, plans, take: PreparedMotion, take_index: int, thresholds=None) -> list[_Traced]:
    """:func:`search_take`, each query's result with the trace of its selection (:func:`_within`)."""
    context = _Take.of(take, take_index)
    limits = list(thresholds) if thresholds is not None else [math.inf] * len(queries)
    return [
        _search_query(query, plan, context, index, limit)
        for index, (query, plan, limit) in enumerate(zip(queries, plans, limits))
    ]


def _within(result: _Traced, limit: float) -> tuple[list[Match], TakeProfile]:
    """A query's result in one take as the selection with the threshold ``limit`` would have left it: the
    selection's steps are the same up to the first whose least key is above ``limit``, where it would have stopped
    (a selection run without a threshold, as on workers, is cut there; one run with ``limit`` is left as it is)."""
    matches, profile, trace = result
    stop = next(((solved, kept) for key, solved, kept in trace if key > limit), None)
    if stop is None:
        return matches, profile
    return matches[: stop[1]], replace(profile, refined=stop[0])


def _search_query(query: _Query, plan: Plan, take: _Take, query_index: int, limit: float = math.inf) -> _Traced:
    """One query against one take: screen, candidates, bounds, then the best-first selection (module docstring);
    with pruning, the trace of the selection: at each step, the least key and how many candidates were solved and
    windows kept before it."""
    configuration = take.prepared.configuration
    metric, heading, diagonal = configuration.metric, configuration.heading, configuration.diagonal
    n, step = len(take.prepared.q) - 1, take.step
    shortest = max(1, math.ceil(plan.shortest / take.node_seconds - 1e-9))
    longest = min(n, math.floor(plan.longest / take.node_seconds + 1e-9))
    if shortest > n or shortest > longest:
        note = (
            f"{take.prepared.motion.source}: skipped: {n * take.node_seconds:.3g} s, shorter than the shortest "
            f"window ({plan.shortest:.3g} s)"
        )
        empty = np.zeros(0)
        skipped = TakeProfile(query_index, take.index, empty, empty, skipped=note, take=take.prepared.motion.source)
        return [], skipped, []
    free = metric.heading == "free" and bool(np.any(heading.factors))
    planes = heading.planes() if free else None
    screen = _screen_query(query.q, step)
    profile, starts = distance_profile(screen, take.screen, diagonal, max_step=SCREEN_STEP, relax=planes)
    allow = plan.overlap / take.node_seconds
    picks = _candidates(profile, starts, plan.k + EXTRA_CANDIDATES, allow / step, shortest // (2 * step))
    margin = math.ceil(MARGIN * query.seconds / take.node_seconds) + step
    norms = np.sqrt(np.maximum(block_energies(query.q, diagonal)[-1], 0.0))
    stretches, centres = [], []
    for start, end in picks:
        lo, hi = max(0, start * step - margin), min(n, end * step + margin)
        if hi - lo < shortest:
            lo, hi = max(0, min(lo, hi - shortest)), min(n, max(hi, lo + shortest))
        stretches.append((lo, hi))
        centres.append((start + end) * step / 2)
    queue: list[tuple[float, int, int, Solved | None]] = []  # (key, solved?, candidate, window)
    solved: set[int] = set()  # the candidates solved at least once

    def enqueue(index: int) -> None:
        """A candidate's stretch as it stands: keyed by its bound (pruning), or solved now at its distance."""
        lo, hi = stretches[index]
        if plan.prune:
            bound = stretch_bound(norms, take.energies, lo, hi, shortest, min(longest, hi - lo))
            heapq.heappush(queue, (bound, 0, index, None))
        else:
            window = take.solve(query, stretches[index], shortest, longest)
            solved.add(index)
            heapq.heappush(queue, (window.distance, 1, index, window))

    for index in range(len(picks)):
        enqueue(index)
    kept: list[Solved] = []
    trace: _Trace = []
    while queue and len(kept) < plan.k and (not plan.prune or queue[0][0] <= limit):
        if plan.prune:
            trace.append((queue[0][0], len(solved), len(kept)))
        _, _, index, window = heapq.heappop(queue)
        if window is None:
            window = take.solve(query, stretches[index], shortest, longest)
            solved.add(index)
            heapq.heappush(queue, (window.distance, 1, index, window))
        elif not _overlaps(window, kept, allow):
            kept.append(window)
        else:  # its window runs into a kept one: solve it again beside the kept ones, where room is left
            narrower = _narrowed(stretches[index], centres[index], kept, allow)
            if narrower[1] - narrower[0] >= shortest:
                stretches[index] = narrower
                enqueue(index)
    matches = [_match(window, query, take) for window in kept]
    seconds = take.origin + np.arange(len(profile)) * step * take.node_seconds
    values = np.sqrt(np.maximum(profile, 0.0))
    source = take.prepared.motion.source
    summary = TakeProfile(query_index, take.index, seconds, values, len(picks), len(solved), take=source)
    return matches, summary, trace


def _match(window: Solved, query: _Query, take: _Take) -> Match:
    """A solved window as a :class:`Match` (query index and rank filled in by :func:`search`)."""
    motion = take.prepared.motion
    first, last = window.start * take.node_seconds, window.stop * take.node_seconds
    start = motion.first_frame + round(first / motion.frame_time)
    stop = min(motion.first_frame + round(last / motion.frame_time) + 1, motion.first_frame + motion.frame_count)
    return Match(
        query.source, motion.source, 0, take.index, 0, start, stop, take.origin + first, take.origin + last,
        window.distance, window.angle, window.warp, motion.frame_time,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class _Search:
    """What every take's search needs, sent once to each worker: the queries, their plans, the configuration, the
    reference motion (the first query) and the joint map."""

    queries: list[_Query]
    plans: list[Plan]
    configuration: Configuration
    reference: Motion
    joint_map: JointMap

    def take(self, index: int, take, thresholds: Sequence[float] | None = None) -> list[_Traced]:
        """Read and prepare one take, search it for every query."""
        motion = as_motion(take)
        if motion.frame_count < 2:
            note = f"{motion.source}: skipped: {motion.frame_count} frame(s), shorter than the shortest window"
            empty = np.zeros(0)
            return [
                ([], TakeProfile(k, index, empty, empty, skipped=note, take=motion.source), [])
                for k in range(len(self.queries))
            ]
        _, motion, _ = corresponding(self.reference, motion, self.joint_map)
        prepared = prepare(motion, configuration=self.configuration)
        return _traced_take(self.queries, self.plans, prepared, index, thresholds)


_WORKER: dict[str, Any] = {}


def _worker_init(work: _Search) -> None:
    from ..batch.backends import single_threaded

    single_threaded()
    _WORKER["work"] = work


def _searched(index: int, take) -> list[_Traced]:
    """In a local worker: one take searched for every query."""
    return _WORKER["work"].take(index, take)


def _searched_on_dask(work: _Search, index: int, take) -> list[_Traced]:
    """On a Dask worker: one take searched for every query, with one BLAS thread."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return work.take(index, take)


def search(
    query: Motion | str | Path | Sequence[Motion | str | Path],
    takes: Sequence[Motion | str | Path],
    k: int = 5,
    *,
    metric: Metric | None = None,
    min_length: float | str | None = None,
    max_length: float | str | None = None,
    overlap: float = OVERLAP,
    joint_map: JointMap = None,
    prune: bool = True,
    jobs: int = 1,
    scheduler: str | None = None,
) -> Matches:
    """The ``k`` best non-overlapping windows of ``takes`` for each query, by elastic distance (module docstring).

    Parameters
    ----------
    query : Motion, path, or a sequence of them
        The clip(s) to find. Several queries are searched in one pass over each take.
    takes : sequence of Motion or path
        The takes to search (read where they are searched). Their joints correspond to the first query's by name
        and parent, after ``joint_map``.
    k : int
        Matches per query, over all takes (at least 1).
    metric : Metric, optional
        The metric of ``distance`` (default ``Metric()``: bone directions, free heading).
    min_length, max_length : float or str, optional
        Window lengths allowed: seconds, or a string ``"<f>x"`` for f times each query's duration (default
        ``"0.5x"`` and ``"2x"``).
    overlap : float
        The share of a query's duration that two matches in one take may share (the exclusion zone; default 0.1).
    joint_map : dict, str or path, optional
        Renames the takes' joints into the query's (see ``distance``).
    prune : bool
        Skip candidates by the lower bound (the same matches; ``Matches.pruned`` says how many were skipped).
    jobs : int
        Local worker processes (one take per task), or with ``scheduler="local"`` the Dask cluster's workers.
    scheduler : str, optional
        Search the takes on Dask, one take per task: ``"local"`` for an embedded cluster of ``jobs`` workers, or
        the address of a Dask scheduler (whose workers must be able to read the takes given as paths). The matches
        and the counts of the result do not depend on where the takes were searched.

    Returns
    -------
    Matches
        A list of :class:`Match`, each query's best first (ranks 1..k), queries in order; takes shorter than the
        shortest window are skipped (``Matches.skipped``).
    """
    queries = [query] if isinstance(query, (Motion, str, Path)) else list(query)
    if not queries:
        raise ArgumentError("no query to search for")
    if not takes:
        raise ArgumentError("no takes to search")
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ArgumentError(f"k must be a whole number of at least 1, got {k!r}")
    if not (math.isfinite(overlap) and 0 <= overlap <= 1):
        raise ArgumentError(f"overlap must be a share of the query's duration from 0 to 1, got {overlap!r}")
    motions = [as_motion(q) for q in queries]
    reference = motions[0]
    configuration = configuration_for(reference, metric)
    prepared = [prepare(m if i == 0 else corresponding(reference, m, joint_map)[1], configuration=configuration)
                for i, m in enumerate(motions)]  # fmt: skip
    plans = [_plan(prepared_span(p), k, min_length, max_length, overlap, prune) for p in prepared]
    work = _Search([_Query(p.q, p.anchors, prepared_span(p), p.motion.source) for p in prepared], plans,
                   configuration, reference, joint_map)  # fmt: skip
    per_query: list[list[Match]] = [[] for _ in work.queries]
    profiles: list[TakeProfile] = []

    def limits() -> list[float]:  # each query's k-th best distance so far (inf with fewer than k)
        return [sorted(m.distance for m in found)[k - 1] if len(found) >= k else math.inf for found in per_query]

    waiting: dict[int, list[_Traced]] = {}  # takes searched, not yet counted: some take before them is not in
    counted = 0  # takes are counted in order, each with the thresholds of the takes before it
    for index, results in _run(work, takes, jobs, scheduler, limits):
        waiting[index] = results
        while counted in waiting:
            thresholds = limits()
            for slot, result in enumerate(waiting.pop(counted)):
                matches, profile = _within(result, thresholds[slot])
                per_query[slot] += matches
                profiles.append(profile)
            counted += 1
    if all(p.skipped for p in profiles):
        longest = min(plan.shortest for plan in plans)
        raise MotionDataError(f"no take is as long as the shortest window ({longest:.3g} s): nothing to search")
    ranked = []
    for slot, matches in enumerate(per_query):
        best = sorted(matches, key=lambda m: (m.distance, m.take_index, m.start_frame))[:k]
        ranked += [_ranked(m, slot, rank + 1) for rank, m in enumerate(best)]
    settings = {
        "queries": [query.source for query in work.queries],
        **plans[0].to_dict(),
        "metric": configuration.metric.to_dict(),
    }
    settings["per_query"] = [plan.to_dict() for plan in plans] if len(plans) > 1 else None
    return Matches(ranked, sorted(profiles, key=lambda p: (p.query_index, p.take_index)), settings)


def window_length(value: float | str | None, default: float, seconds: float, name: str) -> float:
    """A window length in seconds: ``value`` seconds, ``"<f>x"`` (f times the query's ``seconds``), ``"<s>s"``, or
    ``default`` times the query's duration for None; ArgumentError for anything else, or a length not above 0."""
    if value is None:
        length = default * seconds
    elif isinstance(value, str):
        text = value.strip().lower()
        try:
            length = float(text[:-1]) * seconds if text.endswith("x") else float(text.removesuffix("s"))
        except ValueError:
            raise ArgumentError(
                f"{name} must be seconds (1.5, 1.5s) or a multiple of the query (0.5x), got {value!r}"
            ) from None
    else:
        length = float(value)
    if not (math.isfinite(length) and length > 0):
        raise ArgumentError(f"{name} must be a positive length, got {value!r}")
    return length


def _plan(seconds: float, k: int, shortest, longest, overlap: float, prune: bool) -> Plan:
    low = window_length(shortest, MIN_LENGTH, seconds, "min_length")
    high = window_length(longest, MAX_LENGTH, seconds, "max_length")
    if low > high:
        raise ArgumentError(f"min_length ({low:.3g} s) is more than max_length ({high:.3g} s)")
    return Plan(k, low, high, overlap * seconds, prune)


def _run(work: _Search, takes, jobs: int, scheduler: str | None, limits):
    """(take index, traced results) for every take: in this process one after another, each with the thresholds
    ``limits()`` of the takes before it (:func:`search_take`), or on ``jobs`` local workers or on Dask (one take per
    task, without them; :func:`search` applies them afterwards, :func:`_within`)."""
    if scheduler is not None:
        from ..batch.backends import dask_client

        with dask_client(scheduler, jobs) as client:
            from distributed import as_completed as dask_completed

            shared = client.scatter(work, broadcast=True)
            futures = {
                client.submit(_searched_on_dask, shared, index, take, pure=False): index
                for index, take in enumerate(takes)
            }
            for future in dask_completed(futures):
                yield futures[future], future.result()
        return
    if jobs <= 1 or len(takes) == 1:
        for index, take in enumerate(takes):
            yield index, work.take(index, take, limits())
        return
    from concurrent.futures import as_completed

    from ..batch.backends import worker_pool

    with worker_pool(jobs, _worker_init, work) as pool:
        futures = {pool.submit(_searched, index, take): index for index, take in enumerate(takes)}
        for future in as_completed(futures):
            yield futures[future], future.result()


def _ranked(match: Match, query_index: int, rank: int) -> Match:
    return replace(match, query_index=query_index, rank=rank)
