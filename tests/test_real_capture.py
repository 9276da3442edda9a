"""Elastic distances on real capture: frame rate, retiming, holds, frame-count ratios, exactness, invariances.

Resampled copies are made independently of the code under test: scipy's Slerp on each joint's rotations (from its
own Euler order) and linear interpolation of position channels, written back as Euler angles by scipy.
"""

import itertools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import mocapshape
from mocapshape import Metric, Motion, elastic
from mocapshape.elastic import elastic_distance
from mocapshape.operations.prepared import configuration_for, prepare

from conftest import SHARED_BVH, shared
from helpers import at_rate, retimed


@pytest.mark.parametrize(
    "clip, other",
    [
        ("cmu_pybvh/cmu_12_01_walk.bvh", "xia_dme/neutral_01_000.bvh"),  # a CMU walk and another walk
        ("xia_dme/angry_13_000.bvh", "xia_dme/old_13_000.bvh"),  # a Xia run and another run
    ],
)
def test_the_same_clip_at_another_frame_rate_is_nearly_the_same_motion(clip, other):
    """d_S between a 120 fps clip and itself at 60 and 30 fps is at most 5 % of its d_P to another clip of its
    class."""
    motion = mocapshape.read(shared(clip), warnings=[])
    motion = motion[1:] if "cmu_pybvh" in clip else motion  # the cgspeed T-pose
    scale = mocapshape.distance(motion, mocapshape.read(shared(other), warnings=[])).unaligned
    for fps in (60, 30):
        assert mocapshape.distance(motion, at_rate(motion, fps)).distance <= 0.05 * scale


@pytest.mark.parametrize(
    "clip",
    [
        "cmu_pybvh/cmu_12_01_walk.bvh",
        "bandai1/dataset-1_walk_normal_001.bvh",
        "bandai2_classes/dataset-2_walk_normal_022.bvh",
    ],
)
def test_a_retimed_copy_is_at_most_five_percent_of_its_unaligned_distance(clip):
    motion = mocapshape.read(shared(clip), warnings=[])
    motion = motion[1:] if "cmu_pybvh" in clip else motion
    pair = mocapshape.distance(motion, retimed(motion))
    assert pair.distance <= 0.05 * pair.unaligned
    assert abs(pair.backward - pair.forward) <= 0.01 * pair.forward  # the DP is symmetric


@pytest.mark.parametrize(
    "clip", ["cmu_pybvh/cmu_12_01_walk.bvh", "xia_dme/neutral_01_000.bvh", "bandai1/dataset-1_walk_normal_001.bvh"]
)
def test_a_hold_before_a_walk_costs_at_most_three_percent(clip):
    """A 40-frame hold prepended: the warp pauses over it (flat steps), instead of straining the walk."""
    motion = mocapshape.read(shared(clip), warnings=[])
    motion = motion[1:] if "cmu_pybvh" in clip else motion
    held = Motion(
        motion.skeleton,
        np.vstack([np.repeat(motion.channel_values[:1], 40, axis=0), motion.channel_values]),
        motion.frame_time,
    )
    pair = mocapshape.distance(held, motion)
    assert pair.distance <= 0.03 * pair.unaligned


def test_a_ten_to_one_frame_ratio_aligns_with_a_real_warp():
    """A long take against a tenth of it: flat steps pause the short one over most of the rest, and half its
    advance falls where it came from (the distance stays large: most of the long take is matched to nothing)."""
    motion = mocapshape.read(shared("cmu_assimp/01_01.bvh"), warnings=[])[1:]
    short = motion[1000:1275]
    assert motion.frame_count >= 10 * short.frame_count
    for metric in (Metric(), Metric(analysis_rate=0, cutoff=0)):
        pair = mocapshape.distance(motion, short, metric)
        assert len(pair.warp.t) > 2 and pair.distance < pair.unaligned
        moving = np.flatnonzero(np.diff(pair.warp.phi) > 0)  # pieces where the short clip advances
        advance = np.diff(pair.warp.phi)[moving]
        where = pair.warp.t[moving] * (motion.frame_count - 1)
        median = where[np.searchsorted(np.cumsum(advance), 0.5)]
        assert 1000 <= median <= 1275


def corpus_groups():
    """Groups of clips of one skeleton: the CMU-skeleton walks and runs, a fifth of Bandai-2, all of Bandai-1."""
    if not SHARED_BVH.is_dir():
        pytest.skip(f"real-file corpus not present ({SHARED_BVH})")
    cmu = sorted((SHARED_BVH / "xia_dme").glob("*.bvh")) + [SHARED_BVH / "cmu_pybvh/cmu_12_01_walk.bvh"]
    return [
        cmu,
        sorted((SHARED_BVH / "bandai2_classes").glob("*.bvh"))[::5],
        sorted((SHARED_BVH / "bandai1").glob("*.bvh")),
    ]


@pytest.mark.slow
def test_coarse_to_fine_is_within_one_percent_of_the_full_table_and_symmetric(monkeypatch, capsys):
    """Over 511 real pairs, with coarse-to-fine forced on every table it can split (threshold 0 cells)."""
    monkeypatch.setattr(elastic.band, "FULL_TABLE_CELLS", 0)
    worst, asymmetry, pairs = (0.0, None), 0.0, 0
    for paths in corpus_groups():
        motions = [mocapshape.read(p, warnings=[]) for p in paths]
        configuration = configuration_for(motions[0], Metric())
        prepared = [prepare(m, configuration=configuration) for m in motions]
        for a, b in itertools.combinations(prepared, 2):
            full = elastic_distance(a.q, b.q, a.diagonal, coarse_to_fine=False).distance
            forward = elastic_distance(a.q, b.q, a.diagonal).distance
            backward = elastic_distance(b.q, a.q, a.diagonal).distance
            excess = forward / full - 1
            if excess > worst[0]:
                worst = (excess, (Path(a.motion.source).name, Path(b.motion.source).name, len(a.q), len(b.q)))
            asymmetry = max(asymmetry, abs(forward - backward) / full)
            pairs += 1
    with capsys.disabled():
        print(
            f"\n{pairs} pairs: worst excess over the full table {100 * worst[0]:.3f}% {worst[1]}, "
            f"worst asymmetry {100 * asymmetry:.3f}%"
        )
    assert pairs >= 300 and worst[0] <= 0.01 and asymmetry <= 0.01


