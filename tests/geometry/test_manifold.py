"""The product-manifold layer: each factor family's exp/log, integration and exact closure gradient."""

import numpy as np
import pytest
from hypothesis import given

from mocapshape.errors import ArgumentError
from mocapshape.geometry import so3
from mocapshape.geometry.manifold import Curve, Directions, Euclidean, ProductSpace, Rotations

from strategies import direction_pairs


def random_directions(rng, frames, count):
    """A smooth-ish random curve of unit vectors (frames, count, 3)."""
    steps = rng.normal(scale=0.1, size=(frames - 1, count, 3))
    start = rng.normal(size=(count, 3))
    start /= np.linalg.norm(start, axis=-1, keepdims=True)
    return Directions(count).integrate(start, steps)


def test_directions_log_is_the_minimal_rotation_and_exp_inverts_it():
    rng = np.random.default_rng(0)
    a, b = random_directions(rng, 2, 50)
    family = Directions(50)
    rotvec = family.log(a, b)
    np.testing.assert_allclose(np.einsum("ci,ci->c", rotvec, a), 0, atol=1e-12)  # perpendicular to the start
    angles = np.arccos(np.clip(np.einsum("ci,ci->c", a, b), -1, 1))
    np.testing.assert_allclose(np.linalg.norm(rotvec, axis=-1), angles, atol=1e-12)
    np.testing.assert_allclose(family.exp(rotvec, a), b, atol=1e-12)


def test_directions_log_of_antipodal_points_is_a_half_turn():
    family = Directions(1)
    start, end = np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, -1.0]])
    rotvec = family.log(start, end)
    assert np.linalg.norm(rotvec) == pytest.approx(np.pi)
    np.testing.assert_allclose(family.exp(rotvec, start), end, atol=1e-12)


def test_increments_then_integrate_recover_a_curve_on_every_family():
    rng = np.random.default_rng(1)
    frames = 40
    space = ProductSpace((Euclidean(2), Rotations(3), Directions(4)), tuple(f"f{k}" for k in range(9)))
    curve = Curve(
        (
            np.cumsum(rng.normal(size=(frames, 2, 3)), axis=0),
            Rotations(3).integrate(so3.exp(rng.normal(size=(3, 3))), rng.normal(scale=0.2, size=(frames - 1, 3, 3))),
            random_directions(rng, frames, 4),
        )
    )
    rebuilt = space.integrate(space.increments(curve), curve.frames(slice(0, 1)))
    for original, again in zip(curve.points, rebuilt.points):
        np.testing.assert_allclose(again, original, atol=1e-10)
    assert space.dimension == 27 and [s.stop - s.start for s in space.slices] == [6, 9, 12]


@pytest.mark.parametrize("family", [Euclidean(3), Rotations(3), Directions(3)], ids=lambda f: f.kind)
def test_closure_gradient_matches_finite_differences(family):
    rng = np.random.default_rng(2)
    steps = rng.normal(scale=0.3, size=(25, 3, 3))
    start = np.linalg.qr(rng.normal(size=(3, 3)))[0] if family.kind == "SO3" else rng.normal(size=(3, 3))
    if family.kind == "SO3":
        start = np.broadcast_to(start, (3, 3, 3))
    if family.kind == "S2":
        start = start / np.linalg.norm(start, axis=-1, keepdims=True)
    weights = np.repeat(rng.uniform(0.5, 2.0, size=(3, 1)), 3, axis=1)
    closed = np.ones((3, 3), bool)
    _, twice_phi, gradient = family.closure(steps, start, weights, closed)
    direction = rng.normal(size=steps.shape)
    eps = 1e-6
    plus = family.closure(steps + eps * direction, start, weights, closed)[1]
    minus = family.closure(steps - eps * direction, start, weights, closed)[1]
    numeric = (plus - minus) / 2 / (2 * eps)  # closure returns 2 phi
    assert np.sum(gradient * direction) == pytest.approx(numeric, rel=1e-6)
    assert twice_phi > 0


@pytest.mark.parametrize("family", [Euclidean(4), Rotations(4), Directions(4)], ids=lambda f: f.kind)
def test_a_full_share_of_the_correction_takes_a_point_onto_its_target_and_none_leaves_it(family):
    """What a transition's end spreads: share 1 of the gap from the target lands on the target, share 0 is the point,
    share 1/2 is halfway along the family's own geodesic (equal angles or lengths on both sides)."""
    rng = np.random.default_rng(4)
    if family.kind == "SO3":
        points = so3.exp(rng.normal(scale=0.8, size=(3, 4, 3)))
        distance = lambda p, q: np.linalg.norm(so3.log(np.swapaxes(q, -1, -2) @ p), axis=-1)
    elif family.kind == "S2":
        points = rng.normal(size=(3, 4, 3))
        points /= np.linalg.norm(points, axis=-1, keepdims=True)
        distance = lambda p, q: np.arccos(np.clip(np.sum(p * q, axis=-1), -1, 1))
    else:
        points = rng.normal(size=(3, 4, 3))
        distance = lambda p, q: np.linalg.norm(p - q, axis=-1)
    target = points[0]
    gap = family.correction(points[1], target)
    moved = family.corrected(np.stack([points[1]] * 3), gap, np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(moved[0], points[1], atol=1e-12)
    np.testing.assert_allclose(moved[2], target, atol=1e-12)
    np.testing.assert_allclose(distance(moved[1], target), distance(moved[1], points[1]), atol=1e-12)
    assert np.all(distance(points[1], target) > 0.1)
    if family.translational:
        np.testing.assert_allclose(family.moved(points, np.ones((4, 3))), points + 1.0)
    else:
        assert family.moved(points, np.zeros((4, 3))) is points


def test_curves_and_spaces_check_their_shapes_with_one_clear_message():
    with pytest.raises(ArgumentError, match=r"^every family needs the same number of frames, got \[4, 5\]$"):
        Curve((np.zeros((5, 1, 3)), np.zeros((5, 1, 3)), np.zeros((4, 1, 3))))
    with pytest.raises(ArgumentError, match=r"^1 names for 3 factors$"):
        ProductSpace((Euclidean(1), Rotations(2)), ("a",))
    assert repr(Rotations(3)) == "Rotations(3)" and repr(Directions(1)) == "Directions(1)"


def test_rotation_logs_of_one_frame_and_of_many():
    """log(R_z(0.3) R_x(0.2) (R_x(0.2))^T) = 0.3 z, for arrays (count, 3, 3) and (frames, count, 3, 3) alike."""
    start = so3.axis_rotation("X", np.array([0.2, -0.4]))
    end = so3.axis_rotation("Z", np.array([0.3, 0.1])) @ start
    expected = np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 0.1]])
    np.testing.assert_allclose(Rotations(2).log(start, end), expected, atol=1e-15)
    np.testing.assert_allclose(Rotations(2).log(start[None], end[None])[0], expected, atol=1e-15)


