"""Batch distances over ../shared/bvh/bandai2_classes/ (100 clips, 10 classes): time and 1-NN accuracy.

Run: .venv/bin/python bench/bench_batch.py   (from the repository root; `make bench` runs it)

Side by side in one run: wall time of the full 100 x 100 elastic matrix with 2 local workers, and leave-one-out
1-nearest-neighbour accuracy of the elastic distance d_S, of the unaligned d_P, and of a DTW baseline
(dtaidistance, C implementation) on the same per-frame features (the SRV q scaled by sqrt of the weights, so that
its Euclidean metric is ours). Targets: matrix under 60 s; elastic accuracy at least DTW's and above unaligned's.
"""

import os
import time
from pathlib import Path

import numpy as np

from mocapshape.batch import collect_inputs, distance_matrix, nearest_neighbour_summary
from mocapshape.bvh import read_bvh
from mocapshape.prepared import prepare

LIBRARY = Path(__file__).resolve().parents[1].parent / "shared" / "bvh" / "bandai2_classes"
PATTERN = "dataset-2_([^_]+)_"


def dtw_matrix(features):
    from dtaidistance import dtw_ndim

    return dtw_ndim.distance_matrix_fast([np.ascontiguousarray(f, dtype=np.double) for f in features])


def main():
    if not LIBRARY.is_dir():
        print(f"skipped: {LIBRARY} not present")
        return
    entries = collect_inputs([str(LIBRARY)], label_pattern=PATTERN)
    labels = [e.label for e in entries]
    start = time.perf_counter()
    matrix = distance_matrix(entries, jobs=2)
    report = matrix.to_dict()
    elastic_seconds = time.perf_counter() - start
    pairs = len(entries) * (len(entries) - 1) // 2
    rows = [
        ("mocapshape elastic d_S (-j 2)", elastic_seconds, report["classification"]["elastic"]["accuracy"]),
        ("mocapshape unaligned d_P", None, report["classification"]["unaligned"]["accuracy"]),
    ]
    configuration = matrix.configuration
    weights = configuration.diagonal
    prepared = [prepare(read_bvh(e.path), configuration=configuration) for e in entries]
    try:
        features = [p.q * np.sqrt(weights) for p in prepared]
        start = time.perf_counter()
        matrix = dtw_matrix(features)
        dtw_seconds = time.perf_counter() - start
        rows.append(
            ("dtaidistance DTW (same features)", dtw_seconds, nearest_neighbour_summary(matrix, labels)["accuracy"])
        )
    except ImportError:
        rows.append(("dtaidistance DTW: not installed (pip install dtaidistance)", None, float("nan")))
    frames = np.array(report["frames"])
    print(
        f"{len(entries)} clips, {len(set(labels))} classes, {pairs} pairs, frames {frames.min()}-{frames.max()} "
        f"(mean {frames.mean():.0f}), {os.cpu_count()} cores\n"
    )
    print(f"{'method':42} {'time s':>8} {'1-NN accuracy':>14}")
    for name, seconds, accuracy in rows:
        print(f"{name:42} {'-' if seconds is None else f'{seconds:8.2f}':>8} {100 * accuracy:13.1f}%")
    per_pair = elastic_seconds * 2 / pairs
    print(f"\nper pair (both warp directions and d_P): {1000 * per_pair:.1f} ms of one core")
    elastic, unaligned, dtw = (row[2] for row in rows)
    print(f"{'PASS' if elastic_seconds < 60 else 'FAIL'}  full matrix in {elastic_seconds:.1f} s (target < 60 s)")
    print(f"{'PASS' if elastic >= dtw else 'FAIL'}  elastic accuracy {100 * elastic:.1f}% >= DTW {100 * dtw:.1f}%")
    print(
        f"{'PASS' if elastic > unaligned else 'FAIL'}  elastic accuracy {100 * elastic:.1f}% > unaligned "
        f"{100 * unaligned:.1f}%"
    )
    confusion = report["classification"]["elastic"]
    print(
        "\nelastic per-class accuracy: " + ", ".join(f"{c} {100 * a:.0f}%" for c, a in confusion["per_class"].items())
    )


if __name__ == "__main__":
    main()
