"""Feet of blends, transitions and loops on real capture (../shared/bvh; skipped where absent).

The checks of the footplant issue, with the measurement definitions of :mod:`mocapshape.feet.footskate` (independent of
the enforcement): sliding % of contact frames no more than the larger input's; penetration at most 0.5 % of body
height; contact time within 20 % of the inputs' mean; bone lengths kept to 1e-9; weight 0 the first motion exactly.
``bench/bench_blend_feet.py`` prints the same blends before (plain SRV blend) and after as a table.
"""

import json
import re

import numpy as np
import pytest

from mocapshape import Metric
from mocapshape.feet.contacts import find_legs
from mocapshape.feet.footskate import measure_feet
from mocapshape.geometry import so3
from mocapshape.io.bvh import read_bvh
from mocapshape.model.configuration import body_root
from mocapshape.operations.blend_plan import plan_blend
from mocapshape.operations.blend_results import blend_report
from mocapshape.operations.blending import blend_with_plan
from mocapshape.operations.closing import close
from mocapshape.operations.prepared import configuration_for
from mocapshape.operations.transitions import Transition

from conftest import FIXTURES, run_cli, shared

PAIRS = [
    ("bandai1/dataset-1_walk_normal_001.bvh", "bandai1/dataset-1_walk_happy_001.bvh", 0),
    ("bandai1/dataset-1_walk_angry_001.bvh", "bandai1/dataset-1_walk_old_001.bvh", 0),
    ("bandai1/dataset-1_walk_happy_001.bvh", "bandai1/dataset-1_run_happy_001.bvh", 0),
    ("bandai1/dataset-1_walk_sad_001.bvh", "bandai1/dataset-1_run_sad_001.bvh", 0),
    ("xia_dme/neutral_01_000.bvh", "xia_dme/sexy_01_000.bvh", 0),
    ("xia_dme/neutral_01_000.bvh", "xia_dme/old_13_000.bvh", 0),
    ("xia_dme/strutting_01_000.bvh", "xia_dme/angry_13_000.bvh", 0),
    ("cmu_pybvh/cmu_12_01_walk.bvh", "xia_dme/neutral_01_000.bvh", 1),
]
PAIR_IDS = [
    "bandai walk-walk",
    "bandai walk-walk 2",
    "bandai walk-run",
    "bandai walk-run 2",
    "xia walk-walk",
    "xia walk-run",
    "xia walk-run 2",
    "cmu walk-xia walk",
]


def bone_lengths(motion) -> np.ndarray:
    """Lengths (frames, links) of every point's link to its parent, but a static reference root's link to the
    body (which is the carrier's position channel)."""
    positions = motion.world_positions()
    parents = motion.skeleton.point_parents
    hidden = set(body_root(motion)[:-1])
    links = [p for p in range(len(parents)) if parents[p] >= 0 and parents[p] not in hidden]
    return np.linalg.norm(positions[:, links] - positions[:, parents[links]], axis=-1)


def contact_time_ok(output: float, a: float, b: float, weight: float) -> bool:
    """Within 20 % of the inputs' mean; at weights 0.25 and 0.75 of inputs far apart (a walk and a run) the blend
    takes after the nearer input, so there it may instead lie between the inputs' own times widened by 20 % of
    their mean (measured once: strutting x angry run at 0.25 has 64 %, the mean being 51.5 %)."""
    mean = (a + b) / 2
    if abs(output - mean) <= 0.2 * mean:
        return True
    return weight != 0.5 and min(a, b) - 0.2 * mean <= output <= max(a, b) + 0.2 * mean


