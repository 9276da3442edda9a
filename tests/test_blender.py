"""What mocapshape writes, read back by Blender's importer: right frame count, world positions our FK predicts.

Needs a Python with ``bpy`` named by MOCAPSHAPE_BLENDER_PYTHON (``make test-blender`` sets it up); skipped otherwise.
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mocapshape.io.bvh import read_bvh

from conftest import FIXTURES, deep_chain, run_cli, shared

pytestmark = pytest.mark.blender
BLENDER_PYTHON = os.environ.get("MOCAPSHAPE_BLENDER_PYTHON")
READBACK = Path(__file__).with_name("blender_readback.py")


def blender_reads(path: Path, tmp_path: Path) -> dict:
    if not BLENDER_PYTHON:
        pytest.skip("MOCAPSHAPE_BLENDER_PYTHON is not set; run `make test-blender`")
    out = tmp_path / (path.stem + ".blender.json")
    completed = subprocess.run(
        [BLENDER_PYTHON, str(READBACK), str(path), str(out)], capture_output=True, text=True, timeout=600
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    return json.loads(out.read_text())


def assert_blender_agrees(path: Path, tmp_path: Path) -> None:
    motion = read_bvh(path)
    seen = blender_reads(path, tmp_path)
    assert seen["frames"] == motion.frame_count
    assert seen["fps"] == pytest.approx(motion.fps, rel=1e-3)
    columns = [motion.skeleton.index(name) for name in seen["joints"]]
    ours = motion.world_positions()[:, columns]
    np.testing.assert_allclose(
        np.array(seen["positions"]), ours, rtol=0, atol=1e-5 * motion.skeleton.characteristic_length()
    )


def run(*args):
    result = run_cli(*args)
    assert result.exit_code == 0, result.stderr
    return result


def test_blender_reads_converted_fixture(tmp_path):
    out = tmp_path / "walk.bvh"
    run("convert", FIXTURES / "cmu_12_01_walk.bvh", "--frames", "1:", "-o", out)
    assert_blender_agrees(out, tmp_path)


def test_blender_reads_align_output_mixed_orders(tmp_path):
    out = tmp_path / "hop_on_walk.bvh"
    run("align", FIXTURES / "cmu_131_01_walk.bvh", FIXTURES / "cmu_131_03_hop.bvh", "--frames", "1:400", "-o", out)
    assert_blender_agrees(out, tmp_path)


def test_blender_reads_align_output_six_channels_per_joint(tmp_path):
    out = tmp_path / "aligned.bvh"
    run(
        "align",
        shared("bandai1/dataset-1_walk_normal_001.bvh"),
        shared("bandai1/dataset-1_walk_happy_001.bvh"),
        "-o",
        out,
    )
    assert_blender_agrees(out, tmp_path)


def test_blender_reads_blend_output(tmp_path):
    out = tmp_path / "blend_{w}.bvh"
    run(
        "blend",
        shared("xia_dme/neutral_01_000.bvh"),
        shared("xia_dme/angry_13_000.bvh"),
        "-w",
        "0.3",
        "-w",
        "0.7",
        "-o",
        out,
    )
    for weight in ("0.3", "0.7"):
        assert_blender_agrees(tmp_path / f"blend_{weight}.bvh", tmp_path)


def test_blender_reads_close_output(tmp_path):
    out = tmp_path / "loop.bvh"
    run("close", FIXTURES / "cmu_12_01_walk.bvh", "--range", "1:", "-o", out)
    assert_blender_agrees(out, tmp_path)
    out = tmp_path / "cartwheel_loop.bvh"
    run("close", shared("sfu_beeveeh/0007_Cartwheel001.bvh"), "-o", out, "--root", "closed")
    assert_blender_agrees(out, tmp_path)


def test_blender_reads_blend_and_loop_on_bone_directions(tmp_path):
    out = tmp_path / "dir_blend_{w}.bvh"
    jog, cartwheel = shared("sfu_beeveeh/0005_Jogging001.bvh"), shared("sfu_beeveeh/0007_Cartwheel001.bvh")
    run("blend", jog, cartwheel, "--geometry", "directions", "-w", "0.5", "-o", out)
    assert_blender_agrees(tmp_path / "dir_blend_0.5.bvh", tmp_path)
    out = tmp_path / "dir_loop.bvh"
    run("close", shared("bandai1/dataset-1_walk_normal_001.bvh"), "--geometry", "directions", "-o", out)
    assert_blender_agrees(out, tmp_path)


def test_blender_reads_footplant_transition_and_landmark_outputs(tmp_path):
    """Issue 11's outputs: a transition (footplants in its window), a blend on directions with footplants (issue 14:
    a walk into a run), and a retimed motion with landmarks and footplants."""
    walk, run_ = shared("xia_dme/neutral_01_000.bvh"), shared("xia_dme/angry_13_000.bvh")
    out = tmp_path / "transition.bvh"
    run("blend", walk, run_, "--transition", "0.6:0.5", "-o", out)
    assert_blender_agrees(out, tmp_path)
    out = tmp_path / "dir_walk_run.bvh"
    normal, happy = shared("bandai1/dataset-1_walk_normal_001.bvh"), shared("bandai1/dataset-1_run_happy_001.bvh")
    run("blend", normal, happy, "--geometry", "directions", "-w", "0.5", "-o", out)
    assert_blender_agrees(out, tmp_path)
    out = tmp_path / "aligned_feet.bvh"
    run(
        "align",
        normal,
        shared("bandai1/dataset-1_walk_happy_001.bvh"),
        "--landmarks",
        "contacts",
        "--footplants",
        "-o",
        out,
    )
    assert_blender_agrees(out, tmp_path)


def test_blender_reads_convert_utilities_and_concat(tmp_path):
    walk = FIXTURES / "cmu_12_01_walk.bvh"
    for name, options in (
        ("mirrored", ["--mirror"]),
        ("at30", ["--fps", "30"]),
        ("xyz", ["--euler-order", "XYZ"]),
        ("renamed", ["--map", "cmu-max"]),
    ):
        out = tmp_path / f"{name}.bvh"
        run("convert", walk, "--frames", "1:", *options, "-o", out)
        assert_blender_agrees(out, tmp_path)
    out = tmp_path / "joined.bvh"
    run("concat", tmp_path / "at30.bvh", FIXTURES / "cmu_131_01_walk.bvh", "--map", "cmu-mb", "-o", out)
    assert_blender_agrees(out, tmp_path)
    out = tmp_path / "seamed.bvh"
    run("concat", FIXTURES / "cmu_131_01_walk.bvh", FIXTURES / "cmu_131_03_hop.bvh", "--transition", "0.5", "-o", out)
    assert_blender_agrees(out, tmp_path)


def test_blender_reads_a_blend_across_namings(tmp_path):
    out = tmp_path / "mb_max.bvh"
    run(
        "blend",
        shared("cmu_pybvh/cmu_12_01_walk.bvh"),
        shared("cmu131_bvh11/131_01.bvh"),
        "--range",
        "1:400",
        "--map",
        "auto",
        "-o",
        out,
    )
    assert_blender_agrees(out, tmp_path)


def test_blender_reads_a_deep_chain_written_with_capped_indentation(tmp_path):
    """Deeper than MAX_INDENT: joints below it share one indentation and the braces carry the tree."""
    from mocapshape.io.bvh import MAX_INDENT

    source, out = tmp_path / "deep.bvh", tmp_path / "deep_out.bvh"
    source.write_text(deep_chain(MAX_INDENT + 28))
    run("convert", source, "-o", out)
    indents = [len(line) - len(line.lstrip("\t")) for line in out.read_text().splitlines()]
    assert max(indents) == MAX_INDENT + 2  # capped: the End Site's OFFSET of the deepest joint
    assert_blender_agrees(out, tmp_path)
