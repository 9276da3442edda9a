"""Motions made for tests that several test modules share (paths and CLI helpers are in conftest.py)."""

import json
import re
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from mocapshape.feet.contacts import ContactRule, detect_contacts
from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh
from mocapshape.model import editing
from mocapshape.model.motion import Motion
from mocapshape.model.skeleton import EndSite, Skeleton

from conftest import CONTACT_REFERENCES


def rotation_gaps_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.linalg.norm(so3.log(np.swapaxes(a, -1, -2) @ b), axis=-1))


def relisted(motion: Motion) -> Motion:
    """The same animation listed otherwise: the root's children in reverse order, the root's rotation channels
    before its position channels, and the first child's rotations in another Euler order."""
    skeleton = motion.skeleton
    root = int(np.flatnonzero(skeleton.parents < 0)[0])
    order: list[int] = []

    def visit(joint, children_reversed):
        order.append(joint)
        children = skeleton.children(joint)
        for child in reversed(children) if children_reversed else children:
            visit(child, False)

    visit(root, True)
    new_index = {old: new for new, old in enumerate(order)}
    channels = [skeleton.channels[j] for j in order]
    root_channels = channels[0]
    channels[0] = tuple(c for c in root_channels if "rotation" in c) + tuple(
        c for c in root_channels if "position" in c
    )
    layout = Skeleton(
        tuple(skeleton.joint_names[j] for j in order),
        np.array([new_index[skeleton.parents[j]] if skeleton.parents[j] >= 0 else -1 for j in order]),
        skeleton.offsets[order],
        tuple(channels),
        tuple(sorted((EndSite(new_index[e.parent], e.offset) for e in skeleton.end_sites), key=lambda e: e.parent)),
    )
    columns = []
    for new, old in enumerate(order):
        start = skeleton.channel_starts[old]
        columns += [start + skeleton.channels[old].index(c) for c in channels[new]]
    moved = Motion(layout, motion.channel_values[:, columns], motion.frame_time, motion.source)
    first_child = layout.joint_names[1]
    current = layout.rotation_order(1)
    other = "".join(reversed(current)) if len(current) == 3 else None
    return editing.with_euler_order(moved, other, [first_child]) if other else moved


# the anatomical names of the CMU skeleton's side joints (CMU stem after Left/Right/L/R -> name in the variants)
ANATOMY = {
    "HipJoint": "Pelvis",
    "UpLeg": "Hip",
    "Leg": "Knee",
    "Foot": "Ankle",
    "ToeBase": "Toe",
    "Shoulder": "Clavicle",
    "Arm": "Shoulder",
    "ForeArm": "Elbow",
    "Hand": "Wrist",
    "FingerBase": "Hand",
    "HandIndex1": "Index",
    "Fingers": "Fingers",
    "Thumb": "Thumb",
}
# how each naming convention writes side (L or R) and stem
STYLES = {
    "lHip": lambda side, stem: f"{side.lower()}{stem}",
    "l_hip": lambda side, stem: f"{side.lower()}_{stem.lower()}",
    "Hip.L": lambda side, stem: f"{stem}.{side}",
    "Hip_L": lambda side, stem: f"{stem}_{side}",
    "HipL": lambda side, stem: f"{stem}{side}",
    "mixamorig:LeftArm": lambda side, stem: f"mixamorig:{'Left' if side == 'L' else 'Right'}{stem}",
    "lhand": lambda side, stem: f"{side.lower()}{stem.lower()}",
}


def cmu_style(motion: Motion, style: str) -> Motion:
    """A CMU-skeleton motion with its side joints renamed in ``style`` (lHip/rHip, lKnee/rKnee, lShoulder...)."""
    mapping = {}
    for name in motion.skeleton.joint_names:
        found = re.fullmatch(r"(Left|Right|L|R)([A-Z]\w*)", name)
        if found:
            side, stem = found.group(1)[0], found.group(2)
            mapping[name] = STYLES[style](side, ANATOMY[stem])
    assert len(mapping) == 24
    return editing.renamed(motion, mapping)


# Resampled copies made independently of the code under test: scipy's Slerp on each joint's rotations (from its own
# Euler order) and linear interpolation of position channels, written back as Euler angles by scipy.
def resampled(motion: Motion, times: np.ndarray, frame_time: float) -> Motion:
    """``motion`` at fractional frames ``times`` by scipy's Slerp (rotations) and linear interpolation
    (positions), written with ``frame_time``."""
    skeleton, values = motion.skeleton, motion.channel_values
    frames = np.arange(motion.frame_count)
    out = np.empty((len(times), values.shape[1]))
    for joint, channels in enumerate(skeleton.channels):
        start = skeleton.channel_starts[joint]
        rotation_columns = [start + k for k, c in enumerate(channels) if c.endswith("rotation")]
        position_columns = [start + k for k, c in enumerate(channels) if c.endswith("position")]
        for column in position_columns:
            out[:, column] = np.interp(times, frames, values[:, column])
        if rotation_columns:
            order = skeleton.rotation_order(joint)
            rotations = Rotation.from_euler(order, values[:, rotation_columns], degrees=True)
            out[:, rotation_columns] = Slerp(frames, rotations)(times).as_euler(order, degrees=True)
    return Motion(skeleton, out, frame_time, motion.source)


def at_rate(motion: Motion, fps: float) -> Motion:
    """The motion resampled to ``fps`` frames per second over its duration."""
    count = round(motion.duration * fps) + 1
    return resampled(motion, np.linspace(0, motion.frame_count - 1, count), motion.duration / (count - 1))


def retimed(motion: Motion, amplitude: float = 0.05) -> Motion:
    """``motion o phi`` with phi(t) = t + amplitude sin(2 pi t), on the same frames."""
    theta = np.linspace(0, 1, motion.frame_count)
    return resampled(
        motion, (theta + amplitude * np.sin(2 * np.pi * theta)) * (motion.frame_count - 1), motion.frame_time
    )


def footstrike_errors(name: str, path: Path, rule: ContactRule | None = None) -> tuple[list[float], list[int]]:
    """Against the Zeni reference ``tests/data/contacts/<name>.json`` of the clip at ``path``: per reference
    footstrike, the nearest detected footstrike of that foot minus it, in frames at 30 fps; and the detected
    footstrikes inside the reference's complete range with no reference within 6 frames at 30 fps."""
    reference = json.loads((CONTACT_REFERENCES / f"{name}.json").read_text())
    first = reference["first_frame_used"]
    motion = read_bvh(path)[first:]
    found = detect_contacts(motion, rule)
    per_30fps = motion.fps / 30
    errors, extra = [], []
    low, high = reference["complete_range"]
    for foot in found.feet:
        strikes = foot.footstrikes + first
        expected = np.array(reference[f"{foot.leg.side}_footstrikes"])
        edges = np.array(reference.get("edge_events", {}).get(f"{foot.leg.side}_footstrikes", []), int)
        for frame in expected:
            errors.append(float(np.min(np.abs(strikes - frame)) if len(strikes) else np.inf) / per_30fps)
            errors[-1] *= np.sign(strikes[np.argmin(np.abs(strikes - frame))] - frame) if len(strikes) else 1
        known = np.concatenate([expected, edges])
        extra += [int(s) for s in strikes if low <= s <= high and np.min(np.abs(known - s)) > 6 * per_30fps]
    return errors, extra
