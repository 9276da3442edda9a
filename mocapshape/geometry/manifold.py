"""Discrete curves on product manifolds: the configuration space of a skeleton, one factor family at a time.

A :class:`ProductSpace` is a product of factor *families*; a family is ``count`` copies of one manifold, handled
together (vectorized over frames and factors):

- :class:`Euclidean`: R^3 (root paths, joint translations); points of shape (frames, count, 3).
- :class:`Rotations`: SO(3) (joint rotations); points (frames, count, 3, 3), matrices acting on column vectors.
- :class:`Directions`: S^2 = SO(3)/SO(2) (bone directions); points (frames, count, 3), unit vectors.

Conventions
- A discrete curve has frames 0..N at parameters theta_i = i / N in [0, 1], whatever the frame rate. Between
  frames it follows the geodesic ``c(t) = Exp_{c_k}(s Log_{c_k} c_{k+1})``, s = (t - theta_k) N.
- Every factor's velocities are written in one 3-dimensional vector space by right trivialization (the increment
  acts on the left, in the world/parent frame): R^3: ``p_{k+1} - p_k``; SO(3): ``log(R_{k+1} R_k^T)`` (a rotation
  vector, radians); S^2: the rotation vector of the minimal rotation taking u_k to u_{k+1} (so ``u' = xi x u``,
  ``xi`` perpendicular to u and ``|xi| = |u'|``, the generalized SRVT of Celledoni, Eidnes and Schmeding 2018).
  Tangent vectors at different points are therefore compared directly: parallel transport is the identity in
  these coordinates, and the group SO(3) acts on them by rotating the 3-vectors.
- The algebra vector of the product lists the families in order, each family's factors consecutively, three
  coordinates each; :attr:`ProductSpace.slices` gives each family's columns, :attr:`ProductSpace.names` one label
  per factor. The inner product is diagonal with one weight per factor (:meth:`ProductSpace.diagonal`).

Public names: Curve, Euclidean, Rotations, Directions, ProductSpace, cumulative_product.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError
from . import so3


@dataclass(frozen=True, eq=False)
class Curve:
    """Frames of a curve on a product space: one array per family, frames on axis 0.

    Attributes
    ----------
    points : tuple of ndarray
        ``points[f]`` has shape (frames, count_f, *point_shape_f), in the order of the space's families.
    """

    points: tuple[np.ndarray, ...]

    def __post_init__(self) -> None:
        counts = {len(p) for p in self.points}
        if len(counts) > 1:
            raise ArgumentError(f"every family needs the same number of frames, got {sorted(counts)}")

    @property
    def frame_count(self) -> int:
        """Number of frames, N + 1."""
        return len(self.points[0]) if self.points else 0

    def frames(self, index: slice | np.ndarray) -> "Curve":
        """The curve at the frames ``index`` (a slice or an index array)."""
        return Curve(tuple(p[index] for p in self.points))


class _Family:
    """``count`` copies of one manifold; ``kind`` names it (for display), ``point_shape`` is the shape of one point,
    ``translational`` says its points are places (moved by adding a vector), not orientations.

    Besides log/exp, a family corrects a curve towards a point: :meth:`correction` is the gap (count, 3) from a
    target to a point in the family's own coordinates, :meth:`corrected` applies a share of a gap at each frame, and
    :meth:`moved` adds a translation (only translations move; the others must be given zero).
    """

    kind = ""
    translational = False
    point_shape: tuple[int, ...] = (3,)

    def __init__(self, count: int):
        self.count = count

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.count})"


class Euclidean(_Family):
    """``count`` copies of R^3; increments ``p_{k+1} - p_k``."""

    kind = "R3"
    translational = True

    def correction(self, point: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``point - target`` (count, 3)."""
        return point - target

    def corrected(self, points: np.ndarray, gap: np.ndarray, share: np.ndarray) -> np.ndarray:
        """``points - share gap``: points (frames, count, 3), gap (count, 3), share (frames,)."""
        return points - share[:, None, None] * gap

    def moved(self, points: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """``points + translation`` (count, 3)."""
        return points + translation

    def log(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """Steps from ``start`` to ``end``, points (..., count, 3) -> vectors (..., count, 3)."""
        return end - start

    def exp(self, steps: np.ndarray, start: np.ndarray) -> np.ndarray:
        """``start + steps``."""
        return start + steps

    def integrate(self, start: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Points (K + 1, count, 3) from ``start`` (count, 3) through ``steps`` (K, count, 3), by a cumulative sum."""
        return start + np.concatenate([np.zeros((1,) + start.shape), np.cumsum(steps, axis=0)])

    def end_gap(self, steps: np.ndarray, start: np.ndarray) -> np.ndarray:
        """The end point relative to the start, ``sum_k steps_k`` (count, 3), of steps (K, count, 3)."""
        return steps.sum(axis=0)

    def closure(
        self, steps: np.ndarray, start: np.ndarray, weights: np.ndarray, closed: np.ndarray
    ) -> tuple[np.ndarray, float, np.ndarray]:
        """Closure error of the steps (K, count, 3) from ``start``: (gap (count, 3) on the ``closed`` coordinates,
        ``2 phi = sum w gap^2``, ``d phi / d steps`` (K, count, 3)); ``weights`` and ``closed`` are (count, 3)."""
        gap = np.where(closed, self.end_gap(steps, start), 0.0)
        return gap, float(np.sum(weights * gap**2)), np.broadcast_to(weights * gap, steps.shape)


class Rotations(_Family):
    """``count`` copies of SO(3); increments ``log(R_{k+1} R_k^T)`` (rotation vectors, world side)."""

    kind = "SO3"
    point_shape = (3, 3)

    def correction(self, point: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Rotation vectors (count, 3) of ``g`` with ``point = target g`` (the body-side gap)."""
        return so3.log(np.swapaxes(target, -1, -2) @ point)

    def corrected(self, points: np.ndarray, gap: np.ndarray, share: np.ndarray) -> np.ndarray:
        """``R exp(-share gap)`` at each frame: share 1 takes a point with gap ``g`` onto its target."""
        return points @ so3.exp(-share[:, None, None] * gap)

    def moved(self, points: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """Orientations do not move: ``translation`` must be zero."""
        assert not np.any(translation), "only translations move"
        return points

    def log(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """Rotation vectors of ``end start^T``, matrices (..., count, 3, 3) -> (..., count, 3)."""
        return so3.log(end @ np.swapaxes(start, -1, -2))

    def exp(self, steps: np.ndarray, start: np.ndarray) -> np.ndarray:
        """``exp(steps) @ start``."""
        return so3.exp(steps) @ start

    def integrate(self, start: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Matrices (K + 1, count, 3, 3): ``R_{k+1} = exp(steps_k) R_k`` from ``start``, by a parallel prefix scan."""
        return cumulative_product(np.concatenate([start[None], so3.exp(steps)]))

    def end_gap(self, steps: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Rotation vectors (count, 3) of ``R_K R_0^T = exp(steps_{K-1}) ... exp(steps_0)``."""
        return so3.log(cumulative_product(so3.exp(steps))[-1])

    def closure(
        self, steps: np.ndarray, start: np.ndarray, weights: np.ndarray, closed: np.ndarray
    ) -> tuple[np.ndarray, float, np.ndarray]:
        """Closure error ``phi = 1/2 sum w |log(R_K R_0^T)|^2`` of the steps (K, count, 3), exactly differentiated.

        With ``R = E_{K-1} ... E_0``, ``E_k = exp(steps_k)`` and the suffix products ``S_k = E_{K-1} ... E_{k+1}``,
        ``d phi / d steps_k = w J_l(steps_k)^T S_k^T log R`` (J_l the left Jacobian of exp). ``weights`` are per
        factor (count, 3), equal on a factor's three axes (the metric is bi-invariant), so ``closed`` is implied by
        them. Returns (gap (count, 3), ``2 phi``, gradient (K, count, 3)).
        """
        factors = so3.exp(steps)
        gap = so3.log(cumulative_product(factors)[-1])
        return gap, float(np.sum(weights * gap**2)), _pulled_back_gradient(steps, factors, gap, weights)


class Directions(_Family):
    """``count`` copies of the unit sphere S^2, acted on by SO(3); increments are minimal rotation vectors."""

    kind = "S2"

    def correction(self, point: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Rotation vectors (count, 3) of the minimal rotations taking ``point`` to ``target``."""
        return self.log(point[None], target[None])[0]

    def corrected(self, points: np.ndarray, gap: np.ndarray, share: np.ndarray) -> np.ndarray:
        """Each direction turned by ``exp(share gap)``: share 1 takes a point with gap ``g`` onto its target."""
        return np.einsum("fcij,fcj->fci", so3.exp(share[:, None, None] * gap), points)

    def moved(self, points: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """Directions do not move: ``translation`` must be zero."""
        assert not np.any(translation), "only translations move"
        return points

    def log(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """Rotation vectors (..., count, 3) of the minimal rotations taking unit vectors ``start`` to ``end``.

        The axis is ``start x end`` normalized, the angle ``atan2(|start x end|, start . end)``; antipodal
        points (angle pi, no unique axis) get an axis perpendicular to ``start``.
        """
        cross = np.cross(start, end)
        sine = np.linalg.norm(cross, axis=-1)
        angle = np.arctan2(sine, np.einsum("...i,...i->...", start, end))
        scale = np.divide(angle, sine, out=np.ones_like(angle), where=sine > 1e-300)
        rotvec = cross * scale[..., None]
        antipodal = (sine < 1e-12) & (angle > 1.0)
        if np.any(antipodal):
            helper = np.where(np.abs(start[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
            axis = np.cross(start, helper)
            axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
            rotvec = np.where(antipodal[..., None], np.pi * axis, rotvec)
        return rotvec

    def exp(self, steps: np.ndarray, start: np.ndarray) -> np.ndarray:
        """``exp(steps) @ start`` for unit vectors ``start``."""
        return so3.rotate(steps, start)

    def integrate(self, start: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Unit vectors (K + 1, count, 3): ``u_{k+1} = exp(steps_k) u_k`` from ``start``, by a parallel prefix scan."""
        products = cumulative_product(so3.exp(steps))
        return np.concatenate([start[None], np.einsum("kcij,cj->kci", products, start)])

    def end_gap(self, steps: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Rotation vectors (count, 3) of the minimal rotations from ``start`` (count, 3) to the curve's end."""
        end = np.einsum("cij,cj->ci", cumulative_product(so3.exp(steps))[-1], start)
        return self.log(start, end)

    def closure(
        self, steps: np.ndarray, start: np.ndarray, weights: np.ndarray, closed: np.ndarray
    ) -> tuple[np.ndarray, float, np.ndarray]:
        """Closure error ``phi = 1/2 sum w angle(u_0, u_K)^2`` of the steps (K, count, 3) from ``start``.

        With g the minimal rotation vector from u_0 to u_K = E_{K-1} ... E_0 u_0, ``d phi / d steps_k =
        w J_l(steps_k)^T S_k^T g``: the rotation group's formula with g in place of log R (a perturbation of step k
        moves u_K by ``S_k (J_l delta x u_{k+1})``, and ``d angle = -(u_0 . d u_K) / sin(angle)``).
        Returns (gap (count, 3), ``2 phi``, gradient (K, count, 3)); ``weights`` are per factor (count, 3).
        """
        factors = so3.exp(steps)
        end = np.einsum("cij,cj->ci", cumulative_product(factors)[-1], start)
        gap = self.log(start, end)
        return gap, float(np.sum(weights * gap**2)), _pulled_back_gradient(steps, factors, gap, weights)


Family = Euclidean | Rotations | Directions


@dataclass(frozen=True, eq=False)
class ProductSpace:
    """A product of factor families with one name per factor.

    Attributes
    ----------
    families : tuple of Euclidean, Rotations or Directions
    names : tuple of str
        One label per factor, in algebra order (family by family).
    """

    families: tuple[Family, ...]
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(self.names) != sum(f.count for f in self.families):
            raise ArgumentError(f"{len(self.names)} names for {sum(f.count for f in self.families)} factors")

    @property
    def factor_count(self) -> int:
        return len(self.names)

    @property
    def dimension(self) -> int:
        """Dimension of the algebra vector: 3 per factor."""
        return 3 * self.factor_count

    @property
    def slices(self) -> tuple[slice, ...]:
        """Columns of each family in the algebra vector."""
        bounds = np.cumsum([0] + [3 * f.count for f in self.families])
        return tuple(slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]))

    def diagonal(self, factor_weights: np.ndarray) -> np.ndarray:
        """The inner product's diagonal, shape (dimension,), from one weight per factor (factors,)."""
        return np.repeat(np.asarray(factor_weights, dtype=float), 3)

    def increments(self, curve: Curve) -> np.ndarray:
        """Right-trivialized steps between consecutive frames, shape (frames - 1, dimension); not divided by d theta."""
        steps = [family.log(points[:-1], points[1:]) for family, points in zip(self.families, curve.points)]
        return np.concatenate([s.reshape(len(s), -1) for s in steps], axis=1)

    def integrate(self, steps: np.ndarray, start: Curve) -> Curve:
        """Inverse of :meth:`increments`: the curve from one-frame ``start`` through ``steps`` (K, dimension)."""
        return Curve(
            tuple(
                family.integrate(points[0], steps[:, columns].reshape(len(steps), family.count, 3))
                for family, points, columns in zip(self.families, start.points, self.slices)
            )
        )

    def geodesic(self, start: Curve, end: Curve, fraction: float) -> Curve:
        """Points ``Exp_start(fraction Log_start end)`` on the geodesics between two curves of equal frame counts."""
        return Curve(
            tuple(
                family.exp(fraction * family.log(a, b), a)
                for family, a, b in zip(self.families, start.points, end.points)
            )
        )

    def sample(self, curve: Curve, fractional_frames: np.ndarray) -> Curve:
        """The curve at fractional frame numbers (0..N, clipped), on the geodesics between frames."""
        where = np.clip(np.asarray(fractional_frames, dtype=float), 0, curve.frame_count - 1)
        lower = np.minimum(np.floor(where).astype(np.int64), max(curve.frame_count - 2, 0))
        upper = np.minimum(lower + 1, curve.frame_count - 1)
        fraction = where - lower
        points = []
        for family, values in zip(self.families, curve.points):
            step = family.log(values[lower], values[upper])
            points.append(family.exp(fraction[:, None, None] * step, values[lower]))
        return Curve(tuple(points))


def _pulled_back_gradient(steps: np.ndarray, factors: np.ndarray, gap: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``w J_l(steps_k)^T S_k^T gap`` (K, count, 3) with the suffix products ``S_k = E_{K-1} ... E_{k+1}`` of the
    factors E (K, count, 3, 3), from one prefix scan of their transposes."""
    suffix_transposed = cumulative_product(np.swapaxes(factors[::-1], -1, -2))  # [k] = (E_{K-1}...E_{K-1-k})^T
    identity = np.broadcast_to(np.eye(3), (1,) + factors.shape[1:])
    suffix = np.concatenate([suffix_transposed[: len(steps) - 1][::-1], identity])
    pulled_back = np.einsum("kcab,cb->kca", suffix, gap)  # S_k^T gap
    return weights * so3.left_jacobian_transpose_apply(steps, pulled_back)


def cumulative_product(matrices: np.ndarray) -> np.ndarray:
    """``out[k] = matrices[k] @ ... @ matrices[0]`` along axis 0, by a parallel prefix scan (log2 N batched steps)."""
    result = np.array(matrices, dtype=float)
    shift = 1
    while shift < len(result):
        result[shift:] = result[shift:] @ result[:-shift].copy()
        shift *= 2
    return result
