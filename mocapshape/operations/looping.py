"""Where a loop should be cut, and how far an operation moved a motion's poses.

A clip of a cyclic motion rarely ends in the pose it began with; closing the whole clip then spreads a large
end-to-start gap over every frame (a walk cut half a gait cycle out of phase changes the legs by tens of
degrees). :func:`find_loop_window` picks the sub-range to close instead, as motion graphs pick transition points
(Kovar, Gleicher and Pighin 2002): the window whose end frame best continues into its start frame.

Candidates. With foot contacts (:func:`~mocapshape.feet.contacts.detect_contacts`): windows from a footstrike to a
later footstrike of the same foot, any number of whole gait cycles; each end is then moved by up to
``REFINE_SECONDS`` to the frames of least seam cost (footstrikes are found to a frame or two, and a foot's own
cycle may not be the body's best phase match). Without contacts (or fewer than two footstrikes of one foot): the
repetitions of the motion by self-similarity, pairs of frames at least one period apart (the period: the lag with
the least mean seam cost) whose seam cost is a local minimum. Without either, the whole clip.

Seam cost of a window [a, b] (b the frame the loop's last frame leads into, i.e. the one that becomes frame a): on
the joint rotations of the analysis curve (the rotations low-passed on SO(3) at ``CUTOFF_HZ``, docs/METHOD.md
section 7), ``sqrt(pose^2 + (TAU * velocity)^2)`` with ``pose`` the RMS over rotation joints of the angle between the
rotations at a and b (radians) and ``velocity`` the RMS of the difference of their angular velocities (rad/s).
``TAU`` = 0.1 s weighs a velocity mismatch as the pose gap it opens in 0.1 s, the half-width of the few-frame
blend windows over which Kovar et al. compare poses.

Choice: the longest candidate whose cost is at most ``LONGEST_FACTOR`` (1.5) times the least cost, ties to the
cheaper. Why 1.5: the closing flow's pose change grows in proportion to the seam gap it spreads, and inversely
with the window's length (the per-frame velocity change is gap / length); a longer window keeps more of the capture
and repeats less often. A window of n + 1 cycles instead of n, at up to 1.5 times the gap, keeps the per-frame
change within 1.5 n / (n + 1) <= 1.5 of the best's, and for the usual n = 1 within 0.75 of it: never much worse,
usually better, at one constant for every dataset.

Public names: LoopWindow, find_loop_window, seam_cost, seam_report, LONGEST_FACTOR.
"""

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import MotionDataError
from ..feet.contacts import detect_contacts
from ..geometry import so3
from ..geometry.manifold import Curve, ProductSpace, Rotations
from ..geometry.smoothing import low_pass, sigma_seconds
from ..model.motion import Motion
from .pose import angles_degrees

CUTOFF_HZ = 6.0  # the analysis curve's low-pass (README, method notes)
TAU = 0.1  # seconds: a velocity mismatch counts as the pose gap it opens in this time
LONGEST_FACTOR = 1.5  # the longest window within this factor of the least seam cost is chosen
REFINE_SECONDS = 0.1  # each end of a contact window may move this far to a cheaper seam
MIN_PERIOD_SECONDS = 0.3  # no repetition without contacts is shorter than this
REPEAT_RATIO = 0.5  # a repetition comes back to within this share of how far it went


def _analysis_rotations(motion: Motion) -> np.ndarray:
    """Local rotations of the rotation joints (frames, joints, 3, 3), low-passed on SO(3) at ``CUTOFF_HZ``."""
    rotations = motion.rotations()
    if rotations.shape[1] == 0 or motion.frame_count < 3:
        return rotations
    space = ProductSpace((Rotations(rotations.shape[1]),), tuple(map(str, range(rotations.shape[1]))))
    return low_pass(space, Curve((rotations,)), sigma_seconds(CUTOFF_HZ) / motion.frame_time).points[0]


