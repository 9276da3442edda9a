"""Batch distances and 1-NN classification: mocapshape's metrics vs the previous release vs DTW baselines.

Run: .venv/bin/python bench/bench_batch.py   (from the repository root; `make bench` runs it)

Data: ../shared/bvh/bandai2_classes (100 clips, 10 classes, label = the text after "dataset-2_") and
../shared/bvh/bandai1 (24 clips, label after "dataset-1_"); a set that is absent is reported and left out. Each
row is one method; for each, the leave-one-out 1-nearest-neighbour accuracy (ties to the lower index) on both
sets, the wall time of the whole bandai2 matrix (reading, preparing and all 4950 pairs) with 2 worker processes
(jobs=2; the DTW rows use dtaidistance's OpenMP on the same 2 cores), and the time per pair of one core,
2 * wall / pairs. One run, side by side; the machine's 2 cores are shared, so times are noisy: the CPU time
(user + system of the process and its pool workers) per pair is printed beside them, with the load average.
  a-d  mocapshape.distance_matrix(entries, metric, jobs=2) with Metric() (bone directions, free heading, 60 Hz
       analysis rate, 6 Hz cutoff), Metric(heading="fixed"), Metric(geometry="rotations") and
       Metric(geometry="rotations", heading="fixed").
  e    "today's settings": the previous release (commit f465d62), extracted with git archive into a temporary
       folder and run in a subprocess with PYTHONPATH set to it (so it cannot clash with this package):
       distance_report(entries, Settings(), jobs=2) (joint rotations, each file's own frames, no filter).
       Skipped when the git history is unavailable.
  f    DTW (dtaidistance dtw_ndim.distance_matrix_fast, C, squared-Euclidean inner distance) on root-relative joint
       positions: forward-kinematics positions of every joint and end site minus the position of the joint that
       carries the body (configuration_for(motion).carrier, the pelvis), divided by motion.body_height(), at
       each file's own frames, flattened per frame. The heading is fixed: DTW does no rotation search.
  g    The same DTW on each frame's local joint rotation matrices (motion.rotations(), flattened).
Then the targets (PASS/FAIL), the default's per-class accuracy on bandai2 and its misclassified files with their
nearest neighbours.
"""

import io
import json
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

from mocapshape import Metric, distance, distance_matrix
from mocapshape.batch import collect_inputs, nearest_neighbour_summary
from mocapshape.io.bvh import read_bvh
from mocapshape.operations.prepared import configuration_for

REPOSITORY = Path(__file__).resolve().parents[1]
SHARED = REPOSITORY.parent / "shared" / "bvh"
SETS = {
    "bandai2": (SHARED / "bandai2_classes", "dataset-2_([^_]+)_"),
    "bandai1": (SHARED / "bandai1", "dataset-1_([^_]+)_"),
}
TIMED = "bandai2"
PREVIOUS_RELEASE = "f465d62"
METRICS = {
    "a. mocapshape default (directions, free)": Metric(),
    "b. mocapshape directions, fixed heading": Metric(heading="fixed"),
    "c. mocapshape rotations, free heading": Metric(geometry="rotations"),
    "d. mocapshape rotations, fixed heading": Metric(geometry="rotations", heading="fixed"),
}
DEFAULT, DIR_FIXED, ROT_FREE, ROT_FIXED = METRICS
DIR_FREE = DEFAULT
OLD = "e. today's settings (release f465d62)"
DTW_POSITIONS = "f. DTW root-relative positions (heading fixed)"
DTW_ROTATIONS = "g. DTW local rotation matrices"

