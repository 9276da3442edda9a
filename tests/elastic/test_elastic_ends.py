"""Boundary conditions of the DP (elastic.Ends): free starts and ends on either axis, window matching.

A free start on an axis lets a path begin anywhere on it at cost 0, a free end lets it stop anywhere on it; freeing
both ends of the longer curve's axis finds its best window [a, b] for the shorter one (METHOD.md section 13).
"""

import numpy as np
import pytest

from mocapshape import Metric, elastic
from mocapshape.elastic import Ends, Warp, elastic_distance, warp_cost
from mocapshape.elastic.warp import interpolate
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.prepared import configuration_for, prepare

from conftest import shared

SECOND_WINDOW = Ends.window(1)
FIRST_WINDOW = Ends.window(0)
ALL_KINDS = [
    SECOND_WINDOW,
    FIRST_WINDOW,
    Ends((False, True), (False, False)),
    Ends((False, False), (False, True)),
    Ends((True, True), (False, False)),
    Ends((True, False), (False, True)),
    Ends((True, True), (True, True)),
]


def smooth(rng, nodes, dimension, waves=4):
    """Node values of a smooth random function: a few sines of random frequency, phase and amplitude."""
    t = np.linspace(0, 1, nodes)[:, None]
    return sum(
        rng.normal(size=dimension) * np.sin(2 * np.pi * rng.uniform(0.5, 3) * t + rng.uniform(0, 2 * np.pi))
        for _ in range(waves)
    )


def embedded(rng, prefix, middle, suffix, dimension=6):
    """A take of prefix + middle + suffix intervals of smooth stuff, and the node range of its middle."""
    parts = [smooth(rng, prefix, dimension), smooth(rng, middle + 1, dimension), smooth(rng, suffix, dimension)]
    return np.concatenate(parts), (prefix, prefix + middle)


def window_query(take, window, nodes):
    """The SRV of the take's curve over the node range ``window``, reparametrized onto [0, 1] with ``nodes`` + 1
    nodes: ``q(s) = q_take(a + s (b - a)) sqrt(b - a)`` (exact at the take's nodes when nodes = b - a)."""
    n1 = len(take) - 1
    first, last = window
    positions = first + np.linspace(0, 1, nodes + 1) * (last - first)
    return interpolate(take, positions) * np.sqrt((last - first) / n1)


def test_a_curve_embedded_in_a_longer_one_is_found_to_within_a_node_at_distance_zero():
    rng = np.random.default_rng(11)
    take, window = embedded(rng, 47, 60, 53)
    n1 = len(take) - 1
    diagonal = rng.uniform(0.5, 2, take.shape[1])
    query = window_query(take, window, 60)  # the same nodes: the window's warp is exact
    result = elastic_distance(query, take, diagonal, ends=SECOND_WINDOW)
    assert result.distance < 1e-6
    assert np.allclose(np.array(result.warp.window()) * n1, window, atol=1.0)
    assert result.warp.window(0) == (0.0, 1.0)  # the query's ends stay fixed
    fixed = elastic_distance(query, take, diagonal)
    assert fixed.distance > 100 * max(result.distance, 1e-9)


@pytest.mark.parametrize("nodes", [42, 90])
def test_a_resampled_curve_in_a_longer_one_is_found_to_within_a_node(nodes):
    """The query at other node counts (a steeper or flatter warp); its distance is small against the fixed ends'."""
    rng = np.random.default_rng(nodes)
    take, window = embedded(rng, 80, 60, 100)
    n1 = len(take) - 1
    diagonal = np.ones(take.shape[1])
    query = window_query(take, window, nodes)
    for coarse_to_fine in (True, False):
        result = elastic_distance(query, take, diagonal, ends=SECOND_WINDOW, coarse_to_fine=coarse_to_fine)
        assert np.allclose(np.array(result.warp.window()) * n1, window, atol=1.0)
        assert result.distance < 0.05 * elastic_distance(query, take, diagonal).distance
        # the window on the first axis: the same problem with the curves swapped
        swapped = elastic_distance(take, query, diagonal, ends=FIRST_WINDOW, coarse_to_fine=coarse_to_fine)
        assert np.allclose(np.array(swapped.warp.window(0)) * n1, window, atol=1.0)
        assert swapped.warp.window(1) == (0.0, 1.0)


