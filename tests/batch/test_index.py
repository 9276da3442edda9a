"""The persistent index: what a batch would compute, from a file; a mismatched version, metric or a file that is
not an index is one clear error."""

import io
import json

import numpy as np
import pytest

import mocapshape
from mocapshape.batch.classification import nearest_lists
from mocapshape.batch.index import build_index, load_index, query_index
from mocapshape.errors import MotionDataError
from mocapshape.io.bvh import write_bvh
from mocapshape.model.metric import Metric

from conftest import FIXTURES, run_cli


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """Seven clips of CMU subject 131 as files (walks and hops of about 0.8 s), and an eighth held out."""
    folder = tmp_path_factory.mktemp("index")
    walk = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh")
    hop = mocapshape.read(FIXTURES / "cmu_131_03_hop.bvh")
    paths = []
    for kind, motion in (("walk", walk), ("hop", hop)):
        for start in (1, 201, 401, 601):
            path = folder / f"{kind}_{start:03d}.bvh"
            write_bvh(motion[start : start + 100], path)
            paths.append(str(path))
    return folder, paths[:-1], paths[-1]


def test_queries_from_the_index_are_what_a_batch_computes(library, tmp_path):
    _, clips, held_out = library
    labels = ["walk" if "walk" in c else "hop" for c in clips]
    out = tmp_path / "lib.msi"
    built = build_index(clips, out, labels=labels)
    index = load_index(out)
    assert index.names == clips and index.labels == labels and repr(index).startswith("LibraryIndex(7 clips")
    assert all(np.array_equal(a, b) for a, b in zip(index.qs, built.qs)) and json.dumps(index.to_dict())
    found = query_index(index, [held_out, clips[2]], 3)
    matrix = mocapshape.distance_matrix(clips + [held_out, clips[2]])  # the same configuration: the first clip's
    for row, query in zip(found.indices, (7, 8)):
        brute = nearest_lists(list(range(9)), matrix.distance, 9)[query]["neighbours"]
        expected = [n["file"] for n in brute if n["file"] < 7][:3]
        assert row == expected
    assert found.distances[1][0] == 0.0 and found.indices[1][0] == 2  # a clip of the library finds itself
    assert found.distances[0] == [matrix.distance[7, j] for j in found.indices[0]]
    assert found.to_dict()["nearest"][0]["neighbours"][0]["label"] == "hop"


def test_the_command_line_builds_and_queries_and_refuses_mismatches(library, tmp_path):
    _, clips, held_out = library
    out = tmp_path / "lib.msi"
    result = run_cli("index", *clips, "-o", out, "-j", "1", "--label-pattern", "^(walk|hop)_")
    assert result.exit_code == 0, result.stderr
    assert "7 clips indexed" in result.stderr
    result = run_cli("query", out, held_out, "--top", "2", "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["nearest"][0]["neighbours"][0]["label"] == "hop" and len(report["nearest"][0]["neighbours"]) == 2
    assert report["pairs"]["total"] == 7 and report["index"] == str(out)
    result = run_cli("query", out, held_out, "--heading", "free")  # the index's own setting: accepted
    assert result.exit_code == 0, result.stderr
    result = run_cli("query", out, held_out, "--geometry", "rotations")
    assert result.exit_code == 65
    assert result.stderr.strip() == (
        f"Error: {out}: built under another metric (geometry 'directions' there, 'rotations' here); query with "
        "the index's options or rebuild it"
    )
    with np.load(out) as stored:
        arrays = {key: stored[key] for key in stored.files}
    arrays["package"] = np.array("0.0.1")
    old = tmp_path / "old.msi"
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    old.write_bytes(buffer.getvalue())
    result = run_cli("query", old, held_out)
    assert result.exit_code == 65 and len(result.stderr.strip().splitlines()) == 1
    assert "built by mocapshape 0.0.1, this is" in result.stderr and "rebuild it" in result.stderr
    result = run_cli("query", clips[0], held_out)
    assert result.exit_code == 65 and "not a mocapshape index" in result.stderr
    with pytest.raises(MotionDataError, match="another metric"):
        load_index(out, Metric(heading="fixed"))
