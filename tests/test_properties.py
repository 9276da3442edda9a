"""Properties of the whole pipeline on the hard cases the strategies reach (tests/strategies.py): clips of 2 to a
dozen frames with held (repeated) frames, frame times from 1e-6 to 10 s, both geometries, on the fixture walk.

The analysis curve is taken at the clips' own frames (``analysis_rate=0``): at the default 60 Hz a dozen frames 10 s
apart are a 6,600-node curve (12 s a pair); the default rate meets both extreme frame times in one fixed case."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mocapshape
from mocapshape import Metric, Motion
from mocapshape.io.bvh import format_bvh
from mocapshape.io.bvh_parse import parse_bvh

from conftest import FIXTURES
from strategies import frame_lists, frame_times

WALK = mocapshape.read(FIXTURES / "cmu_12_01_walk.bvh", warnings=[])[1:121]


def clip(frames: list[int], frame_time: float) -> Motion:
    return Motion(WALK.skeleton, WALK.channel_values[frames], frame_time, "clip")


@settings(max_examples=12, deadline=None)
@given(
    first=frame_lists(WALK.frame_count),
    second=frame_lists(WALK.frame_count),
    times=st.tuples(frame_times, frame_times),
    geometry=st.sampled_from(["directions", "rotations"]),
)
def test_distances_of_short_held_clips_at_any_frame_time(first, second, times, geometry):
    """d(a, a) = 0, d(a, b) = d(b, a) exactly, d_S <= d_P, all finite, whatever the clips' lengths, holds and rates."""
    metric = Metric(geometry=geometry, analysis_rate=0)
    a, b = clip(first, times[0]), clip(second, times[1])
    ab, ba = mocapshape.distance(a, b, metric), mocapshape.distance(b, a, metric)
    assert np.isfinite([ab.distance, ab.unaligned, ab.angle]).all()
    assert ab.distance == ba.distance and ab.unaligned == pytest.approx(ba.unaligned, rel=1e-12, abs=1e-15)
    assert ab.distance <= ab.unaligned + 1e-12
    assert mocapshape.distance(a, a, metric).distance == 0.0


@settings(max_examples=8, deadline=None)
@given(
    frames=frame_lists(WALK.frame_count, max_size=6), frame_time=frame_times, weight=st.sampled_from([0.0, 0.5, 1.0])
)
def test_a_short_held_clip_blended_with_itself_is_itself(frames, frame_time, weight):
    motion = clip(frames, frame_time)
    blended = mocapshape.blend(motion, motion, weight, Metric(geometry="rotations", analysis_rate=0))
    assert np.array_equal(blended.motion.channel_values, motion.channel_values)


def test_the_default_analysis_rate_takes_the_extreme_frame_times():
    """Two frames 10 s apart (1,200 analysis nodes) against three 1 microsecond apart (one node interval)."""
    slow, fast = clip([0, 40], 10.0), clip([3, 3, 4], 1e-6)
    pair, back = mocapshape.distance(slow, fast), mocapshape.distance(fast, slow)
    assert np.isfinite(pair.distance) and pair.distance == back.distance <= pair.unaligned + 1e-12
    assert mocapshape.distance(slow, slow).distance == 0.0 and mocapshape.distance(fast, fast).distance == 0.0


@settings(max_examples=20, deadline=None)
@given(frames=frame_lists(WALK.frame_count, max_size=4), frame_time=frame_times)
def test_any_bounded_frame_time_is_written_and_read_back_exactly(frames, frame_time):
    motion = clip(frames, frame_time)
    again = parse_bvh(format_bvh(motion))
    assert again.frame_time == frame_time and np.array_equal(again.channel_values, motion.channel_values)
