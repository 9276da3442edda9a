"""The closing flow's parts against answers derived here: the line search on functions with a known minimum, the
stall rule on gap sequences made by hand, the first step recomputed from the documented rule, and the report's
fields against the functions that define them (docs/METHOD.md section 5).

The synthetic open loop is conftest's TINY_BVH (a root and a chest, no feet): a root that walks 3 units along x and
rises ``rise`` units, turning 0.2 rad about y, and a chest that turns 0.4 rad about z, at constant speed.
"""

import numpy as np
import pytest

from mocapshape import Metric, Motion, read
from mocapshape.errors import MotionDataError, NotConvergedError
from mocapshape.feet.footskate import measure_feet
from mocapshape.geometry.srv import srv_transform
from mocapshape.io.bvh_parse import parse_bvh
from mocapshape.operations import closing
from mocapshape.operations.closing import (
    Closure,
    _closed_mask,
    _line_search,
    _seam_midpoint,
    _stopped_shrinking,
    close,
    closure_error_and_gradient,
)
from mocapshape.operations.looping import LoopWindow, find_loop_window, seam_cost, seam_report
from mocapshape.operations.pose import flexion_ranges
from mocapshape.operations.prepared import configuration_for

from conftest import FIXTURES, TINY_BVH

FRAMES = 31
HEIGHT = 15.0  # the TINY_BVH body height (hips to the chest's End Site)


def open_loop(rise: float = 2.0, frames: int = FRAMES, walk: float = 3.0) -> Motion:
    t = np.linspace(0.0, 1.0, frames)
    values = np.zeros((frames, 9))
    values[:, 0], values[:, 1] = walk * t, 100.0 + rise * t
    values[:, 5], values[:, 6] = np.degrees(0.2 * t), np.degrees(0.4 * t)  # root Yrotation, chest Zrotation
    return Motion(parse_bvh(TINY_BVH).skeleton, values, 1 / 30, "open")


class Counted:
    """phi(u) = 1/2 r(u)^2 for a residual r, and its gradient, counting the calls."""

    def __init__(self, residual, derivative):
        self.residual, self.derivative, self.calls = residual, derivative, 0

    def __call__(self, u):
        self.calls += 1
        r = self.residual(u)
        return 0.5 * float(np.sum(r**2)), r * self.derivative(u)


# the line search ------------------------------------------------------------------------------------------------


def test_the_line_search_closes_a_linear_isotropic_residual_in_one_step():
    """phi = |u|^2 / 2: the gradient is u, the slope |u|^2, so the first step 2 phi / slope = 1 lands on 0."""
    evaluate = Counted(lambda u: u, lambda u: np.ones_like(u))
    u = np.array([[3.0, -4.0], [0.5, 2.0]])
    phi, gradient = evaluate(u)
    trial, trial_phi, trial_gradient = _line_search(evaluate, u, gradient, phi, float(np.sum(gradient**2)))
    assert np.array_equal(trial, np.zeros_like(u)) and trial_phi == 0.0 and np.array_equal(trial_gradient, trial)
    assert evaluate.calls == 2  # the start, and one trial


def test_the_line_search_halves_the_step_until_armijos_condition_holds():
    """r = tanh(u) at u = 3 is nearly flat: the full step 2 phi / slope overshoots to u ~ -98 (where phi is
    higher), and the step is halved until phi falls by Armijo's 1e-4 step slope; the step taken is the first of
    2 phi / slope * 2^-k that does."""
    evaluate = Counted(np.tanh, lambda u: 1 - np.tanh(u) ** 2)
    u = np.array([3.0])
    phi, gradient = evaluate(u)
    slope = float(gradient @ gradient)

    def phi_at(step):
        return 0.5 * np.tanh(u[0] - step * gradient[0]) ** 2

    steps = 2 * phi / slope * 0.5 ** np.arange(60)
    taken = next(k for k, step in enumerate(steps) if phi_at(step) <= phi - 1e-4 * step * slope)
    assert taken >= 4  # the premise: several halvings
    trial, trial_phi, _ = _line_search(evaluate, u, gradient, phi, slope)
    assert trial == pytest.approx(u - steps[taken] * gradient, rel=1e-15) and trial_phi < phi
    assert evaluate.calls == 1 + taken + 1


