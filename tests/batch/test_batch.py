"""Batch distance reports: inputs, backends giving identical bytes, resumable runs, labels, bad files, cache."""

import json
import sys

import numpy as np
import pytest

from mocapshape.batch import Entry, collect_inputs, distance_matrix, nearest_lists, nearest_neighbour_summary
from mocapshape.io.bvh import read_bvh, write_bvh

from conftest import FIXTURES, TINY_BVH, run_cli, shared


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """Eight short clips of one skeleton in a folder: four walk windows and four hop windows."""
    folder = tmp_path_factory.mktemp("library")
    for name, source in (("walk", "cmu_131_01_walk.bvh"), ("hop", "cmu_131_03_hop.bvh")):
        motion = read_bvh(FIXTURES / source)
        for k in range(4):
            start = 100 + 150 * k
            write_bvh(motion.frames(start, start + 120), folder / f"{name}_{k}.bvh")
    return folder


def report_bytes(library, tmp_path, *extra):
    out = tmp_path / f"report{len(list(tmp_path.iterdir()))}.json"
    result = run_cli("distance", library, "--label-pattern", r"^([a-z]+)_", "-o", out, "-q", *extra)
    assert result.exit_code == 0, result.stderr
    return out.read_bytes()


def test_same_report_bytes_from_one_worker_two_workers_and_a_dask_cluster(library, tmp_path):
    one = report_bytes(library, tmp_path, "-j", "1")
    assert report_bytes(library, tmp_path, "-j", "2") == one
    pytest.importorskip("distributed")
    assert report_bytes(library, tmp_path, "-j", "2", "--dask", "local") == one
    report = json.loads(one)
    assert len(report["files"]) == 8 and report["labels"] == ["hop"] * 4 + ["walk"] * 4


