"""Loop closing on a synthetic motion whose gaps are known by construction (no ../shared, no feet: no footplants).

A root that walks 3 units along x, rises 2 units and turns 0.2 rad about y, and a chest that turns 0.4 rad about z,
each at constant speed over 31 frames: the end-to-start gaps are 0.2 and 0.4 rad and 2 units up.
"""

import numpy as np
import pytest

from mocapshape import Metric, Motion
from mocapshape.errors import ArgumentError, MotionDataError, NotConvergedError
from mocapshape.geometry import so3
from mocapshape.io.bvh_parse import parse_bvh
from mocapshape.operations.closing import (
    Closure,
    _closed_mask,
    _closed_rotations,
    close,
    closure_error_and_gradient,
    closure_errors,
)
from mocapshape.operations.prepared import configuration_for

from conftest import TINY_BVH

FRAMES = 31


def open_loop(chest_turn: float = 0.4, there_and_back: bool = False) -> Motion:
    layout = parse_bvh(TINY_BVH).skeleton
    t = np.linspace(0.0, 1.0, FRAMES)
    shape = np.sin(np.pi * t) if there_and_back else t  # back where it started, or at constant speed
    values = np.zeros((FRAMES, 9))
    values[:, 0], values[:, 1] = 3.0 * t, 100.0 + 2.0 * shape
    values[:, 5] = np.degrees(0.2 * shape)  # root Yrotation
    values[:, 6] = np.degrees(chest_turn * shape)  # chest Zrotation
    return Motion(layout, values, 1 / 30, "open")


def gaps(closure):
    return {name: round(value, 12) for name, value in closure.errors_before.items()}


