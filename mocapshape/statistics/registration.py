"""Registration of every motion of a set to a current mean, in this process, local workers or on Dask.

Each iteration of the mean registers every motion to the current mean: n independent comparisons on the one
comparison path (:func:`~mocapshape.operations.comparison.compare_srvs`, the mean first, so the forward warp phi
maps the mean's parameter to the motion's and the angle turns the motion onto the mean). The motions' SRVs are sent
to the workers once, when the :class:`Registrar` opens; each iteration sends only the mean's SRV and anchors. Local
workers are :func:`~mocapshape.batch.backends.worker_pool`'s (one BLAS thread each, dying with this process).

A registration never gets worse than the previous one: each motion's registration is the cheapest (exact prices) of
the global search, the previous warp and angle repriced against the new mean, and the previous registration composed
with a DP from the mean to the motion as previously registered (:meth:`_Set.refined`). That is what makes every
accepted step of the mean lower the energy (docs/METHOD.md section 15).

Public names: Registration, Registrar.
"""

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..batch.backends import Workload, dask_client, run_pairs, single_threaded, worker_pool
from ..elastic import Warp, elastic_distance, warp_cost
from ..geometry.heading import Heading, rotate
from ..model.metric import Metric
from ..operations.comparison import compare_srvs
from .projection import composed, registered_projection


@dataclass(frozen=True)
class Registration:
    """One motion registered to a mean: ``rotate(q, angle)`` warped by ``warp`` is nearest the mean.

    Attributes
    ----------
    distance : float
        ``|| q_mean - Q (q o phi) sqrt(phi') ||``, priced exactly for this warp and angle.
    warp : Warp
        phi, from the mean's parameter to the motion's, on [0, 1].
    angle : float
        Radians about the up axis turning the motion onto the mean.
    source : str
        "search" (the comparison's global search), "refined" (the previous registration composed with a DP on the
        motion as it registered it) or "kept" (the previous one, repriced).
    projection : ndarray or None, shape (M + 1, d)
        The registered SRV projected onto the mean's grid, once computed (:mod:`.projection`).
    """

    distance: float
    warp: Warp
    angle: float
    source: str = "search"
    projection: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def kept(self) -> bool:
        """Whether this is the previous registration, repriced."""
        return self.source == "kept"


@dataclass(frozen=True, eq=False)
class _Set:
    """What every registration needs, sent once per worker."""

    qs: list[np.ndarray]
    anchors: list[np.ndarray]
    diagonal: np.ndarray
    heading: Heading
    metric: Metric

    def register(
        self,
        q_mean: np.ndarray,
        anchors: np.ndarray,
        indices: Sequence[int],
        previous: Sequence[Registration | None] | None = None,
    ) -> list[Registration]:
        """Motions ``indices`` registered to ``q_mean``: the cheapest of the global search and, given ``previous``
        registrations (one per index), each refined and repriced."""
        found = []
        for k, i in enumerate(indices):
            best = None
            comparison = compare_srvs(
                q_mean,
                self.qs[i],
                self.diagonal,
                self.metric,
                heading=self.heading,
                anchors=(anchors, self.anchors[i]),
            )
            best = Registration(comparison.distance, comparison.forward.warp, comparison.angle)
            old = previous[k] if previous is not None else None
            if old is not None:
                for candidate in (self.refined(q_mean, i, old), self.repriced(q_mean, i, old)):
                    if candidate.distance < best.distance:
                        best = candidate
            found.append(best)
        return found

    def price(self, q_mean: np.ndarray, i: int, warp: Warp, angle: float) -> float:
        """The exact distance of motion ``i`` to ``q_mean`` under ``warp`` and ``angle``."""
        turned = rotate(self.qs[i], self.heading, angle)
        return float(np.sqrt(max(warp_cost(q_mean, turned, self.diagonal, warp).sum(), 0.0)))

    def repriced(self, q_mean: np.ndarray, i: int, old: Registration) -> Registration:
        """The registration ``old`` priced against ``q_mean``."""
        return Registration(self.price(q_mean, i, old.warp, old.angle), old.warp, old.angle, "kept")

    def refined(self, q_mean: np.ndarray, i: int, old: Registration) -> Registration:
        """The registration ``old`` composed with the DP's warp from ``q_mean`` to the motion as ``old`` registers
        it (projected onto the mean's grid, where a warp near the identity is a grid path), at ``old``'s angle."""
        registered = old.projection
        if registered is None or len(registered) != len(q_mean):
            registered = registered_projection(rotate(self.qs[i], self.heading, old.angle), old.warp, len(q_mean))
        metric = self.metric
        step = elastic_distance(
            q_mean,
            registered,
            self.diagonal,
            max_step=metric.max_step,
            coarse_to_fine=metric.coarse_to_fine,
            band=metric.band,
        )
        warp = composed(old.warp, step.warp)
        return Registration(self.price(q_mean, i, warp, old.angle), warp, old.angle, "refined")


