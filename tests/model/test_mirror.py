"""Mirroring from the tree: left/right partners from the skeleton's symmetry (names only break ties), the mirror
plane from the body's lateral axis; and blend --common-joints. The same sides for foot contacts are checked in
tests/feet/test_contacts.py."""

import numpy as np
import pytest

import mocapshape
from mocapshape.feet.contacts import find_legs
from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh, write_bvh
from mocapshape.model import editing, symmetry
from mocapshape.model.configuration import body_root
from mocapshape.model.correspondence import restricted
from mocapshape.model.motion import Motion
from mocapshape.model.skeleton import EndSite, Skeleton

from conftest import FIXTURES, SHARED_BVH, SHARED_FILES, run_cli, shared
from helpers import STYLES, cmu_style


def family_files():
    """One file of each source folder of the real-file corpus (every skeleton family), or one skipped case."""
    firsts: dict[str, object] = {}
    for path in SHARED_FILES:
        firsts.setdefault(path.parent.name, path)
    if firsts:
        return [pytest.param(p, id=name) for name, p in firsts.items()]
    return [pytest.param(None, marks=pytest.mark.skip(reason=f"real-file corpus {SHARED_BVH} not present"))]


def by_name(skeleton: Skeleton) -> np.ndarray:
    named = symmetry.name_partners(skeleton)
    return np.where(named < 0, np.arange(len(named)), named)


def reflection(normal: np.ndarray) -> np.ndarray:
    return np.eye(3) - 2.0 * np.outer(normal, normal)


def assert_mirrored(motion: Motion, mirrored: Motion) -> None:
    """Every joint of the mirror (forward kinematics) is its partner of the original reflected through the plane,
    to 1e-9 of body height; the left ankle (find_legs) is the reflected right ankle."""
    partner = symmetry.mirror_partners(motion.skeleton)
    normal = editing.mirror_normal(motion, partner)
    joints, mirrored_joints = motion.world_transforms()[0], mirrored.world_transforms()[0]
    tolerance = 1e-9 * motion.body_height()
    np.testing.assert_allclose(mirrored_joints, joints[:, partner] @ reflection(normal), rtol=0, atol=tolerance)
    legs = {leg.side: leg for leg in find_legs(motion)}
    if "left" in legs:
        left, right = legs["left"].ankle, legs["right"].ankle
        reflected = joints[:, right] @ reflection(normal)
        np.testing.assert_allclose(mirrored_joints[:, left], reflected, rtol=0, atol=tolerance)


def assert_twice_is_identity(motion: Motion) -> None:
    twice = editing.mirror(editing.mirror(motion))
    assert np.array_equal(twice.channel_values, motion.channel_values)
    assert np.array_equal(twice.skeleton.offsets, motion.skeleton.offsets)
    assert [e.offset for e in twice.skeleton.end_sites] == [e.offset for e in motion.skeleton.end_sites]


@pytest.mark.parametrize("path", family_files())
def test_every_family_pairs_by_the_tree_as_its_names_say_and_mirrors_exactly(path):
    motion = read_bvh(path, warnings=[])[:200]
    partner = symmetry.mirror_partners(motion.skeleton)
    assert np.array_equal(partner, by_name(motion.skeleton))
    assert np.count_nonzero(partner != np.arange(len(partner))) >= 8  # legs and arms at least
    assert np.count_nonzero(editing.mirror_normal(motion, partner)) == 1  # an axis plane: exact channels
    assert_twice_is_identity(motion)
    assert_mirrored(motion, editing.mirror(motion))
    sides = symmetry.joint_sides(motion.skeleton, partner)
    for k, p in enumerate(partner):
        if p != k:
            assert {sides[k], sides[p]} == {"left", "right"}, motion.skeleton.joint_names[k]


