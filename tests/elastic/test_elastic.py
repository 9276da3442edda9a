"""Elastic distance by dynamic programming: exactness, optimality, invariance, coarse-to-fine, real motions."""

import functools

import numpy as np
import pytest

from mocapshape import Metric, align, distance, elastic
from mocapshape.elastic import Warp, elastic_distance, parametrized_distance, warp_cost, warp_distance
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.prepared import prepare

from conftest import FIXTURES, shared


def full_table(q0, q1, weights, max_step):
    """The DP's cost table over the whole grid of node SRVs q0 (N0 + 1, d), q1 (N1 + 1, d)."""
    n0, n1 = len(q0) - 1, len(q1) - 1
    lower, upper = np.zeros(n0 + 1, int), np.full(n0 + 1, n1)
    cost, choice, steps = elastic.table._dp_cost_table(q0, q1, weights, max_step, lower, upper)
    return cost, choice, lower, steps


def linear(q, x):
    """The piecewise-linear node function q (N + 1, d) at parameters x in [0, 1], by numpy's own interp."""
    grid = np.linspace(0, 1, len(q))
    return np.stack([np.interp(x, grid, q[:, k]) for k in range(q.shape[1])], axis=1)


def test_slope_set_is_the_coprime_steps():
    assert len(elastic.slopes(7)) == 35 and len(elastic.slopes(10)) == 63
    assert (2, 4) not in elastic.slopes(7) and (3, 7) in elastic.slopes(7)


def test_stencil_weights_integrate_products_of_hat_functions():
    """sum of a stencil's weights is int_0^1 1 d tau = 1, and it reproduces a product of two linear functions."""
    for a, b in elastic.slopes(5):
        dk, dl, weight = elastic.table._stencil(a, b)
        assert weight.sum() == pytest.approx(1.0, abs=1e-12)
        f, g = np.arange(a + 1) * 0.3 + 1, np.arange(b + 1) * -0.2 + 2  # node values of two linear functions
        alpha, beta = 0.3 * a, -0.2 * b  # f = 1 + alpha tau, g = 2 + beta tau on [0, 1]
        exact = 2 + (beta + 2 * alpha) / 2 + alpha * beta / 3
        assert np.sum(weight * f[dk] * g[dl]) == pytest.approx(exact, rel=1e-12)


def test_dp_table_value_equals_exact_cost_of_its_warp():
    rng = np.random.default_rng(1)
    q0, q1, weights = rng.normal(size=(41, 6)), rng.normal(size=(56, 6)), rng.uniform(0.5, 2, 6)
    cost, choice, lower, steps = full_table(q0, q1, weights, 7)
    path_i, path_j = elastic._kernel._backtrack(choice, lower, steps)
    exact = warp_cost(q0, q1, weights, Warp(path_i / 40, path_j / 55)).sum()
    assert cost[40, 55] == pytest.approx(exact, rel=1e-12)


