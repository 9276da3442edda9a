"""The one comparison path: elastic and parametrized distances between two motions' SRVs.

:func:`compare_srvs` works on arrays and is what every caller uses: :func:`distance` (the library's pair
distance), the batch workers, :mod:`~mocapshape.alignment` and :mod:`~mocapshape.blending`. Warps act on the second
motion: the forward result finds phi with ``b o phi`` nearest ``a``; the backward result warps ``a`` onto ``b``, and
the reported distance is the mean of both.

Public names: Comparison, compare_srvs, PairResult, pair_result, distance, check_same_skeleton, prepare_pair.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .bvh import as_motion
from .configuration import Configuration, PreparedMotion, configuration_for, prepare
from .elastic import ElasticResult, Warp, elastic_distance, warp_cost
from .errors import SkeletonMismatchError
from .metric import Metric
from .motion import Motion


@dataclass(frozen=True)
class Comparison:
    """Array-level result of one pair: ``forward`` warps b onto a, ``backward`` a onto b (when asked)."""

    forward: ElasticResult
    backward: ElasticResult | None
    unaligned: float

    @property
    def distance(self) -> float:
        """The reported value: the mean of both directions when both exist."""
        if self.backward is None:
            return self.forward.distance
        return 0.5 * (self.forward.distance + self.backward.distance)


def compare_srvs(
    q_a: np.ndarray, q_b: np.ndarray, diagonal: np.ndarray, metric: Metric, *, both_directions: bool = True
) -> Comparison:
    """Elastic distances (both warp directions) and the parametrized distance d_P between two SRVs.

    Parameters
    ----------
    q_a, q_b : ndarray, shapes (N_a, d) and (N_b, d)
        Piecewise-constant SRVs on [0, 1] in one configuration space.
    diagonal : ndarray, shape (d,)
        The inner product.
    metric : Metric
        Whether to align, and how the warp is searched.
    both_directions : bool
        Also warp a onto b (for the symmetric distance); False computes the forward direction only.
    """
    identity = warp_cost(q_a, q_b, diagonal, Warp.identity())
    unaligned = float(np.sqrt(max(identity.sum(), 0.0)))
    if not metric.align:
        result = ElasticResult(unaligned, Warp.identity(), identity)
        return Comparison(result, result if both_directions else None, unaligned)

    def solve(q0: np.ndarray, q1: np.ndarray) -> ElasticResult:
        return elastic_distance(
            q0,
            q1,
            diagonal,
            max_step=metric.max_step,
            coarse_to_fine=metric.coarse_to_fine,
            band=metric.band,
            identity_cost=identity,
        )

    forward = solve(q_a, q_b)
    backward = solve(q_b, q_a) if both_directions else None
    return Comparison(forward, backward, unaligned)


def check_same_skeleton(a: Motion, b: Motion) -> None:
    """Raise :class:`SkeletonMismatchError` unless the two motions share joint names, tree and channel kinds."""
    difference = a.skeleton.first_difference(b.skeleton)
    if difference:
        raise SkeletonMismatchError(f"{a.source} and {b.source} do not share a skeleton: {difference}")


def prepare_pair(a: Motion, b: Motion, metric: Metric | None) -> tuple[PreparedMotion, PreparedMotion]:
    """Both motions prepared in the first one's configuration."""
    check_same_skeleton(a, b)
    configuration = configuration_for(a.skeleton, metric)
    return prepare(a, configuration=configuration), prepare(b, configuration=configuration)


@dataclass(frozen=True)
class PairResult:
    """Distances between two motions (:func:`distance`).

    Attributes
    ----------
    distance : float
        The symmetric elastic distance: mean of ``forward`` and ``backward`` (d_P when the metric does not align).
    forward, backward : float
        d_S with b warped onto a, and with a warped onto b.
    unaligned : float
        The parametrized distance d_P (no warp).
    warp : Warp
        The forward warp phi on [0, 1]: ``b o phi`` is aligned to a.
    joint_squared : dict of str to float
        Each factor's part of the squared forward distance, by factor name (``"<joint> position"`` for
        translations); the values sum to ``forward ** 2``.
    configuration : Configuration
        The configuration space and metric used.
    """

    distance: float
    forward: float
    backward: float
    unaligned: float
    warp: Warp
    joint_squared: dict[str, float]
    configuration: Configuration

    @property
    def per_joint(self) -> list[dict[str, Any]]:
        """Each factor's share of the squared forward distance, largest first: rows ``joint, squared, share``."""
        total = float(np.sum(list(self.joint_squared.values())))
        rows = [
            {"joint": name, "squared": value, "share": value / total if total > 0 else 0.0}
            for name, value in self.joint_squared.items()
        ]
        return sorted(rows, key=lambda row: -row["squared"])


def pair_result(forward: ElasticResult, backward: float, unaligned: float, configuration: Configuration) -> PairResult:
    """The :class:`PairResult` of a forward elastic result, the backward distance and d_P."""
    squared = forward.per_coordinate.reshape(-1, 3).sum(axis=1)
    return PairResult(
        0.5 * (forward.distance + backward),
        forward.distance,
        backward,
        unaligned,
        forward.warp,
        dict(zip(configuration.space.names, squared.tolist())),
        configuration,
    )


def distance(a: Motion | str | Path, b: Motion | str | Path, metric: Metric | None = None) -> PairResult:
    """The elastic (reparametrization-invariant) distance between two motions of one skeleton.

    Parameters
    ----------
    a, b : Motion or path
        Motions, or BVH files to read.
    metric : Metric, optional
        How to compare (default ``Metric()``: every joint weight 1, translations 1 / L^2, elastic alignment).

    Returns
    -------
    PairResult

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:200]
    >>> later = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[200:400]
    >>> result = mocapshape.distance(walk, later)
    >>> 0 < result.distance < result.unaligned
    True
    >>> mocapshape.distance(walk, walk).distance
    0.0
    """
    first, second = prepare_pair(as_motion(a), as_motion(b), metric)
    configuration = first.configuration
    comparison = compare_srvs(first.q, second.q, configuration.diagonal, configuration.metric)
    backward = comparison.backward.distance if comparison.backward is not None else comparison.forward.distance
    return pair_result(comparison.forward, backward, comparison.unaligned, configuration)
