"""Foot quality of a motion as an animator measures it: foot-skate, floor penetration, contact time.

The definitions are fixed (those of the footplant issue) and deliberately simple, and they share nothing with the
contact rule that drives footplant enforcement (:mod:`mocapshape.feet.contacts`, :mod:`mocapshape.feet.footplant`)
beyond
which points are the feet (:func:`~mocapshape.feet.contacts.find_legs`) and where the floor is, so a report checks the
enforcement rather than repeating it:

- each foot's *lowest point* at a frame is the lowest of its points (the ankle and everything below it);
- a foot is *in contact* at a frame when its lowest point is within ``CONTACT_HEIGHT`` = 2.5 % of body height of the
  floor (above or below);
- it is *sliding* when in contact and that point moves faster than ``SLIDING_SPEED`` = 0.1 body heights per second
  horizontally (central differences of the lowest point's own position, no filter);
- *penetration* at a frame is how far a foot's lowest point is below the floor (0 above it).

The floor is :func:`~mocapshape.feet.contacts.floor_height` of the motion unless given: a blend or a loop is measured
against its inputs' floors, so that a foot sunk into the floor everywhere is not taken for a lower floor.

Public names: FootQuality, measure_feet, foot_frames, CONTACT_HEIGHT, SLIDING_SPEED.
"""

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.motion import Motion
from .contacts import Leg, find_legs, floor_height

CONTACT_HEIGHT = 0.025  # body heights
SLIDING_SPEED = 0.1  # body heights per second


@dataclass(frozen=True)
class FootQuality:
    """Foot measurements of one motion (:func:`measure_feet`); fractions in [0, 1], lengths in body heights.

    Attributes
    ----------
    contact_time : float
        Fraction of foot-frames (both feet) in contact.
    sliding : float
        Fraction of the in-contact foot-frames that slide (0 without contacts).
    skate_speed : float
        Mean horizontal speed of the lowest point over the in-contact foot-frames, body heights per second.
    penetration_max, penetration_p95 : float
        Largest and 95th-percentile depth of a foot's lowest point below the floor over all foot-frames, body
        heights.
    floor : float
        The floor used, file units along the up axis.
    per_foot : dict of str to dict
        The same numbers per foot (by side).
    """

    contact_time: float
    sliding: float
    skate_speed: float
    penetration_max: float
    penetration_p95: float
    floor: float
    per_foot: dict[str, dict[str, float]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready numbers in percent where the README's tables use percent."""
        return {
            "contact_time_percent": 100 * self.contact_time,
            "sliding_percent_of_contact": 100 * self.sliding,
            "skate_speed_body_heights_per_second": self.skate_speed,
            "penetration_max_percent_body_height": 100 * self.penetration_max,
            "penetration_p95_percent_body_height": 100 * self.penetration_p95,
            "floor": self.floor,
            "per_foot": self.per_foot,
        }

    def __repr__(self) -> str:
        return (
            f"FootQuality(contact_time={self.contact_time:.3g}, sliding={self.sliding:.3g}, "
            f"penetration_max={self.penetration_max:.3g}, feet={len(self.per_foot)})"
        )


def foot_frames(
    motion: Motion, floor: float | np.ndarray, legs: tuple[Leg, ...] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per frame and leg (frames, legs): in contact, sliding, depth below the floor (body heights) and the lowest
    point's horizontal speed (body heights per second), by the definitions of the module docstring."""
    legs = legs or find_legs(motion)
    scale = motion.body_height()
    positions = motion.world_positions()
    up = motion.up_axis()
    horizontal = [a for a in range(3) if a != up]
    lowest_heights, speeds = [], []
    for leg in legs:
        points = positions[:, list(leg.foot_points)]
        lowest = np.argmin(points[..., up], axis=1)
        frames = np.arange(len(points))
        # the lowest point's own velocity (each point differenced alone, so a change of lowest point is no jump)
        velocity = np.gradient(points[..., horizontal], axis=0) if len(points) > 1 else np.zeros(points[..., :2].shape)
        lowest_heights.append(points[frames, lowest, up])
        speeds.append(np.linalg.norm(velocity[frames, lowest], axis=-1) / (motion.frame_time * scale))
    heights, speed = np.stack(lowest_heights, axis=1), np.stack(speeds, axis=1)
    above = (heights - np.asarray(floor, dtype=float).reshape(-1, 1)) / scale
    contact = np.abs(above) <= CONTACT_HEIGHT
    return contact, contact & (speed > SLIDING_SPEED), np.maximum(-above, 0.0), speed


def measure_feet(motion: Motion, floor: float | np.ndarray | None = None) -> FootQuality:
    """Foot-skate, penetration and contact time of ``motion`` (see the module docstring).

    Parameters
    ----------
    motion : Motion
    floor : float or ndarray, shape (frames,), optional
        Floor height (file units along the up axis), constant or per frame; default the motion's own
        :func:`~mocapshape.feet.contacts.floor_height`.
    """
    legs = find_legs(motion)
    level = floor_height(motion, legs) if floor is None else floor
    contact, sliding, depth, speed = foot_frames(motion, level, legs)

    def summary(columns) -> dict[str, float]:
        touching = contact[:, columns]
        count = int(touching.sum())
        return {
            "contact_time": float(touching.mean()),
            "sliding": float(sliding[:, columns].sum() / count) if count else 0.0,
            "skate_speed": float(speed[:, columns][touching].mean()) if count else 0.0,
            "penetration_max": float(depth[:, columns].max()),
            "penetration_p95": float(np.percentile(depth[:, columns], 95)),
        }

    overall = summary(slice(None))
    per_foot = {leg.side: summary([k]) for k, leg in enumerate(legs)}
    return FootQuality(
        overall["contact_time"],
        overall["sliding"],
        overall["skate_speed"],
        overall["penetration_max"],
        overall["penetration_p95"],
        float(np.mean(level)),
        per_foot,
    )
