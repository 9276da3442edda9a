"""Do no harm, for footplant enforcement (:mod:`.footplant`): the :class:`Bounds` an operation's inputs show, and
the release of the plants whose correction would go beyond them.

A plant is released where its correction bends a knee farther outside the inputs' flexion range (plus
``FLEXION_MARGIN_DEGREES``) than the uncorrected motion (its horizontal hold first, then its height and pitch
targets, then all; up to ``MAX_RELEASE_PASSES`` passes), then where a foot slides more or sinks deeper, then per
leg, then everything, until the feet are no worse than uncorrected (:mod:`mocapshape.feet.footskate`). Knee
flexion is in radians (0 for a straight leg), heights in file units along the up axis, contact times fractions of
foot-frames.

Public names: Bounds, input_bounds, knee_flexion, FLEXION_MARGIN_DEGREES, CONTACT_TIME_SHARE, MAX_RELEASE_PASSES,
RELEASED_PARTS.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.configuration import body_root
from ..model.motion import Motion
from .contacts import Leg, intervals_of
from .correction import Footplants, _enforce_once, _ramped
from .footskate import foot_frames

FLEXION_MARGIN_DEGREES = 10.0  # a corrected knee may bend this much beyond the range its inputs show
CONTACT_TIME_SHARE = 0.2  # a contact time within the inputs' own range widened by this share of their mean is no
# harm (the tolerance the blend reports have always used for contact time: within 20 % of the inputs' mean)
MAX_RELEASE_PASSES = 12  # passes of releasing the parts of harmful plants (hold, targets, all) before the legs
RELEASED_PARTS = ("hold", "targets", "all")  # what a release takes away, each with those before it


@dataclass(frozen=True)
class Bounds:
    """What the inputs of an operation show, which a footplant correction may not go beyond.

    Attributes
    ----------
    flexion : ndarray, shape (legs, 2) or (frames, legs, 2)
        Per leg, the least and largest knee flexion (radians, 0 for a straight leg) the inputs show over the clips,
        or per output frame the flexion of the one input's frame it shows (:func:`input_bounds`), widened by
        ``FLEXION_MARGIN_DEGREES``.
    lowest_carrier : float
        The lowest height (file units along the up axis) of the joint carrying the body in the inputs.
    contact_time : float
        The inputs' fraction of foot-frames in contact (:func:`~mocapshape.feet.footskate.measure_feet`, both
        feet), weighted as the operation weights its inputs.
    contact_range : (float, float)
        The least and largest of the inputs' contact times: a contact time between them is no harm.
    """

    flexion: np.ndarray
    lowest_carrier: float
    contact_time: float
    contact_range: tuple[float, float]


def knee_flexion(motion: Motion, legs: Sequence[Leg]) -> np.ndarray:
    """Each leg's knee flexion (frames, legs), radians: the angle between thigh and shin, 0 when straight."""
    joints = motion.world_positions()  # points: joints, then End Sites (a limb may end at one)
    angles = []
    for leg in legs:
        thigh, shin = joints[:, leg.knee] - joints[:, leg.hip], joints[:, leg.ankle] - joints[:, leg.knee]
        angles.append(np.arctan2(np.linalg.norm(np.cross(thigh, shin), axis=-1), np.einsum("fi,fi->f", thigh, shin)))
    return np.stack(angles, axis=1)


