"""Stick-figure pictures of motions: an animated GIF, an MP4 (needs ffmpeg) or a PNG contact sheet.

Conventions
- The view (:mod:`.camera`): an orthographic 3/4 view, fixed or following the body, one panel per motion side by
  side, in pixel coordinates x right, y down; the drawing (:mod:`.scene`): bones, joints, the ground grid and
  planted feet.
- Timing: the animation plays in real time. Its rate is ``fps`` (default: the first motion's frame rate), at most
  the slowest motion's rate; for GIF a rate above ``GIF_MAX_FPS`` (50: GIF delays are whole centiseconds and
  viewers slow down faster GIFs) is divided by ``k = ceil(rate / 50)``, i.e. every k-th frame is shown: 120 fps
  becomes 40 fps. Output frame j shows frame ``round(j * fps_m / rate)`` of motion m (its last frame once it has
  ended), so a GIF has ``1 + floor(max_m (frames_m - 1) / fps_m * rate)`` frames: ``ceil(frames / k)`` for one
  motion; 500 frames at 120 fps give 167 GIF frames at 40 fps. :func:`frame_plan` computes it.
- A PNG is a contact sheet of ``min(SHEET_FRAMES, frames)`` evenly spaced frames of that timeline (first and last
  included), each a ``size`` cell, 4 per row for one motion and one per row (its panels side by side) for several,
  with 1-pixel grey rules between cells: 8 frames of one motion at 640 x 480 make a 2560 x 960 sheet, of three
  motions a 640 x 3840 one; a single frame is exactly ``size``.

Public names: render_motions, Rendered, frame_plan, ffmpeg_available, ffmpeg_executable, GIF_MAX_FPS, SHEET_FRAMES.
"""

import io
import math
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import NamedTuple

import numpy as np
from PIL import Image

from ..errors import ArgumentError, OutputError
from ..io.output import atomic_write
from ..memory import check_memory
from ..model.motion import Motion
from .scene import BONE_COLORS, CONTACT_COLOR, GRID_COLOR, JOINT_COLOR, _planted, _Scene

GIF_MAX_FPS = 50.0
SHEET_FRAMES = 8


class Rendered(NamedTuple):
    """What :func:`render_motions` wrote: frames in the file (cells of a sheet) and the playback rate (1/s)."""

    frames: int
    fps: float


def frame_plan(motions: list[Motion], fps: float | None = None, *, gif: bool = True) -> tuple[float, np.ndarray]:
    """The playback rate and, per output frame, the frame shown of each motion: shape (output frames, motions).

    See the module docstring for the rule; ``gif`` applies the ``GIF_MAX_FPS`` cap.
    """
    rate = min(float(fps) if fps else motions[0].fps, min(m.fps for m in motions))
    if gif and rate > GIF_MAX_FPS + 1e-9:
        rate /= math.ceil(rate / GIF_MAX_FPS - 1e-9)
    count = 1 + max(math.floor((m.frame_count - 1) / m.fps * rate + 1e-6) for m in motions)
    steps = np.arange(count)[:, None] * (np.array([m.fps for m in motions]) / rate)
    return rate, np.minimum(np.round(steps).astype(np.int64), [m.frame_count - 1 for m in motions])


