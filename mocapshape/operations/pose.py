"""How far a synthesis moved a motion from the inputs it was made from, as an animator checks it.

- :func:`pose_change`: each rotation joint's angle (degrees) between an output frame's local rotation and the input
  frame it comes from (one input frame per output frame), its mean and max over the frames;
- :func:`flexion_ranges`: the least and largest flexion (degrees, 0 for a straight limb) of each knee (the legs of
  :func:`~mocapshape.feet.contacts.find_legs`) and each elbow (:func:`find_arms`) over a motion;
- :func:`pose_report`: both, for an output against its inputs, JSON-ready.

Arms come from the tree, like legs: the two left/right subtrees (:func:`~mocapshape.model.symmetry.mirror_partners`)
outside the legs with the longest chains; on each, the last two consecutive bones at least half as long as its longest
are the upper arm and the forearm (shoulder, elbow, wrist): a collar bone comes before them, the hand's after.

Public names: PoseChange, pose_change, nearest_frames, Limb, find_arms, flexion_ranges, pose_report.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import MotionDataError
from ..feet.contacts import find_legs
from ..geometry import so3
from ..model.motion import Motion
from ..model.symmetry import joint_sides, mirror_partners


@dataclass(frozen=True)
class PoseChange:
    """How far each joint's local rotation moved (:func:`pose_change`), degrees.

    Attributes
    ----------
    per_joint : dict of str to dict
        ``{"mean": ..., "max": ...}`` over the frames, per rotation joint.
    mean, max : float
        Over every frame and rotation joint.
    """

    per_joint: dict[str, dict[str, float]]
    mean: float
    max: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: mean and max, and per joint, largest mean first."""
        largest = sorted(self.per_joint.items(), key=lambda item: -item[1]["mean"])
        return {"mean_degrees": self.mean, "max_degrees": self.max, "per_joint_degrees": dict(largest)}

    report = to_dict  # the former name

    def __repr__(self) -> str:
        return f"PoseChange(mean={self.mean:.3g} deg, max={self.max:.3g} deg, joints={len(self.per_joint)})"


def angles_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles between rotations (..., 3, 3), degrees."""
    return np.degrees(np.linalg.norm(so3.log(np.swapaxes(a, -1, -2) @ b), axis=-1))


def pose_change(output: Motion, source_frames_of_input: Motion) -> PoseChange:
    """The angle (degrees) each rotation joint of ``output`` turned from the input frames it was made from.

    ``source_frames_of_input`` holds the input's frames that ``output``'s frames come from, one per output frame,
    in the same joint layout (for a loop: ``motion[window.start : window.start + loop.frame_count]``; for a blend,
    each input at the frames the warp shows, rounded).
    """
    if output.frame_count != source_frames_of_input.frame_count:
        raise MotionDataError(
            f"pose change needs one input frame per output frame: {output.frame_count} output frames, "
            f"{source_frames_of_input.frame_count} input frames"
        )
    angles = angles_degrees(source_frames_of_input.rotations(), output.rotations())  # (frames, joints)
    names = [output.skeleton.joint_names[j] for j in output.skeleton.rotation_joints]
    per_joint = {
        name: {"mean": float(angles[:, k].mean()), "max": float(angles[:, k].max())} for k, name in enumerate(names)
    }
    if angles.size == 0:
        return PoseChange(per_joint, 0.0, 0.0)
    return PoseChange(per_joint, float(angles.mean()), float(angles.max()))


def nearest_frames(motion: Motion, frames: np.ndarray) -> Motion:
    """``motion`` at the whole frames nearest the fractional ``frames`` (n,): the input frames an output's frames
    come from."""
    index = np.clip(np.rint(np.asarray(frames, dtype=float)).astype(np.int64), 0, motion.frame_count - 1)
    return Motion(motion.skeleton, motion.channel_values[index], motion.frame_time, motion.source)


@dataclass(frozen=True)
class Limb:
    """Three joints of a limb (hip, knee, ankle or shoulder, elbow, wrist) and its side."""

    side: str
    root: int
    middle: int
    end: int


def _chain_to(parents: np.ndarray, top: int, joint: int) -> list[int]:
    chain = [joint]
    while chain[-1] != top:
        chain.append(int(parents[chain[-1]]))
    return chain[::-1]


def find_arms(motion: Motion) -> tuple[Limb, ...]:
    """The two arms of ``motion``'s skeleton (see the module docstring), or () where the tree shows none."""
    skeleton = motion.skeleton
    try:
        partner = mirror_partners(skeleton)
        legs = find_legs(motion)
    except MotionDataError:
        return ()
    parents = skeleton.parents
    lengths = np.linalg.norm(skeleton.offsets, axis=1)
    hips = {leg.hip for leg in legs}
    tops = [
        j
        for j in range(skeleton.joint_count)
        if partner[j] != j and parents[j] >= 0 and partner[parents[j]] == parents[j]
    ]
    sides = joint_sides(skeleton, partner)
    chains = []
    for top in tops:
        below = [j for j in range(skeleton.joint_count) if top in _chain_to(parents, -1, j)]
        if hips & set(below):  # a leg's side of the tree
            continue
        deepest = max(below, key=lambda j: lengths[_chain_to(parents, top, j)[1:]].sum())
        chain = _chain_to(parents, top, deepest)
        if len(chain) >= 3:
            chains.append((float(lengths[chain[1:]].sum()), top, chain))
    if len(chains) < 2:
        return ()
    chains.sort(key=lambda item: -item[0])
    first = chains[0]
    second = next((c for c in chains[1:] if c[1] == partner[first[1]]), None)
    if second is None:
        return ()
    arms: list[Limb] = []
    for _, top, chain in (first, second):
        bones = lengths[chain[1:]]  # bone k joins chain[k] to chain[k + 1]
        long = bones >= 0.5 * bones.max()  # upper arm and forearm; the hand's and fingers' bones are short
        pairs = np.flatnonzero(long[:-1] & long[1:])
        k = int(pairs[-1]) if len(pairs) else 0
        arms.append(
            Limb(sides[top] or f"arm {len(arms) + 1}", chain[k], chain[k + 1], chain[min(k + 2, len(chain) - 1)])
        )
    return tuple(arms)


