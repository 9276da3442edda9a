"""Free heading: the rotation of the second motion about the up axis that best fits the first (2-D Procrustes).

A rotation Q of a whole motion about the up axis turns the algebra vectors of some factors (all of them for bone
directions and the root path; the root's for joint rotations) and leaves the others alone
(:attr:`mocapshape.model.configuration.Configuration.heading_factors`). For a fixed warp, ``|| q0 - Q (q1 o phi)
sqrt(phi') ||^2`` depends on the angle only through the cross term ``int sqrt(phi') <q0, Q q1 o phi>``, which in
the horizontal plane (axes h1, h2 following the up axis cyclically) is ``A cos(angle) + B sin(angle)`` with
``A = sum w (a0 a1 + b0 b1)`` and ``B = sum w (b0 a1 - a0 b1)``: the best angle is ``atan2(B, A)``. A shift of the
root path along the floor changes no SRV (velocities do not see it), so it needs no search.

The alternation of the DP with this angle only lowers the cost, so it needs a start in the right basin. The angle
that fits the unwarped SRVs is a poor start: gait phases that are not yet aligned anti-correlate, much as a half
turn would. The start is instead fitted to each motion's *anchors*, time-averaged vectors that turn with the
heading (mean bone directions, or the mean axes of the joint carrying the body), which do not depend on phase:
:func:`anchor_angle`.

Public names: Heading, rotate, best_angle, anchor_angle.
"""

from dataclasses import dataclass

import numpy as np

from ..elastic import Warp, turning_sums
from ..jit import cached_njit


@dataclass(frozen=True, eq=False)
class Heading:
    """Which coordinates a heading rotation turns: ``factors`` (factors,) of bool, about axis ``up`` (0, 1, 2)."""

    factors: np.ndarray
    up: int

    def planes(self) -> tuple[np.ndarray, np.ndarray]:
        """Coordinate indices (turning factors,) of the two horizontal axes h1 = up + 1, h2 = up + 2 (mod 3)."""
        base = 3 * np.flatnonzero(self.factors)
        return base + (self.up + 1) % 3, base + (self.up + 2) % 3


def rotate(q: np.ndarray, heading: Heading, angle: float) -> np.ndarray:
    """``q`` (pieces, dimension) with the turning factors rotated by ``angle`` radians about the up axis
    (right-handed: counter-clockwise seen from above)."""
    first, second = heading.planes()
    return _rotated(np.asarray(q, dtype=float), first, second, float(np.cos(angle)), float(np.sin(angle)))


@cached_njit
def _rotated(q, first, second, cos, sin):
    """A copy of q with each coordinate pair (first[m], second[m]) (x, y) turned to (cos x - sin y, sin x + cos y),
    compiled."""
    turned = q.copy()
    for r in range(q.shape[0]):
        for m in range(first.shape[0]):
            x, y = q[r, first[m]], q[r, second[m]]
            turned[r, first[m]] = cos * x - sin * y
            turned[r, second[m]] = sin * x + cos * y
    return turned


def best_angle(
    q0: np.ndarray, q1: np.ndarray, diagonal: np.ndarray, warp: Warp, heading: Heading, *, pieces: tuple | None = None
) -> float:
    """The angle (radians) of the rotation of ``q1`` about the up axis that minimizes the cost of ``warp``
    (``pieces``: the warp's :func:`~mocapshape.elastic.warp_pieces`, if already known)."""
    along, across = turning_sums(q0, q1, diagonal, warp, *heading.planes(), pieces=pieces)
    return float(np.arctan2(across, along)) if along or across else 0.0


def anchor_angle(anchors_a: np.ndarray, anchors_b: np.ndarray, up: int) -> float:
    """The rotation (radians) about the up axis that best turns anchors b (k, 3) onto anchors a (k, 3)."""
    first, second = (up + 1) % 3, (up + 2) % 3
    a0, b0 = anchors_a[:, first], anchors_a[:, second]
    a1, b1 = anchors_b[:, first], anchors_b[:, second]
    along, across = float(np.sum(a0 * a1 + b0 * b1)), float(np.sum(b0 * a1 - a0 * b1))
    return float(np.arctan2(across, along)) if along or across else 0.0
