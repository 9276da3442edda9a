"""Foot contacts: when each foot touches the floor, found from the skeleton's tree and the motion's kinematics.

Legs (:func:`find_legs`), from the tree, names only as a tie-break and for labels (the sides of
:func:`~mocapshape.model.symmetry.joint_sides`, which mirroring uses too):
- the two feet are the lowest leaves (points without children, End Sites included, lowest on average over the
  frames) whose tree paths part at least ``LEG_SPLIT`` body heights above them (so a heel and a toe of one foot are
  not two feet); the *pelvis* is the joint where their paths part;
- along each chain from the pelvis down to its foot leaf, the thigh and the shin are the two consecutive bones
  with the largest summed rest length (the pelvis's own link to the hip excluded): their joints are the *hip*, the
  *knee* and the *ankle* of the two-bone IK (:mod:`mocapshape.feet.footplant`);
- the *foot points* are the ankle and every point below it (toe joints, End Sites).

Floor (:func:`floor_height`): one horizontal plane per clip at the height the feet rest at, the 10th percentile over
the frames of the lowest foot point (both feet). It is wherever the capture put it (not necessarily 0), and stays
right while the feet are in the air up to 90 % of the time (a jump, a run's flight). A floor sloping by about 1 %
of body height over the clip (CMU 12_01) is within the height tolerance; stairs and slopes are not modelled. In a
clip where no foot ever touches, the floor is where the feet are lowest.

Contact rule (:class:`ContactRule`; one default for every dataset, in body heights and seconds so it does not
depend on units or frame rate). Each foot point has a *ground level*: the floor plus its own clearance, its 10th
percentile height over the frames the foot is down (lowest point within ``height_on`` of the floor); a foot that is
never down takes the other foot's clearances, so a raised foot stays raised. Heights are taken above that ground
level, so a heel (the ankle joint, some 5 % of body height above the floor when the heel is down) counts as soon as
it lands. Speeds are horizontal, from positions low-passed at ``cutoff`` Hz (the analysis curve's filter). A foot is

- *planted* at a frame when one of its points is within ``height_on`` of its ground level and slower than
  ``speed_on``;
- *in contact* over each run of frames where one of its points is within ``height_off`` and slower than
  ``speed_off`` that contains a planted frame (hysteresis: a contact starts and ends on the looser thresholds);
- lifts shorter than ``max_gap`` are filled, then contacts shorter than ``min_duration`` dropped.

A footstrike is the first frame of a contact, a toe-off the first frame after it (contacts already under way at the
clip's first frame, or still on at its last, have no footstrike, or no toe-off, inside the clip).

Why these defaults: ``speed_off`` = 0.75 body heights/s (about 1.3 m/s) is below a swinging foot's speed (2-4
body heights/s) and above a heel's forward speed as it lands (up to about 0.7 body heights/s in these captures, after
the filter), so a contact starts when the heel arrives; ``speed_on`` = 0.15 (about 0.25 m/s) and ``height_on`` = 2 %
(3.5 cm) are what a loaded foot stays under despite capture noise; the looser ``height_off`` = 4 % keeps the roll
from heel to toe one contact; 0.05 s is shorter than a running stance (0.2-0.3 s) and a run's flight (0.1 s).
Measured against footstrikes found independently (Zeni et al. 2008 on Blender's reading of 11 walks, 93
footstrikes: CMU, Xia and Bandai-Namco; ``tests/data/contacts/README.md``): every one is matched, within 2 frames at
30 fps (mean 0.5 frames after), and so for every ``speed_off`` from 0.6 to 1.0, ``cutoff`` from 6 to 12 Hz,
``height_on`` from 1.5 to 3 %, ``height_off`` from 3 to 6 % and ``speed_on`` from 0.1 to 0.25 (checked by
``tests/feet/test_contacts.py``).

Public names: Leg, find_legs, floor_height, ContactRule, CONTACT_RULE, FootContacts, Contacts, detect_contacts,
foot_pitch, intervals_of, mask_of, LEG_SPLIT.
"""

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d, label

from ..errors import ArgumentError, MotionDataError
from ..geometry.smoothing import sigma_seconds
from ..model.motion import Motion
from ..model.skeleton import Skeleton
from ..model.symmetry import joint_sides

