"""Shared test helpers: where the fixtures and the real-file corpus are, and a tiny valid BVH text."""

from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from mocapshape.cli import cli

# Test modules live in package folders (tests/io, tests/model, ...): build paths from these, not from their __file__.
TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
FIXTURES = ROOT / "data" / "fixtures"
SHARED_BVH = ROOT.parent / "shared" / "bvh"
TEST_DATA = TESTS / "data"
BLENDER_REFERENCES = TEST_DATA / "blender"
CONTACT_REFERENCES = TEST_DATA / "contacts"

# a script that runs inside Blender (imports bpy), not a test module
collect_ignore = ["blender_readback.py"]

SHARED_FILES = sorted(SHARED_BVH.glob("*/*.bvh")) if SHARED_BVH.is_dir() else []
FIXTURE_FILES = sorted(FIXTURES.glob("*.bvh"))


def run_cli(*args) -> Result:
    """Run ``mocapshape ARGS`` in-process (click's CliRunner); stdout and stderr are kept apart."""
    return CliRunner().invoke(cli, [str(a) for a in args])


def shared(relative: str) -> Path:
    """A file of the real-file corpus ../shared/bvh/, or skip the test where that folder is absent."""
    path = SHARED_BVH / relative
    if not path.is_file():
        pytest.skip(f"real-file corpus not present ({path}); it exists beside the repo in CI")
    return path


@pytest.fixture(scope="session")
def bandai2_matrix():
    """The 100 Bandai-Namco-2 clips of ../shared/bvh/bandai2_classes, labelled by class, and their full distance
    matrix under the default metric: (entries, DistanceMatrix), computed once per session for the tests that
    check 1-NN accuracy, the lower bounds and nearest-neighbour search against it."""
    from mocapshape.batch import collect_inputs, distance_matrix

    folder = shared("bandai2_classes/LICENSE").parent
    entries = collect_inputs([str(folder)], label_pattern="dataset-2_([^_]+)_")
    return entries, distance_matrix(entries, jobs=2)


def corpus_files():
    """Parametrize over every real file, or one skipped case where the corpus is absent."""
    if SHARED_FILES:
        return [pytest.param(p, id=f"{p.parent.name}/{p.name}") for p in SHARED_FILES]
    return [pytest.param(None, marks=pytest.mark.skip(reason=f"real-file corpus {SHARED_BVH} not present"))]


# Two joints and an End Site; line numbers matter to the malformed-input tests.
TINY_BVH = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
1 90 0 10 0 0 5 0 0
2 90 0 20 0 0 10 0 0
"""


def deep_chain(depth: int) -> str:
    """BVH text of a chain of ``depth`` joints (each 1 unit above its parent) and two frames (all 0, then all 1)."""
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0", "CHANNELS 6 Xposition Yposition Zposition Zrotation "
             "Xrotation Yrotation"]  # fmt: skip
    for k in range(1, depth):
        lines += [f"JOINT J{k}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * depth
    channels = 6 + 3 * (depth - 1)
    lines += ["MOTION", "Frames: 2", "Frame Time: 0.0333333", " ".join(["0"] * channels), " ".join(["1"] * channels)]
    return "\n".join(lines) + "\n"
