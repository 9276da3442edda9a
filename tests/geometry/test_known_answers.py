"""Known answers for the core maths, each derived here by hand from an analytic curve, not from the code under test.

Every distance test elsewhere is relative (ratios, d_S <= d_P, invariances), which a uniform rescaling of the SRV
or a sign flip of an angle passes; these pin the values themselves.
"""

import numpy as np
import pytest

import mocapshape
from mocapshape import Metric
from mocapshape.elastic import Warp, elastic_distance, parametrized_distance, warp_cost
from mocapshape.elastic.driver import ElasticResult
from mocapshape.errors import MotionDataError
from mocapshape.geometry import heading, so3
from mocapshape.geometry.manifold import Curve, Directions, Euclidean, ProductSpace, Rotations
from mocapshape.geometry.srv import (
    srv_inverse,
    srv_inverse_on_grid,
    srv_nodes,
    srv_nodes_inverse,
    srv_on_grid,
    srv_transform,
)

from conftest import FIXTURES

AXIS = np.array([2.0, -1.0, 2.0]) / 3.0  # a unit vector


def geodesic_curve(frames: int, angle: float, axis: np.ndarray, start: np.ndarray, shift: np.ndarray) -> Curve:
    """A translation moving by ``shift`` at constant velocity and a rotation turning by ``angle`` about the world
    ``axis`` at constant speed (R(t) = exp(t angle axis) R0), both over theta in [0, 1]."""
    t = np.linspace(0.0, 1.0, frames)
    positions = (np.array([0.3, -0.2, 1.0]) + t[:, None] * shift)[:, None]
    rotations = so3.exp(t[:, None] * angle * axis) @ start
    return Curve((positions, rotations[:, None]))


ONE_OF_EACH = ProductSpace((Euclidean(1), Rotations(1)), ("root position", "joint"))


def test_srv_nodes_of_a_constant_speed_geodesic_is_the_velocity_over_the_root_of_its_weighted_speed():
    """v = (shift, angle axis) per unit parameter at every node; |v| = sqrt(w_t |shift|^2 + w_r angle^2); q = v /
    sqrt(|v|). Numbers: shift (0.6, 0, 0.8) (length 1), angle 1.5, w_t 4, w_r 9: |v| = sqrt(4 + 20.25) = 4.924...
    """
    start = so3.exp(np.array([0.2, 0.4, -0.1]))
    shift, angle = np.array([0.6, 0.0, 0.8]), 1.5
    diagonal = np.array([4.0, 4.0, 4.0, 9.0, 9.0, 9.0])
    speed = np.sqrt(4.0 * 1.0 + 9.0 * angle**2)
    expected = np.concatenate([shift, angle * AXIS]) / np.sqrt(speed)
    for frames in (2, 3, 17):
        curve = geodesic_curve(frames, angle, AXIS, start, shift)
        q = srv_nodes(curve, ONE_OF_EACH, diagonal)
        assert q.shape == (frames, 6)
        np.testing.assert_allclose(q, np.tile(expected, (frames, 1)), rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            srv_transform(curve, ONE_OF_EACH, diagonal), np.tile(expected, (frames - 1, 1)), rtol=0, atol=1e-12
        )
    # the SRV of a curve four times as fast is twice as large (q scales with the root of the speed)
    faster = srv_nodes(geodesic_curve(9, 4 * angle, AXIS, start, 4 * shift), ONE_OF_EACH, diagonal)
    np.testing.assert_allclose(faster, np.tile(2 * expected, (9, 1)), rtol=0, atol=1e-12)


def accelerating_rotation(frames: int, omega: float) -> Curve:
    """One joint turning about AXIS by the angle omega t^2 (speed 2 omega t), no translation factor."""
    t = np.linspace(0.0, 1.0, frames)
    return Curve((np.zeros((frames, 0, 3)), so3.exp((omega * t**2)[:, None] * AXIS)[:, None]))


ONE_JOINT = ProductSpace((Euclidean(0), Rotations(1)), ("joint",))