def test_free_ends_are_never_more_than_fixed_ends():
    rng = np.random.default_rng(5)
    for n0, n1 in ((30, 45), (52, 23), (40, 40)):
        q0, q1, diagonal = smooth(rng, n0 + 1, 5), smooth(rng, n1 + 1, 5), rng.uniform(0.5, 2, 5)
        fixed = elastic_distance(q0, q1, diagonal).distance
        for ends in ALL_KINDS:
            assert elastic_distance(q0, q1, diagonal, ends=ends).distance <= fixed + 1e-12


def test_a_full_dp_with_free_ends_equals_the_best_fixed_ends_dp_over_all_windows():
    """Brute force: the free-ends table's optimum against the fixed-ends tables of every window q1[j0 : j1 + 1]
    (reparametrized onto [0, 1]), and the empty window (a point of q1: all of q0 on flat steps)."""
    rng = np.random.default_rng(8)
    n0, n1, max_step = 7, 13, 4
    q0, q1, diagonal = rng.normal(size=(n0 + 1, 3)), rng.normal(size=(n1 + 1, 3)), rng.uniform(0.5, 2, 3)
    whole = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, n1, np.int64)
    curves = elastic.table._Curves.of(q0, q1, diagonal)
    cost, _, _ = elastic.table._dp_table(curves, max_step, *whole, SECOND_WINDOW)
    assert np.all(cost[0] == 0.0)  # every cell of row 0 starts a path
    free = cost[n0].min()
    windows = [curves.energy0[-1]]
    for j0 in range(n1):
        for j1 in range(j0 + 1, n1 + 1):
            piece = q1[j0 : j1 + 1] * np.sqrt((j1 - j0) / n1)
            bounds = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, j1 - j0, np.int64)
            table = elastic.table._dp_cost_table(q0, piece, diagonal, max_step, *bounds)[0]
            windows.append(table[n0, j1 - j0])
    assert free == pytest.approx(min(windows), rel=1e-10)


@pytest.mark.parametrize("ends", ALL_KINDS, ids=str)
def test_the_dp_value_at_a_free_end_is_the_exact_cost_of_its_warp(ends):
    rng = np.random.default_rng(6)
    n0, n1 = 33, 47
    q0, q1, diagonal = smooth(rng, n0 + 1, 4), smooth(rng, n1 + 1, 4), rng.uniform(0.5, 2, 4)
    q0[10:14] *= 0.01  # a near-hold: flat steps and free ends both pay there
    whole = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, n1, np.int64)
    curves = elastic.table._Curves.of(q0, q1, diagonal)
    cost, choice, steps = elastic.table._dp_table(curves, 7, *whole, ends)
    i, j = elastic.table._end_cell(cost, *whole, n1, ends)
    path_i, path_j = elastic._kernel._trace(choice, whole[0], steps, i, j)
    assert warp_cost(q0, q1, diagonal, Warp(path_i / n0, path_j / n1)).sum() == pytest.approx(cost[i, j], rel=1e-11)


def real_pair(query_frames, take_frames, take_file="neutral_01_000"):
    """SRVs of frames of a walk (327 frames) and of a take from it or another walk of the same skeleton."""
    motion = read_bvh(shared("xia_dme/neutral_01_000.bvh"))
    configuration = configuration_for(motion, Metric(analysis_rate=0, cutoff=6))
    query = prepare(motion.frames(*query_frames), configuration=configuration)
    other = motion if take_file == "neutral_01_000" else read_bvh(shared(f"xia_dme/{take_file}.bvh"))
    take = prepare(other.frames(*take_frames), configuration=configuration)
    return query.q, take.q, query.diagonal


def test_a_real_clip_is_found_in_its_take():
    """Frames 150..250 of a walk inside all its 327 frames (the same configuration): the window is where it was cut
    from, and its distance is small next to the fixed ends' (the clip's own ends are filtered differently)."""
    query, take, diagonal = real_pair((150, 251), (0, None))
    n1 = len(take) - 1
    result = elastic_distance(query, take, diagonal, ends=SECOND_WINDOW)
    assert np.allclose(np.array(result.warp.window()) * n1, (150, 250), atol=1.5)
    assert result.distance < 0.1 * elastic_distance(query, take, diagonal).distance


@pytest.mark.parametrize(
    "frames",
    [
        ((150, 251), (0, None), "neutral_01_000"),
        ((30, 141), (0, None), "strutting_01_000"),
        ((0, 181), (60, 327), "neutral_01_000"),
    ],
    ids=["inside", "another-walk", "overlapping"],
)
def test_coarse_to_fine_with_free_ends_is_within_one_percent_of_the_full_table(frames):
    query, take, diagonal = real_pair(*frames)
    assert len(query) * len(take) > elastic.FULL_TABLE_CELLS  # banded by default
    for q0, q1, ends in ((query, take, SECOND_WINDOW), (take, query, FIRST_WINDOW)):
        full = elastic_distance(q0, q1, diagonal, ends=ends, coarse_to_fine=False).distance
        banded = elastic_distance(q0, q1, diagonal, ends=ends).distance
        assert full - 1e-9 <= banded <= 1.01 * full


