"""Landmark-pinned warps: exact pins, footstrikes mapped onto their partners, landmark files and their errors."""

import json

import numpy as np
import pytest

from mocapshape import Metric, align, distance
from mocapshape.errors import InputNotFoundError, MotionDataError
from mocapshape.feet.contacts import detect_contacts
from mocapshape.feet.landmarks import checked_landmarks, contact_landmarks, read_landmarks
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.comparison import compare_srvs

from conftest import FIXTURES, run_cli, shared


def test_the_warp_passes_exactly_through_landmarks_between_grid_nodes():
    rng = np.random.default_rng(1)
    q0, q1 = rng.normal(size=(61, 6)), rng.normal(size=(83, 6))
    marks = [(0.1234, 0.3011), (0.5, 0.47), (0.77, 0.9)]  # no point of either grid
    for metric in (Metric(heading="fixed"), Metric(heading="fixed", coarse_to_fine=False)):
        result = compare_srvs(q0, q1, np.ones(6), metric, landmarks=marks, both_directions=True)
        for warp, (a, b) in [(result.forward.warp, m) for m in marks] + [
            (result.backward.warp, m[::-1]) for m in marks
        ]:  # a knot of the path, which may be a vertical piece's end
            assert np.min(np.abs(warp.t - a) + np.abs(warp.phi - b)) < 1e-12
        assert np.all(np.diff(result.forward.warp.t) >= 0) and np.all(np.diff(result.forward.warp.phi) >= 0)
    free = compare_srvs(q0, q1, np.ones(6), Metric(heading="fixed"))
    assert result.distance >= free.distance - 1e-12  # pinning can only cost


@pytest.mark.parametrize(
    "first, second, skip",
    [
        ("bandai1/dataset-1_walk_normal_001.bvh", "bandai1/dataset-1_walk_happy_001.bvh", 0),
        ("xia_dme/neutral_01_000.bvh", "xia_dme/sexy_01_000.bvh", 0),
        ("cmu_pybvh/cmu_12_01_walk.bvh", "xia_dme/neutral_01_000.bvh", 1),
    ],
    ids=["bandai", "xia", "cmu-xia"],
)
def test_with_footstrike_landmarks_each_footstrike_of_b_lands_on_its_partner_in_a(first, second, skip):
    a, b = read_bvh(shared(first))[skip:], read_bvh(shared(second))
    aligned = align(a, b, landmarks="contacts")
    strikes = [m for m in aligned.landmarks if "footstrike" in m.label]
    assert len(strikes) >= 3
    shown = aligned.frames_of_moving  # the frame of b shown at each frame of a
    for mark in strikes:
        assert abs(shown[int(mark.first)] - mark.second) <= 1.0, mark
    assert max(abs(r) for r in aligned.residuals) < 1e-9
    unpinned = align(a, b)
    assert max(abs(unpinned.frames_of_moving[int(m.first)] - m.second) for m in strikes) > 1.0  # not by itself


def test_contact_pairs_of_unequal_counts_keep_order_and_feet():
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    part = walk[100:400]
    whole, piece = detect_contacts(walk), detect_contacts(part)
    marks = contact_landmarks(whole, piece)
    counts = {
        side: (len(f.footstrikes), len(g.footstrikes)) for f, g in zip(whole.feet, piece.feet) for side in [f.leg.side]
    }
    assert any(a != b for a, b in counts.values())  # unequal counts
    strikes = [m for m in marks if "footstrike" in m.label]
    for side, (a, b) in counts.items():
        assert sum(side in m.label for m in strikes) == min(a, b)
    firsts, seconds = [m.first for m in marks], [m.second for m in marks]
    assert firsts == sorted(firsts) and seconds == sorted(seconds)
    feet = {f.leg.side: set(f.footstrikes.tolist()) | set(f.toe_offs.tolist()) for f in whole.feet}
    assert all(m.first in feet[m.label.split()[0]] for m in marks)


