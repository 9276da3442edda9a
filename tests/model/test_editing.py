"""The convert utilities on skeletons and motions (mocapshape.model.editing): mirror, frame rate, Euler order."""

import numpy as np
import pytest

import mocapshape
from mocapshape.io.bvh import read_bvh
from mocapshape.model import editing
from mocapshape.model.configuration import body_root
from mocapshape.model.motion import Motion

from conftest import FIXTURE_FILES, FIXTURES, SHARED_FILES, corpus_files, run_cli, shared
from helpers import rotation_gaps_degrees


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
    assert gaps[::4].max() < 2e-13  # the frames 30 fps kept (the README's figure; measured 7.5e-14)
    assert np.percentile(gaps, 99) < 2.5 and np.median(gaps) < 0.3


def test_a_frame_rate_round_trip_of_a_smooth_walk_keeps_every_frame_near_and_beats_slerp():
    """The same on a Xia walk (../shared), whose capture is smooth: every frame comes back within 2 degrees."""
    smooth = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    back = editing.resample(editing.resample(smooth, 30), 1 / smooth.frame_time)
    gaps = rotation_gaps_degrees(smooth.rotations()[: back.frame_count], back.rotations())
    assert gaps.max() < 2.0 and gaps[::4].max() < 2e-13  # measured 1.06e-13
    down = editing.resample(smooth, 30, interpolation="linear")
    linear = editing.resample(down, 1 / smooth.frame_time, interpolation="linear")
    linear_gaps = rotation_gaps_degrees(smooth.rotations()[: linear.frame_count], linear.rotations())
    assert np.percentile(gaps, 99) < 0.5 * np.percentile(linear_gaps, 99)  # cubic beats slerp


@pytest.mark.parametrize(
    "path",
    [pytest.param(p, id=f"fixture {p.name}") for p in FIXTURE_FILES]
    + [pytest.param(p, id=p.name) for p in SHARED_FILES if "bandai2" not in str(p)][:40],
)
def test_an_euler_order_change_keeps_forward_kinematics(path):
    """README, convert --euler-order: forward kinematics kept to 2e-14 of the body height (measured at most 2.3e-15
    on the shared files, 7.5e-16 on the fixtures)."""
    motion = read_bvh(path, warnings=[])[:300]
    for order in ("XYZ", "ZXY", "YZX"):
        changed = editing.with_euler_order(motion, order)
        assert all(
            changed.skeleton.rotation_order(j) == order
            for j in changed.skeleton.rotation_joints
            if len(set(motion.skeleton.rotation_order(j))) == 3
        )
        error = np.abs(changed.world_positions() - motion.world_positions()).max()
        assert error <= 2e-14 * motion.body_height()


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
    # mirrored: each output frame k is input frame 1 + 4 k (30 fps keeps every fourth frame of 120), with the left
    # foot where the reflection through the plane x = 0 puts the right foot (the CMU lateral axis is X)
    source = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")
    names = source.skeleton.point_names
    kept = source.world_positions()[1::4][: motion.frame_count]
    assert len(kept) == motion.frame_count
    for left, right in (("LeftFoot", "RightFoot"), ("RightHand", "LeftHand")):
        expected = kept[:, names.index(right)] * np.array([-1.0, 1.0, 1.0])
        found = motion.world_positions()[:, motion.skeleton.point_names.index(left)]
        np.testing.assert_allclose(found, expected, rtol=0, atol=1e-9 * source.body_height())
        assert np.abs(found - kept[:, names.index(left)]).max() > 0.1 * source.body_height()  # it did change
    for bad, message in (("--fps", "nan"), ("--euler-order", "XXY"), ("--mirror", "W")):
        result = run_cli("convert", FIXTURES / "cmu_12_01_walk.bvh", bad, message, "-o", tmp_path / "x.bvh")
        assert result.exit_code == 2
