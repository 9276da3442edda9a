"""Principal modes at the mean, gait cycles and bands, and the arrays under them (projections, node SRVs)."""

import json

import numpy as np
import pytest

import mocapshape
from mocapshape.elastic import Warp, warp_cost
from mocapshape.geometry.srv import srv_nodes, srv_nodes_inverse
from mocapshape.operations.prepared import prepare
from mocapshape.statistics import projection
from mocapshape.statistics.curves import turned
from mocapshape.statistics.cycles import gait_bands, gait_cycles, striking_side

from conftest import FIXTURES


@pytest.fixture(scope="module")
def clips():
    walk = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh")
    return [walk[k : k + 150] for k in (150, 300, 450, 600)]


@pytest.fixture(scope="module")
def model(clips):
    return mocapshape.modes(clips, footplants=False)


def test_projection_onto_its_own_grid_is_the_identity_and_is_orthogonal():
    rng = np.random.default_rng(3)
    q, mean, diagonal = rng.normal(size=(31, 6)), rng.normal(size=(41, 6)), rng.uniform(0.5, 2.0, 6)
    assert np.allclose(projection.registered_projection(q, Warp.identity(), 31), q, atol=1e-12)
    warp = Warp(np.array([0.0, 0.3, 0.5, 0.5, 0.8, 1.0]), np.array([0.0, 0.1, 0.6, 0.8, 0.8, 1.0]))  # vertical, flat
    projected = projection.registered_projection(q, warp, 41)
    whole = warp_cost(mean, q, diagonal, warp).sum()
    parts = projection.norm(mean - projected, diagonal) ** 2 + warp_cost(projected, q, diagonal, warp).sum()
    assert whole == pytest.approx(parts, rel=1e-12)  # Pythagoras: P is the orthogonal projection
    assert projection.inner(q, q, diagonal) == pytest.approx(warp_cost(q, 0 * q, diagonal, Warp.identity()).sum())


def test_node_srvs_map_back_to_their_curve():
    walk = mocapshape.read(FIXTURES / "cmu_12_01_walk.bvh")[1:300]
    prepared = prepare(walk)
    space, diagonal = prepared.configuration.space, prepared.diagonal
    curve = prepared.curve
    back = srv_nodes_inverse(srv_nodes(curve, space, diagonal), curve.frames(slice(0, 1)), space, diagonal)
    cosines = np.clip(np.sum(back.points[1] * curve.points[1], axis=-1), -1.0, 1.0)
    assert np.degrees(np.arccos(cosines)).max() < 3.0
    assert np.abs(back.points[0] - curve.points[0]).max() < 0.01  # body heights


def test_every_score_gives_back_the_registered_inputs(model):
    result = model.mean
    diagonal = result.configuration.diagonal
    for i, scores in enumerate(model.scores):
        error = projection.norm(model.srv(scores) - result.projections[i], diagonal)
        assert error <= 1e-9 * projection.norm(result.projections[i], diagonal)
    configuration = result.configuration
    i = 2
    prepared = prepare(result.inputs[i], configuration=configuration)
    grid = np.linspace(0.0, 1.0, len(result.q))
    registered = configuration.space.sample(prepared.curve, result.warps[i](grid) * (prepared.curve.frame_count - 1))
    registered = turned(registered, configuration, result.angles[i])
    start = registered.frames(slice(0, 1))
    back = srv_nodes_inverse(model.srv(model.scores[i]), start, configuration.space, diagonal)
    cosines = np.clip(np.sum(back.points[1] * registered.points[1], axis=-1), -1.0, 1.0)
    assert np.degrees(np.arccos(cosines)).mean() < 3.0  # the curve too, up to what the mean's grid cannot hold


def test_modes_are_orthonormal_and_explain_the_variance(model):
    diagonal = model.mean.configuration.diagonal
    gram = np.array([[projection.inner(a, b, diagonal) for b in model.modes] for a in model.modes])
    assert np.allclose(gram, np.eye(model.components), atol=1e-9)
    assert model.components == 3 and np.sum(model.explained) == pytest.approx(1.0)
    assert np.all(np.diff(model.explained) <= 0) and np.allclose(model.scores.mean(axis=0), 0.0, atol=1e-9)
    assert np.allclose(model.scores.std(axis=0, ddof=1), model.sigmas)
    json.dumps(model.to_dict(), allow_nan=False)
    assert repr(model).startswith("ModeModel(3 modes of 4 motions")


def test_samples_are_reproducible_motions_of_the_mean_s_frames(model):
    a, b = model.sample(2, seed=7), model.sample(2, seed=7)
    assert len(a) == 2 and np.array_equal(a[0].channel_values, b[0].channel_values)
    assert a[0].frame_count == model.mean.motion.frame_count and a[0].skeleton is model.mean.inputs[0].skeleton
    along = model.along(0, 2.0)
    assert along.frame_count == model.mean.motion.frame_count
    with pytest.raises(ValueError, match="scores"):
        model.srv(np.zeros(model.components + 1))


def test_a_take_is_cut_into_gait_cycles_of_one_foot():
    take = mocapshape.read(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    side = striking_side(take)
    cycles = gait_cycles(take, side=side)
    strikes = next(f for f in mocapshape.detect_contacts(take).feet if f.leg.side == side).footstrikes
    assert len(cycles) == len(strikes) - 1 >= 2
    assert [c.first_frame for c in cycles] == [take.first_frame + s for s in strikes[:-1]]
    assert all(c.frame_count == b - a + 1 for c, a, b in zip(cycles, strikes[:-1], strikes[1:]))
    with pytest.raises(ValueError, match="gait cycle needs two footstrikes"):
        gait_cycles(take[: strikes[1]], side=side)


def test_gait_bands_show_a_walk_s_hip_and_knee():
    take = mocapshape.read(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    side = striking_side(take)
    result = mocapshape.mean(gait_cycles(take, side=side), footplants=False)
    bands = gait_bands(result, side=side)
    assert len(bands["percent"]) == 101 and set(bands["angles"]) == {"hip", "knee", "ankle"}
    knee, hip = (np.array(bands["angles"][name]["elastic"]["mean"]) for name in ("knee", "hip"))
    assert 60.0 < knee.max() < 90.0 and knee.min() < 10.0  # the swing, and a straight leg before toe-off
    assert hip[0] > 20.0 and hip.min() < -15.0  # flexed at the footstrike, extended before toe-off
    assert bands["motions"] == len(result.inputs) >= 2 and bands["side"] == side
    json.dumps(bands, allow_nan=False)
