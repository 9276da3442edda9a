"""What contacts and footplant enforcement add to a 500-frame blend (target: at most 30 % more time).

Run: .venv/bin/python bench/bench_footplants.py   (from the repository root; `make bench` runs it)
Blends data/fixtures/cmu_12_01_walk.bvh frames 1..500 with frames 20..519 of the same walk (another phase of it,
so the warp has work to do) at w = 0.5, best of 7: once as the plain SRV blend (``landmarks=None,
footplants=False``) and once with the defaults (both motions' contacts found, the warp pinned through them, planted
feet held by two-bone IK). Also times the two parts alone: contact detection of both inputs, and the enforcement
on the blend.
"""

from pathlib import Path

from timing import best_of  # bench/timing.py, beside this script

from mocapshape import Metric
from mocapshape.feet.contacts import detect_contacts
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.blending import blend_with_plan, plan_blend

ROOT = Path(__file__).resolve().parents[1]
WALK = ROOT / "data/fixtures/cmu_12_01_walk.bvh"
METRIC = Metric(geometry="rotations")


def main():
    walk = read_bvh(WALK, warnings=[])
    first, second = walk.frames(1, 501), walk.frames(20, 520)

    def plain():
        return blend_with_plan(plan_blend(first, second, METRIC, landmarks=None), 0.5, footplants=False)

    def default():
        return blend_with_plan(plan_blend(first, second, METRIC), 0.5)

    plain()  # compile the DP kernels once
    plain_seconds, _, _ = best_of(7, plain)
    default_seconds, result, _ = best_of(7, default)
    contacts_seconds, _, _ = best_of(7, lambda: (detect_contacts(first), detect_contacts(second)))
    plan = plan_blend(first, second, METRIC)
    blend_seconds, _, _ = best_of(7, lambda: blend_with_plan(plan, 0.5, footplants=False))
    enforced_seconds, _, _ = best_of(7, lambda: blend_with_plan(plan, 0.5))
    added = default_seconds / plain_seconds - 1
    parts = (contacts_seconds + enforced_seconds - blend_seconds) / plain_seconds  # without the landmarks' DP change
    print(f"500-frame walk blend (w = 0.5, {result.motion.frame_count} frames out), best of 7:")
    print(f"  plain SRV blend (no landmarks, no footplants)     {plain_seconds:7.3f} s")
    print(f"  default (contacts, landmarks, footplant IK)        {default_seconds:7.3f} s  (+{100 * added:.1f} %)")
    print(f"  of which: contacts of both inputs                  {contacts_seconds:7.3f} s")
    print(f"            footplant enforcement on the blend       {enforced_seconds - blend_seconds:7.3f} s")
    print(f"  footplants: {result.footplants.report() if result.footplants else None}")
    verdict = "PASS" if max(added, parts) <= 0.30 else "FAIL"
    print(
        f"\n{verdict}  contacts + footplant IK add {100 * added:.1f} % to a 500-frame blend end to end, "
        f"{100 * parts:.1f} % counting their own time alone (target <= 30 %)"
    )


if __name__ == "__main__":
    main()
