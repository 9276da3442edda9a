"""Benchmark elastic alignment: mocapshape's DP (full and coarse-to-fine) vs fdasrsf's DP vs dtaidistance DTW.

Data: cmu_assimp/01_01.bvh (CMU 31-joint cgspeed skeleton, 120 fps). cmu_pybvh/cmu_12_01_walk.bvh has other
joint names (LFingers vs LeftHandIndex1) and only 524 frames, so both motions are windows of 01_01: q0 from frames
1..N (frame 0 is a T-pose), q1 from frames 1000..1000+N, N + 1 frames each, no resampling, so N SRV pieces
(d = 96, Metric() weights). Every method sees the same q's; its warp is judged by warp_distance, i.e. exactly
||q0 - (q1 o phi) sqrt(phi')|| with our weighted norm; "ratio" is that over our full DP's distance.
  fdasrsf  curve_functions.optimum_reparam_curve(Q0, Q1, lam=0, method="DP") on Q = (q * sqrt(w)).T, shape (d, N):
           the N piece values taken as samples on linspace(0, 1, N). Its gamma warps the SECOND argument
           (Q1 o gamma sqrt(gamma') ~ Q0, checked on a synthetic warp), so our warp is Warp(linspace(0, 1, N), gamma).
           Skipped at a size whose projected time (O(N^2) from the last run) exceeds 300 s.
  DTW      dtw_ndim.warping_path(q0 * sqrt(w), q1 * sqrt(w), include_distance=True, use_c=True), per-frame
           vectors. Path pairs (i, j) -> piece centres ((i + .5) / N0, (j + .5) / N1); the j's of each i are averaged,
           then the t's of each repeated phi value, so the knots (plus (0, 0), (1, 1)) rise strictly in both.
Times: perf_counter, best of 7 (fdasrsf: 1; the 7184-frame alignment: 3). Then target checks, including aligning
the 7184-frame lafan_bvhtools/test.bvh to a time-warped copy of itself (in a fresh subprocess, for its peak RSS).

Run from the repo root:  .venv/bin/python bench/bench_align.py
"""

import json
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from mocapshape import align
from mocapshape.bvh import read_bvh
from mocapshape.elastic import FULL_TABLE_CELLS, Warp, elastic_distance, warp_distance
from mocapshape.prepared import prepare

SHARED = Path(__file__).resolve().parents[1].parent / "shared/bvh"
SIZES, SECOND_START, FDASRSF_BUDGET = (250, 500, 1000), 1000, 300.0


def best_of(repeats, function, *args):
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function(*args)
        times.append(time.perf_counter() - start)
    return min(times), result, times


def ours(coarse_to_fine):
    return lambda q0, q1, w: elastic_distance(q0, q1, w, coarse_to_fine=coarse_to_fine).warp


def fdasrsf_warp(q0, q1, w):
    from fdasrsf.curve_functions import optimum_reparam_curve

    scale = np.sqrt(w)
    gamma = optimum_reparam_curve(
        np.ascontiguousarray((q0 * scale).T), np.ascontiguousarray((q1 * scale).T), lam=0.0, method="DP"
    )
    return Warp(np.linspace(0, 1, len(q0)), np.asarray(gamma, float))


def dtw_warp(q0, q1, w):
    from dtaidistance import dtw_ndim

    scale = np.sqrt(w)
    path, _ = dtw_ndim.warping_path(
        np.ascontiguousarray(q0 * scale), np.ascontiguousarray(q1 * scale), include_distance=True, use_c=True
    )
    i, j = np.array(path).T
    t, inverse = np.unique((i + 0.5) / len(q0), return_inverse=True)
    phi = np.bincount(inverse, (j + 0.5) / len(q1)) / np.bincount(inverse)
    phi, inverse = np.unique(phi, return_inverse=True)
    t = np.bincount(inverse, t) / np.bincount(inverse)
    return Warp(np.r_[0.0, t, 1.0], np.r_[0.0, phi, 1.0])


def available(module):
    try:
        __import__(module)
        return True
    except ImportError as error:
        print(f"{module} cannot be imported ({error}); pip install {module} -- its row is left out")
        return False


def lafan_worker():
    """In a fresh process: align test.bvh to a warped copy; time, peak (tracemalloc, maxrss), warp error."""
    motion = read_bvh(SHARED / "lafan_bvhtools/test.bvh", warnings=[])
    mc, n = prepare(motion), motion.frame_count
    theta = np.arange(n) / (n - 1)
    phi = theta + 0.05 * np.sin(2 * np.pi * theta)
    c = mc.configuration.space.sample(mc.curve, phi * (n - 1))
    warped = motion.with_pose(*c.points)
    del mc, c
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    seconds, alignment, times = best_of(3, align, motion, warped)
    frames = alignment.frames_of_moving
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    tracemalloc.start()
    align(motion, warped)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    error = np.abs(frames - np.interp(theta, phi, theta) * (n - 1))
    print(
        json.dumps(
            {
                "frames": n,
                "time": seconds,
                "times": times,
                "traced": peak,
                "rss": rss,
                "rss_before": rss_before,
                "mae": error.mean(),
                "max_error": error.max(),
                "before": alignment.before,
                "after": alignment.after,
            }
        )
    )


