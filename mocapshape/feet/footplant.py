"""Footplant enforcement: hold planted feet still and on the floor by analytic two-bone IK (docs/METHOD.md section 9).

Given, for each leg (:func:`~mocapshape.feet.contacts.find_legs`), the frames it is planted, :func:`enforce_footplants`
moves each foot rigidly (its world orientation kept) by a correction found per plant, then turns hip, knee and ankle
so that the ankle lands where the corrected foot is:

- *horizontally*, the foot's *pivot* (its point nearest its ground level, so the heel, then the toe as the foot
  rolls) is held still: the correction undoes the pivot's own frame-to-frame motion over the plant, and it is
  centred, so the foot stays where the motion puts it on average over the plant;
- *vertically*, at every frame, the pivot is put at a given height above its ground level (``lift``; blends pass
  their inputs' interpolated lift, so a foot that floats or sinks comes back to where its inputs had it, and heel
  strike, toe-off and the swing keep their inputs' heights), with ``plant_lift`` over a plant (blends pass the
  lower of their inputs' lifts; the two fade into each other over the ramps); without ``lift`` heights are left
  alone;
- *pitch*: with ``pitch``, over the plants (and their ramps) the foot is first turned (about a horizontal axis,
  its heading kept) so that it slopes from ankle to toe as given (blends pass their inputs' interpolated pitch: a
  blend of joint rotations can tilt a planted foot by tens of degrees, as its integrated rotations drift); a
  swinging foot keeps its pitch, which may be near vertical, where a heading is not defined;
- *ramps*: outside a plant the correction fades out (smoothstep) over ``ramp`` seconds, or over half the gap to the
  next plant when that is shorter, so the foot moves continuously; ``strength`` (frames,) in [0, 1] scales every
  correction (a transition corrects only where the blend differs from its inputs);
- *floor*: wherever the corrected foot's lowest point would be below the floor, the foot is raised to it, at every
  frame (no foot below the floor);
- *reach*: where a target is farther from the hip than ``REACH`` of the leg's length, the body is lowered (the joint
  carrying it, e.g. the hips, moves down along the up axis), by the least amount that lets both legs reach,
  smoothed over time (never less than needed); a target still out of reach gets a fully extended leg pointing at it.

IK (:func:`two_bone_ik`): the knee bends about its hinge (the normal of the hip-knee-ankle plane; for a nearly
straight leg, the clip's own knee axis fixed in the thigh's frame) by the angle that puts the ankle at the target's
distance from the hip (the law of cosines), then the hip swings the leg onto the target (minimal rotation), carrying
the bend plane with it, so the knee stays on its side; a target at the ankle leaves the leg unchanged. Only local
rotations of hip, knee and ankle and the carrier's position channels change: offsets, hence bone lengths, are
untouched, and frames without a correction keep their channel values bit for bit. Vectorized over frames; the loops
run over the two legs and the joints of the FK.

Public names: enforce_footplants, Footplants, Bounds, input_bounds, FootTarget, carried_target, sampled_points,
knee_flexion, two_bone_ik, IKResult,
RAMP_SECONDS, REACH, NEGLIGIBLE, FLEXION_MARGIN_DEGREES.
"""

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from ..easing import smoothstep
from ..geometry import so3
from ..geometry.manifold import Directions
from ..model.configuration import body_root
from ..model.motion import Motion
from .contacts import FootContacts, Leg, find_legs, intervals_of
from .footskate import foot_frames

RAMP_SECONDS = 0.2  # fade-out of a correction after a plant, and fade-in before one
REACH = 0.999  # of thigh + shin: the farthest a target may be from the hip before the body is lowered
NEGLIGIBLE = 1e-9  # a correction smaller than this (body heights, or radians of foot turn) is not applied
FLEXION_MARGIN_DEGREES = 10.0  # a corrected knee may bend this much beyond the range its inputs show
CONTACT_TIME_SHARE = 0.2  # a contact time within the inputs' own range widened by this share of their mean is no
# harm (the tolerance the blend reports have always used for contact time: within 20 % of the inputs' mean)
MAX_RELEASE_PASSES = 12  # passes of releasing the parts of harmful plants (hold, targets, all) before the legs
RELEASED_PARTS = ("hold", "targets", "all")  # what a release takes away, each with those before it
HINT_BELOW_DEGREES = 5.0  # knees bent less than this take the clip's own knee axis as their hinge
_EPS = 1e-12


