"""The Lie-group geometry: a motion as a curve on (R^3)^P x SO(3)^J (the seed's first half).

Factors: the translation of every joint with position channels (they replace its OFFSET), in body heights of each
motion, then the local rotation of every joint with rotation channels (joint frame to parent frame). Velocities are
right-trivialized, so the SRV forgets constant offsets on the right, and on SO(3) the metric is bi-invariant.

Heading: a rotation Q of the whole motion about the up axis acts on the root's transform only (everything else is
relative to it): the root's translation and rotation algebra vectors turn by Q. Where the root is a static
reference frame carrying one child (Bandai-Namco's ``joint_Root``), the body's heading is in that child's factors
(the reference root is taken to be unrotated).

Public names: RotationConfiguration, rotation_configuration.
"""

from dataclasses import dataclass

import numpy as np

from ..geometry.manifold import Curve, Euclidean, ProductSpace, Rotations
from .configuration import Configuration, body_root, factor_weights
from .metric import Metric
from .motion import Motion


@dataclass(frozen=True, eq=False)
class RotationConfiguration(Configuration):
    """Translations of the position joints (body heights), then local rotations of the rotation joints."""

    def curve(self, motion: Motion) -> Curve:
        """Translations (frames, P, 3) in the motion's body heights and rotations (frames, J, 3, 3) of this
        layout's position and rotation joints (for a motion listed in this layout's joint order whose channels
        differ, a joint without position channels gives its OFFSET, one without rotation channels the identity)."""
        translations = motion.local_translations()[:, self.skeleton.position_joints]
        return Curve((translations / motion.body_height(), motion.local_rotations()[:, self.skeleton.rotation_joints]))

    def anchors(self, curve: Curve) -> np.ndarray:
        """The mean axes (3, 3) of the joint carrying the body (rows: its x, y, z axes in the world)."""
        turning = np.flatnonzero(self.heading_factors[self.space.slices[0].stop // 3 :])
        if not len(turning):
            return np.zeros((0, 3))
        return np.swapaxes(curve.points[1][:, turning[-1]].mean(axis=0), 0, 1)

    def pose(
        self, curve: Curve, template: Motion, reference_frames: np.ndarray, reference_rotations: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The curve's translations (scaled by the template's body height) and rotations; the references are not
        needed (the curve has every rotation)."""
        positions, rotations = curve.points
        return positions * template.body_height(), rotations


def rotation_configuration(reference: Motion, metric: Metric) -> RotationConfiguration:
    """The rotations geometry of ``reference``'s skeleton under ``metric``."""
    skeleton = reference.skeleton
    names = skeleton.joint_names
    positions, rotations = skeleton.position_joints, skeleton.rotation_joints
    joints = [names[j] for j in positions] + [names[j] for j in rotations]
    translation = [True] * len(positions) + [False] * len(rotations)
    weights = factor_weights(skeleton, metric, joints, translation)
    carriers = set(body_root(reference))
    heading = np.array([j in carriers for j in positions] + [j in carriers for j in rotations], dtype=bool)
    space = ProductSpace(
        (Euclidean(len(positions)), Rotations(len(rotations))),
        tuple(f"{names[j]} position" for j in positions) + tuple(names[j] for j in rotations),
    )
    return RotationConfiguration(skeleton, metric, space, weights, tuple(joints), heading, reference.up_axis())
