"""Foot contacts: legs from the tree, the floor, the contact rule against independently found footstrikes, jumps.

The references in tests/data/contacts/ were computed by Zeni et al.'s (2008) coordinate method on Blender's reading
of the files (not ours): see tests/data/contacts/README.md.
"""

import json
from dataclasses import replace

import numpy as np
import pytest

from mocapshape.errors import MotionDataError
from mocapshape.feet.contacts import (
    CONTACT_RULE,
    ContactRule,
    FootContacts,
    detect_contacts,
    find_legs,
    floor_height,
    intervals_of,
    mask_of,
)
from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh, write_bvh
from mocapshape.model import editing
from mocapshape.model.skeleton import Skeleton

from conftest import CONTACT_REFERENCES, FIXTURES, run_cli, shared
from helpers import cmu_style, footstrike_errors

WALKS = {
    "cmu_12_01_walk": "cmu_pybvh/cmu_12_01_walk.bvh",
    "neutral_01_000": "xia_dme/neutral_01_000.bvh",
    "sexy_01_000": "xia_dme/sexy_01_000.bvh",
    "sexy_01_001": "xia_dme/sexy_01_001.bvh",
    "strutting_01_000": "xia_dme/strutting_01_000.bvh",
    **{f"dataset-1_walk_{s}_001": f"bandai1/dataset-1_walk_{s}_001.bvh" for s in ("angry", "happy", "normal", "old")},
    **{f"dataset-1_walk_{s}_001": f"bandai1/dataset-1_walk_{s}_001.bvh" for s in ("sad", "tired")},
}


def test_footstrikes_agree_with_the_independent_reference_within_2_frames_at_30_fps():
    """93 footstrikes of 11 walks (CMU 12_01, four Xia walks, six Bandai-Namco walks): every one is found within 2
    frames at 30 fps, 0.5 frames after on average (the README's figures), and no footstrike is found where the
    reference has none."""
    errors, extra = [], []
    for name, clip in WALKS.items():
        found, spurious = footstrike_errors(name, shared(clip))
        errors += found
        extra += [(name, frame) for frame in spurious]
    errors = np.array(errors)
    assert len(errors) == 93
    assert np.abs(errors).max() <= 2, errors
    assert errors.mean() == pytest.approx(0.5, abs=0.05), errors.mean()
    assert not extra, extra


@pytest.mark.parametrize(
    "change",
    [
        {"speed_off": 0.6},
        {"speed_off": 1.0},
        {"cutoff": 12.0},
        {"height_on": 0.015},
        {"height_on": 0.03},
        {"height_off": 0.06},
        {"speed_on": 0.1},
        {"speed_on": 0.25},
    ],
    ids=lambda change: ",".join(f"{k}={v}" for k, v in change.items()),
)
def test_the_default_rule_is_not_tuned_to_a_knife_edge(change):
    """The same agreement for every threshold moved across the range the module docstring states."""
    rule = replace(CONTACT_RULE, **change)
    errors, extra = [], []
    for name, clip in WALKS.items():
        found, spurious = footstrike_errors(name, shared(clip), rule)
        errors += found
        extra += spurious
    assert np.abs(errors).max() <= 2 and not extra


def airborne_reference(name):
    return json.loads((CONTACT_REFERENCES / f"{name}_airborne.json").read_text())


@pytest.mark.parametrize(
    "name, clip",
    [("neutral_16_000", "xia_dme/neutral_16_000.bvh"), ("01_01", "cmu_assimp/01_01.bvh")],
    ids=["xia jump", "cmu hops"],
)
def test_a_jump_gives_its_airborne_intervals(name, clip):
    """Each airborne interval of the reference (both feet 5 % of body height above their ground) is found once, with
    ends within 0.05 s of the reference's own 3 % run (the most airborne of its sensitivity runs)."""
    reference = airborne_reference(name)
    first = reference["first_frame_used"]
    motion = read_bvh(shared(clip))[first:]
    found = detect_contacts(motion).airborne() + first
    wide = np.array(reference["sensitivity_intervals"]["3%"])
    assert len(found) == len(reference["airborne_intervals"]) == len(wide)
    tolerance = 0.05 * motion.fps
    assert np.abs(found - wide).max() <= tolerance, (found.tolist(), wide.tolist())