def _unit(vectors: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors / np.where(norms > 0, norms, 1.0)


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimal rotations (frames, 3, 3) taking the directions of a (frames, 3) onto those of b (frames, 3)."""
    return so3.exp(Directions(1).log(_unit(a)[:, None], _unit(b)[:, None])[:, 0])


def _perpendicular(vectors: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each of ``vectors`` (frames, 3)."""
    axis = np.zeros_like(vectors)
    axis[np.arange(len(vectors)), np.argmin(np.abs(vectors), axis=-1)] = 1.0
    return _unit(np.cross(vectors, axis))


@dataclass(frozen=True)
class IKResult:
    """What :func:`two_bone_ik` found, per frame.

    Attributes
    ----------
    delta_hip : ndarray, shape (frames, 3, 3)
        The world rotation about the hip applied to the thigh: ``W_hip' = delta_hip W_hip``.
    delta_bend : ndarray, shape (frames, 3, 3)
        The knee's own rotation (in the old pose's world axes): ``W_knee' = delta_hip delta_bend W_knee``.
    knee, ankle : ndarray, shape (frames, 3)
        New knee and ankle positions.
    reachable : ndarray of bool, shape (frames,)
        Whether the target was within the leg's reach (else the leg points at it, fully extended or folded).
    """

    delta_hip: np.ndarray
    delta_bend: np.ndarray
    knee: np.ndarray
    ankle: np.ndarray
    reachable: np.ndarray


def two_bone_ik(
    hip: np.ndarray,
    knee: np.ndarray,
    ankle: np.ndarray,
    target: np.ndarray,
    *,
    hinge_hint: np.ndarray | None = None,
) -> IKResult:
    """Analytic two-bone IK: turn thigh (hip to knee) and shin (knee to ankle) so the ankle reaches ``target``.

    The knee turns about its hinge n (perpendicular to the thigh) by the angle alpha that puts the ankle at the
    target's distance from the hip: with u the thigh, v the shin, ``|u + R_n(alpha) v|^2 = d^2`` is
    ``A cos(alpha) + B sin(alpha) = (d^2 - |u|^2 - |v|^2) / 2``, ``A = u . v``, ``B = u . (n x v)``, solved for the
    root nearest 0 (the law of cosines when n is the plane's normal), so a target at the ankle leaves the leg as it
    is. Then the hip swings the leg onto the target by the minimal rotation, carrying the bend plane with it.

    Parameters
    ----------
    hip, knee, ankle, target : ndarray, shape (frames, 3)
        World positions (any length unit).
    hinge_hint : ndarray, shape (frames, 3), optional
        The knee's hinge axis in the world. The hinge is the hip-knee-ankle plane's normal where the knee is bent
        by ``HINT_BELOW_DEGREES`` or more, the hint where it is straight, and a smooth mix in between (the plane is
        noise there); without a hint, straight frames take the nearest bent frame's normal.
    """
    thigh, shin, reach = knee - hip, ankle - knee, target - hip
    l1, l2, distance = (np.linalg.norm(v, axis=-1) for v in (thigh, shin, reach))
    normal = np.cross(thigh, shin)
    size = np.linalg.norm(normal, axis=-1)
    bend = np.arctan2(size, np.einsum("fi,fi->f", thigh, shin))  # 0 for a straight leg
    hinge = normal / np.where(size > 0, size, 1.0)[:, None]
    flat = size <= 1e-9 * l1 * l2
    if hinge_hint is not None:
        hint = np.asarray(hinge_hint, dtype=float)
        hint = _unit(hint - np.einsum("fi,fi->f", hint, thigh)[:, None] * thigh / (l1**2)[:, None])
        mix = smoothstep(bend / np.radians(HINT_BELOW_DEGREES))[:, None]
        mixed = mix * hinge + (1 - mix) * hint
        hinge = np.where((np.linalg.norm(mixed, axis=-1) > 1e-6)[:, None], _unit(mixed), hint)
    elif np.any(flat) and np.any(~flat):
        index = np.arange(len(flat))
        bent = np.flatnonzero(~flat)
        after = bent[np.clip(np.searchsorted(bent, index), 0, len(bent) - 1)]
        before = bent[np.clip(np.searchsorted(bent, index) - 1, 0, len(bent) - 1)]
        nearest = np.where(np.abs(before - index) <= np.abs(after - index), before, after)
        hinge = np.where(flat[:, None], hinge[nearest], hinge)
    elif np.any(flat):
        hinge = np.where(flat[:, None], _perpendicular(thigh), hinge)
    along = np.einsum("fi,fi->f", thigh, shin)
    across = np.einsum("fi,fi->f", thigh, np.cross(hinge, shin))
    amplitude = np.hypot(along, across)
    wanted = 0.5 * (distance**2 - l1**2 - l2**2)
    reachable = np.abs(wanted) <= amplitude
    ratio = np.clip(wanted / np.where(amplitude > 0, amplitude, 1.0), -1.0, 1.0)
    phase, spread = np.arctan2(across, along), np.arccos(ratio)
    roots = np.stack([phase + spread, phase - spread])
    roots = (roots + np.pi) % (2 * np.pi) - np.pi
    alpha = np.take_along_axis(roots, np.argmin(np.abs(roots), axis=0)[None], axis=0)[0]
    delta_bend = so3.exp(hinge * alpha[:, None])
    bent_ankle = thigh + np.einsum("fij,fj->fi", delta_bend, shin)
    swing = _rotation_between(bent_ankle, reach)
    return IKResult(
        swing,
        delta_bend,
        hip + np.einsum("fij,fj->fi", swing, thigh),
        hip + np.einsum("fij,fj->fi", swing, bent_ankle),
        reachable,
    )


def _knee_axis_in_thigh(thigh_world: np.ndarray, hip, knee, ankle, min_bend_degrees: float = 20.0) -> np.ndarray:
    """The knee's hinge axis (3,) in the thigh's (hip joint's) frame, averaged over frames bent more than
    ``min_bend_degrees`` (a fixed perpendicular of the thigh when the leg never bends that much)."""
    thigh, shin = knee - hip, ankle - knee
    normal = np.cross(thigh, shin)
    bend = np.degrees(np.arctan2(np.linalg.norm(normal, axis=-1), np.einsum("fi,fi->f", thigh, shin)))
    chosen = bend > min_bend_degrees
    if not np.any(chosen):
        local = np.einsum("fji,fj->fi", thigh_world, _perpendicular(thigh))
        return _unit(local.mean(axis=0))
    local = np.einsum("fji,fj->fi", thigh_world[chosen], _unit(normal[chosen]))
    return _unit(local.mean(axis=0))


def _ramped(values: np.ndarray, inside: np.ndarray, ramp: int, free_ends: bool) -> np.ndarray:
    """``values`` (frames, k) kept where ``inside`` and faded out around it: a frame outside takes the value at the
    nearest plant edge times ``smoothstep(1 - distance / r)``, r = ``ramp`` frames or half the gap to the other
    plant when shorter (so two fades meet at 0). With ``free_ends`` the fade also reaches 0 at the clip's ends."""
    frames = len(inside)
    index = np.arange(frames)
    if not np.any(inside):
        return np.zeros_like(values)
    last_inside = np.maximum.accumulate(np.where(inside, index, -1))
    next_inside = np.minimum.accumulate(np.where(inside, index, frames)[::-1])[::-1]
    has_last, has_next = last_inside >= 0, next_inside < frames
    after = np.where(has_last, index - last_inside, np.inf)  # frames since the last plant
    before = np.where(has_next, next_inside - index, np.inf)  # frames to the next plant
    gap = after + before
    reach = np.minimum(float(ramp), np.where(np.isfinite(gap), gap / 2.0, float(ramp)))
    use_last = after <= before
    distance = np.where(use_last, after, before)
    weight = np.where(inside, 1.0, smoothstep(1.0 - distance / np.maximum(reach, 1e-9)))
    source = np.where(use_last, last_inside, next_inside).clip(0, frames - 1)
    result = values[source] * weight[:, None]
    if free_ends:  # fade to 0 at the clip's first and last frames as if plants ended there
        edge = np.minimum(index, frames - 1 - index)
        result *= smoothstep(edge / max(float(ramp), 1.0))[:, None]
    return result


@dataclass(frozen=True, eq=False)
class Footplants:
    """The result of :func:`enforce_footplants`.

    Attributes
    ----------
    motion : Motion
    corrected_frames : dict of str to int
        Per leg (by side), frames whose foot was moved.
    max_correction : float
        Largest foot translation, body heights.
    max_root_drop : float
        Largest lowering of the body, body heights.
    lowered_frames : int
        Frames in which the body was lowered.
    unreachable_frames : int
        Foot-frames whose target stayed out of reach after lowering.
    released : tuple of dict
        The plants left uncorrected because correcting them would harm (leg side, first frame, end frame
        exclusive, in the motion's frames, and the reason).
    """

    motion: Motion
    corrected_frames: dict[str, int]
    max_correction: float
    max_root_drop: float
    lowered_frames: int
    unreachable_frames: int
    released: tuple[dict[str, Any], ...] = ()
    moved: tuple[np.ndarray, ...] = field(default=(), repr=False)  # per leg, the frames (bool) its foot was moved

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (lengths in body heights)."""
        return {
            "corrected_frames": self.corrected_frames,
            "max_foot_correction_body_heights": self.max_correction,
            "max_root_drop_body_heights": self.max_root_drop,
            "lowered_frames": self.lowered_frames,
            "unreachable_foot_frames": self.unreachable_frames,
            "released_plants": list(self.released),
        }

    report = to_dict  # the former name

    def __repr__(self) -> str:
        return (
            f"Footplants(corrected_frames={self.corrected_frames}, max_correction={self.max_correction:.3g}, "
            f"max_root_drop={self.max_root_drop:.3g}, released={len(self.released)})"
        )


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


def sampled_points(motion: Motion, frames: np.ndarray) -> np.ndarray:
    """World positions of every point (joints, then End Sites) at fractional ``frames`` (n,), shape (n, points, 3),
    linear between frames."""
    points = motion.world_positions()
    position = np.clip(np.asarray(frames, dtype=float), 0.0, motion.frame_count - 1)
    low = np.minimum(np.floor(position).astype(np.int64), motion.frame_count - 1)
    high = np.minimum(low + 1, motion.frame_count - 1)
    t = (position - low)[:, None, None]
    return (1 - t) * points[low] + t * points[high]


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
    """Release (see :func:`enforce_footplants`) the plants whose correction harms, pass by pass, then whole legs,
    then everything."""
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


def _root_drop(
    hips: list[np.ndarray],
    ankles: list[np.ndarray],
    targets: list[np.ndarray],
    lengths: list[float],
    up: np.ndarray,
    smoothing: int,
) -> np.ndarray:
    """The least lowering (frames,) along ``up`` that brings every target within reach of its hip, smoothed
    (a running maximum then a Gaussian, never below the need). A leg reaches REACH of its length, or as far as it
    already stretches in the motion."""
    need = np.zeros(len(hips[0]))
    for hip, ankle, target, length in zip(hips, ankles, targets, lengths):
        offset = target - hip
        vertical = offset @ up  # negative: the target is below the hip
        horizontal = np.linalg.norm(offset - vertical[:, None] * up, axis=-1)
        reach = np.maximum(REACH * length, np.minimum(np.linalg.norm(ankle - hip, axis=-1), length))
        room = np.sqrt(np.maximum(reach**2 - horizontal**2, 0.0))
        need = np.maximum(need, np.where(horizontal < reach, -vertical - room, -vertical))
    need = np.maximum(need, 0.0)
    if not np.any(need > 0):
        return need
    smooth = gaussian_filter1d(maximum_filter1d(need, 2 * smoothing + 1), smoothing / 2.0, mode="nearest")
    smooth = np.where(smooth > 1e-9 * max(float(need.max()), 1e-300), smooth, 0.0)  # no Gaussian tails
    return np.maximum(smooth, need)


def enforce_footplants(
    motion: Motion,
    plants: Sequence[np.ndarray],
    *,
    floor: float | np.ndarray,
    clearances: Sequence[np.ndarray],
    lift: Sequence[np.ndarray] | None = None,
    pitch: Sequence[np.ndarray] | None = None,
    target_weight: np.ndarray | None = None,
    plant_lift: Sequence[np.ndarray] | None = None,
    strength: np.ndarray | None = None,
    legs: tuple[Leg, ...] | None = None,
    ramp: float = RAMP_SECONDS,
    free_ends: bool = False,
    targets: Sequence[FootTarget] | None = None,
    bounds: "Bounds | None" = None,
) -> Footplants:
    """Hold each leg's foot over its plants (see the module docstring), releasing the plants that would harm.

    Parameters are those of the single pass (below) and ``bounds``: what the inputs show (:func:`input_bounds`).
    With ``bounds``, the body is never lowered below the inputs' lowest carrier (a target then out of reach gets a
    leg stretched towards it), and every plant whose correction bends a knee farther outside the inputs' flexion
    range (plus ``FLEXION_MARGIN_DEGREES``) than the uncorrected motion is released (its horizontal hold first, then
    its whole correction, ramped out) and listed in :attr:`Footplants.released`. Then, where the feet's sliding
    (share of contact frames), penetration (max, 95th percentile) or contact time (outside the inputs' range and
    farther from their weighted one) is worse than uncorrected, the plants around which a foot slides more or sinks
    deeper are released, then each leg whose own sliding or penetration is worse; if the motion is still worse it is
    returned uncorrected. So the result is never worse than ``motion`` by those measures
    (:mod:`mocapshape.feet.footskate`).

    Single pass:

    Parameters
    ----------
    motion : Motion
    plants : sequence of ndarray of bool, shape (frames,)
        Per leg (in the order of ``legs``), the frames the foot is planted.
    floor : float or ndarray, shape (frames,)
        Floor height, file units along the up axis.
    clearances : sequence of ndarray, shape (foot points,)
        Per leg, each foot point's ground level above the floor, body heights
        (:attr:`~mocapshape.feet.contacts.FootContacts.clearance`).
    lift : sequence of ndarray, shape (frames,), optional
        Per leg, the wanted height of the pivot above its ground level at every frame, body heights (default: as
        it is).
    pitch : sequence of ndarray, shape (frames,), optional
        Per leg, the wanted elevation of the foot (ankle to toe) above the horizontal over the plants, radians
        (default: as it is).
    target_weight : ndarray, shape (frames,), optional
        How much of the ``lift`` and ``pitch`` targets to apply per frame, in [0, 1] (default 1; a loop passes 0
        near its seam, where the input's targets no longer describe the loop).
    plant_lift : sequence of ndarray, shape (frames,), optional
        Per leg, the pivot's height over a plant in place of ``lift`` (fading over the ramps), body heights: a
        blend's interpolated lift can leave a plant in the air where one input is still on the ground and the
        other already lifting, so blends pass the lower of their inputs' lifts (for a motion blended with itself,
        its own).
    strength : ndarray, shape (frames,), optional
        Scale of the corrections in [0, 1] per frame (default 1).
    legs : tuple of Leg, optional
        Default :func:`~mocapshape.feet.contacts.find_legs`.
    ramp : float
        Seconds over which a correction fades in and out around a plant.
    free_ends : bool
        Fade the horizontal hold to 0 at the clip's first and last frames (a loop, whose plants may run across the
        seam: with periodic ``lift`` and ``pitch`` targets every other correction is periodic too).
    targets : sequence of FootTarget, optional
        Per leg, the inputs' own foot motion carried through the time map and the weights (:func:`carried_target`,
        :meth:`FootTarget.mixed`). Over a plant the pivot then steps horizontally as the same point of the inputs'
        feet does, so a
        foot that drifts in its input drifts the same and only the slide the operation added is removed (a motion
        blended with itself gets no correction); and no foot is raised above the floor where its inputs' foot is
        as deep. Default: held still, and every foot above the floor.
    bounds : Bounds, optional
        What the inputs show (see above); default no releases.
    """
    legs = legs or find_legs(motion)
    settings: dict[str, Any] = {
        "floor": floor,
        "clearances": clearances,
        "lift": lift,
        "pitch": pitch,
        "target_weight": target_weight,
        "plant_lift": plant_lift,
        "strength": strength,
        "legs": legs,
        "ramp": ramp,
        "free_ends": free_ends,
        "targets": targets,
        "lowest_carrier": None if bounds is None else bounds.lowest_carrier,
    }
    result = _enforce_once(motion, plants, **settings)
    if bounds is None or not any(result.corrected_frames.values()):
        return result
    return _released_where_harmful(motion, [np.asarray(p, bool) for p in plants], result, bounds, settings)


def _enforce_once(
    motion: Motion,
    plants: Sequence[np.ndarray],
    *,
    floor: float | np.ndarray,
    clearances: Sequence[np.ndarray],
    lift: Sequence[np.ndarray] | None,
    pitch: Sequence[np.ndarray] | None,
    target_weight: np.ndarray | None,
    plant_lift: Sequence[np.ndarray] | None,
    strength: np.ndarray | None,
    legs: tuple[Leg, ...],
    ramp: float,
    free_ends: bool,
    targets: Sequence[FootTarget] | None,
    lowest_carrier: float | None,
    keep: Sequence[np.ndarray] | None = None,
    keep_hold: Sequence[np.ndarray] | None = None,
    keep_targets: Sequence[np.ndarray] | None = None,
) -> Footplants:
    """One pass of :func:`enforce_footplants`, each leg's corrections scaled by ``keep`` (frames,) in [0, 1]
    (default 1; 0 over released plants, ramped), its horizontal hold also by ``keep_hold`` and its height and
    pitch targets also by ``keep_targets``."""
    legs = legs or find_legs(motion)
    skeleton = motion.skeleton
    frames = motion.frame_count
    scale, up_axis, dt = motion.body_height(), motion.up_axis(), motion.frame_time
    up = np.eye(3)[up_axis]
    floor_line = np.broadcast_to(np.asarray(floor, dtype=float), (frames,))
    strength = np.ones(frames) if strength is None else np.clip(np.asarray(strength, dtype=float), 0.0, 1.0)
    weight = np.ones(frames) if target_weight is None else np.clip(np.asarray(target_weight, dtype=float), 0.0, 1.0)
    ramp_frames = max(round(ramp / dt), 1)
    points = motion.world_positions()
    joints, world = motion.world_transforms()
    corrections, corrected = [], {}
    for k, leg in enumerate(legs):
        feet = points[:, list(leg.foot_points)]  # (frames, foot points, 3)
        leg_strength = strength if keep is None else strength * keep[k]
        inside = np.asarray(plants[k], bool) & (leg_strength > 0)
        planted_weight = _ramped(np.ones((frames, 1)), inside, ramp_frames, False)[:, 0]  # 1 in a plant, fading
        near = planted_weight * leg_strength
        turn = np.broadcast_to(np.eye(3), (frames, 3, 3))
        if pitch is not None:
            foot = points[:, leg.toe] - points[:, leg.ankle]
            heading = _unit(foot - (foot @ up)[:, None] * up)
            wanted = np.asarray(pitch[k], dtype=float)[:, None]
            aim = np.cos(wanted) * heading + np.sin(wanted) * up
            aimed = near * weight * (1.0 if keep_targets is None else keep_targets[k])
            rotvec = Directions(1).log(_unit(foot)[:, None], aim[:, None])[:, 0] * aimed[:, None]
            turn = so3.exp(np.where((np.linalg.norm(heading, axis=-1) > 0)[:, None], rotvec, 0.0))
            ankle = points[:, leg.ankle][:, None]
            feet = ankle + np.einsum("fij,fpj->fpi", turn, feet - ankle)
        above = (feet[..., up_axis] - floor_line[:, None]) / scale - np.asarray(clearances[k])
        pivot = np.argmin(above, axis=1)
        index = np.arange(frames)
        step = np.zeros((frames, 3))
        step[1:] = feet[index[1:], pivot[1:]] - feet[index[1:] - 1, pivot[1:]]  # the pivot's own displacement
        if targets is not None:  # ... less the inputs' own step of that point
            step[1:] -= targets[k].steps[index[1:], pivot[1:]]
        step[:, up_axis] = 0.0
        runs = intervals_of(inside)
        correction = np.zeros((frames, 3))
        if len(runs):
            run_of = np.searchsorted(runs[:, 0], index, side="right") - 1
            held = -np.cumsum(np.where(inside[:, None], step, 0.0), axis=0)
            start_value = held[runs[:, 0]]  # the correction is 0 at each plant's first frame ...
            correction = np.where(inside[:, None], held - start_value[run_of.clip(0)], 0.0)
            sums = np.zeros((len(runs), 3))
            np.add.at(sums, run_of[inside], correction[inside])
            means = sums / (runs[:, 1] - runs[:, 0])[:, None]
            correction = np.where(inside[:, None], correction - means[run_of.clip(0)], 0.0)  # ... then centred
        correction = _ramped(correction, inside, ramp_frames, free_ends)
        if keep_hold is not None:
            correction *= keep_hold[k][:, None]
        if lift is not None:
            wanted = np.asarray(lift[k], dtype=float)
            if plant_lift is not None:  # a planted pivot as low as its lower input's
                wanted = (1 - planted_weight) * wanted + planted_weight * np.asarray(plant_lift[k], dtype=float)
            lifted = weight if keep_targets is None else weight * keep_targets[k]
            correction[:, up_axis] = (wanted - above[index, pivot]) * scale * lifted
        correction *= leg_strength[:, None]
        lowest = (feet[..., up_axis] + correction[:, None, up_axis]).min(axis=1)
        ground = floor_line
        if targets is not None:  # no foot below the floor, unless its inputs' is as deep
            ground = np.minimum(floor_line, targets[k].lowest)
        raise_to_ground = np.maximum(ground - lowest, 0.0) * leg_strength
        if free_ends:  # a loop's ends stay as closed (every correction fades to 0 there)
            edge = np.minimum(index, frames - 1 - index)
            raise_to_ground *= smoothstep(edge / max(float(ramp_frames), 1.0))
        correction[:, up_axis] += raise_to_ground
        turned = np.abs(turn - np.eye(3)).max(axis=(1, 2)) > NEGLIGIBLE
        moved = (np.linalg.norm(correction, axis=-1) > NEGLIGIBLE * scale) | turned
        corrected[leg.side] = int(moved.sum())
        corrections.append((leg, correction, moved, turn))
    if not any(moved.any() for _, _, moved, _ in corrections):
        return Footplants(motion, corrected, 0.0, 0.0, 0, 0)
    # lower the body where a target is out of reach
    carrier = body_root(motion)[-1]
    lengths = [
        float(
            np.linalg.norm(joints[0, leg.knee] - joints[0, leg.hip])
            + np.linalg.norm(joints[0, leg.ankle] - joints[0, leg.knee])
        )
        for leg in legs
    ]
    targets = [joints[:, leg.ankle] + correction for leg, correction, _, _ in corrections]
    can_lower = carrier in set(skeleton.position_joints.tolist())
    drop = (
        _root_drop(
            [joints[:, leg.hip] for leg in legs],
            [joints[:, leg.ankle] for leg in legs],
            targets,
            lengths,
            up,
            ramp_frames,
        )
        if can_lower
        else None
    )
    positions, rotations = motion.positions(), motion.rotations()
    changed = np.zeros(frames, bool)
    if drop is not None:
        drop = drop * strength  # corrections fade out where the strength does, and so does the lowering
        if free_ends:
            edge = np.minimum(np.arange(frames), frames - 1 - np.arange(frames))
            drop = drop * smoothstep(edge / ramp_frames)
    if drop is not None and lowest_carrier is not None:  # never below the lowest the inputs put the body
        drop = np.minimum(drop, np.maximum(joints[:, carrier] @ up - lowest_carrier, 0.0))
    if drop is not None:
        drop = np.where(drop > NEGLIGIBLE * scale, drop, 0.0)
    if drop is not None and np.any(drop > 0):
        slot = list(skeleton.position_joints).index(carrier)
        parent = skeleton.parents[carrier]
        parent_world = world[:, parent] if parent >= 0 else np.broadcast_to(np.eye(3), (frames, 3, 3))
        positions[:, slot] -= drop[:, None] * np.einsum("fji,j->fi", parent_world, up)
        joints = joints - drop[:, None, None] * up
        changed |= drop > 0
    rotation_slot = {int(j): s for s, j in enumerate(skeleton.rotation_joints)}
    unreachable = 0
    for (leg, _, moved, turn), target in zip(corrections, targets):
        frames_here = moved | (changed if drop is not None else False)
        if not np.any(frames_here) or not leg.can_bend(skeleton):
            continue
        hip, knee, ankle = joints[:, leg.hip], joints[:, leg.knee], joints[:, leg.ankle]
        thigh_world, knee_world = world[:, leg.hip], world[:, leg.knee]
        axis = _knee_axis_in_thigh(thigh_world, hip, knee, ankle)
        result = two_bone_ik(hip, knee, ankle, target, hinge_hint=np.einsum("fij,j->fi", thigh_world, axis))
        unreachable += int(np.sum(~result.reachable & frames_here))
        parent_world = world[:, skeleton.parents[leg.hip]]
        hip_slot, knee_slot, ankle_slot = (rotation_slot[j] for j in (leg.hip, leg.knee, leg.ankle))
        transposed = np.swapaxes
        # W = P L and W' = D W give L' = P^T D P L; the knee's parent turned by delta_hip, so its own delta is the
        # bend; the ankle's world rotation becomes turn W_ankle: L' = W_knee^T (delta_hip delta_bend)^T turn W_knee L
        new_hip = transposed(parent_world, -1, -2) @ result.delta_hip @ parent_world @ rotations[:, hip_slot]
        new_knee = transposed(thigh_world, -1, -2) @ result.delta_bend @ thigh_world @ rotations[:, knee_slot]
        delta_knee = result.delta_hip @ result.delta_bend
        new_ankle = transposed(knee_world, -1, -2) @ transposed(delta_knee, -1, -2) @ turn @ knee_world
        new_ankle = new_ankle @ rotations[:, ankle_slot]
        mask = frames_here[:, None, None]
        rotations[:, hip_slot] = np.where(mask, new_hip, rotations[:, hip_slot])
        rotations[:, knee_slot] = np.where(mask, new_knee, rotations[:, knee_slot])
        rotations[:, ankle_slot] = np.where(mask, new_ankle, rotations[:, ankle_slot])
        changed |= frames_here
    edited = motion.with_pose(positions, rotations, reference_frames=np.arange(frames))
    touched = [carrier] + [j for leg in legs for j in (leg.hip, leg.knee, leg.ankle)]
    columns = np.concatenate(
        [np.arange(skeleton.channel_starts[j], skeleton.channel_starts[j] + len(skeleton.channels[j])) for j in touched]
    )
    values = np.array(motion.channel_values, copy=True)
    rows = np.flatnonzero(changed)
    values[np.ix_(rows, columns)] = edited.channel_values[np.ix_(rows, columns)]
    result_motion = type(motion)(skeleton, values, motion.frame_time, motion.source)
    largest = max(float(np.linalg.norm(c, axis=-1).max()) for _, c, _, _ in corrections) / scale
    lowered = drop if drop is not None else np.zeros(frames)
    return Footplants(
        result_motion,
        corrected,
        largest,
        float(lowered.max()) / scale,
        int(np.sum(lowered > 0)),
        unreachable,
        moved=tuple(moved for _, _, moved, _ in corrections),
    )
