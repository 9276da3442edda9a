"""Footplant enforcement: hold planted feet still and on the floor by analytic two-bone IK (METHOD.md section 9).

Given, for each leg (:func:`~mocapshape.feet.contacts.find_legs`), the frames it is planted, :func:`enforce_footplants`
moves each foot rigidly (its world orientation kept) by a correction found per plant, then turns hip, knee and ankle
so that the ankle lands where the corrected foot is:

- *horizontally*, the foot's *pivot* (its point nearest its ground level, so the heel, then the toe as the foot
  rolls) is held still: the correction undoes the pivot's own frame-to-frame motion over the plant, and it is
  centred, so the foot stays where the motion puts it on average over the plant;
- *vertically*, at every frame, the pivot is put at a given height above its ground level (``lift``; blends pass
  their inputs' interpolated lift, so a foot that floats or sinks comes back to where its inputs had it, and heel
  strike, toe-off and the swing keep their inputs' heights), with ``ground_plants`` on its ground level over a
  plant (the two fade into each other over the ramps); without ``lift`` heights are left alone;
- *pitch*: with ``pitch``, over the plants (and their ramps) the foot is first turned (about a horizontal axis,
  its heading kept) so that it slopes from ankle to toe as given (blends pass their inputs' interpolated pitch: a
  blend of joint rotations can tilt a planted foot by tens of degrees, as its integrated rotations drift); a
  swinging foot keeps its pitch, which may be near vertical, where a heading is not defined;
- *ramps*: outside a plant the correction fades out (smoothstep) over ``ramp`` seconds, or over half the gap to the
  next plant when that is shorter, so the foot moves continuously; ``strength`` (frames,) in [0, 1] scales every
  correction (a transition corrects only where the blend differs from its inputs);
- *floor*: wherever the corrected foot's lowest point would be below the floor, the foot is raised to it, at every
  frame (no foot below the floor);
- *reach*: where a target is farther from the hip than ``REACH`` of the leg's length, the body is lowered (the joint
  carrying it, e.g. the hips, moves down along the up axis), by the least amount that lets both legs reach,
  smoothed over time (never less than needed); a target still out of reach gets a fully extended leg pointing at it.

IK (:func:`two_bone_ik`): the knee bends about its hinge (the normal of the hip-knee-ankle plane; for a nearly
straight leg, the clip's own knee axis fixed in the thigh's frame) by the angle that puts the ankle at the target's
distance from the hip (the law of cosines), then the hip swings the leg onto the target (minimal rotation), carrying
the bend plane with it, so the knee stays on its side; a target at the ankle leaves the leg unchanged. Only local
rotations of hip, knee and ankle and the carrier's position channels change: offsets, hence bone lengths, are
untouched, and frames without a correction keep their channel values bit for bit. Vectorized over frames; the loops
run over the two legs and the joints of the FK.

Public names: enforce_footplants, Footplants, two_bone_ik, IKResult, RAMP_SECONDS, REACH.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from ..geometry import so3
from ..geometry.manifold import Directions
from ..model.configuration import body_root
from ..model.motion import Motion
from .contacts import Leg, find_legs, intervals_of

RAMP_SECONDS = 0.2  # fade-out of a correction after a plant, and fade-in before one
REACH = 0.999  # of thigh + shin: the farthest a target may be from the hip before the body is lowered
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
        x = np.clip(bend / np.radians(HINT_BELOW_DEGREES), 0.0, 1.0)
        mix = (x * x * (3 - 2 * x))[:, None]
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


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _ramped(values: np.ndarray, inside: np.ndarray, ramp: int, free_ends: bool) -> np.ndarray:
    """``values`` (frames, k) kept where ``inside`` and faded out around it: a frame outside takes the value at the
    nearest plant edge times ``smoothstep(1 - distance / r)``, r = ``ramp`` frames or half the gap to the other
    plant when shorter (so two fades meet at 0). With ``free_ends`` the fade also reaches 0 at the clip's ends."""
    frames = len(inside)
    index = np.arange(frames)
    if not np.any(inside):
        return np.zeros_like(values)
    last_inside = np.maximum.accumulate(np.where(inside, index, -1))
    next_inside = np.minimum.accumulate(np.where(inside, index, frames)[::-1])[::-1]
    has_last, has_next = last_inside >= 0, next_inside < frames
    after = np.where(has_last, index - last_inside, np.inf)  # frames since the last plant
    before = np.where(has_next, next_inside - index, np.inf)  # frames to the next plant
    gap = after + before
    reach = np.minimum(float(ramp), np.where(np.isfinite(gap), gap / 2.0, float(ramp)))
    use_last = after <= before
    distance = np.where(use_last, after, before)
    weight = np.where(inside, 1.0, _smoothstep(1.0 - distance / np.maximum(reach, 1e-9)))
    source = np.where(use_last, last_inside, next_inside).clip(0, frames - 1)
    result = values[source] * weight[:, None]
    if free_ends:  # fade to 0 at the clip's first and last frames as if plants ended there
        edge = np.minimum(index, frames - 1 - index)
        result *= _smoothstep(edge / max(float(ramp), 1.0))[:, None]
    return result


