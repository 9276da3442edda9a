"""Skeletons as users meet them: joints by name and tree in any order, joint maps and presets, common joints and
other proportions (the convert utilities are in test_editing.py, concat in tests/operations/test_concat.py)."""

import json

import numpy as np
import pytest

import mocapshape
from mocapshape import Metric
from mocapshape.io.bvh import read_bvh, write_bvh
from mocapshape.model import editing
from mocapshape.model.correspondence import leg_length
from mocapshape.model.joint_maps import PRESETS, preset_map
from mocapshape.model.motion import Motion
from mocapshape.model.skeleton import Skeleton

from conftest import FIXTURES, run_cli, shared
from helpers import relisted, rotation_gaps_degrees

ROTATIONS = Metric(geometry="rotations")


@pytest.fixture(scope="module")
def walk():
    return read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:300]


@pytest.fixture(scope="module")
def walk_relisted(walk, tmp_path_factory):
    path = tmp_path_factory.mktemp("relisted") / "walk_relisted.bvh"
    write_bvh(relisted(walk), path)
    return path


def test_relisted_file_really_lists_joints_and_channels_otherwise(walk, walk_relisted):
    other = read_bvh(walk_relisted)
    assert other.skeleton.joint_names != walk.skeleton.joint_names
    assert other.skeleton.channels[0] != walk.skeleton.channels[0]
    assert other.skeleton.first_difference(walk.skeleton) is not None
    np.testing.assert_allclose(
        other.world_positions()[:, [other.skeleton.index(n) for n in walk.skeleton.joint_names]],
        walk.world_positions()[:, : walk.skeleton.joint_count],
        atol=1e-9 * walk.body_height(),
    )


@pytest.mark.parametrize("geometry", ["directions", "rotations"])
def test_a_relisted_skeleton_is_at_distance_zero(walk, walk_relisted, geometry):
    result = mocapshape.distance(walk, walk_relisted, Metric(geometry=geometry))
    assert result.distance < 1e-9 and result.unaligned < 1e-9
    assert result.matching.reordered and not result.matching.renamed


def test_the_cli_distance_of_a_relisted_skeleton_is_zero(walk_relisted, tmp_path):
    source = tmp_path / "walk.bvh"
    write_bvh(read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:300], source)
    result = run_cli("distance", source, walk_relisted, "--json", "-q")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["distance"][0][1] < 1e-9
    assert report["joints"][str(walk_relisted)]["reordered"] is True


@pytest.mark.parametrize("weight", [0.25, 0.5, 0.75, 1.0])
def test_a_blend_with_a_relisted_skeleton_reproduces_the_original(walk, walk_relisted, weight):
    """The SRV blend of a motion with itself relisted is the motion; with footplants (which hold the feet still over
    their contacts, so they change even a self-blend) it is the self-blend in the original order."""
    blended = mocapshape.blend(walk, walk_relisted, weight, footplants=False).motion
    assert blended.skeleton is walk.skeleton and blended.frame_count == walk.frame_count
    assert rotation_gaps_degrees(blended.rotations(), walk.rotations()).max() < 1e-6
    assert np.abs(blended.positions() - walk.positions()).max() < 1e-9 * walk.body_height()
    planted, same_order = (
        mocapshape.blend(walk, walk_relisted, weight).motion,
        mocapshape.blend(walk, walk, weight).motion,
    )
    assert planted.skeleton is walk.skeleton
    assert rotation_gaps_degrees(planted.rotations(), same_order.rotations()).max() < 1e-6


def test_align_onto_a_relisted_skeleton_writes_the_reference_layout(walk, walk_relisted):
    aligned = mocapshape.align(walk, walk_relisted)
    assert aligned.motion.skeleton.joint_names == walk.skeleton.joint_names
    assert aligned.motion.skeleton.channels == walk.skeleton.channels
    assert rotation_gaps_degrees(aligned.motion.rotations(), walk.rotations()).max() < 1e-6
    assert aligned.after < 1e-9


def test_a_real_mismatch_lists_joints_only_in_each_and_parents_that_differ(walk, tmp_path):
    skeleton = walk.skeleton
    names = list(skeleton.joint_names)
    names[names.index("LeftToe")] = "LeftToeTip"
    parents = skeleton.parents.copy()
    # hang RThumb from RightElbow instead of RightWrist (still depth-first: the elbow comes before it)
    parents[names.index("RThumb")] = names.index("RightElbow")
    other = Motion(
        Skeleton(tuple(names), parents, skeleton.offsets, skeleton.channels, skeleton.end_sites),
        walk.channel_values,
        walk.frame_time,
    )
    path = tmp_path / "odd.bvh"
    write_bvh(other, path)
    result = run_cli("distance", FIXTURES / "cmu_131_01_walk.bvh", path, "--frames", "1:100")
    assert result.exit_code == 65
    message = result.stderr.strip()
    assert len(message.splitlines()) == 1 and "Traceback" not in result.stderr
    assert "only in the first: LeftToe" in message and "only in the second: LeftToeTip" in message
    assert "parents differ (first / second): RThumb (RightWrist / RightElbow)" in message


