"""Elastic search (mocapshape.takes): distorted windows found where they were cut, pruning that keeps the
matches, the exclusion zone, bad input, local workers and Dask giving this process's result, and the command."""

import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import mocapshape
from mocapshape.batch import backends
from mocapshape.errors import ArgumentError, InputNotFoundError, MotionDataError
from mocapshape.io.bvh import read_bvh
from mocapshape.takes import search

from conftest import FIXTURES, SHARED_BVH, run_cli

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
from search_cases import distorted, takes, windows

WALK = FIXTURES / "cmu_12_01_walk.bvh"


@pytest.fixture(scope="module")
def walk():
    return read_bvh(WALK)[1:]


@pytest.fixture(scope="module")
def query(walk):
    """1.5 s of the walk from 1.2 s, retimed (up to 20 % speed), resampled and turned about the up axis."""
    return distorted(walk, 1.2, 1.5, np.random.default_rng(5))


def test_a_distorted_window_is_found_where_it_was_cut(walk, query):
    other = read_bvh(FIXTURES / "cmu_131_01_walk.bvh")[1:]
    found = search(query, [other, walk], k=3, joint_map="cmu-mb")
    best = found[0]
    assert best.take_index == 1 and best.rank == 1
    assert abs(best.start_seconds - walk.first_frame * walk.frame_time - 1.2) <= 0.1
    assert abs(best.seconds - 1.5) <= 0.15 and best.distance < 0.5 * found[1].distance
    assert [m.rank for m in found] == [1, 2, 3] and all(a.distance <= b.distance for a, b in zip(found, found[1:]))
    assert best.start_frame == pytest.approx(walk.first_frame + 1.2 * walk.fps, abs=0.1 * walk.fps)
    turned = mocapshape.distance(query, walk.frames(best.start_frame - 1, best.stop_frame - 1))
    assert abs(np.degrees(best.angle) - np.degrees(turned.angle)) < 10  # the heading of the window onto the query


def test_matches_do_not_overlap_beyond_the_exclusion_zone(walk, query):
    found = search(query, [walk], k=4)
    allowed = 0.1 * query.duration + 2 * walk.frame_time  # a tenth of the query, frames rounded
    for a in found:
        for b in found:
            if a is not b:
                assert min(a.stop_seconds, b.stop_seconds) - max(a.start_seconds, b.start_seconds) <= allowed
    assert all(0.5 * query.duration - 0.02 <= m.seconds <= 2 * query.duration + 0.02 for m in found)


def test_pruning_gives_the_same_matches(walk, query):
    """The lower bound only skips candidates that cannot be kept (best-first on the bound, and across takes the
    k-th best distance so far): every match, its window, distance and angle, is the same with and without pruning;
    here the hop's candidates are all ruled out by the walk's matches."""
    hop = read_bvh(FIXTURES / "cmu_131_03_hop.bvh")[1:]
    pruned = search(query, [walk, hop], k=2, joint_map="auto")
    full = search(query, [walk, hop], k=2, joint_map="auto", prune=False)
    assert [m.to_dict(warp=True) for m in pruned] == [m.to_dict(warp=True) for m in full]
    assert full.pruned == 0.0 and 0.3 < pruned.pruned < 1.0
    assert pruned.profiles[1].refined == 0 and full.profiles[1].refined == full.profiles[1].candidates


@pytest.fixture(scope="module")
def hop():
    return read_bvh(FIXTURES / "cmu_131_03_hop.bvh")[1:]


def test_local_workers_give_the_matches_and_counts_of_this_process(walk, hop, query):
    """The takes searched at the same time have no thresholds; counted in order afterwards, each cut where the
    takes before it would have stopped it, they give this process's result: the hop is still pruned entirely."""
    here = search(query, [walk, hop], k=2, joint_map="auto")
    workers = search(query, [walk, hop], k=2, joint_map="auto", jobs=2)
    assert workers.to_dict(warp=True) == here.to_dict(warp=True)
    assert here.profiles[1].refined == workers.profiles[1].refined == 0


