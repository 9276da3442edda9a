"""The product-manifold layer: each factor family's exp/log, integration and exact closure gradient."""

import numpy as np
import pytest

from mocapshape.geometry import so3
from mocapshape.geometry.manifold import Curve, Directions, Euclidean, ProductSpace, Rotations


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
