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

from mocapshape.errors import ArgumentError
from mocapshape.feet.contacts import CONTACT_RULE, ContactRule, detect_contacts, find_legs, intervals_of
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


def test_the_report_names_every_foot_and_frame_in_file_frames(walk):
    """The JSON report and the CSV of the synthetic walk cut at file frame 30: frames shifted by 30, the rule's
    thresholds, each foot's joints by name, and one CSV row per frame."""
    cut = walk[30:]
    found = detect_contacts(cut)
    report = found.to_dict()
    left = found.feet[0]
    keys = {"file", "frames", "first_frame", "frame_time", "up_axis", "body_height", "floor", "units", "rule", "feet"}
    assert set(report) == keys | {"airborne"}
    assert (report["file"], report["frames"], report["first_frame"], report["up_axis"]) == ("synthetic", 510, 30, "Y")
    assert report["frame_time"] == 1 / FPS and report["body_height"] == cut.body_height() and report["floor"] == 0.0
    assert report["units"] == (
        "frames are 0-based file frames, intervals [start, stop); heights in file units; clearances in body heights"
    )
    assert {k: v for k, v in report["rule"].items() if k != "units"} == {
        "height_on": 0.02,
        "height_off": 0.04,
        "speed_on": 0.15,
        "speed_off": 0.75,
        "min_duration": 0.05,
        "max_gap": 0.05,
        "cutoff": 6.0,
    }
    assert report["rule"]["units"].startswith("heights in body heights above each foot point's ground level")
    first = report["feet"][0]
    assert first["side"] == "left" and first["joints"] == {
        "pelvis": "Hips",
        "hip": "LeftUpLeg",
        "knee": "LeftLeg",
        "ankle": "LeftFoot",
        "toe": "LeftFoot End Site",
    }
    assert (
        first["intervals"] == (left.intervals + 30).tolist()
        and first["footstrikes"] == (left.footstrikes + 30).tolist()
    )
    assert first["toe_offs"] == (left.toe_offs + 30).tolist() and first["contact_fraction"] == np.mean(left.contact)
    assert list(first["clearance"]) == ["LeftFoot", "LeftFoot End Site"]
    assert report["feet"][1]["intervals"] == [[30, 540]] and report["airborne"] == []
    lines = found.to_csv().splitlines()
    assert lines[0] == "frame,seconds,left contact,right contact,airborne" and len(lines) == 511
    k = int(left.footstrikes[0])
    assert lines[1 + k] == f"{30 + k},{round(k / FPS, 9)!r},1,1,0" and lines[1 + k - 1].endswith(",0,1,0")
    assert repr(found) == "Contacts('synthetic': 510 frames, 2 feet, floor=0)"


def test_gaps_are_filled_and_short_contacts_dropped_by_hand():
    """max_gap 3 fills the lifts of 1 and 2 frames between contacts (not at the clip's ends), min_duration 3 then
    drops the runs of 1 and 2 frames."""
    from mocapshape.feet.contacts import _planted_spans, _tidy

    mask = np.array([0, 1, 1, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 1, 1], bool)
    tidy = _tidy(mask, 3, 3)
    assert tidy.astype(int).tolist() == [0, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0]
    assert _tidy(np.array([0, 1, 1, 1, 0, 0, 0], bool), 5, 1).astype(int).tolist() == [0, 1, 1, 1, 0, 0, 0]
    contact = np.array([1, 1, 1, 1, 0, 1, 1, 1, 1, 1], bool)
    planted = np.array([0, 1, 1, 0, 0, 0, 0, 0, 0, 0], bool)  # the second contact holds no planted frame
    assert _planted_spans(contact, planted).astype(int).tolist() == [0, 1, 1, 0, 0, 1, 1, 1, 1, 1]