def test_a_line_search_that_cannot_lower_the_error_gives_up_below_a_step_of_1e_12():
    """Every point but u itself is higher: the step is halved until it is below 1e-12, and that last trial
    (not lower, so the flow then stops as stalled) is returned."""
    evaluate = Counted(lambda v: 1.0 + np.abs(v - 5.0), lambda v: np.sign(v - 5.0) + (v == 5.0))
    u, direction = np.array([5.0]), np.array([1.0])
    phi, slope = 0.5, 1.0
    steps = 2 * phi / slope * 0.5 ** np.arange(60)
    last = int(np.argmax(steps < 1e-12))
    trial, trial_phi, _ = _line_search(evaluate, u, direction, phi, slope)
    assert trial[0] == 5.0 - steps[last] and trial_phi > phi and evaluate.calls == last + 1


def test_a_trial_that_lowers_phi_by_less_than_armijos_margin_is_halved():
    """phi = 1, slope = 1: the first step is 2; a trial at 0.9999 is lower, but not by 1e-4 * 2 * 1 (it would need
    0.9998), so the step is halved to 1, whose trial (0.5) is taken."""
    answers = iter([0.9999, 0.5])

    def evaluate(v):
        return next(answers), np.zeros_like(v)

    trial, trial_phi, _ = _line_search(evaluate, np.array([3.0]), np.array([1.0]), 1.0, 1.0)
    assert trial[0] == 2.0 and trial_phi == 0.5


# the stall rule -------------------------------------------------------------------------------------------------


def test_the_stall_rule_compares_the_last_gap_with_the_one_twenty_iterations_before():
    assert (closing.STALL_ITERATIONS, closing.STALL_FACTOR) == (20, 0.5)
    assert not _stopped_shrinking([1.0] * 20)  # 19 iterations: too soon to tell
    assert _stopped_shrinking([1.0] * 21)
    assert not _stopped_shrinking([1.0] + [0.5] * 20)  # halved in 20 iterations: still shrinking
    assert _stopped_shrinking([1.0] + [0.5000001] * 20)
    assert not _stopped_shrinking([2.0, 1.0] + [0.6] * 19)  # against the first of the last 21, not the second
    assert not _stopped_shrinking([1.0, 2.0] + [0.6] * 20)  # ... nor the one before it
    assert not _stopped_shrinking([1.0] * 20 + [0.4])  # the last gap, not the one before it


def test_a_flow_that_stops_shrinking_stalls_where_the_rule_says_and_keeps_the_least_gap(monkeypatch):
    """With a rule that asks for a 1000-fold shrink over 2 iterations (the flow quarters the gap each iteration),
    the flow stops at the first iteration that fails it, reports that it stalled and keeps the loop of least gap."""
    monkeypatch.setattr(closing, "STALL_ITERATIONS", 2)
    monkeypatch.setattr(closing, "STALL_FACTOR", 1e-3)
    with pytest.raises(NotConvergedError) as raised:
        close(open_loop(), window="whole", footplants=False)
    result = raised.value.result
    history = result.gap_history
    first = next(k for k in range(2, len(history)) if history[k] > 1e-3 * history[k - 2])
    assert result.stalled and not result.converged and result.iterations == first == len(history) - 1 == 2
    assert history[-1] > 1e-7 and history == sorted(history, reverse=True)
    kept = max(v for k, v in result.errors_after.items() if k != "Hips position")
    assert kept == pytest.approx(min(history), rel=1e-12)
    assert str(raised.value) == (
        f"open: closing stalled above the tolerance 1e-07 rad after 2 iterations: the largest gap, "
        f"{min(history):.3g}, stopped shrinking (by 0.001 over 2 iterations, or at all along the gradient); the loop "
        "of least gap is kept"
    )
    assert result.to_dict()["stalled"] is True and result.to_dict()["gap_history"] == history


