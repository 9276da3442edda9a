"""Analytic two-bone IK for the legs of footplant enforcement (:mod:`.footplant`): hip, knee and ankle turned so
that the ankle reaches a target.

The knee bends about its hinge (the normal of the hip-knee-ankle plane; for a nearly straight leg, the clip's own
knee axis fixed in the thigh's frame) by the angle that puts the ankle at the target's distance from the hip (the
law of cosines), then the hip swings the leg onto the target (minimal rotation), carrying the bend plane with it, so
the knee stays on its side; a target at the ankle leaves the leg unchanged. Positions are world positions in any
length unit, rotations (frames, 3, 3) matrices in world axes; vectorized over frames.

Public names: two_bone_ik, IKResult, HINT_BELOW_DEGREES.
"""

from dataclasses import dataclass

import numpy as np

from ..easing import smoothstep
from ..geometry import so3
from ..geometry.manifold import Directions

HINT_BELOW_DEGREES = 5.0  # knees bent less than this take the clip's own knee axis as their hinge
_EPS = 1e-12


def _unit(vectors: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors / np.where(norms > 0, norms, 1.0)


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimal rotations (frames, 3, 3) taking the directions of a (frames, 3) onto those of b (frames, 3)."""
    return so3.exp(Directions(1).log(_unit(a)[:, None], _unit(b)[:, None])[:, 0])


def _perpendicular(vectors: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each of ``vectors`` (frames, 3)."""
    axis = np.zeros_like(vectors)
    axis[np.arange(len(vectors)), np.argmin(np.abs(vectors), axis=-1)] = 1.0
    return _unit(np.cross(vectors, axis))


@dataclass(frozen=True)
class IKResult:
    """What :func:`two_bone_ik` found, per frame.

    Attributes
    ----------
    delta_hip : ndarray, shape (frames, 3, 3)
        The world rotation about the hip applied to the thigh: ``W_hip' = delta_hip W_hip``.
    delta_bend : ndarray, shape (frames, 3, 3)
        The knee's own rotation (in the old pose's world axes): ``W_knee' = delta_hip delta_bend W_knee``.
    knee, ankle : ndarray, shape (frames, 3)
        New knee and ankle positions.
    reachable : ndarray of bool, shape (frames,)
        Whether the target was within the leg's reach (else the leg points at it, fully extended or folded).
    """

    delta_hip: np.ndarray
    delta_bend: np.ndarray
    knee: np.ndarray
    ankle: np.ndarray
    reachable: np.ndarray


def two_bone_ik(
    hip: np.ndarray,
    knee: np.ndarray,
    ankle: np.ndarray,
    target: np.ndarray,
    *,
    hinge_hint: np.ndarray | None = None,
) -> IKResult:
    """Analytic two-bone IK: turn thigh (hip to knee) and shin (knee to ankle) so the ankle reaches ``target``.

    The knee turns about its hinge n (perpendicular to the thigh) by the angle alpha that puts the ankle at the
    target's distance from the hip: with u the thigh, v the shin, ``|u + R_n(alpha) v|^2 = d^2`` is
    ``A cos(alpha) + B sin(alpha) = (d^2 - |u|^2 - |v|^2) / 2``, ``A = u . v``, ``B = u . (n x v)``, solved for the
    root nearest 0 (the law of cosines when n is the plane's normal), so a target at the ankle leaves the leg as it
    is. Then the hip swings the leg onto the target by the minimal rotation, carrying the bend plane with it.

    Parameters
    ----------
    hip, knee, ankle, target : ndarray, shape (frames, 3)
        World positions (any length unit).
    hinge_hint : ndarray, shape (frames, 3), optional
        The knee's hinge axis in the world. The hinge is the hip-knee-ankle plane's normal where the knee is bent
        by ``HINT_BELOW_DEGREES`` or more, the hint where it is straight, and a smooth mix in between (the plane is
        noise there); without a hint, straight frames take the nearest bent frame's normal.
    """
    thigh, shin, reach = knee - hip, ankle - knee, target - hip
    l1, l2, distance = (np.linalg.norm(v, axis=-1) for v in (thigh, shin, reach))
    normal = np.cross(thigh, shin)
    size = np.linalg.norm(normal, axis=-1)
    bend = np.arctan2(size, np.einsum("fi,fi->f", thigh, shin))  # 0 for a straight leg
    hinge = normal / np.where(size > 0, size, 1.0)[:, None]
    flat = size <= 1e-9 * l1 * l2
    if hinge_hint is not None:
        hint = np.asarray(hinge_hint, dtype=float)
        hint = _unit(hint - np.einsum("fi,fi->f", hint, thigh)[:, None] * thigh / (l1**2)[:, None])
        mix = smoothstep(bend / np.radians(HINT_BELOW_DEGREES))[:, None]
        mixed = mix * hinge + (1 - mix) * hint
        hinge = np.where((np.linalg.norm(mixed, axis=-1) > 1e-6)[:, None], _unit(mixed), hint)
    elif np.any(flat) and np.any(~flat):
        index = np.arange(len(flat))
        bent = np.flatnonzero(~flat)
        after = bent[np.clip(np.searchsorted(bent, index), 0, len(bent) - 1)]
        before = bent[np.clip(np.searchsorted(bent, index) - 1, 0, len(bent) - 1)]
        nearest = np.where(np.abs(before - index) <= np.abs(after - index), before, after)
        hinge = np.where(flat[:, None], hinge[nearest], hinge)
    elif np.any(flat):
        hinge = np.where(flat[:, None], _perpendicular(thigh), hinge)
    along = np.einsum("fi,fi->f", thigh, shin)
    across = np.einsum("fi,fi->f", thigh, np.cross(hinge, shin))
    amplitude = np.hypot(along, across)
    wanted = 0.5 * (distance**2 - l1**2 - l2**2)
    reachable = np.abs(wanted) <= amplitude
    ratio = np.clip(wanted / np.where(amplitude > 0, amplitude, 1.0), -1.0, 1.0)
    phase, spread = np.arctan2(across, along), np.arccos(ratio)
    roots = np.stack([phase + spread, phase - spread])
    roots = (roots + np.pi) % (2 * np.pi) - np.pi
    alpha = np.take_along_axis(roots, np.argmin(np.abs(roots), axis=0)[None], axis=0)[0]
    delta_bend = so3.exp(hinge * alpha[:, None])
    bent_ankle = thigh + np.einsum("fij,fj->fi", delta_bend, shin)
    swing = _rotation_between(bent_ankle, reach)
    return IKResult(
        swing,
        delta_bend,
        hip + np.einsum("fij,fj->fi", swing, thigh),
        hip + np.einsum("fij,fj->fi", swing, bent_ankle),
        reachable,
    )


def _knee_axis_in_thigh(thigh_world: np.ndarray, hip, knee, ankle, min_bend_degrees: float = 20.0) -> np.ndarray:
    """The knee's hinge axis (3,) in the thigh's (hip joint's) frame, averaged over frames bent more than
    ``min_bend_degrees`` (a fixed perpendicular of the thigh when the leg never bends that much)."""
    thigh, shin = knee - hip, ankle - knee
    normal = np.cross(thigh, shin)
    bend = np.degrees(np.arctan2(np.linalg.norm(normal, axis=-1), np.einsum("fi,fi->f", thigh, shin)))
    chosen = bend > min_bend_degrees
    if not np.any(chosen):
        local = np.einsum("fji,fj->fi", thigh_world, _perpendicular(thigh))
        return _unit(local.mean(axis=0))
    local = np.einsum("fji,fj->fi", thigh_world[chosen], _unit(normal[chosen]))
    return _unit(local.mean(axis=0))
