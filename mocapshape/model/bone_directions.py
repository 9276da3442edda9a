"""The homogeneous-manifold geometry: a motion as a curve in R^3 x (S^2)^B x (S^1)^T: the root path, the world
direction of every bone, and the twist of every bone-carrying joint about its bone.

Bones: one per (joint, child joint) pair whose offset is not zero and whose length does not change over the
reference motion (a child with varying position channels is not joined to its parent by a
bone), and that does not start at a reference node (a root that never turns and hands the body on to its one child,
such as Bandai-Namco's ``joint_Root``; :func:`mocapshape.model.configuration.body_root`). Leaf bones: one per End
Site, from its joint (with rotation channels) to the End Site, so the head, the hands and the toes count. Exporters
disagree on End Sites (Bandai-Namco files leave them all at 0), so a leaf bone's direction in its joint's frame is
the End Site's own offset where the reference's is not 0, else the continuation of the joint's own bone (the
joint's OFFSET direction; a joint at the origin of its parent has no leaf bone); a motion whose End Site is at 0 or
missing where the reference's is not takes the reference's direction (:meth:`DirectionConfiguration.bone_offsets`).
Each bone's world direction at every frame comes from forward kinematics.

Twist (:class:`mocapshape.geometry.manifold.Circles`): directions are SO(3)/SO(2) and forget the rotation about a
bone. Every joint whose bones do not fix its rotation (one bone, or bones along one line), outside the reference
chain and other than the joint carrying the body, gets a twist factor about its longest bone u (unit, in its own
frame): at frame 0 the angle theta of the swing-twist split ``R = R_swing(u) R_twist(theta)`` of its local rotation,
then each step's twist: the right-trivialized step ``R_{k+1} R_k^T`` is the minimal swing of the bone's direction
followed by a turn about the bone by tau_k (:func:`twist_steps`), and theta_{k+1} = theta_k + tau_k. So the
circle's velocity is the angular rate about the bone, defined in every pose (a swing-twist split of each pose is
singular where the bone points against its rest direction: a Bandai-1 hip at 179 degrees of swing gave a 90 rad/s
spike). It weighs ``metric.twist_weight``. Joints with bones in several directions (the
pelvis, the chest) are already fixed by their bones' directions. With the parent's world rotation known (from the
root down), a joint's bone direction gives its swing and its twist factor the rest, so the factors together
determine every joint rotation but those of joints without bones, and d = 0 only for motions equal up to the
heading turn and the start point (those joints aside).

The SRV on S^2 = SO(3)/SO(2) follows Celledoni, Eidnes and Schmeding (2018): the velocity ``u'`` of a direction is
written as ``xi x u`` with ``xi`` the rotation vector perpendicular to u (the complement of the isotropy, rotations
about the bone), so ``|xi| = |u'|``; discretely xi is the minimal rotation between consecutive directions
(:class:`mocapshape.geometry.manifold.Directions`). The root path (the world position of the joint carrying the body, in
body heights) is an R^3 factor weighing ``metric.translation_weight``.

Heading: a rotation of the whole motion about the up axis turns every bone direction and the root path, so these
factors turn with it; a twist is of a local rotation below the carrier, which the heading does not change
(distances are unchanged when both motions turn; the free heading removes it between two).

Back to BVH (blending and closing on directions): :func:`rotations_from` turns direction curves into joint
rotations, keeping the template's offsets and taking each joint's twist about its bone from the curve's twist
factor (closing; reference rotations give the rest: joints without bones, and the reference chain). Blends take
the twist from their reference rotations (``twist_from_curve=False``): rebuilt from the curve, a twist integrates
the turn that the directions' path adds about the bone (its holonomy), so a transition would not end on B's twist.

Public names: DirectionConfiguration, direction_configuration, bones, rotations_from.
"""

from dataclasses import dataclass, field

import numpy as np

