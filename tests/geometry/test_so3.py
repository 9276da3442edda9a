"""SO(3) maths: group laws, exp/log round trips, Euler conventions against scipy, continuity of Euler choice."""

from itertools import permutations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from mocapshape.geometry import so3

rotvecs = arrays(np.float64, 3, elements=st.floats(-1.8, 1.8, allow_nan=False))


@given(rotvecs)
def test_log_after_exp_is_identity(rotvec):
    if np.linalg.norm(rotvec) < np.pi - 1e-6:
        np.testing.assert_allclose(so3.log(so3.exp(rotvec)), rotvec, atol=1e-9)


@given(rotvecs)
def test_exp_is_a_rotation_and_matches_scipy(rotvec):
    matrix = so3.exp(rotvec)
    np.testing.assert_allclose(matrix @ matrix.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(matrix, Rotation.from_rotvec(rotvec).as_matrix(), atol=1e-12)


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
