"""Blending and loop closing: known endpoints, invariants on real motions, the exact closure gradient."""

import json

import numpy as np
import pytest

from mocapshape import Metric, distance
from mocapshape.geometry import so3
from mocapshape.geometry.srv import srv_transform
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.blending import blend_series
from mocapshape.operations.closing import close, closure_error_and_gradient
from mocapshape.operations.prepared import configuration_for

from conftest import FIXTURES, run_cli, shared


def wrapped_degrees(a, b):
    return (a - b + 180.0) % 360.0 - 180.0


ROTATIONS = Metric(geometry="rotations")


def joint_steps(motion) -> np.ndarray:
    """Per-frame rotation change of every rotation joint, radians, shape (frames - 1, joints)."""
    configuration = configuration_for(motion, ROTATIONS)
    steps = configuration.space.increments(configuration.curve(motion))[:, 3 * configuration.position_count :]
    return np.linalg.norm(steps.reshape(len(steps), -1, 3), axis=-1)


def resampled_rotations(motion, frames: int) -> np.ndarray:
    """The motion's rotations at ``frames`` evenly spaced fractional frames, on the geodesics between frames."""
    return motion.sample(np.linspace(0, motion.frame_count - 1, frames)).rotations()


@pytest.fixture(scope="module")
def walk_and_run():
    return read_bvh(shared("xia_dme/neutral_01_000.bvh")), read_bvh(shared("xia_dme/angry_13_000.bvh"))


def test_blend_weight_zero_reproduces_the_first_motion(walk_and_run):
    walk, run_ = walk_and_run
    blended = blend_series(walk, run_, [0.0])[0].motion
    assert blended.frame_count == walk.frame_count and blended.frame_time == walk.frame_time
    assert np.max(np.abs(wrapped_degrees(blended.channel_values, walk.channel_values))) < 1e-6


def test_blend_weight_one_reproduces_the_second_motion_on_the_blend_grid(walk_and_run):
    """s = 1 is the run, registered onto the walk: turned about the up axis by the free heading's angle (these two
    clips go opposite ways) and moved to start where the walk starts. (Blends pin the warp through both clips'
    contacts by default, which moves the angle a little: it is the distance's through the same landmarks.)"""
    walk, run_ = walk_and_run
    blended = blend_series(walk, run_, [1.0])[0].motion
    assert blended.frame_count == run_.frame_count  # its duration at the first motion's (equal) frame rate
    angle = distance(walk, run_, ROTATIONS, landmarks="contacts").angle
    assert abs(abs(np.degrees(angle)) - 180) < 10
    turned = run_.moved(so3.axis_rotation("XYZ"[walk.up_axis()], np.array(angle)), np.zeros(3))
    reference = resampled_rotations(turned, blended.frame_count)
    gaps = np.degrees(np.linalg.norm(so3.log(blended.rotations() @ np.swapaxes(reference, -1, -2)), axis=-1))
    assert np.mean(gaps) < 0.05 and np.max(gaps) < 0.5


def test_blend_weight_one_keeps_every_frame_of_a_faster_second_motion():
    """Walk onto hop: the warp runs up to several hop frames per walk frame; the subdivided grid loses none."""
    walk = read_bvh(FIXTURES / "cmu_131_01_walk.bvh").frames(1, None)
    hop = read_bvh(FIXTURES / "cmu_131_03_hop.bvh").frames(1, None)
    blended = blend_series(walk, hop, [1.0], Metric(geometry="rotations", heading="fixed"))[0].motion
    reference = resampled_rotations(hop, blended.frame_count)
    gaps = np.linalg.norm(so3.log(blended.rotations() @ np.swapaxes(reference, -1, -2)), axis=-1)
    assert np.percentile(gaps, 99) < 0.005 and np.median(gaps) < 1e-9


def test_walk_to_run_blend_keeps_bone_lengths_and_bounds_rotation_steps(walk_and_run):
    """The SRV geodesic itself (footplants off: IK may turn a leg faster than either input does; bone lengths with
    footplants are checked in test_blend_feet.py)."""
    walk, run_ = walk_and_run
    for blended in blend_series(walk, run_, [0.25, 0.5, 0.75], footplants=False).motions:
        positions = blended.world_positions()
        skeleton = blended.skeleton
        for joint in range(1, skeleton.joint_count):
            lengths = np.linalg.norm(positions[:, joint] - positions[:, skeleton.parents[joint]], axis=-1)
            np.testing.assert_allclose(lengths, np.linalg.norm(skeleton.offsets[joint]), atol=1e-9)
        bound = np.maximum(joint_steps(walk).max(axis=0), joint_steps(run_).max(axis=0))
        assert np.all(joint_steps(blended).max(axis=0) <= bound + 1e-9)
    durations = [m.duration for m in blend_series(walk, run_, [0.0, 0.5, 1.0]).motions]
    assert durations[1] == pytest.approx((durations[0] + durations[2]) / 2, abs=walk.frame_time)


def test_blend_without_alignment_differs_and_frame_options_apply(walk_and_run):
    walk, run_ = walk_and_run
    aligned = blend_series(walk, run_, [0.5], frames=200, frame_time=1 / 60)[0].motion
    plain = blend_series(walk, run_, [0.5], Metric(geometry="rotations", align=False), frames=200, frame_time=1 / 60)[
        0
    ].motion
    assert aligned.frame_count == plain.frame_count == 200 and aligned.frame_time == 1 / 60
    assert not np.allclose(aligned.channel_values, plain.channel_values)


