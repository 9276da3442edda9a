"""Contacts on a synthetic foot path whose plants are known by construction; each threshold of the rule, moved
across the value the path was built around, flips exactly the contact it should.

The skeleton stands still; its ankles carry position channels, so each foot goes where the test puts it. The right
foot is planted at the floor (height 0) for the whole clip, which puts the floor at 0; the left foot, in body
heights H and seconds at 120 fps, swings at 2 H/s 0.2 H above the floor between five stances:

- A, frames 60-120: on the floor, sliding at 0.5 H/s for 20 frames (slower than speed_off 0.75, faster than
  speed_on 0.15), then still: one contact, from the slide's start (the loose thresholds hold it) to 120;
- B, 180-240: on the floor, sliding at 0.3 H/s throughout: loose but never planted, so no contact;
- C, 300-360: still, 0.03 H above the floor (within height_off 0.04, not within height_on 0.02): no contact;
- D, 420-480: still at 0.03 H for 20 frames, then on the floor: one contact from 420 (height_off holds it).
"""

from dataclasses import replace

import numpy as np
import pytest

from mocapshape.feet.contacts import CONTACT_RULE, detect_contacts, find_legs
from mocapshape.io.bvh_parse import parse_bvh
from mocapshape.model.motion import Motion

FPS = 120
SKELETON = (
    """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tJOINT Head
\t\t{
\t\t\tOFFSET 0 50 0
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 10 0
\t\t\t}
\t\t}
\t}
"""
    + "".join(
        f"""\tJOINT {side}UpLeg
\t{{
\t\tOFFSET {x} 0 0
\t\tJOINT {side}Leg
\t\t{{
\t\t\tOFFSET 0 -45 0
\t\t\tJOINT {side}Foot
\t\t\t{{
\t\t\t\tOFFSET 0 -45 0
\t\t\t\tCHANNELS 3 Xposition Yposition Zposition
\t\t\t\tEnd Site
\t\t\t\t{{
\t\t\t\t\tOFFSET 0 -5 10
\t\t\t\t}}
\t\t\t}}
\t\t}}
\t}}
"""
        for side, x in (("Left", 10), ("Right", -10))
    )
    + "}\nMOTION\nFrames: 1\nFrame Time: 0.0083333333\n"
    + " ".join(["0"] * 12)
    + "\n"
)

# (first frame, last frame + 1, toe height in body heights, horizontal speed in body heights per second)
SEGMENTS = [
    (0, 60, 0.2, 2.0),
    (60, 80, 0.0, 0.5),  # A: the slide
    (80, 120, 0.0, 0.0),  # A: still
    (120, 180, 0.2, 2.0),
    (180, 240, 0.0, 0.3),  # B
    (240, 300, 0.2, 2.0),
    (300, 360, 0.03, 0.0),  # C
    (360, 420, 0.2, 2.0),
    (420, 440, 0.03, 0.0),  # D: hovering
    (440, 480, 0.0, 0.0),  # D: down
    (480, 540, 0.2, 2.0),
]
ROOT_HEIGHT = 100.0
TOE = np.array([0.0, -5.0, 10.0])  # the End Site below each ankle


def synthetic_walk() -> Motion:
    layout = parse_bvh(SKELETON).skeleton
    frames = SEGMENTS[-1][1]
    values = np.zeros((frames, layout.channel_count))
    values[:, 1] = ROOT_HEIGHT
    height = Motion(layout, values.copy(), 1 / FPS).body_height()
    toe_height, speed = np.zeros(frames), np.zeros(frames)
    for start, stop, lift, pace in SEGMENTS:
        toe_height[start:stop], speed[start:stop] = lift * height, pace * height
    forward = np.concatenate([[0.0], np.cumsum(speed[1:] / FPS)])
    names = layout.joint_names
    for side, x, toe in (("Left", 10.0, np.stack([0 * forward, toe_height, forward], 1)), ("Right", -10.0, None)):
        if toe is None:
            toe = np.zeros((frames, 3))
        knee = np.array([x, ROOT_HEIGHT - 45.0, 0.0])
        ankle = toe - TOE - knee  # the ankle's position channels replace its offset from the knee
        start = layout.channel_starts[names.index(f"{side}Foot")]
        values[:, start : start + 3] = ankle
    return Motion(layout, values, 1 / FPS, "synthetic")


