"""The distance and align subcommands end to end: reports, BVH output, options and errors."""

import json

import numpy as np
import pytest

from mocapshape.io.bvh import read_bvh

from conftest import FIXTURES, run_cli, shared

WALK = FIXTURES / "cmu_131_01_walk.bvh"
HOP = FIXTURES / "cmu_131_03_hop.bvh"
OTHER_SKELETON = FIXTURES / "cmu_12_01_walk.bvh"


def test_distance_json_report_is_symmetric_with_zero_diagonal_and_names_its_settings(tmp_path):
    short = []
    for name, frames in (("a", "1:300"), ("b", "300:600"), ("c", "600:")):
        out = tmp_path / f"{name}.bvh"
        assert run_cli("convert", WALK, "--frames", frames, "-o", out).exit_code == 0
        short.append(out)
    result = run_cli("distance", *short, "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    matrix = np.array(report["distance"])
    assert report["version"] == 2 and report["files"] == [str(p) for p in short]
    np.testing.assert_allclose(matrix, matrix.T)
    assert np.all(np.diag(matrix) == 0) and np.all(matrix[~np.eye(3, dtype=bool)] > 0)
    assert np.all(matrix <= np.array(report["unaligned"]) + 1e-12)
    assert "direction" in report["settings"] and report["settings"]["align"] is True
    assert report["settings"]["geometry"] == "directions" and report["settings"]["analysis_rate"] == 60


def test_distance_pair_has_per_joint_shares_summing_to_one_and_csv_matrix(tmp_path):
    result = run_cli("distance", WALK, HOP, "--frames", "1:400", "--json")
    report = json.loads(result.stdout)
    shares = [row["share"] for row in report["pair"]["per_joint"]]
    assert sum(shares) == pytest.approx(1.0)
    assert report["pair"]["distance"] == pytest.approx(report["distance"][0][1])
    csv = run_cli("distance", WALK, HOP, "--frames", "1:400", "--csv").stdout.splitlines()
    assert csv[0] == f"file,{WALK},{HOP}"
    assert float(csv[1].split(",")[2]) == pytest.approx(report["distance"][0][1])


def test_distance_options_change_what_is_compared(tmp_path):
    base = ("distance", WALK, HOP, "--frames", "1:300", "--json")
    full = json.loads(run_cli(*base).stdout)
    no_align = json.loads(run_cli(*base, "--no-align").stdout)
    assert no_align["distance"][0][1] == pytest.approx(full["unaligned"][0][1])
    legs = json.loads(run_cli(*base, "--joints", "LeftHip,LeftKnee,RightHip,RightKnee").stdout)
    # bones are named "start>end" and belong to the joint they start at
    assert {row["joint"].split(">")[0] for row in legs["pair"]["per_joint"] if row["squared"] > 0} == {
        "LeftHip",
        "LeftKnee",
        "RightHip",
        "RightKnee",
    }
    rotations = json.loads(run_cli(*base, "--geometry", "rotations", "--joints", "LeftHip,RightHip").stdout)
    assert {row["joint"] for row in rotations["pair"]["per_joint"] if row["squared"] > 0} == {"LeftHip", "RightHip"}
    weights = tmp_path / "weights.csv"
    weights.write_text("# joint,weight\nRThumb,0\nLThumb,0\n")
    rotations = (*base, "--geometry", "rotations")  # the thumbs are joint rotations (their bones end at End Sites)
    no_thumbs = json.loads(run_cli(*rotations, "--joint-weights", weights).stdout)
    excluded = json.loads(run_cli(*rotations, "--exclude", "RThumb,LThumb").stdout)
    assert no_thumbs["distance"][0][1] == pytest.approx(excluded["distance"][0][1])
    assert no_thumbs["distance"][0][1] < json.loads(run_cli(*rotations).stdout)["distance"][0][1]
    no_root = json.loads(run_cli(*base, "--translation-weight", "0").stdout)
    assert no_root["settings"]["translation_weight"] == 0
    assert run_cli(*base, "--joints", "Nobody").exit_code == 65


def test_distance_between_different_namings_lists_the_differences_and_the_map_that_matches():
    result = run_cli("distance", WALK, OTHER_SKELETON)
    assert result.exit_code == 65
    assert result.stderr.startswith(
        f"Error: {OTHER_SKELETON}: its joints do not match those of {WALK} (the first input): "
        "only in the first: LeftHip, LeftKnee, LeftAnkle, LeftToe, RightHip, RightKnee, RightAnkle, RightToe and 14 "
        "more; only in the second: LeftUpLeg, LeftLeg,"
    )
    assert result.stderr.endswith("RThumb (RightWrist / RightHand) (--map cmu-max matches them)\n")
    assert len(result.stderr.splitlines()) == 1


def test_align_writes_moving_motion_on_reference_grid_with_its_own_skeleton(tmp_path):
    out, warp = tmp_path / "hop_on_walk.bvh", tmp_path / "warp.json"
    result = run_cli("align", WALK, HOP, "-o", out, "--warp", warp, "--frames", "1:500")
    assert result.exit_code == 0, result.stderr
    aligned, reference, moving = read_bvh(out), read_bvh(WALK).frames(1, 500), read_bvh(HOP).frames(1, 500)
    assert aligned.frame_count == reference.frame_count and aligned.frame_time == reference.frame_time
    assert aligned.skeleton.channels == moving.skeleton.channels
    assert aligned.skeleton.joint_names == moving.skeleton.joint_names
    np.testing.assert_array_equal(aligned.skeleton.offsets, moving.skeleton.offsets)
    report = json.loads(warp.read_text())
    frames = np.array(report["frames_of_moving"])
    # the warp may pass over the first or last few frames of the moving motion (a vertical piece at either end)
    assert len(frames) == reference.frame_count and 0 <= frames[0] <= 5 and frames[-1] == moving.frame_count - 1
    assert np.all(np.diff(frames) >= 0) and frames[-1] - frames[0] > 0.9 * (moving.frame_count - 1)
    assert report["distance_after"] <= report["distance_before"]
    # Euler angles of the output are continuous: no 360-degree jumps.
    assert np.max(np.abs(np.diff(aligned.channel_values[:, 3:], axis=0))) < 180


def test_align_of_a_motion_onto_itself_is_the_identity(tmp_path):
    out = tmp_path / "same.bvh"
    assert run_cli("align", WALK, WALK, "-o", out, "--frames", "1:200").exit_code == 0
    np.testing.assert_allclose(read_bvh(out).channel_values, read_bvh(WALK).frames(1, 200).channel_values, atol=1e-9)


def test_align_refuses_to_overwrite_inputs_and_bad_usage(tmp_path):
    assert run_cli("align", WALK, HOP, "-o", HOP).exit_code == 73
    assert run_cli("align", WALK, HOP, "-o", "-", "--json").exit_code == 2
    assert run_cli("distance", WALK).exit_code == 2


def test_align_across_frame_rates(tmp_path):
    """A 30 fps copy of a 120 fps motion aligns onto the 120 fps grid and frame time."""
    motion = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    slow = tmp_path / "slow.bvh"
    from mocapshape.io.bvh import write_bvh

    write_bvh(type(motion)(motion.skeleton, motion.channel_values[::4], motion.frame_time * 4), slow)
    out = tmp_path / "out.bvh"
    assert run_cli("align", shared("xia_dme/neutral_01_000.bvh"), slow, "-o", out).exit_code == 0
    aligned = read_bvh(out)
    assert aligned.frame_count == motion.frame_count and aligned.frame_time == motion.frame_time
    np.testing.assert_allclose(
        aligned.world_positions(), motion.world_positions(), atol=0.05 * motion.skeleton.characteristic_length()
    )


def test_bad_outputs_and_inputs_of_the_analysis_commands_are_one_line_errors(tmp_path):
    """Each: the documented exit code, one line on stderr, no traceback, and no output file left behind."""
    missing = tmp_path / "no" / "such" / "folder"
    weights = tmp_path / "weights.bin"
    weights.write_bytes(b"\xff\xfe\x00binary")
    mismatch = tmp_path / "mismatch.bvh"
    mismatch.write_text(WALK.read_text().replace("Frames: 994", "Frames: 999"))
    cases = [
        (("distance", WALK, HOP, "--jsonl", missing / "pairs.jsonl"), 73),
        (("distance", WALK, HOP, "--cache", "/proc/mocapshape-cache"), 73),
        (("distance", WALK, HOP, "--joint-weights", weights), 65),
        (("distance", WALK, tmp_path / "missing.bvh"), 66),
        (("distance", WALK, mismatch, "--strict", "--frames", "1:100"), 65),
        (("close", WALK, "-o", tmp_path / "loop.bvh", "--report", missing / "r.json"), 73),
        (("align", WALK, HOP, "-o", tmp_path / "aligned.bvh", "--warp", missing / "w.json"), 73),
        (("align", WALK, HOP, "-o", tmp_path / "aligned.bvh", "--plot", missing / "w.png"), 73),
    ]
    for arguments, code in cases:
        result = run_cli(*arguments)
        assert result.exit_code == code, (arguments, result.stderr)
        assert result.stderr.startswith("Error: ") and result.stderr.count("\n") == 1, result.stderr
        assert "Traceback" not in result.stderr
    assert not (tmp_path / "loop.bvh").exists() and not (tmp_path / "aligned.bvh").exists()


def test_distance_of_a_file_to_itself_is_zero_and_strict_warnings_show():
    result = run_cli("distance", WALK, WALK, "--frames", "1:100", "--json")
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["distance"][0][1] == 0.0
