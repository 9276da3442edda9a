"""Feet of blends before (plain SRV blend: no landmarks, no footplants) and after (the defaults), on real capture.

    python bench/bench_blend_feet.py [--geometry rotations|directions] [--markdown]

For each pair of ../shared/bvh clips and weight 0.25 / 0.5 / 0.75 it prints, measured by
:func:`mocapshape.feet.footskate.measure_feet` (a foot's lowest point within 2.5 % of body height of the floor is in
contact; sliding: in contact and faster than 0.1 body heights/s; outputs against their inputs' interpolated floor):
sliding % of contact frames, mean in-contact speed (body heights/s), penetration max and p95 (% of body height),
contact time (%), and the checks of the footplant issue: sliding <= the larger input's, penetration <= 0.5 %,
contact time within 20 % of the inputs' mean (and of their mean weighted by the blend fraction), bone lengths kept
to 1e-9, weight 0 the first motion exactly; and the do-no-harm checks against the same blend with
``footplants=False``: sliding, penetration and contact time no worse (a contact time within the inputs' range
widened by 20 % of their mean is no harm; else no farther from their weighted one), knees no farther outside
their range.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mocapshape import Metric  # noqa: E402
from mocapshape.feet.contacts import find_legs  # noqa: E402
from mocapshape.feet.footskate import measure_feet  # noqa: E402
from mocapshape.feet.release import input_bounds, knee_flexion  # noqa: E402
from mocapshape.io.bvh import read_bvh  # noqa: E402
from mocapshape.model.configuration import body_root  # noqa: E402
from mocapshape.operations.blending import blend_with_plan, plan_blend  # noqa: E402

SHARED = ROOT.parent / "shared" / "bvh"
PAIRS = [  # (kind, first, second, first frame to use)
    ("Bandai walk x walk", "bandai1/dataset-1_walk_normal_001.bvh", "bandai1/dataset-1_walk_happy_001.bvh", 0),
    ("Bandai walk x walk", "bandai1/dataset-1_walk_angry_001.bvh", "bandai1/dataset-1_walk_old_001.bvh", 0),
    ("Bandai walk x run", "bandai1/dataset-1_walk_happy_001.bvh", "bandai1/dataset-1_run_happy_001.bvh", 0),
    ("Bandai walk x run", "bandai1/dataset-1_walk_sad_001.bvh", "bandai1/dataset-1_run_sad_001.bvh", 0),
    ("Xia walk x walk", "xia_dme/neutral_01_000.bvh", "xia_dme/sexy_01_000.bvh", 0),
    ("Xia walk x run", "xia_dme/neutral_01_000.bvh", "xia_dme/old_13_000.bvh", 0),
    ("Xia walk x run", "xia_dme/strutting_01_000.bvh", "xia_dme/angry_13_000.bvh", 0),
    ("CMU walk x Xia walk", "cmu_pybvh/cmu_12_01_walk.bvh", "xia_dme/neutral_01_000.bvh", 1),
]
WEIGHTS = (0.25, 0.5, 0.75)


def bone_lengths(motion) -> np.ndarray:
    """Lengths (frames, bones) of every point's link to its parent, except a reference root's link to the body."""
    positions = motion.world_positions()
    parents = motion.skeleton.point_parents
    hidden = set(body_root(motion)[:-1])
    links = [p for p in range(len(parents)) if parents[p] >= 0 and parents[p] not in hidden]
    return np.linalg.norm(positions[:, links] - positions[:, parents[links]], axis=-1)


def checks(feet, inputs, fraction, lengths_kept, unplanted, knees_inside, blended_inputs):
    """The issue's checks for one blend: (sliding, penetration, contact, bones) passes; and do no harm: sliding,
    penetration and contact time (its distance to the inputs' weighted mean) no worse than the same blend with
    ``footplants=False`` (``unplanted``), knees within the inputs' flexion range plus the margin; contact time
    against the inputs as the blend reads them (``blended_inputs``: the second in the first's layout)."""
    a, b = inputs
    mean = (a.contact_time + b.contact_time) / 2
    blended_mean = sum(c.contact_time for c in blended_inputs) / 2
    weighted = (1 - fraction) * a.contact_time + fraction * b.contact_time
    return {
        "sliding": feet.sliding <= max(a.sliding, b.sliding),
        "penetration": feet.penetration_max <= 0.005,
        "contact vs mean": abs(feet.contact_time - mean) <= 0.2 * mean,
        "bones": lengths_kept,
        "no harm: sliding": feet.sliding <= unplanted.sliding + 1e-12,
        "no harm: penetration": feet.penetration_max <= unplanted.penetration_max + 1e-12
        and feet.penetration_p95 <= unplanted.penetration_p95 + 1e-12,
        "no harm: contact": min(c.contact_time for c in blended_inputs) - 0.2 * blended_mean
        <= feet.contact_time
        <= max(c.contact_time for c in blended_inputs) + 0.2 * blended_mean
        or abs(feet.contact_time - weighted) <= abs(unplanted.contact_time - weighted),
        "no harm: knees": knees_inside,
        "contact vs weighted": abs(feet.contact_time - weighted) <= 0.2 * weighted,
    }


def knees_inside(held, unplanted, a, b) -> bool:
    """Whether footplants kept every knee within its inputs' flexion range plus FLEXION_MARGIN_DEGREES, or no
    farther outside it than the same blend without footplants (``unplanted``)."""
    legs = find_legs(a)
    flexion = input_bounds((a, b), legs, (0.0, 0.0)).flexion
    lo, hi = flexion[:, 0], flexion[:, 1]

    def outside(motion) -> np.ndarray:
        flexion = knee_flexion(motion, legs)
        return np.maximum(lo - flexion, 0.0) + np.maximum(flexion - hi, 0.0)

    return bool(np.all(outside(held.motion) <= outside(unplanted.motion) + 1e-9))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--geometry", choices=("rotations", "directions"), default="rotations")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    arguments = parser.parse_args()
    if not SHARED.is_dir():
        print(f"skipped: {SHARED} is not there (this benchmark reads the real-capture corpus)")
        return
    metric = Metric(geometry=arguments.geometry)
    rows, failures, released = [], [], 0
    started = time.perf_counter()
    for kind, first, second, skip in PAIRS:
        a, b = read_bvh(SHARED / first)[skip:], read_bvh(SHARED / second)
        inputs = measure_feet(a), measure_feet(b)
        before, after = plan_blend(a, b, metric, landmarks=None), plan_blend(a, b, metric)
        assert blend_with_plan(after, 0.0).motion is a  # weight 0: the first motion itself
        blended_inputs = measure_feet(after.first.motion), measure_feet(after.second.motion)
        reference = bone_lengths(a)[0]
        for w in WEIGHTS:
            plain = blend_with_plan(before, w, footplants=False)
            held = blend_with_plan(after, w)
            unplanted = blend_with_plan(after, w, footplants=False)
            measured = [measure_feet(r.motion, r.floor) for r in (plain, held)]
            kept = float(np.abs(bone_lengths(held.motion) - reference).max()) <= 1e-9
            knees = knees_inside(held, unplanted, after.first.motion, after.second.motion)
            passed = checks(
                measured[1], inputs, w, kept, measure_feet(unplanted.motion, unplanted.floor), knees, blended_inputs
            )
            released += len(held.footplants.released) if held.footplants else 0
            failures += [(kind, Path(first).stem, Path(second).stem, w, name) for name, ok in passed.items() if not ok]
            rows.append((kind, Path(first).stem, Path(second).stem, w, inputs, measured, passed, held, after))
    elapsed = time.perf_counter() - started

    header = (
        "pair",
        "w",
        "inputs sliding %",
        "inputs contact %",
        "before sliding %",
        "before skate bh/s",
        "before penetration max/p95 %bh",
        "before contact %",
        "after sliding %",
        "after skate bh/s",
        "after penetration max/p95 %bh",
        "after contact %",
        "landmarks",
        "root drop %bh",
        "issue checks",
        "contact within 20 % of the weighted mean",
    )

    def cells(q):
        return (
            f"{100 * q.sliding:.0f}",
            f"{q.skate_speed:.2f}",
            f"{100 * q.penetration_max:.2f}/{100 * q.penetration_p95:.2f}",
            f"{100 * q.contact_time:.0f}",
        )

    lines = []
    for kind, first, second, w, inputs, (plain, held), passed, result, plan in rows:
        drop = 100 * result.footplants.max_root_drop if result.footplants else 0.0
        issue = {k: v for k, v in passed.items() if k != "contact vs weighted"}
        lines.append(
            (
                f"{kind}: {first} x {second}",
                f"{w:g}",
                f"{100 * inputs[0].sliding:.0f} / {100 * inputs[1].sliding:.0f}",
                f"{100 * inputs[0].contact_time:.0f} / {100 * inputs[1].contact_time:.0f}",
                *cells(plain),
                *cells(held),
                str(len(plan.landmarks)),
                f"{drop:.1f}",
                "ok" if all(issue.values()) else "FAIL " + ", ".join(k for k, v in issue.items() if not v),
                "yes" if passed["contact vs weighted"] else "no",
            )
        )
    if arguments.markdown:
        print("| " + " | ".join(header) + " |")
        print("|" + "---|" * len(header))
        for line in lines:
            print("| " + " | ".join(line) + " |")
    else:
        for line in lines:
            print("  ".join(line))
    before = np.array([[m[0].sliding, m[0].penetration_max] for *_, m, _, _, _ in rows])
    after = np.array([[m[1].sliding, m[1].penetration_max] for *_, m, _, _, _ in rows])
    print(
        f"\nsliding % of contact frames: before {100 * before[:, 0].min():.0f}-{100 * before[:, 0].max():.0f}, after "
        f"{100 * after[:, 0].min():.0f}-{100 * after[:, 0].max():.0f}; penetration max before "
        f"{100 * before[:, 1].max():.2f} %, after {100 * after[:, 1].max():.2f} % of body height"
    )
    print(f"\ngeometry {arguments.geometry}: {len(rows)} blends in {elapsed:.1f} s")
    print(f"plants released because correcting them would harm: {released}")
    print(f"failed checks (the weighted-mean one is for information): {failures or 'none'}")


if __name__ == "__main__":
    main()
