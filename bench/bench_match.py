"""Choosing the batch's window ratio: leave-one-out 1-NN on Bandai-Namco-2 (100 clips, 10 classes) and Bandai-Namco-1
(24 clips, 4 contents) with every pair whole, every pair by window, and "auto" (window where the longer clip lasts
more than R times the shorter) for several R. Both full matrices are computed once; "auto" at R picks per pair.

    PYTHONPATH=. python bench/bench_match.py [shared/bvh folder or -] [Bandai-2 clips per class]
"""

import sys
import time
from pathlib import Path

import numpy as np

import mocapshape
from mocapshape.batch.classification import nearest_neighbour_summary

SHARED = Path(__file__).resolve().parents[2] / "shared" / "bvh"
RATIOS = (1.5, 2.0, 3.0, 4.0, 6.0, 10.0)
PER_CLASS = int(sys.argv[2]) if len(sys.argv) > 2 else 0  # Bandai-2 clips per class (0: all 10)


def sets(shared: Path) -> dict[str, tuple[list[Path], list[str]]]:
    two = sorted((shared / "bandai2_classes").glob("*.bvh"))
    if PER_CLASS:  # the first PER_CLASS clips of each class (the full window matrix takes long on 2 cores)
        two = [p for p in two if [q for q in two if q.name.split("_")[1] == p.name.split("_")[1]].index(p) < PER_CLASS]
    one = sorted((shared / "bandai1").glob("*.bvh"))
    return {
        "bandai1": (one, [p.name.split("_")[1] for p in one]),
        "bandai2": (two, [p.name.split("_")[1] for p in two]),
    }


def main(shared: Path) -> None:
    for name, (files, labels) in sets(shared).items():
        matrices, seconds = {}, {}
        for match in ("whole", "window"):
            started = time.perf_counter()
            matrices[match] = mocapshape.distance_matrix(files, labels=labels, match=match, jobs=2)
            seconds[match] = time.perf_counter() - started
        durations = np.array([mocapshape.read(p).duration for p in files])
        ratio = np.maximum.outer(durations, durations) / np.minimum.outer(durations, durations)
        rows = [("whole", matrices["whole"].distance), ("window", matrices["window"].distance)]
        for r in RATIOS:
            rows.append((f"auto {r:g}", np.where(ratio > r, matrices["window"].distance, matrices["whole"].distance)))
        print(
            f"{name}: {len(files)} clips, duration ratio median {np.median(ratio):.2f}, max {ratio.max():.1f}; "
            f"matrix seconds whole {seconds['whole']:.1f}, window {seconds['window']:.1f}"
        )
        for label, matrix in rows:
            summary = nearest_neighbour_summary(matrix, labels)
            share = (
                float(np.mean(ratio[np.triu_indices(len(files), 1)] > float(label.split()[1])))
                if label.startswith("auto")
                else None
            )
            print(
                f"  {label:10s} 1-NN {100 * summary['accuracy']:.1f}%"
                + (f"  (window pairs {100 * share:.0f}%)" if share is not None else "")
            )


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1] != "-" else SHARED)