def main():
    motion = read_bvh(SHARED / "cmu_assimp/01_01.bvh", warnings=[])
    other = read_bvh(SHARED / "cmu_pybvh/cmu_12_01_walk.bvh", warnings=[])
    same = motion.skeleton.joint_names == other.skeleton.joint_names
    print(
        f"01_01 vs 12_01 joint names equal: {same} ({motion.skeleton.first_difference(other.skeleton)}); "
        f"using 01_01 frames 1..N vs {SECOND_START}..{SECOND_START}+N"
    )
    methods = {"mocapshape full DP": (ours(False), 7), "mocapshape coarse-to-fine": (ours(True), 7)}
    if available("fdasrsf"):
        methods["fdasrsf DP (63 steps)"] = (fdasrsf_warp, 1)
    if available("dtaidistance"):
        methods["dtaidistance DTW (C)"] = (dtw_warp, 7)
    results, last_fdasrsf = {}, None  # (method, N) -> (seconds, distance) or a text
    for n in SIZES:
        a = prepare(motion.frames(1, n + 2))
        b = prepare(motion.frames(SECOND_START, SECOND_START + n + 1))
        w = a.diagonal
        for name, (method, repeats) in methods.items():
            if name.startswith("fdasrsf") and last_fdasrsf:
                projected = last_fdasrsf[1] * (n / last_fdasrsf[0]) ** 2
                if projected > FDASRSF_BUDGET:
                    results[name, n] = f"skipped (projected {projected:.0f} s)"
                    continue
            seconds, warp, _ = best_of(repeats, method, a.q, b.q, w)
            results[name, n] = (seconds, warp_distance(a.q, b.q, w, warp))
            if name.startswith("fdasrsf"):
                last_fdasrsf = (n, seconds)
        results["no warp (d_P)", n] = (None, warp_distance(a.q, b.q, w, Warp.identity()))
    rows = list(methods) + ["no warp (d_P)"]

    print(f"\n{'':27}" + "".join(f"| {n} frames (N = {n} SRV pieces)".ljust(33) for n in SIZES))
    print(f"{'method':27}" + f"| {'time s':>9} {'distance':>10} {'ratio':>7}   " * len(SIZES))
    for name in rows:
        cells = []
        for n in SIZES:
            value = results.get((name, n), "not run")
            if isinstance(value, str):
                cells.append(f"| {value:<30}")
                continue
            ratio = value[1] / results["mocapshape full DP", n][1]
            seconds = "-" if value[0] is None else f"{value[0]:.4f}"
            cells.append(f"| {seconds:>9} {value[1]:>10.4f} {ratio:>7.4f}   ")
        print(f"{name:27}" + "".join(cells))
    for n in SIZES:
        if (n + 1) ** 2 <= FULL_TABLE_CELLS:
            print(
                f"(at {n}: {(n + 1) ** 2} cells <= FULL_TABLE_CELLS = {FULL_TABLE_CELLS}, so coarse-to-fine IS the "
                "full DP)"
            )

    print("\nTargets:")
    get = lambda name, n: results.get((name, n)) if isinstance(results.get((name, n)), tuple) else (np.nan, np.nan)
    checks = []
    full, fda = get("mocapshape full DP", 500), get("fdasrsf DP (63 steps)", 500)
    checks.append(
        (
            fda[0] / full[0] >= 100,
            f"500: full DP >= 100x faster than fdasrsf DP: {fda[0] / full[0]:.1f}x ({full[0]:.3f} s vs {fda[0]:.2f} s)",
        )
    )
    checks.append((full[1] <= fda[1], f"500: full DP distance <= fdasrsf's: {full[1]:.4f} vs {fda[1]:.4f}"))
    for n in SIZES:
        (_t_full, d_full), (t_ctf, d_ctf) = get("mocapshape full DP", n), get("mocapshape coarse-to-fine", n)
        t_dtw = get("dtaidistance DTW (C)", n)[0]
        if (n + 1) ** 2 > FULL_TABLE_CELLS:
            checks.append(
                (
                    d_ctf <= 1.01 * d_full,
                    f"{n}: coarse-to-fine within 1% of full DP: {100 * (d_ctf / d_full - 1):+.3f}%",
                )
            )
            checks.append(
                (
                    t_ctf <= 2 * t_dtw,
                    f"{n}: coarse-to-fine time <= 2x DTW's: {t_ctf:.4f} s vs {t_dtw:.4f} s ({t_ctf / t_dtw:.1f}x)",
                )
            )
    done = subprocess.run([sys.executable, __file__, "--lafan"], capture_output=True, text=True, timeout=600)
    if done.returncode:
        checks.append((False, f"lafan alignment failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}"))
    else:
        r = json.loads(done.stdout.strip().splitlines()[-1])
        what = f"lafan test.bvh ({r['frames']} frames) vs warped copy, align_time"
        checks.append(
            (
                r["time"] < 5,
                f"{what} < 5 s: {r['time']:.2f} s (best of 3; all: " + ", ".join(f"{t:.2f}" for t in r["times"]) + ")",
            )
        )
        checks.append((r["traced"] < 1e9, f"{what} peak < 1 GB, tracemalloc: {r['traced'] / 1e6:.0f} MB"))
        checks.append(
            (
                r["rss"] < 1e9,
                f"{what} peak < 1 GB, maxrss of the whole process: {r['rss'] / 1e6:.0f} MB "
                f"(after reading + warping, before aligning: {r['rss_before'] / 1e6:.0f} MB)",
            )
        )
        print(
            f"  info  lafan recovered warp vs truth phi^-1: mean |error| {r['mae']:.3f} frames, max "
            f"{r['max_error']:.3f}; distance {r['before']:.3f} unaligned -> {r['after']:.3f} aligned"
        )
    for passed, text in checks:
        print(f"  {'PASS' if passed else 'FAIL'}  {text}")  # a missing number is nan, and fails


if __name__ == "__main__":
    lafan_worker() if sys.argv[1:2] == ["--lafan"] else main()