def input_bounds(
    inputs: Sequence[Motion],
    legs: Sequence[Leg],
    floors: Sequence[float],
    weight: float = 0.0,
    frames: np.ndarray | None = None,
) -> Bounds:
    """The :class:`Bounds` of an operation's inputs (each in the output's joint layout, so ``legs`` apply to all;
    ``floors`` their floors). Contact times are weighted ``1 - weight``, ``weight`` for two inputs. The knee range
    is the inputs' over the clips; with ``frames`` (an operation of one input whose output frames show its
    fractional ``frames``, a loop or an alignment), it is per output frame: the input's own knee at that frame."""
    margin = np.radians(FLEXION_MARGIN_DEGREES)
    if frames is None:
        flexion = np.concatenate([knee_flexion(motion, legs) for motion in inputs])
        ranges = np.stack([flexion.min(axis=0) - margin, flexion.max(axis=0) + margin], axis=-1)  # (legs, 2)
    else:
        own = knee_flexion(inputs[0], legs)
        index = np.arange(inputs[0].frame_count, dtype=float)
        shown = np.stack([np.interp(frames, index, own[:, k]) for k in range(len(legs))], axis=1)
        ranges = np.stack([shown - margin, shown + margin], axis=-1)  # (frames, legs, 2)
    carrier = body_root(inputs[0])[-1]
    up = inputs[0].up_axis()
    lowest = min(float(motion.world_transforms()[0][:, carrier, up].min()) for motion in inputs)
    contact = [float(foot_frames(motion, floor, tuple(legs))[0].mean()) for motion, floor in zip(inputs, floors)]
    shares = [1.0] if len(inputs) == 1 else [1.0 - weight, weight]
    return Bounds(
        ranges,
        lowest,
        float(sum(share * c for share, c in zip(shares, contact))),
        (min(contact), max(contact)),
    )


def _share(slides: np.ndarray, touches: np.ndarray) -> float:
    """Sliding frames as a share of contact frames (0 without contact)."""
    return float(slides.sum() / touches.sum()) if touches.any() else 0.0


def _worse(corrected: np.ndarray, plain: np.ndarray) -> bool:
    return bool(corrected > plain + 1e-12)


def _released_where_harmful(
    motion: Motion,
    plants: list[np.ndarray],
    result: Footplants,
    bounds: Bounds,
    settings: dict[str, Any],
) -> Footplants:
    """Release (see :func:`~mocapshape.feet.footplant.enforce_footplants`) the plants whose correction harms, pass
    by pass, then whole legs, then everything."""
    legs, floor = settings["legs"], settings["floor"]
    ramp = max(round(settings["ramp"] / motion.frame_time), 1)
    frames = motion.frame_count
    before = foot_frames(motion, floor, legs)[:3]
    contact0, sliding0, depth0 = before
    lo, hi = bounds.flexion[..., 0], bounds.flexion[..., 1]

    def excess(flexion: np.ndarray) -> np.ndarray:
        return np.maximum(lo - flexion, 0.0) + np.maximum(flexion - hi, 0.0)

    excess0 = excess(knee_flexion(motion, legs))
    released: list[dict[str, Any]] = []
    # released frames per leg, by what was released: the horizontal hold, the height and pitch targets too, all
    masks = {part: [np.zeros(frames, bool) for _ in legs] for part in RELEASED_PARTS}
    off = masks["all"]

    def again() -> Footplants:
        def keep(part: str) -> list[np.ndarray]:
            return [1.0 - _ramped(np.ones((frames, 1)), mask, ramp, False)[:, 0] for mask in masks[part]]

        return _enforce_once(
            motion, plants, keep=keep("all"), keep_hold=keep("hold"), keep_targets=keep("targets"), **settings
        )

    def release(k: int, start: int, stop: int, reason: str, part: str = "all") -> None:
        for level in RELEASED_PARTS[: RELEASED_PARTS.index(part) + 1]:
            masks[level][k][start:stop] = True
        released.append({"leg": legs[k].side, "start": int(start), "stop": int(stop), "reason": reason, "part": part})

    for _ in range(MAX_RELEASE_PASSES):  # plants that bend a knee too far
        bent = excess(knee_flexion(result.motion, legs)) > excess0 + 1e-9
        if not bent.any():
            break
        # a bent stretch of a leg loses that leg's correction there: its hold (within a plant), then its height and
        # slope targets, then all; where that leg has nothing left, the body was lowered for another leg: the
        # nearest plant of another leg still corrected loses a part
        for k in range(len(legs)):
            for a, b in intervals_of(bent[:, k]):
                left = [p for p in RELEASED_PARTS if not masks[p][k][a:b].all()]
                if left and left[0] == "hold" and not plants[k][a:b].any():
                    left = left[1:]
                if result.moved and not result.moved[k][a:b].any():  # its own foot was not moved: not its doing
                    left = []
                if left:
                    release(k, int(a), int(b), "knee outside the inputs' flexion range", left[0])
                    continue
                others = [
                    (min(abs(a - int(e) + 1), abs(int(s0) - b)), leg, int(s0), int(e))
                    for leg in range(len(legs))
                    if leg != k
                    for s0, e in intervals_of(plants[leg] & ~off[leg])
                ]
                if others:
                    _, leg, s0, e = min(others)
                    part = next(p for p in RELEASED_PARTS if not masks[p][leg][s0:e].all())
                    release(leg, s0, e, "the body lowered for it bends the other knee too far", part)
        result = again()
    if (excess(knee_flexion(result.motion, legs)) > excess0 + 1e-9).any():  # the passes did not settle it
        for k in range(len(legs)):
            for a, b in intervals_of(plants[k] & ~off[k]):
                release(k, int(a), int(b), "knee outside the inputs' flexion range", "all")
        result = Footplants(motion, {leg.side: 0 for leg in legs}, 0.0, 0.0, 0, 0)
    if _feet_worse(result.motion, floor, legs, slice(None), bounds, before):  # first the plants that make it so
        contact, sliding, depth, _ = foot_frames(result.motion, floor, legs)
        for k in range(len(legs)):
            for start, stop in intervals_of(plants[k] & ~off[k]):
                near = slice(max(start - ramp, 0), min(stop + ramp, frames))
                if _share(sliding[near, k], contact[near, k]) > _share(sliding0[near, k], contact0[near, k]) + 1e-12:
                    release(k, start, stop, "more sliding", "hold")
                elif _worse(depth[near, k].max(), depth0[near, k].max()):
                    release(k, start, stop, "deeper in the floor")
        result = again()
    if _feet_worse(result.motion, floor, legs, slice(None), bounds, before):  # then the legs that make it so
        for k in range(len(legs)):
            if _feet_worse(result.motion, floor, legs, [k], bounds, before):
                for start, stop in intervals_of(plants[k] & ~off[k]):
                    release(k, start, stop, "the leg's feet would be worse")
        result = again()
    if _feet_worse(result.motion, floor, legs, slice(None), bounds, before):
        for k in range(len(legs)):
            for start, stop in intervals_of(plants[k] & ~off[k]):
                release(k, start, stop, "the feet would be worse")
        result = Footplants(motion, {leg.side: 0 for leg in legs}, 0.0, 0.0, 0, 0)
    return Footplants(
        result.motion,
        result.corrected_frames,
        result.max_correction,
        result.max_root_drop,
        result.lowered_frames,
        result.unreachable_frames,
        tuple(sorted(released, key=lambda r: (r["leg"], r["start"]))),
    )


