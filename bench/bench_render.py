"""Time to render a 500-frame 31-joint motion to an animated GIF (target: under 20 s), and the GIF frames written.

Run: .venv/bin/python bench/bench_render.py   (from the repository root)
Uses data/fixtures/cmu_131_01_walk.bvh frames 1..501 (frame 0 is a T-pose) at 640 x 480. The file is 120 fps; a GIF
plays at most 50 fps, so the renderer shows every third frame at 40 fps (167 GIF frames, see
mocapshape.pictures.render).
The second case relabels the same frames as 40 fps, so every one of the 500 frames becomes a GIF frame: that is the
target case. A compare of three panels and a PNG contact sheet are timed for reference.
"""

import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from PIL import Image

from mocapshape.io.bvh import read_bvh
from mocapshape.pictures.render import render_motions

ROOT = Path(__file__).resolve().parents[1]
TARGET_SECONDS = 20.0


def timed(motions, path, **options):
    start = time.perf_counter()
    result = render_motions(motions, path, **options)
    return time.perf_counter() - start, result


def main():
    walk = read_bvh(ROOT / "data/fixtures/cmu_131_01_walk.bvh", warnings=[])
    hop = read_bvh(ROOT / "data/fixtures/cmu_131_03_hop.bvh", warnings=[])
    frames = walk.frames(1, 501)
    at_40 = replace(frames, frame_time=1 / 40)
    print(f"{'case':44} {'time s':>7} {'frames':>6} {'fps':>6} {'KB':>6}")
    verdict = True
    with tempfile.TemporaryDirectory() as folder:
        cases = [
            ("500 frames at 120 fps -> GIF", [frames], "a.gif", {}),
            ("500 frames relabelled 40 fps -> GIF (target)", [at_40], "b.gif", {}),
            (
                "compare walk | hop | walk, 500 frames -> GIF",
                [walk, hop, walk],
                "c.gif",
                {"frame_range": (1, 501), "size": (960, 360)},
            ),
            ("500 frames -> PNG contact sheet", [frames], "d.png", {}),
        ]
        for name, motions, file_name, options in cases:
            path = Path(folder) / file_name
            seconds, result = timed(motions, path, **options)
            written = (
                getattr(Image.open(path), "n_frames", 1) if path.suffix == ".gif" else result.frames
            )  # sheet cells
            assert written == result.frames, (written, result.frames)
            print(f"{name:44} {seconds:7.2f} {written:6d} {result.fps:6.1f} {path.stat().st_size / 1024:6.0f}")
            if "target" in name:
                verdict = seconds < TARGET_SECONDS and written == 500
    print(
        f"target: 500 GIF frames of a 31-joint skeleton in under {TARGET_SECONDS:g} s: {'PASS' if verdict else 'FAIL'}"
    )
    return 0 if verdict else 1


if __name__ == "__main__":
    sys.exit(main())