def test_the_gaps_before_closing_are_the_constructed_ones_and_phi_is_half_their_weighted_square():
    motion = open_loop()
    loop = close(motion, window="whole", footplants=False)
    height = motion.body_height()
    assert height == pytest.approx(15.0)  # without two leaves: the rest pose's span, hips to the chest's End Site
    assert gaps(loop) == {"Hips position": round(2.0 / height, 12), "Hips": 0.2, "Chest": 0.4}
    configuration = configuration_for(motion, Metric(geometry="rotations"))
    curve = configuration.curve(motion)
    from mocapshape.geometry.srv import srv_transform

    q = srv_transform(curve, configuration.space, configuration.diagonal)
    closed = _closed_mask(configuration, "travel", 1)
    phi, gradient = closure_error_and_gradient(
        q, curve.frames(slice(0, 1)), configuration.space, configuration.diagonal, closed
    )
    weights = configuration.diagonal.reshape(-1, 3)[:, 0]
    expected = 0.5 * (weights[0] * (2.0 / height) ** 2 + weights[1] * 0.2**2 + weights[2] * 0.4**2)
    assert phi == pytest.approx(expected, rel=1e-9)
    found = closure_errors(q, curve.frames(slice(0, 1)), configuration.space, configuration.diagonal)
    np.testing.assert_allclose(found[0][0], [3.0 / height, 2.0 / height, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.abs(found[1]), [[0, 0.2, 0], [0, 0, 0.4]], atol=1e-12)
    direction = np.random.default_rng(0).normal(size=q.shape)
    eps = 1e-6
    plus = closure_error_and_gradient(
        q + eps * direction, curve.frames(slice(0, 1)), configuration.space, configuration.diagonal, closed
    )[0]
    minus = closure_error_and_gradient(
        q - eps * direction, curve.frames(slice(0, 1)), configuration.space, configuration.diagonal, closed
    )[0]
    assert np.sum(gradient * direction) == pytest.approx((plus - minus) / (2 * eps), rel=1e-6)


def test_which_coordinates_each_root_mode_closes():
    """travel: the up axis of the translation and every rotation; closed: all of the translation; free: none of it."""
    configuration = configuration_for(open_loop(), Metric(geometry="rotations"))
    rotations = [True] * 6
    assert _closed_mask(configuration, "travel", 1).tolist() == [False, True, False] + rotations
    assert _closed_mask(configuration, "travel", 2).tolist() == [False, False, True] + rotations
    assert _closed_mask(configuration, "closed", 1).tolist() == [True] * 3 + rotations
    assert _closed_mask(configuration, "free", 1).tolist() == [False] * 3 + rotations


@pytest.mark.parametrize("root", ["travel", "closed", "free"])
def test_closing_meets_the_tolerance_splits_the_seam_and_keeps_what_it_should(root):
    """Every closed gap ends under the tolerance; the loop starts halfway across each rotation's seam (chest 0.2
    rad); with keep_last its last frame is its first on what was closed; travel closes the height and leaves the
    walk along x open, closed closes both, free neither. (Closing slows the walk too: a step is q |q| / N with |q|
    the whole frame's norm, and the flow stills the constant turns that cannot close otherwise.)"""
    motion = open_loop()
    loop = close(motion, window="whole", root=root, footplants=False, keep_last=True, tolerance=1e-9)
    assert loop.converged and loop.iterations >= 1 and loop.motion.frame_count == FRAMES
    assert all(value <= 1e-9 for name, value in loop.errors_after.items() if root != "free" or "position" not in name)
    assert loop.phi_history[-1] < 1e-12 < loop.phi_history[0] and loop.relative_change > 0
    values = loop.motion.channel_values
    chest = so3.from_euler("ZXY", np.radians(values[:, 6:9]))
    np.testing.assert_allclose(so3.log(chest[0])[2], 0.2, atol=1e-9)  # halfway across the chest's seam
    np.testing.assert_allclose(so3.log(chest[-1] @ chest[0].T), 0.0, atol=1e-9)
    x_gap, y_gap = values[-1, 0] - values[0, 0], values[-1, 1] - values[0, 1]
    assert abs(x_gap) <= 1e-7 if root == "closed" else abs(x_gap) > 0.1
    assert abs(y_gap) <= 1e-7 if root != "free" else abs(y_gap) > 0.1
    dropped = close(motion, window="whole", root=root, footplants=False, tolerance=1e-9)
    assert dropped.motion.frame_count == FRAMES - 1
    np.testing.assert_array_equal(dropped.motion.channel_values, values[:-1])


def test_a_motion_already_closed_comes_back_as_it_is():
    motion = open_loop(there_and_back=True)
    loop = close(motion, window="whole", footplants=False, keep_last=True)
    assert loop.converged and loop.iterations == 0 and loop.relative_change == 0.0
    np.testing.assert_allclose(loop.motion.channel_values, motion.channel_values, atol=1e-9)


def test_closing_checks_its_arguments_with_one_clear_message():
    motion = open_loop()
    cases = [
        ({"window": "half"}, r"^window must be one of auto, whole, got 'half'$"),
        ({"root": "up"}, r"^root must be one of travel, closed, free, got 'up'$"),
        ({"up": 3}, r"^up must be 0, 1 or 2 \(X, Y, Z\), got 3$"),
        ({"tolerance": 0.0}, r"^tolerance must be a positive number of radians, got 0\.0$"),
        ({"tolerance": float("nan")}, r"^tolerance must be a positive number of radians, got nan$"),
    ]
    for arguments, message in cases:
        with pytest.raises(ArgumentError, match=message):
            close(motion, **arguments)
    with pytest.raises(MotionDataError, match=r"^open: closing a loop needs at least 3 frames, has 2$"):
        close(motion[:2])
    with pytest.raises(NotConvergedError, match=r"^open: closing did not reach the tolerance 1e-07 rad in 1 iter"):
        close(motion, window="whole", footplants=False, max_iterations=1)


def test_the_closing_report_by_hand():
    """The report of the whole open loop: the seam's gaps before (0.4 and 0.2 rad: max 22.9, mean 17.2 degrees)
    and after (under the tolerance), the window (all 31 frames, 31 / 30 s), the pose change (the chest's at most the
    0.2 rad of the split seam), the flow's history, and no feet (the skeleton has none)."""
    loop = close(open_loop(), window="whole", footplants=False)
    report = loop.to_dict()
    assert list(report) == [
        "window", "seam", "pose_change", "flexion_degrees", "iterations", "converged", "relative_change",
        "max_rotation_error_before", "max_rotation_error_after", "closure_error_before", "closure_error_after",
        "phi_history", "gap_history", "units", "footplants", "feet",
    ]  # fmt: skip
    window = report["window"]
    assert (window["method"], window["start_frame"], window["stop_frame"], window["frames"]) == ("whole", 0, 31, 31)
    assert window["seconds"] == pytest.approx(31 / 30) and window["reason"] == "the whole clip, as asked"
    seam = report["seam"]
    assert seam["gap_before_max_degrees"] == pytest.approx(np.degrees(0.4), rel=1e-9)
    assert seam["gap_before_mean_degrees"] == pytest.approx(np.degrees(0.3), rel=1e-9)
    assert seam["gap_after_max_degrees"] <= np.degrees(1e-7) and seam["step_degrees"] <= np.degrees(1e-7)
    chest = report["pose_change"]["per_joint_degrees"]["Chest"]
    assert chest["max"] == pytest.approx(np.degrees(0.2), rel=1e-6)
    assert report["max_rotation_error_before"] == pytest.approx(0.4, rel=1e-12)
    assert report["max_rotation_error_after"] <= 1e-7 and report["converged"] is True
    assert report["closure_error_before"] == loop.errors_before and report["phi_history"] == loop.phi_history
    assert report["iterations"] == loop.iterations == len(loop.phi_history) - 1
    assert (
        report["units"]
        == "radians for rotations and bone directions, body heights for '<joint> position' (closed axes)"
    )
    assert report["footplants"] is None and report["feet"] is None
    expected = f"Closure(30 frames, converged=True, iterations={loop.iterations}, relative_change="
    assert repr(loop) == expected + f"{loop.relative_change:.3g})"


def test_closed_twist_references_undo_a_constant_spin_exactly():
    """R_f = C_j exp(t_f w_j) (a constant spin w_j per joint after a fixed C_j, t_f = f / (frames - 1)): ramped to
    end where they start, R_f exp(t_f log(R_last^T R_0)) = C_j exp(t_f w_j) exp(-t_f w_j) = C_j at every frame."""
    spins = np.array([[0.3, -0.2, 0.5], [0.0, 1.1, 0.0], [-0.7, 0.1, 0.2]])
    fixed = so3.exp(np.array([[0.4, 0.0, -0.3], [0.2, 0.9, 0.1], [0.0, 0.0, 2.0]]))
    t = np.linspace(0.0, 1.0, 9)[:, None, None]
    rotations = fixed[None] @ so3.exp(t * spins[None])
    closed = _closed_rotations(rotations)
    np.testing.assert_allclose(closed, np.broadcast_to(fixed, closed.shape), atol=1e-14)


def test_a_closure_made_by_hand_without_a_window_reports_the_whole_input():
    motion = open_loop(there_and_back=True)
    errors = {"Hips": 0.0, "Chest": 0.0}
    closure = Closure(motion, 0, True, errors, errors, 0.0, [0.0], source=motion)
    window = closure.loop_report()["window"]
    assert (window["method"], window["start_frame"], window["stop_frame"], window["frames"]) == ("whole", 0, 31, 31)
    assert window["seconds"] == pytest.approx(31 / 30)
    assert closure.loop_report()["seam"]["gap_after_max_degrees"] == 0.0
    assert Closure(motion, 0, True, errors, errors, 0.0, [0.0]).loop_report() is None
