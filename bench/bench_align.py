"""Benchmark elastic alignment: mocapshape's DP (full and coarse-to-fine) vs fdasrsf's DP vs dtaidistance DTW.

Data: two windows of cmu_assimp/01_01.bvh (CMU 31-joint cgspeed skeleton, 120 fps): the first motion is frames
1..N (frame 0 is a T-pose), the second frames 1000..1000+N-1, N frames each. They are prepared with
Metric(analysis_rate=0, cutoff=6): the 6 Hz Gaussian filter on the group, but no resampling (rate 0 keeps each
file's own frames), so the node SRV q (PreparedMotion.q) has exactly one node per frame: N nodes, N - 1 intervals,
linear between nodes (bone-directions geometry, free-heading configuration of Metric(); the DP itself is run on
the q's as they are, without a heading search). Sizes N = 250, 500, 1000 nodes. Every method sees the same q's;
its warp is judged by mocapshape.elastic.warp_distance, the exact value of ||q0 - (q1 o phi) sqrt(phi')|| for any
piecewise-linear warp on node SRVs with our weighted norm; "ratio" is that over our full DP's distance.
  mocapshape  elastic_distance(q0, q1, diagonal, coarse_to_fine=False) (the full table) and with the default
           coarse_to_fine=True (half-resolution guides, a band, widened until the optimum is inside it); 35 slopes
           (max_step 7) plus the flat steps (pauses and jumps).
  fdasrsf  curve_functions.optimum_reparam_curve(Q0, Q1, lam=0, method="DP") on Q = (q * sqrt(diagonal)).T, shape
           (d, N): the N node values, which sit at linspace(0, 1, N). Its gamma (length N, on linspace(0, 1, N))
           warps the SECOND argument, so our warp is Warp(linspace(0, 1, N), gamma). Run once per size; a size
           whose projected time (O(N^2) from the last size run) exceeds 300 s is skipped.
  DTW      dtw_ndim.warping_path(q0 * sqrt(diagonal), q1 * sqrt(diagonal), use_c=True): per-node vectors, so its
           Euclidean metric is ours. Path pairs (i, j) -> node positions (i / (N0 - 1), j / (N1 - 1)); the j's of
           each i are averaged, then the t's of each repeated phi value, so the knots rise strictly in both; (0, 0)
           and (1, 1) are added where missing (a pause or a jump at an end, priced exactly by warp_distance).
Times: perf_counter, best of 7 (fdasrsf: 3, its single runs spread from 6 to 10 s at 500 nodes here; the lafan
alignment: 3). The machine has 2 cores shared with other work, so times are noisy; best-of keeps the least
disturbed run. Then the targets, including aligning the
7184-frame lafan_bvhtools/test.bvh (30 fps, so about 14 400 nodes at the default 60 Hz analysis rate) to a
time-warped copy of itself, motion.sample(phi * (n - 1)) with phi(t) = t + 0.05 sin(2 pi t), via mocapshape.align
with Metric() in a fresh subprocess (for its peak RSS); the warp error is |frames_of_moving - phi^-1 * (n - 1)|.

Run from the repo root:  .venv/bin/python bench/bench_align.py
"""

import json
import resource
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
from timing import best_of  # bench/timing.py, beside this script

from mocapshape import Metric, Warp, align
from mocapshape.elastic import FULL_TABLE_CELLS, elastic_distance, warp_distance
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.prepared import configuration_for, prepare

SHARED = Path(__file__).resolve().parents[1].parent / "shared/bvh"
SIZES, FIRST_START, SECOND_START, FDASRSF_BUDGET = (250, 500, 1000), 1, 1000, 300.0
METRIC = Metric(analysis_rate=0, cutoff=6)
FULL, CTF = "mocapshape full DP", "mocapshape coarse-to-fine"
FDASRSF, DTW, NO_WARP = "fdasrsf DP", "dtaidistance DTW (C)", "no warp (d_P)"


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
    path = dtw_ndim.warping_path(np.ascontiguousarray(q0 * scale), np.ascontiguousarray(q1 * scale), use_c=True)
    i, j = np.array(path, float).T
    t, inverse = np.unique(i / (len(q0) - 1), return_inverse=True)
    phi = np.bincount(inverse, j / (len(q1) - 1)) / np.bincount(inverse)
    phi, inverse = np.unique(phi, return_inverse=True)
    t = np.bincount(inverse, t) / np.bincount(inverse)
    if t[0] > 0 or phi[0] > 0:
        t, phi = np.r_[0.0, t], np.r_[0.0, phi]
    if t[-1] < 1 or phi[-1] < 1:
        t, phi = np.r_[t, 1.0], np.r_[phi, 1.0]
    return Warp(t, phi)


def available(module):
    try:
        __import__(module)
        return True
    except ImportError as error:
        print(f"{module} cannot be imported ({error}); pip install -e '.[bench]' -- its row is left out")
        return False