# ---- presets and maps --------------------------------------------------------------------------------------------


def test_cmu_motionbuilder_and_3ds_max_walks_compare_with_the_cmu_mb_preset_and_auto():
    mb, mx = shared("cmu_pybvh/cmu_12_01_walk.bvh"), shared("cmu131_bvh11/131_01.bvh")
    refused = run_cli("distance", mb, mx, "--frames", "1:300", "-q")
    assert refused.exit_code == 65 and "only in the second: LeftHip" in refused.stderr
    results = {}
    for joint_map in ("cmu-mb", "auto"):
        result = run_cli("distance", mb, mx, "--frames", "1:300", "--map", joint_map, "--json", "-q")
        assert result.exit_code == 0, result.stderr
        results[joint_map] = json.loads(result.stdout)["distance"][0][1]
    assert results["cmu-mb"] == results["auto"] and 0 < results["auto"] < 20
    auto = run_cli("distance", mb, mx, "--frames", "1:300", "--map", "auto", "-q")
    assert "joints renamed by the 'cmu-mb' joint map" in auto.stderr
    # the 3ds Max release has arms hanging in its rest pose, the MotionBuilder one a T-pose: bone directions (the
    # default) see the same walk either way, so the pair is about as near as two MotionBuilder walks
    same_release = mocapshape.distance(
        read_bvh(mb)[1:300], read_bvh(shared("xia_dme/neutral_01_000.bvh")), joint_map=None
    ).distance
    assert results["auto"] < 3 * same_release


@pytest.mark.parametrize(
    "first, second, preset, common",
    [
        ("cmu131_bvh11/131_01.bvh", "cmu_pybvh/cmu_12_01_walk.bvh", "cmu-max", False),
        ("cmu_pybvh/cmu_12_01_walk.bvh", "cmu131_bvh11/131_01.bvh", "cmu-mb", False),
        ("xia_dme/neutral_01_000.bvh", "cmu131_bvh11/131_01.bvh", "xia", False),
        ("bandai1/dataset-1_walk_normal_001.bvh", "cmu_pybvh/cmu_12_01_walk.bvh", "bandai", True),
        ("lafan_bvhtools/test.bvh", "cmu_pybvh/cmu_12_01_walk.bvh", "lafan", True),
    ],
)
def test_every_preset_on_a_shared_file_that_uses_it(first, second, preset, common):
    a, b = read_bvh(shared(first))[1:400], read_bvh(shared(second))[1:400]
    result = mocapshape.distance(a, b, joint_map=preset, common_joints=common)
    assert np.isfinite(result.distance) and result.distance > 0
    assert result.matching.renamed and result.matching.preset == preset
    if common:
        kept = set(a.skeleton.joint_names) - set(result.matching.dropped_first)
        assert {"Hips", "Head"} <= kept
        assert len(kept) >= 10  # the limbs, spine and head correspond


def test_the_mixamo_preset_reads_mixamorig_names(tmp_path):
    """No shared file uses Mixamo names: a LaFAN clip renamed into them (convert --map mixamo) reads back as the
    same motion with --map lafan."""
    lafan = shared("lafan_bvhtools/test.bvh")
    source = tmp_path / "lafan.bvh"
    write_bvh(read_bvh(lafan)[:200], source)
    renamed = tmp_path / "mixamo.bvh"
    assert run_cli("convert", source, "--map", "mixamo", "-o", renamed).exit_code == 0
    names = read_bvh(renamed).skeleton.joint_names
    assert all(n.startswith("mixamorig:") for n in names)
    result = mocapshape.distance(source, renamed, joint_map="lafan")
    assert result.distance < 1e-9
    assert run_cli("convert", source, "--map", "mixamorig:", "-o", tmp_path / "again.bvh").exit_code == 0


