"""Do no harm: footplants only remove the slide an operation adds (the target follows the inputs' own feet through
the time map and the weights), never bend a knee past what the inputs show, and are released where they would leave
the feet worse than no footplants at all. A motion blended with itself is the motion; weights 0 and 1 are the
inputs."""

import numpy as np
import pytest

from mocapshape import Metric, blend, read
from mocapshape.feet.contacts import detect_contacts, find_legs
from mocapshape.feet.footplant import enforce_footplants
from mocapshape.feet.footskate import measure_feet
from mocapshape.feet.release import FLEXION_MARGIN_DEGREES, input_bounds, knee_flexion
from mocapshape.feet.targets import FootTarget, carried_target, sampled_points
from mocapshape.geometry import so3
from mocapshape.operations.blending import blend_with_plan, plan_blend

from conftest import FIXTURES, shared

# one clip of every skeleton family in ../shared/bvh that has two feet (frames cut to keep the suite quick)
FAMILIES = [
    ("xia_dme/neutral_16_000.bvh", 0),
    ("cmu_pybvh/cmu_12_01_walk.bvh", 1),
    ("cmu131_bvh11/131_01.bvh", 1),
    ("cmu_assimp/01_01.bvh", 1),
    ("bandai1/dataset-1_walk_normal_001.bvh", 0),
    ("bandai2_classes/dataset-2_walk-turn-left_active_011.bvh", 0),
    ("lafan_bvhtools/test.bvh", 0),
    ("sfu_beeveeh/0005_Jogging001.bvh", 0),
    ("boxing_assimp/Boxing_Toes.bvh", 0),
]


def _clip(relative: str, skip: int):
    return read(shared(relative), warnings=[])[skip : skip + 400]


def _joint_change_degrees(a, b) -> float:
    """Largest rotation between the two motions' local joint rotations, degrees."""
    relative = np.swapaxes(a.rotations(), -1, -2) @ b.rotations()
    return float(np.degrees(np.linalg.norm(so3.log(relative), axis=-1)).max())


@pytest.mark.parametrize(("relative", "skip"), FAMILIES)
@pytest.mark.parametrize("geometry", ["rotations", "directions"])
def test_a_self_blend_with_the_defaults_is_its_input(relative, skip, geometry):
    motion = _clip(relative, skip)
    plan = plan_blend(motion, motion, Metric(geometry=geometry))
    for weight in (0.0, 0.25, 0.5, 0.9, 1.0):
        result = blend_with_plan(plan, weight)
        assert result.motion.frame_count == motion.frame_count
        assert np.array_equal(result.motion.channel_values, motion.channel_values), weight


def test_a_self_blend_of_a_copy_read_again_through_the_library_is_its_input():
    path = FIXTURES / "cmu_12_01_walk.bvh"
    first, again = read(path)[1:300], read(path)[1:300]
    out = blend(first, again, 0.5).motion
    assert np.array_equal(out.channel_values, first.channel_values)


def test_a_near_copy_gets_no_footplant_correction():
    """A copy off by rounding-level noise: the blend's feet follow the inputs' own, so footplants move nothing."""
    motion = read(FIXTURES / "cmu_12_01_walk.bvh")[1:300]
    noisy = type(motion)(
        motion.skeleton,
        motion.channel_values + 1e-11 * np.random.default_rng(0).standard_normal(motion.channel_values.shape),
        motion.frame_time,
    )
    plain = blend_with_plan(plan_blend(motion, noisy), 0.5, footplants=False)
    held = blend_with_plan(plan_blend(motion, noisy), 0.5)
    assert held.footplants is not None and not any(held.footplants.corrected_frames.values())
    assert np.array_equal(held.motion.channel_values, plain.motion.channel_values)
    assert _joint_change_degrees(held.motion, motion) < 1e-6


def test_weight_one_is_the_second_input():
    a = read(FIXTURES / "cmu_131_01_walk.bvh")[1:400]
    b = read(FIXTURES / "cmu_131_03_hop.bvh")[1:350]
    result = blend_with_plan(plan_blend(a, b, Metric(geometry="rotations", heading="fixed")), 1.0)
    assert np.array_equal(result.motion.channel_values, b.channel_values)
    turned = blend_with_plan(plan_blend(a, b), 1.0).motion  # free heading: b turned and moved to a's start
    assert turned.frame_count == b.frame_count
    root = int(np.flatnonzero(b.skeleton.parents < 0)[0])
    others = [j for j in range(b.skeleton.joint_count) if j != root]
    assert np.allclose(turned.rotations()[:, others], b.rotations()[:, others], atol=1e-12)


