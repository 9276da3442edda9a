"""The compiled DP kernel and Gram band against plain reference loops: the same tables, bit for bit.

The kernel computes the cross terms of chunks of rows ahead, in windows along the band rows, several stencil terms
per pass; the Gram band takes four coordinates per pass. Both keep each sum's order, so they must equal the plain
loops below exactly (and the optimum they lead to is the same), on random curves and on real SRVs, full and banded.
"""

import numpy as np
import pytest

from mocapshape import Metric, elastic
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.prepared import configuration_for, prepare

from conftest import FIXTURES


def plain_gram(q0w, q1, first, last):
    """<Q0_r, Q1_c> by a plain loop over the coordinates from 0.0, for columns first[r]..last[r] of each row r."""
    gram = np.zeros((len(q0w), max(1, int(np.max(last - first)) + 1)))
    for r in range(len(q0w)):
        for c in range(first[r], last[r] + 1):
            total = 0.0
            for k in range(q0w.shape[1]):
                total += float(q0w[r, k]) * float(q1[c, k])
            gram[r, c - first[r]] = total
    return gram


def plain_tables(gram, first, energy0, energy1, max_step, lower, upper):
    """The DP's cost and choice tables by plain loops: each cell, each slope in order, its stencil summed in order."""
    steps, start, rows, columns, weights = elastic.table._stencil_terms(max_step)
    n0, n1 = len(energy0) - 1, len(energy1) - 1
    slope_count = len(steps)
    width = int(np.max(upper - lower)) + 1
    cost, choice = np.full((n0 + 1, width), np.inf), np.full((n0 + 1, width), -1, np.int16)
    cost[0, 0] = 0.0
    for k in range(1, upper[0] + 1):
        cost[0, k] = cost[0, k - 1] + energy1[k] - energy1[k - 1]
        choice[0, k] = slope_count + 1
    for i in range(1, n0 + 1):
        for j in range(lower[i], upper[i] + 1):
            best, pick = np.inf, -1
            for s, (a, b) in enumerate(steps):
                pi, pj = i - a, j - b
                if pi < 0 or not lower[pi] <= pj <= upper[pi]:
                    continue
                cross = 0.0
                for t in range(start[s], start[s + 1]):
                    r = pi + rows[t]
                    cross += weights[t] * gram[r, pj + columns[t] - first[r]]
                scale = 2.0 * np.sqrt(b * n0 / (a * n1)) * a / n0
                total = cost[pi, pj - lower[pi]] + (energy0[i] - energy0[pi]) + energy1[j] - energy1[pj] - scale * cross
                if total < best:
                    best, pick = total, s
            if lower[i - 1] <= j <= upper[i - 1]:
                total = cost[i - 1, j - lower[i - 1]] + (energy0[i] - energy0[i - 1])
                if total < best:
                    best, pick = total, slope_count
            if j > lower[i]:
                total = cost[i, j - 1 - lower[i]] + energy1[j] - energy1[j - 1]
                if total < best:
                    best, pick = total, slope_count + 1
            cost[i, j - lower[i]], choice[i, j - lower[i]] = best, pick
    return cost, choice


def real_srvs(first_frames, second_frames):
    """SRVs of two windows of the fixture walk at its own 120 fps (no ../shared needed, so the tests that use them
    run, and pass or fail, everywhere)."""
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    configuration = configuration_for(motion, Metric(analysis_rate=0, cutoff=6))
    a = prepare(motion.frames(*first_frames), configuration=configuration)
    b = prepare(motion.frames(*second_frames), configuration=configuration)
    return a.q, b.q, a.diagonal


def cases():
    rng = np.random.default_rng(3)
    yield rng.normal(size=(23, 5)), rng.normal(size=(31, 5)), rng.uniform(0.5, 2, 5)
    yield np.cumsum(rng.normal(size=(40, 3)), axis=0), np.cumsum(rng.normal(size=(28, 3)), axis=0), np.ones(3)
    yield real_srvs((0, 36), (40, 70))