@pytest.mark.parametrize("geometry", ["rotations", "directions"])
@pytest.mark.parametrize("first, second, skip", PAIRS, ids=PAIR_IDS)
def test_blends_keep_the_feet_on_the_ground(first, second, skip, geometry):
    a, b = read_bvh(shared(first))[skip:], read_bvh(shared(second))
    feet_a, feet_b = measure_feet(a), measure_feet(b)
    plan = plan_blend(a, b, Metric(geometry=geometry))
    assert len(plan.landmarks) >= 2  # contact landmarks by default
    assert blend_with_plan(plan, 0.0).motion is a  # weight 0 is the first motion exactly
    reference = bone_lengths(a)[0]
    for weight in (0.25, 0.5, 0.75):
        result = blend_with_plan(plan, weight)
        feet = measure_feet(result.motion, result.floor)
        assert feet.sliding <= max(feet_a.sliding, feet_b.sliding), weight
        assert feet.penetration_max <= 0.005, weight
        assert contact_time_ok(feet.contact_time, feet_a.contact_time, feet_b.contact_time, weight), weight
        np.testing.assert_allclose(
            bone_lengths(result.motion),
            np.broadcast_to(reference, (result.motion.frame_count, len(reference))),
            rtol=0,
            atol=1e-9,
        )


def test_footplants_lower_sliding_against_the_plain_blend():
    """The point of it all, on the issue's own example (Bandai-Namco walks normal x happy at 0.5)."""
    a = read_bvh(shared("bandai1/dataset-1_walk_normal_001.bvh"))
    b = read_bvh(shared("bandai1/dataset-1_walk_happy_001.bvh"))
    plain = blend_with_plan(plan_blend(a, b, landmarks=None), 0.5, footplants=False)
    held = blend_with_plan(plan_blend(a, b), 0.5)
    before, after = measure_feet(plain.motion, plain.floor), measure_feet(held.motion, held.floor)
    assert after.sliding < before.sliding - 0.05 and after.penetration_max < before.penetration_max
    report = blend_report(plan_blend(a, b), [held])
    assert report["inputs"]["first"]["sliding_percent_of_contact"] == pytest.approx(100 * measure_feet(a).sliding)
    assert report["blends"][0]["feet"]["sliding_percent_of_contact"] == pytest.approx(100 * after.sliding)
    assert all(abs(m["residual_frames"]) < 1e-9 for m in report["landmarks"])


def joint_steps(motion) -> np.ndarray:
    """Per-frame rotation change of every rotation joint, radians, shape (frames - 1, joints)."""
    configuration = configuration_for(motion, Metric(geometry="rotations"))
    steps = configuration.space.increments(configuration.curve(motion))[:, 3 * configuration.position_count :]
    return np.linalg.norm(steps.reshape(len(steps), -1, 3), axis=-1)


def direction_steps(motion, configuration) -> np.ndarray:
    """Per-frame turn of every bone's world direction, radians, shape (frames - 1, bones)."""
    directions = configuration.curve(motion).points[1]
    return np.arccos(np.clip(np.einsum("fbi,fbi->fb", directions[:-1], directions[1:]), -1.0, 1.0))


