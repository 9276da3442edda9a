"""Skeletons as users meet them: joints by name and tree in any order, joint maps and presets, common joints,
other proportions, and the convert utilities (frame rate, mirror, Euler order, rename) and concat."""

import json

import numpy as np
import pytest

import mocapshape
from mocapshape import Metric
from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh, write_bvh
from mocapshape.model import editing
from mocapshape.model.configuration import body_root
from mocapshape.model.correspondence import leg_length
from mocapshape.model.joint_maps import PRESETS, preset_map
from mocapshape.model.motion import Motion
from mocapshape.model.skeleton import EndSite, Skeleton
from mocapshape.operations import concat

from conftest import FIXTURES, SHARED_FILES, corpus_files, run_cli, shared

ROTATIONS = Metric(geometry="rotations")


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
    blended = mocapshape.blend(walk, walk_relisted, weight, footplants=False)
    assert blended.skeleton is walk.skeleton and blended.frame_count == walk.frame_count
    assert rotation_gaps_degrees(blended.rotations(), walk.rotations()).max() < 1e-6
    assert np.abs(blended.positions() - walk.positions()).max() < 1e-9 * walk.body_height()
    planted, same_order = mocapshape.blend(walk, walk_relisted, weight), mocapshape.blend(walk, walk, weight)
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
    last = mocapshape.blend(bandai_common, cmu_common, 1.0, Metric(geometry="rotations", heading="fixed"))
    up = bandai.up_axis()
    travel = np.ptp(np.delete(last.world_positions()[:, 0], up, axis=1), axis=0).max()
    expected = np.ptp(np.delete(cmu.world_positions()[:, 0], up, axis=1), axis=0).max()
    ratio = leg_length(bandai_common) / leg_length(cmu_common)
    assert travel == pytest.approx(expected * ratio, rel=0.05)
    heights = bandai_common.body_height() / cmu_common.body_height()
    assert ratio == pytest.approx(heights, rel=0.1)  # other units (cm against cgspeed units), similar bodies


# ---- convert utilities --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", corpus_files())
def test_mirroring_twice_gives_back_every_value_bit_for_bit(path):
    if path is None:
        pytest.skip("corpus absent")
    motion = read_bvh(path, warnings=[])[:200]
    twice = editing.mirror(editing.mirror(motion))
    assert np.array_equal(twice.channel_values, motion.channel_values)
    assert np.array_equal(twice.skeleton.offsets, motion.skeleton.offsets)
    assert [e.offset for e in twice.skeleton.end_sites] == [e.offset for e in motion.skeleton.end_sites]


def heading_change(motion: Motion) -> float:
    """Signed change (radians, about the up axis) of the root's travel direction from the first to the last
    second."""
    up = motion.up_axis()
    path = motion.world_positions()[:, body_root(motion)[-1]]
    second = max(round(1 / motion.frame_time), 2)
    start, end = path[second] - path[0], path[-1] - path[-1 - second]
    h1, h2 = (up + 1) % 3, (up + 2) % 3
    angle = np.arctan2(end[h2], end[h1]) - np.arctan2(start[h2], start[h1])
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def test_a_mirrored_left_turn_is_a_right_turn():
    left = read_bvh(shared("bandai2_classes/dataset-2_walk-turn-left_active_011.bvh"))
    mirrored = editing.mirror(left)
    assert abs(heading_change(left)) > np.radians(45)
    assert heading_change(mirrored) == pytest.approx(-heading_change(left), abs=1e-6)
    positions, mirrored_positions = left.world_positions(), mirrored.world_positions()
    axis = editing.lateral_axis(left, editing.mirror_partners(left.skeleton))
    names = left.skeleton.joint_names
    k_left, k_right = names.index("Hand_L"), names.index("Hand_R")
    reflected = positions[:, k_right].copy()
    reflected[:, axis] *= -1
    np.testing.assert_allclose(mirrored_positions[:, k_left], reflected, atol=1e-9 * left.body_height())
    assert mocapshape.distance(editing.mirror(mirrored), left).distance == 0.0


def test_a_frame_rate_round_trip_keeps_the_kept_frames_and_bounds_the_rest():
    """120 -> 30 -> 120 fps. The 30 fps frames are the source's (exact); between them, what the source does above
    15 Hz is gone (CMU toes jitter by up to 15 degrees per 120 Hz frame), so the bound there is statistical."""
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    down = editing.resample(walk, 30)
    back = editing.resample(down, 1 / walk.frame_time)
    assert down.frame_count == 131 and down.frame_time == 1 / 30
    n = back.frame_count
    gaps = rotation_gaps_degrees(walk.rotations()[:n], back.rotations()[:n])
    assert gaps[::4].max() < 1e-6  # the frames 30 fps kept
    assert np.percentile(gaps, 99) < 2.5 and np.median(gaps) < 0.3
    smooth = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    back = editing.resample(editing.resample(smooth, 30), 1 / smooth.frame_time)
    gaps = rotation_gaps_degrees(smooth.rotations()[: back.frame_count], back.rotations())
    assert gaps.max() < 2.0 and gaps[::4].max() < 1e-6
    down = editing.resample(smooth, 30, interpolation="linear")
    linear = editing.resample(down, 1 / smooth.frame_time, interpolation="linear")
    linear_gaps = rotation_gaps_degrees(smooth.rotations()[: linear.frame_count], linear.rotations())
    assert np.percentile(gaps, 99) < 0.5 * np.percentile(linear_gaps, 99)  # cubic beats slerp