OLD_RUNNER = r"""
import json, resource, sys, time
import mocapshape
from mocapshape.analysis import Settings
from mocapshape.batch import collect_inputs, distance_report

sets = json.loads(sys.argv[1])
out = {"module": mocapshape.__file__}
first = collect_inputs([sets[0][1]], label_pattern=sets[0][2])[:3]
distance_report(first, Settings(), jobs=1)  # compile the kernels into the numba cache before timing
for name, folder, pattern in sets:
    entries = collect_inputs([folder], label_pattern=pattern)
    cpu = lambda: sum(sum(resource.getrusage(who)[:2]) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    start, start_cpu = time.perf_counter(), cpu()
    report = distance_report(entries, Settings(), jobs=2)
    seconds, cpu_seconds = time.perf_counter() - start, cpu() - start_cpu
    accuracy = report["classification"]["elastic"]["accuracy"]
    out[name] = {"seconds": seconds, "cpu": cpu_seconds, "accuracy": accuracy, "files": len(entries)}
print(json.dumps(out))
"""


def present_sets():
    sets = {}
    for name, (folder, pattern) in SETS.items():
        if folder.is_dir():
            sets[name] = collect_inputs([str(folder)], label_pattern=pattern)
        else:
            print(f"{name}: {folder} not present; its column is left out")
    return sets


def cpu_seconds():
    """User + system CPU time of this process and of its finished (waited-for) children, e.g. pool workers."""
    return sum(sum(resource.getrusage(who)[:2]) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))


def run_metric(entries, metric):
    start, start_cpu = time.perf_counter(), cpu_seconds()
    matrix = distance_matrix(entries, metric, jobs=2)
    return time.perf_counter() - start, cpu_seconds() - start_cpu, matrix


def previous_release(sets):
    """Accuracy (and bandai2 wall time) of the previous release's batch, run from a git archive in a subprocess."""
    try:
        archive = subprocess.run(
            ["git", "-C", str(REPOSITORY), "archive", PREVIOUS_RELEASE, "mocapshape"],
            capture_output=True,
            check=True,
            timeout=60,
        ).stdout
    except (OSError, subprocess.SubprocessError) as error:
        return f"skipped (no git history: {str(error).strip().splitlines()[-1] if str(error).strip() else error})"
    with tempfile.TemporaryDirectory() as folder:
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(folder, filter="data")
        arguments = [[name, str(SETS[name][0].resolve()), SETS[name][1]] for name in sets]
        done = subprocess.run(
            [sys.executable, "-c", OLD_RUNNER, json.dumps(arguments)],
            capture_output=True,
            text=True,
            cwd=folder,  # not the repository, whose own mocapshape would come first on sys.path
            env={**os.environ, "PYTHONPATH": folder},
            timeout=3600,
        )
        if done.returncode:
            return f"failed ({(done.stderr.strip().splitlines() or ['?'])[-1]})"
        result = json.loads(done.stdout.strip().splitlines()[-1])
        if not result["module"].startswith(folder):
            return f"failed (imported {result['module']}, not the archive)"
        return result


def position_features(motion):
    points = motion.world_positions()
    carrier = configuration_for(motion).carrier
    relative = (points - points[:, [carrier]]) / motion.body_height()
    return relative.reshape(len(points), -1)


def rotation_features(motion):
    rotations = motion.rotations()
    return rotations.reshape(len(rotations), -1)


def dtw_matrix(features):
    from dtaidistance import dtw_ndim

    matrix = dtw_ndim.distance_matrix_fast([np.ascontiguousarray(f, dtype=np.double) for f in features])
    matrix = np.minimum(matrix, matrix.T)  # symmetric whether or not only the upper triangle is filled
    np.fill_diagonal(matrix, 0.0)
    return matrix


def run_dtw(entries, motions, read_seconds, features_of):
    """(wall, cpu, accuracy) of DTW on ``features_of`` each motion; ``read_seconds`` = (wall, cpu) of reading."""
    start, start_cpu = time.perf_counter(), cpu_seconds()
    matrix = dtw_matrix([features_of(m) for m in motions])
    wall, cpu = read_seconds[0] + time.perf_counter() - start, read_seconds[1] + cpu_seconds() - start_cpu
    return wall, cpu, nearest_neighbour_summary(matrix, [e.label for e in entries])["accuracy"]


