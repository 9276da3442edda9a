"""The homogeneous-manifold geometry: a motion as a curve of bone directions in (S^2)^B, plus the root path in R^3.

Bones: one per (joint, child joint) pair whose offset is not zero and whose length does not change over the
reference motion (a child with varying position channels is not joined to its parent by a
bone), and that does not start at a reference node (a root that never turns and hands the body on to its one child,
such as Bandai-Namco's ``joint_Root``; :func:`mocapshape.configuration.body_root`). End Sites are not bones: they
carry no channel, and exporters disagree on them (some Bandai-Namco files leave them at 0, others not), so a bone set
that depends on them would depend on which file comes first. Each bone's world direction at every
frame comes from forward kinematics. It ignores the twist about the bone, which capture measures worst, and sees
the posture in the world frame.

The SRV on S^2 = SO(3)/SO(2) follows Celledoni, Eidnes and Schmeding (2018): the velocity ``u'`` of a direction is
written as ``xi x u`` with ``xi`` the rotation vector perpendicular to u (the complement of the isotropy, rotations
about the bone), so ``|xi| = |u'|``; discretely xi is the minimal rotation between consecutive directions
(:class:`mocapshape.manifold.Directions`). The root path (the world position of the joint carrying the body, in
body heights) is an R^3 factor weighing ``metric.translation_weight``.

Heading: a rotation of the whole motion about the up axis turns every bone direction and the root path, so all
factors turn with it (distances are unchanged when both motions turn; the free heading removes it between two).

Public names: DirectionConfiguration, direction_configuration, bones.
"""

from dataclasses import dataclass, field

import numpy as np

from .configuration import Configuration, body_root, factor_weights
from .manifold import Curve, Directions, Euclidean, ProductSpace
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