def test_common_joints_reports_what_it_drops(tmp_path):
    cmu, bandai = shared("cmu_pybvh/cmu_12_01_walk.bvh"), shared("bandai1/dataset-1_walk_normal_001.bvh")
    result = run_cli("distance", cmu, bandai, "--frames", "1:", "--map", "auto", "--common-joints", "--json", "-q")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert "warning: " in result.stderr and "--common-joints leaves out" in result.stderr
    assert "LThumb" in report["joints"][str(cmu)]["dropped_second"]
    assert report["joints"][str(bandai)]["dropped_second"] == ["joint_Root"]
    assert report["translations"]["unit"].startswith("body heights of each motion")
    heights = report["translations"]["body_heights"]
    assert heights[str(cmu)] != heights[str(bandai)]  # inches against centimetres: each its own
    refused = run_cli("distance", cmu, bandai, "--frames", "1:", "--map", "auto", "-q")
    assert refused.exit_code == 65 and "no preset makes the trees match" in refused.stderr


@pytest.mark.parametrize(
    "content, suffix, message",
    [
        ("[1, 2]", ".json", 'a joint map is a JSON object {"theirs": "ours"}'),
        ("{bad json", ".json", "not valid JSON"),
        ('{"LeftHip": ""}', ".json", "joint names must be non-empty text"),
        ('{"LeftHip": "A", "LeftKnee": "A"}', ".json", "are both mapped to 'A'"),
        ("LeftHip,LeftUpLeg,extra\n", ".csv", "a joint map line has two columns, got 3"),
        ("NoSuchJoint,LeftUpLeg\n", ".csv", "does not have: NoSuchJoint"),
        ('{"LeftHip": "RightHip"}', ".json", "joint names appear twice after the joint map: RightHip"),
    ],
)
def test_bad_maps_get_one_clear_line_and_exit_65(tmp_path, content, suffix, message):
    path = tmp_path / f"map{suffix}"
    path.write_text(content)
    result = run_cli("distance", FIXTURES / "cmu_131_01_walk.bvh", FIXTURES / "cmu_131_03_hop.bvh", "--map", path)
    assert result.exit_code == 65, result.stderr
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_unknown_preset_is_a_usage_error_and_a_missing_map_file_is_66(tmp_path):
    walk, hop = FIXTURES / "cmu_131_01_walk.bvh", FIXTURES / "cmu_131_03_hop.bvh"
    result = run_cli("distance", walk, hop, "--map", "cmu-mocap")
    assert result.exit_code == 2 and "unknown joint map 'cmu-mocap'" in result.stderr
    result = run_cli("distance", walk, hop, "--map", tmp_path / "absent.json")
    assert result.exit_code == 66 and "no such joint map file" in result.stderr
    assert run_cli("convert", walk, "--map", "auto", "-o", tmp_path / "x.bvh").exit_code == 2


def test_presets_cover_both_sides():
    for name, table in PRESETS.items():
        lefts = [k for k in table if k.startswith("Left")]
        assert all(k.replace("Left", "Right") in table for k in lefts), name
    assert preset_map("cmu-mb", ("Hips", "LeftHip", "lhand", "LFingers"))["lhand"] == "LeftFingerBase"


# ---- other proportions -------------------------------------------------------------------------------------------


def test_blend_between_proportions_scales_the_second_root_path_by_leg_lengths():
    """A Bandai walk (centimetres) blended at s = 1 with a CMU walk (cgspeed units) travels as far, in the Bandai
    skeleton, as the CMU walk scaled by the ratio of leg lengths."""
    bandai = read_bvh(shared("bandai1/dataset-1_walk_normal_001.bvh"))
    cmu = read_bvh(shared("cmu_pybvh/cmu_12_01_walk.bvh"))[1:]
    names = bandai.skeleton.joint_names
    cmu_common = editing.renamed(cmu, preset_map("bandai", cmu.skeleton.joint_names))
    cmu_common = mocapshape.model.correspondence.restricted(
        cmu_common, [n for n in names if n in cmu_common.skeleton.joint_names]
    )
    bandai_common = mocapshape.model.correspondence.restricted(bandai, [n for n in names if n != "joint_Root"])
    last = mocapshape.blend(bandai_common, cmu_common, 1.0, Metric(geometry="rotations", heading="fixed")).motion
    up = bandai.up_axis()
    travel = np.ptp(np.delete(last.world_positions()[:, 0], up, axis=1), axis=0).max()
    expected = np.ptp(np.delete(cmu.world_positions()[:, 0], up, axis=1), axis=0).max()
    ratio = leg_length(bandai_common) / leg_length(cmu_common)
    assert travel == pytest.approx(expected * ratio, rel=0.05)
    heights = bandai_common.body_height() / cmu_common.body_height()
    assert ratio == pytest.approx(heights, rel=0.1)  # other units (cm against cgspeed units), similar bodies
