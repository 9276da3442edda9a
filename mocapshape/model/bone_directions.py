"""The homogeneous-manifold geometry: a motion as a curve of bone directions in (S^2)^B, plus the root path in R^3.

Bones: one per (joint, child joint) pair whose offset is not zero and whose length does not change over the
reference motion (a child with varying position channels is not joined to its parent by a
bone), and that does not start at a reference node (a root that never turns and hands the body on to its one child,
such as Bandai-Namco's ``joint_Root``; :func:`mocapshape.model.configuration.body_root`). End Sites are not bones: they
carry no channel, and exporters disagree on them (some Bandai-Namco files leave them at 0, others not), so a bone set
that depends on them would depend on which file comes first. Each bone's world direction at every
frame comes from forward kinematics. It ignores the twist about the bone, which capture measures worst, and sees
the posture in the world frame.

The SRV on S^2 = SO(3)/SO(2) follows Celledoni, Eidnes and Schmeding (2018): the velocity ``u'`` of a direction is
written as ``xi x u`` with ``xi`` the rotation vector perpendicular to u (the complement of the isotropy, rotations
about the bone), so ``|xi| = |u'|``; discretely xi is the minimal rotation between consecutive directions
(:class:`mocapshape.geometry.manifold.Directions`). The root path (the world position of the joint carrying the body, in
body heights) is an R^3 factor weighing ``metric.translation_weight``.

Heading: a rotation of the whole motion about the up axis turns every bone direction and the root path, so all
factors turn with it (distances are unchanged when both motions turn; the free heading removes it between two).

Back to BVH (blending and closing on directions): :func:`rotations_from` turns direction curves into joint
rotations, keeping the template's offsets and taking each joint's twist about its bone from reference rotations.

Public names: DirectionConfiguration, direction_configuration, bones, rotations_from.
"""

from dataclasses import dataclass, field

import numpy as np

