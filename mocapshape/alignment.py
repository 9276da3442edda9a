"""Time alignment: retime one motion onto another's frames by the optimal elastic warp.

Public names: Alignment, align.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .bvh import as_motion
from .comparison import JointMap, compare_prepared, prepare_pair
from .configuration import Configuration
from .correspondence import Matching, in_layout
from .elastic import Warp
from .metric import Metric
from .motion import Motion
from .output import REPORT_VERSION


@dataclass(frozen=True)
class Alignment:
    """``moving`` retimed onto ``reference`` (:func:`align`).

    Attributes
    ----------
    motion : Motion
        The moving motion on the reference's frames and frame time: its own raw channels resampled at the warp
        (rotations on the geodesic between frames), whatever the geometry the warp was found in, written in the
        reference's layout (:func:`~mocapshape.correspondence.in_layout`; unchanged when both share a skeleton),
        or in its own with ``common_joints``. It is not turned by the heading angle.
    frames_of_moving : ndarray, shape (reference frames,)
        For each reference frame, the fractional frame of the moving motion shown there.
    warp : Warp
        The warp phi on [0, 1] (reference parameter to moving parameter).
    before, after : float
        The distance without warping (d_P) and with the warp (d_S, moving warped onto reference).
    reference, moving : Motion
        The inputs.
    configuration : Configuration
    angle : float
        With a free heading, the rotation (radians, about the up axis) that turns the moving motion onto the
        reference.
    fallback : bool
        The identity warp was cheaper than every grid path.
    matching : Matching
        How the moving motion's joints were matched to the reference's.
    """

    motion: Motion
    frames_of_moving: np.ndarray
    warp: Warp
    before: float
    after: float
    reference: Motion
    moving: Motion
    configuration: Configuration
    angle: float = 0.0
    fallback: bool = False
    matching: Matching = field(default_factory=Matching)

    def report(self) -> dict[str, Any]:
        """JSON-ready description: the warp per reference frame and the distances before and after."""
        return {
            "version": REPORT_VERSION,
            "reference": self.reference.source,
            "moving": self.moving.source,
            "reference_frames": self.reference.frame_count,
            "moving_frames": self.moving.frame_count,
            "frames_of_moving": self.frames_of_moving.tolist(),
            "distance_before": self.before,
            "distance_after": self.after,
            "heading_angle_degrees": float(np.degrees(self.angle)),
            "fallback": self.fallback,
            "joints": self.matching.report(),
            "settings": self.configuration.describe(),
        }


def align(
    reference: Motion | str | Path,
    moving: Motion | str | Path,
    metric: Metric | None = None,
    *,
    joint_map: JointMap = None,
    common_joints: bool = False,
) -> Alignment:
    """Retime ``moving`` onto ``reference``'s frame grid and frame time by the optimal elastic warp.

    ``reference`` and ``moving`` are Motions or BVH paths; ``metric`` (default ``Metric()``) says how the warp
    is found; ``joint_map`` and ``common_joints`` say how their joints correspond (see :func:`distance`). Returns
    an :class:`Alignment`: the retimed motion, the warp and the distance before and after.

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:300]
    >>> aligned = mocapshape.align(walk, walk[::2])
    >>> aligned.motion.frame_count == walk.frame_count and aligned.after <= aligned.before
    True
    """
    reference, moving = as_motion(reference), as_motion(moving)
    first, second, matching = prepare_pair(reference, moving, metric, joint_map=joint_map, common_joints=common_joints)
    configuration = first.configuration
    comparison = compare_prepared(first, second)
    warp = comparison.forward.warp
    frames_of_moving = warp(np.arange(reference.frame_count) / (reference.frame_count - 1)) * (moving.frame_count - 1)
    if common_joints:  # the moving motion keeps its own skeleton (the reference's has joints it lacks)
        aligned = moving.sample(frames_of_moving, frame_time=reference.frame_time)
    else:  # in the reference's layout, read through the correspondence
        aligned = in_layout(second.motion.sample(frames_of_moving, frame_time=reference.frame_time), reference)
    return Alignment(
        aligned,
        frames_of_moving,
        warp,
        comparison.unaligned,
        comparison.forward.distance,
        reference,
        moving,
        configuration,
        comparison.angle,
        comparison.forward.fallback,
        matching,
    )