def test_coarse_to_fine_with_free_ends_on_smooth_pairs_is_within_one_percent_of_the_full_table():
    """Also with narrow first bands, which the optimum's free end touches: the band widens around it."""
    rng = np.random.default_rng(9)
    refinements = 0
    for n0, n1 in ((90, 380), (120, 260)):
        q0, q1, diagonal = smooth(rng, n0 + 1, 6, 6), smooth(rng, n1 + 1, 6, 9), np.ones(6)
        for ends in (SECOND_WINDOW, Ends((False, True), (False, False)), Ends((False, False), (False, True))):
            full = elastic_distance(q0, q1, diagonal, ends=ends, coarse_to_fine=False).distance
            for band in (1, elastic.BAND):
                banded = elastic_distance(q0, q1, diagonal, ends=ends, band=band)
                assert full - 1e-9 <= banded.distance <= 1.01 * full
                refinements += banded.refinements
    assert refinements > 0


def test_a_free_start_on_one_axis_and_a_free_end_on_the_other_allow_the_empty_match():
    """The corner cell (0, N1) (or (N0, 0)) is then both a start and an end: a path of no steps, at cost 0. Such
    overlaps need a bound on the matched part, which the DP does not impose (see Ends)."""
    rng = np.random.default_rng(14)
    q0, q1, diagonal = smooth(rng, 31, 3), smooth(rng, 41, 3), np.ones(3)
    for ends, corner in (
        (Ends((False, True), (True, False)), (0.0, 1.0)),
        (Ends((True, False), (False, True)), (1.0, 0.0)),
    ):
        result = elastic_distance(q0, q1, diagonal, ends=ends)
        assert result.distance == 0.0
        assert (result.warp.t[0], result.warp.phi[0]) == corner


def test_fixed_ends_through_the_parameter_are_the_default_bit_for_bit():
    """Ends() passed explicitly against the default call: full tables, bands (with widening) and landmarks."""
    rng = np.random.default_rng(12)
    query, take, diagonal = real_pair((150, 251), (0, None))
    cases = [
        (smooth(rng, 41, 5), smooth(rng, 57, 5), rng.uniform(0.5, 2, 5), {}),
        (query, take, diagonal, {}),
        (query, take, diagonal, {"band": 2}),
        (query, take, diagonal, {"landmarks": [(30, 150), (80, 300)]}),
    ]
    for q0, q1, weights, options in cases:
        default = elastic_distance(q0, q1, weights, **options)
        explicit = elastic_distance(q0, q1, weights, ends=Ends((False, False), (False, False)), **options)
        assert explicit.distance == default.distance
        np.testing.assert_array_equal(explicit.warp.t, default.warp.t)
        np.testing.assert_array_equal(explicit.warp.phi, default.warp.phi)
        np.testing.assert_array_equal(explicit.per_coordinate, default.per_coordinate)
        assert (explicit.refinements, explicit.fallback) == (default.refinements, default.fallback)
        assert default.warp.window() == (0.0, 1.0) == default.warp.window(0)


def test_landmarks_with_free_ends_pin_the_inside_and_leave_the_outer_pieces_open():
    rng = np.random.default_rng(13)
    take, window = embedded(rng, 30, 50, 40)
    n1 = len(take) - 1
    query = window_query(take, window, 50)
    diagonal = np.ones(take.shape[1])
    landmark = (25, window[0] + 25)  # where the query's middle is
    result = elastic_distance(query, take, diagonal, ends=SECOND_WINDOW, landmarks=[landmark])
    assert result.distance < 1e-6
    assert np.allclose(np.array(result.warp.window()) * n1, window, atol=1.0)
    pinned = elastic_distance(query, take, diagonal, ends=SECOND_WINDOW, landmarks=[(0, 10)])  # fixes the start
    assert pinned.warp.window()[0] == pytest.approx(10 / n1)


def test_ends_describe_themselves():
    assert Ends().fixed and Ends() == elastic.FIXED
    assert not SECOND_WINDOW.fixed
    assert Ends((False, True), (False, True)) == SECOND_WINDOW
    assert Ends((True, False), (True, False)) == FIRST_WINDOW