@pytest.fixture(scope="module")
def walk():
    return synthetic_walk()


def left_contacts(walk, **change):
    found = detect_contacts(walk, replace(CONTACT_RULE, **change))
    left, right = found.feet
    assert left.leg.side == "left" and right.leg.side == "right"
    assert found.floor == pytest.approx(0.0, abs=1e-9) and right.contact.all() and right.planted.all()
    return left


def stance(foot, start: int, stop: int) -> bool:
    """Whether the foot is in contact in the middle of the stance [start, stop)."""
    return bool(foot.contact[(start + stop) // 2])


def test_the_synthetic_walk_is_what_it_says(walk):
    heights = walk.world_positions()[:, :, 1]
    toe = walk.skeleton.point_names.index("LeftFoot End Site")
    scale = walk.body_height()
    np.testing.assert_allclose(heights[60:120, toe], 0.0, atol=1e-12)
    np.testing.assert_allclose(heights[300:360, toe] / scale, 0.03, rtol=1e-12)
    legs = find_legs(walk)
    assert [walk.skeleton.joint_names[leg.ankle] for leg in legs] == ["LeftFoot", "RightFoot"]
    assert walk.up_axis() == 1


def test_the_default_rule_finds_the_known_contacts(walk):
    """Contacts in A and D only, each starting where its loose part starts (a few frames after 60, where the 6 Hz
    low-pass of the speed leaves the swing; exactly at 420) and ending where the swing begins."""
    left = left_contacts(walk)
    assert [stance(left, a, b) for a, b in ((60, 120), (180, 240), (300, 360), (420, 480))] == [1, 0, 0, 1]
    strikes, offs = left.footstrikes.tolist(), left.toe_offs.tolist()
    assert len(strikes) == 2 and 60 <= strikes[0] <= 68 and strikes[1] == 420, strikes
    assert len(offs) == 2 and 112 <= offs[0] <= 120 and 472 <= offs[1] <= 480, offs
    assert left.planted[85:115].all() and not left.planted[60:70].any() and not left.planted[420:440].any()


@pytest.mark.parametrize(
    "change, flips",
    [
        ({"speed_on": 0.35}, "B"),  # the slide at 0.3 H/s becomes planted
        ({"height_on": 0.035}, "C"),  # the hover at 0.03 H becomes planted
        ({"speed_off": 0.45}, "A later"),  # the slide at 0.5 H/s no longer holds the contact
        ({"height_off": 0.025}, "D later"),  # the hover at 0.03 H no longer holds the contact
    ],
    ids=lambda value: ",".join(f"{k}={v}" for k, v in value.items()) if isinstance(value, dict) else value,
)
def test_each_threshold_moved_across_the_path_flips_its_contact(walk, change, flips):
    left = left_contacts(walk, **change)
    stances = [stance(left, a, b) for a, b in ((60, 120), (180, 240), (300, 360), (420, 480))]
    strikes = left.footstrikes.tolist()
    if flips == "B":
        assert stances == [1, 1, 0, 1] and any(180 <= s <= 190 for s in strikes), strikes
    elif flips == "C":
        assert stances == [1, 0, 1, 1] and any(300 <= s <= 310 for s in strikes), strikes
    elif flips == "A later":
        assert stances == [1, 0, 0, 1] and 72 <= strikes[0] <= 82, strikes
    else:
        assert stances == [1, 0, 0, 1] and strikes[1] == 440, strikes
