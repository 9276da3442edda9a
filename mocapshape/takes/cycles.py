"""The cycles of a take: gait cycles from the feet, or repetitions by elastic self-similarity.

With foot contacts (:func:`~mocapshape.feet.contacts.detect_contacts`) a gait cycle runs from a footstrike of one
foot to that foot's next footstrike: frames ``[strike_k, strike_k+1)``, so consecutive cycles tile the take between
its first and last footstrike and each cycle's last frame leads into the next one's first. A contact lasting longer
than ``MAX_CYCLE_SECONDS`` between two footstrikes (the performer stood still) ends the run of cycles: that span is
no cycle. By default the cycles are those of the foot with more of them (ties: the first foot); ``foot="both"``
lists both feet's, each marked with its foot.

Without contacts (no legs, or fewer than two footstrikes of either foot), the repetitions of the take by elastic
self-similarity: the repetition of least seam cost (:func:`~mocapshape.operations.looping.find_loop_window`'s
self-similarity, one period long) is searched in the take itself (:func:`~mocapshape.takes.search`, windows from
0.75 to 1.33 times its length, at most a tenth of it shared between two), and every match whose elastic distance is
within ``REPEAT_FACTOR`` times the median match's is a cycle, in time order.

Quality, per cycle: the seam cost (degrees) between its first frame and the frame after its last (the pose and
angular-velocity gap of :func:`~mocapshape.operations.looping.seam_cost`): how nearly the cycle comes back to where
it began, so how cleanly it repeats or loops. Repetitions also carry their elastic distance to the reference one.

Public names: Cycle, Cycles, cycles, FEET, MAX_CYCLE_SECONDS, REPEAT_FACTOR.
"""

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ArgumentError, MotionDataError
from ..feet.contacts import detect_contacts
from ..io.bvh import as_motion
from ..model.metric import Metric
from ..model.motion import Motion
from ..operations.looping import _SeamCosts, find_loop_window

FEET = ("auto", "left", "right", "both")
MAX_CYCLE_SECONDS = 3.0  # a gait cycle is at most this long (a slow walk's is about 1.5 s)
REPEAT_FACTOR = 2.0  # a self-similar match is a repetition when its distance is within this times the median's
REPEAT_BOUNDS = (0.75, 4.0 / 3.0)  # repetition lengths searched, in periods


@dataclass(frozen=True)
class Cycle:
    """One cycle: frames ``start:stop`` of the motion (stop exclusive: the next cycle's first frame).

    Attributes
    ----------
    start, stop : int
        Frames of the motion searched (add its ``first_frame`` for file frames).
    foot : str or None
        The foot whose footstrikes bound it (contacts), else None.
    seam_degrees : float
        The quality figure: the seam cost between frame ``start`` and frame ``stop`` (or the last frame), degrees.
    distance : float or None
        Repetitions: the elastic distance to the reference repetition.
    """

    start: int
    stop: int
    foot: str | None
    seam_degrees: float
    distance: float | None = None