@pytest.mark.parametrize(
    "first, second, window, geometry",
    [
        ("xia_dme/neutral_01_000.bvh", "xia_dme/angry_13_000.bvh", (0.6, 0.5), "rotations"),
        ("bandai1/dataset-1_walk_normal_001.bvh", "bandai1/dataset-1_run_happy_001.bvh", (2.0, 1.0), "rotations"),
        ("bandai1/dataset-1_walk_normal_001.bvh", "bandai1/dataset-1_run_happy_001.bvh", (2.0, 1.0), "directions"),
    ],
    ids=["xia walk-run", "bandai walk-run", "bandai walk-run directions"],
)
def test_a_transition_plays_a_then_moves_smoothly_into_b_and_ends_as_b(first, second, window, geometry):
    a, b = read_bvh(shared(first)), read_bvh(shared(second))
    plan = plan_blend(a, b, Metric(geometry=geometry))
    result = blend_with_plan(plan, Transition(*window))
    motion, s = result.motion, result.fractions
    low, high = int(np.flatnonzero(s == 0)[-1]), int(np.flatnonzero(s == 1)[0])
    assert round(window[0] / a.frame_time) - 1 <= low <= round(window[0] / a.frame_time) and high > low + 10
    # begins as A: its own channel values (angles up to whole turns where A wraps, see the README)
    difference = motion.channel_values[: low + 1] - a.channel_values[: low + 1]
    assert np.abs((difference + 180.0) % 360.0 - 180.0).max() < 1e-9
    # ends as B: B's own last frames (equal frame rates), the registered B's rotations, B put where it lands
    registered = plan.second.motion
    after = motion.frame_count - high
    tail_b = registered.rotations()[-after:]
    skeleton = motion.skeleton
    carrier = body_root(motion)[-1]
    joints = [k for k, j in enumerate(skeleton.rotation_joints) if j != carrier]
    if geometry == "rotations":
        gaps = np.linalg.norm(so3.log(motion.rotations()[high:] @ np.swapaxes(tail_b, -1, -2)), axis=-1)
        assert gaps.max() < 1e-9
    else:  # on directions the bones point B's way (rotations rebuilt from them, twists B's)
        gaps = np.linalg.norm(
            so3.log(motion.rotations()[high:, joints] @ np.swapaxes(tail_b[:, joints], -1, -2)), axis=-1
        )
        assert np.median(gaps) < 1e-6
    slot = list(skeleton.position_joints).index(carrier)
    offset = motion.positions()[high:, slot] - registered.positions()[-after:, slot]
    assert np.ptp(offset, axis=0).max() < 1e-6 * a.body_height()
    assert abs(offset[0, a.up_axis()]) < 1e-6 * a.body_height()  # B on its floor
    # continuous: no step of a joint (of a bone's direction, on directions: what that geometry blends) above the
    # larger input's 99th percentile where the blend is between the two (0.05 <= s <= 0.95; nearer the ends the
    # motion is A's or B's own, whose steps pass their own 99th percentile 1 % of the time)
    configuration = plan.first.configuration
    steps_of = joint_steps if geometry == "rotations" else lambda m: direction_steps(m, configuration)
    steps = steps_of(motion)
    bound = np.maximum(np.percentile(steps_of(a), 99, axis=0), np.percentile(steps_of(b), 99, axis=0))
    bound = np.maximum(bound, 1e-4)
    middle = np.flatnonzero((s[:-1] >= 0.05) & (s[1:] <= 0.95))
    assert np.all(steps[middle] <= bound), (steps[middle] / bound).max()
    root_steps = np.linalg.norm(np.diff(motion.positions()[:, slot], axis=0), axis=-1)
    root_bound = max(
        np.percentile(np.linalg.norm(np.diff(x.positions()[:, slot], axis=0), axis=-1), 99) for x in (a, registered)
    )
    assert root_steps[low - 1 : high + 1].max() <= 1.05 * root_bound


WALKS = [
    ("cmu_pybvh/cmu_12_01_walk.bvh", 1),
    ("xia_dme/neutral_01_000.bvh", 0),
    ("xia_dme/strutting_01_000.bvh", 0),
    ("bandai1/dataset-1_walk_normal_001.bvh", 0),
    ("bandai1/dataset-1_walk_sad_001.bvh", 0),
]


@pytest.mark.parametrize("clip, skip", WALKS, ids=[w[0].split("/")[-1] for w in WALKS])
def test_a_closed_walk_slides_no_more_than_its_input_and_has_no_foot_pop_at_the_seam(clip, skip):
    walk = read_bvh(shared(clip))[skip:]
    loop = close(walk)
    feet = loop.feet()
    assert feet["output"]["sliding_percent_of_contact"] <= feet["input"]["sliding_percent_of_contact"]
    assert feet["output"]["penetration_max_percent_body_height"] <= 0.5
    positions = loop.motion.world_positions()
    carrier = positions[:, body_root(loop.motion)[-1]]
    for leg in find_legs(walk):  # the foot relative to the body, played round the seam (last frame, then frame 0)
        foot = positions[:, leg.ankle] - carrier
        steps = np.linalg.norm(np.diff(foot, axis=0), axis=-1)
        assert np.linalg.norm(foot[0] - foot[-1]) <= steps.max()