@pytest.fixture(scope="module")
def walks():
    """Windows of real walks of one skeleton (the CMU-skeleton Xia walks), for property tests."""
    paths = ["xia_dme/neutral_01_000.bvh", "xia_dme/sexy_01_000.bvh", "xia_dme/strutting_01_000.bvh"]
    return [mocapshape.read(shared(p), warnings=[]) for p in paths]


window = st.tuples(st.integers(0, 2), st.integers(0, 100), st.integers(120, 220))


def clip(walks, spec):
    k, start, length = spec
    return walks[k][start : start + length]


@settings(max_examples=15, deadline=None)
@given(spec=window, angle=st.floats(-np.pi, np.pi))
def test_srv_forgets_a_constant_right_translation(walks, spec, angle):
    """R(c g) = R(c): turning every joint's local frame by a fixed rotation on the right leaves the SRV."""
    motion = clip(walks, spec)
    configuration = configuration_for(motion, Metric(geometry="rotations"))
    curve = configuration.curve(motion)
    turn = Rotation.from_rotvec([0.3 * angle, angle, -0.2]).as_matrix()
    moved = type(curve)((curve.points[0] + 0.7, curve.points[1] @ turn))
    space, diagonal = configuration.space, configuration.diagonal
    from mocapshape.geometry.srv import srv_nodes

    np.testing.assert_allclose(srv_nodes(moved, space, diagonal), srv_nodes(curve, space, diagonal), atol=1e-9)


@settings(max_examples=15, deadline=None)
@given(first=window, second=window, geometry=st.sampled_from(["directions", "rotations"]))
def test_elastic_distance_is_at_most_the_parametrized_one(walks, first, second, geometry):
    pair = mocapshape.distance(clip(walks, first), clip(walks, second), Metric(geometry=geometry))
    assert pair.distance <= pair.unaligned + 1e-12


@settings(max_examples=10, deadline=None)
@given(first=window, second=window, third=window, heading=st.sampled_from(["free", "fixed"]))
def test_triangle_inequality_on_real_triples(walks, first, second, third, heading):
    """d(a, c) <= d(a, b) + d(b, c), up to the grid's discretization (1 % of the sum)."""
    metric = Metric(heading=heading)
    a, b, c = clip(walks, first), clip(walks, second), clip(walks, third)
    ab, bc, ac = (mocapshape.distance(x, y, metric).distance for x, y in ((a, b), (b, c), (a, c)))
    assert ac <= 1.01 * (ab + bc) + 1e-9


@settings(max_examples=10, deadline=None)
@given(first=window, second=window, angle=st.floats(-np.pi, np.pi))
def test_turning_both_motions_about_the_up_axis_changes_no_distance(walks, first, second, angle):
    """A rotation of both motions about the up axis is a symmetry of both geometries (bone directions and the
    root path turn together; for joint rotations only the root's world factors turn, and the metric is
    bi-invariant)."""
    a, b = clip(walks, first), clip(walks, second)
    up = a.up_axis()
    for metric in (Metric(heading="fixed"), Metric(geometry="rotations", heading="fixed")):
        before = mocapshape.distance(a, b, metric).distance
        after = mocapshape.distance(turned(a, angle, up), turned(b, angle, up), metric).distance
        assert after == pytest.approx(before, rel=1e-6, abs=1e-9)


def turned(motion: Motion, angle: float, up: int) -> Motion:
    """The whole motion rotated by ``angle`` about the world axis ``up`` (its root's rotation and position)."""
    axis = np.zeros(3)
    axis[up] = angle
    turn = Rotation.from_rotvec(axis).as_matrix()
    rotations, positions = motion.rotations(), motion.positions()
    root = 0  # the CMU-skeleton root carries both position and rotation channels
    rotations[:, root] = turn @ rotations[:, root]
    positions[:, root] = positions[:, root] @ turn.T
    return motion.with_pose(positions, rotations)


def test_a_walk_turned_ninety_degrees_is_at_distance_zero_with_a_free_heading():
    walk = mocapshape.read(shared("xia_dme/neutral_01_000.bvh"), warnings=[])
    turned_walk = turned(walk, np.pi / 2, walk.up_axis())
    free = mocapshape.distance(walk, turned_walk)
    fixed = mocapshape.distance(walk, turned_walk, Metric(heading="fixed"))
    assert free.distance <= 1e-6 * fixed.distance and fixed.distance > 1.0


@pytest.mark.slow
def test_one_nearest_neighbour_accuracy_on_bandai2_and_bandai1(bandai2_matrix):
    """The default metric classifies the Bandai-Namco sets by leave-one-out 1-NN (issue targets 0.96 and 0.95)."""
    assert bandai2_matrix[1].classification()["elastic"]["accuracy"] >= 0.96
    entries = mocapshape.batch.collect_inputs(
        [str(shared("bandai1/LICENSE").parent)], label_pattern="dataset-1_([^_]+)_"
    )
    matrix = mocapshape.distance_matrix(entries, jobs=2)
    assert matrix.classification()["elastic"]["accuracy"] >= 0.95