@pytest.mark.parametrize("style", list(STYLES))
@pytest.mark.parametrize("source", ["xia_dme/neutral_01_000.bvh", "cmu_pybvh/cmu_12_01_walk.bvh"])
def test_renamed_cmu_skeletons_pair_and_mirror_like_the_original(source, style):
    original = read_bvh(shared(source), warnings=[])[1:200]
    motion = cmu_style(original, style)
    partner = symmetry.mirror_partners(motion.skeleton)
    assert np.array_equal(partner, symmetry.mirror_partners(original.skeleton))
    assert np.array_equal(partner, by_name(motion.skeleton))  # the names agree with the tree in every style
    sides = symmetry.joint_sides(motion.skeleton, partner)
    assert sides == symmetry.joint_sides(original.skeleton)
    assert_twice_is_identity(motion)
    mirrored = editing.mirror(motion)
    assert np.array_equal(mirrored.channel_values, editing.mirror(original).channel_values)
    assert_mirrored(motion, mirrored)
    assert [leg.side for leg in find_legs(motion)] == ["left", "right"]


def test_lhip_rhip_without_names_that_pair_is_paired_by_the_tree():
    """lHip/rHip (no pattern the old rule knew): mirrored before as a plain reflection with nothing swapped."""
    motion = cmu_style(read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:200], "lHip")
    names = motion.skeleton.joint_names
    partner = symmetry.mirror_partners(motion.skeleton)
    for left, right in (("lHip", "rHip"), ("lKnee", "rKnee"), ("lAnkle", "rAnkle"), ("lShoulder", "rShoulder")):
        assert partner[names.index(left)] == names.index(right)
    assert_mirrored(motion, editing.mirror(motion))


def test_partners_come_from_the_tree_without_any_names():
    """Joints named j0, j1, ...: the same partners as the CMU names give (the mirror is the same motion)."""
    original = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:100]
    motion = editing.renamed(original, {n: f"j{k}" for k, n in enumerate(original.skeleton.joint_names)})
    partner = symmetry.mirror_partners(motion.skeleton)
    assert np.array_equal(partner, by_name(original.skeleton))
    assert np.array_equal(editing.mirror(motion).channel_values, editing.mirror(original).channel_values)
    assert [leg.side for leg in find_legs(motion)] == ["leg 1", "leg 2"]  # no name says which side is left


def test_names_break_ties_and_explicit_pairs_must_be_mirror_pairs():
    """Two zero-length hip joints under the hips could stay on the middle or pair: the names decide; an explicit
    pair the tree does not mirror is refused."""
    motion = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:50]
    names = motion.skeleton.joint_names
    partner = symmetry.mirror_partners(motion.skeleton)
    assert partner[names.index("LHipJoint")] == names.index("RHipJoint")
    with pytest.raises(mocapshape.MotionDataError, match="are not mirror images"):
        symmetry.mirror_partners(motion.skeleton, {"LeftUpLeg": "RightArm"})
    with pytest.raises(mocapshape.MotionDataError, match="no joint named"):
        symmetry.mirror_partners(motion.skeleton, {"LeftUpLeg": "Nobody"})


def turned(motion: Motion, degrees: float) -> Motion:
    """The motion with its root heading turned progressively by ``degrees`` (about the up axis) over the clip: each
    frame's root rotation and root step turned by that frame's share, so a straight walk walks a curve."""
    up = motion.up_axis()
    share = np.radians(degrees) * np.linspace(0.0, 1.0, motion.frame_count)
    turn = so3.axis_rotation("XYZ"[up], share)  # (frames, 3, 3)
    skeleton = motion.skeleton
    root = int(np.flatnonzero(skeleton.parents < 0)[0])
    rotations, positions = motion.rotations(), motion.positions()
    r, p = list(skeleton.rotation_joints).index(root), list(skeleton.position_joints).index(root)
    rotations[:, r] = turn @ rotations[:, r]
    steps = np.diff(positions[:, p], axis=0)
    steps = np.einsum("fij,fj->fi", turn[1:], steps)
    positions[:, p] = positions[0, p] + np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])
    return motion.with_pose(positions, rotations, reference_frames=np.arange(motion.frame_count))