def test_srv_of_a_known_speed_profile_node_by_node_and_interval_by_interval():
    """angle(t) = omega t^2 on N intervals: interval i turns omega (2 i + 1) / N^2, so its velocity is omega (2 i
    + 1) / N. The node velocity is the mean of the two intervals next to it, 2 omega k / N = 2 omega t_k (exact: a
    central difference of a quadratic), and the one interval's at either end: omega / N and omega (2 N - 1) / N.
    With weight 1 the SRV is AXIS times the root of the speed; at the inner nodes it is the continuous SRV
    sqrt(2 omega t) AXIS."""
    omega, n = 1.3, 10
    curve = accelerating_rotation(n + 1, omega)
    speeds = np.array([omega / n] + [2 * omega * k / n for k in range(1, n)] + [omega * (2 * n - 1) / n])
    np.testing.assert_allclose(srv_nodes(curve, ONE_JOINT, np.ones(3)), np.sqrt(speeds)[:, None] * AXIS, atol=1e-12)
    t = np.linspace(0, 1, n + 1)[1:-1]
    np.testing.assert_allclose(srv_nodes(curve, ONE_JOINT, np.ones(3))[1:-1], np.sqrt(2 * omega * t)[:, None] * AXIS)
    interval_speeds = omega * (2 * np.arange(n) + 1) / n
    q = srv_transform(curve, ONE_JOINT, np.ones(3))
    np.testing.assert_allclose(q, np.sqrt(interval_speeds)[:, None] * AXIS, atol=1e-12)
    # a weight w on the joint divides q by w^(1/4); the inverse gives the curve back
    weighted = srv_nodes(curve, ONE_JOINT, np.full(3, 16.0))
    np.testing.assert_allclose(weighted, np.sqrt(speeds)[:, None] * AXIS / 2, atol=1e-12)
    rebuilt = srv_inverse(q, curve.frames(slice(0, 1)), ONE_JOINT, np.ones(3))
    np.testing.assert_allclose(rebuilt.points[1], curve.points[1], atol=1e-12)


def test_srv_nodes_equal_a_plain_loop_on_a_random_curve_of_every_family():
    """A second, plain implementation: per frame, the neighbouring steps by each family's own log, their mean, then
    v / sqrt(|v|_w)."""
    rng = np.random.default_rng(5)
    frames = 9
    space = ProductSpace((Euclidean(1), Rotations(2), Directions(1)), ("p", "r1", "r2", "u"))
    directions = rng.normal(size=(frames, 1, 3))
    curve = Curve(
        (
            rng.normal(size=(frames, 1, 3)),
            so3.exp(rng.normal(scale=0.4, size=(frames, 2, 3))),
            directions / np.linalg.norm(directions, axis=-1, keepdims=True),
        )
    )
    diagonal = np.repeat(rng.uniform(0.5, 3.0, size=4), 3)
    n = frames - 1

    def step(k):  # the right-trivialized step from frame k to k + 1, per unit parameter
        p, r, u = (points[k : k + 2] for points in curve.points)
        rotation = [so3.log(r[1, j] @ r[0, j].T) for j in range(2)]
        cross = np.cross(u[0, 0], u[1, 0])
        turn = np.arctan2(np.linalg.norm(cross), u[0, 0] @ u[1, 0]) * cross / np.linalg.norm(cross)
        return n * np.concatenate([p[1, 0] - p[0, 0], *rotation, turn])

    steps = [step(k) for k in range(n)]
    expected = []
    for k in range(frames):
        v = steps[0] if k == 0 else steps[-1] if k == n else (steps[k - 1] + steps[k]) / 2
        expected.append(v / np.sqrt(np.sqrt(np.sum(diagonal * v * v))))
    np.testing.assert_allclose(srv_nodes(curve, space, diagonal), np.array(expected), atol=1e-12)