def test_distance_through_landmarks_is_at_least_the_free_distance_and_reports_residuals(tmp_path):
    walk = FIXTURES / "cmu_12_01_walk.bvh"
    a, b = read_bvh(walk)[1:260], read_bvh(walk)[250:520]
    free = distance(a, b)
    pinned = distance(a, b, landmarks=[(51, 280), (201, 400)])  # file frames: frames (50, 30), (200, 150) of a, b
    assert pinned.distance >= free.distance - 1e-9 and len(pinned.residuals) == 2
    assert [(m.first, m.second) for m in pinned.landmarks] == [(50, 30), (200, 150)]
    assert [(m["first"], m["second"]) for m in pinned.to_dict()["landmarks"]] == [(51, 280), (201, 400)]
    assert max(abs(r) for r in pinned.residuals) < 1e-9
    path = tmp_path / "marks.csv"
    path.write_text("first,second\n# file frames\n51,280\n201,400\n")
    result = run_cli("distance", walk, walk, "--frames", "1:", "--landmarks", path, "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert [(m["first"], m["second"]) for m in report["landmarks"]] == [(51, 280), (201, 400)]
    assert all(abs(m["residual_frames"]) < 1e-9 for m in report["landmarks"])
    assert run_cli("distance", walk, walk, walk, "--landmarks", "contacts").exit_code == 2


def test_align_takes_a_landmarks_file_of_file_frames(tmp_path):
    walk = FIXTURES / "cmu_12_01_walk.bvh"
    path = tmp_path / "marks.json"
    path.write_text(json.dumps({"landmarks": [[101, 151], {"first": 300, "second": 320}]}))
    result = run_cli("align", walk, walk, "--frames", "1:", "--landmarks", path, "-o", tmp_path / "a.bvh", "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    shown = report["frames_of_moving"]  # frames of the range: file frame f is index f - 1
    assert shown[100] == pytest.approx(150, abs=1e-9) and shown[299] == pytest.approx(319, abs=1e-9)
    assert [(m["first"], m["second"]) for m in report["landmarks"]] == [(101, 151), (300, 320)]  # file frames
    assert [m["label"] for m in report["landmarks"]] == [f"{path} pair 1", f"{path} pair 2"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("[[1, 2], [3]]", "pair 2 is"),
        ("{not json", "not valid JSON"),
        ('{"pairs": []}', "expected a JSON list"),
        ("1,2\n3,x\n", "first and second must be finite numbers"),
        ("1,2,3\n", "expected two numbers 'first,second'"),
        ("# nothing\n", "no pairs in the landmarks file"),
        ("[[1, NaN]]", "finite numbers"),
    ],
)
def test_bad_landmark_files_are_one_clear_error(tmp_path, text, message):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(MotionDataError, match=message):
        read_landmarks(path)
    result = run_cli(
        "align",
        FIXTURES / "cmu_12_01_walk.bvh",
        FIXTURES / "cmu_12_01_walk.bvh",
        "--landmarks",
        path,
        "-o",
        tmp_path / "o.bvh",
    )
    assert result.exit_code == 65 and len(result.stderr.strip().splitlines()) == 1 and message in result.stderr


def test_landmarks_outside_the_motions_or_crossing_are_refused(tmp_path):
    with pytest.raises(MotionDataError, match="outside the motions"):
        checked_landmarks([(10, 500)], 100, 100)
    with pytest.raises(MotionDataError, match="cross"):
        checked_landmarks([(10, 50), (20, 40)], 100, 100)
    with pytest.raises(InputNotFoundError):
        read_landmarks(tmp_path / "missing.json")
    walk = FIXTURES / "cmu_12_01_walk.bvh"
    path = tmp_path / "cross.csv"
    path.write_text("10,50\n20,40\n")
    assert run_cli("align", walk, walk, "--landmarks", path, "-o", tmp_path / "o.bvh").exit_code == 65
    assert run_cli("align", walk, walk, "--landmarks", tmp_path / "none.csv", "-o", tmp_path / "o.bvh").exit_code == 66
    assert not (tmp_path / "o.bvh").exists()