def test_warp_cost_matches_a_fine_independent_quadrature():
    """The exact warp cost against a midpoint rule with numpy interpolation, for a warp with a pause and a jump."""
    rng = np.random.default_rng(11)
    q0, q1, weights = rng.normal(size=(14, 3)), rng.normal(size=(20, 3)), rng.uniform(0.5, 2, 3)
    warp = Warp(np.array([0, 0.3, 0.3, 0.55, 0.8, 1.0]), np.array([0, 0.2, 0.45, 0.45, 0.7, 1.0]))
    t = np.linspace(0, 1, 400001)
    middles = (t[1:] + t[:-1]) / 2
    slope = np.interp(middles, t, np.gradient(np.interp(t, warp.t, warp.phi), t))
    segment = np.clip(np.searchsorted(warp.t, middles) - 1, 0, len(warp.t) - 2)
    slope = np.diff(warp.phi)[segment] / np.maximum(np.diff(warp.t)[segment], 1e-300)
    difference = linear(q0, middles) - np.sqrt(slope)[:, None] * linear(q1, warp(middles))
    proper = np.sum(difference**2 * weights, axis=0) / len(middles)
    jump = np.linspace(0.2, 0.45, 200001)
    passed = np.sum(linear(q1, (jump[1:] + jump[:-1]) / 2) ** 2 * weights, axis=0) * 0.25 / (len(jump) - 1)
    np.testing.assert_allclose(warp_cost(q0, q1, weights, warp), proper + passed, rtol=1e-6)


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_dp_is_optimal_against_brute_force_on_a_tiny_grid(seed):
    """Every monotone path of slope steps and flat steps, by memoized recursion on independently computed edge
    costs (fine midpoint rules on numpy-interpolated node SRVs): a slope edge int |q0 - sqrt(m) q1 o phi|^2, a flat
    edge (1, 0) int |q0|^2, a step (0, 1) int |q1|^2."""
    rng = np.random.default_rng(seed)
    n0, n1, max_step = 6, 5, 3
    q0, q1, weights = rng.normal(size=(n0 + 1, 2)), rng.normal(size=(n1 + 1, 2)), np.ones(2)
    q0[2:5] *= 0.05  # a near-hold, where flat steps pay

    def energy(q, start, stop, samples=20000):
        x = np.linspace(start, stop, samples + 1)
        return float(np.sum(linear(q, (x[1:] + x[:-1]) / 2) ** 2) * (stop - start) / samples)

    @functools.cache
    def best(i, j):
        if i == 0 and j == 0:
            return 0.0
        options = [np.inf]
        if i >= 1:
            options.append(best(i - 1, j) + energy(q0, (i - 1) / n0, i / n0))
        if j >= 1:
            options.append(best(i, j - 1) + energy(q1, (j - 1) / n1, j / n1))
        for a, b in elastic.slopes(max_step):
            if i >= a and j >= b:
                x = np.linspace((i - a) / n0, i / n0, 20001)
                middles = (x[1:] + x[:-1]) / 2
                m = (b / n1) / (a / n0)
                mapped = (j - b) / n1 + m * (middles - (i - a) / n0)
                d = linear(q0, middles) - np.sqrt(m) * linear(q1, mapped)
                options.append(best(i - a, j - b) + float(np.sum(d**2)) * (a / n0) / len(middles))
        return min(options)

    cost = full_table(q0, q1, weights, max_step)[0]
    assert cost[n0, n1] == pytest.approx(best(n0, n1), rel=1e-6)


def test_elastic_distance_is_never_more_than_unaligned_and_zero_to_itself():
    rng = np.random.default_rng(4)
    q0, q1, weights = rng.normal(size=(80, 9)), rng.normal(size=(64, 9)), np.ones(9)
    assert elastic_distance(q0, q1, weights).distance <= parametrized_distance(q0, q1, weights)
    assert elastic_distance(q0, q0, weights).distance == 0.0


def warped_copy(motion, amplitude=0.05):
    """``motion o phi`` with the smooth warp phi(t) = t + amplitude sin(2 pi t), sampled on the same frames."""
    n = motion.frame_count
    theta = np.arange(n) / (n - 1)
    phi = theta + amplitude * np.sin(2 * np.pi * theta)
    return motion.sample(phi * (n - 1)), phi


def test_distance_to_reparametrized_self_is_small_for_a_real_31_joint_motion():
    """d_S(c, c o phi) against d_P(c, c o phi): measured 3.9 % on this walk with the default metric (6.2 % with
    the first release's piecewise-constant SRVs at the file's rate; the first wave's 2 % target, see next test)."""
    motion = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    warped, _ = warped_copy(motion)
    pair = distance(motion, warped)
    assert pair.forward < 0.045 * pair.unaligned


@pytest.mark.xfail(
    strict=True,
    reason="the warp found on the 35-slope grid of 60 Hz nodes leaves about 4 % of d_P on this walk "
    "(the real-capture target is 5 %, met; the first wave's 2 % is not)",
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
    from mocapshape.geometry import so3

    turn = so3.exp(np.array([0.3, -1.1, 0.4]))

    def turned(motion):
        rotations = motion.rotations()
        rotations[:, 5] = turn @ rotations[:, 5]
        return motion.with_pose(motion.positions(), rotations)

    rotations = Metric(geometry="rotations")
    first = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, 200)
    second = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(200, 420)
    plain = distance(first, second, rotations)
    moved = distance(turned(first), turned(second), rotations)
    assert not np.allclose(prepare(turned(first), rotations).q, prepare(first, rotations).q)
    assert moved.distance == pytest.approx(plain.distance, rel=1e-9)
    assert moved.unaligned == pytest.approx(plain.unaligned, rel=1e-9)


