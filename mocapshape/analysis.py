"""Motions as curves on (R^3)^P x SO(3)^J: their SRVs, elastic distances and time alignment.

Conventions
- The group curve of a motion: the translation of every joint with position channels (file length unit) and the
  local rotation of every joint with rotation channels; theta_i = i / (frames - 1).
- Inner product (a design choice): each rotation joint's weight is 1 (so |xi| is in radians per unit parameter)
  unless set; translations get ``translation_weight``, by default 1 / L^2 with L the rest-pose span of the
  skeleton (the largest distance between two of its points), so moving one body span counts like turning one
  radian. 0 leaves the root path out. Excluded joints get weight 0.
- Warps act on the second motion: ``distance(a, b)`` finds phi with ``b o phi`` nearest ``a``. The symmetric
  value is the mean of both directions.

Public names: Settings, MotionCurve, motion_curve, compare, per_joint, align_time, PairResult, warp_report,
read_joint_weights.
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .elastic import ElasticResult, Warp, elastic_distance, parametrized_distance, warp_cost
from .errors import InputNotFoundError, MotionDataError, SkeletonMismatchError
from .groupcurve import GroupCurve, sample
from .motion import Motion
from .srv import srv_transform

REPORT_VERSION = 1  # of every JSON report mocapshape writes


@dataclass(frozen=True)
class Settings:
    """How motions are compared. Weights are per joint; see the module docstring for defaults."""

    translation_weight: float | None = None
    joint_weights: dict = field(default_factory=dict)
    joints: tuple[str, ...] | None = None
    exclude: tuple[str, ...] = ()
    align: bool = True
    max_step: int = 7
    coarse_to_fine: bool = True
    band: int = 12

    def describe(self, skeleton) -> dict:
        return {
            "translation_weight": translation_weight(skeleton, self),
            "translation_weight_rule": "given" if self.translation_weight is not None else "1/L^2, L = rest-pose span",
            "joint_weights": {name: w for name, w in zip(factor_names(skeleton), factor_weights(skeleton, self))},
            "align": self.align,
            "slopes": f"coprime steps (a, b), a, b <= {self.max_step}",
            "coarse_to_fine": self.coarse_to_fine,
            "band": self.band,
            "direction": "warp acts on the second motion; 'distance' is the mean of both directions",
        }


def translation_weight(skeleton, settings: Settings) -> float:
    if settings.translation_weight is not None:
        return float(settings.translation_weight)
    return 1.0 / skeleton.characteristic_length() ** 2


def factor_names(skeleton) -> list[str]:
    """One label per factor of the group: ``"<joint> position"`` for translations, then joint names."""
    return ([f"{skeleton.joint_names[j]} position" for j in skeleton.position_joints]
            + [skeleton.joint_names[j] for j in skeleton.rotation_joints])


def factor_weights(skeleton, settings: Settings) -> np.ndarray:
    """Weight of each factor, shape (P + J,)."""
    known = set(skeleton.joint_names)
    for name in list(settings.joint_weights) + list(settings.joints or ()) + list(settings.exclude):
        if name not in known:
            raise MotionDataError(f"no joint named {name!r} in the skeleton")
    chosen = set(settings.joints) if settings.joints else known
    chosen -= set(settings.exclude)
    translation = translation_weight(skeleton, settings)
    weights = [translation if skeleton.joint_names[j] in chosen else 0.0 for j in skeleton.position_joints]
    weights += [float(settings.joint_weights.get(skeleton.joint_names[j], 1.0)) if skeleton.joint_names[j] in chosen
                else 0.0 for j in skeleton.rotation_joints]
    if not any(weights):
        raise MotionDataError("every joint has weight 0; nothing left to compare")
    return np.array(weights)


@dataclass(frozen=True, eq=False)
class MotionCurve:
    """A motion's group curve and SRV under given weights, computed once and reused for every pair."""

    motion: Motion
    curve: GroupCurve
    coordinate_weights: np.ndarray
    q: np.ndarray


def motion_curve(motion: Motion, settings: Settings, skeleton=None) -> MotionCurve:
    """The group curve and SRV of ``motion``; weights from ``skeleton`` (default the motion's own)."""
    if motion.frame_count < 2:
        raise MotionDataError(f"{motion.source}: needs at least two frames, has {motion.frame_count}")
    curve = GroupCurve(motion.positions(), motion.rotations())
    weights = np.repeat(factor_weights(skeleton or motion.skeleton, settings), 3)
    with np.errstate(all="ignore"):
        q = srv_transform(curve, weights)
    if not np.all(np.isfinite(q)):
        raise MotionDataError(f"{motion.source}: position values too large to compute with (velocities overflow)")
    return MotionCurve(motion, curve, weights, q)