@dataclass(frozen=True, eq=False)
class Footplants:
    """The result of :func:`enforce_footplants`.

    Attributes
    ----------
    motion : Motion
    corrected_frames : dict of str to int
        Per leg (by side), frames whose foot was moved.
    max_correction : float
        Largest foot translation, body heights.
    max_root_drop : float
        Largest lowering of the body, body heights.
    lowered_frames : int
        Frames in which the body was lowered.
    unreachable_frames : int
        Foot-frames whose target stayed out of reach after lowering.
    """

    motion: Motion
    corrected_frames: dict[str, int]
    max_correction: float
    max_root_drop: float
    lowered_frames: int
    unreachable_frames: int

    def report(self) -> dict[str, Any]:
        """JSON-ready summary (lengths in body heights)."""
        return {
            "corrected_frames": self.corrected_frames,
            "max_foot_correction_body_heights": self.max_correction,
            "max_root_drop_body_heights": self.max_root_drop,
            "lowered_frames": self.lowered_frames,
            "unreachable_foot_frames": self.unreachable_frames,
        }


def _root_drop(
    hips: list[np.ndarray],
    ankles: list[np.ndarray],
    targets: list[np.ndarray],
    lengths: list[float],
    up: np.ndarray,
    smoothing: int,
) -> np.ndarray:
    """The least lowering (frames,) along ``up`` that brings every target within reach of its hip, smoothed
    (a running maximum then a Gaussian, never below the need). A leg reaches REACH of its length, or as far as it
    already stretches in the motion."""
    need = np.zeros(len(hips[0]))
    for hip, ankle, target, length in zip(hips, ankles, targets, lengths):
        offset = target - hip
        vertical = offset @ up  # negative: the target is below the hip
        horizontal = np.linalg.norm(offset - vertical[:, None] * up, axis=-1)
        reach = np.maximum(REACH * length, np.minimum(np.linalg.norm(ankle - hip, axis=-1), length))
        room = np.sqrt(np.maximum(reach**2 - horizontal**2, 0.0))
        need = np.maximum(need, np.where(horizontal < reach, -vertical - room, -vertical))
    need = np.maximum(need, 0.0)
    if not np.any(need > 0):
        return need
    smooth = gaussian_filter1d(maximum_filter1d(need, 2 * smoothing + 1), smoothing / 2.0, mode="nearest")
    smooth = np.where(smooth > 1e-9 * max(float(need.max()), 1e-300), smooth, 0.0)  # no Gaussian tails
    return np.maximum(smooth, need)