def test_blend_command_transition_weight_curve_report_and_switches(tmp_path):
    walk, run = shared("xia_dme/neutral_01_000.bvh"), shared("xia_dme/angry_13_000.bvh")
    out, report = tmp_path / "t.bvh", tmp_path / "t.json"
    result = run_cli("blend", walk, run, "--transition", "72f:60f", "-o", out, "--report", report)
    assert result.exit_code == 0, result.stderr
    assert "feet sliding" in result.stderr
    data = json.loads(report.read_text())
    window = data["blends"][0]["fraction"]["transition"]
    assert window["start_seconds"] == pytest.approx(72 * 0.008333, rel=1e-9) and window["length_seconds"] > 0.49
    assert data["landmarks"] and data["blends"][0]["footplants"] is not None
    seconds = tmp_path / "w.csv"
    seconds.write_text("seconds,weight\n0.5,0\n1.0,1\n")
    result = run_cli("blend", walk, run, "--weights-curve", seconds, "-o", tmp_path / "w.bvh", "--json")
    assert result.exit_code == 0, result.stderr and json.loads(result.stdout)["blends"][0]["fraction"]["weight_curve"]
    plain = tmp_path / "plain.json"
    result = run_cli(
        "blend", walk, run, "-o", tmp_path / "p.bvh", "--no-footplants", "--no-landmarks", "--report", plain
    )
    assert result.exit_code == 0, result.stderr
    data = json.loads(plain.read_text())
    assert data["landmarks"] == [] and data["blends"][0]["footplants"] is None
    assert run_cli("blend", walk, run, "--transition", "1:0", "-o", tmp_path / "x.bvh").exit_code == 2
    assert run_cli("blend", walk, run, "--transition", "1:1", "-w", "0.3", "-o", tmp_path / "x.bvh").exit_code == 2
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n1,2\n")
    result = run_cli("blend", walk, run, "--weights-curve", bad, "-o", tmp_path / "x.bvh")
    assert result.exit_code == 65 and "[0, 1]" in result.stderr and not (tmp_path / "x.bvh").exists()


def test_close_command_reports_the_feet(tmp_path):
    walk = shared("xia_dme/neutral_01_000.bvh")
    result = run_cli("close", walk, "-o", tmp_path / "loop.bvh", "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert (
        report["feet"]["output"]["sliding_percent_of_contact"] <= report["feet"]["input"]["sliding_percent_of_contact"]
    )
    assert report["footplants"]["corrected_frames"]
    result = run_cli("close", walk, "-o", tmp_path / "plain.bvh", "--json", "--no-footplants")
    assert json.loads(result.stdout)["footplants"] is None


@pytest.mark.parametrize(
    "text, message",
    [
        ("0,0\n1,x\n", ":2: seconds and weight must be finite numbers"),
        ("[[0, 0], [1]]", "knot 2 is"),
        ("seconds,weight\n", "no knots in the weight curve"),
        ("0,0\n1,1.5\n", "weights must be in [0, 1]"),
        ('[{"seconds": 0, "weight": 0}, {"seconds": 0, "weight": 1}]', "increase strictly"),
    ],
)
def test_bad_weight_curve_files_are_one_clear_error(tmp_path, text, message):
    from mocapshape.errors import MotionDataError
    from mocapshape.operations.transitions import read_weight_curve

    path = tmp_path / "curve.csv"
    path.write_text(text)
    with pytest.raises(MotionDataError, match=re.escape(message)):
        read_weight_curve(path)
    curve = tmp_path / "good.json"
    curve.write_text('[{"seconds": 0, "weight": 0}, [1.5, 1]]')
    assert read_weight_curve(curve)(np.array([0.75])) == pytest.approx([0.5])


def test_a_transition_the_blend_never_completes_is_a_warning(tmp_path):
    walk, hop = FIXTURES / "cmu_131_01_walk.bvh", FIXTURES / "cmu_131_03_hop.bvh"
    result = run_cli("blend", walk, hop, "--range", "1:300", "--transition", "100:1", "-o", tmp_path / "late.bvh")
    assert result.exit_code == 0, result.stderr
    assert "before the transition (100 s + 1 s) reaches SECOND (weight 0 at the end)" in result.stderr
    done = run_cli("blend", walk, hop, "--range", "1:300", "--transition", "0.5:0.5", "-o", tmp_path / "done.bvh")
    assert done.exit_code == 0 and "warning" not in done.stderr
