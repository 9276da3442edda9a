"""Curves of a set on the configuration space: turned about the up axis, their start poses averaged, rotations
averaged, and a mean's SRV mapped back to a curve.

Public names: turned, placed_starts, point_mean, rotation_mean, sampled_rotations, mean_curve, raw_mean.
"""

from collections.abc import Sequence

import numpy as np

from ..geometry import so3
from ..geometry.heading import rotate
from ..geometry.manifold import Curve
from ..geometry.srv import srv_inverse, srv_nodes_inverse, srv_transform
from ..model.configuration import Configuration
from ..model.motion import Motion
from ..operations.prepared import PreparedMotion

POINT_MEAN_ROUNDS = 8  # Karcher iterations for the mean of start poses (they are close: a few suffice)


def turned(curve: Curve, configuration: Configuration, angle: float) -> Curve:
    """``curve`` with its heading factors turned by ``angle`` radians about the configuration's up axis, as a turn
    of the whole motion acts on them (vectors and directions rotated, rotations multiplied on the world side)."""
    turn = so3.axis_rotation("XYZ"[configuration.up], np.array(angle))
    points = []
    for family, values, columns in zip(configuration.space.families, curve.points, configuration.space.slices):
        mask = configuration.heading_factors[columns.start // 3 : columns.stop // 3]
        moved = np.array(values, copy=True)
        if family.kind == "SO3":
            moved[:, mask] = turn @ values[:, mask]
        else:
            moved[:, mask] = values[:, mask] @ turn.T
        points.append(moved)
    return Curve(tuple(points))


def placed_starts(
    starts: Sequence[Curve], configuration: Configuration, angles: np.ndarray, anchor: int = 0
) -> list[Curve]:
    """One-frame start poses turned by ``angles`` (radians) and shifted along the floor so that every heading
    translation factor starts where ``starts[anchor]`` (turned) starts horizontally (heights kept)."""
    moved = [turned(start, configuration, float(angle)) for start, angle in zip(starts, angles)]
    first = configuration.space.families[0]
    if first.kind != "R3":
        return moved
    mask = configuration.heading_factors[: first.count]
    horizontal = [axis for axis in range(3) if axis != configuration.up]
    target = moved[anchor].points[0]
    placed = []
    for curve in moved:
        translations = np.array(curve.points[0], copy=True)
        for axis in horizontal:
            translations[:, mask, axis] = target[:, mask, axis]
        placed.append(Curve((translations,) + curve.points[1:]))
    return placed


def point_mean(points: Sequence[Curve], configuration: Configuration) -> Curve:
    """The Karcher mean of one-frame curves (poses) on the product space, family by family: from the first, steps
    ``Exp_m(mean_i Log_m x_i)`` (:data:`POINT_MEAN_ROUNDS` of them)."""
    space = configuration.space
    stacked = Curve(tuple(np.concatenate([p.points[f] for p in points]) for f in range(len(space.families))))
    mean = stacked.frames(slice(0, 1))
    for _ in range(POINT_MEAN_ROUNDS):
        mean = Curve(
            tuple(
                family.exp(family.log(m, values).mean(axis=0, keepdims=True), m)
                for family, m, values in zip(space.families, mean.points, stacked.points)
            )
        )
    return mean


def rotation_mean(rotations: np.ndarray) -> np.ndarray:
    """The chordal mean over axis 0 of rotations (n, ..., 3, 3): the rotation nearest their sum (SVD)."""
    total = np.sum(rotations, axis=0)
    u, _, vt = np.linalg.svd(total)
    sign = np.sign(np.linalg.det(u @ vt))
    u[..., :, 2] *= np.where(sign == 0, 1.0, sign)[..., None]
    return u @ vt


def sampled_rotations(motion: Motion, frames: np.ndarray) -> np.ndarray:
    """Local rotations (frames, rotation joints, 3, 3) of ``motion`` at fractional ``frames``, on the geodesics."""
    rotations = motion.rotations()
    where = np.clip(np.asarray(frames, dtype=float), 0, motion.frame_count - 1)
    lower = np.minimum(np.floor(where).astype(np.int64), max(motion.frame_count - 2, 0))
    upper = np.minimum(lower + 1, motion.frame_count - 1)
    return so3.geodesic(rotations[lower], rotations[upper], (where - lower)[:, None])


def mean_curve(q: np.ndarray, start: Curve, configuration: Configuration, frames: int) -> Curve:
    """The curve of the node SRV ``q`` (M + 1, d) from ``start`` (:func:`~mocapshape.geometry.srv.srv_nodes_inverse`),
    sampled at ``frames`` evenly spaced parameters on its geodesics."""
    space = configuration.space
    curve = srv_nodes_inverse(q, start, space, configuration.diagonal)
    return space.sample(curve, np.linspace(0.0, curve.frame_count - 1, frames))


def raw_mean(prepared: Sequence[PreparedMotion], frames: Sequence[np.ndarray], angles: np.ndarray) -> Curve:
    """The mean of the registered raw curves, as a motion is written (its capture's detail kept, as blends keep
    theirs): each raw curve sampled at its fractional ``frames[i]`` (output frames,), its SRV on that grid
    (piecewise constant) turned by ``angles[i]``, the SRVs averaged and mapped back by ``R^-1`` from the Karcher mean
    of the registered raw start poses (:func:`placed_starts`, :func:`point_mean`)."""
    configuration = prepared[0].configuration
    space, diagonal, heading = configuration.space, configuration.diagonal, configuration.heading
    samples = [space.sample(p.raw, f) for p, f in zip(prepared, frames)]
    q = np.mean([rotate(srv_transform(s, space, diagonal), heading, float(a)) for s, a in zip(samples, angles)], axis=0)
    starts = placed_starts([s.frames(slice(0, 1)) for s in samples], configuration, angles)
    return srv_inverse(q, point_mean(starts, configuration), space, diagonal)