from ..geometry import so3
from ..geometry.manifold import Curve, Directions, Euclidean, ProductSpace
from .configuration import Configuration, body_root, factor_weights
from .metric import Metric
from .motion import Motion
from .skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class DirectionConfiguration(Configuration):
    """The root path (body heights), then the world direction of every bone.

    Attributes
    ----------
    bones : ndarray of int, shape (bones, 2)
        (start joint, end point) of each bone, point indices (joints, then End Sites).
    carrier : int
        The joint whose world position is the root path.
    rest_directions : ndarray, shape (bones, 3)
        Each bone's unit offset in its start joint's frame in the reference motion, used for a motion whose own
        offset of that bone is zero (an End Site left at 0).
    """

    bones: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    carrier: int = 0
    rest_directions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def curve(self, motion: Motion) -> Curve:
        """Root path (frames, 1, 3) in the motion's body heights and bone directions (frames, B, 3).

        A bone's direction is its start joint's world rotation applied to the unit offset of its end (the end
        joint's position channels, where it has them, else its OFFSET), so it is defined even where an offset is 0
        (the reference motion's direction is used there).
        """
        positions, rotations = motion.world_transforms()
        local = _local_offsets(motion)[:, self.bones[:, 1]]  # (frames, bones, 3) in the start joint's frame
        lengths = np.linalg.norm(local, axis=-1, keepdims=True)
        unit = np.where(lengths > 0, local / np.where(lengths > 0, lengths, 1.0), self.rest_directions)
        directions = np.einsum("fbij,fbj->fbi", rotations[:, self.bones[:, 0]], unit)
        return Curve((positions[:, [self.carrier]] / motion.body_height(), directions))

    def anchors(self, curve: Curve) -> np.ndarray:
        """Each bone's mean direction over the frames, shape (bones, 3)."""
        return curve.points[1].mean(axis=0)

    def pose(
        self, curve: Curve, template: Motion, reference_frames: np.ndarray, reference_rotations: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint rotations whose bones point along the curve, each joint's twist about its bone from
        ``reference_rotations`` (see :func:`rotations_from`)."""
        return rotations_from(self, curve, template, reference_rotations, reference_frames)


def _kabsch(targets: np.ndarray, rests: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Rotations (frames, 3, 3) W minimizing ``sum_c weights_c |W rests_c - targets_c|^2`` (Wahba's problem), with
    targets (frames, c, 3) and rests (frames, c, 3) unit vectors: W = U diag(1, 1, det) V^T from the SVD of
    ``sum_c w_c targets_c rests_c^T``."""
    correlation = np.einsum("c,fci,fcj->fij", weights, targets, rests)
    u, _, vt = np.linalg.svd(correlation)
    sign = np.sign(np.linalg.det(u @ vt))
    u[:, :, 2] *= np.where(sign == 0, 1.0, sign)[:, None]
    return u @ vt


def _spans_a_plane(directions: np.ndarray, tolerance: float = 1e-2) -> bool:
    """Whether unit vectors (c, 3) are not all along one line (some pair's cross product exceeds ``tolerance``,
    about 0.6 degrees), so that they fix a rotation."""
    cross = np.cross(directions[:, None], directions[None, :])
    return bool(np.linalg.norm(cross, axis=-1).max(initial=0.0) > tolerance)


def rotations_from(
    configuration: "DirectionConfiguration",
    curve: Curve,
    template: Motion,
    reference_rotations: np.ndarray,
    reference_frames: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (frames, P, 3) and local rotations (frames, J, 3, 3) of ``template``'s skeleton for a curve of
    root path and bone directions.

    Joints are visited from the root down (depth-first order), each knowing its parent's new world rotation W_p and
    taking its reference local rotation R (``reference_rotations``, for the twist):

    - a joint with bones (children with a bone to them) in more than one direction takes the world rotation that
      best maps its bones' rest directions onto the new ones (Wahba's problem, by Kabsch's SVD, weighted by bone
      length);
    - a joint with one bone (or bones along one line, as when several children start at one point) takes
      ``S W_p R``, S the minimal swing turning ``W_p R`` 's bone (the longest) onto the new direction, so the
      twist about the bone is the reference's (swing-twist);
    - a joint with no bone, or a reference node (a root that never turns), keeps ``W_p R``.

    Offsets are the template's: the bone lengths are kept exactly. The joint carrying the body is placed at the
    root path (in the template's body heights); other position channels are the template's at
    ``reference_frames``.
    """
    skeleton = template.skeleton
    frames = curve.frame_count
    rotation_slot = {int(j): k for k, j in enumerate(skeleton.rotation_joints)}
    local_offsets = _local_offsets(template)[reference_frames]  # (frames, points, 3)
    directions = curve.points[1]
    by_start: dict[int, list[int]] = {}
    for k, (start, _) in enumerate(configuration.bones):
        by_start.setdefault(int(start), []).append(k)
    chain = set(body_root(template)[:-1])
    template_world = template.world_transforms()[1][reference_frames]
    world = np.empty((frames, skeleton.joint_count, 3, 3))
    local = np.array(reference_rotations, dtype=float, copy=True)
    for joint in range(skeleton.joint_count):
        parent = skeleton.parents[joint]
        parent_world = world[:, parent] if parent >= 0 else np.broadcast_to(np.eye(3), (frames, 3, 3))
        if joint in chain:
            world[:, joint] = template_world[:, joint]
            continue
        slot = rotation_slot.get(joint)
        candidate = parent_world @ local[:, slot] if slot is not None else parent_world
        bones_here = by_start.get(joint, []) if slot is not None else []
        ends = configuration.bones[bones_here, 1]
        rests = local_offsets[:, ends]
        lengths = np.linalg.norm(rests, axis=-1)
        rests = rests / np.where(lengths > 0, lengths, 1.0)[..., None]
        if len(bones_here) and _spans_a_plane(rests.mean(axis=0)):
            world[:, joint] = _kabsch(directions[:, bones_here], rests, lengths.mean(axis=0))
        elif len(bones_here):  # one bone, or bones along one line (children at one point): swing the longest
            longest = int(np.argmax(lengths.mean(axis=0)))
            current = np.einsum("fij,fj->fi", candidate, rests[:, longest])
            target = directions[:, bones_here[longest]]
            swing = so3.exp(Directions(1).log(current[:, None], target[:, None])[:, 0])
            world[:, joint] = swing @ candidate
        else:
            world[:, joint] = candidate
        if slot is not None:
            local[:, slot] = np.swapaxes(parent_world, -1, -2) @ world[:, joint]
    positions = template.positions()[reference_frames]
    carrier = configuration.carrier
    if carrier in set(skeleton.position_joints.tolist()):
        parent = skeleton.parents[carrier]
        target = curve.points[0][:, 0] * template.body_height()
        if parent >= 0:  # a reference node above: express the path in its (fixed) frame
            parent_position = template.world_transforms()[0][reference_frames, parent]
            target = np.einsum("fji,fj->fi", world[:, parent], target - parent_position)
        positions[:, list(skeleton.position_joints).index(carrier)] = target
    return positions, local


def _local_offsets(motion: Motion) -> np.ndarray:
    """Every point's translation from its parent, in the parent's frame, per frame (frames, points, 3): the
    OFFSET, or the position channels of joints that have them."""
    skeleton = motion.skeleton
    offsets = np.broadcast_to(skeleton.point_offsets, (motion.frame_count,) + skeleton.point_offsets.shape).copy()
    offsets[:, skeleton.position_joints] = motion.positions()
    return offsets


def bones(reference: Motion) -> np.ndarray:
    """(start joint, end point) of every bone of the reference motion's skeleton; see the module docstring."""
    skeleton: Skeleton = reference.skeleton
    parents = skeleton.point_parents
    scale = reference.body_height()
    with np.errstate(over="ignore"):  # a root position too large to square is refused later, not a bone
        lengths = np.linalg.norm(_local_offsets(reference), axis=-1)  # (frames, points)
    varying = np.ptp(lengths, axis=0) > 1e-6 * scale
    joints = np.arange(len(parents)) < skeleton.joint_count
    keep = (parents >= 0) & joints & (lengths[0] > 1e-6 * scale) & ~varying
    points = np.flatnonzero(keep)
    return np.column_stack([parents[points], points]).astype(np.int64)


def direction_configuration(reference: Motion, metric: Metric) -> DirectionConfiguration:
    """The bone-directions geometry of ``reference``'s skeleton under ``metric``."""
    skeleton = reference.skeleton
    chain = body_root(reference)
    links = bones(reference)
    links = links[~np.isin(links[:, 0], chain[:-1])]  # a reference node's link to the body is not a bone
    carrier = chain[-1]
    names = skeleton.point_names
    joints = [skeleton.joint_names[carrier]] + [skeleton.joint_names[start] for start, _ in links]
    translation = [True] + [False] * len(links)
    weights = factor_weights(skeleton, metric, joints, translation)
    space = ProductSpace(
        (Euclidean(1), Directions(len(links))),
        (f"{skeleton.joint_names[carrier]} position",) + tuple(f"{names[a]}>{names[b]}" for a, b in links),
    )
    heading = np.ones(space.factor_count, dtype=bool)
    rest = _local_offsets(reference[:1])[0, links[:, 1]]
    rest /= np.linalg.norm(rest, axis=-1, keepdims=True)
    return DirectionConfiguration(
        skeleton, metric, space, weights, tuple(joints), heading, reference.up_axis(), links, carrier, rest
    )