def heading_change(motion: Motion) -> float:
    """Signed change (radians, right-handed about the up axis) of the body root's travel direction from the first
    to the last second."""
    up = motion.up_axis()
    path = motion.world_positions()[:, body_root(motion)[-1]]
    second = max(round(1 / motion.frame_time), 2)
    start, end = path[second] - path[0], path[-1] - path[-1 - second]
    h1, h2 = (up + 1) % 3, (up + 2) % 3
    angle = np.arctan2(end[h2], end[h1]) - np.arctan2(start[h2], start[h1])  # right-handed about up
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


@pytest.mark.parametrize("style", [None, "lHip"])
def test_a_walk_turning_left_mirrors_to_a_walk_turning_right(style):
    """CMU 12_01 (Y up, walking along +Z) turned 90 degrees to its left (counter-clockwise seen from above) over the
    clip; its mirror turns as far to the right, on the CMU names and on lHip/rHip."""
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    walk = cmu_style(walk, style) if style else walk
    left = turned(walk, 90.0)
    mirrored = editing.mirror(left)
    assert heading_change(left) > np.radians(45)  # turning left: counter-clockwise about +Y
    assert heading_change(mirrored) == pytest.approx(-heading_change(left), abs=1e-9)
    assert_mirrored(left, mirrored)
    assert facing_change(left) > np.radians(45)  # the hips turn with the path ...
    assert facing_change(mirrored) == pytest.approx(-facing_change(left), abs=1e-9)  # ... and the other way round


def facing_change(motion: Motion) -> float:
    """Total turn (radians, right-handed about +Y) of the hips' forward axis (local +Z) over the clip."""
    forward = motion.world_transforms()[1][:, motion.skeleton.index("Hips"), :, 2]
    heading = np.unwrap(np.arctan2(forward[:, 0], forward[:, 2]))
    return float(heading[-1] - heading[0])


def test_a_real_walk_turning_left_mirrors_to_a_right_turn():
    left = read_bvh(shared("bandai2_classes/dataset-2_walk-turn-left_active_011.bvh"))
    right = read_bvh(shared("bandai2_classes/dataset-2_walk-turn-right_active_009.bvh"))
    assert heading_change(left) > np.radians(45) and heading_change(right) < -np.radians(45)
    assert heading_change(editing.mirror(left)) < -np.radians(45)


def rotated_rest(motion: Motion, degrees: float) -> Motion:
    """The same animation on a skeleton whose rest pose is turned ``degrees`` about Y (every offset turned, every
    local rotation conjugated), so that its lateral axis is no world axis; world positions turn with it."""
    turn = so3.axis_rotation("Y", np.radians(degrees))
    skeleton = motion.skeleton
    ends = tuple(EndSite(e.parent, tuple(turn @ np.asarray(e.offset))) for e in skeleton.end_sites)  # type: ignore[arg-type]
    layout = Skeleton(skeleton.joint_names, skeleton.parents, skeleton.offsets @ turn.T, skeleton.channels, ends)
    template = Motion(layout, motion.channel_values, motion.frame_time, motion.source)
    return template.with_pose(motion.positions() @ turn.T, turn @ motion.rotations() @ turn.T)


def test_a_rest_pose_not_along_an_axis_mirrors_through_its_own_sagittal_plane():
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:200]
    diagonal = rotated_rest(walk, 30.0)
    partner = symmetry.mirror_partners(diagonal.skeleton)
    normal = editing.mirror_normal(diagonal, partner)
    expected = np.array([np.cos(np.radians(30)), 0.0, -np.sin(np.radians(30))])
    assert abs(normal @ expected) > np.cos(np.radians(1))  # CMU's rest pose is 0.3 degrees off symmetric
    mirrored = editing.mirror(diagonal)
    assert_mirrored(diagonal, mirrored)
    twice = editing.mirror(mirrored)
    tolerance = 1e-9 * walk.body_height()
    np.testing.assert_allclose(twice.world_positions(), diagonal.world_positions(), rtol=0, atol=tolerance)
    # the plane normal to a world axis stays exact on channels, twice bit for bit
    along_x = editing.mirror(editing.mirror(diagonal, 0), 0)
    assert np.array_equal(along_x.channel_values, diagonal.channel_values)


