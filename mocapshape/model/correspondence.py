"""Which joint of one motion is which joint of another: correspondence by name and tree, not by file order.

Two motions correspond when their joints match by name (after an optional joint map applied to the second) and by
parent. The second motion is then *read through* the correspondence:

- :func:`reordered` puts its joints in the first one's order (its own offsets, channels and Euler orders kept, so
  it is the same animation, bit for bit, only listed differently); distances and warps use it, so each motion is
  measured on its own skeleton (bone directions from its own rest pose, translations in its own body heights);
- :func:`in_layout` writes it with the first one's skeleton (joint order, channels, Euler orders, offsets): its
  joint rotations by name, and its translations scaled by the ratio of leg lengths (first / second), so that strides
  fit the first skeleton. Blends and aligned outputs use it. It assumes both skeletons share a rest-pose convention
  (a T-pose against an arms-down rest pose makes local rotations mean different things).
- :func:`restricted` keeps only some joints (``--common-joints``): a kept joint whose parent is dropped hangs from
  its nearest kept ancestor, with the dropped joints' motion composed into its own (position channels are added
  where the composed translation varies), so world positions of the kept joints are unchanged.

Public names: match_joints, reordered, in_layout, restricted, common_joint_names, read_through, Matching,
leg_length, same_layout.
"""

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import MotionDataError, SkeletonMismatchError, listed, located
from .motion import Motion
from .skeleton import POSITION_CHANNELS, EndSite, Skeleton


