"""Bone directions see the whole body: leaf bones (head, hands, toes) and each bone's twist (a circle factor).

Copies of a real Bandai-Namco-2 clip that change only a forearm's twist (+-60 degrees about its bone, 1 Hz; a
constant twist is a constant right factor of one joint's rotation, which the right-invariant SRV forgets under
rotations too), the head (a shake +-45 degrees about its bone, 1 Hz) or a wrist (a flexion +-40 degrees, 1 Hz)
are at d > 0 under the default metric, and each at least a third of what joint rotations give,
relative to each geometry's nearest-neighbour median distance on Bandai-2 (precomputed with
bench/bench_whole_body.py on its fixed set of 20 clips, 2 per class: directions NN_MEDIAN_DIRECTIONS, rotations
NN_MEDIAN_ROTATIONS, at the default twist weight).
"""

import numpy as np
import pytest

import mocapshape
from mocapshape import Metric
from mocapshape.geometry import so3
from mocapshape.geometry.manifold import Circles, ProductSpace
from mocapshape.operations.prepared import configuration_for

from conftest import shared

CLIP = "bandai2_classes/dataset-2_raise-up-both-hands_active_016.bvh"
NN_MEDIAN_DIRECTIONS = 3.046  # bench/bench_whole_body.py at the default twist weight 0.25
NN_MEDIAN_ROTATIONS = 3.004


def _turned(motion, joint, angles, axis):
    rotations = motion.rotations().copy()
    slot = list(motion.skeleton.rotation_joints).index(motion.skeleton.index(joint))
    rotations[:, slot] = rotations[:, slot] @ so3.exp(np.asarray(angles)[:, None] * axis)
    return motion.with_pose(motion.positions(), rotations, reference_frames=np.arange(motion.frame_count))


def _axis(motion, bone):
    configuration = configuration_for(motion)
    return configuration.rest_directions[list(configuration.space.names).index(bone) - 1]


def _copies(motion):
    t = np.arange(motion.frame_count) * motion.frame_time
    wave = np.sin(2 * np.pi * t)
    hand = _axis(motion, "Hand_L>Hand_L End Site")
    across = np.cross(hand, [0.0, 0.0, 1.0] if abs(hand[2]) < 0.9 else [1.0, 0.0, 0.0])
    across /= np.linalg.norm(across)
    return {
        "forearm twist 60": _turned(motion, "LowerArm_L", np.radians(60) * wave, _axis(motion, "LowerArm_L>Hand_L")),
        "head shake +-45": _turned(motion, "Head", np.radians(45) * wave, _axis(motion, "Head>Head End Site")),
        "wrist flexion +-40": _turned(motion, "Hand_L", np.radians(40) * wave, across),
    }


@pytest.fixture(scope="module")
def clip():
    return mocapshape.read(shared(CLIP))


def test_leaf_bones_and_twists_are_factors(clip):
    configuration = configuration_for(clip)
    names = configuration.space.names
    for leaf in ("Head>Head End Site", "Hand_L>Hand_L End Site", "Toes_R>Toes_R End Site"):
        assert leaf in names
    assert "LowerArm_L>Hand_L twist" in names and "Head>Head End Site twist" in names
    assert configuration.space.families[-1].kind == "S1"
    assert not configuration.heading_factors[-configuration.space.families[-1].count :].any()


def test_curve_determines_the_rotations(clip):
    """Rebuilt from the curve alone (identity reference rotations), every joint rotation comes back."""
    configuration = configuration_for(clip)
    curve = configuration.curve(clip)
    identity = np.broadcast_to(np.eye(3), clip.rotations().shape)
    _, rotations = configuration.pose(curve, clip, np.arange(clip.frame_count), identity)
    assert np.abs(rotations - clip.rotations()).max() < 1e-9


@pytest.mark.parametrize("name", ["forearm twist 60", "head shake +-45", "wrist flexion +-40"])
def test_hidden_degrees_of_freedom_are_seen(clip, name):
    copy = _copies(clip)[name]
    d = mocapshape.distance(clip, copy).distance
    rotations = mocapshape.distance(clip, copy, Metric(geometry="rotations")).distance
    assert d > 0.1
    assert d / NN_MEDIAN_DIRECTIONS >= (rotations / NN_MEDIAN_ROTATIONS) / 3


