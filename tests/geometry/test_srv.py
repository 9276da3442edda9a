"""SRV transform on (R^3)^P x SO(3)^J: round trips, invariances and known answers."""

import numpy as np
import pytest

from mocapshape import Metric, Motion, distance
from mocapshape.elastic import elastic_distance, parametrized_distance
from mocapshape.errors import MotionDataError
from mocapshape.geometry import so3
from mocapshape.geometry.manifold import Curve, Euclidean, ProductSpace, Rotations, cumulative_product
from mocapshape.geometry.srv import srv_inverse, srv_of_velocity, srv_transform
from mocapshape.io.bvh import read_bvh
from mocapshape.io.bvh_parse import parse_bvh
from mocapshape.operations.prepared import configuration_for

from conftest import FIXTURES, TINY_BVH, shared

ROTATIONS = Metric(geometry="rotations")


def real_curve(path=FIXTURES / "cmu_12_01_walk.bvh"):
    """The rotations geometry's raw curve of a real walk: (space, curve, diagonal)."""
    motion = read_bvh(path).frames(1, None)
    configuration = configuration_for(motion, ROTATIONS)
    return configuration.space, configuration.curve(motion), configuration.diagonal


def rotations_space(joints: int) -> ProductSpace:
    return ProductSpace((Euclidean(0), Rotations(joints)), tuple(f"joint {k}" for k in range(joints)))


ONE_JOINT = rotations_space(1)


def rotation_curve(angles_about_z: np.ndarray) -> Curve:
    """One joint rotating about z through the given angles; no translation factor."""
    return Curve((np.zeros((len(angles_about_z), 0, 3)), so3.axis_rotation("Z", angles_about_z)[:, None]))


def test_srv_inverse_recovers_real_motion_to_1e_10():
    space, curve, weights = real_curve()
    q = srv_transform(curve, space, weights)
    rebuilt = srv_inverse(q, curve.frames(slice(0, 1)), space, weights)
    positions, rotations = curve.points
    np.testing.assert_allclose(rebuilt.points[1], rotations, atol=1e-10)
    np.testing.assert_allclose(rebuilt.points[0], positions, atol=1e-10 * np.abs(positions).max())


def test_srv_is_unchanged_by_constant_right_translation():
    space, curve, weights = real_curve()
    positions, rotations = curve.points
    rng = np.random.default_rng(3)
    g_rotation = so3.exp(rng.normal(size=(rotations.shape[1], 3)))
    moved = Curve((positions + rng.normal(size=positions.shape[1:]) * 10, rotations @ g_rotation))
    np.testing.assert_allclose(srv_transform(moved, space, weights), srv_transform(curve, space, weights), atol=1e-9)


def test_uniform_rotation_has_constant_srv_sqrt_omega():
    """A rotation about z by a total angle Omega over theta in [0, 1]: q = (0, 0, sqrt(Omega))."""
    omega = 2.5
    q = srv_transform(rotation_curve(np.linspace(0, omega, 101)), ONE_JOINT, np.ones(3))
    np.testing.assert_allclose(q, np.tile([0, 0, np.sqrt(omega)], (100, 1)), atol=1e-12)


def test_two_uniform_rotations_are_sqrt_omega_apart_with_or_without_warping():
    weights = np.ones(3)
    q1 = srv_transform(rotation_curve(np.linspace(0, 1.0, 61)), ONE_JOINT, weights)
    q2 = srv_transform(rotation_curve(np.linspace(0, 2.0, 97)), ONE_JOINT, weights)
    expected = abs(1.0 - np.sqrt(2.0))
    assert parametrized_distance(q1, q2, weights) == pytest.approx(expected, abs=1e-12)
    assert elastic_distance(q1, q2, weights).distance == pytest.approx(expected, abs=1e-9)


def test_still_poses_have_zero_srv_and_invert():
    angles = np.concatenate([np.zeros(5), np.linspace(0, 1, 10), np.ones(5)])
    curve = rotation_curve(angles)
    q = srv_transform(curve, ONE_JOINT, np.ones(3))
    assert np.all(q[:4] == 0) and np.all(q[-4:] == 0)
    np.testing.assert_allclose(
        srv_inverse(q, curve.frames(slice(0, 1)), ONE_JOINT, np.ones(3)).points[1], curve.points[1], atol=1e-12
    )


