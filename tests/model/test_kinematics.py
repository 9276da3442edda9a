"""Forward kinematics and the rotation convention, checked against positions from Blender's own BVH importer."""

import json

import numpy as np
import pytest

from mocapshape.io.bvh import read_bvh
from mocapshape.io.bvh_parse import parse_bvh

from conftest import BLENDER_REFERENCES, SHARED_FILES, TINY_BVH, corpus_files, shared

REFERENCES = sorted(BLENDER_REFERENCES.glob("*.json"))


@pytest.mark.parametrize("reference_path", REFERENCES, ids=lambda p: p.stem)
def test_world_positions_match_blender_importer(reference_path):
    """Blender (bpy 5.0.1, identity axes) world joint positions; agreement within 1e-5 of the skeleton's size."""
    reference = json.loads(reference_path.read_text())
    motion = read_bvh(shared(reference["source"]))
    assert motion.frame_count == reference["frames_total"]
    columns = [motion.skeleton.index(name) for name in reference["joints"]]
    ours = motion.world_positions()[reference["frame_indices"]][:, columns]
    size = motion.skeleton.characteristic_length()
    np.testing.assert_allclose(ours, np.array(reference["positions"]), rtol=0, atol=1e-5 * size)


def test_blender_references_cover_distinct_channel_layouts():
    sources = {json.loads(p.read_text())["source"] for p in REFERENCES}
    assert {"cmu131_bvh11/131_01.bvh", "misc_pybvh/bvh_test1.bvh", "bandai1/dataset-1_walk_normal_001.bvh"} <= sources


def test_known_pose_by_hand():
    """Root at (1, 90, 0) rotated 90 degrees about Z: the chest's +Y offset of 10 points along -X."""
    text = TINY_BVH.replace("1 90 0 10 0 0 5 0 0", "1 90 0 90 0 0 0 0 0")
    positions = parse_bvh(text).world_positions()[1]
    np.testing.assert_allclose(positions[0], [1, 90, 0], atol=1e-12)
    np.testing.assert_allclose(positions[1], [1 - 10, 90, 0], atol=1e-12)
    np.testing.assert_allclose(positions[2], [1 - 15, 90, 0], atol=1e-12)


def test_position_channels_replace_the_offset():
    text = TINY_BVH.replace("OFFSET 0 0 0", "OFFSET 7 7 7")
    np.testing.assert_allclose(parse_bvh(text).world_positions()[0, 0], [0, 90, 0])


def test_bone_lengths_are_constant_over_frames():
    motion = read_bvh(shared("cmu131_bvh11/131_01.bvh"))
    positions = motion.world_positions()
    skeleton = motion.skeleton
    for joint in range(1, skeleton.joint_count):
        lengths = np.linalg.norm(positions[:, joint] - positions[:, skeleton.parents[joint]], axis=-1)
        np.testing.assert_allclose(lengths, np.linalg.norm(skeleton.offsets[joint]), atol=1e-9)


def test_with_pose_round_trips_angles_in_each_joints_order():
    """Rotations -> Euler in each joint's own order -> rotations, on a file with mixed per-joint orders."""
    motion = read_bvh(shared("misc_pybvh/bvh_test1.bvh"))
    rebuilt = motion.with_pose(motion.positions(), motion.rotations())
    np.testing.assert_allclose(rebuilt.rotations(), motion.rotations(), atol=1e-12)
    np.testing.assert_allclose(rebuilt.channel_values, motion.channel_values, atol=1e-9)


def test_body_height_is_one_value_per_skeleton_whatever_the_clip_does():
    """Every clip of one skeleton (same joints and offsets) in the real-file corpus gets one body height, waves
    with raised hands included (Bandai-Namco: 146.215 for walks and waves alike; hand-to-toe would be 189.3)."""
    if not SHARED_FILES:
        pytest.skip("real-file corpus ../shared/bvh not present; it exists beside the repo in CI")
    heights: dict = {}
    for path in SHARED_FILES:
        motion = read_bvh(path, warnings=[])
        key = (motion.skeleton.joint_names, motion.skeleton.offsets.tobytes())
        heights.setdefault(key, set()).add(round(motion.body_height(), 9))
    assert all(len(values) == 1 for values in heights.values()), [v for v in heights.values() if len(v) > 1]
    wave = read_bvh(shared("bandai2_classes/dataset-2_wave-left-hand_normal_007.bvh"))
    walk = read_bvh(shared("bandai2_classes/dataset-2_walk_normal_022.bvh"))
    assert wave.body_height() == pytest.approx(walk.body_height(), rel=1e-12)
    assert wave.body_height() == pytest.approx(146.215, abs=1e-3)


@pytest.mark.parametrize("path", corpus_files())
def test_up_axis_is_found_on_every_real_file(path):
    """All the corpus is Y-up except pybvh's test clip, which is Z-up (its spine offsets point along +Z)."""
    expected = 2 if path.name == "bvh_test1.bvh" else 1
    assert read_bvh(path, warnings=[]).up_axis() == expected
