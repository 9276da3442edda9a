"""The recovery set of the search benchmark and test: long takes of ../shared/bvh, and windows cut from them at
random places, each retimed by a smooth warp (up to +-20 % speed), resampled to another frame rate and turned about
the up axis.

    from search_cases import takes, windows
"""

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

import mocapshape
from mocapshape.geometry import so3
from mocapshape.model import editing
from mocapshape.model.motion import Motion
from mocapshape.operations.concat import concatenate

SHARED = Path(__file__).resolve().parents[2] / "shared" / "bvh"
RATES = (24.0, 25.0, 30.0, 50.0, 60.0, 100.0, 120.0)
XIA = ("angry_13_000", "depressed_13_000", "depressed_18_000", "neutral_01_000", "neutral_16_000", "old_13_000")
XIA += ("sexy_01_000", "sexy_01_001", "strutting_01_000")
BANDAI = [f"dataset-1_{c}_{s}_001" for c in ("walk", "run", "bow", "bye") for s in ("normal", "angry", "happy")]
BANDAI += [f"dataset-1_{c}_{s}_001" for c in ("walk", "run", "bow", "bye") for s in ("sad", "old", "tired")]


def read(shared: Path, name: str, first: int = 0) -> Motion:
    motion = mocapshape.read(shared / name, warnings=[])
    return motion[first:]


def takes(shared: Path = SHARED, which: tuple[str, ...] = ("lafan", "01_01", "12_01", "bandai", "xia")) -> dict:
    """The long takes by name: LaFAN1 test.bvh, CMU 01_01 and 12_01 (frame 0, a T-pose, dropped), the Bandai-1 and
    the Xia clips each joined by ``concat``."""
    found = {}
    if "lafan" in which:
        found["lafan"] = read(shared, "lafan_bvhtools/test.bvh")
    if "01_01" in which:
        found["01_01"] = read(shared, "cmu_assimp/01_01.bvh", 1)
    if "12_01" in which:
        found["12_01"] = read(shared, "cmu_pybvh/cmu_12_01_walk.bvh", 1)
    if "bandai" in which:
        found["bandai"] = concatenate(_steady([read(shared, f"bandai1/{n}.bvh") for n in BANDAI]))
    if "xia" in which:
        found["xia"] = concatenate([read(shared, f"xia_dme/{n}.bvh") for n in XIA])
    return found


def _steady(clips: list[Motion]) -> list[Motion]:
    """Bandai-Namco clips on the first clip's skeleton, every joint below the body carrier at its offsets: each
    file keeps its joints' position channels constant but at offsets of its own (and ``concat`` scales a later
    performer's translations by the leg ratio), so joined as they are, bone lengths would jump at each seam and a
    window across a seam would have no bone of constant length to compare."""
    reference, skeleton = clips[0].positions()[0], clips[0].skeleton
    steady = []
    for clip in clips:
        positions = clip.positions()
        positions[:, 2:] = reference[2:]
        steady.append(replace(clip.with_pose(positions, clip.rotations()), skeleton=skeleton))
    return steady


@dataclass(frozen=True)
class Case:
    take: str
    start: float  # seconds from the take's frame 0 where the window was cut
    seconds: float  # its duration in the take
    query: Motion


def _turned(motion: Motion, angle: float) -> Motion:
    up = motion.up_axis()
    return motion.moved(so3.axis_rotation("XYZ"[up], np.array(angle)), np.zeros(3))


def distorted(take: Motion, start: float, seconds: float, rng: np.random.Generator) -> Motion:
    """The window [start, start + seconds] of ``take`` retimed by a smooth warp (speed 1 + a sin(w u + p), a up to
    0.2, one period in 1 to 3 s), resampled to a frame rate other than the take's and turned about the up axis."""
    amplitude, period, phase = rng.uniform(0.1, 0.2), rng.uniform(1.0, 3.0), rng.uniform(0, 2 * np.pi)
    fps = rng.choice([r for r in RATES if abs(r - take.fps) > 1])
    fine = np.linspace(0.0, 2.0 * seconds, 20001)
    speed = 1.0 + amplitude * np.sin(2 * np.pi * fine / period + phase)
    source = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(fine))])
    length = float(np.interp(seconds, source, fine))  # the query's duration
    times = np.arange(0.0, length + 1e-9, 1.0 / fps)
    frames = (start + np.interp(times, fine, source)) / take.frame_time
    query = editing.sample_cubic(take, frames, frame_time=1.0 / fps)
    return _turned(query, rng.uniform(-np.pi, np.pi))


def windows(found: dict, count: int, seed: int = 0, shortest: float = 1.0, longest: float = 4.0) -> list[Case]:
    """``count`` cases spread over the takes in proportion to their durations (at least one each), each a window
    of ``shortest`` to ``longest`` seconds cut at a random place and distorted (:func:`distorted`)."""
    rng = np.random.default_rng(seed)
    names = sorted(found)
    durations = np.array([found[n].duration for n in names])
    share = np.maximum(1, np.round(count * durations / durations.sum())).astype(int)
    cases = []
    for name, many in zip(names, share):
        take = found[name]
        for _ in range(many):
            seconds = rng.uniform(shortest, min(longest, take.duration * 0.9))
            start = rng.uniform(0.0, take.duration - seconds)
            cases.append(Case(name, start, seconds, distorted(take, start, seconds, rng)))
    return cases