def test_legs_come_from_the_tree_not_the_names():
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    legs = find_legs(walk)
    names = walk.skeleton.joint_names
    assert [leg.side for leg in legs] == ["left", "right"]
    assert [(names[leg.hip], names[leg.knee], names[leg.ankle]) for leg in legs] == [
        ("LeftUpLeg", "LeftLeg", "LeftFoot"),
        ("RightUpLeg", "RightLeg", "RightFoot"),
    ]
    assert names[legs[0].pelvis] == "Hips" and walk.skeleton.point_names[legs[0].toe] == "LeftToeBase End Site"
    anonymous = replace(walk, skeleton=replace(walk.skeleton, joint_names=tuple(f"j{k}" for k in range(len(names)))))
    unnamed = find_legs(anonymous)
    assert [(leg.hip, leg.knee, leg.ankle) for leg in unnamed] == [(leg.hip, leg.knee, leg.ankle) for leg in legs]
    assert [leg.side for leg in unnamed] == ["leg 1", "leg 2"]
    found, again = detect_contacts(walk), detect_contacts(anonymous)
    for a, b in zip(found.feet, again.feet):
        assert np.array_equal(a.contact, b.contact)


def test_a_skeleton_without_two_feet_is_one_clear_error():
    skeleton = Skeleton(("Hips", "Chest"), np.array([-1, 0]), np.array([[0, 0, 0], [0, 10, 0]]), (("Xposition",), ()))
    from mocapshape.model.motion import Motion

    motion = Motion(skeleton, np.zeros((5, 1)), 1 / 30)
    with pytest.raises(MotionDataError, match=r"feet|leaves"):
        find_legs(motion)


def test_a_floor_not_at_zero_moves_the_floor_not_the_contacts():
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    up = walk.up_axis()
    lifted = walk.moved(np.eye(3), 50.0 * np.eye(3)[up])
    before, after = detect_contacts(walk), detect_contacts(lifted)
    assert after.floor == pytest.approx(before.floor + 50.0, abs=1e-9)
    for a, b in zip(before.feet, after.feet):
        assert np.array_equal(a.contact, b.contact) and np.array_equal(a.planted, b.planted)
    assert floor_height(lifted) == pytest.approx(after.floor)


def test_a_foot_that_never_touches_has_no_contacts_and_the_other_keeps_its_own():
    """The left thigh raised 70 degrees on every frame: that foot hangs in the air for the whole clip."""
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    skeleton = walk.skeleton
    rotations = walk.rotations()
    slot = list(skeleton.rotation_joints).index(skeleton.index("LeftUpLeg"))
    rotations[:, slot] = so3.axis_rotation("X", np.array(np.radians(-70.0))) @ rotations[:, slot]
    raised = walk.with_pose(walk.positions(), rotations, reference_frames=np.arange(walk.frame_count))
    assert raised.world_positions()[:, skeleton.index("LeftFoot"), 1].min() > 0.1 * walk.body_height()
    found, original = detect_contacts(raised), detect_contacts(walk)
    left, right = found.feet
    assert not left.contact.any() and not left.planted.any() and len(left.footstrikes) == 0
    assert found.floor == pytest.approx(original.floor, abs=0.015 * walk.body_height())  # one foot sets it now
    assert np.mean(right.contact == original.feet[1].contact) > 0.98


