"""The elastic mean of motion sets: recovery of a known walk, energy that never rises, bad input."""

import json

import numpy as np
import pytest

import mocapshape
from mocapshape.errors import MotionDataError, NotConvergedError, SkeletonMismatchError
from mocapshape.geometry import so3

from conftest import FIXTURES, shared

WALK = FIXTURES / "cmu_12_01_walk.bvh"


def retimed_copies(walk, count=8, seed=0):
    """``count`` copies of ``walk``, each retimed by a random smooth warp and turned about the up axis, and the
    warps (count, frames) from the walk's parameter to each copy's (their mean is the identity)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, walk.frame_count)
    coefficients = rng.normal(scale=0.25, size=(count, 3))
    coefficients -= coefficients.mean(axis=0)
    warps = np.array(
        [t + sum(c[j] * np.sin((j + 1) * np.pi * t) / ((j + 1) * np.pi) for j in range(3)) for c in coefficients]
    )
    assert np.all(np.diff(warps, axis=1) > 0)
    copies = []
    for warp in warps:
        retimed = walk.sample(
            np.interp(t, warp, t) * (walk.frame_count - 1)
        )  # the copy at s shows the walk at warp^-1(s)
        turn = so3.axis_rotation("XYZ"[walk.up_axis()], np.array(rng.uniform(-np.pi, np.pi)))
        copies.append(retimed.moved(turn, np.zeros(3)))
    return copies, warps


@pytest.fixture(scope="module")
def walk():
    return mocapshape.read(WALK)[1:301]


@pytest.fixture(scope="module")
def recovered(walk):
    copies, warps = retimed_copies(walk)
    return mocapshape.mean(copies, footplants=False), warps


def test_the_mean_of_retimed_and_turned_copies_is_the_walk(walk, recovered):
    result, _ = recovered
    other = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh")[100:400]
    scale = mocapshape.distance(walk, other, joint_map="auto").unaligned  # d_P between two different walks
    found = mocapshape.distance(result.motion, walk)
    assert result.converged and found.distance <= 0.01 * scale, (found.distance, scale)
    assert result.motion.frame_count == walk.frame_count and result.motion.skeleton is walk.skeleton


def test_each_copy_s_warp_and_turn_are_recovered(walk, recovered):
    result, warps = recovered
    t = np.linspace(0.0, 1.0, walk.frame_count)
    errors = [np.mean(np.abs(w(t) - truth)) * (walk.frame_count - 1) for w, truth in zip(result.warps, warps)]
    assert np.mean(errors) < 1.0 and max(errors) < 2.0, errors
    grid = np.linspace(0.0, 1.0, 11)
    assert np.abs(np.mean([w(grid) for w in result.warps], axis=0) - grid).max() < 0.01  # centred


def test_the_energy_never_increases_and_is_logged(recovered):
    result, _ = recovered
    energies = [h["energy"] for h in result.history]
    assert all(b <= a for a, b in zip(energies, energies[1:])), energies
    assert all(h["halvings"] == 0 for h in result.history)
    report = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert [h["energy"] for h in report["history"]] == energies
    assert len(report["registered"]) == 8 and report["converged"] and report["stopped_by"] in ("energy", "gradient")
    assert len(report["registered"][0]["frames_of_input"]) == result.motion.frame_count


def test_the_energy_never_increases_on_clips_of_different_walks():
    walk = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh")
    clips = [walk[k : k + 150] for k in (150, 300, 450, 600)]
    result = mocapshape.mean(clips, max_iterations=10, tolerance=1e-4)
    energies = [h["energy"] for h in result.history]
    assert all(b <= a for a, b in zip(energies, energies[1:])) and energies[-1] < 0.9 * energies[0], energies
    assert result.energy <= energies[-1] * 1.05  # centring the warps costs at most a few per cent


def test_the_energy_never_increases_on_a_shared_class():
    folder = shared("bandai1/dataset-1_walk_normal_001.bvh").parent
    result = mocapshape.mean(sorted(folder.glob("dataset-1_walk_*.bvh")), footplants=False)
    energies = [h["energy"] for h in result.history]
    assert all(b <= a for a, b in zip(energies, energies[1:])) and result.converged, energies


def test_one_motion_is_its_own_mean(walk):
    result = mocapshape.mean([walk])
    assert result.converged and result.reason == "single" and result.energy == 0.0 and result.iterations == 0
    assert np.array_equal(result.motion.channel_values, walk.channel_values)
    assert np.array_equal(result.aligned(0).channel_values, walk.channel_values)


def test_skeletons_that_do_not_correspond_are_refused(walk):
    other = mocapshape.read(FIXTURES / "pybvh_test1_mixed_orders.bvh")
    with pytest.raises(SkeletonMismatchError, match=r"pybvh_test1_mixed_orders\.bvh"):
        mocapshape.mean([walk, other])


def test_no_convergence_raises_with_the_last_iterate(walk):
    with pytest.raises(NotConvergedError, match="did not converge in 0 iterations") as caught:
        mocapshape.mean([walk[:150], walk[150:]], max_iterations=0)
    assert isinstance(caught.value.result, mocapshape.MeanResult) and not caught.value.result.converged


def test_aligned_inputs_are_on_the_mean_s_frames(recovered):
    result, _ = recovered
    aligned = result.aligned(3)
    assert aligned.frame_count == result.motion.frame_count and aligned.frame_time == result.motion.frame_time


def test_local_workers_register_as_this_process_does():
    from mocapshape.operations.prepared import prepare
    from mocapshape.statistics.registration import Registrar

    walk = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh")
    prepared = [prepare(walk[k : k + 60]) for k in (300, 360, 420, 480)]
    configuration = prepared[0].configuration
    arrays = ([p.q for p in prepared], [p.anchors for p in prepared], configuration.diagonal, configuration.heading)
    found = []
    for jobs in (1, 2):
        with Registrar(*arrays, configuration.metric, jobs=jobs) as work:
            found.append(work.register(prepared[0].q, prepared[0].anchors))
    assert [r.distance for r in found[0]] == [r.distance for r in found[1]] and found[0][0].distance == 0.0


def test_an_embedded_dask_cluster_registers_as_this_process_does():
    """The registrations on Dask (the set scattered once when the registrar opens) are this process's, to the
    bit; the cluster is gone when the registrar closes."""
    pytest.importorskip("distributed")
    from mocapshape.operations.prepared import prepare
    from mocapshape.statistics.registration import Registrar

    walk = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh")
    prepared = [prepare(walk[k : k + 60]) for k in (300, 360, 420, 480)]
    configuration = prepared[0].configuration
    arrays = ([p.q for p in prepared], [p.anchors for p in prepared], configuration.diagonal, configuration.heading)
    found = []
    for scheduler in (None, "local"):
        with Registrar(*arrays, configuration.metric, jobs=2, scheduler=scheduler) as work:
            found.append(work.register(prepared[0].q, prepared[0].anchors))
    assert [r.distance for r in found[0]] == [r.distance for r in found[1]]
    assert [r.angle for r in found[0]] == [r.angle for r in found[1]]
    assert work._client.status == "closed"


def test_a_set_whose_durations_differ_more_than_the_steepest_warp_is_refused_naming_both(walk):
    """A 0.1 s cut beside a clip over 7 (max_step) times as long: refused before any registration (exit 65), with
    both names; with max_step 9 the same set is averaged."""
    short, long = walk[:13], walk[:100]  # 12 and 99 frame intervals at 120 fps
    short = mocapshape.Motion(short.skeleton, short.channel_values, short.frame_time, "short.bvh")
    long = mocapshape.Motion(long.skeleton, long.channel_values, long.frame_time, "long.bvh")
    with pytest.raises(MotionDataError, match=r"long.bvh lasts 0.825 s, over 7 times the 0.1 s of short.bvh") as e:
        mocapshape.mean([short, long], footplants=False)
    assert e.value.exit_code == 65
    result = mocapshape.mean([short, long], mocapshape.Metric(max_step=9), footplants=False, max_iterations=60)
    assert result.motion.frame_count > 1