def lafan_worker():
    """In a fresh process: align test.bvh to a warped copy; time, peak (tracemalloc, maxrss), warp error."""
    motion = read_bvh(SHARED / "lafan_bvhtools/test.bvh", warnings=[])
    n = motion.frame_count
    theta = np.arange(n) / (n - 1)
    phi = theta + 0.05 * np.sin(2 * np.pi * theta)
    warped = motion.sample(phi * (n - 1))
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
                "fps": motion.fps,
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
    configuration = configuration_for(motion, METRIC)
    w = configuration.diagonal
    print(
        f"01_01.bvh: {motion.frame_count} frames at {motion.fps:.0f} fps; windows of N frames from frames "
        f"{FIRST_START} and {SECOND_START}; Metric(analysis_rate=0, cutoff=6): N nodes per window, d = {len(w)}"
    )
    methods = {FULL: (ours(False), 7), CTF: (ours(True), 7)}
    if available("fdasrsf"):
        methods[FDASRSF] = (fdasrsf_warp, 3)
    if available("dtaidistance"):
        methods[DTW] = (dtw_warp, 7)
    warm = prepare(motion.frames(1, 60), configuration=configuration).q
    for name, (method, _) in methods.items():  # compile / load once before timing
        if name != FDASRSF:
            method(warm, warm[::-1].copy(), w)
    results, last_fdasrsf, refinements = {}, None, {}  # (method, N) -> (seconds, distance) or a text
    for n in SIZES:
        a = prepare(motion.frames(FIRST_START, FIRST_START + n), configuration=configuration)
        b = prepare(motion.frames(SECOND_START, SECOND_START + n), configuration=configuration)
        assert len(a.q) == len(b.q) == n, (a.q.shape, b.q.shape)
        for name, (method, repeats) in methods.items():
            if name == FDASRSF and last_fdasrsf:
                projected = last_fdasrsf[1] * (n / last_fdasrsf[0]) ** 2
                if projected > FDASRSF_BUDGET:
                    results[name, n] = f"skipped (projected {projected:.0f} s)"
                    continue
            seconds, warp, _ = best_of(repeats, method, a.q, b.q, w)
            results[name, n] = (seconds, warp_distance(a.q, b.q, w, warp))
            if name == FDASRSF:
                last_fdasrsf = (n, seconds)
        refinements[n] = elastic_distance(a.q, b.q, w).refinements
        results[NO_WARP, n] = (None, warp_distance(a.q, b.q, w, Warp.identity()))
    rows = list(methods) + [NO_WARP]

    print(f"\n{'':27}" + "".join(f"| N = {n} nodes".ljust(33) for n in SIZES))
    print(f"{'method':27}" + f"| {'time s':>9} {'distance':>10} {'ratio':>7}   " * len(SIZES))
    for name in rows:
        cells = []
        for n in SIZES:
            value = results.get((name, n), "not run")
            if isinstance(value, str):
                cells.append(f"| {value:<31}")
                continue
            ratio = value[1] / results[FULL, n][1]
            seconds = "-" if value[0] is None else f"{value[0]:.4f}"
            cells.append(f"| {seconds:>9} {value[1]:>10.4f} {ratio:>7.4f}   ")
        print(f"{name:27}" + "".join(cells))
    print(
        "coarse-to-fine band refinements: "
        + ", ".join(f"N = {n}: {refinements[n]}" for n in SIZES)
        + "; "
        + ", ".join(
            f"N = {n}: {'full table (<= FULL_TABLE_CELLS)' if n * n <= FULL_TABLE_CELLS else 'banded'}" for n in SIZES
        )
    )

    print("\nTargets:")
    get = lambda name, n: results[name, n] if isinstance(results.get((name, n)), tuple) else (np.nan, np.nan)
    checks = []
    (t_full, d_full), (t_ctf, _), (t_fda, d_fda) = get(FULL, 500), get(CTF, 500), get(FDASRSF, 500)
    t_dtw = get(DTW, 500)[0]
    checks.append(
        (
            t_ctf <= t_dtw,
            f"500: coarse-to-fine time <= dtaidistance DTW time: {t_ctf:.4f} s vs {t_dtw:.4f} s ({t_ctf / t_dtw:.2f}x)",
        )
    )
    checks.append(
        (
            t_fda / t_full >= 300,
            f"500: full DP >= 300x faster than fdasrsf DP: {t_fda / t_full:.1f}x ({t_full:.4f} s vs {t_fda:.2f} s)",
        )
    )
    checks.append((d_full <= d_fda, f"500: full DP distance <= fdasrsf's: {d_full:.4f} vs {d_fda:.4f}"))
    for n in SIZES:
        d_full, d_ctf = get(FULL, n)[1], get(CTF, n)[1]
        checks.append(
            (d_ctf <= 1.01 * d_full, f"{n}: coarse-to-fine within 1% of full DP: {100 * (d_ctf / d_full - 1):+.3f}%")
        )
    done = subprocess.run([sys.executable, __file__, "--lafan"], capture_output=True, text=True, timeout=900)
    if done.returncode:
        checks.append((False, f"lafan alignment failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}"))
    else:
        r = json.loads(done.stdout.strip().splitlines()[-1])
        what = f"lafan test.bvh ({r['frames']} frames, {r['fps']:.0f} fps) vs warped copy, align"
        checks.append(
            (
                r["time"] < 5,
                f"{what} time < 5 s: {r['time']:.2f} s (best of 3; all: "
                + ", ".join(f"{t:.2f}" for t in r["times"])
                + ")",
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
        checks.append(
            (
                r["mae"] < 1,
                f"{what} warp error mean < 1 frame: {r['mae']:.3f} frames (max {r['max_error']:.3f}; distance "
                f"{r['before']:.3f} unaligned -> {r['after']:.3f} aligned)",
            )
        )
    for passed, text in checks:
        print(f"  {'PASS' if passed else 'FAIL'}  {text}")  # a missing number is nan, and fails


if __name__ == "__main__":
    lafan_worker() if sys.argv[1:2] == ["--lafan"] else main()