def test_a_converging_flow_stops_at_the_first_gap_within_the_tolerance_and_never_meets_the_stall_rule():
    loop = close(open_loop(), window="whole", footplants=False)
    history = loop.gap_history
    assert loop.converged and not loop.stalled and "stalled" not in loop.to_dict()
    assert history[-1] <= 1e-7 < min(history[:-1]) and len(history) == loop.iterations + 1 == len(loop.phi_history)
    assert history[0] == pytest.approx(0.4, rel=1e-12)  # the chest's gap, the largest
    assert all(history[k + 1] < 0.3 * history[k] for k in range(len(history) - 1))  # about fourfold each time


def test_the_first_iteration_steps_along_the_metrics_l2_gradient():
    """Recomputed from the rule: from the seam midpoint, direction N W^-1 dphi/du (W the metric's diagonal, here
    with the chest weighing 4), the step the line search takes; phi after it is the flow's second phi."""
    motion = open_loop()
    metric = Metric(geometry="rotations", joint_weights={"Chest": 4.0})
    loop = close(motion, window="whole", footplants=False, metric=metric)
    configuration = configuration_for(motion, metric)
    space, diagonal = configuration.space, configuration.diagonal
    assert sorted(set(diagonal)) == [1.0, 4.0]  # the premise: an uneven metric
    curve = configuration.curve(motion)
    q = srv_transform(curve, space, diagonal)
    closed = _closed_mask(configuration, "travel", 1)
    start = _seam_midpoint(curve, space, closed.reshape(-1, 3).any(axis=1))
    phi, gradient = closure_error_and_gradient(q, start, space, diagonal, closed)
    direction = len(q) * gradient / diagonal
    slope = float(np.sum(gradient * direction))
    steps = 2 * phi / slope * 0.5 ** np.arange(60)

    def phi_at(step):
        return closure_error_and_gradient(q - step * direction, start, space, diagonal, closed)[0]

    step = next(s for s in steps if phi_at(s) <= phi - 1e-4 * s * slope)
    assert loop.phi_history[0] == pytest.approx(phi, rel=1e-14)
    assert loop.phi_history[1] == pytest.approx(phi_at(step), rel=1e-10)


def test_a_flow_whose_gradient_vanishes_above_the_tolerance_stops_as_stalled(monkeypatch):
    """No direction to descend along (a zero gradient, here forced): the flow stops at once, as stalled."""
    original = closing.closure_error_and_gradient

    def flat(*arguments):
        phi, gradient = original(*arguments)
        return phi, np.zeros_like(gradient)

    monkeypatch.setattr(closing, "closure_error_and_gradient", flat)
    with pytest.raises(NotConvergedError, match=r"^open: closing stalled above the tolerance 1e-07 rad after 0 "):
        close(open_loop(), window="whole", footplants=False)


def test_a_tolerance_below_the_floating_point_floor_stalls_when_no_step_lowers_phi():
    """At 1e-300 the gap falls to about 1e-32 and then no step along the gradient lowers phi: the flow stops there,
    before the 20-iteration rule could have fired, and keeps the least gap."""
    with pytest.raises(NotConvergedError) as raised:
        close(open_loop(), window="whole", footplants=False, tolerance=1e-300)
    result = raised.value.result
    history = result.gap_history
    assert result.stalled and len(history) == result.iterations + 1 < closing.STALL_ITERATIONS + 1
    assert 0 < min(history) < 1e-20 and "stopped shrinking" in str(raised.value)


