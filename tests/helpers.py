"""Motions made for tests that several test modules share (paths and CLI helpers are in conftest.py)."""

import re

import numpy as np

from mocapshape.geometry import so3
from mocapshape.model import editing
from mocapshape.model.motion import Motion
from mocapshape.model.skeleton import EndSite, Skeleton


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