def test_blend_cli_writes_a_series_and_refuses_a_bad_template(tmp_path):
    first, second = FIXTURES / "cmu_131_01_walk.bvh", FIXTURES / "cmu_131_03_hop.bvh"
    out = tmp_path / "blend_{w}.bvh"
    result = run_cli("blend", first, second, "-w", "0.25", "-w", "0.75", "-o", out, "--range", "1:300")
    assert result.exit_code == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blend_0.25.bvh", "blend_0.75.bvh"]
    assert read_bvh(tmp_path / "blend_0.25.bvh").skeleton.channels == read_bvh(first).skeleton.channels
    assert run_cli("blend", first, second, "-w", "0.2", "-w", "0.3", "-o", tmp_path / "x.bvh").exit_code == 2
    assert run_cli("blend", first, FIXTURES / "cmu_12_01_walk.bvh", "-o", tmp_path / "y.bvh").exit_code == 65
    assert not (tmp_path / "y.bvh").exists()


def test_closure_gradient_matches_finite_differences():
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, 300)
    configuration = configuration_for(motion, ROTATIONS)
    curve, space, weights = configuration.curve(motion), configuration.space, configuration.diagonal
    u = srv_transform(curve, space, weights)
    closed = np.ones(len(weights), bool)
    closed[[0, 2]] = False  # travel mode: horizontal root axes open
    start = curve.frames(slice(0, 1))
    _, gradient = closure_error_and_gradient(u, start, space, weights, closed)
    direction = np.random.default_rng(5).normal(size=u.shape)
    eps = 1e-6
    plus = closure_error_and_gradient(u + eps * direction, start, space, weights, closed)[0]
    minus = closure_error_and_gradient(u - eps * direction, start, space, weights, closed)[0]
    numeric = (plus - minus) / (2 * eps)
    assert abs(numeric - np.sum(gradient * direction)) < 1e-5 * abs(numeric)


@pytest.mark.parametrize(
    "relative, frames", [("cmu_pybvh/cmu_12_01_walk.bvh", "1:"), ("sfu_beeveeh/0007_Cartwheel001.bvh", "0:")]
)
def test_close_reaches_1e_6_rad_on_every_joint(relative, frames, tmp_path):
    out, report_path = tmp_path / "loop.bvh", tmp_path / "report.json"
    result = run_cli("close", shared(relative), "--range", frames, "-o", out, "--report", report_path, "--keep-last")
    assert result.exit_code == 0, result.stderr
    report = json.loads(report_path.read_text())
    assert report["converged"] and report["max_rotation_error_after"] <= 1e-6
    assert report["max_rotation_error_before"] > 1e-2 and 0 < report["relative_change"] < 0.1
    looped = read_bvh(out)
    rotations = looped.rotations()
    gaps = np.linalg.norm(so3.log(rotations[-1] @ np.swapaxes(rotations[0], -1, -2)), axis=-1)
    assert gaps.max() <= 1e-6
    up = looped.up_axis()
    assert (
        abs(looped.positions()[-1, 0, up] - looped.positions()[0, 0, up])
        <= 1e-6 * looped.skeleton.characteristic_length()
    )


def test_closed_loop_has_no_seam_jump_when_repeated():
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, None)
    looped = close(motion, window="whole").motion  # the whole clip, last frame dropped
    assert looped.frame_count == motion.frame_count - 1
    repeated = type(looped)(
        looped.skeleton, np.vstack([looped.channel_values, looped.channel_values[:1]]), looped.frame_time
    )
    steps = joint_steps(repeated)
    typical = np.percentile(joint_steps(motion), 99, axis=0)
    assert np.all(steps[-1] <= np.maximum(typical, 1e-9))


def test_close_refuses_fewer_than_three_frames_and_closes_three(tmp_path):
    out = tmp_path / "two.bvh"
    result = run_cli("close", FIXTURES / "cmu_12_01_walk.bvh", "--range", "1:3", "-o", out, "--keep-last")
    assert result.exit_code == 65 and "needs at least 3 frames, has 2" in result.stderr and not out.exists()
    result = run_cli("close", FIXTURES / "cmu_12_01_walk.bvh", "--range", "1:4", "-o", out, "--keep-last")
    assert result.exit_code == 0, result.stderr
    rotations = read_bvh(out).rotations()
    np.testing.assert_allclose(rotations[2], rotations[0], atol=1e-6)


def test_an_already_closed_motion_comes_back_unchanged():
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, None)
    loop = close(motion, keep_last=True, footplants=False, window="whole").motion  # the flow itself
    again = close(loop, keep_last=True, footplants=False, window="whole")
    assert again.iterations == 0
    np.testing.assert_allclose(again.motion.rotations(), loop.rotations(), atol=1e-9)
    np.testing.assert_allclose(again.motion.positions(), loop.positions(), atol=1e-9)


def test_close_root_modes():
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, None)
    travel = close(motion, root="travel", keep_last=True).motion.positions()[:, 0]
    closed = close(motion, root="closed", keep_last=True).motion.positions()[:, 0]
    assert np.linalg.norm(travel[-1] - travel[0]) > 0.3 * np.linalg.norm(
        motion.positions()[-1, 0] - motion.positions()[0, 0]
    )
    np.testing.assert_allclose(closed[-1], closed[0], atol=1e-6 * motion.skeleton.characteristic_length())