LEG_SPLIT = 0.25  # body heights of tree path between a foot leaf and the joint where the two legs part
FLOOR_PERCENTILE = 10.0
FOOT_WORDS = ("toe", "foot", "ankle", "heel")


@dataclass(frozen=True)
class Leg:
    """One leg of a skeleton, as joint and point indices (points: joints, then End Sites).

    Attributes
    ----------
    side : str
        "left" or "right" (:func:`~mocapshape.model.symmetry.joint_sides`, the sides mirroring uses: of two
        partner joints the names say which is left, lHip/rHip included), else "leg 1" / "leg 2" (file order).
    pelvis : int
        The joint where both legs part.
    hip, knee, ankle : int
        The joints of the thigh (hip to knee) and the shin (knee to ankle).
    foot_points : tuple of int
        The ankle and every point below it.
    toe : int
        The foot's lowest leaf.
    """

    side: str
    pelvis: int
    hip: int
    knee: int
    ankle: int
    foot_points: tuple[int, ...]
    toe: int

    def can_bend(self, skeleton: Skeleton) -> bool:
        """Whether hip, knee and ankle all have rotation channels (what two-bone IK needs)."""
        turning = set(skeleton.rotation_joints.tolist())
        return {self.hip, self.knee, self.ankle} <= turning


def _chain(skeleton: Skeleton, point: int) -> list[int]:
    """Points from the root down to ``point``."""
    chain = []
    while point >= 0:
        chain.append(int(point))
        point = int(skeleton.point_parents[point])
    return chain[::-1]


def _side_of(chain: list[int], sides: tuple[str | None, ...], joint_count: int) -> str | None:
    """ "left" or "right": the side of the first joint along the chain that has one
    (:func:`~mocapshape.model.symmetry.joint_sides`)."""
    for point in chain:
        side = sides[point] if point < joint_count else None
        if side in ("left", "right"):
            return side
    return None


def find_legs(motion: Motion) -> tuple[Leg, ...]:
    """The two legs of ``motion``'s skeleton (see the module docstring); raises :class:`MotionDataError` when the
    tree has no two feet (fewer than two leaves whose paths part ``LEG_SPLIT`` body heights above them)."""
    skeleton = motion.skeleton
    leaves = skeleton.leaves()
    if len(leaves) < 2:
        raise MotionDataError(f"{motion.source or 'motion'}: the skeleton has no two leaves to be feet")
    up, scale = motion.up_axis(), motion.body_height()
    heights = motion.world_positions()[:, leaves, up].mean(axis=0)
    lengths = np.linalg.norm(skeleton.point_offsets, axis=1)
    # lowest first; names break near ties (within 0.1 % of body height), file order after that
    footlike = [not any(word in skeleton.point_names[p].lower() for word in FOOT_WORDS) for p in leaves]
    order = sorted(range(len(leaves)), key=lambda k: (round(heights[k] / (1e-3 * scale)), footlike[k], k))
    first = _chain(skeleton, leaves[order[0]])
    for k in order[1:]:
        second = _chain(skeleton, leaves[k])
        shared = 0
        while shared < min(len(first), len(second)) and first[shared] == second[shared]:
            shared += 1
        if shared and lengths[first[shared:]].sum() >= LEG_SPLIT * scale:
            break
    else:
        raise MotionDataError(f"{motion.source or 'motion'}: found no two feet whose legs part at a pelvis")
    pelvis = first[shared - 1]
    sides = joint_sides(skeleton)
    legs = []
    for chain in (first[shared - 1 :], second[shared - 1 :]):
        # bone k joins chain[k] to chain[k + 1]; the hip is below the pelvis, so k >= 1
        bones = lengths[chain[1:]]
        if len(chain) < 4:
            raise MotionDataError(
                f"{motion.source or 'motion'}: a leg needs a hip, a knee and an ankle below the pelvis"
            )
        k = 1 + int(np.argmax(bones[1:-1] + bones[2:]))
        hip, knee, ankle = chain[k], chain[k + 1], chain[k + 2]
        below = [p for p in range(len(skeleton.point_parents)) if ankle in _chain(skeleton, p)]
        legs.append(
            (
                _side_of(chain[1:], sides, skeleton.joint_count),
                Leg("", pelvis, hip, knee, ankle, tuple(below), chain[-1]),
            )
        )
    legs.sort(key=lambda item: item[1].hip)  # file order
    named = [side for side, _ in legs]
    labels = [str(side) for side in named] if None not in named and named[0] != named[1] else ["leg 1", "leg 2"]
    return tuple(replace(leg, side=label) for label, (_, leg) in zip(labels, legs))