def test_a_direction_on_a_great_circle_has_the_srv_of_its_turn():
    """u(t) = (cos 2t, sin 2t, 0) turns about z at speed 2: xi = (0, 0, 2) at every node, q = xi / sqrt(2)."""
    t = np.linspace(0, 1, 12)
    u = np.stack([np.cos(2 * t), np.sin(2 * t), 0 * t], axis=-1)[:, None]
    space = ProductSpace((Directions(1),), ("bone",))
    np.testing.assert_allclose(srv_nodes(Curve((u,)), space, np.ones(3)), np.tile([0, 0, np.sqrt(2)], (12, 1)))


def rotation_about(axis: np.ndarray, angle: float, frames: int) -> np.ndarray:
    t = np.linspace(0, 1, frames)
    curve = Curve((np.zeros((frames, 0, 3)), so3.exp((angle * t)[:, None] * axis)[:, None]))
    return srv_nodes(curve, ONE_JOINT, np.full(3, 4.0))


@pytest.mark.parametrize("cosine", [0.6, -0.6])
def test_distances_between_two_geodesics_in_closed_form(cosine):
    """Constant-speed rotations by angles a and b about axes at cosine c, weight w = 4 on the joint: q = sqrt(a)
    n w^(-1/4), so d_P^2 = w |q_a - q_b|^2 = sqrt(w) (a + b - 2 sqrt(a b) c). No warp lowers it where c > 0 (by
    Cauchy-Schwarz int sqrt(phi') <= 1); where c < 0 the best is to match nothing with nothing (a pause, then a
    jump: int sqrt(phi') = 0), d_S^2 = sqrt(w) (a + b)."""
    a, b = 1.7, 0.9
    first = np.array([1.0, 0.0, 0.0])
    second = np.array([cosine, np.sqrt(1 - cosine**2), 0.0])
    q_a, q_b = rotation_about(first, a, 31), rotation_about(second, b, 46)
    weights = np.full(3, 4.0)
    unaligned = np.sqrt(2.0 * (a + b - 2 * np.sqrt(a * b) * cosine))
    assert parametrized_distance(q_a, q_b, weights) == pytest.approx(unaligned, rel=1e-12)
    elastic = unaligned if cosine > 0 else np.sqrt(2.0 * (a + b))
    assert elastic_distance(q_a, q_b, weights).distance == pytest.approx(elastic, rel=1e-9)


FREE = Metric()


@pytest.fixture(scope="module")
def walk():
    return mocapshape.read(FIXTURES / "cmu_12_01_walk.bvh", warnings=[])[1:181]


def turned(motion, angle):
    """The whole motion turned by ``angle`` (radians, right-handed) about the world up axis, at its root."""
    turn = so3.axis_rotation("XYZ"[motion.up_axis()], np.array(angle))
    return motion.moved(turn, np.zeros(3))


@pytest.mark.parametrize("angle", [0.1, 0.7, -2.2, 3.0])
def test_the_free_heading_reports_the_turn_that_undoes_a_known_one(walk, angle):
    """b is a turned by ``angle`` about the up axis, so the rotation that turns b onto a is -angle: the reported
    angle, to 1e-9 rad; the distance and d_P (each at its own best angle) are 0, the fixed heading's are not. Read
    the other way round, a is b turned by -angle: the angle is +angle."""
    b = turned(walk, angle)
    fixed = mocapshape.distance(walk, b, Metric(heading="fixed"))
    pair = mocapshape.distance(walk, b, FREE)
    assert pair.angle == pytest.approx(-angle, abs=1e-9)
    assert pair.distance <= 1e-9 * fixed.distance and pair.unaligned <= 1e-9 * fixed.unaligned
    assert fixed.distance > 0.2
    back = mocapshape.distance(b, walk, FREE)
    assert back.angle == pytest.approx(angle, abs=1e-9) and back.unaligned <= 1e-9 * fixed.unaligned


