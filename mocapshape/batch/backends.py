"""Where the pairs of a batch are computed: in this process, in local worker processes, or on a Dask cluster.

Every backend runs the same deterministic code on the same arrays (:func:`~mocapshape.comparison.compare_srvs`),
so results do not depend on the backend or the worker count. Workers are the parallelism: each one limits BLAS to
one thread (threadpoolctl), so that worker processes do not oversubscribe the cores.

Public names: Row, run_pairs, CONNECT_SECONDS.
"""

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from ..comparison import compare_srvs
from ..errors import MocapshapeError
from ..metric import Metric

CONNECT_SECONDS = 10  # how long to try to reach a Dask scheduler
Row = tuple  # (i, j, forward, backward, unaligned[, the forward ElasticResult])


def _chunk_rows(
    qs: Sequence[np.ndarray], diagonal: np.ndarray, metric: Metric, pairs: list[tuple[int, int]], detail: bool
) -> list[Row]:
    rows = []
    for i, j in pairs:
        result = compare_srvs(qs[i], qs[j], diagonal, metric)
        backward = result.backward.distance if result.backward is not None else result.forward.distance
        row: Row = (i, j, result.forward.distance, backward, result.unaligned)
        rows.append(row + (result.forward,) if detail else row)
    return rows


def _single_threaded_chunk(*arguments: Any) -> list[Row]:
    with threadpool_limits(limits=1):
        return _chunk_rows(*arguments)


_WORKER: dict[str, Any] = {}


def _worker_init(qs: Sequence[np.ndarray], diagonal: np.ndarray, metric: Metric, detail: bool) -> None:
    threadpool_limits(limits=1)  # for the life of this worker process
    _WORKER.update(qs=qs, diagonal=diagonal, metric=metric, detail=detail)


def _worker_chunk(pairs: list[tuple[int, int]]) -> list[Row]:
    return _chunk_rows(_WORKER["qs"], _WORKER["diagonal"], _WORKER["metric"], pairs, _WORKER["detail"])


def _chunks(pairs: list[tuple[int, int]], workers: int) -> list[list[tuple[int, int]]]:
    """Chunks of pairs, about 8 per worker and at most 256 pairs each, so scheduling overhead stays small."""
    size = max(1, min(256, len(pairs) // max(1, 8 * workers)))
    return [pairs[k : k + size] for k in range(0, len(pairs), size)]


def run_pairs(
    qs: Sequence[np.ndarray],
    diagonal: np.ndarray,
    metric: Metric,
    pairs: list[tuple[int, int]],
    *,
    on_result: Callable[[list[Row]], None],
    jobs: int = 1,
    scheduler: str | None = None,
    detail: bool = False,
) -> None:
    """Compute ``pairs`` [(i, j)] of the SRVs ``qs`` and call ``on_result(rows)`` with each finished chunk.

    Rows are ``(i, j, forward, backward, unaligned)``, plus the forward ElasticResult (warp, per-coordinate
    cost) when ``detail``. ``scheduler``: None (local: in this process when ``jobs`` is 1, else ``jobs`` worker
    processes), ``"local"`` (an embedded Dask cluster of ``jobs`` workers) or the address of a Dask scheduler.
    """
    if not pairs:
        return
    if scheduler is not None:
        _run_dask(qs, diagonal, metric, pairs, jobs, scheduler, on_result, detail)
    elif jobs <= 1 or len(pairs) <= 4:
        for chunk in _chunks(pairs, 1):
            on_result(_chunk_rows(qs, diagonal, metric, chunk, detail))
    else:
        with ProcessPoolExecutor(jobs, initializer=_worker_init, initargs=(qs, diagonal, metric, detail)) as pool:
            for future in as_completed([pool.submit(_worker_chunk, c) for c in _chunks(pairs, jobs)]):
                on_result(future.result())


def _run_dask(qs, diagonal, metric, pairs, jobs, scheduler, on_result, detail) -> None:
    try:
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError:
        raise MocapshapeError("Dask is not installed: pip install 'mocapshape[dask]' (dask[distributed])") from None
    cluster = (
        LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None)
        if scheduler == "local"
        else None
    )
    try:
        with Client(cluster if cluster is not None else scheduler, timeout=CONNECT_SECONDS) as client:
            shared = client.scatter([qs, diagonal, metric], broadcast=True)
            workers = len(client.scheduler_info()["workers"]) or jobs
            futures = [
                client.submit(_single_threaded_chunk, *shared, chunk, detail, pure=False)
                for chunk in _chunks(pairs, workers)
            ]
            for future in dask_completed(futures):
                on_result(future.result())
    except OSError as error:
        raise MocapshapeError(f"cannot reach the Dask scheduler {scheduler}: {error}") from None
    finally:
        if cluster is not None:
            cluster.close()
