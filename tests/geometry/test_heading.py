"""The free heading is a global minimum over the turn about the up axis (METHOD.md section 11).

Free <= fixed (angle 0 is among the candidates), the coarse-to-fine DP within 1 % of the full table under the same
search, d(a, b) = d(b, a) to 1e-9 (each pair is solved in one canonical order), on the fixtures and on real pairs.
"""

import itertools

import numpy as np
import pytest

import mocapshape
from mocapshape import Metric, elastic
from mocapshape.geometry import heading
from mocapshape.model.configuration import Configuration
from mocapshape.operations.comparison import compare_srvs
from mocapshape.operations.prepared import configuration_for, prepare

from conftest import FIXTURES, SHARED_BVH

FREE, FIXED, EXACT = Metric(), Metric(heading="fixed"), Metric(coarse_to_fine=False)


def prepared_group(motions: list) -> tuple[list, Configuration]:
    configuration = configuration_for(motions[0], FREE)
    return [prepare(m, configuration=configuration) for m in motions], configuration


def check_pairs(prepared: list, configuration: Configuration) -> tuple[int, float, float, float]:
    """(pairs, worst free - fixed, worst |ctf / exact - 1|, worst |d(a, b) - d(b, a)|) over all pairs."""
    diagonal, turn = configuration.diagonal, configuration.heading
    above, off, asymmetry, pairs = -np.inf, 0.0, 0.0, 0
    for a, b in itertools.combinations(prepared, 2):

        def d(x, y, metric):
            return compare_srvs(x.q, y.q, diagonal, metric, heading=turn, anchors=(x.anchors, y.anchors)).distance

        free = d(a, b, FREE)
        above = max(above, free - d(a, b, FIXED))
        off = max(off, abs(free / d(a, b, EXACT) - 1))
        asymmetry = max(asymmetry, abs(free - d(b, a, FREE)))
        pairs += 1
    return pairs, above, off, asymmetry


def fixture_windows() -> list:
    walk = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh", warnings=[])
    hop = mocapshape.read(FIXTURES / "cmu_131_03_hop.bvh", warnings=[])
    return [walk[1:361], walk[361:661], hop[1:361], hop[400:700]]


def test_free_is_at_most_fixed_symmetric_and_near_exact_on_the_fixtures(monkeypatch):
    """With coarse-to-fine forced on every table it can split, so that the two directions could differ."""
    monkeypatch.setattr(elastic, "FULL_TABLE_CELLS", 0)
    pairs, above, off, asymmetry = check_pairs(*prepared_group(fixture_windows()))
    assert pairs == 6 and above <= 1e-9 and off <= 0.01 and asymmetry <= 1e-9


def test_the_search_finds_a_half_turn_that_one_start_misses():
    """A motion turned by 180 degrees is at distance 0 whatever the start: the grid holds the basin."""
    walk = fixture_windows()[0]
    prepared, configuration = prepared_group([walk])
    q, turn = prepared[0].q, configuration.heading
    turned = heading.rotate(q, turn, np.pi)
    result = compare_srvs(q, turned, configuration.diagonal, FREE, heading=turn)
    fixed = compare_srvs(q, turned, configuration.diagonal, FIXED, heading=turn)
    assert result.distance <= 1e-6 * fixed.distance
    assert abs(abs(result.angle) - np.pi) < 1e-6


def test_the_reversed_pair_reports_the_inverse_warp_and_the_opposite_angle():
    prepared, configuration = prepared_group(fixture_windows()[:2])
    a, b = prepared
    diagonal, turn = configuration.diagonal, configuration.heading
    ab = compare_srvs(a.q, b.q, diagonal, FREE, heading=turn, anchors=(a.anchors, b.anchors))
    ba = compare_srvs(b.q, a.q, diagonal, FREE, heading=turn, anchors=(b.anchors, a.anchors))
    assert ab.distance == pytest.approx(ba.distance, rel=1e-12)
    assert ab.angle == pytest.approx(-ba.angle, abs=1e-12)
    np.testing.assert_allclose(ab.forward.warp.t, ba.forward.warp.phi)
    np.testing.assert_allclose(ab.forward.per_coordinate.sum(), ab.distance**2, rtol=1e-9)


def test_the_settings_state_the_direction_and_the_search():
    settings = configuration_for(fixture_windows()[0]).describe()
    assert "mean of both" not in settings["direction"] and "forward" in settings["direction"]
    assert settings["heading_search"]["candidates"] == heading.GRID + 2
    assert "heading_search" not in configuration_for(fixture_windows()[0], FIXED).describe()


def real_groups() -> list[list]:
    """About 130 real pairs: a tenth of Bandai-2, the Xia clips with windows of the CMU walk, windows of CMU 131."""
    if not (SHARED_BVH / "bandai2_classes").is_dir() or not (SHARED_BVH / "xia_dme").is_dir():
        pytest.skip(f"real-file corpus not present ({SHARED_BVH})")
    bandai = [mocapshape.read(p, warnings=[]) for p in sorted((SHARED_BVH / "bandai2_classes").glob("*.bvh"))[::10]]
    walk = mocapshape.read(SHARED_BVH / "cmu_pybvh/cmu_12_01_walk.bvh", warnings=[])
    xia = [mocapshape.read(p, warnings=[])[1:] for p in sorted((SHARED_BVH / "xia_dme").glob("*.bvh"))]
    cmu = [mocapshape.read(p, warnings=[]) for p in sorted((SHARED_BVH / "cmu131_bvh11").glob("*.bvh"))]
    return [
        bandai,
        xia + [walk[s : s + 360] for s in (1, 161)],
        [m[s : s + 360] for m in cmu for s in range(1, m.frame_count - 360, 240)],
    ]


@pytest.mark.slow
def test_free_is_at_most_fixed_symmetric_and_near_exact_on_real_pairs(capsys):
    """The in-process version of bench/bench_heading.py (which sweeps all 4,950 Bandai-2 pairs)."""
    totals = []
    for motions in real_groups():
        totals.append(check_pairs(*prepared_group(motions)))
    pairs = sum(t[0] for t in totals)
    above, off, asymmetry = (max(t[k] for t in totals) for k in (1, 2, 3))
    with capsys.disabled():
        print(
            f"\n{pairs} real pairs: worst free - fixed {above:.3g}, worst |ctf / exact - 1| {100 * off:.3f} %, "
            f"worst asymmetry {asymmetry:.3g}"
        )
    assert pairs >= 100 and above <= 1e-9 and off <= 0.01 and asymmetry <= 1e-9