@pytest.mark.parametrize("path", [pytest.param(p, id=p.name) for p in SHARED_FILES if "bandai2" not in str(p)][:40])
def test_an_euler_order_change_keeps_forward_kinematics(path):
    motion = read_bvh(path, warnings=[])[:300]
    for order in ("XYZ", "ZXY", "YZX"):
        changed = editing.with_euler_order(motion, order)
        assert all(
            changed.skeleton.rotation_order(j) == order
            for j in changed.skeleton.rotation_joints
            if len(set(motion.skeleton.rotation_order(j))) == 3
        )
        error = np.abs(changed.world_positions() - motion.world_positions()).max()
        assert error <= 1e-9 * motion.skeleton.characteristic_length()


def test_convert_options_chain_and_write_what_they_say(tmp_path):
    out = tmp_path / "walk.bvh"
    result = run_cli(
        "convert",
        FIXTURES / "cmu_12_01_walk.bvh",
        "--frames",
        "1:",
        "--euler-order",
        "zxy",
        "--mirror",
        "--fps",
        "30",
        "-o",
        out,
    )
    assert result.exit_code == 0, result.stderr
    motion = read_bvh(out)
    assert motion.fps == pytest.approx(30) and motion.skeleton.rotation_order(0) == "ZXY"
    for bad, message in (("--fps", "nan"), ("--euler-order", "XXY"), ("--mirror", "W")):
        result = run_cli("convert", FIXTURES / "cmu_12_01_walk.bvh", bad, message, "-o", tmp_path / "x.bvh")
        assert result.exit_code == 2


def test_concat_with_a_transition_blends_the_seam_and_keeps_both_clips_outside_it(tmp_path):
    """A walk into a hop, --transition 0.5: the walk's own frames up to the overlap (2 x 0.5 s), the hop's own
    rotations after it, and no joint or root step in the seam above the larger input's 99th percentile (measured:
    0.92 and 0.57 of it), where the cut jumps by 38 times it."""
    walk = read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:400]
    hop = read_bvh(FIXTURES / "cmu_131_03_hop.bvh")[1:400]
    a, b, out = tmp_path / "walk.bvh", tmp_path / "hop.bvh", tmp_path / "seam.bvh"
    write_bvh(walk, a)
    write_bvh(relisted(hop), b)
    result = run_cli("concat", a, b, "--transition", "0.5", "-o", out)
    assert result.exit_code == 0, result.stderr
    joined, cut = read_bvh(out), concat.concatenate([read_bvh(a), read_bvh(b)])
    overlap = round(2 * 0.5 / walk.frame_time) + 1
    kept = walk.frame_count - overlap
    assert joined.frame_count < cut.frame_count and joined.skeleton.joint_names == walk.skeleton.joint_names
    assert np.abs(joined.channel_values[:kept] - read_bvh(a).channel_values[:kept]).max() < 1e-9
    after = hop.frame_count - overlap
    assert rotation_gaps_degrees(joined.rotations()[-after:], hop.rotations()[-after:]).max() < 1e-6
    bound = np.maximum(np.percentile(rotation_steps(walk), 99, axis=0), np.percentile(rotation_steps(hop), 99, axis=0))
    seam = slice(kept - 1, joined.frame_count - after + 1)
    assert np.all(rotation_steps(joined)[seam] <= np.maximum(bound, 1e-4))
    assert (rotation_steps(cut)[walk.frame_count - 1] / np.maximum(bound, 1e-4)).max() > 10
    root_bound = max(np.percentile(root_steps(m), 99) for m in (walk, hop))
    assert root_steps(joined)[seam].max() <= 1.05 * root_bound
    too_long = run_cli("concat", a, b, "--transition", "5", "-o", tmp_path / "x.bvh")
    assert too_long.exit_code == 65 and "needs clips longer than that" in too_long.stderr
    too_short = run_cli("concat", a, b, "--transition", "0.001", "-o", tmp_path / "x.bvh")
    assert too_short.exit_code == 2 and "shorter than a frame" in too_short.stderr


def rotation_steps(motion) -> np.ndarray:
    """Per-frame rotation change of every joint, radians, shape (frames - 1, joints)."""
    rotations = motion.rotations()
    return np.linalg.norm(so3.log(rotations[1:] @ np.swapaxes(rotations[:-1], -1, -2)), axis=-1)


def root_steps(motion) -> np.ndarray:
    """Per-frame root displacement, file units, shape (frames - 1,)."""
    return np.linalg.norm(np.diff(motion.world_positions()[:, 0], axis=0), axis=1)


def test_concat_plays_clips_one_after_another_and_continues_the_root(tmp_path):
    walk = read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:]
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    write_bvh(walk[:300], a)
    write_bvh(relisted(walk[300:600]), b)
    out = tmp_path / "ab.bvh"
    result = run_cli("concat", a, b, "-o", out)
    assert result.exit_code == 0, result.stderr
    joined = read_bvh(out)
    assert joined.frame_count == 600 and joined.skeleton.joint_names == walk.skeleton.joint_names
    assert np.array_equal(joined.channel_values[:300], read_bvh(a).channel_values)
    root = joined.world_positions()[:, 0]
    steps = np.linalg.norm(np.diff(root, axis=0), axis=1)
    assert steps[299] <= 1.5 * np.percentile(steps, 99)  # no jump at the seam
    assert rotation_gaps_degrees(joined.rotations()[300:], walk.rotations()[300:600]).max() < 1e-6
    assert run_cli("concat", a, "-o", out).exit_code == 2
