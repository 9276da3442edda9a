"""Principal modes of a motion set: tangent PCA in the SRV space at the elastic mean (docs/METHOD.md section 15).

Every motion registered to the mean has an SRV on the mean's grid (its registered SRV projected there,
:attr:`~.mean.MeanResult.projections`); with q_bar their mean, the tangent vectors are ``x_i = P r_i - q_bar``.
PCA takes the exact L2 inner product of node functions (the hats' mass matrix and the metric's diagonal,
:func:`~.projection.inner`): the Gram matrix ``K_ij = <x_i, x_j>`` is eigendecomposed, ``K = E diag(lambda) E^T``;
mode k is ``v_k = sum_i E_ik x_i / sqrt(lambda_k)`` (orthonormal in L2), motion i's score on it is
``s_ik = <x_i, v_k> = sqrt(lambda_k) E_ik``, its standard deviation ``sigma_k = sqrt(lambda_k / (n - 1))`` and its
share of the variance ``lambda_k / sum lambda``. A shape is ``q_bar + sum_k s_k v_k``, mapped back by R^-1 from the
mean's start pose (:meth:`~.mean.MeanResult.motion_of`); with every mode, a motion's own scores give back its
registered SRV exactly. Cost: one n x n Gram matrix (one product over the grid) and its eigendecomposition.

Public names: ModeModel, modes.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ArgumentError
from ..model.metric import Metric
from ..model.motion import Motion
from .mean import MeanResult, mean
from .projection import mass_banded

RANK_TOLERANCE = 1e-10  # eigenvalues below this share of the largest are no modes


@dataclass(frozen=True, eq=False)
class ModeModel:
    """Principal modes of a motion set at its elastic mean (:func:`modes`).

    Attributes
    ----------
    mean : MeanResult
    centre : ndarray, shape (M + 1, d)
        q_bar, the mean of the registered SRVs on the mean's grid (where the modes start).
    modes : ndarray, shape (K, M + 1, d)
        The modes, orthonormal in L2.
    sigmas : ndarray, shape (K,)
        Each mode's standard deviation (of the scores).
    explained : ndarray, shape (K,)
        Each mode's share of the total variance.
    scores : ndarray, shape (n, K)
        Every input's coordinates on the modes.
    """

    mean: MeanResult
    centre: np.ndarray
    modes: np.ndarray
    sigmas: np.ndarray
    explained: np.ndarray
    scores: np.ndarray

    @property
    def components(self) -> int:
        """K, the number of modes kept."""
        return len(self.sigmas)

    def srv(self, scores: np.ndarray) -> np.ndarray:
        """``q_bar + sum_k s_k v_k``: scores (K,) give a node SRV (M + 1, d); (m, K) give (m, M + 1, d)."""
        scores = np.asarray(scores, dtype=float)
        if scores.shape[-1] != self.components:
            raise ArgumentError(f"expected {self.components} scores per shape, got {scores.shape[-1]}")
        return self.centre + np.tensordot(scores, self.modes, axes=(-1, 0))

    def reconstruct(self, scores: np.ndarray, *, footplants: bool = False) -> Motion | list[Motion]:
        """The motion of scores (K,) (or a list of them for (m, K)), mapped back from :meth:`srv` by R^-1
        (:meth:`~.mean.MeanResult.motion_of`; with ``footplants``, feet held as the mean's)."""
        q = self.srv(scores)
        if q.ndim == 2:
            return self.mean.motion_of(q, footplants=footplants)
        return [self.mean.motion_of(one, footplants=footplants) for one in q]

    def along(self, mode: int, deviations: float, *, footplants: bool = False) -> Motion:
        """The motion ``deviations`` standard deviations along mode ``mode`` (0-based) from q_bar."""
        scores = np.zeros(self.components)
        scores[mode] = deviations * self.sigmas[mode]
        result = self.reconstruct(scores, footplants=footplants)
        assert isinstance(result, Motion)
        return result

    def sample_scores(self, n: int, seed: int | None = None) -> np.ndarray:
        """``n`` score vectors (n, K) drawn from the modes' Gaussian, independent N(0, sigma_k^2)."""
        return np.random.default_rng(seed).normal(size=(n, self.components)) * self.sigmas

    def sample(self, n: int, seed: int | None = None, *, footplants: bool = False) -> list[Motion]:
        """``n`` random motions of the model (scores from :meth:`sample_scores`)."""
        motions = self.reconstruct(self.sample_scores(n, seed), footplants=footplants)
        return motions if isinstance(motions, list) else [motions]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: per mode its standard deviation and share of the variance, every input's scores."""
        return {
            "components": self.components,
            "explained_variance": self.explained.tolist(),
            "cumulative_explained_variance": np.cumsum(self.explained).tolist(),
            "standard_deviations": self.sigmas.tolist(),
            "scores": {name: row.tolist() for name, row in zip(self.mean.names, self.scores)},
            "inner_product": "L2 of the node SRVs (hat functions) with the metric's weights, at the elastic mean",
        }

    def __repr__(self) -> str:
        shares = ", ".join(f"{100 * e:.1f}%" for e in self.explained[:3])
        return f"ModeModel({self.components} modes of {len(self.scores)} motions, explained {shares})"


def _mass_times(x: np.ndarray) -> np.ndarray:
    """The hats' mass matrix applied along axis 1 of node functions (n, M + 1, d)."""
    banded = mass_banded(x.shape[1])
    product = banded[1][None, :, None] * x
    product[:, :-1] += banded[0][1:][None, :, None] * x[:, 1:]
    product[:, 1:] += banded[2][:-1][None, :, None] * x[:, :-1]
    return product


def modes(
    motions: MeanResult | Sequence[Motion | str | Path],
    metric: Metric | None = None,
    *,
    components: int | None = None,
    **mean_options: Any,
) -> ModeModel:
    """Principal modes (tangent PCA at the elastic mean) of ``motions``, or of a mean already computed.

    Parameters
    ----------
    motions : MeanResult, or sequence of Motion or path
        A mean (:func:`~.mean.mean`), or the motions to take it of (with ``metric`` and ``mean_options``).
    components : int, optional
        Keep this many modes (default: all, at most n - 1).

    Returns
    -------
    ModeModel
    """
    result = motions if isinstance(motions, MeanResult) else mean(motions, metric, **mean_options)
    x = result.projections
    centre = x.mean(axis=0)
    x = x - centre
    diagonal = result.configuration.diagonal
    flat, weighted = x.reshape(len(x), -1), (_mass_times(x) * diagonal).reshape(len(x), -1)
    gram = 0.5 * (flat @ weighted.T + weighted @ flat.T)
    values, vectors = np.linalg.eigh(gram)
    order = np.argsort(values)[::-1]
    values, vectors = values[order], vectors[:, order]
    rank = int(np.sum(values > RANK_TOLERANCE * max(values[0], 1e-300))) if len(values) else 0
    if components is not None and components < 1:
        raise ArgumentError(f"components must be at least 1, got {components}")
    keep = rank if components is None else min(components, rank)
    values, vectors = values[:keep], vectors[:, :keep]
    roots = np.sqrt(values)
    basis = np.tensordot(vectors / roots, x, axes=(0, 0)) if keep else np.zeros((0,) + x.shape[1:])
    total = float(np.sum(np.clip(np.linalg.eigvalsh(gram), 0.0, None)))
    sigmas = roots / np.sqrt(max(len(x) - 1, 1))
    return ModeModel(result, centre, basis, sigmas, values / max(total, 1e-300), vectors * roots)