def test_the_target_follows_a_drifting_input_foot():
    """Footplants on a motion whose target is its own feet change nothing; held still, the same plants are
    corrected (the old rule), so the drift of an input's own contact is kept, not removed."""
    motion = read(FIXTURES / "cmu_12_01_walk.bvh")[1:400]
    found = detect_contacts(motion)
    settings = {
        "floor": found.floor,
        "clearances": [f.clearance for f in found.feet],
        "lift": [f.lift for f in found.feet],
        "legs": found.legs,
    }
    plants = [f.planted for f in found.feet]
    frames = np.arange(motion.frame_count, dtype=float)
    own = [carried_target(motion, foot, frames, motion.frame_time) for foot in found.feet]
    followed = enforce_footplants(motion, plants, targets=own, **settings)
    assert np.array_equal(followed.motion.channel_values, motion.channel_values)
    still = enforce_footplants(motion, plants, **settings)
    assert sum(still.corrected_frames.values()) > 0


def test_a_carried_target_keeps_the_inputs_speed_and_stands_still_where_the_map_pauses():
    motion = read(FIXTURES / "cmu_12_01_walk.bvh")[1:400]
    foot = detect_contacts(motion).feet[0]
    points = motion.world_positions()[:, list(foot.leg.foot_points)]
    up = motion.up_axis()
    own = carried_target(motion, foot, np.arange(motion.frame_count, dtype=float), motion.frame_time)
    k = int(np.flatnonzero(foot.planted[1:] & foot.planted[:-1])[5]) + 1  # a frame inside a plant
    step = points[k] - points[k - 1]
    step[:, up] = 0.0
    assert np.array_equal(own.steps[k], step)
    assert not own.steps[~(foot.planted & np.roll(foot.planted, 1))][1:].any()  # nothing outside the plants
    # played at half speed (every input frame shown twice as long), the foot moves at the input's speed
    slow = carried_target(motion, foot, np.arange(0, motion.frame_count - 1, 0.5), motion.frame_time)
    assert np.allclose(slow.steps[2 * k], step, rtol=0, atol=1e-12)
    paused = carried_target(motion, foot, np.full(20, float(k)), motion.frame_time)
    assert not paused.steps.any()
    half = FootTarget(own.steps, own.lowest).mixed(FootTarget(0 * own.steps, own.lowest), np.full(len(own.lowest), 0.5))
    assert np.allclose(half.steps, 0.5 * own.steps)


def test_sampled_points_are_the_frames_themselves_at_whole_frames_and_linear_between():
    motion = read(FIXTURES / "cmu_131_01_walk.bvh")[1:50]
    points = motion.world_positions()
    sampled = sampled_points(motion, np.array([0.0, 3.0, 3.25, 48.0]))
    assert np.array_equal(sampled[[0, 1, 3]], points[[0, 3, 48]])
    assert np.allclose(sampled[2], 0.75 * points[3] + 0.25 * points[4], rtol=0, atol=1e-12)


def test_a_plant_that_would_fold_a_knee_is_released_and_reported():
    """A target that runs away along the floor (half a body height per second, on one foot) cannot be followed
    with a knee inside the input's range: plants are released, the report says why, and the feet are no worse."""
    motion = read(FIXTURES / "cmu_12_01_walk.bvh")[1:400]
    found = detect_contacts(motion)
    legs = found.legs
    frames = np.arange(motion.frame_count, dtype=float)
    targets = [carried_target(motion, foot, frames, motion.frame_time) for foot in found.feet]
    up = motion.up_axis()
    run = np.zeros(3)
    run[(up + 1) % 3] = 0.5 * motion.body_height() * motion.frame_time
    planted = found.feet[0].planted
    targets[0] = FootTarget(targets[0].steps + planted[:, None, None] * run, targets[0].lowest)
    bounds = input_bounds((motion,), legs, (found.floor,))
    result = enforce_footplants(
        motion,
        [f.planted for f in found.feet],
        floor=found.floor,
        clearances=[f.clearance for f in found.feet],
        legs=legs,
        targets=targets,
        bounds=bounds,
    )
    assert result.released and {r["leg"] for r in result.released} == {legs[0].side}
    assert all(r["reason"] for r in result.released)
    assert result.report()["released_plants"] == list(result.released)
    before, after = measure_feet(motion, found.floor), measure_feet(result.motion, found.floor)
    assert after.sliding <= before.sliding + 1e-12
    assert after.penetration_max <= before.penetration_max + 1e-12
    lo, hi = bounds.flexion[:, 0], bounds.flexion[:, 1]
    flexion = knee_flexion(result.motion, legs)
    assert np.all((flexion >= lo - 1e-9) & (flexion <= hi + 1e-9))


