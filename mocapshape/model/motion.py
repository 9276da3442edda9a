"""A motion: a skeleton, its channel values over frames, and the frame time.

Conventions
- ``channel_values`` (frames, channels) holds the numbers of the MOTION block as read: positions in the file's
  length unit, angles in degrees. Keeping them is what lets unchanged channels be written back bit for bit.
- ``rotations()`` gives each rotation joint's local rotation (joint frame to parent frame) as matrices;
  ``positions()`` gives each position joint's translation, which replaces its OFFSET (missing axes are 0).
- ``with_pose`` builds a new motion from rotations and positions, converting back to each joint's own Euler order
  and choosing the triple nearest the previous frame.

Public names: Motion.
"""

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from ..errors import ArgumentError, MotionDataError
from ..geometry import so3
from .skeleton import POSITION_CHANNELS, ROTATION_CHANNELS, Skeleton


@dataclass(frozen=True, eq=False)
class Motion:
    """Channel values of a skeleton over frames.

    Attributes
    ----------
    skeleton : Skeleton
    channel_values : ndarray, shape (frames, channels)
        File units: lengths as in the file, angles in degrees.
    frame_time : float
        Seconds per frame.
    source : str or None
        Where it was read from, for messages.
    first_frame : int
        The file frame (0-based) of frame 0: slicing a read motion keeps count, so that landmarks given and
        frames reported by the library are file frames. Operations that make new frames (resampling, blending)
        start at 0.
    """

    skeleton: Skeleton
    channel_values: np.ndarray
    frame_time: float
    source: str | None = None
    first_frame: int = 0

    def __post_init__(self):
        values = np.asarray(self.channel_values, dtype=float)
        if values.ndim != 2 or values.shape[1] != self.skeleton.channel_count:
            raise ArgumentError(
                f"expected channel_values of shape (frames, {self.skeleton.channel_count}), got {values.shape}"
            )
        values.setflags(write=False)
        object.__setattr__(self, "channel_values", values)

    @property
    def frame_count(self) -> int:
        return self.channel_values.shape[0]

    def __repr__(self) -> str:
        start = f", from file frame {self.first_frame}" if self.first_frame else ""
        return (
            f"Motion({self.source!r}: {self.frame_count} frames at {1 / self.frame_time:.6g} fps, "
            f"{self.skeleton.joint_count} joints{start})"
        )

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the last."""
        return max(self.frame_count - 1, 0) * self.frame_time

    def frames(self, start: int | None = None, stop: int | None = None) -> "Motion":
        """The motion restricted to frames ``start:stop`` (Python slice semantics); same as ``motion[start:stop]``."""
        values = self.channel_values[start:stop]
        if len(values) == 0:
            where = f"{self.source}: " if self.source else ""
            raise MotionDataError(
                f"{where}frame range {'' if start is None else start}:{'' if stop is None else stop} "
                f"of a {self.frame_count}-frame motion is empty"
            )
        start_frame = range(self.frame_count)[slice(start, stop)].start
        return replace(self, channel_values=values, first_frame=self.first_frame + start_frame)

    def __getitem__(self, index: slice | int) -> "Motion":
        """Frames by slice (``motion[1:]``, steps allowed) or one frame by index, as a new Motion.

        A step ``k`` keeps every k-th frame and multiplies the frame time by k.
        """
        if isinstance(index, (int, np.integer)) and not isinstance(index, bool):
            position = int(index) + (self.frame_count if index < 0 else 0)
            if not 0 <= position < self.frame_count:
                raise IndexError(f"frame {index} of a {self.frame_count}-frame motion")
            values = self.channel_values[position : position + 1]
            return replace(self, channel_values=values, first_frame=self.first_frame + position)
        if not isinstance(index, slice):
            raise TypeError(f"motion frames are indexed by a slice or an int, not {type(index).__name__}")
        step = 1 if index.step is None else index.step
        if step < 1:
            raise ArgumentError(f"a frame step must be at least 1, got {step}")
        sliced = self.frames(index.start, index.stop)
        if step == 1:
            return sliced
        return replace(sliced, channel_values=sliced.channel_values[::step], frame_time=self.frame_time * step)

    def _columns(self, joint: int, names: tuple[str, ...]) -> list[tuple[int, int]]:
        """(column, axis) of the joint's channels among ``names``, in channel order."""
        start = self.skeleton.channel_starts[joint]
        return [(start + k, names.index(n)) for k, n in enumerate(self.skeleton.channels[joint]) if n in names]

    def positions(self) -> np.ndarray:
        """Translations (frames, position joints, 3) of the joints with position channels, file units."""
        joints = self.skeleton.position_joints
        result = np.zeros((self.frame_count, len(joints), 3))
        for slot, joint in enumerate(joints):
            for column, axis in self._columns(joint, POSITION_CHANNELS):
                result[:, slot, axis] = self.channel_values[:, column]
        return result

    def rotations(self) -> np.ndarray:
        """Local rotations (frames, rotation joints, 3, 3) of the joints with rotation channels."""
        joints = self.skeleton.rotation_joints
        result = np.empty((self.frame_count, len(joints), 3, 3))
        for slot, joint in enumerate(joints):
            columns = [column for column, _ in self._columns(joint, ROTATION_CHANNELS)]
            angles = np.radians(self.channel_values[:, columns])
            result[:, slot] = so3.from_euler(self.skeleton.rotation_order(joint), angles)
        return result

    def with_pose(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        *,
        frame_time: float | None = None,
        reference_frames: np.ndarray | None = None,
    ) -> "Motion":
        """A new motion of this skeleton with the given positions (frames, P, 3) and rotations (frames, R, 3, 3).

        Euler angles are in each joint's own order and continuous over frames (no 360-degree jumps). With
        ``reference_frames`` (one frame index of this motion per new frame) each frame's Euler triple is the one
        nearest this motion's at that frame (so unchanged rotations come back as the same angles, up to multiples
        of 360 degrees); without, the first frame's triple is nearest this motion's frame 0 and the rest follow the
        previous frame.
        """
        frames = len(rotations)
        skeleton = self.skeleton
        values = np.zeros((frames, skeleton.channel_count))
        source = self.channel_values[np.asarray(reference_frames, int)] if reference_frames is not None else None
        first_row = self.channel_values[0] if source is None else source[0]
        for slot, joint in enumerate(skeleton.position_joints):
            for column, axis in self._columns(joint, POSITION_CHANNELS):
                values[:, column] = positions[:, slot, axis]
        for slot, joint in enumerate(skeleton.rotation_joints):
            columns = [column for column, _ in self._columns(joint, ROTATION_CHANNELS)]
            order = skeleton.rotation_order(joint)
            reference = np.radians(first_row[columns])
            if len(order) == 3 and len(set(order)) == 3:
                branches = None if source is None else np.radians(source[:, columns])
                angles = so3.to_euler(order, rotations[:, slot], reference=reference, branch_reference=branches)
            elif len(order) == 1:
                angles = _single_axis_angles(order, rotations[:, slot], reference)
            else:
                raise MotionDataError(
                    f"{self.source or 'motion'}: joint {skeleton.joint_names[joint]!r} has rotation channels "
                    f"{order!r}; only joints with one or three distinct rotation axes can be written from computed "
                    "rotations"
                )
            values[:, columns] = np.degrees(angles)
        return Motion(skeleton, values, self.frame_time if frame_time is None else frame_time, self.source)

    def moved(self, rotation: np.ndarray, translation: np.ndarray, *, joint: int | None = None) -> "Motion":
        """The whole motion moved rigidly in the world: ``x -> rotation @ x + translation`` (file units), applied
        to the transform (position and rotation channels) of the root joint, or of ``joint`` (a joint whose
        ancestors carry nothing else, such as the body under a static reference root; the ancestors stay as they
        are). Raises :class:`MotionDataError` when that joint lacks position or rotation channels."""
        skeleton = self.skeleton
        root = int(np.flatnonzero(skeleton.parents < 0)[0]) if joint is None else int(joint)
        if root not in skeleton.position_joints or root not in skeleton.rotation_joints:
            raise MotionDataError(
                f"{self.source or 'motion'}: the root {skeleton.joint_names[root]!r} needs position and rotation "
                "channels to be moved"
            )
        positions, rotations = self.positions(), self.rotations()
        p_slot = list(skeleton.position_joints).index(root)
        r_slot = list(skeleton.rotation_joints).index(root)
        rotation, translation = np.asarray(rotation, dtype=float), np.asarray(translation, dtype=float)
        parent = skeleton.parents[root]
        if parent < 0:
            positions[:, p_slot] = positions[:, p_slot] @ rotation.T + translation
            rotations[:, r_slot] = rotation @ rotations[:, r_slot]
        else:  # in the parent's frame (P, o): p' = P^T (Q (P p + o) + t - o), R' = P^T Q P R
            origins, frames_world = self.world_transforms()
            origin, world = origins[:, parent], frames_world[:, parent]
            placed = np.einsum("fij,fj->fi", world, positions[:, p_slot]) + origin
            moved = placed @ rotation.T + translation - origin
            positions[:, p_slot] = np.einsum("fji,fj->fi", world, moved)
            rotations[:, r_slot] = np.swapaxes(world, -1, -2) @ rotation @ world @ rotations[:, r_slot]
        moved = self.with_pose(positions, rotations, reference_frames=np.arange(self.frame_count))
        return replace(moved, first_frame=self.first_frame)

    def sample(self, fractional_frames: np.ndarray, *, frame_time: float | None = None) -> "Motion":
        """The motion at fractional frame numbers (0..frames-1, clipped): rotations on the geodesics between
        frames (slerp), translations linear. Each new frame's Euler triples follow the nearest source frame's
        branch, so whole frames come back as the source's own angles (up to multiples of 360 degrees)."""
        where = np.clip(np.asarray(fractional_frames, dtype=float), 0, self.frame_count - 1)
        lower = np.minimum(np.floor(where).astype(np.int64), max(self.frame_count - 2, 0))
        upper = np.minimum(lower + 1, self.frame_count - 1)
        fraction = where - lower
        positions = self.positions()
        positions = positions[lower] + fraction[:, None, None] * (positions[upper] - positions[lower])
        rotations = self.rotations()
        rotations = so3.geodesic(rotations[lower], rotations[upper], fraction[:, None])
        return self.with_pose(positions, rotations, frame_time=frame_time, reference_frames=np.rint(where))

    def up_axis(self) -> int:
        """The file's up axis (0, 1, 2 for X, Y, Z), found from the motion itself.

        It is the main direction from the body's centroid to the head on average over the frames (the head is the
        joint named like "head", else "neck"; without one, the root's direction to the points, since legs hang below
        it and the trunk rises above it).
        """
        return self._up_axis

    @cached_property
    def _up_axis(self) -> int:
        positions = self.world_positions()
        relative = positions - positions.mean(axis=1, keepdims=True)
        names = [name.lower() for name in self.skeleton.joint_names]
        for keyword in ("head", "neck"):
            matches = [k for k, name in enumerate(names) if keyword in name]
            if matches:
                direction = relative[:, matches].mean(axis=(0, 1))
                break
        else:
            direction = (positions - positions[:, :1]).mean(axis=(0, 1))
        return int(np.argmax(np.abs(direction)))

    def body_height(self) -> float:
        """The performer's body height (file units): the length of the skeleton's head-to-toe chain.

        It is the sum of the bone lengths on the tree path between the top of the head and a toe tip, so it is the
        same for every clip of a skeleton, whatever the pose; it is that of the performer standing straight, about
        1.1 to 1.2 times the height a capture usually shows. The top of the head is, of the leaves that are on
        average at least half as high above the body's centroid (all its points) as the highest one, the nearest to
        the root along the tree (raised hands, as in a wave, are as high as the head or higher, but farther from the
        root by a whole arm); the toe tip is, of the leaves at least half as low below the centroid as the lowest,
        the farthest from the root.
        Without two leaves, the rest-pose span.
        """
        return self._body_height

    @cached_property
    def _body_height(self) -> float:
        skeleton = self.skeleton
        leaves = skeleton.leaves()
        if len(leaves) < 2:
            return skeleton.characteristic_length()
        points = self.world_positions()[..., self.up_axis()]
        root = int(np.flatnonzero(skeleton.parents < 0)[0])
        heights = (points[:, leaves] - points.mean(axis=1, keepdims=True)).mean(axis=0)  # above the body's centroid
        # the pose decides only which leaves are high and which low; the tree then picks one of each, so that every
        # clip of a skeleton gets the same chain (mirror-image feet: the farther from the root, the first on a tie)
        reach = np.array([skeleton.path_length(root, leaf) for leaf in leaves])
        high = np.flatnonzero(heights >= 0.5 * heights.max()) if heights.max() > 0 else np.array([np.argmax(heights)])
        low = np.flatnonzero(heights <= 0.5 * heights.min()) if heights.min() < 0 else np.array([np.argmin(heights)])
        top = int(high[np.flatnonzero(reach[high] <= reach[high].min() * (1 + 1e-6))[0]])  # ties: first in file order
        bottom = int(low[np.flatnonzero(reach[low] >= reach[low].max() * (1 - 1e-6))[0]])
        length = skeleton.path_length(leaves[top], leaves[bottom])
        return length if length > 0 else skeleton.characteristic_length()

    def local_rotations(self) -> np.ndarray:
        """Every joint's local rotation (frames, joints, 3, 3): its rotation channels, the identity without."""
        skeleton = self.skeleton
        rotations = np.broadcast_to(np.eye(3), (self.frame_count, skeleton.joint_count, 3, 3)).copy()
        rotations[:, skeleton.rotation_joints] = self.rotations()
        return rotations

    def local_translations(self) -> np.ndarray:
        """Every joint's translation from its parent (frames, joints, 3), file units: its position channels,
        else its OFFSET."""
        skeleton = self.skeleton
        translations = np.broadcast_to(skeleton.offsets, (self.frame_count, skeleton.joint_count, 3)).copy()
        translations[:, skeleton.position_joints] = self.positions()
        return translations

    def world_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics of the joints: world positions (frames, joints, 3) in file units and world rotations
        (frames, joints, 3, 3) (joint frame to world)."""
        skeleton = self.skeleton
        frames = self.frame_count
        local_rotations = self.local_rotations()
        translations = self.local_translations()
        world_rotations = np.empty_like(local_rotations)
        world_positions = np.empty((frames, skeleton.joint_count, 3))
        for joint, parent in enumerate(skeleton.parents):
            if parent < 0:
                world_positions[:, joint] = translations[:, joint]
                world_rotations[:, joint] = local_rotations[:, joint]
            else:
                world_positions[:, joint] = world_positions[:, parent] + np.einsum(
                    "fij,fj->fi", world_rotations[:, parent], translations[:, joint]
                )
                world_rotations[:, joint] = world_rotations[:, parent] @ local_rotations[:, joint]
        return world_positions, world_rotations

    def world_positions(self) -> np.ndarray:
        """Forward kinematics: world positions (frames, joints + end sites, 3), file units.

        ``world_j = world_parent @ Translate(offset_j or position channels) @ R_j``; End Sites follow joints.
        """
        skeleton = self.skeleton
        joints, rotations = self.world_transforms()
        if not skeleton.end_sites:
            return joints
        parents = np.array([end.parent for end in skeleton.end_sites])
        offsets = np.array([end.offset for end in skeleton.end_sites], dtype=float)
        ends = joints[:, parents] + np.einsum("fkij,kj->fki", rotations[:, parents], offsets)
        return np.concatenate([joints, ends], axis=1)


def _single_axis_angles(order: str, rotations: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Angles (frames, 1) about the single axis ``order`` of rotations about that axis, continuous over frames."""
    axis = "XYZ".index(order)
    angles = np.unwrap(so3.log(rotations)[:, axis])
    angles += 2 * np.pi * np.round((reference[0] - angles[0]) / (2 * np.pi))
    return angles[:, None]
