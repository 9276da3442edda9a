"""Window matching on real walks and runs: one gait cycle cut from a walk (footstrike to the next footstrike of the
same foot, :func:`mocapshape.detect_contacts`) against whole clips with ``match="window"`` (issue "Distances that
are right by default", item 3).

For each source walk: the cut's nearest clip among the other walks and runs of its skeleton must be a walk, and
matched against its own source clip, the window found must start within 0.1 s of where the cut was taken.

    PYTHONPATH=. python bench/bench_window.py [shared/bvh folder]
"""

import sys
import time
from pathlib import Path

import mocapshape
from mocapshape.model.motion import Motion

SHARED = Path(__file__).resolve().parents[2] / "shared" / "bvh"
STYLES = ("normal", "angry", "happy", "sad", "old", "tired")
SETS = {  # per skeleton: (file, label)
    "bandai1": [(f"bandai1/dataset-1_{c}_{s}_001.bvh", c) for c in ("walk", "run") for s in STYLES],
    "xia": [
        ("xia_dme/neutral_01_000.bvh", "walk"),
        ("xia_dme/sexy_01_000.bvh", "walk"),
        ("xia_dme/sexy_01_001.bvh", "walk"),
        ("xia_dme/strutting_01_000.bvh", "walk"),
        ("xia_dme/angry_13_000.bvh", "run"),
        ("xia_dme/old_13_000.bvh", "run"),
        ("xia_dme/depressed_13_000.bvh", "run"),
        ("cmu_pybvh/cmu_12_01_walk.bvh", "walk"),
    ],
}
SOURCES = {  # the walks cycles are cut from
    "bandai1": ["bandai1/dataset-1_walk_normal_001.bvh", "bandai1/dataset-1_walk_happy_001.bvh"],
    "xia": ["xia_dme/neutral_01_000.bvh", "cmu_pybvh/cmu_12_01_walk.bvh"],
}


def read(shared: Path, name: str) -> Motion:
    motion = mocapshape.read(shared / name)
    return motion[1:] if name.startswith("cmu_pybvh") else motion  # frame 0 of cgspeed MB files is a T-pose


def one_cycle(motion: Motion) -> tuple[int, int]:
    """The frames (first, last) of the second footstrike-to-footstrike cycle of one foot (the first full cycle
    not at the clip's start where one exists)."""
    contacts = mocapshape.detect_contacts(motion)
    cycles = []
    for foot in contacts.feet:
        strikes = sorted(int(s) for s in foot.footstrikes)
        cycles += list(zip(strikes[:-1], strikes[1:]))
    if not cycles:
        raise SystemExit(f"{motion.source}: no full gait cycle found")
    cycles.sort()
    return cycles[1] if len(cycles) > 1 else cycles[0]


def run(shared: Path = SHARED) -> list[dict]:
    rows = []
    for skeleton, sources in SOURCES.items():
        clips = [(name, label, read(shared, name)) for name, label in SETS[skeleton]]
        for source in sources:
            motion = next(m for name, _, m in clips if name == source)
            first, last = one_cycle(motion)
            cut = motion[first : last + 1]
            started = time.perf_counter()
            distances = []
            for name, label, clip in clips:
                if name == source:
                    continue
                distances.append((mocapshape.distance(cut, clip, match="window").distance, name, label))
            distances.sort()
            own = mocapshape.distance(cut, motion, match="window")
            assert own.window is not None
            window_start, window_stop = own.window.seconds
            rows.append(
                {
                    "source": source,
                    "cut_frames": (first, last),
                    "cut_seconds": (first * motion.frame_time, last * motion.frame_time),
                    "window_seconds": (window_start, window_stop),
                    "window_frames": own.window.frames(),
                    "start_error": window_start - first * motion.frame_time,
                    "own_distance": own.distance,
                    "nearest": distances[0],
                    "nearest_run": next(d for d in distances if d[2] == "run"),
                    "seconds": time.perf_counter() - started,
                }
            )
    return rows


if __name__ == "__main__":
    shared = Path(sys.argv[1]) if len(sys.argv) > 1 else SHARED
    for row in run(shared):
        d, name, label = row["nearest"]
        print(
            f"{row['source']}: cycle frames {row['cut_frames']} = {row['cut_seconds'][0]:.3f}-"
            f"{row['cut_seconds'][1]:.3f} s; window in source {row['window_seconds'][0]:.3f}-"
            f"{row['window_seconds'][1]:.3f} s (start error {row['start_error']:+.3f} s, d {row['own_distance']:.3f});"
            f" nearest {Path(name).stem} ({label}) {d:.3f}, nearest run {Path(row['nearest_run'][1]).stem} "
            f"{row['nearest_run'][0]:.3f}; {row['seconds']:.1f} s"
        )
