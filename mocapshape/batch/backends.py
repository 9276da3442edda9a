"""Where the pairs of a batch are computed: in this process, in local worker processes, or on a Dask cluster.

Every backend runs the same deterministic code on the same arrays
(:func:`~mocapshape.operations.comparison.compare_srvs`),
so results do not depend on the backend or the worker count. Workers are the parallelism: each one limits BLAS to
one thread (threadpoolctl), so that worker processes do not oversubscribe the cores. Local workers die with the
process that started them (Linux: ``PR_SET_PDEATHSIG``; everywhere: a watchdog thread that polls the parent pid
every second), leave SIGINT to it, and are stopped at once when it stops early (an error, SIGTERM, Ctrl-C).

Public names: Workload, Row, run_pairs, pair_workers, single_threaded, worker_pool, dask_client, CONNECT_SECONDS.
"""

import contextlib
import ctypes
import functools
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import MocapshapeError
from ..geometry.heading import Heading
from ..model.metric import Metric
from ..operations.windows import compare_matched

CONNECT_SECONDS = 10  # how long to try to reach a Dask scheduler
Row = tuple  # (i, j, distance, unaligned, angle, fallback, window or None[, the ElasticResult])


@dataclass(frozen=True, eq=False)
class Workload:
    """What every pair of a batch needs, sent once to each worker.

    Attributes
    ----------
    qs : list of ndarray, (motions,)
        The SRVs, shapes (pieces_k, dimension).
    anchors : list of ndarray, (motions,)
        Each motion's heading anchors (k, 3).
    diagonal : ndarray, shape (dimension,)
    heading : Heading
    metric : Metric
    detail : bool
        Rows also carry the ElasticResult (warp and per-coordinate cost).
    match : str
        "auto", "whole" or "window" (:func:`~mocapshape.operations.windows.uses_window`).
    spans, frame_times : list of float, (motions,)
        Seconds each analysis curve covers, and each file's frame time (for window matching and its report).
    """

    qs: list[np.ndarray]
    anchors: list[np.ndarray]
    diagonal: np.ndarray
    heading: Heading
    metric: Metric
    detail: bool = False
    match: str = "whole"
    spans: list[float] | None = None
    frame_times: list[float] | None = None

    def rows(self, pairs: list[tuple[int, int]]) -> list[Row]:
        """The rows ``(i, j, distance, unaligned, angle, fallback, window[, elastic result])`` of ``pairs``: motion
        j warped onto i (window: the :class:`~mocapshape.operations.windows.Window` of a window-matched pair, or
        None)."""
        rows = []
        spans = self.spans or [1.0] * len(self.qs)
        frame_times = self.frame_times or [1.0] * len(self.qs)
        for i, j in pairs:
            result, window = compare_matched(
                self.qs[i],
                self.qs[j],
                self.diagonal,
                self.metric,
                match=self.match,
                spans=(spans[i], spans[j]),
                frame_times=(frame_times[i], frame_times[j]),
                heading=self.heading,
                anchors=(self.anchors[i], self.anchors[j]),
            )
            row: Row = (i, j, result.distance, result.unaligned, result.angle, result.forward.fallback, window)
            rows.append(row + (result.forward,) if self.detail else row)
        return rows


def _single_threaded_rows(work: Workload, pairs: list[tuple[int, int]]) -> list[Row]:
    with threadpool_limits(limits=1):
        return work.rows(pairs)


_WORKER: dict[str, Any] = {}


def single_threaded() -> None:
    """Limit BLAS to one thread for the life of this (worker) process: the processes are the parallelism."""
    threadpool_limits(limits=1)


def _worker_init(work: Workload) -> None:
    single_threaded()
    _WORKER["work"] = work


_PR_SET_PDEATHSIG = 1
WATCHDOG_SECONDS = 1.0


