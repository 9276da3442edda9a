"""What bone directions see: copies of a clip that change only a twist, the head or a wrist, against rotations.

Run: PYTHONPATH=. .venv/bin/python bench/bench_whole_body.py [twist weights ...]   (from the repository root)

Data: ../shared/bvh/bandai2_classes. A fixed small set (the first 2 clips of each class, 20 clips) gives each
geometry's nearest-neighbour median distance (the median over clips of the distance to the nearest other clip).
Copies of the first clip: its left forearm (LowerArm_L) twisted +-60 degrees about its bone (1 Hz; a constant
twist is a constant right factor, forgotten by both geometries' right-invariant SRVs), its head shaken
+-45 degrees about the head's bone (1 Hz), its left wrist (Hand_L) flexed +-40 degrees about an axis across the
hand (1 Hz). Each copy's default distance (directions, free heading) divided by the directions NN median, against
the same for Metric(geometry="rotations"): the ratio of the two relative distances, for each twist weight asked
(default 0, 0.25, 0.5, 1, 2).
"""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from mocapshape import Metric, distance, distance_matrix, read
from mocapshape.batch import collect_inputs
from mocapshape.geometry import so3
from mocapshape.operations.prepared import configuration_for

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "bvh" / "bandai2_classes"


def small_set():
    entries = collect_inputs([str(SHARED)], label_pattern="dataset-2_([^_]+)_")
    chosen, seen = [], {}
    for entry in entries:
        if seen.get(entry.label, 0) < 2:
            chosen.append(entry)
            seen[entry.label] = seen.get(entry.label, 0) + 1
    return chosen


def nn_median(entries, metric):
    table = np.array(distance_matrix(entries, metric, jobs=2).distance, float)
    np.fill_diagonal(table, np.inf)
    return float(np.median(table.min(axis=1)))


def turned(motion, joint, angles, axis):
    """``motion`` with the local rotation of ``joint`` times exp(angle * axis) (axis in the joint's frame)."""
    rotations = motion.rotations().copy()
    slot = list(motion.skeleton.rotation_joints).index(motion.skeleton.index(joint))
    rotations[:, slot] = rotations[:, slot] @ so3.exp(np.asarray(angles)[:, None] * axis)
    return motion.with_pose(motion.positions(), rotations, reference_frames=np.arange(motion.frame_count))


def bone_axis(motion, bone_name):
    configuration = configuration_for(motion)
    return configuration.rest_directions[list(configuration.space.names).index(bone_name) - 1]


def copies(motion):
    """The three copies (name -> motion) of the module docstring."""
    t = np.arange(motion.frame_count) * motion.frame_time
    wave = np.sin(2 * np.pi * t)
    forearm = bone_axis(motion, "LowerArm_L>Hand_L")
    head = bone_axis(motion, "Head>Head End Site")
    hand = bone_axis(motion, "Hand_L>Hand_L End Site")
    across = np.cross(hand, [0.0, 0.0, 1.0] if abs(hand[2]) < 0.9 else [1.0, 0.0, 0.0])
    across /= np.linalg.norm(across)
    return {
        "forearm twist 60": turned(motion, "LowerArm_L", np.radians(60) * wave, forearm),
        "head shake +-45": turned(motion, "Head", np.radians(45) * wave, head),
        "wrist flexion +-40": turned(motion, "Hand_L", np.radians(40) * wave, across),
    }


def main():
    weights = [float(w) for w in sys.argv[1:]] or [0.0, 0.25, 0.5, 1.0, 2.0]
    entries = small_set()
    motion = read(entries[0].path)
    made = copies(motion)
    rotations = Metric(geometry="rotations")
    rot_median = nn_median(entries, rotations)
    rot = {name: distance(motion, copy, rotations).distance for name, copy in made.items()}
    print(
        f"{Path(entries[0].path).name}; rotations NN median {rot_median:.3f}; "
        + ", ".join(f"{n} {d:.3f}" for n, d in rot.items())
    )
    for weight in weights:
        metric = replace(Metric(), twist_weight=weight)
        median = nn_median(entries, metric)
        cells = []
        for name, copy in made.items():
            d = distance(motion, copy, metric).distance
            cells.append(f"{name} d {d:.3f} ratio {(d / median) / (rot[name] / rot_median):.2f}")
        print(f"twist weight {weight:g}: directions NN median {median:.3f}; " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
