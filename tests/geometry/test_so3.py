"""SO(3) maths: group laws, exp/log round trips, Euler conventions against scipy, continuity of Euler choice."""

from itertools import permutations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mocapshape.errors import ArgumentError
from mocapshape.geometry import so3

from strategies import rotation_vectors

rotvecs = rotation_vectors  # angles 0 to pi, the branch points among them (tests/strategies.py)


@given(rotvecs)
def test_log_after_exp_is_identity_and_at_pi_either_half_turn(rotvec):
    """log(exp(v)) = v below pi; at a half turn both v and -v are the same rotation and either may come back;
    exp(log(R)) = R always."""
    back = so3.log(so3.exp(rotvec))
    if np.linalg.norm(rotvec) < np.pi - 1e-6:
        np.testing.assert_allclose(back, rotvec, atol=1e-9)
    else:
        assert np.allclose(back, rotvec, atol=1e-5) or np.allclose(back, -rotvec, atol=1e-5), (back, rotvec)
    assert np.linalg.norm(back) <= np.pi + 1e-12
    np.testing.assert_allclose(so3.exp(back), so3.exp(rotvec), atol=1e-12)


@given(rotvecs)
def test_exp_is_a_rotation_and_matches_scipy(rotvec):
    matrix = so3.exp(rotvec)
    np.testing.assert_allclose(matrix @ matrix.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(matrix, Rotation.from_rotvec(rotvec).as_matrix(), atol=1e-12)
    assert np.linalg.det(matrix) == pytest.approx(1.0, abs=1e-12)


def test_exp_and_log_are_accurate_near_zero():
    tiny = np.array([1e-9, -2e-9, 3e-10])
    np.testing.assert_allclose(so3.log(so3.exp(tiny)), tiny, rtol=1e-6, atol=1e-18)


def test_log_is_stable_through_angle_pi():
    """A joint spinning about z through pi: increments stay small and exact, angles stay in [0, pi]."""
    angles = np.linspace(np.pi - 0.05, np.pi + 0.05, 11)
    matrices = so3.axis_rotation("Z", angles)
    increments = so3.log(matrices[1:] @ np.swapaxes(matrices[:-1], -1, -2))
    np.testing.assert_allclose(increments, np.tile([0, 0, 0.01], (10, 1)), atol=1e-12)
    near_pi = so3.log(so3.axis_rotation("Z", np.pi - 1e-12))
    np.testing.assert_allclose(np.abs(near_pi), [0, 0, np.pi], atol=1e-9)


@pytest.mark.parametrize("order", ["".join(p) for p in permutations("XYZ")])
def test_from_euler_composes_in_listed_order_like_scipy_intrinsic(order):
    angles = np.random.default_rng(1).uniform(-3, 3, size=(20, 3))
    expected = Rotation.from_euler(order, angles).as_matrix()
    np.testing.assert_allclose(so3.from_euler(order, angles), expected, atol=1e-12)
    manual = (
        so3.axis_rotation(order[0], angles[:, 0])
        @ so3.axis_rotation(order[1], angles[:, 1])
        @ so3.axis_rotation(order[2], angles[:, 2])
    )
    np.testing.assert_allclose(so3.from_euler(order, angles), manual, atol=1e-12)


@pytest.mark.parametrize("order", ["".join(p) for p in permutations("XYZ")])
def test_to_euler_reproduces_rotations_and_is_continuous(order):
    """A path through gimbal lock and past +-180 degrees: angles reproduce it with no jumps."""
    t = np.linspace(0, 1, 400)
    truth = np.stack([2.5 * np.sin(3 * t) + 4 * t, np.pi / 2 * np.sin(5 * t) * 1.1, 6 * t], axis=1)
    matrices = so3.from_euler(order, truth)
    angles = so3.to_euler(order, matrices, reference=truth[0])
    np.testing.assert_allclose(so3.from_euler(order, angles), matrices, atol=1e-9)
    assert np.max(np.abs(np.diff(angles, axis=0))) < 0.3
    np.testing.assert_allclose(angles[0], truth[0], atol=1e-9)


def test_to_euler_without_reference_picks_middle_angle_within_half_pi_at_start():
    matrices = so3.from_euler("ZXY", np.array([[0.3, 2.0, -0.4]]))
    angles = so3.to_euler("ZXY", matrices)
    assert abs(angles[0, 1]) <= np.pi / 2
    np.testing.assert_allclose(so3.from_euler("ZXY", angles), matrices, atol=1e-12)


@settings(max_examples=50)
@given(rotvecs, rotvecs, st.floats(0, 1))
def test_geodesic_endpoints_and_constant_speed(a, b, s):
    start, end = so3.exp(a), so3.exp(b)
    np.testing.assert_allclose(so3.geodesic(start, end, 0.0), start, atol=1e-12)
    step = so3.log(end @ start.T)
    if np.linalg.norm(step) < np.pi - 1e-3:
        np.testing.assert_allclose(so3.geodesic(start, end, 1.0), end, atol=1e-9)
        middle = so3.geodesic(start, end, s)
        np.testing.assert_allclose(np.linalg.norm(so3.log(middle @ start.T)), s * np.linalg.norm(step), atol=1e-9)


@pytest.mark.parametrize("order", ["ZXY", "ZYX", "XYZ"])
def test_to_euler_has_no_spike_exactly_at_gimbal_lock(order):
    """The middle angle goes 0 -> 90 degrees exactly -> 0 while the outer angles move smoothly."""
    middle = np.concatenate([np.linspace(0, np.pi / 2, 21), np.linspace(np.pi / 2, 0, 21)[1:]])
    truth = np.stack([np.linspace(0.1, 0.9, 41), middle, np.linspace(0.0, 0.6, 41)], axis=1)
    matrices = so3.from_euler(order, truth)
    angles = so3.to_euler(order, matrices, reference=truth[0])
    np.testing.assert_allclose(so3.from_euler(order, angles), matrices, atol=1e-9)
    steps = np.abs(np.diff(angles, axis=0))
    assert steps.max() < 2.5 * np.abs(np.diff(truth, axis=0)).max()


def test_the_small_angle_series_are_the_taylor_series_by_hand():
    """Below |x|^2 = 1e-8 the three functions are their Taylor series: sin t / t = 1 - t^2/6 + t^4/120, (1 - cos t)
    / t^2 = 1/2 - t^2/24 + t^4/720, (t - sin t) / t^3 = 1/6 - t^2/120 + t^4/5040 (to 1e-16 there). Just above, the
    closed forms agree with them to the cancellation error of 1 - cos t."""
    for t in (1e-7, 3e-5, 9.9e-5, 1.1e-4):
        a, b, c = so3._series(np.array([0.0, t, 0.0]))
        t2 = t * t
        assert a == pytest.approx(1 - t2 / 6 + t2 * t2 / 120, rel=1e-15)
        assert b == pytest.approx(0.5 - t2 / 24 + t2 * t2 / 720, rel=1e-15 if t2 < 1e-8 else 1e-7)
        assert c == pytest.approx(1 / 6 - t2 / 120 + t2 * t2 / 5040, rel=1e-15 if t2 < 1e-8 else 1e-3)
    tiny = np.array([4e-5, -7e-5, 2e-5])  # |x|^2 = 6.9e-9: the series
    np.testing.assert_allclose(so3.exp(tiny), Rotation.from_rotvec(tiny).as_matrix(), rtol=1e-13, atol=1e-20)
    np.testing.assert_allclose(so3.exp(np.zeros(3)), np.eye(3), rtol=0, atol=0)


@pytest.mark.parametrize("angle", [1e-5, 0.3, 2.0, 3.1])
def test_rotate_and_the_left_jacobian_against_exp_and_finite_differences(angle):
    """rotate(x, v) = exp(x) v; J_l(x) u is the derivative of log(exp(x + e u) exp(x)^T) at e = 0 (central
    differences), so J_l^T v . u = v . J_l u for every u."""
    rng = np.random.default_rng(int(angle * 1000))
    axis = rng.normal(size=3)
    x = angle * axis / np.linalg.norm(axis)
    vectors = rng.normal(size=(4, 3))
    np.testing.assert_allclose(so3.rotate(x, vectors), vectors @ so3.exp(x).T, atol=1e-15)
    np.testing.assert_allclose(so3.rotate(np.array([0, 0, np.pi / 2]), np.array([1.0, 0, 0])), [0, 1, 0], atol=1e-15)
    eps = 1e-6
    jacobian = np.column_stack(
        [
            (so3.log(so3.exp(x + eps * u) @ so3.exp(x).T) - so3.log(so3.exp(x - eps * u) @ so3.exp(x).T)) / (2 * eps)
            for u in np.eye(3)
        ]
    )
    np.testing.assert_allclose(so3.left_jacobian_transpose_apply(x, vectors), vectors @ jacobian, atol=1e-8)


def test_geodesics_and_logs_of_stacks_of_matrices():
    """The group operations broadcast over leading axes: a stack of geodesics is each geodesic, and the log of an
    empty stack is an empty stack of rotation vectors."""
    rng = np.random.default_rng(8)
    start, end = so3.exp(rng.normal(size=(5, 3))), so3.exp(rng.normal(size=(5, 3)))
    stacked = so3.geodesic(start, end, np.full(5, 0.3))
    for k in range(5):
        expected = (Rotation.from_matrix(end[k] @ start[k].T) ** 0.3).as_matrix() @ start[k]  # scipy's own power
        np.testing.assert_allclose(stacked[k], expected, rtol=0, atol=1e-14)
    assert so3.log(np.zeros((0, 3, 3))).shape == (0, 3) and so3.log(np.zeros((2, 0, 3, 3))).shape == (2, 0, 3)
    assert so3.to_euler("ZXY", np.zeros((0, 3, 3))).shape == (0, 3)


@pytest.mark.parametrize("order", ["XY", "XXY", "XYZX"])
def test_to_euler_needs_three_distinct_axes(order):
    with pytest.raises(ArgumentError, match=rf"^to_euler needs three distinct axes, got '{order}'$"):
        so3.to_euler(order, np.eye(3)[None])


def test_to_euler_keeps_the_reference_branch_and_its_multiples_of_two_pi():
    """A path on the second triple (middle angle 2.0-2.3 rad, beyond pi/2) whose outer angles are far outside
    [-pi, pi]: matched to its first frame as the reference it comes back exactly; against itself as the branch
    reference it comes back on its branch, up to whole turns of each angle, and continuous."""
    t = np.linspace(0, 1, 60)
    truth = np.stack([7.0 + np.sin(3 * t), 2.0 + 0.3 * t, -8.0 + 2 * t], axis=1)
    matrices = so3.from_euler("ZXY", truth)
    np.testing.assert_allclose(so3.to_euler("ZXY", matrices, reference=truth[0]), truth, atol=1e-12)
    on_branch = so3.to_euler("ZXY", matrices, branch_reference=truth)
    turns = (on_branch - truth) / (2 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)
    assert np.abs(np.diff(on_branch, axis=0)).max() < 0.1
    plain = so3.to_euler("ZXY", matrices)  # no reference: frame 0 on the triple with |middle| <= pi/2
    assert abs(plain[0, 1]) <= np.pi / 2 and np.abs(np.diff(plain, axis=0)).max() < 0.1


@pytest.mark.parametrize("middle, sign", [(np.pi / 2, 1.0), (-np.pi / 2, -1.0)])
def test_at_gimbal_lock_the_last_angle_is_kept_and_the_first_takes_the_rest(middle, sign):
    """ZXY at middle angle +-pi/2: Rz(a) Rx(+-pi/2) Ry(c) = Rz(a +- c) Rx(+-pi/2) (Rx(pi/2) turns y into z), so only
    a +- c is determined. The locked frame keeps c from the frame before (or the reference) and a takes the rest:
    (a + c - c_prev, ...) at +pi/2, (a - c + c_prev, ...) at -pi/2. A lock at frame 0 without a reference keeps
    scipy's split, and a later lock is still re-split."""
    truth = np.array([[0.1, 1.5 * sign, 0.2], [0.3, middle, 0.5], [0.4, 1.5 * sign, 0.55], [0.7, middle, 0.9]])
    angles = so3.to_euler("ZXY", so3.from_euler("ZXY", truth), reference=truth[0])
    np.testing.assert_allclose(angles[1], [0.3 + sign * (0.5 - 0.2), middle, 0.2], atol=1e-12)
    np.testing.assert_allclose(angles[3], [0.7 + sign * (0.9 - 0.55), middle, 0.55], atol=1e-12)
    np.testing.assert_allclose(angles[[0, 2]], truth[[0, 2]], atol=1e-12)
    later = so3.to_euler("ZXY", so3.from_euler("ZXY", truth[1:]), reference=np.array([0.2, middle, 0.45]))
    np.testing.assert_allclose(later[0], [0.3 + sign * (0.5 - 0.45), middle, 0.45], atol=1e-12)
    unreferenced = so3.to_euler("ZXY", so3.from_euler("ZXY", truth[1:]))
    np.testing.assert_allclose(unreferenced[2], [0.7 + sign * (0.9 - 0.55), middle, 0.55], atol=1e-12)
    np.testing.assert_allclose(so3.from_euler("ZXY", unreferenced), so3.from_euler("ZXY", truth[1:]), atol=1e-12)