from ..geometry import so3
from ..geometry.manifold import Circles, Curve, Directions, Euclidean, ProductSpace, wrap_angle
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
        Each bone's unit offset in its start joint's frame in the reference motion (for a leaf bone whose End Site
        is at 0, its joint's OFFSET direction), used for a motion whose own offset of that bone is zero.
    twist_bones : ndarray of int, shape (twists,)
        The bone (index into ``bones``) about whose direction each twist factor's joint (its start) turns.
    closed_loop : bool
        Rebuild rotations for a closed curve (:func:`mocapshape.close`): the first and last frames' rotations are
        made equal although a closed loop of directions adds a turn about the bone (its holonomy), by spreading that
        turn evenly over the twist steps (:func:`twisted_rotations`).
    twist_from_curve : bool
        Rebuild each twisted joint's twist from the curve's twist factor (default), or, False, from the reference
        rotations as for a joint without one (blends: the rebuilt twist integrates the twist steps along the
        whole curve, with the turn the directions' path adds, so a transition's end would not be B's own twist).
    continues : ndarray of bool, shape (bones,)
        Leaf bones whose End Site is at 0 in the reference: their direction continues the joint's own bone.
    """

    bones: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    carrier: int = 0
    rest_directions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    twist_bones: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    closed_loop: bool = False
    twist_from_curve: bool = True
    continues: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    def bone_offsets(self, motion: Motion) -> np.ndarray:
        """Each bone's end offset in its start joint's frame, per frame (frames, bones, 3), in ``motion``'s units:
        the end joint's position channels or OFFSET; for a leaf bone, the motion's End Site below the same joint
        (0 where it has none), or, where the reference's End Site was at 0 (``continues``), the joint's own
        offset (the continuation of its bone)."""
        skeleton = motion.skeleton
        offsets = _local_offsets(motion)
        ends = np.array(self.bones[:, 1], copy=True)
        leaf = ends >= self.skeleton.joint_count
        sites = {int(site.parent): skeleton.joint_count + k for k, site in enumerate(skeleton.end_sites)}
        for b in np.flatnonzero(leaf):
            start = int(self.bones[b, 0])
            ends[b] = start if self.continues[b] else sites.get(start, -1)
        local = offsets[:, np.maximum(ends, 0)]
        local[:, ends < 0] = 0.0
        return local

    def unit_offsets(self, motion: Motion) -> np.ndarray:
        """Each bone's unit direction in its start joint's frame, per frame (frames, bones, 3): the unit offset of
        its end (:meth:`bone_offsets`), or ``rest_directions`` where that offset is 0."""
        local = self.bone_offsets(motion)  # (frames, bones, 3) in the start joint's frame
        lengths = np.linalg.norm(local, axis=-1, keepdims=True)
        return np.where(lengths > 0, local / np.where(lengths > 0, lengths, 1.0), self.rest_directions)

    def curve(self, motion: Motion) -> Curve:
        """Root path (frames, 1, 3) in the motion's body heights, bone directions (frames, B, 3) and twists
        (frames, T, 1) in radians.

        A bone's direction is its start joint's world rotation applied to its unit offset (:meth:`unit_offsets`).
        A twist is the angle of the twist part of its joint's local rotation about its bone's unit offset
        (:func:`twist_angles`).
        """
        positions, rotations = motion.world_transforms()
        unit = self.unit_offsets(motion)
        directions = np.einsum("fbij,fbj->fbi", rotations[:, self.bones[:, 0]], unit)
        slot = {int(j): k for k, j in enumerate(motion.skeleton.rotation_joints)}
        joints = [slot[int(j)] for j in self.bones[self.twist_bones, 0]]
        twists = twist_curve(motion.rotations()[:, joints], unit[:, self.twist_bones])
        return Curve((positions[:, [self.carrier]] / motion.body_height(), directions, twists[..., None]))

    def anchors(self, curve: Curve) -> np.ndarray:
        """Each bone's mean direction over the frames, shape (bones, 3)."""
        return curve.points[1].mean(axis=0)

    def pose(
        self, curve: Curve, template: Motion, reference_frames: np.ndarray, reference_rotations: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint rotations whose bones point along the curve, each joint's twist about its bone from
        ``reference_rotations`` (see :func:`rotations_from`)."""
        return rotations_from(self, curve, template, reference_rotations, reference_frames)


def twist_angles(rotations: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Twist angles (...,) in [-pi, pi] of rotations (..., 3, 3) about unit ``axes`` (..., 3): ``R = S T`` with S the
    minimal rotation taking the axis to ``R axis`` (the swing) and T a rotation about the axis by the angle."""
    swing = so3.exp(Directions(1).log(axes, np.einsum("...ij,...j->...i", rotations, axes)))
    twist = so3.log(np.swapaxes(swing, -1, -2) @ rotations)
    return np.einsum("...i,...i->...", twist, axes)


def _swing(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Minimal rotations (..., 3, 3) taking unit vectors ``start`` to ``end`` (..., 3)."""
    return so3.exp(Directions(1).log(start, end))


def _about(rotations: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """The angles (...,) of rotations (..., 3, 3) that fix unit ``axes`` (..., 3), about them."""
    return np.einsum("...i,...i->...", so3.log(rotations), axes)


def twist_steps(rotations: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Twist increments (frames - 1, ...) of local rotations (frames, ..., 3, 3) about their bones' unit directions
    ``axes`` (frames, ..., 3) in the joint's frame: the twist part of each right-trivialized step.

    The step ``D = R_{k+1} R_k^T`` splits into the minimal swing S_k taking the bone's direction ``v_k = R_k u`` to
    ``v_{k+1}`` and a turn about ``v_k`` by tau_k: ``R_{k+1} = S_k R_k exp(tau_k u)``. It is defined for every
    pose (a swing-twist split of the pose itself is singular where the bone points against its rest direction).
    """
    bone = np.einsum("f...ij,f...j->f...i", rotations, axes)
    swing = _swing(bone[:-1], bone[1:])
    rest = np.swapaxes(swing @ rotations[:-1], -1, -2) @ rotations[1:]  # exp(tau u_k), up to a change of u
    return _about(rest, axes[:-1])


def _phase(axes: np.ndarray, bone: np.ndarray) -> np.ndarray:
    """h_k (frames - 1, ...): ``S(v_k -> v_{k+1}) S(u -> v_k) = S(u -> v_{k+1}) exp(h_k u)``, the turn about the bone
    that following the minimal swings adds to the swing from the rest direction."""
    chained = _swing(bone[:-1], bone[1:]) @ _swing(axes[:-1], bone[:-1])
    return _about(np.swapaxes(_swing(axes[1:], bone[1:]), -1, -2) @ chained, axes[:-1])


def twist_curve(rotations: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """The twist angles (frames, ...) of local rotations (frames, ..., 3, 3) about the bones' unit ``axes``: at frame
    0 the swing-twist angle (:func:`twist_angles`), then the sum of the twist steps (:func:`twist_steps`)."""
    start = twist_angles(rotations[:1], axes[:1])
    return np.concatenate([start, start + np.cumsum(twist_steps(rotations, axes), axis=0)])


def twisted_rotations(axes: np.ndarray, bone: np.ndarray, twists: np.ndarray, closed: bool = False) -> np.ndarray:
    """Local rotations (frames, ..., 3, 3) with the bones' unit directions ``axes`` (frames, ..., 3) in the joint's
    frame turned onto ``bone`` (in the parent's frame) and the twist curve ``twists`` (frames, ...): the inverse of
    :func:`twist_curve` (``R_k = S(u -> v_k) exp(phi_k u)``, ``phi_{k+1} = phi_k + (theta_{k+1} - theta_k) + h_k``,
    :func:`_phase`). ``closed``: the last frame's phi is made the first's (mod 2 pi) by a ramp over the frames,
    for a curve whose directions and twists close."""
    phase = np.concatenate([np.zeros_like(twists[:1]), np.cumsum(_phase(axes, bone), axis=0)])
    angles = twists + phase
    if closed and len(angles) > 1:
        ramp = np.linspace(0.0, 1.0, len(angles)).reshape((-1,) + (1,) * (angles.ndim - 1))
        angles = angles - ramp * wrap_angle(angles[-1] - angles[0])
    return _swing(axes, bone) @ so3.exp(axes * angles[..., None])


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
    - a joint with a twist factor (one bone, or bones along one line) takes the local rotation ``S T(theta)``, T
      the curve's twist theta about its bone's direction u in its own frame and S the minimal swing taking u to
      the curve's direction in the parent's new frame (swing-twist, as :meth:`DirectionConfiguration.curve` split
      it);
    - another joint with one bone (the carrier) takes ``S W_p R``, S the minimal swing turning ``W_p R`` 's bone
      (the longest) onto the new direction, so the twist about the bone is the reference's;
    - a joint with no bone, or a reference node (a root that never turns), keeps ``W_p R``.

    Offsets are the template's: the bone lengths are kept exactly. The joint carrying the body is placed at the
    root path (in the template's body heights); other position channels are the template's at
    ``reference_frames``.
    """
    skeleton = template.skeleton
    frames = curve.frame_count
    rotation_slot = {int(j): k for k, j in enumerate(skeleton.rotation_joints)}
    bone_offsets = configuration.bone_offsets(template)[reference_frames]  # (frames, bones, 3)
    directions = curve.points[1]
    twisted = {int(configuration.bones[b, 0]): (k, int(b)) for k, b in enumerate(configuration.twist_bones)}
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
        rests = bone_offsets[:, bones_here]
        lengths = np.linalg.norm(rests, axis=-1)
        rests = np.where(
            lengths[..., None] > 0,
            rests / np.where(lengths > 0, lengths, 1.0)[..., None],
            configuration.rest_directions[bones_here],
        )
        if slot is not None and joint in twisted and configuration.twist_from_curve and len(curve.points) > 2:
            k, bone = twisted[joint]
            axis = rests[:, bones_here.index(bone)]
            target = np.einsum("fji,fj->fi", parent_world, directions[:, bone])  # in the parent's new frame
            world[:, joint] = parent_world @ twisted_rotations(
                axis, target, curve.points[2][:, k, 0], configuration.closed_loop
            )
        elif len(bones_here) and _spans_a_plane(rests.mean(axis=0)):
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
    """(start joint, end point) of every bone between joints of the reference motion's skeleton (not the leaf
    bones); see the module docstring."""
    skeleton: Skeleton = reference.skeleton
    parents = skeleton.point_parents
    scale = reference.body_height()
    lengths = np.linalg.norm(_local_offsets(reference), axis=-1)  # (frames, points)
    varying = np.ptp(lengths, axis=0) > 1e-6 * scale
    joints = np.arange(len(parents)) < skeleton.joint_count
    keep = (parents >= 0) & joints & (lengths[0] > 1e-6 * scale) & ~varying
    points = np.flatnonzero(keep)
    return np.column_stack([parents[points], points]).astype(np.int64)


def leaf_bones(reference: Motion) -> tuple[np.ndarray, np.ndarray]:
    """(start joint, End Site point) (leaves, 2) of every End Site below a joint with rotation channels, and each
    leaf bone's unit direction in its joint's frame (leaves, 3): the End Site's offset where it is not 0, else the
    joint's own OFFSET direction (a joint with neither has no leaf bone)."""
    skeleton: Skeleton = reference.skeleton
    scale = reference.body_height()
    offsets = _local_offsets(reference[:1])[0]
    rotating = set(skeleton.rotation_joints.tolist())
    links, directions = [], []
    for k, site in enumerate(skeleton.end_sites):
        point = skeleton.joint_count + k
        joint = int(site.parent)
        own, along = offsets[point], offsets[joint]
        chosen = own if np.linalg.norm(own) > 1e-6 * scale else along
        if joint in rotating and np.linalg.norm(chosen) > 1e-6 * scale:
            links.append((joint, point))
            directions.append(chosen / np.linalg.norm(chosen))
    return np.array(links, np.int64).reshape(-1, 2), np.array(directions, float).reshape(-1, 3)


def direction_configuration(reference: Motion, metric: Metric) -> DirectionConfiguration:
    """The bone-directions geometry of ``reference``'s skeleton under ``metric``."""
    skeleton = reference.skeleton
    chain = body_root(reference)
    inner = bones(reference)
    leaves, leaf_rest = leaf_bones(reference)
    leaf_offsets = _local_offsets(reference[:1])[0, leaves[:, 1]]
    continues = np.concatenate(
        [np.zeros(len(inner), bool), np.linalg.norm(leaf_offsets, axis=-1) <= 1e-6 * reference.body_height()]
    )
    links = np.concatenate([inner, leaves])
    rest = _local_offsets(reference[:1])[0, inner[:, 1]]
    rest = np.concatenate([rest / np.linalg.norm(rest, axis=-1, keepdims=True), leaf_rest])
    keep = ~np.isin(links[:, 0], chain[:-1])  # a reference node's link to the body is not a bone
    links, rest, continues = links[keep], rest[keep], continues[keep]
    carrier = chain[-1]
    names = skeleton.point_names
    # twist factors: joints whose bones do not fix their rotation, each about its longest bone
    lengths = np.linalg.norm(_local_offsets(reference[:1])[0, links[:, 1]], axis=-1)
    twist_bones = []
    for joint in sorted(set(links[:, 0].tolist()) - {carrier}):
        here = np.flatnonzero(links[:, 0] == joint)
        if not _spans_a_plane(rest[here]):
            twist_bones.append(int(here[np.argmax(lengths[here])]))
    twist = np.array(twist_bones if metric.twist_weight > 0 else [], np.int64)  # 0: no twist factor at all
    joints = (
        [skeleton.joint_names[carrier]]
        + [skeleton.joint_names[start] for start, _ in links]
        + [skeleton.joint_names[links[b, 0]] for b in twist]
    )
    translation = [True] + [False] * (len(links) + len(twist))
    weights = factor_weights(skeleton, metric, joints, translation)
    weights[1 + len(links) :] *= metric.twist_weight
    space = ProductSpace(
        (Euclidean(1), Directions(len(links)), Circles(len(twist))),
        (f"{skeleton.joint_names[carrier]} position",)
        + tuple(f"{names[a]}>{names[b]}" for a, b in links)
        + tuple(f"{names[links[b, 0]]}>{names[links[b, 1]]} twist" for b in twist),
    )
    heading = np.arange(space.factor_count) < 1 + len(links)  # twists (last) do not turn with the heading
    return DirectionConfiguration(
        skeleton,
        metric,
        space,
        weights,
        tuple(joints),
        heading,
        reference.up_axis(),
        links,
        carrier,
        rest,
        twist,
        continues=continues,
    )