def test_the_relative_change_is_how_far_the_srv_moved():
    """||sqrt(W) (u - q0)|| / ||sqrt(W) q0||, with u the SRV of the loop (kept whole, its last frame too)."""
    motion = open_loop()
    loop = close(motion, window="whole", footplants=False, keep_last=True)
    configuration = configuration_for(motion, Metric(geometry="rotations"))
    space, diagonal = configuration.space, configuration.diagonal
    q0 = srv_transform(configuration.curve(motion), space, diagonal)
    u = srv_transform(configuration.curve(loop.motion), space, diagonal)
    expected = np.linalg.norm(np.sqrt(diagonal) * (u - q0)) / np.linalg.norm(np.sqrt(diagonal) * q0)
    assert 0.05 < loop.relative_change == pytest.approx(expected, rel=1e-6)


def test_the_auto_window_is_the_one_find_loop_window_chooses():
    motion = open_loop()
    loop = close(motion, footplants=False)
    assert loop.window == find_loop_window(motion) and loop.window.reason != "the whole clip, as asked"


def test_on_directions_a_loops_twist_references_are_ramped_to_close():
    """The chest twists 0.4 rad about its own bone (y), which bone directions do not see: its rotation is taken
    from the input ramped to end where it starts, R_f exp(t_f log(R_last^T R_0)), so its twist is 0 throughout;
    the loop has the input's 31 frames less the last."""
    values = open_loop().channel_values.copy()
    values[:, 6], values[:, 8] = 0.0, np.degrees(np.linspace(0.0, 0.4, FRAMES))  # chest Yrotation only
    motion = Motion(parse_bvh(TINY_BVH).skeleton, values, 1 / 30, "twist")
    loop = close(motion, window="whole", footplants=False, metric=Metric(geometry="directions"))
    assert loop.converged and loop.motion.frame_count == FRAMES - 1
    np.testing.assert_allclose(loop.motion.channel_values[:, 6:9], 0.0, atol=1e-6)


def test_a_loops_footplants_ramp_in_over_the_seam_seconds_from_both_ends(monkeypatch):
    """Seven frames 0.1 s apart: the weight of the input's foot targets is smoothstep(min(k, 6 - k) * 0.1 / 0.35),
    the loop's frames are the input's (0, 1, ..., 6, as floats) and its ends are free."""
    seen = {}

    def record(loop, source, frames, **options):
        seen.update(frames=frames, **options)
        return None

    monkeypatch.setattr(closing, "source_footplants", record)
    motion = Motion(parse_bvh(TINY_BVH).skeleton, np.zeros((7, 9)), 0.1, "seven")
    assert closing._loop_footplants(motion, motion) is None
    x = np.array([0, 1, 2, 3, 2, 1, 0]) * 0.1 / 0.35
    np.testing.assert_allclose(seen["target_weight"], 3 * x**2 - 2 * x**3, rtol=0, atol=1e-15)
    assert np.array_equal(seen["frames"], np.arange(7.0)) and seen["free_ends"] is True


# what is closed -------------------------------------------------------------------------------------------------


def test_translations_start_where_the_window_does():
    """Only closed rotations start halfway across the seam: the root's position at the loop's first frame is the
    input's (its height is closed by the flow, its travel left open)."""
    motion = open_loop()
    loop = close(motion, window="whole", footplants=False)
    np.testing.assert_allclose(loop.motion.channel_values[0, :3], motion.channel_values[0, :3], atol=1e-9)


def test_an_excluded_joint_is_left_open_and_as_it_was():
    """The chest weighs 0: its gap stays 0.4 rad and its rotation is the input's at every frame (the flow, which
    rescales every factor's steps with the SRV's speed, would have shrunk its turn), while the root's is closed."""
    motion = open_loop()
    metric = Metric(geometry="rotations", exclude=("Chest",))
    loop = close(motion, window="whole", footplants=False, keep_last=True, metric=metric)
    assert loop.converged and loop.errors_after["Hips"] <= 1e-7
    assert loop.errors_after["Chest"] == pytest.approx(0.4, rel=1e-12) == loop.errors_before["Chest"]
    np.testing.assert_allclose(loop.motion.channel_values[:, 6:9], motion.channel_values[:, 6:9], atol=1e-9)