def ffmpeg_executable() -> str | None:
    """ffmpeg on the PATH, else the binary the optional ``imageio-ffmpeg`` package ships, else None."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return None


def ffmpeg_available() -> bool:
    """Whether an ffmpeg executable is available for MP4 output."""
    return ffmpeg_executable() is not None


def render_motions(
    motions: Motion | list[Motion],
    path: str | Path,
    *,
    labels: list[str] | None = None,
    frame_range: tuple[int | None, int | None] | None = None,
    fps: float | None = None,
    size: tuple[int, int] = (640, 480),
    camera: str = "auto",
    contacts: bool = True,
) -> Rendered:
    """Draw ``motions`` (a Motion or a list, one skeleton each) side by side as stick figures to ``path``.

    Parameters
    ----------
    motions : Motion or list of Motion
    path : str or Path
        ``.gif`` (animation), ``.mp4`` (animation; needs ffmpeg on the PATH or the imageio-ffmpeg package) or
        ``.png`` (contact sheet).
    labels : list of str, optional
        One per motion; default the file names.
    frame_range : (start, stop) or slice, optional
        0-based frames ``start:stop`` of every motion (Python slice semantics; the picture shows file frame numbers).
    fps : float, optional
        Playback rate in frames per second (> 0); see the module docstring for the default, the cap at the slowest
        motion's rate and the GIF cap.
    size : (int, int)
        Width and height of one frame in pixels.
    camera : {"auto", "follow", "fixed"}
        Whether the view follows the body along the floor (see the module docstring).
    contacts : bool
        Draw planted feet in ``CONTACT_COLOR`` with a mark on the floor.

    Returns
    -------
    Rendered
        Frames written (sheet cells for PNG) and the playback rate.

    Raises
    ------
    ArgumentError
        Unknown suffix (none of .gif, .mp4, .png), ``.mp4`` without ffmpeg, a size under 32 pixels (per panel),
        fps <= 0: usage errors (exit 2).
    OutputError
        A missing folder.
    MotionDataError
        An empty frame range.
    """
    motions = [motions] if isinstance(motions, Motion) else list(motions)
    if not motions:
        raise ArgumentError("nothing to render")
    kind = Path(path).suffix.lower()
    if kind not in (".gif", ".mp4", ".png"):
        raise ArgumentError(f"{path}: cannot render to {kind or 'a file without suffix'!r}; use .gif, .mp4 or .png")
    if kind == ".mp4" and not ffmpeg_available():
        raise ArgumentError(
            f"{path}: writing MP4 needs ffmpeg (on the PATH, or pip install imageio-ffmpeg); write .gif instead"
        )
    folder = Path(path).parent
    if not folder.is_dir():
        raise OutputError(f"{path}: cannot write, folder {folder} does not exist")
    size = (int(size[0]), int(size[1]))
    if size[0] < 32 * len(motions) or size[1] < 32:
        raise ArgumentError(
            f"{path}: picture size {size[0]}x{size[1]} is too small for {len(motions)} panels "
            f"(at least {32 * len(motions)}x32)"
        )
    if fps is not None and not fps > 0:
        raise ArgumentError(f"{path}: fps must be positive, got {fps}")
    labels = list(labels) if labels is not None else [_label(m, k) for k, m in enumerate(motions)]
    if len(labels) != len(motions):
        raise ArgumentError(f"{len(labels)} labels for {len(motions)} motions")
    window = frame_range if isinstance(frame_range, slice) else slice(*(frame_range or (None, None)))
    starts = [range(m.frame_count)[window].start for m in motions]
    # contacts come from whole motions (a range of one frame has no speeds), then are cut to the range
    planted = [[(c[window], p, f) for c, p, f in _planted(m)] for m in motions] if contacts else None
    motions = [m.frames(window.start, window.stop) for m in motions]
    rate, plan = frame_plan(motions, fps, gif=kind == ".gif")
    held = {".gif": len(plan), ".png": min(SHEET_FRAMES, len(plan)) * 3}.get(kind, 1)  # pictures kept at once
    points = sum(m.frame_count * len(m.skeleton.point_parents) for m in motions)
    check_memory(
        float(held) * size[0] * size[1] + points * 3 * 8 * 4,
        f"{path}: {len(plan):,} pictures of {size[0]}x{size[1]}",
        by_option=size != (640, 480) or fps is not None,
    )
    scene = _Scene(motions, labels, starts, size, camera, planted)
    if kind == ".png":
        picks = np.unique(np.round(np.linspace(0, len(plan) - 1, min(SHEET_FRAMES, len(plan)))).astype(int))
        columns = min(len(picks), 4 if len(motions) == 1 else 1)
        sheet = Image.new("RGB", (columns * size[0], math.ceil(len(picks) / columns) * size[1]), "#999999")
        for cell, pick in enumerate(picks):
            picture = scene.draw(plan[pick])
            x, y = (cell % columns) * size[0], cell // columns * size[1]
            # a 1-pixel grey rule between cells (each cell keeps its size; the rule replaces its outer pixels)
            sheet.paste(Image.fromarray(picture[int(y > 0) :, int(x > 0) :]), (x + int(x > 0), y + int(y > 0)))
        buffer = io.BytesIO()
        sheet.save(buffer, format="PNG", optimize=True)
        atomic_write(path, buffer.getvalue())
        return Rendered(len(picks), rate)
    if kind == ".gif":
        atomic_write(path, _gif_bytes((scene.draw(frames) for frames in plan), rate))
    else:
        atomic_write(path, _mp4_bytes((scene.draw(frames) for frames in plan), rate, size, path))
    return Rendered(len(plan), rate)


def _label(motion, k):
    return Path(motion.source).stem if motion.source else f"motion {k + 1}"


def _palette() -> Image.Image:
    """A fixed GIF palette: the drawing colours, their blends with white (antialiasing) and joint-bone blends."""
    hexes = ("#ffffff", "#000000", "#333333", "#999999", GRID_COLOR, JOINT_COLOR, CONTACT_COLOR) + BONE_COLORS
    base = np.array([[int(h[i : i + 2], 16) for i in (1, 3, 5)] for h in hexes], float)
    blends = [t * base[1:] + (1 - t) * base[0] for t in (0.15, 0.3, 0.5, 0.7, 0.85)]
    blends.append(0.5 * base[5] + 0.5 * base[6:])
    colours = np.round(np.concatenate([base] + blends)).astype(np.uint8)
    image = Image.new("P", (1, 1))
    image.putpalette(colours.ravel().tolist() + colours[:1].ravel().tolist() * (256 - len(colours)))
    return image


def _gif_bytes(pictures, rate) -> bytes:
    """An endless-loop GIF on the fixed palette; delays rounded cumulatively to whole centiseconds."""
    palette = _palette()
    frames = [Image.fromarray(p).quantize(palette=palette, dither=Image.Dither.NONE) for p in pictures]
    ticks = np.round(np.arange(len(frames) + 1) * 100 / rate).astype(int)
    durations = [int(10 * d) for d in np.maximum(np.diff(ticks), 1)]
    buffer = io.BytesIO()
    frames[0].save(buffer, format="GIF", save_all=True, append_images=frames[1:], duration=durations, loop=0)
    return buffer.getvalue()


def _mp4_bytes(pictures, rate, size, path) -> bytes:
    """H.264 MP4 (yuv420p, even size) encoded by ffmpeg from raw RGB frames."""
    with tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / "out.mp4"
        command = [
            ffmpeg_executable(),
            "-loglevel",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            f"{size[0]}x{size[1]}",
            "-r",
            repr(rate),
            "-i",
            "-",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
            "-movflags",
            "+faststart",
            str(target),
        ]
        process = subprocess.Popen([str(part) for part in command], stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        assert process.stdin is not None and process.stderr is not None  # both are pipes
        try:
            for picture in pictures:
                process.stdin.write(picture.tobytes())
        except BrokenPipeError:  # ffmpeg stopped early; its message says why
            pass
        process.stdin.close()
        message = process.stderr.read().decode(errors="replace").strip()
        process.wait()
        if process.returncode != 0 or not target.is_file():
            raise OutputError(f"{path}: ffmpeg failed: {message or f'exit code {process.returncode}'}")
        return target.read_bytes()
