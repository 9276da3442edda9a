"""Time alignment: retime one motion onto another's frames by the optimal elastic warp.

Public names: Alignment, align.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Unpack

import numpy as np

from ..elastic import Warp
from ..errors import ArgumentError
from ..feet.correction import Footplants
from ..feet.landmarks import Landmark, landmark_parameters, landmark_rows, residuals, resolve_landmarks
from ..feet.retimed import source_footplants
from ..io.bvh import as_motion
from ..io.output import REPORT_VERSION
from ..model.configuration import Configuration
from ..model.correspondence import Matching, in_layout
from ..model.metric import Metric
from ..model.motion import Motion
from .comparison import PairOptions, compare_prepared, pair_options, prepare_pair
from .pose import nearest_frames, pose_report
from .windows import Window, compare_prepared_matched


@dataclass(frozen=True)
class Alignment:
    """``moving`` retimed onto ``reference`` (:func:`align`).

    Attributes
    ----------
    motion : Motion
        The moving motion on the reference's frames and frame time: its own raw channels resampled at the warp
        (rotations on the geodesic between frames), whatever the geometry the warp was found in, written in the
        reference's layout (:func:`~mocapshape.model.correspondence.in_layout`; unchanged when both share a skeleton),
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
    landmarks : tuple of Landmark
        The frame pairs (reference, moving) the warp passes through.
    residuals : tuple of float
        Per landmark, the moving frame the warp shows at its reference frame minus its moving frame.
    footplants : Footplants or None
        What footplant enforcement did, when asked.
    shown : Motion or None
        The moving motion in the output's joint layout (what was retimed).
    window : Window or None
        With window matching, the window of the longer motion matched: of the moving motion, retimed onto all of
        the reference's frames; or of the reference, whose frames in it are the output's
        (``reference_frames``).
    reference_frames : ndarray or None, shape (output frames,)
        The reference frames the output stands on (all of them unless the window is the reference's).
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
    landmarks: tuple[Landmark, ...] = ()
    residuals: tuple[float, ...] = ()
    footplants: Footplants | None = None
    shown: Motion | None = None
    window: Window | None = None
    reference_frames: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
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
            "joints": self.matching.to_dict(),
            "settings": self.configuration.to_dict(),
            "landmarks": landmark_rows(self.landmarks, self.residuals, self._first_frames),
            "landmark_units": "file frames of reference (first) and moving (second); residual in frames of moving",
            "footplants": self.footplants.to_dict() if self.footplants is not None else None,
            "window": self.window.to_dict(self._first_frames[self.window.axis]) if self.window is not None else None,
            "output_reference_frames": None if self.reference_frames is None else self.reference_frames.tolist(),
            **self._pose(),
        }

    report = to_dict  # the former name

    @property
    def _first_frames(self) -> tuple[int, int]:
        """The file frames of the reference's and the moving motion's frame 0."""
        return self.reference.first_frame, self.moving.first_frame

    def __repr__(self) -> str:
        return (
            f"Alignment({self.moving.source!r} onto {self.reference.source!r}: {self.motion.frame_count} frames, "
            f"distance {self.before:.6g} -> {self.after:.6g})"
        )

    def _pose(self) -> dict[str, Any]:
        """Pose change against the moving frames each output frame shows (nearest), and flexion ranges."""
        if self.shown is None:
            return {}
        report = pose_report(self.motion, {"moving": nearest_frames(self.shown, self.frames_of_moving)})
        return {"pose_change": report["pose_change"]["moving"], "flexion_degrees": report["flexion_degrees"]}


def align(
    reference: Motion | str | Path,
    moving: Motion | str | Path,
    metric: Metric | None = None,
    *,
    footplants: bool = False,
    **options: Unpack[PairOptions],
) -> Alignment:
    """Retime ``moving`` onto ``reference``'s frame grid and frame time by the optimal elastic warp.

    ``reference`` and ``moving`` are Motions or BVH paths; ``metric`` (default ``Metric()``) says how the warp
    is found; the keywords ``joint_map`` and ``common_joints`` (:class:`~.comparison.PairOptions`, as in
    :func:`~.comparison.distance`) say how their joints correspond.
    ``landmarks`` ("contacts", or (reference frame, moving frame) pairs) pin the warp
    (:mod:`mocapshape.feet.landmarks`).
    ``footplants`` holds the moving motion's planted feet still in the retimed motion
    (:mod:`mocapshape.feet.footplant`),
    its plants carried through the warp. Returns an :class:`Alignment`: the retimed motion, the warp and the
    distance before and after. ``match="window"`` (or "auto" where one lasts more than 1.5 times the other) matches
    the shorter motion with its best window of the longer (:mod:`~mocapshape.operations.windows`): a window of the
    moving motion is retimed onto all the reference's frames; a window of the reference gives an output on the
    reference's frames inside it.

    Examples
    --------
    >>> import mocapshape
    >>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:300]
    >>> aligned = mocapshape.align(walk, walk[::2])
    >>> aligned.motion.frame_count == walk.frame_count and aligned.after <= aligned.before
    True
    """
    joint_map, common_joints, landmarks, match = pair_options(options)
    reference, moving = as_motion(reference), as_motion(moving)
    first, second, matching = prepare_pair(reference, moving, metric, joint_map=joint_map, common_joints=common_joints)
    configuration = first.configuration
    frames = reference.frame_count, moving.frame_count
    marks = resolve_landmarks(landmarks, reference, moving)
    window, on = None, None
    if match != "whole":
        if marks:
            raise ArgumentError("landmarks pin the whole warp: use them with match='whole'")
        comparison, window = compare_prepared_matched(first, second, match)
    else:
        comparison = compare_prepared(first, second, landmarks=landmark_parameters(marks, *frames))
    warp = comparison.forward.warp
    theta = np.arange(reference.frame_count) / (reference.frame_count - 1)
    if window is not None and window.axis == 0:  # the reference's frames inside its window
        low, high = window.frames()
        on = np.arange(math.ceil(low - 1e-9), math.floor(high + 1e-9) + 1)
        theta = on / (reference.frame_count - 1)
    frames_of_moving = warp(theta) * (moving.frame_count - 1)
    if common_joints:  # the moving motion keeps its own skeleton (the reference's has joints it lacks)
        shown = moving
    else:  # in the reference's layout, read through the correspondence
        shown = in_layout(second.motion, reference)
    aligned = shown.sample(frames_of_moving, frame_time=reference.frame_time)
    enforced = _retimed_footplants(aligned, shown, frames_of_moving) if footplants else None
    return Alignment(
        enforced.motion if enforced is not None else aligned,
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
        tuple(marks),
        tuple(residuals(warp, marks, *frames)),
        enforced,
        shown=shown,
        window=window,
        reference_frames=on,
    )


def _retimed_footplants(aligned: Motion, moving: Motion, frames_of_moving: np.ndarray) -> Footplants | None:
    """Footplants on ``aligned`` from ``moving``'s own plants and lifts, shown at ``frames_of_moving`` (None when
    the skeleton has no feet)."""
    return source_footplants(aligned, moving, frames_of_moving, pitch=False)