def test_best_angle_and_anchor_angle_undo_a_known_turn():
    """On arrays: q1 is q0 with its turning factors turned by 0.8 rad, so the angle fitting q1 to q0 is -0.8, for
    the identity warp and for the anchors alike."""
    rng = np.random.default_rng(7)
    q0 = rng.normal(size=(21, 9))
    turn = heading.Heading(np.array([True, False, True]), 1)
    q1 = heading.rotate(q0, turn, 0.8)
    np.testing.assert_allclose(heading.rotate(q1, turn, -0.8), q0, atol=1e-14)
    assert heading.best_angle(q0, q1, np.ones(9), Warp.identity(), turn) == pytest.approx(-0.8, abs=1e-12)
    anchors = rng.normal(size=(5, 3))
    assert heading.anchor_angle(anchors, anchors @ so3.axis_rotation("Y", np.array(0.8)).T, 1) == pytest.approx(
        -0.8, abs=1e-12
    )


def test_srv_on_a_grid_of_unequal_intervals_by_hand():
    """Angles 0, 0.2, 0.35, 0.65, 1.25 about AXIS on intervals of lengths 0.1, 0, 0.3, 0.6 (a blend's grid): the
    velocities are 2, 0 (an empty interval has none, whatever its step), 1 and 1, so with weight 16 q = AXIS sqrt(v)
    / 2; integrated back on the same grid it takes the other steps and none over the empty interval."""
    angles = np.array([0.0, 0.2, 0.35, 0.65, 1.25])
    curve = Curve((np.zeros((5, 0, 3)), so3.exp(angles[:, None] * AXIS)[:, None]))
    lengths = np.array([0.1, 0.0, 0.3, 0.6])
    q = srv_on_grid(curve, ONE_JOINT, lengths, np.full(3, 16.0))
    np.testing.assert_allclose(q, np.sqrt([2.0, 0.0, 1.0, 1.0])[:, None] * AXIS / 2, atol=1e-12)
    back = srv_inverse_on_grid(q, curve.frames(slice(0, 1)), ONE_JOINT, np.full(3, 16.0), lengths)
    expected = so3.exp(np.array([0.0, 0.2, 0.2, 0.5, 1.1])[:, None] * AXIS)
    np.testing.assert_allclose(back.points[1][:, 0], expected, atol=1e-12)


@pytest.mark.parametrize("transform", [srv_transform, srv_nodes])
def test_a_one_frame_curve_has_no_srv(transform):
    with pytest.raises(MotionDataError, match=r"^a curve needs at least two frames for its SRV$"):
        transform(accelerating_rotation(1, 1.0), ONE_JOINT, np.ones(3))


def test_heading_planes_screen_sizes_and_wrapping_by_hand():
    """The horizontal axes follow the up axis cyclically (up Y: Z then X); the screen has a quarter of the
    geometric mean of the interval counts, rounded up, and at least 8; angles wrap into [-pi, pi)."""
    factors = np.array([True, False, True])
    assert [a.tolist() for a in heading.Heading(factors, 1).planes()] == [[2, 8], [0, 6]]
    assert [a.tolist() for a in heading.Heading(factors, 2).planes()] == [[0, 6], [1, 7]]
    assert [a.tolist() for a in heading.Heading(factors, 0).planes()] == [[1, 7], [2, 8]]
    assert [heading.screen_nodes(*n) for n in ((100, 100), (10, 10), (30, 120), (33, 34), (1, 300))] == [
        25,
        8,
        15,
        9,
        8,
    ]
    assert heading._wrapped(4.0) == pytest.approx(4.0 - 2 * np.pi) and heading._wrapped(-4.0) == pytest.approx(
        2.2832, abs=1e-4
    )
    assert heading._wrapped(np.pi) == pytest.approx(-np.pi) and heading._wrapped(0.5) == 0.5
    q = np.linspace(0, 1, 9)[:, None] * np.array([1.0, -2.0])
    assert heading._coarse(q, 8) is q
    np.testing.assert_allclose(heading._coarse(q, 4), np.linspace(0, 1, 5)[:, None] * np.array([1.0, -2.0]))