def test_intervals_and_masks_are_inverse_and_footstrikes_exclude_the_clip_ends():
    """Contacts 0-2, 4-7 and 8-9 of 10 frames: the first was under way at frame 0, so it has no footstrike; the
    last ends at 9, inside the clip, so it has a toe-off (by hand: footstrikes 4 and 8, toe-offs 2, 7 and 9)."""
    mask = np.array([1, 1, 0, 0, 1, 1, 1, 0, 1, 0], bool)
    runs = intervals_of(mask)
    assert runs.tolist() == [[0, 2], [4, 7], [8, 9]] and np.array_equal(mask_of(runs, len(mask)), mask)
    zeros = np.zeros(len(mask))
    foot = FootContacts(None, mask, mask, zeros, zeros, zeros, zeros, np.zeros(2))  # type: ignore[arg-type]
    assert foot.footstrikes.tolist() == [4, 8] and foot.toe_offs.tolist() == [2, 7, 9]
    still_on = FootContacts(None, ~mask, ~mask, zeros, zeros, zeros, zeros, np.zeros(2))  # type: ignore[arg-type]
    assert still_on.footstrikes.tolist() == [2, 7, 9] and still_on.toe_offs.tolist() == [4, 8]
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    for found in detect_contacts(walk).feet:
        assert np.all(found.planted <= found.contact)  # a plant lies inside its contact


def test_rule_checks_its_thresholds():
    with pytest.raises(ValueError, match="hysteresis"):
        ContactRule(height_on=0.05, height_off=0.04)
    with pytest.raises(ValueError, match="finite"):
        ContactRule(speed_on=float("nan"))


def test_contacts_command_table_json_csv_and_plot(tmp_path):
    """The left footstrikes of the fixture walk, in file frames, within 2 frames at 30 fps (8 at its 120 fps) of the
    independent Zeni reference (tests/data/contacts/cmu_12_01_walk.json), in the table and the JSON alike."""
    walk = FIXTURES / "cmu_12_01_walk.bvh"
    zeni = json.loads((CONTACT_REFERENCES / "cmu_12_01_walk.json").read_text())["left_footstrikes"]
    result = run_cli("contacts", walk, "--frames", "1:", "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    strikes = report["feet"][0]["footstrikes"]
    assert report["first_frame"] == 1 and report["feet"][0]["side"] == "left"
    assert len(strikes) == len(zeni) == 3 and np.abs(np.subtract(strikes, zeni)).max() <= 8, (strikes, zeni)
    table = run_cli("contacts", walk, "--frames", "1:")
    assert table.exit_code == 0, table.stderr
    assert "left (LeftFoot)" in table.stdout and f"footstrikes [{', '.join(map(str, strikes))}]" in table.stdout
    assert report["feet"][0]["joints"] == {
        "pelvis": "Hips",
        "hip": "LeftUpLeg",
        "knee": "LeftLeg",
        "ankle": "LeftFoot",
        "toe": "LeftToeBase End Site",
    }
    out = tmp_path / "contacts.csv"
    assert run_cli("contacts", walk, "--frames", "1:", "-o", out, "--plot", tmp_path / "c.png").exit_code == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "frame,seconds,left contact,right contact,airborne" and len(lines) == 1 + 523
    assert lines[1].startswith("1,") and (tmp_path / "c.png").stat().st_size > 10_000
    assert run_cli("contacts", walk, "--json", "--csv").exit_code == 2
    assert run_cli("contacts", tmp_path / "missing.bvh").exit_code == 66


def test_lhip_rhip_contacts_are_labelled_left_and_right(tmp_path):
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    named = cmu_style(walk, "lHip")
    contacts, original = detect_contacts(named), detect_contacts(walk)
    assert [foot.leg.side for foot in contacts.feet] == ["left", "right"]
    for foot, reference in zip(contacts.feet, original.feet):
        assert foot.leg == reference.leg and np.array_equal(foot.intervals, reference.intervals)
    path = tmp_path / "lhip.bvh"
    write_bvh(named, path)
    result = run_cli("contacts", path, "--json")
    assert result.exit_code == 0, result.stderr
    assert [foot["side"] for foot in json.loads(result.stdout)["feet"]] == ["left", "right"]
    # the mirror's left foot steps where the original's right foot stepped
    mirrored = detect_contacts(editing.mirror(named))
    assert np.array_equal(mirrored.feet[0].intervals, contacts.feet[1].intervals)
