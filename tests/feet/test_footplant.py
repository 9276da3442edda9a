"""Two-bone IK and footplant enforcement on known cases and on a real walk (the fixtures; no ../shared needed)."""

import numpy as np
import pytest

from mocapshape.feet.contacts import detect_contacts, intervals_of
from mocapshape.feet.footplant import enforce_footplants
from mocapshape.feet.footskate import measure_feet
from mocapshape.feet.ik import two_bone_ik
from mocapshape.io.bvh import read_bvh
from mocapshape.model.configuration import body_root

from conftest import FIXTURES


def random_legs(count=2000, seed=3):
    rng = np.random.default_rng(seed)
    hip = rng.normal(size=(count, 3)) * 10
    thigh = rng.normal(size=(count, 3))
    shin = rng.normal(size=(count, 3))
    thigh *= rng.uniform(3, 5, count)[:, None] / np.linalg.norm(thigh, axis=1, keepdims=True)
    shin *= rng.uniform(3, 5, count)[:, None] / np.linalg.norm(shin, axis=1, keepdims=True)
    return rng, hip, hip + thigh, hip + thigh + shin


def test_ik_reaches_every_target_in_reach_and_keeps_both_bone_lengths():
    rng, hip, knee, ankle = random_legs()
    l1, l2 = np.linalg.norm(knee - hip, axis=1), np.linalg.norm(ankle - knee, axis=1)
    direction = rng.normal(size=hip.shape)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = hip + direction * rng.uniform(np.abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6)[:, None]
    for hint in (None, np.cross(knee - hip, rng.normal(size=hip.shape))):
        result = two_bone_ik(hip, knee, ankle, target, hinge_hint=hint)
        assert result.reachable.all()
        np.testing.assert_allclose(result.ankle, target, atol=1e-12 * 20)
        np.testing.assert_allclose(np.linalg.norm(result.knee - hip, axis=1), l1, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(result.ankle - result.knee, axis=1), l2, atol=1e-12)


def test_ik_with_the_target_at_the_ankle_leaves_the_leg_as_it_is():
    _, hip, knee, ankle = random_legs()
    result = two_bone_ik(hip, knee, ankle, ankle)
    np.testing.assert_allclose(result.knee, knee, atol=1e-11)
    np.testing.assert_allclose(result.ankle, ankle, atol=1e-11)


def test_ik_points_a_straight_leg_at_a_target_out_of_reach():
    rng, hip, knee, ankle = random_legs()
    l1, l2 = np.linalg.norm(knee - hip, axis=1), np.linalg.norm(ankle - knee, axis=1)
    direction = rng.normal(size=hip.shape)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    result = two_bone_ik(hip, knee, ankle, hip + 1.5 * (l1 + l2)[:, None] * direction)
    assert not result.reachable.any()
    np.testing.assert_allclose(result.ankle, hip + (l1 + l2)[:, None] * direction, atol=1e-9)


@pytest.fixture(scope="module")
def walk_held():
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    found = detect_contacts(walk)
    held = enforce_footplants(
        walk,
        [foot.planted for foot in found.feet],
        floor=found.floor,
        clearances=[foot.clearance for foot in found.feet],
        legs=found.legs,
    )
    return walk, found, held


def test_planted_feet_are_held_still(walk_held):
    """Over each plant the pivot (the foot point nearest its ground level) does not move along the floor."""
    walk, found, held = walk_held
    positions = held.motion.world_positions()
    scale, up = walk.body_height(), walk.up_axis()
    horizontal = [a for a in range(3) if a != up]
    before = []
    for foot in found.feet:
        points = positions[:, list(foot.leg.foot_points)]
        above = (points[..., up] - found.floor) / scale - foot.clearance
        for start, stop in intervals_of(foot.planted):
            pivot = np.argmin(above[start:stop], axis=1)
            frames = np.arange(start + 1, stop)
            steps = points[frames, pivot[1:]][:, horizontal] - points[frames - 1, pivot[1:]][:, horizontal]
            assert np.abs(steps).max() < 1e-6 * scale
            source = walk.world_positions()[:, list(foot.leg.foot_points)]
            before.append(
                np.abs(source[frames, pivot[1:]][:, horizontal] - source[frames - 1, pivot[1:]][:, horizontal]).max()
            )
    assert max(before) > 1e-3 * scale  # the input's own feet did move: the test can fail