@pytest.mark.parametrize("up", [0, 2])
def test_anchor_and_best_angles_about_every_up_axis(up):
    rng = np.random.default_rng(up)
    anchors = rng.normal(size=(6, 3))
    turn = so3.axis_rotation("XYZ"[up], np.array(-1.1))
    assert heading.anchor_angle(anchors, anchors @ turn.T, up) == pytest.approx(1.1, abs=1e-12)
    flat = np.zeros((6, 3))
    flat[:, up] = 1.0  # anchors along the up axis: no turn fits better than another
    assert heading.anchor_angle(flat, flat, up) == 0.0
    q = rng.normal(size=(12, 6))
    planes = heading.Heading(np.array([True, True]), up)
    assert heading.best_angle(q, heading.rotate(q, planes, -1.1), np.ones(6), Warp.identity(), planes) == pytest.approx(
        1.1, abs=1e-12
    )
    vertical = np.zeros((12, 6))
    vertical[:, [up, 3 + up]] = 1.0
    assert heading.best_angle(vertical, vertical, np.ones(6), Warp.identity(), planes) == 0.0


def test_the_screen_finds_a_known_turn_from_every_start():
    """q1 is a smooth q0 turned by 2.5 rad (an uneven diagonal): from each start the screen's alternation ends in the
    basin of -2.5 (its coarse DP prices slanted steps by the trapezoid rule, which can go a few % below 0, so the
    screen only picks the basin that the full-resolution search then refines), and its cost at the start itself
    is higher a whole radian off."""
    t = np.linspace(0, 1, 41)[:, None]
    q0 = np.sin(2 * np.pi * t * np.array([1.0, 1.5, 0.5, 2.0, 1.0, 0.7]) + np.arange(6))
    diagonal = np.array([1.0, 4.0, 0.5, 2.0, 3.0, 0.25])
    turn = heading.Heading(np.array([True, False]), 1)
    q1 = heading.rotate(q0, turn, 2.5)
    costs, angles, at_start = heading.screen(q0, q1, diagonal, turn, [-2.5, -2.0, -1.0])
    energy = float(np.sum(diagonal * q0 * q0)) / len(q0)
    assert np.abs(costs).max() <= 0.1 * energy and np.abs(angles + 2.5).max() <= 0.3, (costs / energy, angles)
    assert abs(at_start[0]) <= 0.1 * energy and at_start[2] > max(at_start[:2]) + 0.1 * energy, at_start / energy


def test_an_exact_quarter_turn_has_no_along_term_and_is_still_found():
    """q0 along the first horizontal axis, q1 along the second: A = 0 exactly and B = -|q|^2, so the best turn of q1
    is -pi/2 (and so for anchors), not the 0 returned when both sums vanish."""
    turn = heading.Heading(np.array([True]), 1)  # horizontal axes: z (first), then x
    q0, q1 = np.zeros((5, 3)), np.zeros((5, 3))
    q0[:, 2], q1[:, 0] = 1.0, 1.0
    assert heading.best_angle(q0, q1, np.ones(3), Warp.identity(), turn) == pytest.approx(-np.pi / 2, abs=1e-15)
    np.testing.assert_allclose(heading.rotate(q1, turn, -np.pi / 2), q0, atol=1e-15)
    assert heading.anchor_angle(q0[:2], q1[:2], 1) == pytest.approx(-np.pi / 2, abs=1e-15)