def test_direction_logs_at_zero_and_antipodal_for_every_start():
    """The same direction: rotation vector 0. Antipodal directions: a half turn about an axis perpendicular to the
    start, whichever axis the start lies along (the helper axis changes near x)."""
    family = Directions(4)
    start = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_array_equal(family.log(start, start), np.zeros((4, 3)))
    half = family.log(start, -start)
    np.testing.assert_allclose(np.linalg.norm(half, axis=-1), np.pi, rtol=1e-15)
    np.testing.assert_allclose(np.einsum("ci,ci->c", half, start), 0.0, atol=1e-15)
    np.testing.assert_allclose(family.exp(half, start), -start, atol=1e-15)
    mixed = family.log(start, np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.6, 0.8, 0.0], [0.0, -1.0, 0.0]]))
    np.testing.assert_allclose(mixed[1], [-np.pi / 2, 0.0, 0.0], atol=1e-15)  # z to y: a quarter turn about -x
    np.testing.assert_allclose(mixed[2], 0.0, atol=0)
    np.testing.assert_allclose(np.linalg.norm(mixed[[0, 3]], axis=-1), np.pi, rtol=1e-15)


def test_end_gaps_geodesics_and_samples_by_hand():
    """A direction turned about z by 0.1 rad ten times ends 1 rad about z from its start; the midpoint of two
    curves is the midpoint on each factor; sampling clips to the curve and interpolates on it."""
    steps = np.tile([[0.0, 0.0, 0.1]], (10, 1, 1))
    np.testing.assert_allclose(Directions(1).end_gap(steps, np.array([[1.0, 0.0, 0.0]])), [[0, 0, 1.0]], atol=1e-14)
    space = ProductSpace((Euclidean(1), Rotations(1), Directions(1)), ("p", "r", "u"))
    a = Curve((np.zeros((1, 1, 3)), np.eye(3)[None, None], np.array([[[1.0, 0.0, 0.0]]])))
    b = Curve(
        (np.full((1, 1, 3), 2.0), so3.axis_rotation("Y", np.array(0.8))[None, None], np.array([[[0.0, 1.0, 0.0]]]))
    )
    middle = space.geodesic(a, b, 0.5)
    np.testing.assert_allclose(middle.points[0], np.ones((1, 1, 3)))
    np.testing.assert_allclose(middle.points[1][0, 0], so3.axis_rotation("Y", np.array(0.4)), atol=1e-15)
    np.testing.assert_allclose(middle.points[2][0, 0], [np.sqrt(0.5), np.sqrt(0.5), 0.0], atol=1e-15)
    line = Curve(
        (np.arange(4.0)[:, None, None] * np.ones(3), so3.exp(np.zeros((4, 1, 3))), np.tile(a.points[2], (4, 1, 1)))
    )
    sampled = space.sample(line, [-1, 0, 1.25, 3, 7])
    np.testing.assert_allclose(sampled.points[0][:, 0, 0], [0.0, 0.0, 1.25, 3.0, 3.0])
    single = space.sample(line.frames(slice(0, 1)), np.array([0.0, 0.5]))
    np.testing.assert_allclose(single.points[0][:, 0, 0], [0.0, 0.0])


@given(direction_pairs)
def test_direction_log_and_exp_are_inverse_on_equal_antipodal_and_any_pairs(pair):
    """The minimal rotation from u to v takes u to v, is perpendicular to u, and turns by the angle between them
    (pi for antipodal directions, 0 for equal ones). Near a half turn its axis comes from the small sine |u x v|, so
    it is good to rounding over that sine."""
    u, v = (np.asarray(x)[None] for x in pair)
    v = v / np.linalg.norm(v)
    rotvec = Directions(1).log(u, v)
    sine = np.linalg.norm(np.cross(u[0], v[0]))
    conditioned = 1e-12 + 1e-15 / max(sine, 1e-12) if sine > 1e-12 else 1e-12
    np.testing.assert_allclose(Directions(1).exp(rotvec, u), v, atol=10 * conditioned)
    assert abs(float(rotvec[0] @ u[0])) <= 10 * conditioned
    angle = np.arctan2(np.linalg.norm(np.cross(u[0], v[0])), u[0] @ v[0])
    assert np.linalg.norm(rotvec) == pytest.approx(angle, abs=1e-8)