def test_interrupted_run_resumed_gives_the_same_report(library, tmp_path):
    log = tmp_path / "pairs.jsonl"
    whole = report_bytes(library, tmp_path, "-j", "1", "--jsonl", log)
    lines = log.read_text().splitlines()
    assert len(lines) == 1 + 28  # header and one line per pair
    # what an interrupted run leaves: the header, some pairs and half a line
    log.write_text("\n".join(lines[:11]) + "\n" + lines[11][: len(lines[11]) // 2])
    resumed = report_bytes(library, tmp_path, "-j", "2", "--jsonl", log, "--resume")
    assert resumed == whole
    done = [json.loads(line) for line in log.read_text().splitlines()[1:] if line.strip().endswith("}")]
    assert len({(row["i"], row["j"]) for row in done}) == 28


def test_resume_refuses_a_log_of_other_settings(library, tmp_path):
    log = tmp_path / "pairs.jsonl"
    report_bytes(library, tmp_path, "--jsonl", log, "--max-step", "5")
    result = run_cli("distance", library, "--jsonl", log, "--resume", "-q", "--json")
    assert result.exit_code == 65 and "cannot resume" in result.stderr


def test_one_nearest_neighbour_accuracy_and_confusion_on_a_known_case():
    matrix = np.array([[0, 1, 5, 5], [1, 0, 0.5, 5], [5, 0.5, 0, 1], [5, 5, 1, 0]], float)
    summary = nearest_neighbour_summary(matrix, ["a", "a", "b", "b"])
    # 0 -> 1 (a, right), 1 -> 2 (b, wrong), 2 -> 1 (a, wrong), 3 -> 2 (b, right)
    assert summary["accuracy"] == 0.5
    assert summary["classes"] == ["a", "b"] and summary["confusion"] == [[1, 1], [1, 1]]
    assert summary["per_class"] == {"a": 0.5, "b": 0.5}


def test_labels_separate_walks_from_waves(tmp_path):
    """Three walks and three two-handed waves of the Bandai-Namco set: 1-NN gets every one right."""
    names = [
        "walk_active_003",
        "walk_normal_022",
        "walk_feminine_009",
        "wave-both-hands_active_005",
        "wave-both-hands_elderly_013",
        "wave-both-hands_youthful_019",
    ]
    files = [shared(f"bandai2_classes/dataset-2_{name}.bvh") for name in names]
    out, near = tmp_path / "report.json", tmp_path / "nearest.json"
    result = run_cli("distance", *files, "--label-pattern", "dataset-2_([^_]+)_", "-o", out, "-q")
    assert result.exit_code == 0, result.stderr
    report = json.loads(out.read_text())
    elastic = report["classification"]["elastic"]
    assert elastic["classes"] == ["walk", "wave-both-hands"]
    assert elastic["accuracy"] == 1.0 and elastic["confusion"] == [[3, 0], [0, 3]]
    result = run_cli("distance", *files, "--label-pattern", "dataset-2_([^_]+)_", "--nearest", "2", "-o", near, "-q")
    assert result.exit_code == 0, result.stderr
    neighbours = json.loads(near.read_text())  # found by bounds, without the matrix: the matrix's nearest
    brute = nearest_lists(report["files"], np.array(report["distance"]), 2)
    assert [[(n["file"], n["distance"]) for n in item["neighbours"]] for item in neighbours["nearest"]] == [
        [(n["file"], n["distance"]) for n in item["neighbours"]] for item in brute
    ]
    assert neighbours["classification"]["elastic"] == elastic
    assert neighbours["pairs"]["total"] == 15 and 1 <= neighbours["pairs"]["computed"] <= 15


def test_bad_files_fail_before_any_work_or_are_skipped_by_name(library, tmp_path):
    bad = tmp_path / "broken.bvh"
    bad.write_text(TINY_BVH.replace("1 90 0 10 0 0 5 0 0", "1 90"))
    other = tmp_path / "other_skeleton.bvh"
    other.write_text(TINY_BVH)
    log, out = tmp_path / "pairs.jsonl", tmp_path / "report.json"
    result = run_cli("distance", library, bad, other, "--jsonl", log, "-o", out, "-q")
    assert result.exit_code == 65
    assert f"{bad}:20:" in result.stderr and f"{other}: its joints do not match" in result.stderr
    assert not log.exists() and not out.exists()
    result = run_cli("distance", library, bad, other, "--skip-bad", "-o", out, "-q")
    assert result.exit_code == 0
    report = json.loads(out.read_text())
    assert [s["file"] for s in report["skipped"]] == [str(bad), str(other)]
    assert len(report["files"]) == 8
    assert f"skipped: {bad}:20:" in result.stderr


def test_inputs_from_folders_globs_and_a_labelled_list(library, tmp_path):
    listing = tmp_path / "list.txt"
    listing.write_text(f"# path, label\n{library / 'walk_0.bvh'}\tslow\n{library / 'hop_1.bvh'},bouncy\n")
    entries = collect_inputs([str(library / "walk_*.bvh")], listing)
    assert [e.path for e in entries[:4]] == [str(library / f"walk_{k}.bvh") for k in range(4)]
    assert entries[0].label == "slow" and entries[-1] == Entry(str(library / "hop_1.bvh"), "bouncy")
    assert len(collect_inputs([str(library)])) == 8
    assert run_cli("distance", str(tmp_path / "none_*.bvh")).exit_code == 66


def test_reference_against_many_and_cache_reuse(library, tmp_path):
    cache = tmp_path / "cache"
    entries = [Entry(str(p)) for p in sorted(library.glob("*.bvh"))]
    first = distance_matrix(entries[1:], reference=entries[0], cache_dir=cache).to_dict()
    assert first["reference"] == entries[0].path and len(first["distance"]) == 7
    assert len(list(cache.glob("*.npz"))) == 8
    again = distance_matrix(entries[1:], reference=entries[0], cache_dir=cache).to_dict()
    assert again == first
    full = distance_matrix(entries)
    np.testing.assert_allclose(first["distance"], full.distance[0, 1:], rtol=1e-12)


def test_dask_missing_gives_one_clear_error(library, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    result = run_cli("distance", library, "--dask", "local", "-q", "--json")
    assert result.exit_code == 1
    assert result.stderr.strip() == "Error: Dask is not installed: pip install 'mocapshape[dask]' (dask[distributed])"


def test_an_existing_dask_cluster_by_scheduler_address(library, tmp_path):
    distributed = pytest.importorskip("distributed")
    one = report_bytes(library, tmp_path, "-j", "1")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert report_bytes(library, tmp_path, "--scheduler", cluster.scheduler_address) == one
    result = run_cli("distance", library, "--scheduler", "tcp://127.0.0.1:9", "-q", "--json")
    assert result.exit_code == 1 and "cannot reach the Dask scheduler" in result.stderr


@pytest.mark.slow
def test_distance_matrix_with_sklearn_knn_reproduces_the_cli_accuracy_on_bandai2(tmp_path):
    """scikit-learn's 1-NN on the library's matrix gives the leave-one-out accuracy the CLI reports."""
    sklearn = pytest.importorskip("sklearn")
    from sklearn.model_selection import LeaveOneOut, cross_val_predict
    from sklearn.neighbors import KNeighborsClassifier

    folder = shared("bandai2_classes/dataset-2_walk_normal_022.bvh").parent
    log, out = tmp_path / "pairs.jsonl", tmp_path / "report.json"
    pattern = "dataset-2_([^_]+)_"
    result = run_cli("distance", folder, "--label-pattern", pattern, "-j", "2", "--jsonl", log, "-o", out, "-q")
    assert result.exit_code == 0, result.stderr
    cli_accuracy = json.loads(out.read_text())["classification"]["elastic"]["accuracy"]
    entries = collect_inputs([str(folder)], label_pattern=pattern)
    matrix = distance_matrix(entries, jsonl=str(log), resume=True)  # the CLI's pairs, no recomputation
    assert matrix.distance.shape == (100, 100) and len(set(matrix.labels)) == 10
    knn = KNeighborsClassifier(n_neighbors=1, metric="precomputed")
    predicted = cross_val_predict(knn, matrix.distance, matrix.labels, cv=LeaveOneOut())
    accuracy = np.mean(np.array(predicted) == np.array(matrix.labels))
    assert sklearn is not None and accuracy == pytest.approx(cli_accuracy, abs=1e-12)