def _turned_pair(scale: float):
    """q0 (41 nodes, two factors; the first, turned about y, scaled by ``scale``) and q1: q0's first factor turned
    by 2.5 rad, its second factor replaced, so that no turn brings q1 onto q0 and the turn matters less for small
    ``scale``; with the identity warp priced exactly as the solver, counting its calls."""
    t = np.linspace(0, 1, 41)[:, None]
    q0 = np.sin(2 * np.pi * t * np.array([1.0, 1.5, 0.5, 2.0, 1.0, 0.7]) + np.arange(6))
    q0[:, [0, 2]] *= scale
    planes = heading.Heading(np.array([True, False]), 1)
    q1 = heading.rotate(q0, planes, 2.5)
    q1[:, 3:] = np.cos(2 * np.pi * t * np.array([0.5, 1.0, 2.0]))
    diagonal = np.array([2.0, 2.0, 2.0, 0.5, 0.5, 0.5])  # one weight per factor, as a joint's: a turn keeps its norm
    calls = []

    def solve(turned):
        calls.append(turned)
        cost = warp_cost(q0, turned, diagonal, Warp.identity())
        return ElasticResult(float(np.sqrt(cost.sum())), Warp.identity(), cost, 2, True)  # as a banded solve says

    return q0, q1, diagonal, planes, solve, calls


def test_the_full_resolution_alternation_prices_the_closed_form_turn_of_its_warp_exactly():
    """From a start 0.3 rad, one DP (the identity warp), then the closed-form turn for that warp: the kept result is
    the warp's exact cost at the start plus that turn (-2.5 in all: only the second factor's difference is left),
    and the reported cost at angle 0 is the warp's cost of q1 unturned, both computed here by warp_cost."""
    q0, q1, diagonal, planes, solve, calls = _turned_pair(1.0)
    found, angle, at_zero = heading._alternate(q0, q1, diagonal, planes, solve, 0.3)
    assert len(calls) == heading.FULL_ROUNDS == 1
    np.testing.assert_array_equal(calls[0], heading.rotate(q1, planes, 0.3))
    assert angle == pytest.approx(-2.5, abs=1e-12)
    best = warp_cost(q0, heading.rotate(q1, planes, -2.5), diagonal, Warp.identity())
    np.testing.assert_allclose(found.per_coordinate, best, rtol=1e-12, atol=1e-15)
    assert found.distance == pytest.approx(np.sqrt(best.sum()), rel=1e-12)
    np.testing.assert_array_equal(found.warp.phi, [0.0, 1.0])
    assert found.refinements == 2 and found.fallback is True  # the solve's own, kept with its repriced cost
    assert at_zero == pytest.approx(warp_cost(q0, q1, diagonal, Warp.identity()).sum(), rel=1e-12)
    # the horizontal factor is matched exactly: what is left is the second factor's difference alone
    assert best[:3].sum() == pytest.approx(0.0, abs=1e-12) and best[3:].sum() > 0.1


def test_the_search_runs_once_from_the_screened_angle_when_zero_is_clearly_worse():
    q0, q1, diagonal, planes, solve, calls = _turned_pair(1.0)
    candidates = [2 * np.pi * k / heading.GRID for k in range(heading.GRID)]
    costs, angles, at_start = heading.screen(q0, q1, diagonal, planes, candidates)
    best = int(np.argmin(costs))
    assert abs(angles[best]) >= heading.NEAR_ZERO and at_start[0] > (1 + 2 * heading.ZERO_MARGIN) * costs[best]
    result, angle, count = heading.search(q0, q1, diagonal, planes, solve, [])
    assert count == heading.GRID and len(calls) == 1
    np.testing.assert_array_equal(calls[0], heading.rotate(q1, planes, float(angles[best])))
    assert angle == pytest.approx(-2.5, abs=1e-12)
    exact = warp_cost(q0, heading.rotate(q1, planes, -2.5), diagonal, Warp.identity()).sum()
    assert result.distance == pytest.approx(np.sqrt(exact), rel=1e-12)
    # a flat landscape would have run 0 too: here the warp's cost at 0 is well above the best
    assert warp_cost(q0, q1, diagonal, Warp.identity()).sum() > (1 + 2 * heading.FLAT_MARGIN) * exact