def _angular_velocities(rotations: np.ndarray, frame_time: float) -> np.ndarray:
    """Body angular velocities (frames, joints, 3), rad/s, central differences (one-sided at the ends)."""
    steps = so3.log(np.swapaxes(rotations[:-1], -1, -2) @ rotations[1:]) / frame_time  # (frames - 1, joints, 3)
    velocities = np.empty(rotations.shape[:2] + (3,))
    velocities[0], velocities[-1] = steps[0], steps[-1]
    velocities[1:-1] = 0.5 * (steps[:-1] + steps[1:])
    return velocities


def _quaternions(rotations: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation matrices (..., 3, 3) by way of their rotation vectors."""
    vectors = so3.log(rotations)
    angle = np.linalg.norm(vectors, axis=-1, keepdims=True)
    axis = np.divide(vectors, angle, out=np.zeros_like(vectors), where=angle > 0)
    return np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * axis], axis=-1)


class _SeamCosts:
    """Seam costs between sets of frames of one motion (see the module docstring)."""

    def __init__(self, motion: Motion):
        rotations = _analysis_rotations(motion)
        self.quaternions = _quaternions(rotations)
        self.velocities = _angular_velocities(rotations, motion.frame_time) if motion.frame_count > 1 else None
        self.joints = max(rotations.shape[1], 1)

    def matrix(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Cost (len(starts), len(ends)) of the windows [starts[i], ends[j]]."""
        dots = np.abs(np.einsum("ajk,bjk->abj", self.quaternions[starts], self.quaternions[ends]))
        angles = 2 * np.arccos(np.clip(dots, 0.0, 1.0))
        pose2 = np.sum(angles**2, axis=-1) / self.joints
        if self.velocities is None:
            return np.sqrt(pose2)
        a, b = self.velocities[starts], self.velocities[ends]
        velocity2 = (
            np.sum(a**2, axis=(1, 2))[:, None] + np.sum(b**2, axis=(1, 2))[None] - 2 * np.einsum("ajk,bjk->ab", a, b)
        ) / self.joints
        return np.sqrt(pose2 + TAU**2 * np.maximum(velocity2, 0.0))


def seam_cost(motion: Motion, start: int, end: int) -> float:
    """The seam cost (radians; see the module docstring) of closing ``motion`` from frame ``start`` to ``end``."""
    return float(_SeamCosts(motion).matrix(np.array([start]), np.array([end]))[0, 0])


@dataclass(frozen=True)
class LoopWindow:
    """The frames a loop is made of: ``motion[start:stop]``, whose last frame (``stop - 1``) is closed onto
    ``start`` (and then dropped, by default).

    Attributes
    ----------
    start, stop : int
        Frames of the motion searched (add the file frame of its frame 0 for file frames).
    method : str
        "contacts" (whole gait cycles), "self-similarity" (repetitions), "whole" (the whole clip: nothing cyclic
        found, or asked for) or "range" (the user's own window).
    cycles : int or None
        Whole gait cycles in the window (contacts only).
    foot : str or None
        The foot whose footstrikes bound it (contacts only).
    seam_cost, best_cost : float
        Seam cost of the window and the least of every candidate's (radians).
    candidates : int
    factor : float
        ``LONGEST_FACTOR``.
    reason : str
        One line: why this window.
    """

    start: int
    stop: int
    method: str
    seam_cost: float
    best_cost: float
    candidates: int = 0
    cycles: int | None = None
    foot: str | None = None
    factor: float = LONGEST_FACTOR
    reason: str = ""
    footstrikes: dict[str, list[int]] = field(default_factory=dict)

    def to_dict(self, frame_time: float, first_frame: int = 0) -> dict[str, Any]:
        """JSON-ready; frames offset by ``first_frame`` (the file frame of the motion's frame 0)."""
        return {
            "method": self.method,
            "start_frame": self.start + first_frame,
            "stop_frame": self.stop + first_frame,
            "frames": self.stop - self.start,
            "start_seconds": (self.start + first_frame) * frame_time,
            "stop_seconds": (self.stop + first_frame) * frame_time,
            "seconds": (self.stop - self.start) * frame_time,
            "cycles": self.cycles,
            "foot": self.foot,
            "seam_cost_degrees": float(np.degrees(self.seam_cost)),
            "best_seam_cost_degrees": float(np.degrees(self.best_cost)),
            "longest_factor": self.factor,
            "candidates": self.candidates,
            "reason": self.reason,
            "footstrikes": {side: [f + first_frame for f in frames] for side, frames in self.footstrikes.items()},
        }

    report = to_dict  # the former name


def _whole(motion: Motion, method: str, reason: str) -> LoopWindow:
    frames = motion.frame_count
    cost = seam_cost(motion, 0, frames - 1) if frames >= 2 else 0.0
    return LoopWindow(0, frames, method, cost, cost, 1, reason=reason)


def _choose(starts, ends, costs, factor):
    """Index of the longest candidate within ``factor`` of the least cost (ties: the cheaper)."""
    best = float(np.min(costs))
    lengths = ends - starts
    acceptable = np.flatnonzero(costs <= factor * best + 1e-12)
    return int(acceptable[np.lexsort((costs[acceptable], -lengths[acceptable]))[0]]), best


def _contact_window(motion: Motion, costs: _SeamCosts) -> LoopWindow | None:
    try:
        found = detect_contacts(motion)
    except MotionDataError:
        return None
    frames = motion.frame_count
    reach = max(1, round(REFINE_SECONDS / motion.frame_time))
    rows = []  # (start, end, cost, cycles, side)
    strikes: dict[str, list[int]] = {}
    for foot in found.feet:
        footstrikes = [int(f) for f in foot.footstrikes]
        strikes[foot.leg.side] = footstrikes
        for i, first in enumerate(footstrikes):
            near_first = np.arange(max(first - reach, 0), min(first + reach, frames - 1) + 1)
            for k in range(i + 1, len(footstrikes)):
                last = footstrikes[k]
                near_last = np.arange(max(last - reach, 0), min(last + reach, frames - 1) + 1)
                matrix = costs.matrix(near_first, near_last)
                matrix[near_first[:, None] + 2 >= near_last[None, :]] = np.inf
                a, b = np.unravel_index(int(np.argmin(matrix)), matrix.shape)
                if np.isfinite(matrix[a, b]):
                    rows.append((int(near_first[a]), int(near_last[b]), float(matrix[a, b]), k - i, foot.leg.side))
    if not rows:
        return None
    starts, ends = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    values = np.array([r[2] for r in rows])
    chosen, best = _choose(starts, ends, values, LONGEST_FACTOR)
    start, end, cost, cycles, side = rows[chosen]
    return LoopWindow(
        start,
        end + 1,
        "contacts",
        cost,
        best,
        len(rows),
        cycles,
        side,
        reason=f"{cycles} whole gait cycle{'s' if cycles > 1 else ''} of the {side} foot, the longest of "
        f"{len(rows)} whole-cycle windows with a seam cost within {LONGEST_FACTOR:g} x the least",
        footstrikes=strikes,
    )


def _repetition_window(motion: Motion, costs: _SeamCosts) -> LoopWindow | None:
    frames = motion.frame_count
    step = max(1, round(1 / (30 * motion.frame_time)))  # search on a grid of about 30 Hz
    grid = np.arange(0, frames, step)
    if len(grid) < 8:
        return None
    matrix = costs.matrix(grid, grid)
    lags = np.arange(1, len(grid) // 2 + 1)
    shortest = max(2, int(np.ceil(MIN_PERIOD_SECONDS / (step * motion.frame_time))))
    means = np.array([np.mean(np.diagonal(matrix, lag)) for lag in lags])
    usable = lags >= shortest
    if not usable.any():
        return None
    k = int(np.flatnonzero(usable)[np.argmin(means[usable])])
    period = int(lags[k])
    # a repetition: the mean seam cost at that lag is at most half of its peak at a shorter lag (the motion goes
    # away and comes back)
    if means[k] > REPEAT_RATIO * float(np.max(means[: k + 1])):
        return None
    i, j = np.triu_indices(len(grid), period)
    values = matrix[i, j]
    padded = np.pad(matrix, 1, constant_values=np.inf)
    neighbours = np.min([padded[i + 1 + di, j + 1 + dj] for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj], axis=0)
    # and so does each window: inside it the pose moves at least 1 / REPEAT_RATIO times the seam's cost away from
    # its start (a hold, similar to itself at every lag, is no repetition)
    reach = np.array([np.max(matrix[a, a : b + 1]) for a, b in zip(i, j)])
    local = (values <= neighbours) & (reach * REPEAT_RATIO >= values) & (reach > 0)
    if not local.any():
        return None
    i, j, values = i[local], j[local], values[local]
    chosen, best = _choose(grid[i], grid[j], values, LONGEST_FACTOR)
    # refine on the file's own frames around the grid points
    near_first = np.arange(max(grid[i[chosen]] - step, 0), min(grid[i[chosen]] + step, frames - 1) + 1)
    near_last = np.arange(max(grid[j[chosen]] - step, 0), min(grid[j[chosen]] + step, frames - 1) + 1)
    fine = costs.matrix(near_first, near_last)
    a, b = np.unravel_index(int(np.argmin(fine)), fine.shape)
    start, end = int(near_first[a]), int(near_last[b])
    return LoopWindow(
        start,
        end + 1,
        "self-similarity",
        float(fine[a, b]),
        best,
        len(values),
        reason=f"no gait cycles from the feet; repetitions of period {period * step * motion.frame_time:.2f} s by "
        f"self-similarity, the longest window with a seam cost within {LONGEST_FACTOR:g} x the least",
    )


def find_loop_window(motion: Motion) -> LoopWindow:
    """The sub-range of ``motion`` to close into a loop (see the module docstring).

    Returns the whole clip (``method="whole"``) when neither gait cycles nor repetitions are found.
    """
    if motion.frame_count < 8 or motion.rotations().shape[1] == 0:
        return _whole(motion, "whole", "too short to search for a cycle: the whole clip")
    costs = _SeamCosts(motion)
    window = _contact_window(motion, costs) or _repetition_window(motion, costs)
    if window is None:
        return _whole(motion, "whole", "no gait cycle or repetition found: the whole clip")
    return window


def seam_report(loop: Motion, source: Motion, *, keep_last: bool = False) -> dict[str, Any]:
    """The seam of ``loop``, made from the frames ``source`` (its input window), in degrees.

    ``gap_before``: each joint's angle between the window's last frame and its first (what closing removes).
    ``step``: the largest joint's turn when the loop plays from its last frame into its first (with ``keep_last``,
    from its last-but-one), against ``input_step_p99``, the 99th percentile over the input's frames of the largest
    joint's frame-to-frame turn: a seam within it is no larger a step than the capture's own.
    """
    rotations, looped = source.rotations(), loop.rotations()
    if rotations.shape[1] == 0 or len(looped) < 2:
        return {
            "gap_before_mean_degrees": 0.0,
            "gap_before_max_degrees": 0.0,
            "step_degrees": 0.0,
            "input_step_p99_degrees": 0.0,
        }
    before = angles_degrees(rotations[-1], rotations[0])
    seam = angles_degrees(looped[-2 if keep_last else -1], looped[0])
    steps = angles_degrees(rotations[:-1], rotations[1:]).max(axis=1)
    return {
        "gap_before_mean_degrees": float(before.mean()),
        "gap_before_max_degrees": float(before.max()),
        "step_degrees": float(seam.max()),
        "input_step_p99_degrees": float(np.percentile(steps, 99)),
    }
