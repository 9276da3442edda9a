"""Discrete curves on the product group G = (R^3)^P x SO(3)^J, and the weighted inner product on its Lie algebra.

Conventions
- A curve has frames 0..N at parameters theta_i = i / N in [0, 1], whatever the frame rate.
- Group law: translations add, rotations multiply as matrices. Velocities are right-trivialized,
  ``xi = dc/dt c^-1``, so curves ``c g`` (g constant) share increments; between frames the curve is the geodesic
  ``c(t) = exp(s log(c_{k+1} c_k^-1)) c_k``.
- Lie algebra g = R^(3P + 3J): translation velocities first (P blocks of 3), then rotation vectors (J blocks of 3).
  Inner product ``<x, y> = sum_k weights_k x_k y_k``; on SO(3) it is bi-invariant.

Public names: GroupCurve, increments, integrate, sample, cumulative_product.
"""

from dataclasses import dataclass

import numpy as np

from . import so3


@dataclass(frozen=True, eq=False)
class GroupCurve:
    """Frames of a curve on (R^3)^P x SO(3)^J.

    Attributes
    ----------
    positions : ndarray, shape (frames, P, 3)
    rotations : ndarray, shape (frames, J, 3, 3)
    """

    positions: np.ndarray
    rotations: np.ndarray

    def __post_init__(self):
        if self.positions.shape[0] != self.rotations.shape[0]:
            raise ValueError(f"positions have {self.positions.shape[0]} frames, rotations {self.rotations.shape[0]}")

    @property
    def frame_count(self) -> int:
        return self.rotations.shape[0]

    @property
    def dimension(self) -> int:
        """Dimension of the Lie algebra, 3P + 3J."""
        return 3 * (self.positions.shape[1] + self.rotations.shape[1])

    def frames(self, index) -> "GroupCurve":
        return GroupCurve(self.positions[index], self.rotations[index])


def increments(curve: GroupCurve) -> np.ndarray:
    """Right-trivialized steps ``log(c_{i+1} c_i^-1)``, shape (frames - 1, 3P + 3J) (not divided by d theta)."""
    frames = curve.frame_count
    translation = np.diff(curve.positions, axis=0).reshape(frames - 1, -1)
    rotation = so3.log(curve.rotations[1:] @ np.swapaxes(curve.rotations[:-1], -1, -2)).reshape(frames - 1, -1)
    return np.concatenate([translation, rotation], axis=1)


def integrate(steps: np.ndarray, start: GroupCurve, position_count: int) -> GroupCurve:
    """Inverse of :func:`increments`: ``c_{i+1} = exp(steps_i) c_i`` from the one-frame curve ``start``."""
    split = 3 * position_count
    translation = steps[:, :split].reshape(len(steps), position_count, 3)
    positions = start.positions[0] + np.concatenate([np.zeros((1, position_count, 3)), np.cumsum(translation, 0)])
    factors = so3.exp(steps[:, split:].reshape(len(steps), -1, 3))
    rotations = cumulative_product(np.concatenate([start.rotations[:1], factors]))
    return GroupCurve(positions, rotations)


def cumulative_product(matrices: np.ndarray) -> np.ndarray:
    """``out[k] = matrices[k] @ ... @ matrices[0]`` along axis 0, by a parallel prefix scan (log2 N batched steps)."""
    result = np.array(matrices, dtype=float)
    shift = 1
    while shift < len(result):
        result[shift:] = result[shift:] @ result[:-shift].copy()
        shift *= 2
    return result


def sample(curve: GroupCurve, fractional_frames: np.ndarray) -> GroupCurve:
    """The curve at fractional frame numbers (0..N), on the geodesics between frames (linear for translations)."""
    where = np.clip(np.asarray(fractional_frames, dtype=float), 0, curve.frame_count - 1)
    lower = np.minimum(np.floor(where).astype(np.int64), max(curve.frame_count - 2, 0))
    upper = np.minimum(lower + 1, curve.frame_count - 1)
    fraction = where - lower
    positions = curve.positions[lower] + fraction[:, None, None] * (curve.positions[upper] - curve.positions[lower])
    step = so3.log(curve.rotations[upper] @ np.swapaxes(curve.rotations[lower], -1, -2))
    rotations = so3.exp(fraction[:, None, None] * step) @ curve.rotations[lower]
    return GroupCurve(positions, rotations)
