"""A skeleton's configuration space under a metric: which factors a motion is a curve on, and their weights.

The configuration space of a skeleton is (R^3)^P x SO(3)^J (:mod:`mocapshape.manifold`): the translation of every
joint with position channels (file length unit, replacing its OFFSET), then the local rotation of every joint with
rotation channels (joint frame to parent frame). Factor weights come from the :class:`~mocapshape.metric.Metric`:
rotation factors weigh ``metric.weight_of(joint)`` (default 1), translation factors the metric's translation
weight (default ``1 / L^2``, L the rest-pose span); joints not selected weigh 0.

A motion *prepared* under a configuration (:func:`prepare`) is its curve on the space and its SRV, computed once
and reused for every pair it is in.

Public names: Configuration, configuration_for, translation_weight, PreparedMotion, prepare.
"""

from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import MotionDataError
from .manifold import Curve, Euclidean, ProductSpace, Rotations
from .metric import Metric
from .motion import Motion
from .skeleton import Skeleton
from .srv import srv_transform


@dataclass(frozen=True, eq=False)
class Configuration:
    """The factors of one skeleton's configuration space and their weights under one metric.

    Attributes
    ----------
    skeleton : Skeleton
        The layout motions are read in (the first motion's, for a pair or a batch).
    metric : Metric
    space : ProductSpace
        Families: translations (Euclidean, one per position joint), then rotations (Rotations, one per rotation
        joint).
    factor_weights : ndarray, shape (factors,)
    """

    skeleton: Skeleton
    metric: Metric
    space: ProductSpace
    factor_weights: np.ndarray

    @property
    def diagonal(self) -> np.ndarray:
        """The inner product's diagonal, shape (dimension,)."""
        return self.space.diagonal(self.factor_weights)

    @property
    def position_count(self) -> int:
        """Number of translation factors P."""
        return len(self.skeleton.position_joints)

    def curve(self, motion: Motion) -> Curve:
        """The motion as a curve: translations (frames, P, 3) and rotations (frames, J, 3, 3)."""
        return Curve((motion.positions(), motion.rotations()))

    def pose(self, curve: Curve) -> tuple[np.ndarray, np.ndarray]:
        """Positions (frames, P, 3) and rotations (frames, J, 3, 3) of a curve, for :meth:`Motion.with_pose`."""
        return curve.points[0], curve.points[1]

    def describe(self) -> dict[str, Any]:
        """The metric as resolved for this skeleton, for reports."""
        metric = self.metric
        return {
            "translation_weight": translation_weight(self.skeleton, metric),
            "translation_weight_rule": "given"
            if metric.translation_weight is not None
            else "1/L^2, L = rest-pose span",
            "joint_weights": dict(zip(self.space.names, self.factor_weights.tolist())),
            "align": metric.align,
            "slopes": f"coprime steps (a, b), a, b <= {metric.max_step}",
            "coarse_to_fine": metric.coarse_to_fine,
            "band": metric.band,
            "direction": "warp acts on the second motion; 'distance' is the mean of both directions",
        }


def translation_weight(skeleton: Skeleton, metric: Metric) -> float:
    """The weight of translation factors: the metric's, or ``1 / L^2`` with L the rest-pose span (file units)."""
    if metric.translation_weight is not None:
        return metric.translation_weight
    return 1.0 / skeleton.characteristic_length() ** 2


def configuration_for(skeleton: Skeleton, metric: Metric | None = None) -> Configuration:
    """The configuration space of ``skeleton`` with the factor weights of ``metric`` (default ``Metric()``)."""
    metric = metric or Metric()
    names = skeleton.joint_names
    known = set(names)
    for name in list(metric.weights_by_joint) + list(metric.joints or ()) + list(metric.exclude):
        if name not in known:
            raise MotionDataError(f"no joint named {name!r} in the skeleton")
    chosen = (set(metric.joints) if metric.joints else known) - set(metric.exclude)
    translation = translation_weight(skeleton, metric)
    positions, rotations = skeleton.position_joints, skeleton.rotation_joints
    weights = [translation if names[j] in chosen else 0.0 for j in positions]
    weights += [metric.weight_of(names[j]) if names[j] in chosen else 0.0 for j in rotations]
    if not any(weights):
        raise MotionDataError("every joint has weight 0; nothing left to compare")
    space = ProductSpace(
        (Euclidean(len(positions)), Rotations(len(rotations))),
        tuple(f"{names[j]} position" for j in positions) + tuple(names[j] for j in rotations),
    )
    return Configuration(skeleton, metric, space, np.array(weights, dtype=float))


@dataclass(frozen=True, eq=False)
class PreparedMotion:
    """A motion's curve and SRV under one configuration (skeleton layout and metric).

    Attributes
    ----------
    motion : Motion
    configuration : Configuration
    curve : Curve
        The motion on the configuration space, frames 0..N at theta = i / N.
    q : ndarray, shape (N, dimension)
        Its SRV, piecewise constant on [0, 1].
    """

    motion: Motion
    configuration: Configuration
    curve: Curve
    q: np.ndarray

    @property
    def diagonal(self) -> np.ndarray:
        """The inner product's diagonal, shape (dimension,)."""
        return self.configuration.diagonal


def prepare(motion: Motion, metric: Metric | None = None, configuration: Configuration | None = None) -> PreparedMotion:
    """The curve and SRV of ``motion``, in ``configuration`` (default: the motion's own skeleton under ``metric``)."""
    if motion.frame_count < 2:
        raise MotionDataError(f"{motion.source}: needs at least two frames, has {motion.frame_count}")
    configuration = configuration or configuration_for(motion.skeleton, metric)
    curve = configuration.curve(motion)
    with np.errstate(all="ignore"):
        q = srv_transform(curve, configuration.space, configuration.diagonal)
    if not np.all(np.isfinite(q)):
        raise MotionDataError(f"{motion.source}: position values too large to compute with (velocities overflow)")
    return PreparedMotion(motion, configuration, curve, q)
