"""SRV transform on (R^3)^P x SO(3)^J: round trips, invariances and known answers."""

import numpy as np
import pytest

from mocapshape import so3
from mocapshape.analysis import Settings, motion_curve
from mocapshape.bvh import read_bvh
from mocapshape.elastic import elastic_distance, parametrized_distance
from mocapshape.groupcurve import GroupCurve, cumulative_product, increments, sample
from mocapshape.srv import srv_inverse, srv_transform

from conftest import FIXTURES, shared


def real_curve(path=FIXTURES / "cmu_12_01_walk.bvh"):
    motion = read_bvh(path).frames(1, None)
    prepared = motion_curve(motion, Settings())
    return motion, prepared.curve, prepared.coordinate_weights


def rotation_curve(angles_about_z: np.ndarray) -> GroupCurve:
    """One joint rotating about z through the given angles; no translation factor."""
    return GroupCurve(np.zeros((len(angles_about_z), 0, 3)), so3.axis_rotation("Z", angles_about_z)[:, None])


def test_srv_inverse_recovers_real_motion_to_1e_10():
    _, curve, weights = real_curve()
    q = srv_transform(curve, weights)
    rebuilt = srv_inverse(q, curve.frames(slice(0, 1)), weights)
    np.testing.assert_allclose(rebuilt.rotations, curve.rotations, atol=1e-10)
    np.testing.assert_allclose(rebuilt.positions, curve.positions, atol=1e-10 * np.abs(curve.positions).max())


def test_srv_is_unchanged_by_constant_right_translation():
    _, curve, weights = real_curve()
    rng = np.random.default_rng(3)
    g_rotation = so3.exp(rng.normal(size=(curve.rotations.shape[1], 3)))
    moved = GroupCurve(curve.positions + rng.normal(size=curve.positions.shape[1:]) * 10, curve.rotations @ g_rotation)
    np.testing.assert_allclose(srv_transform(moved, weights), srv_transform(curve, weights), atol=1e-9)


def test_uniform_rotation_has_constant_srv_sqrt_omega():
    """A rotation about z by a total angle Omega over theta in [0, 1]: q = (0, 0, sqrt(Omega))."""
    omega = 2.5
    q = srv_transform(rotation_curve(np.linspace(0, omega, 101)), np.ones(3))
    np.testing.assert_allclose(q, np.tile([0, 0, np.sqrt(omega)], (100, 1)), atol=1e-12)


def test_two_uniform_rotations_are_sqrt_omega_apart_with_or_without_warping():
    weights = np.ones(3)
    q1 = srv_transform(rotation_curve(np.linspace(0, 1.0, 61)), weights)
    q2 = srv_transform(rotation_curve(np.linspace(0, 2.0, 97)), weights)
    expected = abs(1.0 - np.sqrt(2.0))
    assert parametrized_distance(q1, q2, weights) == pytest.approx(expected, abs=1e-12)
    assert elastic_distance(q1, q2, weights).distance == pytest.approx(expected, abs=1e-9)


def test_still_poses_have_zero_srv_and_invert():
    angles = np.concatenate([np.zeros(5), np.linspace(0, 1, 10), np.ones(5)])
    curve = rotation_curve(angles)
    q = srv_transform(curve, np.ones(3))
    assert np.all(q[:4] == 0) and np.all(q[-4:] == 0)
    np.testing.assert_allclose(srv_inverse(q, curve.frames(slice(0, 1)), np.ones(3)).rotations, curve.rotations,
                               atol=1e-12)


def test_increments_through_angle_pi_are_the_small_steps():
    """A joint spinning through pi: per-frame steps are read as the small rotations they are."""
    curve = rotation_curve(np.linspace(np.pi - 0.3, np.pi + 0.3, 31))
    np.testing.assert_allclose(increments(curve), np.tile([0, 0, 0.02], (30, 1)), atol=1e-12)


def test_cumulative_product_matches_sequential_product():
    matrices = so3.exp(np.random.default_rng(0).normal(size=(37, 2, 3)))
    expected = [matrices[0]]
    for m in matrices[1:]:
        expected.append(m @ expected[-1])
    np.testing.assert_allclose(cumulative_product(matrices), np.array(expected), atol=1e-12)


def test_sampling_at_whole_frames_returns_the_frames_and_between_them_the_geodesic():
    _, curve, _ = real_curve()
    whole = sample(curve, np.arange(curve.frame_count, dtype=float))
    np.testing.assert_allclose(whole.rotations, curve.rotations, atol=1e-12)
    middle = sample(curve, np.array([10.5]))
    np.testing.assert_allclose(middle.rotations[0], so3.geodesic(curve.rotations[10], curve.rotations[11], 0.5),
                               atol=1e-12)
    np.testing.assert_allclose(middle.positions[0], 0.5 * (curve.positions[10] + curve.positions[11]))


def smooth_pair(frames: int, warp=lambda t: t):
    """Two smooth analytic curves on SO(3)^2 sampled at ``frames`` frames of warp(theta)."""
    t = warp(np.linspace(0, 1, frames))
    first = np.stack([np.sin(3 * t), t ** 2, np.cos(2 * t)], -1), np.stack([t, np.sin(5 * t), 0 * t], -1)
    second = np.stack([np.cos(3 * t), t, np.sin(2 * t) * t], -1), np.stack([t ** 3, np.cos(4 * t), t], -1)
    make = lambda vectors: GroupCurve(np.zeros((frames, 0, 3)), so3.exp(np.stack(vectors, axis=1)))
    return make(first), make(second)


def test_parametrized_distance_is_invariant_to_a_common_warp_with_shrinking_error():
    phi = lambda t: t + 0.1 * np.sin(np.pi * t) ** 2 * (1 - t)
    weights = np.ones(6)
    errors = []
    for frames in (101, 201, 401, 801):
        a, b = smooth_pair(frames)
        aw, bw = smooth_pair(frames, phi)
        plain = parametrized_distance(srv_transform(a, weights), srv_transform(b, weights), weights)
        warped = parametrized_distance(srv_transform(aw, weights), srv_transform(bw, weights), weights)
        errors.append(abs(plain - warped) / plain)
    assert errors[-1] < 1e-3
    assert all(later < earlier for earlier, later in zip(errors, errors[1:])), errors


def test_srv_of_real_file_with_position_channels_on_every_joint_round_trips():
    motion = read_bvh(shared("bandai1/dataset-1_walk_normal_001.bvh"))
    prepared = motion_curve(motion, Settings())
    rebuilt = srv_inverse(prepared.q, prepared.curve.frames(slice(0, 1)), prepared.coordinate_weights)
    np.testing.assert_allclose(rebuilt.rotations, prepared.curve.rotations, atol=1e-10)
    np.testing.assert_allclose(rebuilt.positions, prepared.curve.positions, atol=1e-9)
