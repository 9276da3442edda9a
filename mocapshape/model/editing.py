"""Everyday edits of a motion: resample the frame rate, mirror left and right, change Euler orders, rename joints
(clips are joined by :mod:`mocapshape.operations.concat`, which blends their seams).

Conventions: angles in degrees in channel values, radians in computations; fractional frames count from 0; a
mirror reflects the world through the plane perpendicular to one axis (through the origin), which maps a joint
rotation R to ``M R M`` (M the reflection) and swaps the data of left/right partner joints.

Public names: resample, mirror, mirror_normal, mirror_partners (from :mod:`~mocapshape.model.symmetry`), lateral_axis,
with_euler_order, renamed, INTERPOLATIONS, AXIS_SNAP_DEGREES.
"""

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from fractions import Fraction

import numpy as np

from ..errors import ArgumentError, MotionDataError, listed, located
from ..geometry import so3
from ..limits import FPS_RANGE, check_frame_count
from ..memory import RESAMPLE_BYTES, check_memory
from .motion import Motion
from .skeleton import POSITION_CHANNELS, ROTATION_CHANNELS, EndSite, Skeleton, name_problem
from .symmetry import lateral_direction, mirror_partners

INTERPOLATIONS = ("cubic", "linear")


def _hermite(start, end, tangent_start, tangent_end, t):
    """Cubic Hermite between ``start`` and ``end`` (..., d) with end tangents, at t (..., 1) in [0, 1]."""
    t2, t3 = t * t, t * t * t
    return (
        (2 * t3 - 3 * t2 + 1) * start
        + (t3 - 2 * t2 + t) * tangent_start
        + (-2 * t3 + 3 * t2) * end
        + (t3 - t2) * tangent_end
    )


def sample_cubic(motion: Motion, fractional_frames: np.ndarray, *, frame_time: float | None = None) -> Motion:
    """The motion at fractional frames by cubic Hermite (Catmull-Rom) interpolation on the group: each joint's
    rotation is ``R_k exp(h(t))`` with h the cubic in the Lie algebra at R_k through 0 and ``log(R_k^T R_k+1)``
    whose end slopes are the mean of the neighbouring steps (one-sided at the ends); translations likewise in R^3.
    Whole frames come back as they are (to rounding); Euler triples follow the nearest source frame's branch."""
    frames = motion.frame_count
    where = np.clip(np.asarray(fractional_frames, dtype=float), 0, frames - 1)
    if frames < 3:
        return motion.sample(where, frame_time=frame_time)
    lower = np.minimum(np.floor(where).astype(np.int64), frames - 2)
    t = (where - lower)[:, None, None]
    rotations = motion.rotations()
    steps = so3.log(np.swapaxes(rotations[:-1], -1, -2) @ rotations[1:])  # (frames - 1, joints, 3), body frame
    slopes = np.concatenate([steps[:1], 0.5 * (steps[:-1] + steps[1:]), steps[-1:]])  # (frames, joints, 3)
    h = _hermite(0.0, steps[lower], slopes[lower], slopes[lower + 1], t)
    new_rotations = rotations[lower] @ so3.exp(h)
    positions = motion.positions()
    moves = np.diff(positions, axis=0)
    position_slopes = np.concatenate([moves[:1], 0.5 * (moves[:-1] + moves[1:]), moves[-1:]])
    new_positions = _hermite(
        positions[lower], positions[lower + 1], position_slopes[lower], position_slopes[lower + 1], t
    )
    return motion.with_pose(new_positions, new_rotations, frame_time=frame_time, reference_frames=np.rint(where))