def test_the_search_also_runs_from_exactly_zero_where_the_screen_prices_zero_nearly_as_low():
    q0, q1, diagonal, planes, solve, calls = _turned_pair(0.05)
    candidates = [2 * np.pi * k / heading.GRID for k in range(heading.GRID)] + [0.1]
    costs, angles, at_start = heading.screen(q0, q1, diagonal, planes, candidates)
    best = int(np.argmin(costs))
    assert abs(angles[best]) >= heading.NEAR_ZERO and at_start[0] <= (1 + heading.ZERO_MARGIN / 2) * costs[best]
    _, angle, count = heading.search(q0, q1, diagonal, planes, solve, [0.1])
    assert count == heading.GRID + 1 and len(calls) == 2
    np.testing.assert_array_equal(calls[0], heading.rotate(q1, planes, float(angles[best])))
    np.testing.assert_array_equal(calls[1], q1)  # the run from exactly 0: the fixed heading's DP
    assert angle == pytest.approx(-2.5, abs=1e-12)


def test_the_search_of_a_pair_already_aligned_is_one_dp_at_exactly_zero():
    q0, _, diagonal, planes, solve, calls = _turned_pair(1.0)
    result, angle, _ = heading.search(q0, q0.copy(), diagonal, planes, solve, [])
    assert len(calls) == 1 and np.array_equal(calls[0], q0)
    assert angle == 0.0 and result.distance == 0.0


def test_the_search_runs_zero_too_where_the_best_runs_warp_costs_nearly_as_little_at_zero():
    """The screen prices 0 over 2 % above the best, so only the best screened angle is run; but at full resolution
    that run's warp costs under 5 % more at angle 0 (a flat landscape), so 0 is run as well."""
    q0, q1, diagonal, planes, solve, calls = _turned_pair(0.1)
    candidates = [2 * np.pi * k / heading.GRID for k in range(heading.GRID)]
    costs, angles, at_start = heading.screen(q0, q1, diagonal, planes, candidates)
    best = int(np.argmin(costs))
    assert abs(angles[best]) >= heading.NEAR_ZERO and at_start[0] > (1 + heading.ZERO_MARGIN) * costs[best]
    _, angle, _ = heading.search(q0, q1, diagonal, planes, solve, [])
    exact = warp_cost(q0, heading.rotate(q1, planes, -2.5), diagonal, Warp.identity()).sum()
    assert warp_cost(q0, q1, diagonal, Warp.identity()).sum() <= (1 + heading.FLAT_MARGIN) * exact
    assert len(calls) == 2 and np.array_equal(calls[1], q1)
    assert angle == pytest.approx(-2.5, abs=1e-12)


def test_the_screen_of_an_exact_turn_ends_on_it_at_zero_cost():
    """q1 is q0 turned by 2.5 rad (one weight per factor): the resampled curves are turned alike, so from the exact
    inverse turn, and from a start in its basin, the screen ends at -2.5 with cost 0; the cost at a start 0.5 rad
    off is that of the turned pair, not 0."""
    t = np.linspace(0, 1, 41)[:, None]
    q0 = np.sin(2 * np.pi * t * np.array([1.0, 1.5, 0.5, 2.0, 1.0, 0.7]) + np.arange(6))
    diagonal = np.array([2.0, 2.0, 2.0, 0.5, 0.5, 0.5])
    planes = heading.Heading(np.array([True, False]), 1)
    q1 = heading.rotate(q0, planes, 2.5)
    costs, angles, at_start = heading.screen(q0, q1, diagonal, planes, [-2.5, -2.0])
    np.testing.assert_allclose(costs, 0.0, atol=1e-12)
    np.testing.assert_allclose(angles, -2.5, atol=1e-12)
    assert abs(at_start[0]) <= 1e-12 and at_start[1] > 0.1


