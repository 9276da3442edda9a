"""Window matching (``match="window"``): the shorter motion against its best window of the longer one, at least
half the shorter's duration (mocapshape.operations.windows; METHOD.md section 13), and analysis nodes at the
frames' own times (a 30 fps copy of a 120 fps clip is not stretched against it)."""

import numpy as np
import pytest

import mocapshape
from mocapshape.elastic import Ends
from mocapshape.errors import ArgumentError
from mocapshape.model.editing import resample
from mocapshape.model.metric import Metric
from mocapshape.operations.comparison import compare_srvs
from mocapshape.operations.windows import compare_matched, uses_window

from conftest import FIXTURES, shared

WALK = FIXTURES / "cmu_131_01_walk.bvh"


def test_auto_uses_the_window_beyond_the_ratio_and_refuses_unknown_matches():
    assert uses_window("auto", (1.0, 1.6)) and uses_window("auto", (1.6, 1.0))
    assert not uses_window("auto", (1.0, 1.4)) and not uses_window("whole", (1.0, 9.0))
    assert uses_window("window", (1.0, 1.0))
    with pytest.raises(ArgumentError):
        uses_window("best", (1.0, 1.0))


def test_a_segment_is_found_where_it_was_cut_from():
    walk = mocapshape.read(WALK)[1:]
    cut = walk[300:420]
    result = mocapshape.distance(cut, walk, match="window")
    window = result.window
    assert window is not None and window.axis == 1 and not window.searched
    start, stop = window.seconds
    assert abs(start - 300 * walk.frame_time) < 0.1 and abs(stop - 419 * walk.frame_time) < 0.1
    first, last = window.frames()
    assert abs(first - 300) < 12 and abs(last - 419) < 12
    assert result.distance < mocapshape.distance(cut, walk).distance
    assert result.window.to_dict(offset=1)["start_frame"] == pytest.approx(first + 1)
    # either order: the window is on the longer motion's axis, and the distance is symmetric
    swapped = mocapshape.distance(walk, cut, match="window")
    assert swapped.window is not None and swapped.window.axis == 0
    assert swapped.window.seconds == pytest.approx(window.seconds, abs=0.05)
    assert swapped.distance == pytest.approx(result.distance, rel=0.02)
    assert result.backward == pytest.approx(result.distance, rel=0.02)


def test_the_minimum_window_is_enforced_and_never_cheaper_than_the_free_one():
    """A nearly still query finds a tiny free window (little motion is cheap); the searched windows keep half
    the query's duration."""
    rng = np.random.default_rng(3)
    dimension = 6
    diagonal = np.ones(dimension)
    metric = Metric(heading="fixed")
    q_short = 0.05 * rng.standard_normal((31, dimension))
    q_long = rng.standard_normal((121, dimension))
    free = compare_srvs(q_short, q_long, diagonal, metric, ends=Ends.window(1))
    low, high = free.forward.warp.window(1)
    spans = (1.0, 4.0)
    assert (high - low) * spans[1] < 0.5 * spans[0]  # the free window is shorter than the minimum
    comparison, window = compare_matched(q_short, q_long, diagonal, metric, match="window", spans=spans)
    assert window is not None and window.searched and window.axis == 1
    assert (window.stop - window.start) * spans[1] >= 0.5 * spans[0] - 1e-9
    assert comparison.distance >= free.distance - 1e-12
    assert comparison.forward.warp.window(1) == pytest.approx((window.start, window.stop))
    # the search is as good as trying every start of a minimum-length window
    length = round((window.stop - window.start) * 120)
    every = [
        compare_srvs(q_short, q_long[s : s + length + 1] * np.sqrt(length / 120), diagonal, metric).distance
        for s in range(0, 121 - length)
    ]
    assert comparison.distance <= min(every) * 1.05


def test_window_matching_needs_alignment_and_refuses_landmarks():
    walk = mocapshape.read(WALK)[1:300]
    with pytest.raises(ArgumentError):
        mocapshape.distance(walk[:100], walk, Metric(align=False), match="window")
    with pytest.raises(ArgumentError):
        mocapshape.distance(walk[:100], walk, match="window", landmarks=[(10, 10)])


def _one_cycle(motion):
    """Footstrike to the next footstrike of the same foot: the second such cycle (the first if only one)."""
    cycles = []
    for foot in mocapshape.detect_contacts(motion).feet:
        strikes = sorted(int(s) for s in foot.footstrikes)
        cycles += list(zip(strikes[:-1], strikes[1:]))
    cycles.sort()
    assert cycles, motion.source
    return cycles[1] if len(cycles) > 1 else cycles[0]


STYLES = ("normal", "angry", "happy", "sad", "old", "tired")
BANDAI = [(f"bandai1/dataset-1_{c}_{s}_001.bvh", c) for c in ("walk", "run") for s in STYLES]
XIA = [
    ("xia_dme/neutral_01_000.bvh", "walk"),
    ("xia_dme/sexy_01_000.bvh", "walk"),
    ("xia_dme/strutting_01_000.bvh", "walk"),
    ("xia_dme/angry_13_000.bvh", "run"),
    ("xia_dme/old_13_000.bvh", "run"),
    ("xia_dme/depressed_13_000.bvh", "run"),
    ("cmu_pybvh/cmu_12_01_walk.bvh", "walk"),
]


def _read(name):
    motion = mocapshape.read(shared(name))
    return motion[1:] if name.startswith("cmu_pybvh") else motion  # frame 0 of cgspeed MB files is a T-pose