def resample(motion: Motion, fps: float, *, interpolation: str = "cubic") -> Motion:
    """The motion at ``fps`` frames per second: frames at times k / fps (s) from 0 up to the motion's duration,
    interpolated on the group. Where the ratio of frame rates is within 0.01% of a simple fraction (denominator at
    most 16, as 120 to 30 fps with a file's rounded frame time 0.0083333), it is taken exactly, so whole source
    frames are kept as they are. Interpolation: ``"cubic"`` (:func:`sample_cubic`) or ``"linear"`` (slerp and
    linear translations); the root path is interpolated like every other translation channel."""
    if not (np.isfinite(fps) and FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        low, high = FPS_RANGE
        raise ArgumentError(f"a frame rate must be {low:g} to {high:,.0f} frames per second, got {fps!r}")
    if interpolation not in INTERPOLATIONS:
        raise ArgumentError(f"interpolation must be one of {', '.join(INTERPOLATIONS)}, got {interpolation!r}")
    step = 1.0 / (fps * motion.frame_time)  # source frames per new frame
    simple = Fraction(step).limit_denominator(16)
    if abs(float(simple) - step) <= 1e-4 * step:  # 120 -> 30 fps with a frame time of 0.0083333: every 4th frame
        step = float(simple)
    check_frame_count((motion.frame_count - 1) / step + 1, f"resampling to {fps:g} fps")
    count = int(np.floor((motion.frame_count - 1) / step + 1e-6)) + 1
    check_memory(
        float(count) * motion.skeleton.joint_count * RESAMPLE_BYTES,
        f"{located(motion.source)}resampling {motion.skeleton.joint_count} joints to {count:,} frames at {fps:g} fps",
        by_option=True,
    )
    where = np.arange(count) * step
    sample = sample_cubic if interpolation == "cubic" else Motion.sample
    return sample(motion, where, frame_time=1.0 / fps)


AXIS_SNAP_DEGREES = 5.0  # a lateral direction this close to a world axis is that axis (exact channel mirroring)


def lateral_axis(motion: Motion, partner: np.ndarray) -> int:
    """The world axis (0, 1, 2 for X, Y, Z) nearest the body's lateral direction
    (:func:`~mocapshape.model.symmetry.lateral_direction`: from the rest pose's partner offsets, or where the rest
    pose is no symmetric posture, the horizontal axis partners lie apart along over the frames)."""
    return int(np.argmax(np.abs(lateral_direction(motion, partner))))


def mirror_normal(motion: Motion, partner: np.ndarray) -> np.ndarray:
    """The unit normal (3,) of the plane :func:`mirror` reflects through by default: the body's lateral direction
    (:func:`~mocapshape.model.symmetry.lateral_direction`), or the world axis (a unit vector along it) within
    ``AXIS_SNAP_DEGREES`` of it."""
    direction = lateral_direction(motion, partner)
    nearest = int(np.argmax(np.abs(direction)))
    if abs(direction[nearest]) < np.cos(np.radians(AXIS_SNAP_DEGREES)):
        return direction
    return np.eye(3)[nearest]


def mirror(
    motion: Motion, axis: int | Sequence[float] | None = None, *, pairs: Mapping[str, str] | None = None
) -> Motion:
    """The motion reflected through the world plane (through the origin) perpendicular to ``axis``, left and right
    swapped (:func:`~mocapshape.model.symmetry.mirror_partners`, from the tree's symmetry): each joint takes its
    partner's offset and channel values, reflected.

    ``axis`` is 0, 1 or 2 (X, Y, Z), a direction (3 numbers), or None: the body's lateral direction
    (:func:`mirror_normal`: the nearest world axis when within ``AXIS_SNAP_DEGREES`` of it, the usual case).
    Raises :class:`MotionDataError` when the skeleton has no left/right partners.

    Through an axis plane this is exact on channels: a position along the axis and a rotation about the other two
    axes change sign (``M R M`` for a rotation about an axis of M's plane is the rotation by minus the angle), so
    mirroring twice gives back every value bit for bit. Where partners list their rotation channels in different
    orders, the reflected rotation is converted to the joint's own order. Through any other plane every joint's
    rotation is reflected as a matrix and written in its own Euler order (twice gives the input to rounding).
    """
    skeleton = motion.skeleton
    partner = mirror_partners(skeleton, pairs)
    if axis is None:
        direction = mirror_normal(motion, partner)
        if np.count_nonzero(direction) > 1:
            return _mirror_through(motion, partner, direction)
        axis = int(np.argmax(np.abs(direction)))
    elif not isinstance(axis, (int, np.integer)):
        direction = np.asarray(axis, dtype=float)
        if direction.shape != (3,) or not np.all(np.isfinite(direction)) or not np.linalg.norm(direction) > 0:
            raise ArgumentError(f"a mirror direction is three finite numbers, not all 0; got {axis!r}")
        return _mirror_through(motion, partner, direction / np.linalg.norm(direction))
    if axis not in (0, 1, 2):
        raise ArgumentError(f"a mirror axis is 0, 1 or 2 (X, Y, Z), got {axis!r}")
    reflect = np.ones(3)
    reflect[axis] = -1.0
    letter = "XYZ"[axis]
    values = motion.channel_values
    out = np.empty_like(values)
    starts = skeleton.channel_starts
    for joint, source in enumerate(partner):
        mine, theirs = skeleton.channels[joint], skeleton.channels[source]
        if sorted(mine) != sorted(theirs) or [c for c in mine if c in ROTATION_CHANNELS] != [
            c for c in theirs if c in ROTATION_CHANNELS
        ]:
            _mirror_converted(motion, joint, int(source), reflect, out)
            continue
        for k, channel in enumerate(mine):
            column = starts[source] + theirs.index(channel)
            flips = (channel in POSITION_CHANNELS and channel[0] == letter) or (
                channel in ROTATION_CHANNELS and channel[0] != letter
            )
            out[:, starts[joint] + k] = -values[:, column] if flips else values[:, column]
    layout = _mirrored_layout(skeleton, partner, lambda offsets: offsets * reflect)
    return Motion(layout, out, motion.frame_time, motion.source, motion.first_frame)


def _mirror_through(motion: Motion, partner: np.ndarray, normal: np.ndarray) -> Motion:
    """Mirror through the plane normal to the unit vector ``normal``: rotations ``M R M``, translations and
    offsets ``M t`` of each joint's partner, Euler angles in each joint's own order (nearest the source's)."""
    skeleton = motion.skeleton
    reflection = np.eye(3) - 2.0 * np.outer(normal, normal)
    rotations = reflection @ motion.local_rotations()[:, partner] @ reflection
    translations = motion.local_translations()[:, partner] @ reflection
    layout = _mirrored_layout(skeleton, partner, lambda offsets: offsets @ reflection)
    template = Motion(layout, motion.channel_values, motion.frame_time, motion.source)
    mirrored = template.with_pose(
        translations[:, layout.position_joints], rotations[:, layout.rotation_joints], reference_frames=None
    )
    return replace(mirrored, source=motion.source, first_frame=motion.first_frame)


def _mirrored_layout(skeleton: Skeleton, partner: np.ndarray, reflect: Callable[[np.ndarray], np.ndarray]) -> Skeleton:
    """The skeleton with each joint's offset its partner's, reflected by ``reflect`` (rows of 3-vectors); each End
    Site takes the offset of the End Site at the same place under the joint's partner (its own where the partner has
    fewer), reflected."""
    ends_by_joint: dict[int, list[EndSite]] = {}
    for end in skeleton.end_sites:
        ends_by_joint.setdefault(end.parent, []).append(end)
    ends = []
    for end in skeleton.end_sites:
        mates = ends_by_joint.get(int(partner[end.parent]), [])
        position = ends_by_joint[end.parent].index(end)
        offset = mates[position].offset if position < len(mates) else end.offset
        reflected = reflect(np.asarray(offset, dtype=float))
        ends.append(EndSite(end.parent, (float(reflected[0]), float(reflected[1]), float(reflected[2]))))
    return Skeleton(
        skeleton.joint_names, skeleton.parents, reflect(skeleton.offsets[partner]), skeleton.channels, tuple(ends)
    )


def _mirror_converted(motion: Motion, joint: int, source: int, reflect: np.ndarray, out: np.ndarray) -> None:
    """Mirror one joint whose partner lists its channels differently: through rotation matrices."""
    skeleton = motion.skeleton
    frames = motion.frame_count
    reflection = np.diag(reflect)
    rotation = motion.local_rotations()[:, source]
    translation = motion.local_translations()[:, source] * reflect
    mirrored = reflection @ rotation @ reflection
    start = skeleton.channel_starts[joint]
    order = skeleton.rotation_order(joint)
    if order:
        if len(order) != 3 or len(set(order)) != 3:
            raise MotionDataError(f"cannot mirror {skeleton.joint_names[joint]!r}: rotation channels {order!r}")
        angles = np.degrees(so3.to_euler(order, mirrored))
    rotation_slot = 0
    for k, channel in enumerate(skeleton.channels[joint]):
        if channel in POSITION_CHANNELS:
            out[:, start + k] = translation[:, POSITION_CHANNELS.index(channel)]
        else:
            out[:, start + k] = angles[:, rotation_slot] if frames else 0.0
            rotation_slot += 1


def with_euler_order(motion: Motion, order: str, joints: Sequence[str] | None = None) -> Motion:
    """The motion with the rotation channels of ``joints`` (default: every joint with three rotation channels)
    listed in Euler ``order`` (e.g. ``"ZXY"``), their values converted (continuous over frames, nearest the old
    triple's branch); the same rotations, so forward kinematics is unchanged to rounding."""
    order = order.upper()
    if len(order) != 3 or set(order) != set("XYZ"):
        raise ArgumentError(f"an Euler order is a permutation of XYZ, e.g. ZXY; got {order!r}")
    skeleton = motion.skeleton
    chosen = set(skeleton.joint_names if joints is None else joints)
    unknown = chosen - set(skeleton.joint_names)
    if unknown:
        raise ArgumentError(f"no joint named {listed(sorted(unknown))}")
    channels = list(skeleton.channels)
    for joint, names in enumerate(skeleton.channels):
        if skeleton.joint_names[joint] in chosen and len(set(skeleton.rotation_order(joint))) == 3:
            new = iter(f"{axis}rotation" for axis in order)
            channels[joint] = tuple(next(new) if c in ROTATION_CHANNELS else c for c in names)
    layout = replace(skeleton, channels=tuple(channels))
    template = Motion(layout, np.zeros((motion.frame_count, layout.channel_count)), motion.frame_time, motion.source)
    positions = motion.positions()
    rotations = motion.rotations()
    converted = template.with_pose(positions, rotations)
    # joints left alone keep their exact values
    values = converted.channel_values.copy()
    for joint, names in enumerate(skeleton.channels):
        if channels[joint] == names:
            start, width = skeleton.channel_starts[joint], len(names)
            values[:, start : start + width] = motion.channel_values[:, start : start + width]
    return Motion(layout, values, motion.frame_time, motion.source, motion.first_frame)


def renamed(motion: Motion, mapping: Mapping[str, str]) -> Motion:
    """The motion with joints renamed by ``mapping`` (old to new; names not in it stay). Raises
    :class:`MotionDataError` when a name would appear twice, :class:`ArgumentError` for a new name that would not
    read back from BVH (empty, whitespace, braces, control characters)."""
    for old, new in mapping.items():
        problem = name_problem(new, words=False)
        if problem:
            raise ArgumentError(f"cannot rename joint {old!r} to {new!r}: {problem}")
    names = tuple(mapping.get(n, n) for n in motion.skeleton.joint_names)
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise MotionDataError(f"{located(motion.source)}renaming gives two joints the name {listed(twice)}")
    return replace(motion, skeleton=replace(motion.skeleton, joint_names=names))