def _die_with_parent() -> None:
    """In a worker: exit when the parent process dies (even by kill -9), and leave SIGINT/SIGTERM handling to it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group; the parent stops the workers
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True, name="mocapshape-watchdog").start()


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(WATCHDOG_SECONDS)
        if os.getppid() != parent:
            os._exit(1)


def _pool_init(initializer: Callable[..., None], *arguments: Any) -> None:
    _die_with_parent()
    initializer(*arguments)


@contextlib.contextmanager
def worker_pool(jobs: int, initializer: Callable[..., None], *arguments: Any) -> Iterator[ProcessPoolExecutor]:
    """A process pool whose workers die with this process; on any exception the workers are stopped at once
    (pending work cancelled, running work killed) instead of being waited for."""
    pool = ProcessPoolExecutor(jobs, initializer=functools.partial(_pool_init, initializer, *arguments))
    try:
        yield pool
    except BaseException:
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            with contextlib.suppress(OSError, AttributeError):
                process.kill()
        raise
    else:
        pool.shutdown()


def _worker_chunk(pairs: list[tuple[int, int]]) -> list[Row]:
    return _WORKER["work"].rows(pairs)


def _chunks(pairs: list[tuple[int, int]], workers: int) -> list[list[tuple[int, int]]]:
    """Chunks of pairs, about 8 per worker and at most 256 pairs each, so scheduling overhead stays small."""
    size = max(1, min(256, len(pairs) // max(1, 8 * workers)))
    return [pairs[k : k + size] for k in range(0, len(pairs), size)]


def run_pairs(
    work: Workload,
    pairs: list[tuple[int, int]],
    *,
    on_result: Callable[[list[Row]], None],
    jobs: int = 1,
    scheduler: str | None = None,
) -> None:
    """Compute ``pairs`` [(i, j)] of ``work`` and call ``on_result(rows)`` with each finished chunk.

    ``scheduler``: None (local: in this process when ``jobs`` is 1, else ``jobs`` worker processes), ``"local"``
    (an embedded Dask cluster of ``jobs`` workers) or the address of a Dask scheduler.
    """
    if not pairs:
        return
    if scheduler is not None:
        _run_dask(work, pairs, jobs, scheduler, on_result)
    elif jobs <= 1 or len(pairs) <= 4:
        for chunk in _chunks(pairs, 1):
            on_result(work.rows(chunk))
    else:
        with worker_pool(jobs, _worker_init, work) as pool:
            for future in as_completed([pool.submit(_worker_chunk, c) for c in _chunks(pairs, jobs)]):
                on_result(future.result())


@contextlib.contextmanager
def pair_workers(work: Workload, jobs: int = 1) -> Iterator[Callable[[list[tuple[int, int]]], "Future[list[Row]]"]]:
    """A ``submit(pairs) -> Future`` of rows of ``work``, for callers that choose the next pairs from the last
    results (nearest-neighbour search): ``jobs`` local worker processes (which die with this process and are
    stopped at once on an error), or this process when ``jobs`` is 1 (the future is then done when returned)."""
    if jobs <= 1:

        def here(pairs: list[tuple[int, int]]) -> "Future[list[Row]]":
            future: Future[list[Row]] = Future()
            try:
                future.set_result(work.rows(pairs))
            except MocapshapeError as error:
                future.set_exception(error)
            return future

        yield here
        return
    with worker_pool(jobs, _worker_init, work) as pool:
        yield lambda pairs: pool.submit(_worker_chunk, pairs)


@contextlib.contextmanager
def dask_client(scheduler: str, jobs: int = 1) -> Iterator[Any]:
    """A Dask ``distributed.Client``: of an embedded ``LocalCluster`` of ``jobs`` single-threaded worker processes
    for ``scheduler="local"``, else of the cluster whose scheduler is at that address (tried for
    ``CONNECT_SECONDS``). The cluster it started is closed at the end.

    Raises MocapshapeError, one line: Dask is not installed, or the scheduler cannot be reached (an OSError while
    connecting or while the client is in use, such as a scheduler lost on the way; mocapshape's own errors, some of
    which are OSErrors too, pass through as they are).
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise MocapshapeError("Dask is not installed: pip install 'mocapshape[dask]' (dask[distributed])") from None
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None)
        with Client(cluster if cluster is not None else scheduler, timeout=CONNECT_SECONDS) as client:
            yield client
    except MocapshapeError:
        raise
    except OSError as error:
        raise MocapshapeError(f"cannot reach the Dask scheduler {scheduler}: {error}") from None
    finally:
        if cluster is not None:
            cluster.close()


def _run_dask(
    work: Workload, pairs: list[tuple[int, int]], jobs: int, scheduler: str, on_result: Callable[[list[Row]], None]
) -> None:
    with dask_client(scheduler, jobs) as client:
        from distributed import as_completed as dask_completed

        shared = client.scatter(work, broadcast=True)
        workers = len(client.scheduler_info()["workers"]) or jobs
        futures = [client.submit(_single_threaded_rows, shared, chunk, pure=False) for chunk in _chunks(pairs, workers)]
        for future in dask_completed(futures):
            on_result(future.result())