def test_different_frame_rates_and_counts_work():
    """The same motion at half the frame rate is elastically almost the same motion."""
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, None)
    half = type(motion)(motion.skeleton, motion.channel_values[::2], motion.frame_time * 2, "half.bvh")
    other = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    near = distance(motion, half).distance
    assert prepare(motion).q.shape[0] == prepare(half).q.shape[0]  # both on the 30 Hz analysis grid
    own = Metric(analysis_rate=0)
    assert prepare(motion, own).q.shape[0] != prepare(half, own).q.shape[0]
    assert near < 0.5 * distance(motion, other).distance


def test_frame_counts_further_apart_than_the_slopes_still_align():
    """A 9:1 ratio with slopes up to 3: flat steps make up the rest; the warp is a real one, not the identity."""
    rng = np.random.default_rng(7)
    q0, q1, weights = rng.normal(size=(11, 3)), rng.normal(size=(91, 3)), np.ones(3)
    result = elastic_distance(q0, q1, weights, max_step=3)
    assert result.distance < 0.9 * parametrized_distance(q0, q1, weights)
    assert len(result.warp.t) > 2 and result.warp.t[-1] == result.warp.phi[-1] == 1.0
    assert result.distance == pytest.approx(warp_distance(q0, q1, weights, result.warp), rel=1e-12)


def test_a_hold_inserted_in_a_curve_costs_only_its_boundary_nodes():
    """A curve against itself holding still for 40 frames in the middle: flat steps pass over the hold; what is left
    is the two nodes where the hold begins and ends (their velocity is the mean of a moving and a still interval),
    a few percent of the unaligned distance."""
    from mocapshape.operations.prepared import configuration_for

    raw = Metric(analysis_rate=0, cutoff=0)  # on the file's own frames
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh").frames(1, 200)
    held = type(motion)(
        motion.skeleton,
        np.insert(motion.channel_values, 100, [motion.channel_values[100]] * 40, axis=0),
        motion.frame_time,
    )
    configuration = configuration_for(motion, raw)
    a, b = prepare(motion, configuration=configuration), prepare(held, configuration=configuration)
    unaligned = parametrized_distance(a.q, b.q, a.diagonal)
    for q0, q1 in ((a.q, b.q), (b.q, a.q)):
        result = elastic_distance(q0, q1, a.diagonal, coarse_to_fine=False)
        assert result.distance < 0.04 * unaligned
        assert np.any(np.diff(result.warp.t) == 0) or np.any(np.diff(result.warp.phi) == 0)  # it paused


def test_warp_cost_is_symmetric_for_warps_with_pauses_and_jumps():
    rng = np.random.default_rng(9)
    q0, q1, weights = rng.normal(size=(14, 4)), rng.normal(size=(22, 4)), rng.uniform(0.5, 2, 4)
    warp = Warp(np.array([0, 0.2, 0.2, 0.5, 0.7, 1.0]), np.array([0, 0.1, 0.4, 0.4, 0.8, 1.0]))
    forward = warp_cost(q0, q1, weights, warp)
    np.testing.assert_allclose(warp_cost(q1, q0, weights, warp.inverse()), forward, rtol=1e-12)
    # the vertical piece passes over q1 on [0.1, 0.4] and the flat one pauses it over t in [0.5, 0.7]
    assert forward.sum() > 0


def test_long_motions_of_very_different_lengths_refine_to_the_full_table_optimum():
    """Long curves five times apart in length: the refined band ends at the full table's optimum."""
    rng = np.random.default_rng(8)
    q0 = np.cumsum(rng.normal(size=(200, 3)), axis=0) * 0.1
    q1 = np.cumsum(rng.normal(size=(1100, 3)), axis=0) * 0.1
    banded = elastic_distance(q0, q1, np.ones(3)).distance
    full = elastic_distance(q0, q1, np.ones(3), coarse_to_fine=False).distance
    assert full - 1e-12 <= banded <= 1.001 * full and full < parametrized_distance(q0, q1, np.ones(3))