@dataclass(frozen=True)
class Matching:
    """How a second motion was read against a first (for reports).

    Attributes
    ----------
    renamed : dict of str to str
        The second motion's joints renamed by the joint map (theirs to ours).
    reordered : bool
        Whether its joints or channels are listed in another order than the first's.
    dropped_first, dropped_second : tuple of str
        Joints left out of the comparison (``common_joints``), by each motion's own names.
    preset : str or None
        The joint-map preset used, if any.
    """

    renamed: dict[str, str] = field(default_factory=dict)
    reordered: bool = False
    dropped_first: tuple[str, ...] = ()
    dropped_second: tuple[str, ...] = ()
    preset: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (``joint_map``: the preset, ``"file"`` for a given map, or null)."""
        return {
            "joint_map": self.preset or ("file" if self.renamed else None),
            "renamed": self.renamed,
            "reordered": self.reordered,
            "dropped_first": list(self.dropped_first),
            "dropped_second": list(self.dropped_second),
        }

    report = to_dict  # the former name


def _parent_names(skeleton: Skeleton, names: tuple[str, ...]) -> dict[str, str | None]:
    return {name: (names[p] if p >= 0 else None) for name, p in zip(names, skeleton.parents)}


def match_joints(first: Skeleton, second: Skeleton, second_names: tuple[str, ...] | None = None) -> np.ndarray:
    """For each joint of ``first``, the index of the joint of ``second`` with its name and parent's name
    (``second_names``: the second's names after a joint map; default its own).

    Raises :class:`SkeletonMismatchError` listing, in one message, the joints only in the first, only in the
    second, and those whose parents differ.
    """
    names = second.joint_names if second_names is None else second_names
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise SkeletonMismatchError(f"joint names appear twice after the joint map: {listed(twice)}")
    index = {name: k for k, name in enumerate(names)}
    ours, theirs = _parent_names(first, first.joint_names), _parent_names(second, names)
    only_first = [n for n in first.joint_names if n not in index]
    only_second = [n for n in names if n not in ours]
    parents = [f"{n} ({ours[n]} / {theirs[n]})" for n in first.joint_names if n in index and ours[n] != theirs[n]]
    if only_first or only_second or parents:
        parts = []
        for label, items in (("only in the first", only_first), ("only in the second", only_second)):
            if items:
                parts.append(f"{label}: {_listed(items)}")
        if parents:
            parts.append(f"parents differ (first / second): {_listed(parents)}")
        raise SkeletonMismatchError("; ".join(parts))
    return np.array([index[n] for n in first.joint_names], dtype=np.int64)


def _listed(items: list[str], limit: int = 8) -> str:
    return listed(items, limit)


def reordered(motion: Motion, first: Skeleton, order: np.ndarray) -> Motion:
    """``motion`` with its joints listed in ``first``'s order and named as there (``order[j]``: the motion's joint
    for first's joint j). Offsets, channels, Euler orders and channel values are the motion's own, moved, not
    changed; End Sites follow their joints."""
    skeleton = motion.skeleton
    if np.array_equal(order, np.arange(skeleton.joint_count)) and skeleton.joint_names == first.joint_names:
        return motion
    new_index = np.empty(len(order), dtype=np.int64)
    new_index[order] = np.arange(len(order))
    ends = sorted((EndSite(int(new_index[e.parent]), e.offset) for e in skeleton.end_sites), key=lambda e: e.parent)
    layout = Skeleton(
        first.joint_names,
        first.parents,
        skeleton.offsets[order],
        tuple(skeleton.channels[k] for k in order),
        tuple(ends),
    )
    starts, widths = skeleton.channel_starts, [len(c) for c in skeleton.channels]
    columns = np.concatenate([np.arange(starts[k], starts[k] + widths[k]) for k in order]).astype(np.int64)
    return Motion(layout, motion.channel_values[:, columns], motion.frame_time, motion.source, motion.first_frame)


def leg_length(motion: Motion) -> float:
    """The scale of a stride (file units): the mean rest length of the chains from the lowest leaves (the toes:
    leaves whose mean height over the frames is within 5% of the body height of the lowest) up to the first joint
    above each with more than one child (the pelvis)."""
    skeleton = motion.skeleton
    leaves = skeleton.leaves()
    if len(leaves) == 0:
        return skeleton.characteristic_length()
    heights = motion.world_positions()[:, leaves, motion.up_axis()].mean(axis=0)
    lowest = leaves[heights <= heights.min() + 0.05 * motion.body_height()]
    lengths = []
    for point in lowest:
        top = int(point)
        while skeleton.point_parents[top] >= 0:
            top = int(skeleton.point_parents[top])
            if top < skeleton.joint_count and len(skeleton.children(top)) > 1:
                break
        lengths.append(skeleton.path_length(int(point), top))
    length = float(np.mean(lengths))
    return length if length > 0 else skeleton.characteristic_length()


def same_layout(first: Skeleton, second: Skeleton) -> bool:
    """Whether two skeletons have the same joints, tree, channels and offsets (so one's motion is the other's)."""
    return first is second or (
        first.joint_names == second.joint_names
        and np.array_equal(first.parents, second.parents)
        and first.channels == second.channels
        and np.array_equal(first.offsets, second.offsets)
    )


def in_layout(motion: Motion, template: Motion) -> Motion:
    """``motion`` (already :func:`reordered` into ``template``'s order) written with ``template``'s skeleton.

    Each rotation joint takes the motion's local rotation (identity where the motion has no rotation channels
    there); each position joint the motion's translation (its position channels, else its OFFSET) times the ratio
    of leg lengths ``leg_length(template) / leg_length(motion)``. Frame time and source stay the motion's.
    """
    if same_layout(motion.skeleton, template.skeleton):
        return motion
    skeleton = template.skeleton
    own = motion.skeleton
    rotations = np.broadcast_to(np.eye(3), (motion.frame_count, len(skeleton.rotation_joints), 3, 3)).copy()
    slots = {int(j): k for k, j in enumerate(own.rotation_joints)}
    theirs = motion.rotations()
    for k, joint in enumerate(skeleton.rotation_joints):
        if int(joint) in slots:
            rotations[:, k] = theirs[:, slots[int(joint)]]
    translations = np.broadcast_to(own.offsets, (motion.frame_count, own.joint_count, 3)).copy()
    translations[:, own.position_joints] = motion.positions()
    scale = leg_length(template) / leg_length(motion)
    positions = translations[:, skeleton.position_joints] * scale
    written = template.with_pose(positions, rotations, frame_time=motion.frame_time)
    return replace(written, source=motion.source, first_frame=motion.first_frame)


def common_joint_names(first: Skeleton, second_names: tuple[str, ...]) -> tuple[str, ...]:
    """The first skeleton's joint names that the second also has, in the first's order."""
    theirs = set(second_names)
    return tuple(n for n in first.joint_names if n in theirs)


def restricted(motion: Motion, names: tuple[str, ...] | list[str]) -> Motion:
    """``motion`` with only the joints ``names`` (in its own order), world positions of those joints unchanged.

    A kept joint hangs from its nearest kept ancestor; its local transform there is the composition of the dropped
    joints' transforms and its own. It gets rotation channels (its own Euler order, ZYX if it had fewer than three
    axes) where it had them or where its composed rotation varies, and position channels (X, Y, Z) where it had them
    or where its composed translation varies. End Sites of kept joints are kept; those of dropped joints are left out.
    """
    skeleton = motion.skeleton
    keep = [j for j, n in enumerate(skeleton.joint_names) if n in set(names)]
    if not keep:
        raise MotionDataError(f"{located(motion.source)}no joint is left to compare")
    if len(keep) == skeleton.joint_count:
        return motion
    new_index = {j: k for k, j in enumerate(keep)}
    parents = []
    for j in keep:
        p = int(skeleton.parents[j])
        while p >= 0 and p not in new_index:
            p = int(skeleton.parents[p])
        parents.append(new_index[p] if p >= 0 else -1)
    world_positions, world_rotations = motion.world_transforms()
    kept_positions, kept_rotations = world_positions[:, keep], world_rotations[:, keep]
    relative_rotations = kept_rotations.copy()
    relative_translations = kept_positions.copy()
    for k, p in enumerate(parents):
        if p >= 0:
            parent_t = np.swapaxes(kept_rotations[:, p], -1, -2)
            relative_rotations[:, k] = parent_t @ kept_rotations[:, k]
            relative_translations[:, k] = np.einsum("fij,fj->fi", parent_t, kept_positions[:, k] - kept_positions[:, p])
    scale = max(motion.body_height(), 1e-300)
    channels, offsets = [], []
    for k, j in enumerate(keep):
        own = skeleton.channels[j]
        order = skeleton.rotation_order(j)
        order = order if len(order) == 3 and len(set(order)) == 3 else "ZYX"
        turns = np.abs(relative_rotations[:, k] - relative_rotations[:1, k]).max() > 1e-12
        moves = np.ptp(relative_translations[:, k], axis=0).max() > 1e-9 * scale
        has_position = any(c in POSITION_CHANNELS for c in own) or moves or parents[k] < 0
        has_rotation = bool(skeleton.rotation_order(j)) or turns
        channels.append(
            tuple(POSITION_CHANNELS if has_position else ())
            + tuple(f"{a}rotation" for a in (order if has_rotation else ""))
        )
        offsets.append(relative_translations[0, k])
    ends = tuple(EndSite(new_index[e.parent], e.offset) for e in skeleton.end_sites if e.parent in new_index)
    layout = Skeleton(
        tuple(skeleton.joint_names[j] for j in keep), np.array(parents), np.array(offsets), tuple(channels), ends
    )
    blank = Motion(layout, np.zeros((motion.frame_count, layout.channel_count)), motion.frame_time, motion.source)
    positions = relative_translations[:, layout.position_joints]
    rotations = relative_rotations[:, layout.rotation_joints]
    return replace(blank.with_pose(positions, rotations), first_frame=motion.first_frame)


def read_through(
    first: Motion,
    second: Motion,
    *,
    joint_map: Mapping[str, str] | None = None,
    common_joints: bool = False,
    preset: str | None = None,
) -> tuple[Motion, Motion, Matching]:
    """Both motions as one layout: ``second`` renamed by ``joint_map`` (theirs to ours) and reordered into
    ``first``'s joint order; with ``common_joints``, both restricted to the joints they share first.

    Returns (first, second, Matching); raises :class:`SkeletonMismatchError` when they do not correspond.
    """
    renamed = {k: v for k, v in (joint_map or {}).items() if k in second.skeleton.joint_names and k != v}
    names = tuple(renamed.get(n, n) for n in second.skeleton.joint_names)
    if common_joints:
        shared = common_joint_names(first.skeleton, names)
        dropped_first = tuple(n for n in first.skeleton.joint_names if n not in shared)
        dropped_second = tuple(o for o, n in zip(second.skeleton.joint_names, names) if n not in set(shared))
        first = restricted(first, shared)
        kept_second = [o for o, n in zip(second.skeleton.joint_names, names) if n in set(shared)]
        second = restricted(second, kept_second)
        names = tuple(renamed.get(n, n) for n in second.skeleton.joint_names)
    else:
        dropped_first = dropped_second = ()
    order = match_joints(first.skeleton, second.skeleton, names)
    moved = reordered(second, first.skeleton, order)
    listed_otherwise = not np.array_equal(order, np.arange(len(order))) or (
        moved.skeleton.channels != first.skeleton.channels
    )
    return first, moved, Matching(renamed, listed_otherwise, dropped_first, dropped_second, preset)