HEAD_BVH = (
    TINY_BVH.split("MOTION")[0].replace(
        "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}",
        "\t\tJOINT Head\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
        "\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 3 0\n\t\t\t}\n\t\t}",
    )
    + "MOTION\nFrames: 1\nFrame Time: 0.0333333\n"
    + " ".join(["0"] * 12)
    + "\n"
)  # a head above the chest


def test_an_excluded_bone_keeps_its_input_direction():
    """On bone directions, with a head above the chest, the chest's bone (chest to head) weighs 0: its world
    direction is the input's at every frame, and its gap is left as it was."""
    values = np.zeros((FRAMES, 12))
    values[:, :9] = open_loop().channel_values
    values[:, 9] = np.linspace(0.0, 20.0, FRAMES)  # the head turns 20 degrees about z
    motion = Motion(parse_bvh(HEAD_BVH).skeleton, values, 1 / 30, "head")
    metric = Metric(geometry="directions", exclude=("Chest",))
    loop = close(motion, window="whole", footplants=False, keep_last=True, metric=metric)
    configuration = configuration_for(motion, metric)
    assert configuration.space.names == ("Hips position", "Hips>Chest", "Chest>Head")
    assert list(configuration.diagonal.reshape(-1, 3).max(axis=1)) == [1.0, 1.0, 0.0]  # the premise
    assert loop.converged and loop.errors_after["Hips>Chest"] <= 1e-7
    np.testing.assert_allclose(
        configuration.curve(loop.motion).points[1][:, 1], configuration.curve(motion).points[1][:, 1], atol=1e-9
    )
    assert loop.errors_after["Chest>Head"] == loop.errors_before["Chest>Head"] > 0.3


@pytest.mark.parametrize("up, gap", [(0, 3.0), (1, 2.0), (2, 0.0)])
def test_the_travel_mode_closes_the_up_axis_it_is_given(up, gap):
    loop = close(open_loop(), window="whole", footplants=False, up=up)
    assert loop.errors_before["Hips position"] == pytest.approx(gap / HEIGHT, abs=1e-12)
    assert loop.converged and loop.errors_after["Hips position"] <= 1e-7


def test_three_frames_are_enough_and_the_whole_window_is_the_whole_clip():
    motion = open_loop(frames=3)
    loop = close(motion, window="whole", footplants=False)
    cost = seam_cost(motion, 0, 2)
    assert loop.converged and loop.motion.frame_count == 2 and cost > 0
    assert loop.window == LoopWindow(0, 3, "whole", cost, cost, 1, reason="the whole clip, as asked")


def test_inputs_closing_cannot_use_are_refused_with_one_line_naming_the_file():
    huge = open_loop(walk=1e300)
    with pytest.raises(MotionDataError) as raised:
        close(huge, window="whole")
    assert str(raised.value) == "open: position values too large to compute with (velocities overflow)"
    points = Motion(parse_bvh(TINY_BVH.replace("OFFSET 0 10 0", "OFFSET 0 0 0").replace("OFFSET 0 5 0", "OFFSET 0 0 0"))
                    .skeleton, open_loop().channel_values, 1 / 30, "points")  # fmt: skip
    with pytest.raises(MotionDataError) as raised:
        close(points, window="whole", metric=Metric(geometry="directions"))
    assert str(raised.value) == (
        "points: nothing to close with geometry 'directions': the skeleton has no bone of non-zero length (close "
        "joint rotations instead)"
    )


# the report -----------------------------------------------------------------------------------------------------


def test_the_reports_rotation_figures_leave_the_root_position_out():
    """A root that rises 10 units (0.67 body heights, more than any rotation's gap): the rotation maxima are the
    rotations', before and after one iteration, and the seam's gap after is the largest rotation's, in degrees."""
    with pytest.raises(NotConvergedError) as raised:
        close(open_loop(rise=10.0), window="whole", footplants=False, max_iterations=1)
    loop = raised.value.result
    report = loop.to_dict()
    rotations_after = max(loop.errors_after["Hips"], loop.errors_after["Chest"])
    assert loop.errors_before["Hips position"] > 0.4 and loop.errors_after["Hips position"] > rotations_after > 0
    assert report["max_rotation_error_before"] == pytest.approx(0.4, rel=1e-12)
    assert report["max_rotation_error_after"] == rotations_after
    assert report["seam"]["gap_after_max_degrees"] == np.degrees(rotations_after)


