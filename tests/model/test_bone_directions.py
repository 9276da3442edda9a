"""Bone directions back to joint rotations: exact round trips, twist kept, loops and blends on S^2."""

import numpy as np
import pytest

import mocapshape
from mocapshape import Metric
from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.prepared import configuration_for

from conftest import FIXTURE_FILES, corpus_files, shared

DIRECTIONS = Metric(geometry="directions")


def rotation_gaps_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (degrees) between rotation matrices (..., 3, 3)."""
    return np.degrees(np.linalg.norm(so3.log(np.swapaxes(a, -1, -2) @ b), axis=-1))


def direction_round_trip(motion):
    configuration = configuration_for(motion, DIRECTIONS)
    curve = configuration.curve(motion)
    back = configuration.to_motion(curve, motion, reference_frames=np.arange(motion.frame_count))
    return configuration, curve, back


@pytest.mark.parametrize("path", FIXTURE_FILES + corpus_files(), ids=str)
def test_directions_of_a_motion_give_back_its_rotations(path):
    """Every joint's rotation is recovered from its bones' directions: by Kabsch where the bones fix the frame,
    by the minimal swing from the reference (its own rotation) where they fix only an axis (one bone, or
    several children at one point, as in Boxing_Toes and SFU files)."""
    if path is None:
        pytest.skip("corpus absent")
    motion = read_bvh(path, warnings=[])[:200]
    configuration, curve, back = direction_round_trip(motion)
    assert np.abs(configuration.curve(back).points[1] - curve.points[1]).max() < 1e-9
    if motion.rotations().size:
        assert rotation_gaps_degrees(motion.rotations(), back.rotations()).max() < 1e-6
    assert np.abs(back.world_positions() - motion.world_positions()).max() < 1e-9 * motion.body_height()


def test_a_one_bone_joint_takes_its_twist_from_the_reference():
    """The forearm's twist about its bone is not in its direction: it comes from the reference rotations."""
    walk = read_bvh(FIXTURE_FILES[0])[1:40]
    configuration = configuration_for(walk, DIRECTIONS)
    names = walk.skeleton.joint_names
    slot = list(walk.skeleton.rotation_joints).index(names.index("LeftForeArm"))
    start = int(configuration.bones[:, 0].tolist().index(names.index("LeftForeArm")))
    bone = walk.skeleton.point_offsets[configuration.bones[start, 1]]
    twist = so3.exp(np.radians(30.0) * bone / np.linalg.norm(bone))
    references = walk.rotations().copy()
    references[:, slot] = references[:, slot] @ twist
    back = configuration.to_motion(
        configuration.curve(walk), walk, reference_frames=np.arange(walk.frame_count), reference_rotations=references
    )
    assert np.allclose(rotation_gaps_degrees(walk.rotations()[:, slot], back.rotations()[:, slot]), 30.0)
    assert np.abs(configuration.curve(back).points[1] - configuration.curve(walk).points[1]).max() < 1e-9


@pytest.mark.parametrize("clip", ["cmu_12_01", "bandai"])
def test_a_loop_on_bone_directions_closes_every_bone_and_the_twist(clip):
    if clip == "bandai":
        motion = read_bvh(shared("bandai1/dataset-1_walk_normal_001.bvh"))
    else:
        motion = read_bvh(FIXTURE_FILES[0])[1:]
    loop = mocapshape.close(motion, DIRECTIONS, keep_last=True)
    assert loop.converged and max(loop.errors_after.values()) <= 1e-7
    directions = configuration_for(motion, DIRECTIONS).curve(loop.motion).points[1]
    gaps = np.arccos(np.clip(np.sum(directions[0] * directions[-1], axis=-1), -1, 1))
    assert gaps.max() < 1e-6  # radians, every bone
    rotations = loop.motion.rotations()
    assert rotation_gaps_degrees(rotations[0], rotations[-1]).max() < 1e-3  # and the twists close too
    before = rotation_gaps_degrees(motion.rotations()[0], motion.rotations()[-1]).max()
    assert before > 1.0  # the clip was open


@pytest.mark.parametrize("geometry", ["rotations", "directions"])
def test_a_blend_with_itself_turned_and_moved_is_itself_under_a_free_heading(geometry):
    """Registration: the free heading turns the second motion onto the first and the floor shift puts it at the
    same start, so a walk blended with its own copy turned 90 degrees and moved is the walk (the SRV maths and the
    registration: footplants off, as they would also hold the walk's own sliding feet)."""
    walk = read_bvh(FIXTURE_FILES[0])[1:300]
    up = walk.up_axis()
    turned = walk.moved(so3.axis_rotation("XYZ"[up], np.array(np.pi / 2)), np.array([100.0, 0.0, 50.0]))
    free = mocapshape.blend(walk, turned, 0.5, Metric(geometry=geometry), footplants=False).motion
    assert np.abs(free.world_positions() - walk.world_positions()).max() < 1e-9 * walk.body_height()
    fixed = mocapshape.blend(walk, turned, 0.5, Metric(geometry=geometry, heading="fixed"), footplants=False).motion
    assert np.abs(fixed.world_positions() - walk.world_positions()).max() > 0.5 * walk.body_height()


def test_a_blend_on_directions_keeps_bone_lengths_and_reaches_both_ends():
    walk = read_bvh(FIXTURE_FILES[1])[1:400]
    hop = read_bvh(FIXTURE_FILES[2])[1:400]
    first, half, last = mocapshape.blend_series(walk, hop, [0.0, 0.5, 1.0], DIRECTIONS).motions
    assert first is walk
    skeleton = walk.skeleton
    for motion in (half, last):
        points = motion.world_positions()
        parents = skeleton.point_parents
        child = np.flatnonzero(parents >= 0)
        lengths = np.linalg.norm(points[:, child] - points[:, parents[child]], axis=-1)
        assert np.allclose(lengths, np.linalg.norm(skeleton.point_offsets[child], axis=-1)[None], atol=1e-9)
    # s = 1 is the hop (turned and shifted onto the walk's start, so compare body-relative directions)
    hop_directions = configuration_for(hop, DIRECTIONS).curve(hop.sample(np.linspace(0, 398, last.frame_count)))
    last_directions = configuration_for(walk, DIRECTIONS).curve(last)
    angle = mocapshape.distance(walk, hop, DIRECTIONS).angle
    turn = so3.axis_rotation("XYZ"[walk.up_axis()], np.array(angle))
    gaps = np.arccos(np.clip(np.sum(last_directions.points[1] * (hop_directions.points[1] @ turn.T), -1), -1, 1))
    assert np.degrees(np.median(gaps)) < 1.0