def test_footplants_keep_bone_lengths_floor_and_untouched_frames(walk_held):
    walk, found, held = walk_held
    skeleton = walk.skeleton
    parents = skeleton.point_parents
    hidden = set(body_root(walk)[:-1])
    links = [p for p in range(len(parents)) if parents[p] >= 0 and parents[p] not in hidden]

    def lengths(motion):
        positions = motion.world_positions()
        return np.linalg.norm(positions[:, links] - positions[:, parents[links]], axis=-1)

    np.testing.assert_allclose(lengths(held.motion), lengths(walk), rtol=0, atol=1e-9)
    assert np.array_equal(held.motion.skeleton.offsets, skeleton.offsets)
    assert measure_feet(held.motion, found.floor).penetration_max < 1e-12
    assert measure_feet(walk, found.floor).penetration_max > 0  # the walk itself dips below the floor
    # only hips, knees, ankles and the carrier's position change; other channels are the input's bit for bit
    touched = {body_root(walk)[-1]} | {j for leg in found.legs for j in (leg.hip, leg.knee, leg.ankle)}
    columns = [
        c
        for j in range(skeleton.joint_count)
        if j not in touched
        for c in range(skeleton.channel_starts[j], skeleton.channel_starts[j] + len(skeleton.channels[j]))
    ]
    assert np.array_equal(held.motion.channel_values[:, columns], walk.channel_values[:, columns])


def test_without_plants_nothing_changes():
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:200]
    found = detect_contacts(walk)
    none = [np.zeros(walk.frame_count, bool)] * 2
    floor = found.floor - 0.1 * walk.body_height()  # a floor well under the feet: nothing to raise
    held = enforce_footplants(walk, none, floor=floor, clearances=[f.clearance for f in found.feet])
    assert held.motion is walk and held.max_correction == 0


def straight_leg(frames: int = 1, axis: int = 1):
    """Hip at 0, knee 4 and ankle 8 along -axis: a leg exactly straight (no bend plane of its own)."""
    down = -np.eye(3)[axis]
    return np.zeros((frames, 3)), np.tile(4 * down, (frames, 1)), np.tile(8 * down, (frames, 1)), down


def test_a_straight_leg_bends_in_the_plane_of_its_nearest_bent_frame_or_its_hint():
    """A straight leg of two bones of 4 reaching a target 6 below the hip: by the law of cosines the knee goes to
    sqrt(16 - 9) = sqrt(7) off the line, 3 below the hip. Its hinge is the nearest bent frame's (here z, frames bent
    in the xy plane), else the hint (projected off the thigh), else a fixed perpendicular of the thigh (z for a
    thigh along -y, -y for one along -z), so the knee stays in the plane normal to it."""
    hip, knee, ankle, down = straight_leg(4)
    bent_knee = knee.copy()
    bent_knee[[0, 3]] = [1.0, -3.0, 0.0]  # frames 0 and 3 bent in the xy plane (normal z)
    bent_knee[[0, 3]] *= 4 / np.linalg.norm(bent_knee[0])
    result = two_bone_ik(hip, bent_knee, ankle, np.tile(6 * down, (4, 1)))
    for k in (1, 2):
        assert result.knee[k, 2] == pytest.approx(0.0, abs=1e-12)
        assert abs(result.knee[k, 0]) == pytest.approx(np.sqrt(7), abs=1e-12)
        assert result.knee[k, 1] == pytest.approx(-3.0, abs=1e-12)
    np.testing.assert_allclose(result.ankle, np.tile(6 * down, (4, 1)), atol=1e-12)
    hinted = two_bone_ik(*straight_leg()[:3], np.array([6 * down]), hinge_hint=np.array([[1.0, 1.0, 0.0]]))
    assert hinted.knee[0, 0] == pytest.approx(0.0, abs=1e-12) and abs(hinted.knee[0, 2]) == pytest.approx(np.sqrt(7))
    for axis, plane in ((1, 2), (2, 1)):  # no bent frame, no hint
        hip, knee, ankle, down = straight_leg(2, axis)
        alone = two_bone_ik(hip, knee, ankle, np.tile(6 * down, (2, 1)))
        np.testing.assert_allclose(alone.knee[:, plane], 0.0, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(alone.knee - 6 * down, axis=1), 4.0, atol=1e-12)


def test_the_knee_axis_in_the_thigh_frame_by_hand():
    """Knees bent 37 degrees toward +x in the xy plane have the world hinge +z; in a thigh frame R turned 90 degrees
    about y it reads R^T z. Frames bent under 20 degrees are left out, and with
    none bent enough the axis is a fixed perpendicular of the thigh."""
    from mocapshape.feet.ik import _knee_axis_in_thigh
    from mocapshape.geometry import so3

    hip, knee, ankle, _ = straight_leg(3)
    ankle = knee + np.array([4 * np.sin(0.65), -4 * np.cos(0.65), 0.0])  # bent 0.65 rad = 37 degrees
    ankle = np.tile(ankle[0], (3, 1))
    ankle[2] = knee[2] + [4 * np.sin(-0.2), -4 * np.cos(0.2), 0.0]  # bent 11 degrees the other way: ignored
    turn = so3.axis_rotation("Y", np.full(3, np.pi / 2))
    np.testing.assert_allclose(_knee_axis_in_thigh(turn, hip, knee, ankle), turn[0].T @ [0, 0, 1.0], atol=1e-12)
    straight = _knee_axis_in_thigh(turn, *straight_leg(3)[:3])
    np.testing.assert_allclose(straight, turn[0].T @ [0, 0, 1.0], atol=1e-12)  # the perpendicular z of -y
