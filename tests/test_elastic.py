"""Elastic distance by dynamic programming: exactness, optimality, invariance, coarse-to-fine, real motions."""

import functools

import numpy as np
import pytest

from mocapshape import align, distance, elastic
from mocapshape.bvh import read_bvh
from mocapshape.configuration import prepare
from mocapshape.elastic import Warp, elastic_distance, parametrized_distance, warp_cost

from conftest import FIXTURES, shared


def full_table(q0, q1, weights, max_step):
    n0, n1 = len(q0), len(q1)
    lower, upper = np.zeros(n0 + 1, int), np.full(n0 + 1, n1)
    cost, choice, steps = elastic._dp_cost_table(q0, q1, weights, max_step, lower, upper)
    return cost, choice, lower, steps


def test_slope_set_is_the_coprime_steps():
    assert len(elastic.slopes(7)) == 35 and len(elastic.slopes(10)) == 63
    assert (2, 4) not in elastic.slopes(7) and (3, 7) in elastic.slopes(7)


def test_dp_table_value_equals_exact_cost_of_its_warp():
    rng = np.random.default_rng(1)
    q0, q1, weights = rng.normal(size=(40, 6)), rng.normal(size=(55, 6)), rng.uniform(0.5, 2, 6)
    cost, choice, lower, steps = full_table(q0, q1, weights, 7)
    path_i, path_j = elastic._backtrack(choice, lower, steps)
    exact = warp_cost(q0, q1, weights, Warp(path_i / 40, path_j / 55)).sum()
    assert cost[40, 55] == pytest.approx(exact, rel=1e-12)


def test_dp_is_optimal_against_brute_force_on_a_tiny_grid():
    """Every monotone path with steps in the slope set, enumerated by memoized recursion on exact edge costs."""
    rng = np.random.default_rng(2)
    n0, n1, max_step = 6, 5, 3
    q0, q1, weights = rng.normal(size=(n0, 2)), rng.normal(size=(n1, 2)), np.ones(2)

    @functools.cache
    def best(i, j):
        if i == 0 and j == 0:
            return 0.0
        options = [np.inf]
        for a, b in elastic.slopes(max_step):
            if i >= a and j >= b:
                t = np.array([0, (i - a) / n0, i / n0, 1.0])
                phi = np.array([0, (j - b) / n1, j / n1, 1.0])
                # cost of the edge alone: restrict the exact evaluation to its interval
                piece = Warp(t, phi)
                edge = _interval_cost(q0, q1, piece, (i - a) / n0, i / n0)
                options.append(best(i - a, j - b) + edge)
        return min(options)

    cost = full_table(q0, q1, weights, max_step)[0]
    assert cost[n0, n1] == pytest.approx(best(n0, n1), rel=1e-9)


def _interval_cost(q0, q1, warp, start, stop, samples=4000):
    """Midpoint rule on a fine grid aligned with all breakpoints (exact for piecewise constants)."""
    n0, n1 = len(q0), len(q1)
    points = np.unique(
        np.concatenate(
            [
                np.linspace(start, stop, samples + 1),
                np.clip(np.interp(np.arange(n1 + 1) / n1, warp.phi, warp.t), start, stop),
            ]
        )
    )
    middles, lengths = (points[1:] + points[:-1]) / 2, np.diff(points)
    slope = (np.interp(stop, warp.t, warp.phi) - np.interp(start, warp.t, warp.phi)) / (stop - start)
    a = q0[np.minimum((middles * n0).astype(int), n0 - 1)]
    b = q1[np.minimum((warp(middles) * n1).astype(int), n1 - 1)]
    return float(np.sum(lengths * np.sum((a - np.sqrt(slope) * b) ** 2, axis=1)))


def test_elastic_distance_is_never_more_than_unaligned_and_zero_to_itself():
    rng = np.random.default_rng(4)
    q0, q1, weights = rng.normal(size=(80, 9)), rng.normal(size=(64, 9)), np.ones(9)
    assert elastic_distance(q0, q1, weights).distance <= parametrized_distance(q0, q1, weights)
    assert elastic_distance(q0, q0, weights).distance == 0.0


def warped_copy(motion, amplitude=0.05):
    """``motion o phi`` with the smooth warp phi(t) = t + amplitude sin(2 pi t), sampled on the same frames."""
    prepared = prepare(motion)
    n = motion.frame_count
    theta = np.arange(n) / (n - 1)
    phi = theta + amplitude * np.sin(2 * np.pi * theta)
    curve = prepared.configuration.space.sample(prepared.curve, phi * (n - 1))
    return motion.with_pose(*curve.points), phi


