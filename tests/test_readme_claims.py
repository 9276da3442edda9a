"""The README's headline claims, on the redistributable data alone (data/fixtures/ and tests/data/), so that they
run on a user's clone, where ../shared is absent. The README's testing section lists them; each tolerance is the
figure the README states.
"""

import json
import re

import numpy as np
import pytest

import mocapshape
from mocapshape import Metric
from mocapshape.feet.contacts import detect_contacts
from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh
from mocapshape.model import editing

from conftest import CONTACT_REFERENCES, FIXTURE_FILES, FIXTURES
from helpers import footstrike_errors, retimed

WALK = FIXTURES / "cmu_12_01_walk.bvh"  # the same file as ../shared/bvh/cmu_pybvh/cmu_12_01_walk.bvh


@pytest.fixture(scope="module")
def walk():
    return read_bvh(WALK)[1:]  # frame 0 is a T-pose


def test_footstrikes_are_within_2_frames_at_30_fps_of_the_independent_reference():
    """README, contacts: every footstrike of the Zeni et al. reference (computed on Blender's reading of the file,
    tests/data/contacts/cmu_12_01_walk.json) is found within 2 frames at 30 fps, and none where it has none."""
    errors, extra = footstrike_errors("cmu_12_01_walk", WALK)
    reference = json.loads((CONTACT_REFERENCES / "cmu_12_01_walk.json").read_text())
    assert len(errors) == len(reference["left_footstrikes"]) + len(reference["right_footstrikes"]) == 5
    assert np.abs(errors).max() <= 2, errors
    assert not extra, extra


@pytest.mark.parametrize("path", FIXTURE_FILES, ids=lambda p: p.name)
def test_mirroring_twice_gives_back_every_value_bit_for_bit(path):
    """README, convert --mirror: within 5 degrees of a world axis (every fixture) mirroring is exact on channels,
    so twice gives every value back bit for bit."""
    motion = read_bvh(path, warnings=[])
    twice = editing.mirror(editing.mirror(motion))
    assert np.array_equal(twice.channel_values, motion.channel_values)
    assert np.array_equal(twice.skeleton.offsets, motion.skeleton.offsets)
    assert [e.offset for e in twice.skeleton.end_sites] == [e.offset for e in motion.skeleton.end_sites]
    assert not np.array_equal(editing.mirror(motion).channel_values, motion.channel_values)


SWAP = {"Left": "Right", "Right": "Left", "L": "R", "R": "L"}


def test_the_mirror_swaps_partners_and_negates_what_the_reflection_negates(walk):
    """README, convert --mirror, on the CMU walk (lateral axis X, found here from the rest pose's hips): each
    joint takes its partner's channels (Left <-> Right, L <-> R by name, the middle joints their own) with the position
    along X and the rotations about Y and Z negated; so the mirrored left foot is where the reflection x -> -x puts
    the right foot, on every frame, and steps when the right foot stepped."""
    skeleton = walk.skeleton
    names = skeleton.joint_names
    hips = skeleton.offsets[names.index("LeftUpLeg")] - skeleton.offsets[names.index("RightUpLeg")]
    lateral = int(np.argmax(np.abs(hips)))
    assert lateral == 0
    mirrored = editing.mirror(walk)
    for joint, name in enumerate(names):
        partner = names.index(re.sub(r"^(Left|Right|L(?=[A-Z])|R(?=[A-Z]))", lambda m: SWAP[m.group()], name))
        for k, channel in enumerate(skeleton.channels[joint]):
            flip = channel in ("Xposition", "Yrotation", "Zrotation")
            mine = mirrored.channel_values[:, skeleton.channel_starts[joint] + k]
            theirs = walk.channel_values[
                :, skeleton.channel_starts[partner] + skeleton.channels[partner].index(channel)
            ]
            assert np.array_equal(mine, -theirs if flip else theirs), (name, channel)
    points, reflected = walk.world_positions(), mirrored.world_positions()
    for left, right in (("LeftFoot", "RightFoot"), ("LeftToeBase End Site", "RightToeBase End Site")):
        expected = points[:, skeleton.point_names.index(right)] * np.array([-1.0, 1.0, 1.0])
        np.testing.assert_allclose(
            reflected[:, skeleton.point_names.index(left)], expected, rtol=0, atol=1e-12 * walk.body_height()
        )
    original, after = detect_contacts(walk), detect_contacts(mirrored)
    assert np.array_equal(after.feet[0].intervals, original.feet[1].intervals)
    assert np.array_equal(after.feet[1].intervals, original.feet[0].intervals)


def turned(motion, degrees):
    return motion.moved(so3.axis_rotation("XYZ"[motion.up_axis()], np.radians(degrees)), np.zeros(3))


@pytest.mark.parametrize("degrees", [90.0, 180.0])
def test_a_walk_turned_90_or_180_degrees_is_at_distance_0_under_the_free_heading(walk, degrees):
    """README, Heading: a walk turned 90 or 180 degrees is at distance 0 from the original, and the angle reported
    is the turn that undoes it; turning both motions changes no distance."""
    clip = walk[:240]
    fixed = mocapshape.distance(clip, turned(clip, degrees), Metric(heading="fixed"))
    free = mocapshape.distance(clip, turned(clip, degrees))
    assert free.distance <= 1e-9 * fixed.distance and fixed.distance > 1.0
    undo = (-degrees + 180.0) % 360.0 - 180.0
    assert abs((np.degrees(free.angle) - undo + 180.0) % 360.0 - 180.0) <= 1e-9
    later = walk[240:480]
    before = mocapshape.distance(clip, later)
    after = mocapshape.distance(turned(clip, degrees), turned(later, degrees))
    assert after.distance == pytest.approx(before.distance, rel=1e-9)


@pytest.mark.parametrize("name", ["cmu_12_01_walk.bvh", "cmu_131_01_walk.bvh"])
def test_a_retimed_walk_is_within_5_percent_of_its_unaligned_distance(name):
    """README, testing: a walk against its copy retimed by phi(t) = t + 0.05 sin(2 pi t) (by scipy's Slerp, not by
    mocapshape) is within 5 % of their d_P (measured 4.1 % and 4.7 %)."""
    motion = read_bvh(FIXTURES / name)[1:]
    pair = mocapshape.distance(motion, retimed(motion))
    assert pair.distance <= 0.05 * pair.unaligned
    assert pair.unaligned > 0.05


@pytest.mark.parametrize("weight", [0.0, 0.5, 1.0])
def test_a_motion_blended_with_itself_is_itself_channel_for_channel(walk, weight):
    """README, blend: corrections under 1e-9 body heights are not applied, so a motion blended with itself (with
    landmarks and footplants, the defaults) is its input, channel for channel."""
    clip = walk[:300]
    blended = mocapshape.blend(clip, clip, weight)
    assert np.array_equal(blended.motion.channel_values, clip.channel_values)


def test_weight_0_gives_the_first_motion_bit_for_bit(walk):
    """README, blend: weight 0 gives the first motion exactly, its channel values bit for bit."""
    hop = read_bvh(FIXTURES / "cmu_131_03_hop.bvh")[1:301]
    clip = read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:301]
    blended = mocapshape.blend(clip, hop, 0.0).motion
    assert np.array_equal(blended.channel_values, clip.channel_values)