def _feet_worse(
    corrected: Motion,
    floor: float | np.ndarray,
    legs: tuple[Leg, ...],
    columns: slice | list[int],
    bounds: Bounds,
    before: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> bool:
    """Whether the feet ``columns`` (legs) of ``corrected`` are worse than ``before`` (contact, sliding and depth
    of the uncorrected motion, :func:`~mocapshape.feet.footskate.foot_frames`): their sliding (share of contact
    frames), penetration (max and 95th percentile), or, for both feet, contact time (outside the inputs' range
    widened by ``CONTACT_TIME_SHARE`` of their mean, and farther from their weighted one)."""
    contact, sliding, depth, _ = (values[:, columns] for values in foot_frames(corrected, floor, legs))
    contact0, sliding0, depth0 = (values[:, columns] for values in before)
    least, most = bounds.contact_range
    tolerance = max(CONTACT_TIME_SHARE * 0.5 * (least + most), 1.0 / contact.size)
    time = float(contact.mean())
    both = contact.shape[1] == len(legs)
    return (
        _share(sliding, contact) > _share(sliding0, contact0) + 1e-12
        or _worse(depth.max(), depth0.max())
        or _worse(np.percentile(depth, 95), np.percentile(depth0, 95))
        or (
            both
            and not least - tolerance <= time <= most + tolerance
            and abs(time - bounds.contact_time) > abs(float(contact0.mean()) - bounds.contact_time) + tolerance
        )
    )
