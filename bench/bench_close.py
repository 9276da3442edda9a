"""Time and iterations to close a 500-frame 31-joint walk into a loop to 1e-6 rad (target: under 2 s).

Run: .venv/bin/python bench/bench_close.py   (from the repository root; `make bench` runs it)
Uses data/fixtures/cmu_12_01_walk.bvh frames 1..500 (frame 0 is a T-pose), and the cartwheel from ../shared/bvh
when present.
"""

from pathlib import Path

from timing import best_of  # bench/timing.py, beside this script

from mocapshape.io.bvh import read_bvh
from mocapshape.operations.closing import close

ROOT = Path(__file__).resolve().parents[1]
CASES = [
    ("CMU 12_01 walk, 500 frames", ROOT / "data/fixtures/cmu_12_01_walk.bvh", (1, 501)),
    ("SFU cartwheel, 2111 frames", ROOT.parent / "shared/bvh/sfu_beeveeh/0007_Cartwheel001.bvh", (0, None)),
]


def main():
    print(
        f"{'motion':30} {'root':7} {'time s':>7} {'iters':>5} {'gap before rad':>14} {'gap after rad':>13} "
        f"{'|u-q0|/|q0|':>11}"
    )
    target = None
    for name, path, frames in CASES:
        if not path.is_file():
            print(f"{name:30} skipped: {path} not present")
            continue
        motion = read_bvh(path, warnings=[]).frames(*frames)
        for root in ("travel", "closed"):
            seconds, result, _ = best_of(3, lambda motion=motion, root=root: close(motion, root=root, tolerance=1e-7))
            report = result.report()
            print(
                f"{name:30} {root:7} {seconds:7.3f} {result.iterations:5d} {report['max_rotation_error_before']:14.3g} "
                f"{report['max_rotation_error_after']:13.3g} {result.relative_change:11.4f}"
            )
            if target is None:
                target = (seconds, report["max_rotation_error_after"])
    if target:
        verdict = "PASS" if target[0] < 2 and target[1] <= 1e-6 else "FAIL"
        print(
            f"\n{verdict}  500-frame walk closed to {target[1]:.2g} rad (<= 1e-6) in {target[0]:.3f} s (target < 2 s)"
        )


if __name__ == "__main__":
    main()
