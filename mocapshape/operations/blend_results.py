"""What a blend gives back: each blend with its plan, a series of them, and their JSON report.

Frames in reports are file frames (landmarks); feet are measured as :func:`~mocapshape.feet.footskate.measure_feet`
does, an output against its inputs' floors interpolated by the fraction.

Public names: BlendResult, BlendSeries, blend_report, blend_pose_report.
"""

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import MotionDataError
from ..feet.correction import Footplants
from ..feet.footskate import measure_feet
from ..feet.landmarks import landmark_rows
from ..io.output import REPORT_VERSION
from ..model.motion import Motion
from .blend_plan import BlendPlan
from .pose import nearest_frames, pose_report
from .transitions import Fraction, Transition, WeightCurve


@dataclass(frozen=True, eq=False)
class BlendResult:
    """One blend of a plan (:func:`blend_with_plan`).

    Attributes
    ----------
    motion : Motion
    fraction : float, ndarray, Transition or WeightCurve
    footplants : Footplants or None
        What footplant enforcement did (None when it was off or the skeleton has no feet).
    floor : ndarray, shape (frames,)
        The blend's floor (file units along the up axis): the inputs' floors, interpolated by the fraction.
    fractions : ndarray, shape (frames,)
        The fraction at each frame.
    first_frames, second_frames : ndarray, shape (frames,)
        The (fractional) frames of the first and second motion each frame is made from (through the warp).
    plan : BlendPlan or None
        The plan it was made from (its inputs, warp, landmarks and settings, for the report).
    warnings : tuple of str
        What the caller should hear about (a transition that the blend ends before).
    """

    motion: Motion
    fraction: Fraction
    footplants: Footplants | None
    floor: np.ndarray
    fractions: np.ndarray = field(default_factory=lambda: np.zeros(0))
    first_frames: np.ndarray = field(default_factory=lambda: np.zeros(0))
    second_frames: np.ndarray = field(default_factory=lambda: np.zeros(0))
    plan: BlendPlan | None = None
    warnings: tuple[str, ...] = ()

    def to_dict(self, output: str | None = None) -> dict[str, Any]:
        """JSON-ready report of this blend (:func:`blend_report`), ``output`` naming where it was written."""
        if self.plan is None:
            return self.entry(output)
        return blend_report(self.plan, [self], [output] if output is not None else None)

    def entry(self, output: str | None = None) -> dict[str, Any]:
        """JSON-ready entry of a blend report: its output's name, the fraction, frames and frame time, the foot
        quality against the interpolated floor, what footplant enforcement did and, with its plan, the pose change
        against the input frames each frame comes from."""
        fraction = self.fraction
        if isinstance(fraction, float):
            described: Any = fraction
        elif isinstance(fraction, (Transition, WeightCurve)):
            described = fraction.to_dict()
        else:
            described = {"samples": np.asarray(fraction).tolist()}
        return {
            "output": output,
            "fraction": described,
            "frames": self.motion.frame_count,
            "frame_time": self.motion.frame_time,
            "feet": _feet(self.motion, self.floor),
            "footplants": self.footplants.to_dict() if self.footplants is not None else None,
            **(blend_pose_report(self, self.plan.first.motion, self.plan.second.motion) if self.plan else {}),
        }

    def __repr__(self) -> str:
        fraction = self.fraction if isinstance(self.fraction, float) else type(self.fraction).__name__
        return f"BlendResult({self.motion.frame_count} frames at {self.motion.fps:.6g} fps, fraction={fraction})"


def blend_pose_report(result: BlendResult, first: Motion, second: Motion) -> dict[str, Any]:
    """Pose change of a blend against the frames of each input (``first``, ``second``: the plan's, the second in
    the first's layout and heading) it is made from (nearest, through the warp), and the knee and elbow flexion
    ranges of the blend and of both inputs (:func:`.pose.pose_report`)."""
    if not len(result.first_frames):
        return {}
    sources = {
        "first": nearest_frames(first, result.first_frames),
        "second": nearest_frames(second, result.second_frames),
    }
    return pose_report(result.motion, sources)


def _feet(motion: Motion, floor: Any = None) -> dict[str, Any] | None:
    """The foot quality of ``motion`` (:func:`~mocapshape.feet.footskate.measure_feet`), None without feet."""
    try:
        return measure_feet(motion, floor).to_dict()
    except MotionDataError:
        return None


def blend_report(plan: BlendPlan, results: list[BlendResult], outputs: list[str] | None = None) -> dict[str, Any]:
    """JSON-ready report of blends of one plan: landmarks and their residuals, the inputs' and each output's foot
    quality (:func:`~mocapshape.feet.footskate.measure_feet`; outputs against their interpolated floor) and what
    footplant enforcement did."""
    first, second = plan.first.motion, plan.second.motion
    entries = [result.entry(outputs[k] if outputs else None) for k, result in enumerate(results)]
    first_frames = first.first_frame, second.first_frame
    return {
        "version": REPORT_VERSION,
        "first": first.source,
        "second": second.source,
        "settings": plan.first.configuration.to_dict(),
        "landmarks": landmark_rows(plan.landmarks, plan.residuals, first_frames),
        "landmark_units": "frames of the first and second motion; residual in frames of the second",
        "inputs": {"first": _feet(first), "second": _feet(second)},
        "blends": entries,
        "feet_definitions": "contact: a foot's lowest point within 2.5 % of body height of the floor; sliding: in "
        "contact and faster than 0.1 body heights/s horizontally; penetration: depth below the floor; outputs are "
        "measured against their inputs' floors interpolated by the fraction",
    }


@dataclass(frozen=True, eq=False)
class BlendSeries:
    """Blends of two motions at several fractions, sharing one plan (:func:`blend_series`); a sequence of
    :class:`BlendResult`.

    Attributes
    ----------
    plan : BlendPlan
    results : tuple of BlendResult
    """

    plan: BlendPlan
    results: tuple[BlendResult, ...]

    @property
    def motions(self) -> list[Motion]:
        return [result.motion for result in self.results]

    @property
    def warnings(self) -> list[str]:
        return [warning for result in self.results for warning in result.warnings]

    def to_dict(self, outputs: Sequence[str] | None = None) -> dict[str, Any]:
        """JSON-ready report of every blend (:func:`blend_report`), ``outputs`` naming where each was written."""
        return blend_report(self.plan, list(self.results), list(outputs) if outputs is not None else None)

    def __len__(self) -> int:
        return len(self.results)

    def __iter__(self) -> Iterator[BlendResult]:
        return iter(self.results)

    def __getitem__(self, index: int) -> BlendResult:
        return self.results[index]

    def __repr__(self) -> str:
        return f"BlendSeries({len(self.results)} blends of {self.plan.first.motion.source!r} and " + (
            f"{self.plan.second.motion.source!r})"
        )
