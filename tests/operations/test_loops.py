"""Loops at whole cycles: `close` finds its loop window first, and a loop never changes a walk much.

Targets on walks, whole files without a range (CMU's T-pose frame 0 included): pose change (loop frames against the
input frames they come from) mean <= 3 degrees and max <= 20 degrees, seam step (largest joint, last loop frame into
the first) at most the clip's own 99th-percentile frame-to-frame step. bench/bench_close.py prints every walk.
"""

import json

import numpy as np
import pytest

from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh
from mocapshape.model.editing import resample
from mocapshape.operations.closing import close
from mocapshape.operations.looping import find_loop_window
from mocapshape.operations.pose import pose_change

from conftest import FIXTURES, run_cli, shared


def largest_joint_steps(motion) -> np.ndarray:
    """Per frame, the largest rotation joint's turn to the next frame, degrees (frames - 1,)."""
    rotations = motion.rotations()
    return np.degrees(np.linalg.norm(so3.log(np.swapaxes(rotations[:-1], -1, -2) @ rotations[1:]), axis=-1)).max(1)


def check_loop(motion):
    """Close with the defaults and check the targets; returns (pose change, Closure)."""
    result = close(motion)
    window, loop = result.window, result.motion
    assert window.method == "contacts" and window.cycles >= 1
    strikes = [s for frames in window.footstrikes.values() for s in frames]
    reach = round(0.1 / motion.frame_time)  # the ends sit at footstrikes, refined by at most 0.1 s
    assert min(abs(s - window.start) for s in strikes) <= reach
    assert min(abs(s - (window.stop - 1)) for s in strikes) <= reach
    assert loop.frame_count == window.stop - window.start - 1
    change = pose_change(loop, motion[window.start : window.start + loop.frame_count])
    assert change.mean <= 3.0 and change.max <= 20.0, (change.mean, change.max)
    seam = largest_joint_steps(type(loop)(loop.skeleton, loop.channel_values[[-1, 0]], loop.frame_time))[0]
    assert seam <= np.percentile(largest_joint_steps(motion), 99)
    return change, result


WALKS = [
    "xia_dme/neutral_01_000.bvh",
    "xia_dme/strutting_01_000.bvh",
    "cmu_pybvh/cmu_12_01_walk.bvh",
    "bandai1/dataset-1_walk_normal_001.bvh",
    "bandai2_classes/dataset-2_walk_normal_022.bvh",
]


@pytest.mark.parametrize("clip", WALKS, ids=[w.split("/")[-1] for w in WALKS])
def test_a_walk_loops_at_whole_cycles_and_changes_little(clip):
    motion = read_bvh(shared(clip), warnings=[])
    change, _ = check_loop(motion)
    whole = close(motion, window="whole")
    before = pose_change(whole.motion, motion[: whole.motion.frame_count])
    assert change.mean < before.mean and change.max < before.max  # no harm: better than today's whole-clip loop


def test_the_fixture_walk_loops_at_whole_cycles():
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")  # frame 0 is a T-pose: no window starts there
    _, result = check_loop(motion)
    assert result.window.start > 0


def test_a_walk_cut_half_a_cycle_out_of_phase_is_looped_at_whole_cycles():
    """The issue's case: a 3 s walk at 60 fps of about two gait cycles, whose first and last frames are far apart."""
    walk = resample(read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:], 60.0)
    starts = range(0, walk.frame_count - 180)
    rotations = walk.rotations()
    gaps = [
        np.degrees(np.linalg.norm(so3.log(rotations[s].swapaxes(-1, -2) @ rotations[s + 179]), -1)).max()
        for s in starts
    ]
    start = int(np.argmax(gaps))
    clip = walk[start : start + 180]
    assert gaps[start] > 30  # the ends are out of phase
    change, _ = check_loop(clip)
    whole = close(clip, window="whole")
    before = pose_change(whole.motion, clip[: whole.motion.frame_count])
    assert before.mean > 2 * change.mean and before.max > change.max


def test_pose_change_is_per_joint_degrees():
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:40]
    assert pose_change(motion, motion).max == 0.0
    turned = motion.channel_values.copy()
    joint = motion.skeleton.rotation_joints[3]
    name = motion.skeleton.joint_names[joint]
    column = motion.skeleton.channel_starts[joint] + motion.skeleton.channels[joint].index("Zrotation")
    turned[:20, column] += 30.0
    change = pose_change(type(motion)(motion.skeleton, turned, motion.frame_time), motion)
    assert change.per_joint[name]["max"] == pytest.approx(30.0, abs=1e-6)
    assert change.per_joint[name]["mean"] == pytest.approx(30.0 * 20 / 39, abs=1e-6)
    assert change.max == pytest.approx(30.0, abs=1e-6)
    with pytest.raises(ValueError, match="one input frame per output frame"):
        pose_change(motion, motion[1:])


def test_no_cycle_means_the_whole_clip():
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:8]  # too short to hold a cycle
    assert find_loop_window(motion).method == "whole"
    assert close(motion).motion.frame_count == motion.frame_count - 1


def test_close_command_reports_the_window_the_seam_and_the_pose_change(tmp_path):
    walk = FIXTURES / "cmu_12_01_walk.bvh"
    out, report_path = tmp_path / "loop.bvh", tmp_path / "loop.json"
    result = run_cli("close", walk, "-o", out, "--report", report_path)
    assert result.exit_code == 0, result.stderr
    assert "loop window frames" in result.stderr and "pose change mean" in result.stderr
    report = json.loads(report_path.read_text())
    window, seam, change = report["window"], report["seam"], report["pose_change"]
    assert window["method"] == "contacts" and window["cycles"] >= 1 and window["start_frame"] > 0
    assert window["start_seconds"] == pytest.approx(window["start_frame"] * 0.0083333)
    assert read_bvh(out).frame_count == window["frames"] - 1
    assert seam["gap_after_max_degrees"] < 1e-4 < seam["gap_before_max_degrees"]
    assert seam["step_degrees"] <= seam["input_step_p99_degrees"]
    assert change["mean_degrees"] <= 3 and change["max_degrees"] <= 20 and "RightLeg" in change["per_joint_degrees"]
    # --range keeps the user's window, reported in file frames; --whole closes the whole clip
    result = run_cli("close", walk, "--range", "10:300", "-o", tmp_path / "r.bvh", "--json")
    assert result.exit_code == 0, result.stderr
    window = json.loads(result.stdout)["window"]
    assert (window["method"], window["start_frame"], window["stop_frame"]) == ("range", 10, 300)
    result = run_cli("close", walk, "--whole", "-o", tmp_path / "w.bvh", "--json")
    assert result.exit_code == 0, result.stderr
    window = json.loads(result.stdout)["window"]
    assert (window["method"], window["start_frame"], window["stop_frame"]) == ("whole", 0, 524)
    assert read_bvh(tmp_path / "w.bvh").frame_count == 523