NO_PAIRS_BVH = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT LeftLeg
\t{
\t\tOFFSET 5 -40 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -40 0
\t\t}
\t}
\tJOINT RightLeg
\t{
\t\tOFFSET -5 -20 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT RightFoot
\t\t{
\t\t\tOFFSET 0 -20 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 -20 0
\t\t\t}
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0 0 0 0 0 0 0
0 90 1 0 5 0 10 0 0 0 0 0 0 0 0
"""


def test_a_skeleton_without_symmetric_pairs_is_refused_in_one_line(tmp_path):
    """Left and right legs of other shapes (one bone against two): no pairs, exit 65, one line; no output."""
    source, out = tmp_path / "lopsided.bvh", tmp_path / "mirrored.bvh"
    source.write_text(NO_PAIRS_BVH)
    result = run_cli("convert", source, "--mirror", "-o", out)
    assert result.exit_code == 65
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "no left/right partners" in lines[0], result.stderr
    assert not out.exists()
    for axis in ("X", "Z"):  # an explicit plane does not make partners either
        assert run_cli("convert", source, "--mirror", axis, "-o", out).exit_code == 65


def test_convert_mirror_by_axis_and_by_default(tmp_path):
    source = FIXTURES / "cmu_12_01_walk.bvh"
    motion = read_bvh(source)
    for option, axis in (("X", 0), ("z", 2)):
        out = tmp_path / f"mirror_{option}.bvh"
        assert run_cli("convert", source, "--mirror", option, "-o", out).exit_code == 0
        assert np.array_equal(read_bvh(out).channel_values, editing.mirror(motion, axis).channel_values)
    out = tmp_path / "mirror.bvh"
    renamed = tmp_path / "lhip.bvh"
    write_bvh(cmu_style(motion, "lHip"), renamed)
    assert run_cli("convert", renamed, "--mirror", "-o", out).exit_code == 0
    assert np.array_equal(read_bvh(out).channel_values, editing.mirror(motion, 0).channel_values)


def test_blend_common_joints_on_skeletons_that_share_only_some_joints(tmp_path):
    walk = read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:160]
    hop = read_bvh(FIXTURES / "cmu_131_03_hop.bvh")[1:160]
    fingers = {"lhand", "LFingers", "LThumb", "rhand", "RFingers", "RThumb"}
    kept = [n for n in hop.skeleton.joint_names if n not in fingers and n != "Head"]
    a, b, out = tmp_path / "walk.bvh", tmp_path / "hop.bvh", tmp_path / "blend.bvh"
    write_bvh(walk, a)
    write_bvh(restricted(hop, kept), b)
    refused = run_cli("blend", a, b, "-o", out)
    assert refused.exit_code == 65 and not out.exists()
    result = run_cli("blend", a, b, "--common-joints", "-o", out)
    assert result.exit_code == 0, result.stderr
    assert "--common-joints leaves out" in result.stderr and "LFingers" in result.stderr
    blended = read_bvh(out)
    assert blended.skeleton.joint_names == tuple(kept)
    library = mocapshape.blend(a, b, 0.5, common_joints=True).motion
    np.testing.assert_allclose(library.world_positions(), blended.world_positions(), atol=1e-6 * walk.body_height())
    first = mocapshape.blend(a, b, 0.0, common_joints=True).motion
    joints = walk.world_transforms()[0][:, list(map(walk.skeleton.index, kept))]
    np.testing.assert_allclose(first.world_transforms()[0], joints, rtol=0, atol=1e-9 * walk.body_height())