def main():
    sets = present_sets()
    if TIMED not in sets:
        print(f"skipped: {SETS[TIMED][0]} not present")
        return
    entries = sets[TIMED]
    labels = [e.label for e in entries]
    pairs = len(entries) * (len(entries) - 1) // 2
    frames = np.array([read_bvh(e.path, warnings=[]).frame_count for e in entries])
    print(
        f"{TIMED}: {len(entries)} clips, {len(set(labels))} classes, {pairs} pairs, frames {frames.min()}-"
        f"{frames.max()} (mean {frames.mean():.0f}); "
        + ", ".join(
            f"{name}: {len(e)} clips, {len({x.label for x in e})} classes" for name, e in sets.items() if name != TIMED
        )
        + f"; {os.cpu_count()} cores; load average (1, 5, 15 min) "
        + ", ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    walk = read_bvh(entries[0].path, warnings=[])
    for metric in METRICS.values():  # load the kernels once before timing
        distance(walk, walk[::2], metric)

    accuracy, seconds, cpu, matrices = {}, {}, {}, {}  # accuracy[(row, set)]; seconds, cpu [row] on the timed set
    for row, metric in METRICS.items():
        for name, set_entries in sets.items():
            wall, used, matrix = run_metric(set_entries, metric)
            accuracy[row, name] = matrix.classification()["elastic"]["accuracy"]
            if name == TIMED:
                seconds[row], cpu[row], matrices[row] = wall, used, matrix
        print(f"  done: {row} ({seconds[row]:.1f} s)", flush=True)

    old = previous_release(sets)
    old_note = old if isinstance(old, str) else None
    if not old_note:
        seconds[OLD], cpu[OLD] = old[TIMED]["seconds"], old[TIMED]["cpu"]
        for name in sets:
            accuracy[OLD, name] = old[name]["accuracy"]
    print(f"  done: {OLD} ({old_note or f'{seconds[OLD]:.1f} s'})", flush=True)

    try:
        import dtaidistance  # noqa: F401

        dtw_note = None
    except ImportError:
        dtw_note = "not installed (pip install -e '.[bench]')"
    if not dtw_note:
        for name, set_entries in sets.items():
            start, start_cpu = time.perf_counter(), cpu_seconds()
            motions = [read_bvh(e.path, warnings=[]) for e in set_entries]
            read_seconds = time.perf_counter() - start, cpu_seconds() - start_cpu
            for row, features_of in ((DTW_POSITIONS, position_features), (DTW_ROTATIONS, rotation_features)):
                wall, used, accuracy[row, name] = run_dtw(set_entries, motions, read_seconds, features_of)
                if name == TIMED:
                    seconds[row], cpu[row] = wall, used
        print("  done: DTW rows", flush=True)

    notes = {OLD: old_note, DTW_POSITIONS: dtw_note, DTW_ROTATIONS: dtw_note}
    per_pair = {row: 2 * wall / pairs for row, wall in seconds.items()}
    columns = [f"{name} 1-NN" for name in SETS]
    print(
        f"\n{'method':48} | " + " | ".join(f"{c:>12}" for c in columns) + f" | {TIMED + ' matrix wall s (-j 2)':>28} | "
        f"{'ms/pair-core':>12}"
    )
    print("-" * (48 + 15 * len(columns) + 47))
    for row in [*METRICS, OLD, DTW_POSITIONS, DTW_ROTATIONS]:
        if notes.get(row):
            print(f"{row:48} | {notes[row]}")
            continue
        cells = [
            f"{100 * accuracy[row, name]:11.1f}%" if (row, name) in accuracy else f"{'absent':>12}" for name in SETS
        ]
        print(f"{row:48} | " + " | ".join(cells) + f" | {seconds[row]:28.2f} | {1000 * per_pair[row]:12.2f}")
    cpu_per_pair = {row: used / pairs for row, used in cpu.items()}
    print(
        f"(ms/pair-core = 2 * wall / {pairs} pairs. For comparison, the CPU time (user + system, all processes) per "
        "pair, which other work on the shared cores inflates less: "
        + ", ".join(f"{row[:1]} {1000 * value:.2f}" for row, value in cpu_per_pair.items())
        + " ms. Load average (1, 5, 15 min) at the end: "
        + ", ".join(f"{x:.2f}" for x in os.getloadavg())
        + ")"
    )

    get = lambda row, name: accuracy.get((row, name), np.nan)
    checks = [
        (get(DEFAULT, "bandai2") >= 0.95, f"default bandai2 1-NN >= 95%: {100 * get(DEFAULT, 'bandai2'):.1f}%"),
        (
            get(DEFAULT, "bandai2") >= 0.96,
            f"default bandai2 1-NN >= 96% (directions target): {100 * get(DEFAULT, 'bandai2'):.1f}%",
        ),
        (get(DEFAULT, "bandai1") >= 0.95, f"default bandai1 1-NN >= 95%: {100 * get(DEFAULT, 'bandai1'):.1f}%"),
        (seconds[DEFAULT] <= 20, f"default bandai2 matrix <= 20 s with -j 2: {seconds[DEFAULT]:.1f} s"),
    ]
    for heading, directions, rotations in (("free", DIR_FREE, ROT_FREE), ("fixed", DIR_FIXED, ROT_FIXED)):
        ratio = per_pair[directions] / per_pair[rotations]
        cpu_ratio = cpu_per_pair[directions] / cpu_per_pair[rotations]
        checks.append(
            (
                ratio <= 1.3,
                f"{heading} heading: directions time per pair <= 1.3x rotations: {1000 * per_pair[directions]:.2f} "
                f"vs {1000 * per_pair[rotations]:.2f} ms ({ratio:.2f}x; by CPU time {cpu_ratio:.2f}x)",
            )
        )
    for name in sets:
        dtw = max(get(DTW_POSITIONS, name), get(DTW_ROTATIONS, name))
        checks.append(
            (
                get(DEFAULT, name) >= dtw,
                f"{name}: elastic default 1-NN >= both DTW rows: {100 * get(DEFAULT, name):.1f}% vs "
                f"{100 * get(DTW_POSITIONS, name):.1f}% (positions), {100 * get(DTW_ROTATIONS, name):.1f}% (rotations)",
            )
        )
    print("\nTargets:")
    for passed, text in checks:
        print(f"  {'PASS' if passed else 'FAIL'}  {text}")  # a missing number is nan, and fails

    matrix = matrices[DEFAULT]
    summary = matrix.classification()
    print(
        f"\ndefault on {TIMED}: unaligned d_P 1-NN {100 * summary['unaligned']['accuracy']:.1f}% (elastic "
        f"{100 * summary['elastic']['accuracy']:.1f}%); {len(matrix.fallbacks)} identity-warp fallbacks"
    )
    print("per-class accuracy: " + ", ".join(f"{c} {100 * a:.0f}%" for c, a in summary["elastic"]["per_class"].items()))
    table = np.array(matrix.distance, float)
    np.fill_diagonal(table, np.inf)
    names = [Path(n).name for n in matrix.names]
    wrong = [
        (i, int(np.argmin(row)))
        for i, row in enumerate(table)
        if matrix.labels[int(np.argmin(row))] != matrix.labels[i]
    ]
    print(f"misclassified ({len(wrong)}):" if wrong else "misclassified: none")
    for i, j in wrong:
        same = [k for k in range(len(names)) if k != i and matrix.labels[k] == matrix.labels[i]]
        k = min(same, key=lambda k: table[i, k]) if same else None
        own = f"; nearest of its class {names[k]} at {table[i, k]:.4f}" if k is not None else ""
        print(f"  {names[i]} [{matrix.labels[i]}] -> {names[j]} [{matrix.labels[j]}] at {table[i, j]:.4f}{own}")


if __name__ == "__main__":
    main()
