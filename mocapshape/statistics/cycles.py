"""Gait cycles of a take, and joint-angle bands over the normalized cycle (the gait-analysis picture).

A gait cycle runs from a footstrike to the next footstrike of the same foot (:mod:`mocapshape.feet.contacts`);
:func:`gait_cycles` cuts a take into its cycles (by default of the foot with the most footstrikes), each cycle
including the frame of the next strike, so consecutive cycles share it.

:func:`gait_bands` draws what a gait lab draws: per joint angle, the mean and standard deviation over a set of
motions (cycles) at 0-100 % of the cycle, twice: *elastic*, each motion read at its warp to the elastic mean
(:class:`~.mean.MeanResult`), and *plain*, each motion's own frames stretched linearly onto 0-100 % (the time
normalization of gait analysis). The smearing that the elastic registration removes is the difference of the two
bands. Angles (degrees), from world joint positions, in the sagittal plane of the body (spanned by the up axis and
the facing: horizontal, perpendicular to the line between the hips, towards the toes):

- hip flexion: the thigh (hip to knee) ahead of the downward vertical, positive forward (the pelvis's own tilt is
  not removed);
- knee flexion: the angle between thigh and shin (0 for a straight leg);
- ankle dorsiflexion: 90 degrees minus the angle between the shin (ankle to knee) and the foot (ankle to toe), so
  0 with the foot at a right angle to the shin and positive with the toes raised.

Public names: striking_side, gait_cycles, joint_angles, gait_bands, ANGLES, BAND_SAMPLES.
"""

from typing import Any

import numpy as np

from ..errors import MotionDataError
from ..feet.contacts import Leg, detect_contacts, find_legs
from ..model.correspondence import in_layout
from ..model.motion import Motion
from .mean import MeanResult

ANGLES = ("hip", "knee", "ankle")
BAND_SAMPLES = 101  # 0, 1, ..., 100 % of the cycle


def striking_side(motion: Motion, side: str | None = None) -> str:
    """The side ("left", "right" or a leg's label) whose foot cuts ``motion``'s gait cycles: ``side`` if given (and
    a leg of the skeleton), else the foot with the most footstrikes (the first leg on a tie)."""
    feet = detect_contacts(motion).feet
    sides = [f.leg.side for f in feet]
    if side is not None:
        if side not in sides:
            raise MotionDataError(f"{motion.source}: no leg on the side {side!r} (legs: {', '.join(sides)})")
        return side
    return max(feet, key=lambda f: len(f.footstrikes)).leg.side


def gait_cycles(motion: Motion, *, side: str | None = None) -> list[Motion]:
    """The gait cycles of ``motion``: from each footstrike of one foot to its next (both frames included), as
    slices of the motion (file frames kept); the foot is :func:`striking_side`'s. Raises
    :class:`~mocapshape.errors.MotionDataError` when that foot strikes fewer than twice."""
    side = striking_side(motion, side)
    foot = next(f for f in detect_contacts(motion).feet if f.leg.side == side)
    strikes = foot.footstrikes
    if len(strikes) < 2:
        raise MotionDataError(
            f"{motion.source}: the {side} foot strikes {len(strikes)} time(s); a gait cycle needs two footstrikes of "
            "one foot"
        )
    return [motion[int(a) : int(b) + 1] for a, b in zip(strikes[:-1], strikes[1:])]


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Angles (frames,) between vectors (frames, 3), radians."""
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.einsum("fi,fi->f", u, v))


def joint_angles(motion: Motion, leg: Leg, other: Leg) -> dict[str, np.ndarray]:
    """Hip flexion, knee flexion and ankle dorsiflexion (frames,) of ``leg`` in degrees (module docstring);
    ``other`` is the other leg (its hip fixes the body's lateral axis)."""
    points = motion.world_positions()
    up = motion.up_axis()
    vertical = np.zeros(3)
    vertical[up] = 1.0
    hip, knee, ankle, toe = (points[:, j] for j in (leg.hip, leg.knee, leg.ankle, leg.toe))
    lateral = points[:, other.hip] - hip
    lateral[:, up] = 0.0
    facing = np.cross(vertical, lateral)
    facing /= np.maximum(np.linalg.norm(facing, axis=-1, keepdims=True), 1e-300)
    if np.mean(np.einsum("fi,fi->f", facing, toe - ankle)) < 0:  # the toes point forward
        facing = -facing
    thigh, shin, foot = knee - hip, ankle - knee, toe - ankle
    forward, down = np.einsum("fi,fi->f", thigh, facing), -thigh[:, up]
    return {
        "hip": np.degrees(np.arctan2(forward, down)),
        "knee": np.degrees(_angle(thigh, shin)),
        "ankle": 90.0 - np.degrees(_angle(-shin, foot)),
    }


def _bands(curves: np.ndarray) -> dict[str, list[float]]:
    return {"mean": curves.mean(axis=0).tolist(), "sd": curves.std(axis=0, ddof=1 if len(curves) > 1 else 0).tolist()}


def gait_bands(result: MeanResult, *, side: str | None = None, samples: int = BAND_SAMPLES) -> dict[str, Any]:
    """The joint-angle bands of the mean's inputs over 0-100 % of the cycle, elastic and plain (module docstring),
    JSON-ready: ``percent`` (samples,), per angle ``elastic`` and ``plain`` ``{"mean", "sd"}`` in degrees, and
    each band's mean standard deviation. ``side`` picks the leg (default: the first found)."""
    first = result.inputs[0]
    legs = find_legs(first)
    chosen = next((k for k, leg in enumerate(legs) if leg.side == side), 0) if side is not None else 0
    leg, other = legs[chosen], legs[1 - chosen]
    percent = np.linspace(0.0, 100.0, samples)
    elastic: dict[str, list[np.ndarray]] = {name: [] for name in ANGLES}
    plain: dict[str, list[np.ndarray]] = {name: [] for name in ANGLES}
    for motion, warp in zip(result.inputs, result.warps):
        angles = joint_angles(in_layout(motion, first), leg, other)
        own = np.arange(motion.frame_count)
        registered = warp(percent / 100.0) * (motion.frame_count - 1)
        stretched = percent / 100.0 * (motion.frame_count - 1)
        for name in ANGLES:
            elastic[name].append(np.interp(registered, own, angles[name]))
            plain[name].append(np.interp(stretched, own, angles[name]))
    report: dict[str, Any] = {"percent": percent.tolist(), "side": leg.side, "motions": len(result.inputs)}
    report["angles"] = {
        name: {"elastic": _bands(np.array(elastic[name])), "plain": _bands(np.array(plain[name]))} for name in ANGLES
    }
    report["mean_sd_degrees"] = {
        name: {kind: float(np.mean(report["angles"][name][kind]["sd"])) for kind in ("elastic", "plain")}
        for name in ANGLES
    }
    report["units"] = "degrees; hip: thigh ahead of the vertical, knee: flexion, ankle: dorsiflexion"
    return report