def enforce_footplants(
    motion: Motion,
    plants: Sequence[np.ndarray],
    *,
    floor: float | np.ndarray,
    clearances: Sequence[np.ndarray],
    lift: Sequence[np.ndarray] | None = None,
    pitch: Sequence[np.ndarray] | None = None,
    target_weight: np.ndarray | None = None,
    ground_plants: bool = False,
    strength: np.ndarray | None = None,
    legs: tuple[Leg, ...] | None = None,
    ramp: float = RAMP_SECONDS,
    free_ends: bool = False,
) -> Footplants:
    """Hold each leg's foot still over its plants (see the module docstring).

    Parameters
    ----------
    motion : Motion
    plants : sequence of ndarray of bool, shape (frames,)
        Per leg (in the order of ``legs``), the frames the foot is planted.
    floor : float or ndarray, shape (frames,)
        Floor height, file units along the up axis.
    clearances : sequence of ndarray, shape (foot points,)
        Per leg, each foot point's ground level above the floor, body heights
        (:attr:`~mocapshape.feet.contacts.FootContacts.clearance`).
    lift : sequence of ndarray, shape (frames,), optional
        Per leg, the wanted height of the pivot above its ground level at every frame, body heights (default: as
        it is).
    pitch : sequence of ndarray, shape (frames,), optional
        Per leg, the wanted elevation of the foot (ankle to toe) above the horizontal over the plants, radians
        (default: as it is).
    target_weight : ndarray, shape (frames,), optional
        How much of the ``lift`` and ``pitch`` targets to apply per frame, in [0, 1] (default 1; a loop passes 0
        near its seam, where the input's targets no longer describe the loop).
    ground_plants : bool
        Put a planted pivot on its ground level whatever ``lift`` says there (fading over the ramps): a blend's
        interpolated lift can leave a plant in the air where one input is still on the ground and the other
        already lifting.
    strength : ndarray, shape (frames,), optional
        Scale of the corrections in [0, 1] per frame (default 1).
    legs : tuple of Leg, optional
        Default :func:`~mocapshape.feet.contacts.find_legs`.
    ramp : float
        Seconds over which a correction fades in and out around a plant.
    free_ends : bool
        Fade the horizontal hold to 0 at the clip's first and last frames (a loop, whose plants may run across the
        seam: with periodic ``lift`` and ``pitch`` targets every other correction is periodic too).
    """
    legs = legs or find_legs(motion)
    skeleton = motion.skeleton
    frames = motion.frame_count
    scale, up_axis, dt = motion.body_height(), motion.up_axis(), motion.frame_time
    up = np.eye(3)[up_axis]
    floor_line = np.broadcast_to(np.asarray(floor, dtype=float), (frames,))
    strength = np.ones(frames) if strength is None else np.clip(np.asarray(strength, dtype=float), 0.0, 1.0)
    weight = np.ones(frames) if target_weight is None else np.clip(np.asarray(target_weight, dtype=float), 0.0, 1.0)
    ramp_frames = max(round(ramp / dt), 1)
    points = motion.world_positions()
    joints, world = motion.world_transforms()
    corrections, corrected = [], {}
    for k, leg in enumerate(legs):
        feet = points[:, list(leg.foot_points)]  # (frames, foot points, 3)
        inside = np.asarray(plants[k], bool) & (strength > 0)
        planted_weight = _ramped(np.ones((frames, 1)), inside, ramp_frames, False)[:, 0]  # 1 in a plant, fading
        near = planted_weight * strength
        turn = np.broadcast_to(np.eye(3), (frames, 3, 3))
        if pitch is not None:
            foot = points[:, leg.toe] - points[:, leg.ankle]
            heading = _unit(foot - (foot @ up)[:, None] * up)
            wanted = np.asarray(pitch[k], dtype=float)[:, None]
            aim = np.cos(wanted) * heading + np.sin(wanted) * up
            rotvec = Directions(1).log(_unit(foot)[:, None], aim[:, None])[:, 0] * (near * weight)[:, None]
            turn = so3.exp(np.where((np.linalg.norm(heading, axis=-1) > 0)[:, None], rotvec, 0.0))
            ankle = points[:, leg.ankle][:, None]
            feet = ankle + np.einsum("fij,fpj->fpi", turn, feet - ankle)
        above = (feet[..., up_axis] - floor_line[:, None]) / scale - np.asarray(clearances[k])
        pivot = np.argmin(above, axis=1)
        index = np.arange(frames)
        step = np.zeros((frames, 3))
        step[1:] = feet[index[1:], pivot[1:]] - feet[index[1:] - 1, pivot[1:]]  # the pivot's own displacement
        step[:, up_axis] = 0.0
        runs = intervals_of(inside)
        correction = np.zeros((frames, 3))
        if len(runs):
            run_of = np.searchsorted(runs[:, 0], index, side="right") - 1
            held = -np.cumsum(np.where(inside[:, None], step, 0.0), axis=0)
            start_value = held[runs[:, 0]]  # the correction is 0 at each plant's first frame ...
            correction = np.where(inside[:, None], held - start_value[run_of.clip(0)], 0.0)
            sums = np.zeros((len(runs), 3))
            np.add.at(sums, run_of[inside], correction[inside])
            means = sums / (runs[:, 1] - runs[:, 0])[:, None]
            correction = np.where(inside[:, None], correction - means[run_of.clip(0)], 0.0)  # ... then centred
        correction = _ramped(correction, inside, ramp_frames, free_ends)
        if lift is not None:
            wanted = np.asarray(lift[k], dtype=float)
            if ground_plants:  # a planted pivot on the ground, whatever the targets say there
                wanted = (1 - planted_weight) * wanted
            correction[:, up_axis] = (wanted - above[index, pivot]) * scale * weight
        correction *= strength[:, None]
        lowest = (feet[..., up_axis] + correction[:, None, up_axis]).min(axis=1)
        correction[:, up_axis] += np.maximum(floor_line - lowest, 0.0) * strength  # no foot below the floor
        turned = np.abs(turn - np.eye(3)).max(axis=(1, 2)) > 1e-12
        moved = (np.linalg.norm(correction, axis=-1) > 1e-12 * scale) | turned
        corrected[leg.side] = int(moved.sum())
        corrections.append((leg, correction, moved, turn))
    if not any(moved.any() for _, _, moved, _ in corrections):
        return Footplants(motion, corrected, 0.0, 0.0, 0, 0)
    # lower the body where a target is out of reach
    carrier = body_root(motion)[-1]
    lengths = [
        float(
            np.linalg.norm(joints[0, leg.knee] - joints[0, leg.hip])
            + np.linalg.norm(joints[0, leg.ankle] - joints[0, leg.knee])
        )
        for leg in legs
    ]
    targets = [joints[:, leg.ankle] + correction for leg, correction, _, _ in corrections]
    can_lower = carrier in set(skeleton.position_joints.tolist())
    drop = (
        _root_drop(
            [joints[:, leg.hip] for leg in legs],
            [joints[:, leg.ankle] for leg in legs],
            targets,
            lengths,
            up,
            ramp_frames,
        )
        if can_lower
        else None
    )
    positions, rotations = motion.positions(), motion.rotations()
    changed = np.zeros(frames, bool)
    if drop is not None:
        drop = drop * strength  # corrections fade out where the strength does, and so does the lowering
        if free_ends:
            edge = np.minimum(np.arange(frames), frames - 1 - np.arange(frames))
            drop = drop * _smoothstep(edge / ramp_frames)
    if drop is not None and np.any(drop > 0):
        slot = list(skeleton.position_joints).index(carrier)
        parent = skeleton.parents[carrier]
        parent_world = world[:, parent] if parent >= 0 else np.broadcast_to(np.eye(3), (frames, 3, 3))
        positions[:, slot] -= drop[:, None] * np.einsum("fji,j->fi", parent_world, up)
        joints = joints - drop[:, None, None] * up
        changed |= drop > 0
    rotation_slot = {int(j): s for s, j in enumerate(skeleton.rotation_joints)}
    unreachable = 0
    for (leg, _, moved, turn), target in zip(corrections, targets):
        frames_here = moved | (changed if drop is not None else False)
        if not np.any(frames_here) or not leg.can_bend(skeleton):
            continue
        hip, knee, ankle = joints[:, leg.hip], joints[:, leg.knee], joints[:, leg.ankle]
        thigh_world, knee_world = world[:, leg.hip], world[:, leg.knee]
        axis = _knee_axis_in_thigh(thigh_world, hip, knee, ankle)
        result = two_bone_ik(hip, knee, ankle, target, hinge_hint=np.einsum("fij,j->fi", thigh_world, axis))
        unreachable += int(np.sum(~result.reachable & frames_here))
        parent_world = world[:, skeleton.parents[leg.hip]]
        hip_slot, knee_slot, ankle_slot = (rotation_slot[j] for j in (leg.hip, leg.knee, leg.ankle))
        transposed = np.swapaxes
        # W = P L and W' = D W give L' = P^T D P L; the knee's parent turned by delta_hip, so its own delta is the
        # bend; the ankle's world rotation becomes turn W_ankle: L' = W_knee^T (delta_hip delta_bend)^T turn W_knee L
        new_hip = transposed(parent_world, -1, -2) @ result.delta_hip @ parent_world @ rotations[:, hip_slot]
        new_knee = transposed(thigh_world, -1, -2) @ result.delta_bend @ thigh_world @ rotations[:, knee_slot]
        delta_knee = result.delta_hip @ result.delta_bend
        new_ankle = transposed(knee_world, -1, -2) @ transposed(delta_knee, -1, -2) @ turn @ knee_world
        new_ankle = new_ankle @ rotations[:, ankle_slot]
        mask = frames_here[:, None, None]
        rotations[:, hip_slot] = np.where(mask, new_hip, rotations[:, hip_slot])
        rotations[:, knee_slot] = np.where(mask, new_knee, rotations[:, knee_slot])
        rotations[:, ankle_slot] = np.where(mask, new_ankle, rotations[:, ankle_slot])
        changed |= frames_here
    edited = motion.with_pose(positions, rotations, reference_frames=np.arange(frames))
    touched = [carrier] + [j for leg in legs for j in (leg.hip, leg.knee, leg.ankle)]
    columns = np.concatenate(
        [np.arange(skeleton.channel_starts[j], skeleton.channel_starts[j] + len(skeleton.channels[j])) for j in touched]
    )
    values = np.array(motion.channel_values, copy=True)
    rows = np.flatnonzero(changed)
    values[np.ix_(rows, columns)] = edited.channel_values[np.ix_(rows, columns)]
    result_motion = type(motion)(skeleton, values, motion.frame_time, motion.source)
    largest = max(float(np.linalg.norm(c, axis=-1).max()) for _, c, _, _ in corrections) / scale
    lowered = drop if drop is not None else np.zeros(frames)
    return Footplants(
        result_motion, corrected, largest, float(lowered.max()) / scale, int(np.sum(lowered > 0)), unreachable
    )