def test_self_and_turned_copy_are_at_zero(clip):
    assert mocapshape.distance(clip, clip).distance == 0.0
    up = clip.up_axis()
    axis = np.zeros(3)
    axis[up] = np.radians(70)
    turn = so3.exp(axis)
    rotations = clip.rotations().copy()
    positions = clip.positions().copy()
    carrier = configuration_for(clip).carrier
    world_rotations = clip.world_transforms()[1]
    # turn the whole motion: the joint carrying the body, below a reference node that never moves
    slot = list(clip.skeleton.rotation_joints).index(carrier)
    parent = clip.skeleton.parents[carrier]
    parent_rotation = world_rotations[:, parent] if parent >= 0 else np.broadcast_to(np.eye(3), rotations[:, 0].shape)
    local_turn = np.swapaxes(parent_rotation, -1, -2) @ turn @ parent_rotation
    rotations[:, slot] = local_turn @ rotations[:, slot]
    where = list(clip.skeleton.position_joints).index(carrier)
    positions[:, where] = np.einsum("fij,fj->fi", local_turn, positions[:, where])
    turned = clip.with_pose(positions, rotations, reference_frames=np.arange(clip.frame_count))
    assert mocapshape.distance(clip, turned).distance < 1e-6
    assert mocapshape.distance(clip, turned, Metric(heading="fixed")).distance > 0.1


def test_circle_family():
    circles = Circles(2)
    start = np.array([[3.0], [-3.0]])
    end = np.array([[-3.0], [3.0]])
    step = circles.log(start, end)  # the short way round, through pi
    assert np.allclose(step[:, 0], [2 * np.pi - 6, 6 - 2 * np.pi])
    space = ProductSpace((circles,), ("a", "b"))
    assert space.dimension == 2 and np.allclose(space.diagonal(np.array([2.0, 3.0])), [2.0, 3.0])
    assert np.allclose(space.per_factor_norms(np.array([[3.0, -4.0]])), [[3.0, 4.0]])


def test_twist_steps_are_smooth_where_a_bone_points_against_its_rest_direction():
    """A pure swing through 180 degrees (bone axis z turned about x) has no twist step, though the swing-twist split
    of each pose is singular there; the rebuilt rotations are the originals."""
    from mocapshape.model.bone_directions import twist_curve, twist_steps, twisted_rotations

    angles = np.radians(np.linspace(170.0, 190.0, 41))
    tilt = np.radians(3.0) * np.sin(np.linspace(0.0, 2 * np.pi, 41))  # off the exact antipode, as in capture
    rotations = so3.exp(np.column_stack([angles, tilt, np.zeros_like(angles)])) @ so3.exp(np.array([0.0, 0.0, 0.3]))
    axes = np.broadcast_to([0.0, 0.0, 1.0], (41, 3))
    steps = twist_steps(rotations, axes)
    assert np.abs(steps).max() < 0.01  # radians per frame; a swing-twist split jumps by about pi here
    bone = np.einsum("fij,fj->fi", rotations, axes)
    rebuilt = twisted_rotations(axes, bone, twist_curve(rotations, axes))
    assert np.abs(rebuilt - rotations).max() < 1e-9


@pytest.mark.parametrize("fraction", [0.0, 1.0])
def test_a_blend_on_directions_ends_on_each_motion_with_its_twist(clip, fraction):
    """The blend's ends are the two motions, the forearm's twist included."""
    copy = _copies(clip)["forearm twist 60"]
    blended = mocapshape.blend(clip, copy, fraction, Metric(), footplants=False)
    slot = list(clip.skeleton.rotation_joints).index(clip.skeleton.index("LowerArm_L"))
    target = (copy if fraction else clip).rotations()[:, slot]
    assert np.abs(blended.rotations()[:, slot] - target).max() < 1e-9