def test_search_on_an_embedded_dask_cluster_is_the_search_in_this_process(walk, hop, query):
    """scheduler="local": one task per take, the same matches in the same order, distances equal to the bit,
    and the same candidates solved and pruned."""
    pytest.importorskip("distributed")
    here = search(query, [walk, hop], k=2, joint_map="auto")
    dask = search(query, [walk, hop], k=2, joint_map="auto", jobs=2, scheduler="local")
    assert [m.distance for m in dask] == [m.distance for m in here] and len(here) == 2
    assert dask.to_dict(warp=True) == here.to_dict(warp=True)
    assert [(p.candidates, p.refined) for p in dask.profiles] == [(p.candidates, p.refined) for p in here.profiles]


def test_a_missing_take_on_dask_is_reported_as_missing_not_as_an_unreachable_scheduler(walk, query, tmp_path):
    """The take is read on a worker; its InputNotFoundError (an OSError) comes back as it is."""
    pytest.importorskip("distributed")
    with pytest.raises(InputNotFoundError, match="no such file"):
        search(query, [walk, tmp_path / "missing.bvh"], k=1, scheduler="local")


def test_search_command_on_dask_local_prints_the_same_json(tmp_path, walk, query):
    pytest.importorskip("distributed")
    path = tmp_path / "query.bvh"
    mocapshape.write(query, path)
    arguments = ("search", path, WALK, FIXTURES / "cmu_131_03_hop.bvh", "-k", "2", "--map", "auto", "--json")
    here = run_cli(*arguments)
    dask = run_cli(*arguments, "--dask", "local")
    assert here.exit_code == 0 and dask.exit_code == 0, dask.stderr
    assert dask.stdout == here.stdout and len(json.loads(here.stdout)["matches"]) == 2


def test_search_command_takes_one_of_scheduler_and_dask(tmp_path, walk):
    path = tmp_path / "query.bvh"
    mocapshape.write(walk[100:190], path)
    result = run_cli("search", path, WALK, "--scheduler", "tcp://127.0.0.1:9", "--dask", "local")
    assert result.exit_code == 2 and "choose one of --scheduler and --dask" in result.stderr


def test_search_command_without_dask_installed_is_one_clear_error(tmp_path, walk, monkeypatch):
    path = tmp_path / "query.bvh"
    mocapshape.write(walk[100:190], path)
    monkeypatch.setitem(sys.modules, "distributed", None)
    result = run_cli("search", path, WALK, "--dask", "local")
    assert result.exit_code == 1
    assert result.stderr.strip() == "Error: Dask is not installed: pip install 'mocapshape[dask]' (dask[distributed])"


def test_search_command_with_an_unreachable_scheduler_fails_in_one_line_within_the_connect_timeout(
    tmp_path, walk, monkeypatch
):
    """Exit 1 (error), one line, no traceback, once CONNECT_SECONDS (here 2 s) have passed."""
    pytest.importorskip("distributed")
    path = tmp_path / "query.bvh"
    mocapshape.write(walk[100:190], path)
    monkeypatch.setattr(backends, "CONNECT_SECONDS", 2)
    begun = time.perf_counter()
    result = run_cli("search", path, WALK, "--scheduler", "tcp://127.0.0.1:9", "--json")
    seconds = time.perf_counter() - begun
    assert result.exit_code == 1 and result.stdout == ""
    assert result.stderr.startswith("Error: cannot reach the Dask scheduler tcp://127.0.0.1:9: ")
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert seconds < backends.CONNECT_SECONDS + 5


def test_results_are_strict_json_with_one_line_reprs(walk, query):
    found = search(query, [walk], k=2)
    document = found.to_dict(warp=True)
    assert json.dumps(document, allow_nan=False) and document["matches"][0]["warp"]["t"][0] == 0.0
    assert document["settings"]["min_length_seconds"] == pytest.approx(0.5 * query.duration, abs=0.5 / 60)
    for shown in (repr(found), repr(found[0])):
        assert shown.startswith(("Matches(", "Match(")) and len(shown) < 200 and "\n" not in shown
    lines = found.to_csv().splitlines()
    assert lines[0].startswith("query,take,rank,start_frame") and len(lines) == 3


