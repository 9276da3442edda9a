"""The signed energy lower bound: exact integrals, invariance under warps and turns, and never above a distance
(any warp's cost, the DP's optimum under each geometry and heading, d_P); nearest-neighbour search equals the
full matrix, on fixture clips and on every pair of the 100 Bandai-Namco-2 clips."""

import numpy as np
import pytest

import mocapshape
from mocapshape.batch.backends import Workload
from mocapshape.batch.classification import nearest_lists, nearest_neighbour_summary
from mocapshape.batch.nearest import neighbours_from
from mocapshape.batch.preparation import _sources, prepare_all
from mocapshape.elastic import Warp, warp_cost
from mocapshape.geometry.heading import rotate
from mocapshape.model.metric import Metric
from mocapshape.operations.bounds import _positive_energy, bound_vector, bound_vectors, lower_bound, lower_bounds

from conftest import FIXTURES

METRICS = {
    "default": Metric(),
    "fixed heading": Metric(heading="fixed"),
    "rotations, free": Metric(geometry="rotations"),
    "rotations, fixed": Metric(geometry="rotations", heading="fixed"),
    "unaligned": Metric(align=False),
}


@pytest.fixture(scope="module")
def clips():
    """Eight clips of one skeleton: four walks and four hops of about 0.8 s (CMU subject 131)."""
    walk = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh")
    hop = mocapshape.read(FIXTURES / "cmu_131_03_hop.bvh")
    return [m[s : s + 100] for m in (walk, hop) for s in (1, 201, 401, 601)]


def _prepared(motions, metric):
    prepared, _, _, configuration, _ = prepare_all(_sources(motions, None), metric)
    return [p.q for p in prepared], [p.anchors for p in prepared], configuration


def test_the_positive_part_is_integrated_exactly():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(9, 3))
    fine = np.interp(np.linspace(0, 8, 8 * 20000 + 1), np.arange(9), x[:, 0])
    numeric = np.mean(np.maximum(fine, 0.0) ** 2)  # a Riemann sum of the piecewise-linear function
    assert _positive_energy(x)[0] == pytest.approx(numeric, rel=1e-3)
    assert np.allclose(
        _positive_energy(x) + _positive_energy(-x), ((x[:-1] ** 2 + x[:-1] * x[1:] + x[1:] ** 2) / 24).sum(0)
    )


def test_the_summary_does_not_see_a_turn_and_any_warp_costs_at_least_the_bound(clips):
    qs, _, configuration = _prepared(clips[:4], Metric())
    diagonal, heading = configuration.diagonal, configuration.heading
    v0, e0 = bound_vector(qs[0], diagonal, heading, free=True)
    turned, _ = bound_vector(rotate(qs[0], heading, 1.1), diagonal, heading, free=True)
    assert np.allclose(turned, v0, rtol=1e-12, atol=1e-12)
    fixed, _ = bound_vector(rotate(qs[0], heading, 1.1), diagonal, heading, free=False)
    assert not np.allclose(fixed, bound_vector(qs[0], diagonal, heading, free=False)[0])  # a fixed heading sees it
    rng = np.random.default_rng(0)
    for q in qs[1:]:
        v1, e1 = bound_vector(q, diagonal, heading, free=True)
        bound = lower_bound(v0, e0, v1, e1)
        for _ in range(40):  # random warps with pauses and passed-over stretches, at random turns
            steps = rng.exponential(size=(12, 2)) * (rng.random((12, 2)) > 0.15)
            path = np.vstack([[0, 0], np.cumsum(steps, axis=0)])
            warp = Warp(path[:, 0] / path[-1, 0], path[:, 1] / path[-1, 1])
            cost = warp_cost(qs[0], rotate(q, heading, rng.uniform(-np.pi, np.pi)), diagonal, warp).sum()
            assert bound <= np.sqrt(cost) + 1e-12


@pytest.mark.parametrize("name", list(METRICS))
def test_the_bound_is_never_above_the_distance_and_nearest_is_the_matrix_s(clips, name):
    metric = METRICS[name]
    matrix = mocapshape.distance_matrix(clips, metric)
    qs, anchors, configuration = _prepared(clips, metric)
    free = metric.heading == "free"
    vectors, energies = bound_vectors(qs, configuration.diagonal, configuration.heading, free)
    bounds = np.array([lower_bounds(vectors, energies, i) for i in range(len(qs))])
    off = ~np.eye(len(qs), dtype=bool)
    assert np.all(bounds[off] <= matrix.distance[off]) and np.all(bounds[off] > 0)
    work = Workload(qs, anchors, configuration.diagonal, configuration.heading, metric)
    labels = ["walk"] * 4 + ["hop"] * 4
    names = [str(k) for k in range(len(qs))]
    found = neighbours_from(work, configuration, names, labels, [100] * 8, 3)
    brute = nearest_lists(names, matrix.distance, 3)
    assert found.indices == [[int(n["file"]) for n in item["neighbours"]] for item in brute]
    assert found.distances == [[n["distance"] for n in item["neighbours"]] for item in brute]
    assert found.classification == nearest_neighbour_summary(matrix.distance, labels)
    assert found.computed <= found.total == 28


def test_every_bandai2_pair_respects_the_bound_and_nearest_is_brute_force(bandai2_matrix):
    """All 4,950 pairs of the 100 shared Bandai-Namco-2 clips under the default metric (the matrix other tests
    share): the bound holds on each, and the 1-NN graph by bounds is the matrix's, from about a fifth of the pairs
    (k > 1 is checked on the fixture clips above)."""
    entries, matrix = bandai2_matrix
    metric = Metric()
    prepared, _, _, configuration, _ = prepare_all(_sources(entries, None), metric, jobs=2)
    qs = [p.q for p in prepared]
    vectors, energies = bound_vectors(qs, configuration.diagonal, configuration.heading, True)
    bounds = np.array([lower_bounds(vectors, energies, i) for i in range(len(qs))])
    off = ~np.eye(len(qs), dtype=bool)
    assert np.all(bounds[off] <= matrix.distance[off])
    assert 0.6 < np.mean(bounds[off] / matrix.distance[off]) < 1
    work = Workload(qs, [p.anchors for p in prepared], configuration.diagonal, configuration.heading, metric)
    found = neighbours_from(work, configuration, matrix.names, matrix.labels, matrix.frames, 1, jobs=2)
    brute = nearest_lists(matrix.names, matrix.distance, 1)
    assert found.indices == [[matrix.names.index(n["file"]) for n in item["neighbours"]] for item in brute]
    assert found.distances == [[n["distance"] for n in item["neighbours"]] for item in brute]
    assert found.classification == matrix.classification()["elastic"]
    assert found.fraction < 0.3