def _lowest_foot_heights(motion: Motion, legs: tuple[Leg, ...]) -> np.ndarray:
    """Height (file units, along the up axis) of each foot's lowest point per frame, shape (frames, legs)."""
    heights = motion.world_positions()[:, :, motion.up_axis()]
    return np.stack([heights[:, list(leg.foot_points)].min(axis=1) for leg in legs], axis=1)


def floor_height(motion: Motion, legs: tuple[Leg, ...] | None = None) -> float:
    """The floor's height (file units, along the up axis): the 10th percentile over the frames of the lowest foot
    point of both feet."""
    legs = legs or find_legs(motion)
    return float(np.percentile(_lowest_foot_heights(motion, legs).min(axis=1), FLOOR_PERCENTILE))


@dataclass(frozen=True)
class ContactRule:
    """Thresholds of the contact rule (see the module docstring); heights in body heights above a point's ground
    level, speeds in body heights per second (horizontal), durations in seconds, the filter cutoff in Hz."""

    height_on: float = 0.02
    height_off: float = 0.04
    speed_on: float = 0.15
    speed_off: float = 0.75
    min_duration: float = 0.05
    max_gap: float = 0.05
    cutoff: float = 6.0

    def __post_init__(self) -> None:
        for name in ("height_on", "height_off", "speed_on", "speed_off", "min_duration", "max_gap", "cutoff"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ArgumentError(f"contact rule: {name} must be a finite number >= 0, got {value!r}")
        if self.height_off < self.height_on or self.speed_off < self.speed_on:
            raise ArgumentError("contact rule: the 'off' thresholds must be at least the 'on' ones (hysteresis)")


CONTACT_RULE = ContactRule()


def intervals_of(mask: np.ndarray) -> np.ndarray:
    """Runs of True in a boolean array (frames,), as rows [start, stop) (frame indices), shape (runs, 2)."""
    padded = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return edges.reshape(-1, 2)


def mask_of(intervals: np.ndarray, frames: int) -> np.ndarray:
    """The boolean array (frames,) that is True on the rows [start, stop) of ``intervals``."""
    change = np.zeros(frames + 1, np.int64)
    intervals = np.asarray(intervals, np.int64).reshape(-1, 2)
    np.add.at(change, intervals[:, 0], 1)
    np.add.at(change, intervals[:, 1], -1)
    return np.cumsum(change[:-1]) > 0


def _tidy(mask: np.ndarray, max_gap: int, min_duration: int) -> np.ndarray:
    """Fill runs of False shorter than ``max_gap`` frames between True runs, then drop True runs shorter than
    ``min_duration`` frames."""
    gaps = intervals_of(~mask)
    inner = (gaps[:, 0] > 0) & (gaps[:, 1] < len(mask)) & (gaps[:, 1] - gaps[:, 0] < max_gap)
    filled = mask | mask_of(gaps[inner], len(mask))
    runs = intervals_of(filled)
    return mask_of(runs[runs[:, 1] - runs[:, 0] >= min_duration], len(mask))


def _planted_spans(contact: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """Within each contact interval, the frames from its first planted frame to its last (all of it when a gap
    filled by ``max_gap`` holds the only planted frames)."""
    spans = []
    for start, stop in intervals_of(contact):
        inside = np.flatnonzero(planted[start:stop])
        spans.append((start + inside[0], start + inside[-1] + 1) if len(inside) else (start, stop))
    return mask_of(np.array(spans, np.int64).reshape(-1, 2), len(contact))


@dataclass(frozen=True, eq=False)
class FootContacts:
    """One foot's contacts over a motion.

    Attributes
    ----------
    leg : Leg
    contact : ndarray of bool, shape (frames,)
    planted : ndarray of bool, shape (frames,)
        The loaded part of each contact: from its first planted frame to its last (what footplants hold).
    height : ndarray, shape (frames,)
        The lowest foot point above the floor, body heights.
    lift : ndarray, shape (frames,)
        The height of the foot point nearest its ground level above that level, body heights (0: on the floor).
    pitch : ndarray, shape (frames,)
        The elevation of the foot (ankle to toe) above the horizontal, radians (negative: toe below the ankle).
    speed : ndarray, shape (frames,)
        The horizontal speed of the foot's slowest point, body heights per second.
    clearance : ndarray, shape (foot points,)
        Each foot point's ground level above the floor, body heights.
    """

    leg: Leg
    contact: np.ndarray
    planted: np.ndarray
    height: np.ndarray
    lift: np.ndarray
    pitch: np.ndarray
    speed: np.ndarray
    clearance: np.ndarray

    @property
    def intervals(self) -> np.ndarray:
        """Contact intervals, rows [start, stop) of frames, shape (contacts, 2)."""
        return intervals_of(self.contact)

    @property
    def footstrikes(self) -> np.ndarray:
        """First frames of the contacts that start inside the clip."""
        starts = self.intervals[:, 0]
        return starts[starts > 0]

    @property
    def toe_offs(self) -> np.ndarray:
        """First frames after the contacts that end inside the clip."""
        stops = self.intervals[:, 1]
        return stops[stops < len(self.contact)]


@dataclass(frozen=True, eq=False)
class Contacts:
    """The contacts of every foot of one motion (:func:`detect_contacts`).

    Attributes
    ----------
    feet : tuple of FootContacts
    floor : float
        Floor height, file units along the up axis.
    up : int
        The up axis (0, 1, 2 for X, Y, Z).
    body_height : float
        File units.
    frame_time : float
        Seconds per frame.
    rule : ContactRule
    source : str or None
    point_names : tuple of str
        The skeleton's point names (for reports).
    first_frame : int
        The file frame of frame 0 (the motion's :attr:`~mocapshape.model.motion.Motion.first_frame`); reports
        give file frames.
    """

    feet: tuple[FootContacts, ...]
    floor: float
    up: int
    body_height: float
    frame_time: float
    rule: ContactRule = field(default=CONTACT_RULE)
    source: str | None = None
    point_names: tuple[str, ...] = ()
    first_frame: int = 0

    @property
    def frame_count(self) -> int:
        return len(self.feet[0].contact)

    @property
    def legs(self) -> tuple[Leg, ...]:
        return tuple(foot.leg for foot in self.feet)

    def airborne(self) -> np.ndarray:
        """Intervals [start, stop) of frames in which no foot is in contact, shape (k, 2)."""
        return intervals_of(~np.any([foot.contact for foot in self.feet], axis=0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description; frames are file frames."""
        first_frame = self.first_frame

        def frames(values):
            return (np.asarray(values, np.int64) + first_frame).tolist()

        return {
            "file": self.source,
            "frames": self.frame_count,
            "first_frame": first_frame,
            "frame_time": self.frame_time,
            "up_axis": "XYZ"[self.up],
            "body_height": self.body_height,
            "floor": self.floor,
            "units": "frames are 0-based file frames, intervals [start, stop); heights in file units; "
            "clearances in body heights",
            "rule": {
                "height_on": self.rule.height_on,
                "height_off": self.rule.height_off,
                "speed_on": self.rule.speed_on,
                "speed_off": self.rule.speed_off,
                "min_duration": self.rule.min_duration,
                "max_gap": self.rule.max_gap,
                "cutoff": self.rule.cutoff,
                "units": "heights in body heights above each foot point's ground level, speeds in body heights "
                "per second (horizontal), durations in seconds, cutoff in Hz",
            },
            "feet": [
                {
                    "side": foot.leg.side,
                    "joints": {
                        role: self._name(getattr(foot.leg, role)) for role in ("pelvis", "hip", "knee", "ankle", "toe")
                    },
                    "contact_fraction": float(np.mean(foot.contact)),
                    "intervals": frames(foot.intervals),
                    "footstrikes": frames(foot.footstrikes),
                    "toe_offs": frames(foot.toe_offs),
                    "clearance": dict(zip((self._name(p) for p in foot.leg.foot_points), foot.clearance.tolist())),
                }
                for foot in self.feet
            ],
            "airborne": frames(self.airborne()),
        }

    def __repr__(self) -> str:
        return f"Contacts({self.source!r}: {self.frame_count} frames, {len(self.feet)} feet, floor={self.floor:.6g})"

    def _name(self, point: int) -> str:
        return self.point_names[point] if self.point_names else str(point)

    def to_csv(self) -> str:
        """One row per frame: file frame, seconds, 1/0 contact of each foot, and 1/0 airborne."""
        first_frame = self.first_frame
        header = ["frame", "seconds"] + [f"{foot.leg.side} contact" for foot in self.feet] + ["airborne"]
        flags = np.array([foot.contact for foot in self.feet]).T.astype(int)
        airborne = (~flags.any(axis=1)).astype(int)
        lines = [",".join(header)]
        for k in range(self.frame_count):
            row = [str(k + first_frame), repr(round(k * self.frame_time, 9))]
            lines.append(",".join(row + [str(v) for v in flags[k]] + [str(airborne[k])]))
        return "\n".join(lines) + "\n"


def foot_pitch(points: np.ndarray, leg: Leg, up: int) -> np.ndarray:
    """The elevation (radians, frames,) of the vector from the ankle to the toe above the horizontal, from world
    points (frames, points, 3)."""
    foot = points[:, leg.toe] - points[:, leg.ankle]
    length = np.linalg.norm(foot, axis=-1)
    return np.arcsin(np.clip(foot[:, up] / np.where(length > 0, length, 1.0), -1.0, 1.0))


def _speeds(points: np.ndarray, up: int, frame_time: float, cutoff: float, scale: float) -> np.ndarray:
    """Horizontal speeds (frames, points) in body heights per second of world points (frames, points, 3), after a
    Gaussian low-pass at ``cutoff`` Hz (0: none)."""
    horizontal = points[..., [a for a in range(3) if a != up]]
    if cutoff > 0 and len(points) > 1:
        horizontal = gaussian_filter1d(horizontal, sigma_seconds(cutoff) / frame_time, axis=0, mode="nearest")
    if len(points) < 2:
        return np.zeros(points.shape[:2])
    velocity = np.gradient(horizontal, axis=0) / frame_time
    return np.linalg.norm(velocity, axis=-1) / scale


def detect_contacts(motion: Motion, rule: ContactRule | None = None, *, floor: float | None = None) -> Contacts:
    """The contacts of both feet of ``motion`` by the contact rule (see the module docstring).

    Parameters
    ----------
    motion : Motion
    rule : ContactRule, optional
        Default ``CONTACT_RULE``.
    floor : float, optional
        Floor height (file units along the up axis); default :func:`floor_height`.
    """
    rule = rule or CONTACT_RULE
    legs = find_legs(motion)
    up, scale, dt = motion.up_axis(), motion.body_height(), motion.frame_time
    positions = motion.world_positions()
    floor = floor_height(motion, legs) if floor is None else float(floor)
    raised = [(positions[:, list(leg.foot_points), up] - floor) / scale for leg in legs]  # (frames, points) each
    down = [heights.min(axis=1) <= rule.height_on for heights in raised]
    enough = max(3, round(0.02 * motion.frame_count))
    clearances = []
    for k, heights in enumerate(raised):
        source = k if down[k].sum() >= enough else int(np.argmax([d.sum() for d in down]))
        reference = raised[source][down[source]] if down[source].any() else raised[source]
        level = np.percentile(reference, FLOOR_PERCENTILE, axis=0)
        if reference.shape[1] != heights.shape[1]:  # feet of different shapes: the foot's own lowest frames
            level = np.percentile(heights, FLOOR_PERCENTILE, axis=0)
        clearances.append(level)
    feet = []
    for leg, heights, clearance in zip(legs, raised, clearances):
        above = heights - clearance
        speed = _speeds(positions[:, list(leg.foot_points)], up, dt, rule.cutoff, scale)
        planted = np.any((above <= rule.height_on) & (speed <= rule.speed_on), axis=1)
        loose = np.any((above <= rule.height_off) & (speed <= rule.speed_off), axis=1)
        runs, _ = label(loose)
        contact = np.isin(runs, np.unique(runs[planted])) & (runs > 0)
        contact = _tidy(contact, round(rule.max_gap / dt), round(rule.min_duration / dt))
        feet.append(
            FootContacts(
                leg,
                contact,
                _planted_spans(contact, planted),
                heights.min(axis=1),
                above.min(axis=1),
                foot_pitch(positions, leg, up),
                speed.min(axis=1),
                clearance,
            )
        )
    return Contacts(
        tuple(feet), floor, up, scale, dt, rule, motion.source, motion.skeleton.point_names, motion.first_frame
    )
