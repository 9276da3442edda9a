"""One pass of footplant enforcement (:mod:`.footplant`): per leg the foot's correction over its plants (hold,
height, pitch, ramps, floor), the body lowered where a target is out of reach, and the legs turned by two-bone IK
(:mod:`.ik`); and its result, :class:`Footplants`.

Lengths are in file units (reported in body heights), angles in radians, ramps in frames; corrections fade by
smoothstep.

Public names: Footplants, REACH, NEGLIGIBLE.
"""

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from ..easing import smoothstep
from ..geometry import so3
from ..geometry.manifold import Directions
from ..model.configuration import body_root
from ..model.motion import Motion
from .contacts import Leg, find_legs, intervals_of
from .ik import _knee_axis_in_thigh, _unit, two_bone_ik
from .targets import FootTarget

REACH = 0.999  # of thigh + shin: the farthest a target may be from the hip before the body is lowered
NEGLIGIBLE = 1e-9  # a correction smaller than this (body heights, or radians of foot turn) is not applied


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
    weight = np.where(inside, 1.0, smoothstep(1.0 - distance / np.maximum(reach, 1e-9)))
    source = np.where(use_last, last_inside, next_inside).clip(0, frames - 1)
    result = values[source] * weight[:, None]
    if free_ends:  # fade to 0 at the clip's first and last frames as if plants ended there
        edge = np.minimum(index, frames - 1 - index)
        result *= smoothstep(edge / max(float(ramp), 1.0))[:, None]
    return result


@dataclass(frozen=True, eq=False)
class Footplants:
    """The result of :func:`~mocapshape.feet.footplant.enforce_footplants`.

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
    released : tuple of dict
        The plants left uncorrected because correcting them would harm (leg side, first frame, end frame
        exclusive, in the motion's frames, and the reason).
    """

    motion: Motion
    corrected_frames: dict[str, int]
    max_correction: float
    max_root_drop: float
    lowered_frames: int
    unreachable_frames: int
    released: tuple[dict[str, Any], ...] = ()
    moved: tuple[np.ndarray, ...] = field(default=(), repr=False)  # per leg, the frames (bool) its foot was moved

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (lengths in body heights)."""
        return {
            "corrected_frames": self.corrected_frames,
            "max_foot_correction_body_heights": self.max_correction,
            "max_root_drop_body_heights": self.max_root_drop,
            "lowered_frames": self.lowered_frames,
            "unreachable_foot_frames": self.unreachable_frames,
            "released_plants": list(self.released),
        }

    report = to_dict  # the former name

    def __repr__(self) -> str:
        return (
            f"Footplants(corrected_frames={self.corrected_frames}, max_correction={self.max_correction:.3g}, "
            f"max_root_drop={self.max_root_drop:.3g}, released={len(self.released)})"
        )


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


def _enforce_once(
    motion: Motion,
    plants: Sequence[np.ndarray],
    *,
    floor: float | np.ndarray,
    clearances: Sequence[np.ndarray],
    lift: Sequence[np.ndarray] | None,
    pitch: Sequence[np.ndarray] | None,
    target_weight: np.ndarray | None,
    plant_lift: Sequence[np.ndarray] | None,
    strength: np.ndarray | None,
    legs: tuple[Leg, ...],
    ramp: float,
    free_ends: bool,
    targets: Sequence[FootTarget] | None,
    lowest_carrier: float | None,
    keep: Sequence[np.ndarray] | None = None,
    keep_hold: Sequence[np.ndarray] | None = None,
    keep_targets: Sequence[np.ndarray] | None = None,
) -> Footplants:
    """One pass of :func:`~mocapshape.feet.footplant.enforce_footplants`, each leg's corrections scaled by
    ``keep`` (frames,) in [0, 1] (default 1; 0 over released plants, ramped), its horizontal hold also by
    ``keep_hold`` and its height and pitch targets also by ``keep_targets``."""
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
        leg_strength = strength if keep is None else strength * keep[k]
        inside = np.asarray(plants[k], bool) & (leg_strength > 0)
        planted_weight = _ramped(np.ones((frames, 1)), inside, ramp_frames, False)[:, 0]  # 1 in a plant, fading
        near = planted_weight * leg_strength
        turn = np.broadcast_to(np.eye(3), (frames, 3, 3))
        if pitch is not None:
            foot = points[:, leg.toe] - points[:, leg.ankle]
            heading = _unit(foot - (foot @ up)[:, None] * up)
            wanted = np.asarray(pitch[k], dtype=float)[:, None]
            aim = np.cos(wanted) * heading + np.sin(wanted) * up
            aimed = near * weight * (1.0 if keep_targets is None else keep_targets[k])
            rotvec = Directions(1).log(_unit(foot)[:, None], aim[:, None])[:, 0] * aimed[:, None]
            turn = so3.exp(np.where((np.linalg.norm(heading, axis=-1) > 0)[:, None], rotvec, 0.0))
            ankle = points[:, leg.ankle][:, None]
            feet = ankle + np.einsum("fij,fpj->fpi", turn, feet - ankle)
        above = (feet[..., up_axis] - floor_line[:, None]) / scale - np.asarray(clearances[k])
        pivot = np.argmin(above, axis=1)
        index = np.arange(frames)
        step = np.zeros((frames, 3))
        step[1:] = feet[index[1:], pivot[1:]] - feet[index[1:] - 1, pivot[1:]]  # the pivot's own displacement
        if targets is not None:  # ... less the inputs' own step of that point
            step[1:] -= targets[k].steps[index[1:], pivot[1:]]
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
        if keep_hold is not None:
            correction *= keep_hold[k][:, None]
        if lift is not None:
            wanted = np.asarray(lift[k], dtype=float)
            if plant_lift is not None:  # a planted pivot as low as its lower input's
                wanted = (1 - planted_weight) * wanted + planted_weight * np.asarray(plant_lift[k], dtype=float)
            lifted = weight if keep_targets is None else weight * keep_targets[k]
            correction[:, up_axis] = (wanted - above[index, pivot]) * scale * lifted
        correction *= leg_strength[:, None]
        lowest = (feet[..., up_axis] + correction[:, None, up_axis]).min(axis=1)
        ground = floor_line
        if targets is not None:  # no foot below the floor, unless its inputs' is as deep
            ground = np.minimum(floor_line, targets[k].lowest)
        raise_to_ground = np.maximum(ground - lowest, 0.0) * leg_strength
        if free_ends:  # a loop's ends stay as closed (every correction fades to 0 there)
            edge = np.minimum(index, frames - 1 - index)
            raise_to_ground *= smoothstep(edge / max(float(ramp_frames), 1.0))
        correction[:, up_axis] += raise_to_ground
        turned = np.abs(turn - np.eye(3)).max(axis=(1, 2)) > NEGLIGIBLE
        moved = (np.linalg.norm(correction, axis=-1) > NEGLIGIBLE * scale) | turned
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
            drop = drop * smoothstep(edge / ramp_frames)
    if drop is not None and lowest_carrier is not None:  # never below the lowest the inputs put the body
        drop = np.minimum(drop, np.maximum(joints[:, carrier] @ up - lowest_carrier, 0.0))
    if drop is not None:
        drop = np.where(drop > NEGLIGIBLE * scale, drop, 0.0)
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
        result_motion,
        corrected,
        largest,
        float(lowered.max()) / scale,
        int(np.sum(lowered > 0)),
        unreachable,
        moved=tuple(moved for _, _, moved, _ in corrections),
    )