@pytest.mark.parametrize("max_step", [2, 4, 7])
@pytest.mark.parametrize("banded", [False, True])
def test_kernel_tables_equal_plain_loops_bit_for_bit(max_step, banded):
    for q0, q1, diagonal in cases():
        n0, n1 = len(q0) - 1, len(q1) - 1
        lower, upper = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, n1, np.int64)
        if banded:  # a band around a bent path, as the coarse-to-fine scheme builds them
            t = np.linspace(0, 1, 9)
            lower, upper = elastic.band._band_around(t, t**1.3, n0, n1, 3)
        curves = elastic.table._Curves.of(q0, q1, diagonal)
        cost, choice, _ = elastic.table._dp_table(curves, max_step, lower, upper)
        first, last = elastic._kernel._gram_columns(lower, upper, max_step, n1)
        gram = plain_gram(curves.q0w, curves.q1, first, last)
        if not banded:
            gram = curves.q0w @ curves.q1.T  # the full table uses the matrix product
        expected_cost, expected_choice = plain_tables(
            gram, first, curves.energy0, curves.energy1, max_step, lower, upper
        )
        np.testing.assert_array_equal(cost, expected_cost)
        np.testing.assert_array_equal(choice, expected_choice)


def test_gram_band_equals_a_plain_dot_product_and_the_matrix_product():
    for q0, q1, diagonal in cases():
        n0, n1 = len(q0) - 1, len(q1) - 1
        t = np.linspace(0, 1, 5)
        lower, upper = elastic.band._band_around(t, t**0.8, n0, n1, 2)
        curves = elastic.table._Curves.of(q0, q1, diagonal)
        first, last = elastic._kernel._gram_columns(lower, upper, 7, n1)
        gram = elastic._kernel._gram_band(curves.q0w, curves.q1t, first, last)
        np.testing.assert_array_equal(gram, plain_gram(curves.q0w, curves.q1, first, last))
        product = curves.q0w @ curves.q1.T
        for r in range(n0 + 1):
            span = last[r] - first[r] + 1
            np.testing.assert_allclose(gram[r, :span], product[r, first[r] : last[r] + 1], rtol=1e-12, atol=1e-12)


def test_chunks_of_rows_do_not_change_the_tables(monkeypatch):
    """The kernel's chunking (rows whose cross terms are computed together) is invisible in the result."""
    q0, q1, diagonal = real_srvs((0, 60), (30, 95))
    n0, n1 = len(q0) - 1, len(q1) - 1
    full = np.zeros(n0 + 1, np.int64), np.full(n0 + 1, n1, np.int64)
    curves = elastic.table._Curves.of(q0, q1, diagonal)
    reference = elastic.table._dp_table(curves, 7, *full)
    slope_steps, *terms = elastic.table._stencil_terms(7)
    gram = curves.q0w @ curves.q1.T
    energies = curves.energy0, curves.energy1
    for lanes in (1, 70, 500):
        cost, choice = elastic._kernel._dp_kernel(
            gram, np.zeros(n0 + 1, np.int64), *energies, slope_steps, *terms, *full, lanes
        )
        np.testing.assert_array_equal(cost, reference[0])
        np.testing.assert_array_equal(choice, reference[1])


def test_prefix_energy_and_coarse_nodes_equal_their_array_formulas():
    """The compiled prefix energies and half-resolution nodes against the array formulas they replace."""
    for q, _, diagonal in cases():
        squares = np.einsum("nk,k,nk->n", q, diagonal, q)
        products = np.einsum("nk,k,nk->n", q[:-1], diagonal, q[1:])
        energy = np.concatenate(([0.0], np.cumsum((squares[:-1] + products + squares[1:]) / (3 * (len(q) - 1)))))
        np.testing.assert_allclose(elastic._kernel._prefix_energy(q, diagonal), energy, rtol=1e-13, atol=1e-15)
        n = len(q) - 1
        coarse = (n + 1) // 2
        node, fraction = elastic.warp._hats(np.arange(coarse + 1) * (n / coarse), n)
        half = (1 - fraction)[:, None] * q[node] + fraction[:, None] * q[node + 1]
        np.testing.assert_array_equal(elastic._kernel._coarsen(q), half)


def test_heading_rotation_equals_the_rotation_of_each_coordinate_pair():
    from mocapshape.geometry.heading import Heading, rotate

    rng = np.random.default_rng(2)
    q = rng.normal(size=(17, 12))
    heading = Heading(np.array([True, False, True, True]), 1)
    first, second = heading.planes()
    cos, sin = np.cos(0.7), np.sin(0.7)
    expected = q.copy()
    expected[:, first] = cos * q[:, first] - sin * q[:, second]
    expected[:, second] = sin * q[:, first] + cos * q[:, second]
    np.testing.assert_array_equal(rotate(q, heading, 0.7), expected)
