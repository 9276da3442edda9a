"""Cycles of a take (mocapshape.takes.cycles): gait cycles from footstrike to footstrike against the independent
footstrike references of the contacts tests, repetitions by self-similarity, and the command."""

import json

import numpy as np
import pytest
from feet.test_contacts import WALKS

import mocapshape
from mocapshape.io.bvh import read_bvh
from mocapshape.takes import cycles

from conftest import CONTACT_REFERENCES, FIXTURES, run_cli, shared


def test_cycle_boundaries_lie_within_2_frames_at_30_fps_of_the_reference_footstrikes():
    """On the 11 walks of the contacts references (CMU 12_01, four Xia walks, six Bandai-Namco walks): every cycle
    boundary (both feet's cycles) inside the reference's complete range is within 2 frames at 30 fps of a
    reference footstrike of its foot (or of an event it lists near the clip's ends), and every reference footstrike
    of a foot with a cycle is a boundary within 2 frames (91 of the 93: a foot that strikes only once in its clip
    has no cycle)."""
    covered, errors, strays = 0, [], []
    for name, clip in WALKS.items():
        reference = json.loads((CONTACT_REFERENCES / f"{name}.json").read_text())
        motion = read_bvh(shared(clip))[reference["first_frame_used"] :]
        found = cycles(motion, foot="both")
        assert found.method == "contacts"
        per_30fps = motion.fps / 30
        for side in ("left", "right"):
            ours = [c for c in found.cycles if c.foot == side]
            bounds = np.array(sorted({c.start for c in ours} | {c.stop for c in ours}), int) + motion.first_frame
            expected = np.array(reference[f"{side}_footstrikes"])
            known = np.concatenate([expected, reference.get("edge_events", {}).get(f"{side}_footstrikes", [])])
            low, high = reference["complete_range"]
            inside = bounds[(bounds >= low) & (bounds <= high)]
            strays += [(name, side, int(b)) for b in inside if np.min(np.abs(known - b)) > 2 * per_30fps]
            if len(bounds):
                errors += [float(np.min(np.abs(bounds - f))) / per_30fps for f in expected]
                covered += len(expected)
    assert covered == 91 and max(errors) <= 2, (covered, max(errors))
    assert not strays, strays


def test_gait_cycles_tile_the_take_and_carry_a_quality(tmp_path):
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")[1:]
    found = mocapshape.cycles(walk)
    strikes = found.footstrikes[found.cycles[0].foot]
    assert found.method == "contacts" and [c.start for c in found.cycles] == strikes[:-1]
    assert all(a.stop == b.start for a, b in zip(found.cycles[:-1], found.cycles[1:]))
    assert all(0 < c.seam_degrees < 10 and 1.1 < (c.stop - c.start) * walk.frame_time < 1.5 for c in found.cycles)
    rows = found.rows()
    assert rows[0]["start_frame"] == found.cycles[0].start + 1  # file frames
    both = cycles(walk, foot="both")
    assert {c.foot for c in both.cycles} == {"left", "right"} and len(both) > len(found)
    assert [m.frame_count for m in found.motions(walk)] == [c.stop - c.start for c in found.cycles]
    document = found.to_dict()
    assert json.dumps(document, allow_nan=False) and document["cycles"] == rows
    assert repr(found).startswith("Cycles(") and found.to_csv().count("\n") == len(found) + 1


def test_a_take_without_gait_cycles_gives_its_repetitions_by_self_similarity():
    """Waving with both hands, feet planted (no footstrikes): the repetitions of the wave, found by searching the
    take for its own repetition of least seam cost."""
    wave = read_bvh(shared("bandai2_classes/dataset-2_wave-both-hands_active_005.bvh"))
    found = cycles(wave)
    assert found.method == "self-similarity" and len(found) >= 1
    assert all(c.foot is None and c.distance is not None for c in found.cycles)


def test_too_short_or_unknown_foot():
    walk = read_bvh(FIXTURES / "cmu_12_01_walk.bvh")
    assert cycles(walk[1:6]).method == "none" and len(cycles(walk[1:6])) == 0
    with pytest.raises(mocapshape.ArgumentError, match="foot"):
        cycles(walk, foot="middle")


def test_cycles_command(tmp_path):
    walk = FIXTURES / "cmu_12_01_walk.bvh"
    result = run_cli("cycles", walk, "--range", "1:")
    assert result.exit_code == 0, result.stderr
    assert "3 cycles" in result.stdout and "18:172" in result.stdout
    report = json.loads(run_cli("cycles", walk, "--range", "1:", "--json").stdout)
    assert report["method"] == "contacts" and report["cycles"][0]["start_frame"] == 18
    out, picture = tmp_path / "cycles.csv", tmp_path / "cycles.png"
    assert run_cli("cycles", walk, "--range", "1:", "-o", out, "--plot", picture, "--write", tmp_path).exit_code == 0
    assert out.read_text().splitlines()[0].startswith("cycle,foot,start_frame") and picture.stat().st_size > 5000
    written = sorted(tmp_path.glob("cmu_12_01_walk_cycle*.bvh"))
    assert len(written) == 3 and read_bvh(written[0]).frame_count == 154
    assert run_cli("cycles", walk, "--json", "--csv").exit_code == 2
    assert run_cli("cycles", walk, "--write", tmp_path / "missing").exit_code == 73
    assert run_cli("cycles", tmp_path / "missing.bvh").exit_code == 66
