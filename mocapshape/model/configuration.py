"""A skeleton's configuration space under a metric: which factors a motion is a curve on, and their weights.

Two geometries implement :class:`Configuration` (:mod:`mocapshape.model.joint_rotations`,
:mod:`mocapshape.model.bone_directions`); :func:`mocapshape.operations.prepared.configuration_for` picks one from the
metric. Every
configuration is built from a reference motion (the first of a pair or a batch): it fixes the joint layout, the up
axis and which joints carry the body (a static reference root at the origin, as in Bandai-Namco files, is skipped).

Units and conventions
- Translations are in body heights of each motion (:meth:`Motion.body_height`), so performers of different sizes
  and files in different length units compare on one scale; a factor's weight multiplies its squared norm.
- Factor weights: the metric's ``joint_weights`` by joint (others 1), ``translation_weight`` for translations, and
  0 for joints outside ``joints`` or in ``exclude``.
- ``heading_factors`` marks the factors whose algebra vectors turn when the whole motion is rotated about the up
  axis (right trivialization puts a world rotation Q on them as ``xi -> Q xi``); :mod:`mocapshape.geometry.heading`
  uses it.

Public names: Configuration, body_root, factor_weights.
"""

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import MotionDataError
from ..geometry import heading as search
from ..geometry.heading import Heading
from ..geometry.manifold import Curve, ProductSpace
from .metric import Metric
from .motion import Motion
from .skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class Configuration:
    """The factors of one skeleton's configuration space and their weights under one metric.

    Attributes
    ----------
    skeleton : Skeleton
        The layout motions are read in (the reference motion's).
    metric : Metric
    space : ProductSpace
    factor_weights : ndarray, shape (factors,)
    factor_joints : tuple of str, (factors,)
        The joint each factor belongs to (for a bone, the joint it starts at).
    heading_factors : ndarray of bool, shape (factors,)
        Factors that turn with a rotation of the whole motion about the up axis.
    up : int
        The up axis (0, 1, 2 for X, Y, Z) of the reference motion.
    """

    skeleton: Skeleton
    metric: Metric
    space: ProductSpace
    factor_weights: np.ndarray
    factor_joints: tuple[str, ...]
    heading_factors: np.ndarray
    up: int

    @property
    def diagonal(self) -> np.ndarray:
        """The inner product's diagonal, shape (dimension,)."""
        return self.space.diagonal(self.factor_weights)

    @property
    def heading(self) -> Heading:
        """The factors a heading rotation turns, and the up axis."""
        return Heading(self.heading_factors, self.up)

    @property
    def position_count(self) -> int:
        """Number of translation factors (the first family's, when it is R^3)."""
        first = self.space.families[0]
        return first.count if first.translational else 0

    @property
    def geometry(self) -> str:
        """ "rotations" or "directions"."""
        return self.metric.geometry

    def curve(self, motion: Motion) -> Curve:
        """The motion (of this layout) as a curve on the space, one frame per frame of the motion."""
        raise NotImplementedError

    def anchors(self, curve: Curve) -> np.ndarray:
        """Vectors (k, 3) that turn with the heading, averaged over the curve's frames (see :mod:`.heading`)."""
        raise NotImplementedError

    def to_motion(
        self,
        curve: Curve,
        template: Motion,
        *,
        frame_time: float | None = None,
        reference_frames: np.ndarray | None = None,
        reference_rotations: np.ndarray | None = None,
    ) -> Motion:
        """A motion of ``template``'s skeleton that has ``curve`` (Euler angles in each joint's order, continuous;
        each frame's triple nearest the template's at its reference frame).

        ``reference_frames`` (frames,) are the template's frames the new ones stand for (default: evenly spaced);
        ``reference_rotations`` (frames, rotation joints, 3, 3) give what the curve does not determine (a joint's
        twist about its bone, for bone directions); default: the template's rotations at ``reference_frames``.
        """
        if reference_frames is None:
            reference_frames = np.linspace(0, template.frame_count - 1, curve.frame_count)
        frames = np.rint(np.asarray(reference_frames, dtype=float)).astype(np.int64)
        if reference_rotations is None:
            reference_rotations = template.rotations()[frames]
        positions, rotations = self.pose(curve, template, frames, reference_rotations)
        return template.with_pose(positions, rotations, frame_time=frame_time, reference_frames=frames)

    def pose(
        self, curve: Curve, template: Motion, reference_frames: np.ndarray, reference_rotations: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Positions (frames, P, 3) in file units and local rotations (frames, R, 3, 3) of ``template``'s position
        and rotation joints for ``curve`` (see :meth:`to_motion`)."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """The metric as resolved for this skeleton, for reports."""
        metric = self.metric
        return {
            "geometry": metric.geometry,
            "heading": metric.heading,
            "analysis_rate": metric.analysis_rate,
            "cutoff": metric.cutoff,
            "filter": "Gaussian on the group (Lie algebra around each frame), -3 dB at the cutoff"
            if metric.cutoff > 0
            else "none",
            "translation_weight": metric.translation_weight,
            "translation_unit": "body heights of each motion (head-to-toe chain length)",
            "joint_weights": dict(zip(self.space.names, self.factor_weights.tolist())),
            "align": metric.align,
            "slopes": f"coprime steps (a, b), a, b <= {metric.max_step}, and the flat steps (1, 0), (0, 1)",
            "coarse_to_fine": metric.coarse_to_fine,
            "band": metric.band,
            "direction": "warp acts on the second motion; 'distance' is the forward one (the second motion warped "
            "onto the first); each pair is solved in one canonical order, so d(a, b) = d(b, a)",
            **({"heading_search": heading_search()} if metric.heading == "free" else {}),
        }

    describe = to_dict  # the former name


def heading_search() -> dict[str, Any]:
    """How the free heading is searched (:func:`mocapshape.geometry.heading.search`), for reports."""
    return {
        "candidates": search.GRID + 2,
        "method": f"global: {search.GRID} angles every {360 // search.GRID} degrees (0 among them), the identity "
        "warp's and the anchors' Procrustes angles, each alternated (DP, closed-form angle) on curves with 1/"
        f"{search.SCREEN_FACTOR} of the nodes; the best basin refined at full resolution, and angle 0 from exactly "
        f"0 where the best angle is within {np.degrees(search.NEAR_ZERO):g} degrees of it, its screened cost within "
        f"{100 * search.ZERO_MARGIN:g} % of the best, or the best warp's cost at 0 within "
        f"{100 * search.FLAT_MARGIN:g} % of its own",
    }


def factor_weights(skeleton: Skeleton, metric: Metric, factor_joints: list[str], translation: list[bool]) -> np.ndarray:
    """One weight per factor: ``translation_weight`` for translation factors, the metric's joint weight otherwise,
    0 for factors of joints not selected. Raises on unknown joint names and when nothing is left to compare."""
    known = set(skeleton.joint_names)
    for name in list(metric.weights_by_joint) + list(metric.joints or ()) + list(metric.exclude):
        if name not in known:
            raise MotionDataError(f"no joint named {name!r} in the skeleton")
    chosen = (set(metric.joints) if metric.joints else known) - set(metric.exclude)
    weights = np.array(
        [
            0.0 if joint not in chosen else metric.translation_weight if moving else metric.weight_of(joint)
            for joint, moving in zip(factor_joints, translation)
        ]
    )
    if not np.any(weights):
        raise MotionDataError("every factor has weight 0; nothing left to compare")
    return weights


def body_root(motion: Motion) -> list[int]:
    """The chain of joints from the first root down to the one that carries the body, as joint indices.

    A reference node hands the body on to its child: a joint that never turns over the motion and has exactly one
    child, which either has position channels of its own or hangs below a node that never moves (Bandai-Namco
    files have such a ``joint_Root`` on the floor, sometimes carrying the travel). The chain ends at the first
    joint that is not one.
    """
    skeleton = motion.skeleton
    positions, rotations = motion.world_transforms()
    carriers = set(skeleton.position_joints.tolist())
    chain = [int(np.flatnonzero(skeleton.parents < 0)[0])]
    while True:
        joint = chain[-1]
        children = skeleton.children(joint)
        turns = np.abs(rotations[:, joint] - rotations[:1, joint]).max() > 1e-12
        still = np.ptp(positions[:, joint], axis=0).max() <= 1e-9 * max(motion.body_height(), 1e-300)
        if turns or len(children) != 1 or not (still or children[0] in carriers):
            return chain
        chain.append(children[0])