_WORKER: dict[str, Any] = {}


def _init(data: _Set) -> None:
    single_threaded()
    _WORKER["set"] = data


def _chunk(q_mean: np.ndarray, anchors: np.ndarray, indices: list[int], previous) -> list:
    return _WORKER["set"].register(q_mean, anchors, indices, previous)


def _on_dask(data: _Set, q_mean: np.ndarray, anchors: np.ndarray, indices: list[int], previous) -> list:
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return data.register(q_mean, anchors, indices, previous)


class Registrar:
    """Registers a set of SRVs to a mean, in this process (``jobs`` 1), ``jobs`` local worker processes, or on Dask
    (``scheduler``: ``"local"`` for an embedded cluster of ``jobs`` workers, or a scheduler's address). A context
    manager: the workers live from ``with`` to its end.

    Parameters
    ----------
    qs : list of ndarray, shapes (N_i + 1, d)
        The motions' node SRVs.
    anchors : list of ndarray, shapes (k, 3)
        Their heading anchors.
    diagonal : ndarray, shape (d,)
    heading : Heading
    metric : Metric
    """

    def __init__(
        self,
        qs: list[np.ndarray],
        anchors: list[np.ndarray],
        diagonal: np.ndarray,
        heading: Heading,
        metric: Metric,
        *,
        jobs: int = 1,
        scheduler: str | None = None,
    ):
        self.data = _Set(list(qs), list(anchors), diagonal, heading, metric)
        self.jobs, self.scheduler = max(1, int(jobs)), scheduler
        self._pool: Any = None
        self._pool_context: Any = None
        self._client: Any = None
        self._dask: contextlib.ExitStack | None = None
        self._shared: Any = None
        self.comparisons = 0

    def __enter__(self) -> "Registrar":
        if self.scheduler is not None:
            with contextlib.ExitStack() as stack:  # closed at once if the scatter fails
                self._client = stack.enter_context(dask_client(self.scheduler, self.jobs))
                self._shared = self._client.scatter(self.data, broadcast=True)
                self._dask = stack.pop_all()
        elif self.jobs > 1 and len(self.data.qs) > 2:
            self._pool_context = worker_pool(self.jobs, _init, self.data)
            self._pool = self._pool_context.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._pool_context is not None:
            self._pool_context.__exit__(*exc)
        if self._dask is not None:
            self._dask.__exit__(*exc)

    def _chunks(self) -> list[list[int]]:
        n, workers = len(self.data.qs), self.jobs
        size = max(1, -(-n // (2 * workers)))
        return [list(range(k, min(k + size, n))) for k in range(0, n, size)]

    def register(
        self,
        q_mean: np.ndarray,
        anchors: np.ndarray,
        previous: Sequence[Registration] | None = None,
    ) -> list[Registration]:
        """Every motion registered to ``q_mean`` (M + 1, d) with heading anchors ``anchors`` (k, 3): the cheapest
        (exact prices) of the global search and, with ``previous`` registrations, each refined and repriced."""
        self.comparisons += len(self.data.qs)
        chunks = self._chunks()
        before = [None if previous is None else [previous[i] for i in chunk] for chunk in chunks]
        if self._client is not None:
            futures = [
                self._client.submit(_on_dask, self._shared, q_mean, anchors, chunk, old, pure=False)
                for chunk, old in zip(chunks, before)
            ]
            return [r for future in futures for r in future.result()]
        if self._pool is not None:
            futures = [self._pool.submit(_chunk, q_mean, anchors, c, old) for c, old in zip(chunks, before)]
            return [r for future in futures for r in future.result()]
        return self.data.register(q_mean, anchors, range(len(self.data.qs)), previous)

    def price(self, q_mean: np.ndarray, i: int, warp: Warp, angle: float) -> float:
        """The exact distance of motion ``i`` to ``q_mean`` under ``warp`` and ``angle``."""
        return self.data.price(q_mean, i, warp, angle)

    def pairwise(self) -> np.ndarray:
        """The symmetric matrix (n, n) of elastic distances between all pairs of the set, on the batch's backends
        (:func:`~mocapshape.batch.backends.run_pairs`, with this registrar's ``jobs`` and ``scheduler``; needs no
        ``with``)."""
        data = self.data
        n = len(data.qs)
        matrix = np.zeros((n, n))
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]

        def collect(rows: list) -> None:
            for i, j, d, *_ in rows:
                matrix[i, j] = matrix[j, i] = d

        work = Workload(data.qs, data.anchors, data.diagonal, data.heading, data.metric)
        run_pairs(work, pairs, on_result=collect, jobs=self.jobs, scheduler=self.scheduler)
        return matrix
