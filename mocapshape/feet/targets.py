"""What a footplant correction follows (:mod:`.footplant`): an input's own foot motion carried through the time map
of an operation, and its weighted mixes.

Frames are fractional input frames (linear between frames); steps and heights are in file units, heights along the
up axis, and time in seconds.

Public names: FootTarget, carried_target, sampled_points, signed_seconds.
"""

from dataclasses import dataclass

import numpy as np

from ..model.motion import Motion
from .contacts import FootContacts


def sampled_points(motion: Motion, frames: np.ndarray) -> np.ndarray:
    """World positions of every point (joints, then End Sites) at fractional ``frames`` (n,), shape (n, points, 3),
    linear between frames."""
    points = motion.world_positions()
    position = np.clip(np.asarray(frames, dtype=float), 0.0, motion.frame_count - 1)
    low = np.minimum(np.floor(position).astype(np.int64), motion.frame_count - 1)
    high = np.minimum(low + 1, motion.frame_count - 1)
    t = (position - low)[:, None, None]
    return (1 - t) * points[low] + t * points[high]


def signed_seconds(inside: np.ndarray, frame_time: float) -> np.ndarray:
    """A plant's signed time (seconds, positive inside) from each frame to the nearest boundary of ``inside``
    (frames,); a boundary sits midway between two frames that differ."""
    frames = np.arange(len(inside), dtype=float)
    change = np.flatnonzero(inside[1:] != inside[:-1])
    if not len(change):
        return np.where(inside, 1.0, -1.0) * (len(inside) + 1.0) * frame_time
    boundaries = change + 0.5
    k = np.clip(np.searchsorted(boundaries, frames), 0, len(boundaries) - 1)
    nearest = np.minimum(np.abs(frames - boundaries[k]), np.abs(frames - boundaries[np.maximum(k - 1, 0)]))
    return np.where(inside, nearest, -nearest) * frame_time


@dataclass(frozen=True)
class FootTarget:
    """What a foot's correction follows (:func:`carried_target`): per output frame, the horizontal step of each
    of the input's foot points while the input's foot is planted (steps, shape (frames, foot points, 3), file
    units; 0 elsewhere and at the first frame) and the lowest height of the input's foot (lowest, shape (frames,),
    file units along the up axis)."""

    steps: np.ndarray
    lowest: np.ndarray

    def mixed(self, other: "FootTarget", weight: np.ndarray) -> "FootTarget":
        """The weighted mean ``(1 - weight) self + weight other`` (weight (frames,) in [0, 1])."""
        return FootTarget(
            (1 - weight)[:, None, None] * self.steps + weight[:, None, None] * other.steps,
            (1 - weight) * self.lowest + weight * other.lowest,
        )


def carried_target(motion: Motion, foot: FootContacts, frames: np.ndarray, frame_time: float) -> FootTarget:
    """An input's own foot motion carried through a time map: at the output frames shown at fractional
    ``frames`` (n,) of ``motion``, each foot point's step at the input's own speed times the output's
    ``frame_time`` (seconds), over the input's plants only (a swinging input is no target), 0 where the map
    pauses the input; at the input's own timing, its frame-to-frame displacements over its plants. A foot that
    drifts in its input's plant then drifts the same in the output (the correction follows the output's own
    pivot point, heel or toe, through these steps)."""
    points = motion.world_positions()[:, list(foot.leg.foot_points)]
    up, count = motion.up_axis(), motion.frame_count
    own = np.zeros_like(points)
    own[1:] = np.diff(points, axis=0)  # into frame k
    own[..., up] = 0.0
    position = np.clip(np.asarray(frames, dtype=float), 0.0, count - 1)
    # the input interval each output frame ends in (a frame within 1e-6 of a whole frame is that frame)
    into = np.clip(np.ceil(position - 1e-6).astype(np.int64), 1, count - 1)
    elapsed = np.concatenate([[0.0], np.diff(position)]) * motion.frame_time
    rate = frame_time / motion.frame_time
    planted = foot.planted[into] & foot.planted[into - 1]
    steps = np.where(((elapsed > 0) & planted)[:, None, None], own[into] * rate, 0.0)
    return FootTarget(steps, sampled_points(motion, position)[:, list(foot.leg.foot_points), up].min(axis=1))
