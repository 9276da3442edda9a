"""Time alignment: retime one motion onto another's frames by the optimal elastic warp.

Public names: Alignment, align.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .bvh import as_motion
from .comparison import compare_srvs, prepare_pair
from .configuration import Configuration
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
        The moving motion on the reference's frames and frame time, with the moving motion's own skeleton and
        channel orders: its own raw channels resampled at the warp (rotations on the geodesic between frames),
        whatever the geometry the warp was found in.
    frames_of_moving : ndarray, shape (reference frames,)
        For each reference frame, the fractional frame of the moving motion shown there.
    warp : Warp
        The warp phi on [0, 1] (reference parameter to moving parameter).
    before, after : float
        The distance without warping (d_P) and with the warp (d_S, moving warped onto reference).
    reference, moving : Motion
        The inputs.
    configuration : Configuration
    """

    motion: Motion
    frames_of_moving: np.ndarray
    warp: Warp
    before: float
    after: float
    reference: Motion
    moving: Motion
    configuration: Configuration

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
            "settings": self.configuration.describe(),
        }


def align(reference: Motion | str | Path, moving: Motion | str | Path, metric: Metric | None = None) -> Alignment:
    """Retime ``moving`` onto ``reference``'s frame grid and frame time by the optimal elastic warp.

    ``reference`` and ``moving`` are Motions or BVH paths; ``metric`` (default ``Metric()``) says how the warp
    is found. Returns an :class:`Alignment`: the retimed motion, the warp and the distance before and after.

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:300]
    >>> aligned = mocapshape.align(walk, walk[::2])
    >>> aligned.motion.frame_count == walk.frame_count and aligned.after <= aligned.before
    True
    """
    reference, moving = as_motion(reference), as_motion(moving)
    first, second = prepare_pair(reference, moving, metric)
    configuration = first.configuration
    comparison = compare_srvs(
        first.q,
        second.q,
        configuration.diagonal,
        configuration.metric,
        heading=configuration.heading,
        anchors=(first.anchors, second.anchors),
        both_directions=False,
    )
    warp = comparison.forward.warp
    frames_of_moving = warp(np.arange(reference.frame_count) / (reference.frame_count - 1)) * (moving.frame_count - 1)
    aligned = moving.sample(frames_of_moving, frame_time=reference.frame_time)
    return Alignment(
        aligned,
        frames_of_moving,
        warp,
        comparison.unaligned,
        comparison.forward.distance,
        reference,
        moving,
        configuration,
    )