def _flexion(motion: Motion, limbs: Sequence[Limb]) -> np.ndarray:
    """Flexion (frames, limbs), degrees: the angle between a limb's two bones, 0 when straight."""
    joints = motion.world_positions()  # points: joints, then End Sites (a limb may end at one)
    angles = []
    for limb in limbs:
        upper = joints[:, limb.middle] - joints[:, limb.root]
        lower = joints[:, limb.end] - joints[:, limb.middle]
        angles.append(np.arctan2(np.linalg.norm(np.cross(upper, lower), axis=-1), np.einsum("fi,fi->f", upper, lower)))
    return np.degrees(np.stack(angles, axis=1)) if angles else np.zeros((motion.frame_count, 0))


def _limbs(motion: Motion) -> dict[str, tuple[Limb, ...]]:
    try:
        legs = tuple(Limb(leg.side, leg.hip, leg.knee, leg.ankle) for leg in find_legs(motion))
    except MotionDataError:
        legs = ()
    return {"knees": legs, "elbows": find_arms(motion)}


def flexion_ranges(
    motion: Motion, limbs: dict[str, tuple[Limb, ...]] | None = None
) -> dict[str, dict[str, list[float]]]:
    """Per knee and elbow (by side), ``[least, largest]`` flexion over the motion, degrees."""
    limbs = _limbs(motion) if limbs is None else limbs
    ranges: dict[str, dict[str, list[float]]] = {}
    for kind, found in limbs.items():
        flexion = _flexion(motion, found)
        ranges[kind] = {
            limb.side: [float(flexion[:, k].min()), float(flexion[:, k].max())] for k, limb in enumerate(found)
        }
    return ranges


def pose_report(output: Motion, sources: dict[str, Motion]) -> dict[str, Any]:
    """The pose change of ``output`` against each input's frames it comes from (``sources``: name to the input's
    frames, one per output frame, in the output's layout), and the knee and elbow flexion ranges of the output and
    of the inputs (degrees)."""
    limbs = _limbs(output)
    return {
        "pose_change": {name: pose_change(output, frames).to_dict() for name, frames in sources.items()},
        "flexion_degrees": {
            "output": flexion_ranges(output, limbs),
            **{name: flexion_ranges(frames, limbs) for name, frames in sources.items()},
        },
    }