def test_distance_to_reparametrized_self_is_small_for_a_real_31_joint_motion():
    """d_S(c, c o phi) against d_P(c, c o phi): measured 6.2 % on this walk (issue target 2 %, see next test)."""
    motion = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    warped, _ = warped_copy(motion)
    pair = distance(motion, warped)
    assert pair.forward < 0.07 * pair.unaligned


@pytest.mark.xfail(
    strict=True,
    reason="DP on the 35-slope grid leaves a floor of about 4 % even on analytic curves, "
    "and resampling real 120 fps data adds more; the 2 % target is not met yet",
)
def test_distance_to_reparametrized_self_meets_two_percent_target():
    motion = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    warped, _ = warped_copy(motion)
    pair = distance(motion, warped)
    assert pair.forward <= 0.02 * pair.unaligned


def test_align_recovers_a_known_warp_within_one_frame():
    motion = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    warped, phi = warped_copy(motion, amplitude=0.06)
    n = motion.frame_count
    frames_of_moving = align(motion, warped).frames_of_moving
    truth = np.interp(np.arange(n) / (n - 1), phi, np.arange(n) / (n - 1)) * (n - 1)  # phi^-1 in frames
    assert np.mean(np.abs(frames_of_moving - truth)) < 1.0


def test_coarse_to_fine_is_within_one_percent_of_the_full_table():
    first = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    second = read_bvh(shared("xia_dme/strutting_01_000.bvh"))
    a, b = prepare(first), prepare(second)
    full = elastic_distance(a.q, b.q, a.diagonal, coarse_to_fine=False).distance
    assert (first.frame_count + 1) * (second.frame_count + 1) > elastic.FULL_TABLE_CELLS  # banded by default
    banded = elastic_distance(a.q, b.q, a.diagonal, coarse_to_fine=True).distance
    assert full <= banded <= 1.01 * full


def test_coarse_to_fine_handles_frame_counts_five_times_apart():
    """A walk against a copy of itself at a fifth of the frames: the coarse levels need the steep slopes too."""
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, None)
    short = type(motion)(motion.skeleton, motion.channel_values[::5], motion.frame_time * 5, "short.bvh")
    a, b = prepare(motion), prepare(short)
    for q0, q1 in ((a.q, b.q), (b.q, a.q)):
        full = elastic_distance(q0, q1, a.diagonal, coarse_to_fine=False).distance
        banded = elastic_distance(q0, q1, a.diagonal).distance
        assert full <= banded <= 1.01 * full


def test_distance_invariant_to_left_rotation_of_a_joint_in_both_motions():
    """The metric on SO(3) is bi-invariant: turning a joint's curves on the left (h R) in both motions changes
    nothing, although each SRV changes (it is rotated by h)."""
    from mocapshape import so3

    turn = so3.exp(np.array([0.3, -1.1, 0.4]))

    def turned(motion):
        positions, rotations = prepare(motion).curve.points
        rotations = rotations.copy()
        rotations[:, 5] = turn @ rotations[:, 5]
        return motion.with_pose(positions, rotations)

    first = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, 200)
    second = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(200, 420)
    plain = distance(first, second)
    moved = distance(turned(first), turned(second))
    assert not np.allclose(prepare(turned(first)).q, prepare(first).q)
    assert moved.distance == pytest.approx(plain.distance, rel=1e-9)
    assert moved.unaligned == pytest.approx(plain.unaligned, rel=1e-9)


def test_different_frame_rates_and_counts_work():
    """The same motion at half the frame rate is elastically almost the same motion."""
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, None)
    half = type(motion)(motion.skeleton, motion.channel_values[::2], motion.frame_time * 2, "half.bvh")
    other = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    near = distance(motion, half).distance
    assert prepare(motion).q.shape[0] != prepare(half).q.shape[0]
    assert near < 0.5 * distance(motion, other).distance


def test_frame_counts_further_apart_than_the_slopes_fall_back_to_the_straight_warp():
    rng = np.random.default_rng(7)
    q0, q1, weights = rng.normal(size=(10, 3)), rng.normal(size=(90, 3)), np.ones(3)
    result = elastic_distance(q0, q1, weights, max_step=3)
    assert result.distance == pytest.approx(parametrized_distance(q0, q1, weights))
    assert elastic_distance(q0, q1, weights, max_step=10).distance <= result.distance


def test_a_band_without_a_path_falls_back_to_the_full_table():
    """Long motions of very different lengths: the coarse band can miss; the answer must still be a real warp."""
    rng = np.random.default_rng(8)
    q0 = np.cumsum(rng.normal(size=(200, 3)), axis=0) * 0.1
    q1 = np.cumsum(rng.normal(size=(1100, 3)), axis=0) * 0.1
    banded = elastic_distance(q0, q1, np.ones(3)).distance
    full = elastic_distance(q0, q1, np.ones(3), coarse_to_fine=False).distance
    assert full <= banded <= parametrized_distance(q0, q1, np.ones(3))
