"""The pose-change report of every synthesis: joint angles against the input frames each output frame comes from,
and the knee and elbow flexion ranges of the output against the inputs'."""

import json

import numpy as np
import pytest

from mocapshape import read
from mocapshape.geometry import so3
from mocapshape.operations.blend_plan import plan_blend
from mocapshape.operations.blend_results import blend_report
from mocapshape.operations.blending import blend_with_plan
from mocapshape.operations.pose import find_arms, flexion_ranges, nearest_frames, pose_change

from conftest import FIXTURES, run_cli, shared

WALK = FIXTURES / "cmu_131_01_walk.bvh"
HOP = FIXTURES / "cmu_131_03_hop.bvh"


def _turned(motion, joint: int, degrees: float, axis=(1.0, 0.0, 0.0)):
    """``motion`` with one joint's local rotation turned by ``degrees`` about ``axis`` (its own frame)."""
    rotations = motion.rotations().copy()
    slot = list(motion.skeleton.rotation_joints).index(joint)
    unit = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    rotations[:, slot] = rotations[:, slot] @ so3.exp(np.radians(degrees) * unit)
    return motion.with_pose(motion.positions(), rotations, reference_frames=np.arange(motion.frame_count))


def test_pose_change_is_zero_for_the_input_and_the_angle_of_a_turned_joint():
    motion = read(WALK)[1:100]
    knee = motion.skeleton.joint_names.index("RightKnee")
    assert pose_change(motion, motion).max == 0.0
    change = pose_change(_turned(motion, knee, 30.0), motion)
    assert change.per_joint["RightKnee"]["mean"] == pytest.approx(30.0, abs=1e-9)
    assert change.per_joint["RightKnee"]["max"] == pytest.approx(30.0, abs=1e-9)
    assert change.max == pytest.approx(30.0, abs=1e-9)
    others = [v["max"] for name, v in change.per_joint.items() if name != "RightKnee"]
    assert max(others) < 1e-9


def test_nearest_frames_are_the_whole_frames_nearest():
    motion = read(WALK)[1:50]
    picked = nearest_frames(motion, np.array([0.2, 3.7, 48.9]))
    assert np.array_equal(picked.channel_values, motion.channel_values[[0, 4, 48]])


@pytest.mark.parametrize(
    ("relative", "elbow"),
    [
        ("cmu131_bvh11/131_01.bvh", "Elbow"),
        ("cmu_pybvh/cmu_12_01_walk.bvh", "ForeArm"),
        ("xia_dme/neutral_01_000.bvh", "ForeArm"),
        ("bandai1/dataset-1_walk_normal_001.bvh", "LowerArm"),
        ("lafan_bvhtools/test.bvh", "ForeArm"),
        ("boxing_assimp/Boxing_Toes.bvh", "Elbow"),
        ("sfu_beeveeh/0005_Jogging001.bvh", "ForeArm"),
    ],
)
def test_elbows_come_from_the_tree_on_every_family(relative, elbow):
    motion = read(shared(relative), warnings=[])[:50]
    arms = find_arms(motion)
    names = motion.skeleton.joint_names
    assert sorted(a.side for a in arms) == ["left", "right"]
    assert all(elbow in names[a.middle] for a in arms), [names[a.middle] for a in arms]


def test_a_straight_limb_has_no_flexion_and_a_bent_knee_its_angle():
    """In the CMU rest pose (every rotation the identity) legs hang straight; a knee turned by 40 degrees about an
    axis across the leg has 40 degrees of flexion."""
    motion = read(WALK)[1:3]
    rest = motion.with_pose(
        motion.positions(), np.broadcast_to(np.eye(3), motion.rotations().shape).copy(), reference_frames=None
    )
    straight = flexion_ranges(rest)["knees"]
    assert all(high < 1e-4 for _, high in straight.values()), straight  # offsets written to 6 decimals
    knee = rest.skeleton.joint_names.index("RightKnee")
    shin = rest.skeleton.offsets[rest.skeleton.joint_names.index("RightAnkle")]
    across = np.cross(shin, [0.0, 0.0, 1.0])  # perpendicular to the shin (identity rotations: local = world)
    bent = flexion_ranges(_turned(rest, knee, 40.0, across))["knees"]
    assert bent["right"] == pytest.approx([40.0, 40.0], abs=1e-3) and bent["left"][1] < 1e-4


def test_blend_and_align_and_close_reports_give_the_pose_change_and_the_flexion_ranges(tmp_path):
    walk, hop = read(WALK)[1:300], read(HOP)[1:300]
    plan = plan_blend(walk, walk)
    report = blend_report(plan, [blend_with_plan(plan, 0.5)])
    entry = report["blends"][0]
    assert entry["pose_change"]["first"]["max_degrees"] == 0.0  # a motion blended with itself is the motion
    assert entry["flexion_degrees"]["output"] == entry["flexion_degrees"]["first"]
    plan = plan_blend(walk, hop)
    entry = blend_report(plan, [blend_with_plan(plan, 0.5)])["blends"][0]
    assert entry["pose_change"]["first"]["mean_degrees"] > 1.0 and entry["pose_change"]["second"]["mean_degrees"] > 1.0
    result = run_cli("align", WALK, HOP, "--frames", "1:300", "-o", tmp_path / "a.bvh", "--json")
    assert result.exit_code == 0, result.stderr
    aligned = json.loads(result.stdout)
    assert aligned["pose_change"]["mean_degrees"] >= 0 and "knees" in aligned["flexion_degrees"]["output"]
    assert "pose change mean / max" in run_cli("align", WALK, HOP, "--frames", "1:300", "-o", tmp_path / "b.bvh").stderr
    result = run_cli("close", FIXTURES / "cmu_12_01_walk.bvh", "--range", "1:", "-o", tmp_path / "c.bvh", "--json")
    assert result.exit_code == 0, result.stderr
    closed = json.loads(result.stdout)
    assert {"output", "input"} <= set(closed["flexion_degrees"]) and closed["pose_change"]["max_degrees"] > 0
    blended = run_cli("blend", WALK, HOP, "--range", "1:300", "-w", "0.5", "-o", tmp_path / "d.bvh")
    assert blended.exit_code == 0 and "pose change mean / max" in blended.stderr


def test_concat_reports_each_seam_with_its_pose_change(tmp_path):
    out, report = tmp_path / "joined.bvh", tmp_path / "seams.json"
    result = run_cli("concat", WALK, HOP, "--transition", "0.5", "-o", out, "--report", report)
    assert result.exit_code == 0, result.stderr
    seams = json.loads(report.read_text())["seams"]
    assert len(seams) == 1 and seams[0]["stop_frame"] - seams[0]["start_frame"] == 121  # 2 x 0.5 s at 120 fps, + 1
    assert {"first", "second"} == set(seams[0]["pose_change"]) and "footplants" in seams[0]
    assert "seam 873:994; pose change mean / max" in result.stderr
    cut = run_cli("concat", WALK, HOP, "-o", tmp_path / "cut.bvh", "--report", tmp_path / "cut.json")
    assert cut.exit_code == 0 and json.loads((tmp_path / "cut.json").read_text())["seams"] == []