@dataclass(frozen=True, eq=False)
class Cycles:
    """The cycles of a motion (:func:`cycles`), in time order.

    Attributes
    ----------
    cycles : tuple of Cycle
    method : str
        "contacts" (gait cycles), "self-similarity" (repetitions) or "none" (nothing cyclic found).
    reason : str
        One line: how they were found.
    frame_time : float
    first_frame : int
        The file frame of the motion's frame 0; reports give file frames.
    frame_count : int
    source : str or None
    footstrikes : dict of str to list of int
        Each foot's footstrikes (frames of the motion), contacts only.
    """

    cycles: tuple[Cycle, ...]
    method: str
    reason: str
    frame_time: float
    first_frame: int
    frame_count: int
    source: str | None = None
    footstrikes: dict[str, list[int]] | None = None

    def __len__(self) -> int:
        return len(self.cycles)

    def rows(self) -> list[dict[str, Any]]:
        """One dict per cycle: index, foot, file frames (start, stop exclusive), seconds of the file, duration,
        seam cost in degrees, distance (repetitions)."""
        first, step = self.first_frame, self.frame_time
        return [
            {
                "cycle": k,
                "foot": cycle.foot,
                "start_frame": cycle.start + first,
                "stop_frame": cycle.stop + first,
                "start_seconds": (cycle.start + first) * step,
                "stop_seconds": (cycle.stop + first) * step,
                "seconds": (cycle.stop - cycle.start) * step,
                "seam_degrees": cycle.seam_degrees,
                "distance": cycle.distance,
            }
            for k, cycle in enumerate(self.cycles)
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the method, why, units, the cycles (:meth:`rows`) and the footstrikes in file frames."""
        strikes = {side: [f + self.first_frame for f in frames] for side, frames in (self.footstrikes or {}).items()}
        return {
            "file": self.source,
            "method": self.method,
            "reason": self.reason,
            "frames": self.frame_count,
            "first_frame": self.first_frame,
            "frame_time": self.frame_time,
            "units": "0-based file frames, cycles [start, stop); seconds of the file (file frame x frame time); "
            "seam cost in degrees (pose and angular-velocity gap between a cycle's first frame and the next "
            "cycle's)",
            "cycles": self.rows(),
            "footstrikes": strikes,
        }

    def to_csv(self) -> str:
        """One row per cycle, the columns of :meth:`rows`."""
        rows = self.rows()
        header = ["cycle", "foot", "start_frame", "stop_frame", "start_seconds", "stop_seconds", "seconds"]
        header += ["seam_degrees", "distance"]
        lines = [",".join(header)]
        for row in rows:
            lines.append(",".join("" if row[k] is None else repr(row[k]) if isinstance(row[k], float) else str(row[k])
                                  for k in header))  # fmt: skip
        return "\n".join(lines) + "\n"

    def motions(self, motion: Motion) -> list[Motion]:
        """Each cycle cut from ``motion`` (the motion they were found in), as its own motion."""
        return [motion.frames(cycle.start, cycle.stop) for cycle in self.cycles]

    def __repr__(self) -> str:
        return f"Cycles({self.source!r}: {len(self.cycles)} cycles by {self.method}, {self.frame_count} frames)"


def _seams(costs: _SeamCosts, starts: list[int], stops: list[int], frames: int) -> list[float]:
    """Seam cost (degrees) from each start to its stop (the last frame where the stop is past the end)."""
    if not starts:
        return []
    values = costs.matrix(np.array(starts), np.minimum(np.array(stops), frames - 1))
    return [float(np.degrees(values[k, k])) for k in range(len(starts))]


def _gait_cycles(motion: Motion, foot: str, costs: _SeamCosts) -> Cycles | None:
    """Footstrike-to-footstrike cycles of the chosen foot (or both), or None where no foot has two footstrikes."""
    try:
        found = detect_contacts(motion)
    except MotionDataError:
        return None
    longest = MAX_CYCLE_SECONDS / motion.frame_time
    per_foot: dict[str, list[tuple[int, int]]] = {}
    strikes: dict[str, list[int]] = {}
    for feet in found.feet:
        frames = [int(f) for f in feet.footstrikes]
        strikes[feet.leg.side] = frames
        per_foot[feet.leg.side] = [(a, b) for a, b in zip(frames[:-1], frames[1:]) if b - a <= longest]
    if not any(per_foot.values()):
        return None
    sides = list(per_foot)
    if foot == "both":
        chosen = sides
    elif foot == "auto":
        chosen = [max(sides, key=lambda side: (len(per_foot[side]), -sides.index(side)))]
    elif foot in per_foot:
        chosen = [foot]
    else:
        raise ArgumentError(f"no foot {foot!r} in {motion.source}: its feet are {', '.join(sides)}")
    spans = sorted((a, b, side) for side in chosen for a, b in per_foot[side])
    seams = _seams(costs, [a for a, _, _ in spans], [b for _, b, _ in spans], motion.frame_count)
    cycles = tuple(Cycle(a, b, side, seam) for (a, b, side), seam in zip(spans, seams))
    which = " and ".join(chosen) if len(chosen) > 1 else f"the {chosen[0]}"
    return Cycles(
        cycles,
        "contacts",
        f"gait cycles from footstrike to footstrike of {which} foot{'s' if len(chosen) > 1 else ''}",
        motion.frame_time,
        motion.first_frame,
        motion.frame_count,
        motion.source,
        strikes,
    )


def _repetitions(motion: Motion, costs: _SeamCosts, metric: Metric | None) -> Cycles | None:
    """Repetitions by elastic self-similarity (see the module docstring), or None where the take has none."""
    from .engine import search

    window = find_loop_window(motion)
    if window.method != "self-similarity":
        return None
    reference = motion.frames(window.start, window.stop)
    period = (window.stop - window.start) * motion.frame_time
    most = max(1, math.floor(motion.duration / (REPEAT_BOUNDS[0] * period)))
    matches = search(
        reference,
        [motion],
        k=most,
        metric=metric,
        min_length=REPEAT_BOUNDS[0] * period,
        max_length=REPEAT_BOUNDS[1] * period,
    )
    if not matches:
        return None
    typical = float(np.median([m.distance for m in matches]))
    kept = sorted((m for m in matches if m.distance <= REPEAT_FACTOR * typical), key=lambda m: m.start_frame)
    first = motion.first_frame
    spans = [(m.start_frame - first, m.stop_frame - first, m.distance) for m in kept]
    seams = _seams(costs, [a for a, _, _ in spans], [b for _, b, _ in spans], motion.frame_count)
    cycles = tuple(Cycle(a, b, None, seam, d) for (a, b, d), seam in zip(spans, seams))
    return Cycles(
        cycles,
        "self-similarity",
        f"no gait cycles from the feet; repetitions of a {period:.2f} s period found by elastic search of the take "
        f"for its own repetition of least seam cost (distance within {REPEAT_FACTOR:g} x the median match's)",
        motion.frame_time,
        first,
        motion.frame_count,
        motion.source,
    )


def cycles(motion: Motion | str, *, foot: str = "auto", metric: Metric | None = None) -> Cycles:
    """The cycles of a take: gait cycles from its footstrikes, else repetitions by self-similarity.

    Parameters
    ----------
    motion : Motion or path
    foot : {"auto", "left", "right", "both"}
        Whose footstrikes bound the gait cycles: the foot with more cycles, one foot, or both (each cycle names
        its foot).
    metric : Metric, optional
        The metric of the self-similarity search (default ``Metric()``).

    Returns
    -------
    Cycles
        In time order; ``method`` says how they were found ("none" with no cycles where nothing repeats).
    """
    if foot not in FEET:
        raise ArgumentError(f"foot must be one of {', '.join(FEET)}, got {foot!r}")
    motion = as_motion(motion)
    if motion.frame_count < 8 or motion.rotations().shape[1] == 0:
        reason = "too short to search for a cycle" if motion.frame_count < 8 else "no rotations to compare"
        return Cycles((), "none", reason, motion.frame_time, motion.first_frame, motion.frame_count, motion.source)
    costs = _SeamCosts(motion)
    found = _gait_cycles(motion, foot, costs)
    if found is None and foot in ("left", "right"):
        raise MotionDataError(f"{motion.source}: no gait cycles of the {foot} foot (fewer than two footstrikes)")
    found = found or _repetitions(motion, costs, metric)
    if found is None:
        reason = "no gait cycle from the feet and no repetition by self-similarity"
        return Cycles((), "none", reason, motion.frame_time, motion.first_frame, motion.frame_count, motion.source)
    return found
