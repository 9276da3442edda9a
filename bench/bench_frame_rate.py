"""Frame rate on the analysis curve: d_S(120 fps clip, its 30 fps copy) as a share of d_S(clip, another clip of its
class), on shared CMU and Xia clips (METHOD.md section 7; issue "Distances that are right by default", item 4).

    PYTHONPATH=. python bench/bench_frame_rate.py
"""

import sys
from pathlib import Path

import mocapshape
from mocapshape.model.editing import resample

SHARED = Path(__file__).resolve().parents[2] / "shared" / "bvh"
PAIRS = [  # (clip, another clip of its class), both 120 fps
    ("cmu_pybvh/cmu_12_01_walk.bvh", "xia_dme/neutral_01_000.bvh", 1),
    ("xia_dme/neutral_01_000.bvh", "xia_dme/sexy_01_000.bvh", 0),
    ("xia_dme/sexy_01_000.bvh", "xia_dme/strutting_01_000.bvh", 0),
    ("xia_dme/strutting_01_000.bvh", "xia_dme/neutral_01_000.bvh", 0),
    ("xia_dme/angry_13_000.bvh", "xia_dme/old_13_000.bvh", 0),
    ("xia_dme/old_13_000.bvh", "xia_dme/depressed_13_000.bvh", 0),
]


def ratios(shared: Path = SHARED) -> list[tuple[str, float, float, float, float]]:
    """Per clip: d_S to its 30 fps copy, d_S to the other clip, their ratio, and the ratio with the copy matched by
    window (its end, up to 3/120 s earlier, then costs nothing)."""
    rows = []
    for name, other_name, skip in PAIRS:
        clip = mocapshape.read(shared / name)[skip:]
        other = mocapshape.read(shared / other_name)
        other = other[1:] if other_name.startswith("cmu_pybvh") else other
        copy = resample(clip, 30.0)
        own = mocapshape.distance(clip, copy).distance
        across = mocapshape.distance(clip, other).distance
        window = mocapshape.distance(clip, copy, match="window").distance
        rows.append((name, own, across, own / across, window / across))
    return rows


if __name__ == "__main__":
    shared = Path(sys.argv[1]) if len(sys.argv) > 1 else SHARED
    print(f"{'clip':34s} {'d_S(copy)':>10s} {'d_S(other)':>10s} {'ratio':>7s} {'window':>7s}")
    for name, own, across, ratio, window in ratios(shared):
        print(f"{name:34s} {own:10.4f} {across:10.4f} {ratio:7.2%} {window:7.2%}")
