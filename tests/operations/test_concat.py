"""concat: clips one after another (the root continued), or with a blended transition at each seam."""

import numpy as np

from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh, write_bvh
from mocapshape.operations import concat

from conftest import FIXTURES, run_cli
from helpers import relisted, rotation_gaps_degrees


def test_concat_with_a_transition_blends_the_seam_and_keeps_both_clips_outside_it(tmp_path):
    """A walk into a hop, --transition 0.5: the walk's own frames up to the overlap (2 x 0.5 s), the hop's own
    rotations after it, and no joint or root step in the seam above the larger input's 99th percentile (measured:
    0.92 and 0.57 of it), where the cut jumps by 38 times it."""
    walk = read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:400]
    hop = read_bvh(FIXTURES / "cmu_131_03_hop.bvh")[1:400]
    a, b, out = tmp_path / "walk.bvh", tmp_path / "hop.bvh", tmp_path / "seam.bvh"
    write_bvh(walk, a)
    write_bvh(relisted(hop), b)
    result = run_cli("concat", a, b, "--transition", "0.5", "-o", out)
    assert result.exit_code == 0, result.stderr
    joined, cut = read_bvh(out), concat.concatenate([read_bvh(a), read_bvh(b)])
    overlap = round(2 * 0.5 / walk.frame_time) + 1
    kept = walk.frame_count - overlap
    assert joined.frame_count < cut.frame_count and joined.skeleton.joint_names == walk.skeleton.joint_names
    assert np.abs(joined.channel_values[:kept] - read_bvh(a).channel_values[:kept]).max() < 1e-9
    after = hop.frame_count - overlap
    assert rotation_gaps_degrees(joined.rotations()[-after:], hop.rotations()[-after:]).max() < 1e-6
    bound = np.maximum(np.percentile(rotation_steps(walk), 99, axis=0), np.percentile(rotation_steps(hop), 99, axis=0))
    seam = slice(kept - 1, joined.frame_count - after + 1)
    assert np.all(rotation_steps(joined)[seam] <= np.maximum(bound, 1e-4))
    assert (rotation_steps(cut)[walk.frame_count - 1] / np.maximum(bound, 1e-4)).max() > 10
    root_bound = max(np.percentile(root_steps(m), 99) for m in (walk, hop))
    assert root_steps(joined)[seam].max() <= 1.05 * root_bound
    too_long = run_cli("concat", a, b, "--transition", "5", "-o", tmp_path / "x.bvh")
    assert too_long.exit_code == 65 and "needs clips longer than that" in too_long.stderr
    too_short = run_cli("concat", a, b, "--transition", "0.001", "-o", tmp_path / "x.bvh")
    assert too_short.exit_code == 2 and "shorter than a frame" in too_short.stderr


def rotation_steps(motion) -> np.ndarray:
    """Per-frame rotation change of every joint, radians, shape (frames - 1, joints)."""
    rotations = motion.rotations()
    return np.linalg.norm(so3.log(rotations[1:] @ np.swapaxes(rotations[:-1], -1, -2)), axis=-1)


def root_steps(motion) -> np.ndarray:
    """Per-frame root displacement, file units, shape (frames - 1,)."""
    return np.linalg.norm(np.diff(motion.world_positions()[:, 0], axis=0), axis=1)


def test_concat_plays_clips_one_after_another_and_continues_the_root(tmp_path):
    walk = read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:]
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    write_bvh(walk[:300], a)
    write_bvh(relisted(walk[300:600]), b)
    out = tmp_path / "ab.bvh"
    result = run_cli("concat", a, b, "-o", out)
    assert result.exit_code == 0, result.stderr
    joined = read_bvh(out)
    assert joined.frame_count == 600 and joined.skeleton.joint_names == walk.skeleton.joint_names
    assert np.array_equal(joined.channel_values[:300], read_bvh(a).channel_values)
    root = joined.world_positions()[:, 0]
    steps = np.linalg.norm(np.diff(root, axis=0), axis=1)
    assert steps[299] <= 1.5 * np.percentile(steps, 99)  # no jump at the seam
    assert rotation_gaps_degrees(joined.rotations()[300:], walk.rotations()[300:600]).max() < 1e-6
    assert run_cli("concat", a, "-o", out).exit_code == 2