@pytest.mark.parametrize("keep_last", [False, True])
def test_the_reports_seam_and_flexion_are_those_of_the_loop_and_its_input(keep_last):
    loop = close(open_loop(), window="whole", footplants=False, keep_last=keep_last)
    report = loop.loop_report()
    seam = seam_report(loop.motion, loop.source, keep_last=keep_last)
    other = seam_report(loop.motion, loop.source, keep_last=not keep_last)
    assert seam["step_degrees"] != other["step_degrees"]  # the premise: keep_last changes the seam's step
    assert report["seam"] == {**seam, "gap_after_max_degrees": report["seam"]["gap_after_max_degrees"]}
    assert report["flexion_degrees"] == {"output": flexion_ranges(loop.motion), "input": flexion_ranges(loop.source)}


def test_a_hand_made_closure_without_a_window_reports_a_zero_cost_whole_window():
    motion = open_loop()
    errors = {"Hips": 0.0, "Chest": 0.0}
    window = Closure(motion, 0, True, errors, errors, 0.0, [0.0], source=motion).loop_report()["window"]
    assert window["seam_cost_degrees"] == 0.0 and window["best_seam_cost_degrees"] == 0.0
    assert Closure(motion, 0, True, errors, errors, 0.0, [0.0]).feet() is None


def test_a_closures_window_is_reported_in_file_frames():
    """The window 5 to 20 of an input that starts at file frame 3 (its frames 8 to 23 are the loop's): the report's
    window is in file frames."""
    source = open_loop()[8:23]
    errors = {"Hips": 0.0, "Chest": 0.0}
    window = LoopWindow(5, 20, "range", 0.0, 0.0)
    closure = Closure(source, 0, True, errors, errors, 0.0, [0.0], source=source, window=window)
    assert source.first_frame == 8
    report = closure.loop_report()["window"]
    assert (report["start_frame"], report["stop_frame"], report["frames"]) == (8, 23, 15)
    assert report["start_seconds"] == pytest.approx(8 / 30)


def test_a_walk_loops_footplants_ramp_in_over_the_seam_time_and_its_feet_are_measured_on_the_inputs_floor():
    """The first 2 s of a fixture walk closed whole (its seam gap spread over it), with and without footplants
    (both closed here in the test, not in a fixture, so that mutation testing sees the calls). The footplants'
    correction is 0 at the loop's first and last frames (the seam stays closed) and rises smoothly from both over
    SEAM_SECONDS (a smoothstep of the time to the nearer end; a foot is planted from the first frame). The feet of
    the loop are measured against the input's floor."""
    walk = read(FIXTURES / "cmu_131_01_walk.bvh")[1:240]
    held, plain = close(walk, window="whole"), close(walk, window="whole", footplants=False)
    change = np.abs(held.motion.channel_values - plain.motion.channel_values).max(axis=1)  # degrees, file units
    assert held.footplants is not None and sum(held.footplants.corrected_frames.values()) > 10 and change.max() > 5
    assert change[0] == 0.0 and change[-1] == 0.0 and change[-2] > 0.0
    assert 0 < change[1] <= 1e-2 * change.max() and change[1] < change[5] < change[10] < 0.5 * change.max()
    assert 10 * held.motion.frame_time < closing.SEAM_SECONDS
    assert plain.footplants is None and held.to_dict()["footplants"] == held.footplants.to_dict()
    before = measure_feet(held.source)
    feet = held.feet()
    assert feet == {"input": before.to_dict(), "output": measure_feet(held.motion, before.floor).to_dict()}
    assert feet["output"] != measure_feet(held.motion).to_dict()  # the premise: the loop's own floor differs
    assert held.to_dict()["feet"] == feet