@pytest.mark.parametrize(
    "source, library",
    [
        ("bandai1/dataset-1_walk_normal_001.bvh", BANDAI),
        ("xia_dme/neutral_01_000.bvh", XIA),
        ("cmu_pybvh/cmu_12_01_walk.bvh", XIA),
    ],
)
def test_one_gait_cycle_is_nearest_a_walk_and_found_in_its_source(source, library):
    motion = _read(source)
    first, last = _one_cycle(motion)
    cut = motion[first : last + 1]
    own = mocapshape.distance(cut, motion, match="window")
    assert own.window is not None and own.window.axis == 1
    assert abs(own.window.seconds[0] - first * motion.frame_time) <= 0.1
    assert abs(own.window.seconds[1] - last * motion.frame_time) <= 0.1
    distances = sorted(
        (mocapshape.distance(cut, _read(name), match="window").distance, label)
        for name, label in library
        if name != source
    )
    assert distances[0][1] == "walk", distances


@pytest.mark.parametrize(
    "name, other, skip",
    [
        ("xia_dme/sexy_01_000.bvh", "xia_dme/strutting_01_000.bvh", 0),
        ("xia_dme/strutting_01_000.bvh", "xia_dme/neutral_01_000.bvh", 0),
        ("xia_dme/old_13_000.bvh", "xia_dme/depressed_13_000.bvh", 0),
    ],
)
def test_a_30_fps_copy_is_near_its_120_fps_clip(name, other, skip):
    """Nodes at the frames' own times: a 30 fps copy ending within one analysis interval of the clip (whose last
    frame is earlier) is within 3% of the distance to another clip of its class."""
    clip = mocapshape.read(shared(name))[skip:]
    copy = resample(clip, 30.0)
    across = mocapshape.distance(clip, mocapshape.read(shared(other))).distance
    ratio = mocapshape.distance(clip, copy).distance / across
    assert ratio <= 0.03, ratio


def test_the_batch_matches_by_window_when_asked_and_logs_the_windows(tmp_path):
    walk = mocapshape.read(WALK)[1:]
    clips = [walk[300:420], walk[:700], walk[100:650]]
    whole = mocapshape.distance_matrix(clips)
    assert whole.match == "whole" and not whole.windows
    log = tmp_path / "pairs.jsonl"
    matrix = mocapshape.distance_matrix(clips, match="auto", jsonl=str(log))
    # durations 1.0, 5.8 and 4.6 s: the cut against each is a window; 5.8 / 4.6 < 1.5 is whole
    assert set(matrix.windows) == {(0, 1), (0, 2)}
    start, _ = matrix.windows[(0, 1)].seconds
    assert abs(start - 300 * walk.frame_time) < 0.1
    assert matrix.distance[0, 1] < whole.distance[0, 1]
    assert matrix.distance[1, 2] == pytest.approx(whole.distance[1, 2])
    report = matrix.to_dict()
    assert report["match"]["mode"] == "auto" and [(w["i"], w["j"]) for w in report["windows"]] == [(0, 1), (0, 2)]
    resumed = mocapshape.distance_matrix(clips, match="auto", jsonl=str(log), resume=True)
    assert resumed.windows[(0, 1)].seconds == pytest.approx(matrix.windows[(0, 1)].seconds)
    with pytest.raises(ArgumentError):
        mocapshape.distance_matrix(clips, match="best")


def test_cli_distance_and_align_report_the_window_in_file_frames(tmp_path):
    import json

    from conftest import run_cli

    walk = mocapshape.read(WALK)
    cut = tmp_path / "cut.bvh"
    mocapshape.write(walk[301:421], cut)
    result = run_cli("distance", cut, WALK, "--match", "window", "--json")
    assert result.exit_code == 0, result.stderr
    (window,) = json.loads(result.stdout)["windows"]
    assert window["motion"] == "second" and abs(window["start_frame"] - 301) < 12
    assert abs(window["start_seconds"] - 301 * walk.frame_time) < 0.1
    table = run_cli("distance", cut, WALK, "--match", "window")
    assert table.exit_code == 0 and "windows" in table.stdout
    out = tmp_path / "aligned.bvh"
    result = run_cli("align", cut, WALK, "--match", "window", "-o", out, "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert mocapshape.read(out).frame_count == 120 and abs(report["window"]["start_frame"] - 301) < 12
    # the reference is the longer: the output stands on its frames inside the window
    result = run_cli("align", WALK, cut, "--match", "window", "-o", out, "--json", "--force")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    frames = report["output_reference_frames"]
    assert report["window"]["motion"] == "first" and abs(frames[0] - 301) < 12 and abs(frames[-1] - 420) < 12
    assert mocapshape.read(out).frame_count == len(frames)
    assert run_cli("distance", cut, WALK, "--match", "window", "--landmarks", "contacts").exit_code == 2


@pytest.mark.parametrize(
    "name, other",
    [
        ("xia_dme/neutral_01_000.bvh", "xia_dme/sexy_01_000.bvh"),
        ("xia_dme/angry_13_000.bvh", "xia_dme/old_13_000.bvh"),
    ],
)
def test_a_30_fps_copy_that_ends_earlier_is_near_its_clip_by_window(name, other):
    """A copy whose last frame is a whole analysis interval or more before the clip's lacks that end; matched by
    window it is within 3% of the distance to another clip of its class."""
    clip = mocapshape.read(shared(name))
    copy = resample(clip, 30.0)
    across = mocapshape.distance(clip, mocapshape.read(shared(other))).distance
    assert mocapshape.distance(clip, copy, match="window").distance <= 0.03 * across