def check_same_skeleton(a: Motion, b: Motion) -> None:
    difference = a.skeleton.first_difference(b.skeleton)
    if difference:
        raise SkeletonMismatchError(f"{a.source} and {b.source} do not share a skeleton: {difference}")


@dataclass(frozen=True)
class PairResult:
    """Distances between two motions. ``forward`` warps b onto a, ``backward`` a onto b."""

    forward: ElasticResult
    backward: ElasticResult | None
    unaligned: float

    @property
    def distance(self) -> float:
        """The reported value: mean of both directions when both exist."""
        if self.backward is None:
            return self.forward.distance
        return 0.5 * (self.forward.distance + self.backward.distance)


def compare(a: MotionCurve, b: MotionCurve, settings: Settings, *, both_directions: bool = True) -> PairResult:
    """Elastic and unaligned distances between two prepared motions of one skeleton."""
    check_same_skeleton(a.motion, b.motion)
    weights = a.coordinate_weights
    unaligned = parametrized_distance(a.q, b.q, weights)
    if not settings.align:
        identity = ElasticResult(unaligned, Warp.identity(), warp_cost(a.q, b.q, weights, Warp.identity()))
        return PairResult(identity, identity if both_directions else None, unaligned)
    options = dict(max_step=settings.max_step, coarse_to_fine=settings.coarse_to_fine, band=settings.band)
    forward = elastic_distance(a.q, b.q, weights, **options)
    backward = elastic_distance(b.q, a.q, weights, **options) if both_directions else None
    return PairResult(forward, backward, unaligned)


def per_joint(result: ElasticResult, skeleton) -> list[dict]:
    """Each factor's share of the squared distance, largest first."""
    squared = result.per_coordinate.reshape(-1, 3).sum(axis=1)
    total = squared.sum()
    rows = [{"joint": name, "squared": float(s), "share": float(s / total) if total > 0 else 0.0}
            for name, s in zip(factor_names(skeleton), squared)]
    return sorted(rows, key=lambda row: -row["squared"])


def align_time(reference: Motion, moving: Motion, settings: Settings):
    """Retime ``moving`` onto ``reference``'s frame grid and frame time by the optimal warp.

    Returns (aligned motion, fractional frame of ``moving`` for each frame of ``reference``, PairResult).
    """
    check_same_skeleton(reference, moving)
    a = motion_curve(reference, settings)
    b = motion_curve(moving, settings, skeleton=reference.skeleton)
    pair = compare(a, b, settings, both_directions=False)
    frames_of_moving = pair.forward.warp(np.arange(reference.frame_count) / (reference.frame_count - 1))
    frames_of_moving = frames_of_moving * (moving.frame_count - 1)
    retimed = sample(b.curve, frames_of_moving)
    aligned = moving.with_pose(retimed.positions, retimed.rotations, frame_time=reference.frame_time,
                               reference_frames=np.rint(frames_of_moving))
    return aligned, frames_of_moving, pair


def read_joint_weights(path) -> dict:
    """Joint weights from a JSON object ``{"joint": weight}`` or lines ``joint,weight`` / ``joint weight``."""
    if not Path(path).is_file():
        raise InputNotFoundError(f"{path}: no such joint-weights file")
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise MotionDataError(f"{path}: a joint-weights file must be UTF-8 text (JSON or lines 'joint,weight')") from None
    if text.lstrip().startswith("{"):
        try:
            weights = json.loads(text)
        except json.JSONDecodeError as error:
            raise MotionDataError(f"{path}:{error.lineno}: not valid JSON ({error.msg})") from None
        items = list(weights.items())
        lines = [None] * len(items)
    else:
        items, lines = [], []
        for number, line in enumerate(text.splitlines(), 1):
            if line.strip() and not line.lstrip().startswith("#"):
                name, _, value = line.strip().rpartition("," if "," in line else " ")
                items.append((name.strip(), value.strip()))
                lines.append(number)
    result = {}
    for (name, value), number in zip(items, lines):
        try:
            weight = float(value)
            if not (np.isfinite(weight) and weight >= 0):
                raise ValueError
        except (TypeError, ValueError):
            where = f"{path}:{number}" if number else str(path)
            raise MotionDataError(f"{where}: weight of {name!r} must be a non-negative number, got {value!r}") from None
        result[name] = weight
    return result


def warp_report(reference: Motion, moving: Motion, frames_of_moving: np.ndarray, pair: PairResult,
                settings: Settings) -> dict:
    """JSON-ready description of an alignment: the warp per frame of the reference and the distances."""
    return {
        "version": REPORT_VERSION,
        "reference": reference.source,
        "moving": moving.source,
        "reference_frames": reference.frame_count,
        "moving_frames": moving.frame_count,
        "frames_of_moving": frames_of_moving.tolist(),
        "distance_before": pair.unaligned,
        "distance_after": pair.forward.distance,
        "settings": settings.describe(reference.skeleton),
    }