def test_an_exact_half_turn_has_no_across_term_and_is_still_found():
    """q1 is q0 with its horizontal coordinates negated: B = 0 exactly and A = -|q|^2, so the best turn is pi (the
    guard for A = B = 0 must not take B = 0 alone for no turn), in the closed form and in the alternation."""
    t = np.linspace(0, 1, 21)[:, None]
    q0 = np.hstack([np.sin(2 * np.pi * t + 0.3), np.cos(3 * t), np.cos(2 * np.pi * t)])
    q1 = q0 * np.array([-1.0, 1.0, -1.0])
    planes = heading.Heading(np.array([True]), 1)
    assert abs(heading.best_angle(q0, q1, np.ones(3), Warp.identity(), planes)) == pytest.approx(np.pi, abs=1e-15)

    def solve(turned):
        cost = warp_cost(q0, turned, np.ones(3), Warp.identity())
        return ElasticResult(float(np.sqrt(cost.sum())), Warp.identity(), cost, 0, False)

    found, angle, _ = heading._alternate(q0, q1, np.ones(3), planes, solve, 0.0)
    assert abs(angle) == pytest.approx(np.pi, abs=1e-12) and found.distance == pytest.approx(0.0, abs=1e-7)


ONE_POINT = ProductSpace((Euclidean(1), Rotations(0)), ("root position",))


def test_srv_nodes_inverse_of_a_constant_node_srv_walks_at_constant_speed():
    """q = c at every node: the velocity is c |c| = (3, 0, 4) * 5 everywhere, so each of the N = 4 steps is a
    quarter of it, from the start (1, 2, 3)."""
    q = np.tile([3.0, 0.0, 4.0], (5, 1))
    start = Curve((np.array([[[1.0, 2.0, 3.0]]]), np.zeros((1, 0, 3, 3))))
    curve = srv_nodes_inverse(q, start, ONE_POINT, np.ones(3))
    expected = np.array([1.0, 2.0, 3.0]) + np.arange(5)[:, None] * np.array([15.0, 0.0, 20.0]) / 4
    np.testing.assert_allclose(curve.points[0][:, 0], expected, rtol=0, atol=1e-12)


def test_srv_nodes_inverse_integrates_a_linear_node_srv_exactly():
    """q(t) = (a + b t) e_x, linear between the nodes t_k = k / N and positive: the velocity q |q| = 2 q^2 e_x under
    the weight 4 (|q| = 2 q) is quadratic in t, which Simpson's rule integrates exactly, so the step over
    [t_k, t_k+1] is 2 (q_k^2 + q_k q_k+1 + q_k+1^2) / (3 N)."""
    nodes = 0.5 + 1.5 * np.linspace(0.0, 1.0, 7)  # N = 6 intervals
    q = np.zeros((7, 3))
    q[:, 0] = nodes
    start = Curve((np.zeros((1, 1, 3)), np.zeros((1, 0, 3, 3))))
    curve = srv_nodes_inverse(q, start, ONE_POINT, np.full(3, 4.0))
    steps = 2 * (nodes[:-1] ** 2 + nodes[:-1] * nodes[1:] + nodes[1:] ** 2) / (3 * 6)
    np.testing.assert_allclose(curve.points[0][:, 0, 0], np.concatenate([[0.0], np.cumsum(steps)]), atol=1e-14)
    assert np.array_equal(curve.points[0][:, 0, 1:], np.zeros((7, 2)))


def test_srv_nodes_inverse_of_a_constant_rotation_srv_is_the_geodesic_about_its_axis():
    """One joint, q = sqrt(w) e_z at 9 nodes (N = 8): the velocity is w e_z (rad per unit parameter), so the joint
    turns w / 8 about z per step, from the identity."""
    w = 1.2
    q = np.tile([0.0, 0.0, np.sqrt(w)], (9, 1))
    start = Curve((np.zeros((1, 0, 3)), np.eye(3)[None, None]))
    curve = srv_nodes_inverse(q, start, ONE_JOINT, np.ones(3))
    angles = w * np.arange(9) / 8
    expected = so3.exp(angles[:, None] * np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(curve.points[1][:, 0], expected, atol=1e-14)


def test_srv_nodes_inverse_needs_two_nodes():
    with pytest.raises(MotionDataError, match=r"^a node SRV needs at least two nodes$"):
        srv_nodes_inverse(np.zeros((1, 3)), Curve((np.zeros((1, 1, 3)), np.zeros((1, 0, 3, 3)))), ONE_POINT, np.ones(3))
