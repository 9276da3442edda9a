"""The command line: exit codes, stdout/stderr discipline, info and convert on real files."""

import json
import subprocess
import sys

import numpy as np
import pytest

from mocapshape.cli import cli
from mocapshape.io.bvh import read_bvh

from conftest import FIXTURES, TINY_BVH, corpus_files, run_cli

WALK = FIXTURES / "cmu_12_01_walk.bvh"


def test_version_and_help_on_every_subcommand():
    assert run_cli("--version").output.startswith("mocapshape, version ")
    for command in cli.commands:
        result = run_cli(command, "--help")
        assert result.exit_code == 0 and "Exit codes" in result.output, command


@pytest.mark.parametrize("path", corpus_files())
def test_info_json_and_convert_round_trip_on_every_real_file(path, tmp_path):
    result = run_cli("info", "--json", path)
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)[0]
    motion = read_bvh(path, warnings=[])
    assert report["frames"] == motion.frame_count and report["joints"] == motion.skeleton.joint_count
    out = tmp_path / "out.bvh"
    assert run_cli("convert", path, "-o", out).exit_code == 0
    again = read_bvh(out, warnings=[])
    assert np.array_equal(again.channel_values.view(np.int64), motion.channel_values.view(np.int64))


def test_info_table_shows_timing_and_warnings(tmp_path):
    path = tmp_path / "mismatch.bvh"
    path.write_text(TINY_BVH.replace("Frames: 3", "Frames: 4"))
    result = run_cli("info", path)
    assert result.exit_code == 0
    assert "2 joints" in result.stdout and "3 frames" in result.stdout
    assert "'Frames: 4' but 3 frame rows follow" in result.stdout


def test_bad_input_gives_one_line_on_stderr_and_exit_65(tmp_path):
    path = tmp_path / "bad.bvh"
    path.write_text(TINY_BVH.replace("1 90 0 10 0 0 5 0 0", "1 90 0"))
    out = tmp_path / "out.bvh"
    out.write_text("keep me")
    result = run_cli("convert", path, "-o", out)
    assert result.exit_code == 65
    assert result.stdout == ""
    assert result.stderr == f"Error: {path}:20: frame row has 3 values, expected 9 (one per declared channel)\n"
    assert "Traceback" not in result.stderr
    assert out.read_text() == "keep me"


def test_missing_input_exit_66_and_strict_refuses_mismatch(tmp_path):
    assert run_cli("info", tmp_path / "none.bvh").exit_code == 66
    path = tmp_path / "mismatch.bvh"
    path.write_text(TINY_BVH.replace("Frames: 3", "Frames: 4"))
    result = run_cli("info", "--strict", path)
    assert result.exit_code == 65 and ":17: 'Frames: 4' but 3 frame rows follow (strict mode)" in result.stderr


def test_convert_refuses_to_overwrite_its_input(tmp_path):
    path = tmp_path / "walk.bvh"
    path.write_text(TINY_BVH)
    result = run_cli("convert", path, "-o", path)
    assert result.exit_code == 73 and "would overwrite an input" in result.stderr
    assert path.read_text() == TINY_BVH
    assert run_cli("convert", path, "-o", path, "--force").exit_code == 0


def test_convert_frame_range_drops_tpose_and_writes_to_stdout():
    result = run_cli("convert", WALK, "--frames", "1:", "-o", "-")
    assert result.exit_code == 0
    original = read_bvh(WALK)
    assert f"Frames: {original.frame_count - 1}\n" in result.stdout
    assert run_cli("convert", WALK, "--frames", "x", "-o", "-").exit_code == 2


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".json"])
def test_convert_exports_world_positions(suffix, tmp_path):
    out = tmp_path / f"positions{suffix}"
    assert run_cli("convert", WALK, "--frames", "1:11", "-o", out).exit_code == 0
    expected = read_bvh(WALK).frames(1, 11).world_positions()
    if suffix == ".csv":
        table = np.loadtxt(out, delimiter=",", skiprows=1)
        got = table[:, 2:].reshape(expected.shape)
    elif suffix == ".npz":
        got = np.load(out)["positions"]
    else:
        got = np.array(json.loads(out.read_text())["positions"])
    np.testing.assert_allclose(got, expected, rtol=1e-15, atol=1e-12)


def test_python_dash_m_runs_the_cli():
    result = subprocess.run([sys.executable, "-m", "mocapshape", "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and "mocapshape" in result.stdout


def test_blend_frame_count_and_its_deprecated_alias_frames(tmp_path):
    common = ("blend", WALK, WALK, "--range", "1:40", "-w", "0.5", "--no-align", "--no-footplants")
    new = run_cli(*common, "--frame-count", "30", "-o", tmp_path / "new.bvh")
    assert new.exit_code == 0, new.stderr
    assert "deprecated" not in new.stderr
    old = run_cli(*common, "--frames", "30", "-o", tmp_path / "old.bvh")
    assert old.exit_code == 0, old.stderr
    warnings = [line for line in old.stderr.splitlines() if "deprecated" in line]
    assert warnings == ["warning: blend --frames is deprecated; use --frame-count"]
    assert read_bvh(tmp_path / "new.bvh").frame_count == 30
    assert (tmp_path / "old.bvh").read_bytes() == (tmp_path / "new.bvh").read_bytes()
    both = run_cli(*common, "--frames", "30", "--frame-count", "30", "-o", tmp_path / "both.bvh")
    assert both.exit_code == 2 and not (tmp_path / "both.bvh").exists()
    assert "--frame-count" in run_cli("blend", "--help").stdout
    assert "--frames" not in run_cli("blend", "--help").stdout