def test_bad_input_is_one_clear_error(walk, query):
    with pytest.raises(ArgumentError, match="k must"):
        search(query, [walk], k=0)
    with pytest.raises(ArgumentError, match="no takes"):
        search(query, [], k=1)
    with pytest.raises(ArgumentError, match="more than max_length"):
        search(query, [walk], min_length="3x", max_length="2x")
    with pytest.raises(ArgumentError, match="min_length"):
        search(query, [walk], min_length=-1.0)
    with pytest.raises(ArgumentError, match="overlap"):
        search(query, [walk], overlap=2.0)
    with pytest.raises(MotionDataError, match="no take is as long as the shortest window"):
        search(query, [walk[:60]], min_length=2.0)
    found = search(query, [walk[:40], walk], k=1)  # 0.33 s: shorter than the shortest window (0.75 s)
    assert len(found) == 1 and found[0].take_index == 1
    assert len(found.skipped) == 1 and "shorter than the shortest window" in found.skipped[0]


def test_search_command(tmp_path, walk, query):
    path = tmp_path / "query.bvh"
    mocapshape.write(query, path)
    result = run_cli("search", path, WALK, "--top", "2")
    assert result.exit_code == 0, result.stderr
    assert "cmu_12_01_walk" in result.stdout and "pruned" in result.stderr
    report = json.loads(run_cli("search", path, WALK, "--top", "2", "--json", "--warp").stdout)
    assert len(report["matches"]) == 2 and "warp" in report["matches"][0]
    out, picture = tmp_path / "matches.csv", tmp_path / "profile.png"
    result = run_cli("search", path, WALK, "-k", "2", "-o", out, "--plot", picture, "--write", tmp_path, "--retime")
    assert result.exit_code == 0, result.stderr
    assert len(out.read_text().splitlines()) == 3 and picture.stat().st_size > 5000
    written = sorted(tmp_path.glob("query_1_cmu_12_01_walk_*.bvh"))
    assert len(written) == 1 and read_bvh(written[0]).frame_count == query.frame_count  # retimed onto the query
    short = tmp_path / "short.bvh"
    mocapshape.write(query[:20], short)
    result = run_cli("search", path, short, WALK, "-k", "1")
    assert result.exit_code == 0 and "warning:" in result.stderr and "skipped" in result.stderr
    for arguments, code in [
        (("--top", "0"), 2),
        (("--min-length", "3x", "--max-length", "2x"), 2),
        (("--min-length", "abc"), 2),
        (("--min-length", "30", "--max-length", "40"), 65),
        (("--retime",), 2),
        (("--write", tmp_path / "missing"), 73),
    ]:
        assert run_cli("search", path, WALK, *arguments).exit_code == code, arguments
    assert run_cli("search", path).exit_code == 2  # no take
    assert run_cli("search", path, short).exit_code == 65  # every take shorter than the shortest window
    assert run_cli("search", path, tmp_path / "missing.bvh").exit_code == 66


@pytest.mark.skipif(not SHARED_BVH.is_dir(), reason="the real-file corpus ../shared/bvh is not present")
def test_distorted_windows_of_long_takes_are_found_where_they_were_cut():
    """The recovery test, small (bench/bench_search.py runs it on 105 windows of five long takes): windows of 1 to
    4 s cut at random places of CMU 01_01 and the Xia clips joined, retimed by a smooth warp (up to 20 % speed),
    resampled to another frame rate and turned about the up axis; the best match starts within 0.1 s of the cut."""
    found = takes(which=("01_01", "xia"))
    cases = windows(found, 8, seed=7)
    hits = 0
    for name, take in found.items():
        group = [case for case in cases if case.take == name]
        matches = search([case.query for case in group], [take], k=1)
        origin = take.first_frame * take.frame_time
        for index, case in enumerate(group):
            best = next(m for m in matches if m.query_index == index)
            hits += abs(best.start_seconds - origin - case.start) <= 0.1
    assert hits == len(cases)


def test_a_take_read_with_a_repair_warns_in_one_line_not_with_pythons_warning(tmp_path):
    # takes given as paths are read inside the library, where no caller collects the reader's notes
    text = WALK.read_text()
    take = tmp_path / "take.bvh"
    take.write_text(text.replace(f"Frames: {read_bvh(WALK).frame_count}", "Frames: 99999", 1))
    query = tmp_path / "query.bvh"
    mocapshape.write(read_bvh(WALK)[100:200], query)
    result = run_cli("search", query, take, "-k", "1", "--json")
    assert result.exit_code == 0, result.stderr
    assert "warning: " in result.stderr and "'Frames: 99999'" in result.stderr
    assert "BvhWarning" not in result.stderr and "bvh.py" not in result.stderr
