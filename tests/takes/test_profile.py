"""The distance profile (mocapshape.elastic.profile): the open-begin, open-end DP of a query along a take, in
linear memory, against the full-table DP with free ends, and its heading relaxation as a lower bound."""

import numpy as np
import pytest

from mocapshape.elastic import Ends, elastic_distance
from mocapshape.elastic.profile import distance_profile
from mocapshape.geometry.heading import rotate
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.prepared import prepare

from conftest import FIXTURES


@pytest.fixture(scope="module")
def walk():
    return prepare(read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:])


def query_of(take: np.ndarray, first: int, last: int, noise: float = 0.0) -> np.ndarray:
    """The take's nodes first..last as a curve of its own on [0, 1], with a little noise."""
    piece = take[first : last + 1] * np.sqrt((last - first) / (len(take) - 1))
    return piece + noise * np.random.default_rng(3).normal(size=piece.shape)


@pytest.mark.parametrize("max_step", [1, 3, 7])
def test_the_profile_is_the_free_ends_dp_at_every_end(walk, max_step):
    """P(e) equals the full table's optimum with a free start on the take's axis and the end fixed at e (the take
    cut at e, reparametrized onto [0, 1]); its least value equals the window DP's, at the same window."""
    take, diagonal = walk.q, walk.diagonal
    n = len(take) - 1
    query = query_of(take, 100, 180, noise=0.05)
    profile, starts = distance_profile(query, take, diagonal, max_step=max_step)
    window = elastic_distance(take, query, diagonal, max_step=max_step, coarse_to_fine=False, ends=Ends.window(0))
    best = int(np.argmin(profile))
    assert profile[best] == pytest.approx(window.distance**2, rel=1e-9)
    assert (starts[best], best) == tuple(round(x * n) for x in window.warp.window(0))
    for end in (120, 200, 255):
        cut = take[: end + 1] * np.sqrt(end / n)
        ends = Ends((True, False), (False, False))
        found = elastic_distance(cut, query, diagonal, max_step=max_step, coarse_to_fine=False, ends=ends)
        assert profile[end] == pytest.approx(found.distance**2, rel=1e-9, abs=1e-12)
        assert starts[end] == round(found.warp.window(0)[0] * end)


def test_the_chunks_do_not_change_the_profile(walk):
    """The take is streamed in chunks of rows; any chunk size gives the same numbers."""
    query = query_of(walk.q, 40, 110)
    whole = distance_profile(query, walk.q, walk.diagonal, chunk=100_000)
    for chunk in (1, 7, 64):
        profile, starts = distance_profile(query, walk.q, walk.diagonal, chunk=chunk)
        assert np.array_equal(starts, whole[1]) and np.allclose(profile, whole[0], rtol=1e-12, atol=1e-12)


def test_the_heading_relaxation_is_a_lower_bound_at_every_turn(walk):
    """With each Gram entry at its best turn, the profile is at most the profile of the take turned by any angle,
    at every end; and a turned copy of a window is found at the same place at about the same cost."""
    heading = walk.configuration.heading
    planes = heading.planes()
    query = query_of(walk.q, 150, 240, noise=0.03)
    relaxed, starts = distance_profile(query, walk.q, walk.diagonal, relax=planes)
    for angle in np.linspace(-np.pi, np.pi, 9):
        turned = distance_profile(rotate(query, heading, angle), walk.q, walk.diagonal)[0]
        assert np.all(relaxed <= turned + 1e-9)
    spun = distance_profile(rotate(query, heading, 2.0), walk.q, walk.diagonal, relax=planes)
    assert int(np.argmin(spun[0])) == int(np.argmin(relaxed)) == pytest.approx(240, abs=2)
    assert starts[int(np.argmin(relaxed))] == pytest.approx(150, abs=2)


def test_short_inputs_are_refused():
    with pytest.raises(ValueError, match="two nodes"):
        distance_profile(np.zeros((1, 3)), np.zeros((5, 3)), np.ones(3))