def test_foot_pitch_and_speeds_by_hand():
    """A toe 1 ahead of and 1 below its ankle pitches -45 degrees, one straight ahead 0, one above +30; points
    moving 3 units/s horizontally (and any speed vertically) at scale 1.5 move 2 body heights/s, filtered or not
    (a constant velocity passes the low-pass unchanged away from the ends)."""
    from mocapshape.feet.contacts import Leg, _speeds, foot_pitch

    leg = Leg("left", 0, 0, 0, 0, (0, 1), 1)
    points = np.zeros((3, 2, 3))
    points[:, 1] = [[0.0, -1.0, 1.0], [0.0, 0.0, 2.0], [0.0, 0.5, np.sqrt(0.75)]]
    np.testing.assert_allclose(foot_pitch(points, leg, 1), [-np.pi / 4, 0.0, np.pi / 6], atol=1e-15)
    t = np.arange(40) / 20
    moving = np.stack([3 * t, 7 * t**2, 0 * t], axis=-1)[:, None].repeat(2, axis=1)
    np.testing.assert_allclose(_speeds(moving, 1, 1 / 20, 0.0, 1.5), 2.0, rtol=1e-12)
    np.testing.assert_allclose(_speeds(moving, 1, 1 / 20, 6.0, 1.5)[10:30], 2.0, rtol=1e-9)
    assert _speeds(moving[:1], 1, 1 / 20, 6.0, 1.5).tolist() == [[0.0, 0.0]]


def test_airborne_is_where_no_foot_touches_by_hand(walk):
    found = detect_contacts(walk)
    left = found.feet[0]
    lifted = replace(found.feet[1], contact=np.zeros(len(left.contact), bool))
    alone = replace(found, feet=(left, lifted))
    assert alone.airborne().tolist() == intervals_of(~left.contact).tolist()
    assert found.airborne().tolist() == []


def test_the_rule_refuses_negative_or_missing_thresholds_and_off_below_on():
    assert ContactRule(height_on=0.0, speed_on=0.0).height_on == 0.0  # 0 is a threshold too
    assert ContactRule(height_on=0.04, height_off=0.04, speed_on=0.75).speed_off == 0.75  # equal is hysteresis 0
    for name in ("height_on", "speed_off", "cutoff"):
        for bad in (-0.01, float("inf")):
            with pytest.raises(ArgumentError, match=rf"^contact rule: {name} must be a finite number >= 0, got "):
                ContactRule(**{name: bad})
    message = r"^contact rule: the 'off' thresholds must be at least the 'on' ones \(hysteresis\)$"
    with pytest.raises(ArgumentError, match=message):
        ContactRule(speed_on=0.8)


def test_skeletons_without_two_legs_are_one_clear_error():
    """No two leaves; two leaves whose paths part too low (one foot's heel and toe); a leg too short for a hip, a
    knee and an ankle."""
    from mocapshape.errors import MotionDataError
    from mocapshape.model.skeleton import EndSite, Skeleton

    def motion(offsets, parents, ends):
        skeleton = Skeleton(
            tuple(f"j{k}" for k in range(len(parents))),
            np.array(parents),
            np.array(offsets, float),
            (("Xposition", "Yposition", "Zposition"),) + ((),) * (len(parents) - 1),
            tuple(EndSite(p, o) for p, o in ends),
        )
        return Motion(skeleton, np.zeros((4, 3)), 0.1, "m")

    single = motion([[0, 0, 0], [0, -10, 0]], [-1, 0], [(1, (0.0, -1.0, 0.0))])
    with pytest.raises(MotionDataError, match=r"^m: the skeleton has no two leaves to be feet$"):
        find_legs(single)
    heel_and_toe = motion(
        [[0, 0, 0], [0, -10, 0], [0, -10, 0]],
        [-1, 0, 1],
        [(2, (0.0, 40.0, 0.0)), (2, (0.0, -1.0, 0.0)), (2, (0.0, -1.0, 1.0))],  # every leaf on one joint
    )
    with pytest.raises(MotionDataError, match=r"^m: found no two feet whose legs part at a pelvis$"):
        find_legs(heel_and_toe)
    short = motion([[0, 0, 0], [5, -10, 0], [-5, -10, 0]], [-1, 0, 0], [(1, (0.0, -10.0, 0.0)), (2, (0.0, -10.0, 0.0))])
    with pytest.raises(MotionDataError, match=r"^m: a leg needs a hip, a knee and an ankle below the pelvis$"):
        find_legs(short)