@pytest.mark.parametrize(
    ("first", "second"),
    [
        ("bandai1/dataset-1_walk_normal_001.bvh", "bandai1/dataset-1_walk_happy_001.bvh"),
        ("bandai1/dataset-1_walk_sad_001.bvh", "bandai1/dataset-1_run_sad_001.bvh"),
        ("xia_dme/neutral_01_000.bvh", "xia_dme/old_13_000.bvh"),
    ],
)
@pytest.mark.parametrize("geometry", ["rotations", "directions"])
def test_footplants_never_leave_a_blend_worse_than_no_footplants(first, second, geometry):
    a, b = read(shared(first)), read(shared(second))
    plan = plan_blend(a, b, Metric(geometry=geometry))
    legs = find_legs(a)
    inputs = (plan.first.motion, plan.second.motion)
    for weight in (0.25, 0.5, 0.75):
        held, plain = blend_with_plan(plan, weight), blend_with_plan(plan, weight, footplants=False)
        feet, unplanted = measure_feet(held.motion, held.floor), measure_feet(plain.motion, plain.floor)
        assert feet.sliding <= unplanted.sliding + 1e-12
        assert feet.penetration_max <= unplanted.penetration_max + 1e-12
        assert feet.penetration_p95 <= unplanted.penetration_p95 + 1e-12
        # knees: within the range both inputs show, plus the stated margin, or no farther outside than the blend
        # without footplants
        flexion = input_bounds(inputs, legs, (0.0, 0.0)).flexion
        lo, hi = flexion[:, 0], flexion[:, 1]
        both = np.concatenate([knee_flexion(m, legs) for m in inputs])
        margin = np.radians(FLEXION_MARGIN_DEGREES)
        assert np.allclose(lo, both.min(axis=0) - margin) and np.allclose(hi, both.max(axis=0) + margin)

        def outside(m, lo=lo, hi=hi):
            bent = knee_flexion(m, legs)
            return np.maximum(lo - bent, 0.0) + np.maximum(bent - hi, 0.0)

        assert np.all(outside(held.motion) <= outside(plain.motion) + 1e-9)


@pytest.mark.parametrize("relative", ["xia_dme/neutral_01_000.bvh", "bandai1/dataset-1_walk_happy_001.bvh"])
def test_close_and_align_footplants_never_leave_the_feet_worse_than_without(relative):
    from mocapshape import align, close

    motion = read(shared(relative))
    floor = detect_contacts(motion).floor
    loops = [close(motion, footplants=flag) for flag in (True, False)]
    held, plain = (measure_feet(loop.motion, floor) for loop in loops)
    assert held.sliding <= plain.sliding + 1e-12 and held.penetration_max <= plain.penetration_max + 1e-12
    other = (
        read(FIXTURES / "cmu_12_01_walk.bvh")[1:]
        if "xia" in relative
        else read(shared("bandai1/dataset-1_walk_sad_001.bvh"))
    )
    aligned = [align(other, motion, footplants=flag) for flag in (True, False)]
    held, plain = (measure_feet(a.motion, floor) for a in aligned)
    assert held.sliding <= plain.sliding + 1e-12 and held.penetration_max <= plain.penetration_max + 1e-12
    legs = find_legs(motion)
    flexion = input_bounds((motion,), legs, (floor,)).flexion
    for result, unheld in ((loops[0], loops[1]), (aligned[0], aligned[1])):

        def outside(m, lo=flexion[:, 0], hi=flexion[:, 1]):
            bent = knee_flexion(m, legs)
            return np.maximum(lo - bent, 0.0) + np.maximum(bent - hi, 0.0)

        assert np.all(outside(result.motion) <= outside(unheld.motion) + 1e-9)