def test_increments_through_angle_pi_are_the_small_steps():
    """A joint spinning through pi: per-frame steps are read as the small rotations they are."""
    curve = rotation_curve(np.linspace(np.pi - 0.3, np.pi + 0.3, 31))
    np.testing.assert_allclose(ONE_JOINT.increments(curve), np.tile([0, 0, 0.02], (30, 1)), atol=1e-12)


def test_cumulative_product_matches_sequential_product():
    matrices = so3.exp(np.random.default_rng(0).normal(size=(37, 2, 3)))
    expected = [matrices[0]]
    for m in matrices[1:]:
        expected.append(m @ expected[-1])
    np.testing.assert_allclose(cumulative_product(matrices), np.array(expected), atol=1e-12)


def test_sampling_at_whole_frames_returns_the_frames_and_between_them_the_geodesic():
    space, curve, _ = real_curve()
    positions, rotations = curve.points
    whole = space.sample(curve, np.arange(curve.frame_count, dtype=float))
    np.testing.assert_allclose(whole.points[1], rotations, atol=1e-12)
    middle = space.sample(curve, np.array([10.5]))
    np.testing.assert_allclose(middle.points[1][0], so3.geodesic(rotations[10], rotations[11], 0.5), atol=1e-12)
    np.testing.assert_allclose(middle.points[0][0], 0.5 * (positions[10] + positions[11]))


def smooth_pair(frames: int, warp=lambda t: t):
    """Two smooth analytic curves on SO(3)^2 sampled at ``frames`` frames of warp(theta)."""
    t = warp(np.linspace(0, 1, frames))
    first = np.stack([np.sin(3 * t), t**2, np.cos(2 * t)], -1), np.stack([t, np.sin(5 * t), 0 * t], -1)
    second = np.stack([np.cos(3 * t), t, np.sin(2 * t) * t], -1), np.stack([t**3, np.cos(4 * t), t], -1)

    def make(vectors):
        return Curve((np.zeros((frames, 0, 3)), so3.exp(np.stack(vectors, axis=1))))

    return make(first), make(second)


def test_parametrized_distance_is_invariant_to_a_common_warp_with_shrinking_error():
    phi = lambda t: t + 0.1 * np.sin(np.pi * t) ** 2 * (1 - t)
    weights = np.ones(6)
    errors = []
    for frames in (101, 201, 401, 801):
        a, b = smooth_pair(frames)
        aw, bw = smooth_pair(frames, phi)
        space = rotations_space(2)
        plain = parametrized_distance(srv_transform(a, space, weights), srv_transform(b, space, weights), weights)
        warped = parametrized_distance(srv_transform(aw, space, weights), srv_transform(bw, space, weights), weights)
        errors.append(abs(plain - warped) / plain)
    assert errors[-1] < 1e-3
    assert all(later < earlier for earlier, later in zip(errors, errors[1:])), errors


def test_srv_of_real_file_with_position_channels_on_every_joint_round_trips():
    motion = read_bvh(shared("bandai1/dataset-1_walk_normal_001.bvh"))
    configuration = configuration_for(motion, ROTATIONS)
    curve, space, weights = configuration.curve(motion), configuration.space, configuration.diagonal
    rebuilt = srv_inverse(srv_transform(curve, space, weights), curve.frames(slice(0, 1)), space, weights)
    np.testing.assert_allclose(rebuilt.points[1], curve.points[1], atol=1e-10)
    np.testing.assert_allclose(rebuilt.points[0], curve.points[0], atol=1e-9)


def test_a_speed_that_overflows_gives_nan_not_a_still_pose():
    """|v|^2 = 2e600 overflows: without the NaN, v / sqrt(inf) = 0 would read as a pose standing still."""
    velocity = np.array([[1e300, 1e300, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
    q = srv_of_velocity(velocity, np.ones(3))
    assert np.isnan(q[0]).all() and np.allclose(q[1], [3 / 5**0.5, 4 / 5**0.5, 0.0]) and (q[2] == 0).all()


def test_positions_too_large_to_compute_with_are_refused_not_compared_as_still():
    """A root 1e300 units away moving at 1e300 units per frame: the distance refuses it with one line."""
    values = np.zeros((10, 9))
    values[:, 0] = np.arange(10) * 1e300
    huge = Motion(parse_bvh(TINY_BVH).skeleton, values, 1 / 30, "huge.bvh")
    with pytest.raises(MotionDataError, match=r"^huge\.bvh: position values too large to compute with"):
        distance(huge, huge)
