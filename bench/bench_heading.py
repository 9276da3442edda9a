"""The free heading as a global minimum: free <= fixed, coarse-to-fine against the exact DP, and symmetry.

Run: .venv/bin/python bench/bench_heading.py [--pairs N] [--jobs J]   (from the repository root; `make bench` runs it)

Data: ../shared/bvh/bandai2_classes (100 clips, 4,950 pairs) and windows of the 120 fps clips: the Xia clips
(frames 1..end) with windows of cmu_pybvh/cmu_12_01_walk.bvh (360 frames every 160), windows of the two
cmu131_bvh11 clips (360 frames every 180) and of cmu_assimp/01_01.bvh (360 frames every 180), each group of one
skeleton and prepared in its first clip's configuration under Metric() (bone directions, 60 Hz analysis curve,
6 Hz cutoff). A set that is absent is reported and left out. For every pair (a, b) of a group, through
compare_srvs (the one comparison path of distance, align, blend and batch):
  free      the default, Metric(): d(a, b), and d(b, a) from the other side;
  fixed     Metric(heading="fixed"): d(a, b);
  exact     Metric(coarse_to_fine=False) (the full DP table, --exact): d(a, b).
Reported per group: pairs with free > fixed + 1e-9 (the target is 0), the worst free / fixed, the worst
|free / exact - 1| (target 1 %), the worst |d(a, b) - d(b, a)| (target 1e-9), each with its pair; and the time per
pair of the default. --pairs N takes the first N pairs of each group (default: all).
"""

import argparse
import itertools
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import mocapshape
from mocapshape import Metric
from mocapshape.operations.comparison import compare_srvs
from mocapshape.operations.prepared import configuration_for, prepare

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "bvh"
FREE, FIXED, EXACT = Metric(), Metric(heading="fixed"), Metric(coarse_to_fine=False)


def windows(path: Path, length: int, step: int) -> list:
    motion = mocapshape.read(path, warnings=[])
    return [motion[start : start + length] for start in range(1, motion.frame_count - length + 1, step)]


def groups() -> dict[str, list]:
    """Motions of one skeleton per group (see the module docstring); absent sets are left out."""
    found: dict[str, list] = {}
    bandai = sorted((SHARED / "bandai2_classes").glob("*.bvh"))
    if bandai:
        found["bandai2"] = [mocapshape.read(p, warnings=[]) for p in bandai]
    xia, walk = sorted((SHARED / "xia_dme").glob("*.bvh")), SHARED / "cmu_pybvh/cmu_12_01_walk.bvh"
    if xia and walk.is_file():
        found["xia + cmu walk"] = [mocapshape.read(p, warnings=[])[1:] for p in xia] + windows(walk, 360, 160)
    cmu131 = sorted((SHARED / "cmu131_bvh11").glob("*.bvh"))
    if cmu131:
        found["cmu131"] = [w for p in cmu131 for w in windows(p, 360, 180)]
    if (SHARED / "cmu_assimp/01_01.bvh").is_file():
        found["cmu 01_01"] = windows(SHARED / "cmu_assimp/01_01.bvh", 360, 180)
    for name in ("bandai2", "xia + cmu walk", "cmu131", "cmu 01_01"):
        if name not in found:
            print(f"{name}: not present under {SHARED}; left out")
    return found


_WORK: dict = {}


def _init(qs, anchors, diagonal, heading):
    _WORK.update(qs=qs, anchors=anchors, diagonal=diagonal, heading=heading)


def measure(pair: tuple[int, int]) -> tuple[int, int, float, float, float, float, float]:
    """(i, j, free d(a, b), free d(b, a), fixed, exact, seconds of the default d(a, b))."""
    i, j = pair
    qs, anchors, diagonal, heading = _WORK["qs"], _WORK["anchors"], _WORK["diagonal"], _WORK["heading"]

    def d(x, y, metric):
        return compare_srvs(qs[x], qs[y], diagonal, metric, heading=heading, anchors=(anchors[x], anchors[y]))

    start = time.perf_counter()
    free = d(i, j, FREE)
    seconds = time.perf_counter() - start
    return i, j, free.distance, d(j, i, FREE).distance, d(i, j, FIXED).distance, d(i, j, EXACT).distance, seconds


def sweep(name: str, motions: list, pairs_limit: int | None, jobs: int) -> dict:
    configuration = configuration_for(motions[0], FREE)
    prepared = [prepare(m, configuration=configuration) for m in motions]
    qs, anchors = [p.q for p in prepared], [p.anchors for p in prepared]
    labels = [f"{Path(str(m.source)).name}#{k}" for k, m in enumerate(motions)]
    pairs = list(itertools.combinations(range(len(qs)), 2))[:pairs_limit]
    arguments = (qs, anchors, configuration.diagonal, configuration.heading)
    _init(*arguments)
    measure(pairs[0])  # load the compiled kernels before the workers fork, so that no pair's time includes them
    start = time.perf_counter()
    if jobs > 1:
        with ProcessPoolExecutor(jobs, initializer=_init, initargs=arguments) as pool:
            rows = list(pool.map(measure, pairs, chunksize=16))
    else:
        rows = [measure(p) for p in pairs]
    wall = time.perf_counter() - start
    i, j, free, back, fixed, exact, seconds = (np.array(column) for column in zip(*rows))
    above = free - fixed
    ratio = free / np.maximum(exact, 1e-300) - 1
    asym = np.abs(free - back)
    report = {
        "pairs": len(rows),
        "free > fixed + 1e-9": int(np.sum(above > 1e-9)),
        "free below fixed": int(np.sum(free < fixed - 1e-9)),
        "ms per pair (default, one process)": 1e3 * float(np.mean(seconds)),
    }

    def worst(values, label):
        k = int(np.argmax(values))
        pair = (labels[int(i[k])], labels[int(j[k])], len(qs[int(i[k])]), len(qs[int(j[k])]))
        return f"{label}: {pair}"

    print(f"\n{name}: {len(rows)} pairs in {wall:.1f} s ({jobs} processes)")
    print(f"  free > fixed + 1e-9: {report['free > fixed + 1e-9']} pairs; free < fixed on {report['free below fixed']}")
    k = int(np.argmax(free / np.maximum(fixed, 1e-300)))
    print(f"  worst free / fixed {free[k] / fixed[k]:.6f} " + worst(free / np.maximum(fixed, 1e-300), "at"))
    print(
        f"  coarse-to-fine / exact: worst excess {100 * ratio.max():+.3f} %, worst deficit {100 * ratio.min():+.3f} %"
    )
    print("  " + worst(np.abs(ratio), "worst |ctf / exact - 1| at"))
    print(f"  worst |d(a, b) - d(b, a)| {asym.max():.3g} " + worst(asym, "at"))
    print(f"  default free heading: {report['ms per pair (default, one process)']:.2f} ms per pair (one process)")
    report.update(worst_excess=float(ratio.max()), worst_deficit=float(ratio.min()), asymmetry=float(asym.max()))
    return report


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=None, help="first N pairs of each group (default all)")
    parser.add_argument("--jobs", type=int, default=2)
    options = parser.parse_args()
    reports = {name: sweep(name, motions, options.pairs, options.jobs) for name, motions in groups().items()}
    if not reports:
        print("no corpus present; nothing to measure")
        return 0
    ok = all(
        r["free > fixed + 1e-9"] == 0 and max(r["worst_excess"], -r["worst_deficit"]) <= 0.01 and r["asymmetry"] <= 1e-9
        for r in reports.values()
    )
    print("\ntargets (0 pairs free > fixed, ctf within 1 % of exact, symmetric to 1e-9):", "PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
