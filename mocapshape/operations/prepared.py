"""Motions made ready for comparison: the configuration for a metric, and each motion's analysis curve and SRV.

A motion is prepared once per run (:func:`prepare`) and reused for every pair it is in: its raw curve on the
configuration space, its analysis curve (low-pass filtered on the group and resampled to the metric's analysis
rate, :mod:`mocapshape.geometry.smoothing`) and the SRV of that analysis curve. Distances and warps use the SRV; blends,
loops and retimed outputs use the raw curve, so they keep the capture's detail.

Public names: GEOMETRIES, configuration_for, PreparedMotion, prepare.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, MotionDataError, located
from ..geometry.manifold import Curve
from ..geometry.smoothing import analysis_curve
from ..geometry.srv import srv_nodes
from ..model.bone_directions import direction_configuration
from ..model.configuration import Configuration
from ..model.joint_rotations import rotation_configuration
from ..model.metric import Metric
from ..model.motion import Motion

GEOMETRIES: dict[str, Callable[[Motion, Metric], Configuration]] = {
    "rotations": rotation_configuration,
    "directions": direction_configuration,
}  # the one map from a metric's geometry name to the factory of its Configuration


def configuration_for(reference: Motion, metric: Metric | None = None) -> Configuration:
    """The configuration space of ``reference``'s skeleton in the metric's geometry (default ``Metric()``);
    raises :class:`ArgumentError` for a geometry no factory is registered for."""
    metric = metric or Metric()
    factory = GEOMETRIES.get(metric.geometry)
    if factory is None:
        raise ArgumentError(f"no geometry {metric.geometry!r}: one of {', '.join(GEOMETRIES)}")
    return factory(reference, metric)


@dataclass(frozen=True, eq=False)
class PreparedMotion:
    """A motion's curves and SRV under one configuration.

    Attributes
    ----------
    motion : Motion
    configuration : Configuration
    raw : Curve
        The motion on the configuration space, one frame per frame of the motion.
    curve : Curve
        The analysis curve: ``raw`` filtered and resampled to the analysis rate, frames 0..N at theta = i / N.
    q : ndarray, shape (N + 1, dimension)
        The node SRV of ``curve`` (:func:`~mocapshape.geometry.srv.srv_nodes`): its values at theta_k = k / N, linear in
        between.
    anchors : ndarray, shape (k, 3)
        Time-averaged vectors that turn with the heading (the free heading's starting angle).
    """

    motion: Motion
    configuration: Configuration
    raw: Curve
    curve: Curve
    q: np.ndarray
    anchors: np.ndarray

    @property
    def diagonal(self) -> np.ndarray:
        """The inner product's diagonal, shape (dimension,)."""
        return self.configuration.diagonal


def prepare(motion: Motion, metric: Metric | None = None, configuration: Configuration | None = None) -> PreparedMotion:
    """The curves and node SRV of ``motion`` in ``configuration`` (default: the motion's own, under ``metric``)."""
    if motion.frame_count < 2:
        raise MotionDataError(f"{located(motion.source)}needs at least two frames, has {motion.frame_count}")
    configuration = configuration or configuration_for(motion, metric)
    raw = configuration.curve(motion)
    metric = configuration.metric
    curve = analysis_curve(configuration.space, raw, motion.frame_time, rate=metric.analysis_rate, cutoff=metric.cutoff)
    with np.errstate(all="ignore"):
        q = srv_nodes(curve, configuration.space, configuration.diagonal)
    if not np.all(np.isfinite(q)):
        raise MotionDataError(
            f"{located(motion.source)}position values too large to compute with (velocities overflow)"
        )
    return PreparedMotion(motion, configuration, raw, curve, q, configuration.anchors(curve))
