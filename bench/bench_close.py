"""Loops: the window `close` finds, and how far the loop moves the motion, on every walk of ../shared/bvh; then the
time and iterations to close a 500-frame 31-joint walk to 1e-7 rad (target: under 2 s).

Run: .venv/bin/python bench/bench_close.py   (from the repository root; `make bench` runs it)

Part 1, per walk (whole files, no range; the CMU cgspeed T-pose frame 0 included), before (`--whole`, the
behaviour before loop windows) and after (the default, `window="auto"`): the loop window (frames, whole gait
cycles), the pose change (mean and max over frames and rotation joints of the angle between each loop frame and
the input frame it comes from, degrees), the seam step (largest joint's turn from the loop's last frame into its
first, degrees) against the clip's own 99th percentile of that per frame, and how many joints step more at the seam
than their own 99th percentile. Targets: mean <= 3, max <= 20, step <= p99. The last columns are the loop without
footplant enforcement (the flow alone). Part 2 as before: timing. `--loops-only` skips part 2.
"""

import sys
import time
from pathlib import Path

import numpy as np
from timing import best_of  # bench/timing.py, beside this script

from mocapshape.io.bvh import read_bvh
from mocapshape.operations.closing import close
from mocapshape.operations.pose import pose_change

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared/bvh"
CASES = [
    ("CMU 12_01 walk, 500 frames", ROOT / "data/fixtures/cmu_12_01_walk.bvh", (1, 501)),
    ("SFU cartwheel, 2111 frames", SHARED / "sfu_beeveeh/0007_Cartwheel001.bvh", (0, None)),
]


def walks() -> list[Path]:
    """Every walk of the shared corpus by its file name (MANIFEST.md): Xia content 01, CMU 12_01 and 131_01,
    Bandai-Namco 1 and 2 `walk` (not the walk-turns), and the fixture walks."""
    patterns = [
        "xia_dme/*_01_*.bvh",
        "cmu_pybvh/cmu_12_01_walk.bvh",
        "cmu131_bvh11/131_01.bvh",
        "bandai1/dataset-1_walk_*.bvh",
        "bandai2_classes/dataset-2_walk_*.bvh",
    ]
    found = [path for pattern in patterns for path in sorted(SHARED.glob(pattern))]
    return found + [ROOT / "data/fixtures/cmu_12_01_walk.bvh", ROOT / "data/fixtures/cmu_131_01_walk.bvh"]


def angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    from mocapshape.geometry import so3

    return np.degrees(np.linalg.norm(so3.log(np.swapaxes(a, -1, -2) @ b), axis=-1))


def measure(motion, window: str, footplants: bool = True) -> dict:
    seconds = time.perf_counter()
    result = close(motion, window=window, footplants=footplants)
    seconds = time.perf_counter() - seconds
    loop, chosen = result.motion, result.window
    change = pose_change(loop, motion[chosen.start : chosen.start + loop.frame_count])
    rotations, looped = motion.rotations(), loop.rotations()
    steps = angles(rotations[:-1], rotations[1:])  # the whole clip's own steps (frames - 1, joints)
    seam = angles(looped[-1], looped[0])
    joint_p99 = np.percentile(steps, 99, axis=0)
    return {
        "window": f"{chosen.start}:{chosen.stop}",
        "cycles": chosen.cycles if chosen.method == "contacts" else chosen.method[:4],
        "mean": change.mean,
        "max": change.max,
        "step": float(seam.max()),
        "p99": float(np.percentile(steps.max(axis=1), 99)),
        "over": int(np.sum(seam > np.maximum(joint_p99, 1e-9))),
        "seconds": seconds,
    }


def loops() -> bool:
    print(
        f"{'walk':36} {'frames':>6} | {'before (--whole)':^30} | {'after (default: loop window)':^52} | ok | "
        "after, --no-footplants\n"
        f"{'':36} {'':>6} | {'mean':>5} {'max':>6} {'step':>5} {'p99':>5} {'>p99':>4} | {'window':>9} {'cyc':>4} "
        f"{'mean':>5} {'max':>6} {'step':>5} {'p99':>5} {'>p99':>4} {'time s':>6} |    | {'mean':>5} {'max':>6}"
    )
    passed = True
    paths = walks()
    if not SHARED.is_dir():
        print(f"(shared corpus {SHARED} not present: fixtures only)")
    for path in paths:
        motion = read_bvh(path, warnings=[])
        before, after = measure(motion, "whole"), measure(motion, "auto")
        plain = measure(motion, "auto", footplants=False)
        ok = after["mean"] <= 3 and after["max"] <= 20 and after["step"] <= after["p99"]
        passed &= ok
        name = f"{path.parent.name}/{path.name}"[-36:]
        print(
            f"{name:36} {motion.frame_count:6d} | {before['mean']:5.2f} {before['max']:6.1f} {before['step']:5.1f} "
            f"{before['p99']:5.1f} {before['over']:4d} | {after['window']:>9} {after['cycles']!s:>4} "
            f"{after['mean']:5.2f} {after['max']:6.1f} {after['step']:5.1f} {after['p99']:5.1f} {after['over']:4d} "
            f"{after['seconds']:6.2f} | {'yes' if ok else 'NO ':3} | {plain['mean']:5.2f} {plain['max']:6.1f}"
        )
    print(f"\n{'PASS' if passed else 'FAIL'}  every walk: pose change mean <= 3 deg, max <= 20 deg, seam step <= p99\n")
    return passed


def timing() -> None:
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
            seconds, result, _ = best_of(
                3, lambda motion=motion, root=root: close(motion, root=root, tolerance=1e-7, window="whole")
            )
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


def main():
    loops()
    if "--loops-only" not in sys.argv:
        timing()


if __name__ == "__main__":
    main()
