"""Stick-figure pictures of motions: an animated GIF, an MP4 (needs ffmpeg) or a PNG contact sheet.

Conventions
- Pixel coordinates: x to the right, y down, (0, 0) the top-left corner of the image; pixel column i covers
  x in [i, i + 1). :func:`project` maps world points (file units) to them.
- The camera is orthographic and looks at the motion from a 3/4 view,
  ``AZIMUTH`` degrees round from the side view of the main horizontal direction of the points over all frames (for
  a walk its travel, so it goes left to right), on the side the body faces (from the joints named left/right, else
  the root's travel), and ``ELEVATION`` degrees from above.
  The file's up axis (``Motion.up_axis``) is up on screen; both screen axes have one scale (no squashing). The world
  is taken to be right-handed, as BVH files are (otherwise the picture is mirrored).
- ``camera="fixed"`` keeps one view that frames the whole motion; ``"follow"`` moves the view along the floor with
  the joint carrying the body (its horizontal path smoothed over ``FOLLOW_SMOOTHING`` seconds), at a scale that frames
  the body alone, so a long walk stays large; ``"auto"`` (the default) follows when any motion's carrier travels
  more than ``FOLLOW_BODY_HEIGHTS`` body heights along the floor. The ground grid stays put in the world, so a
  followed figure is seen walking over it.
- Planted feet (:func:`mocapshape.feet.contacts.detect_contacts`) are drawn in ``CONTACT_COLOR``, thicker, with a mark
on
  the floor under them. A static reference root (a joint that never moves and hands the body on to its one child, as
  Bandai-Namco's ``joint_Root`` at the origin; :func:`mocapshape.model.configuration.body_root`) is not drawn, nor its
  link
  to the body.
- Several motions are drawn side by side, one panel each, with one view direction, one scale (pixels per file unit)
  and one vertical placement (a height is on the same pixel row in every panel); each panel is centred
  horizontally on its own motion (all its frames and its ground grid fit).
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

Public names: Camera, project, fit_cameras, frame_plan, render_motions, Rendered, ffmpeg_available, CAMERAS.
"""

import io
import math
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from PIL import Image
from scipy.ndimage import gaussian_filter1d

from ..errors import ArgumentError, MotionDataError, OutputError
from ..feet.contacts import detect_contacts
from ..io.output import atomic_write
from ..model.configuration import body_root
from ..model.motion import Motion

GIF_MAX_FPS = 50.0
SHEET_FRAMES = 8
AZIMUTH, ELEVATION = 30.0, 15.0
JOINT_COLOR = "#d62728"
BONE_COLORS = ("#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#17becf", "#e377c2")
GRID_COLOR = "#cfcfcf"
CONTACT_COLOR = "#ff7f0e"
CAMERAS = ("auto", "follow", "fixed")
FOLLOW_BODY_HEIGHTS = 3.0  # horizontal travel beyond which the "auto" camera follows
FOLLOW_SMOOTHING = 0.5  # seconds: standard deviation of the follow camera's smoothing of the carrier's path
_DPI = 100


@dataclass(frozen=True)
class Camera:
    """A fixed orthographic view: world point ``center`` lands on pixel ``pixel``.

    Attributes
    ----------
    right, up : ndarray, shape (3,)
        Orthonormal world directions shown to the right and up on screen.
    center : ndarray, shape (3,)
        World point (file units) at the middle of the panel.
    scale : float
        Pixels per file unit.
    pixel : tuple of float
        (x, y) pixel coordinates of ``center``.
    track : ndarray, shape (frames, 3), optional
        A follow camera's move per frame (file units, along the floor): at frame f it looks at ``center + track[f]``.
    """

    right: np.ndarray
    up: np.ndarray
    center: np.ndarray
    scale: float
    pixel: tuple[float, float]
    track: np.ndarray | None = None

    def at(self, frame: int) -> "Camera":
        """The fixed camera this one is at ``frame`` (itself when it does not follow)."""
        if self.track is None:
            return self
        return Camera(self.right, self.up, self.center + self.track[frame], self.scale, self.pixel)


class Rendered(NamedTuple):
    """What :func:`render_motions` wrote: frames in the file (cells of a sheet) and the playback rate (1/s)."""

    frames: int
    fps: float


def project(points: np.ndarray, camera: Camera) -> np.ndarray:
    """Pixel coordinates (..., 2) (x right, y down) of world points (..., 3) in file units."""
    relative = np.asarray(points, dtype=float) - camera.center
    x = camera.pixel[0] + camera.scale * (relative @ camera.right)
    y = camera.pixel[1] - camera.scale * (relative @ camera.up)
    return np.stack([x, y], axis=-1)


def _layout(size, panels):
    """Font size (points) and the panel rectangles (x0, y0, width, height) in pixels."""
    width, height = size
    font = float(np.clip(min(height / 40, width / panels / 30), 8, 13))
    font_px = font * _DPI / 72
    top, bottom = 1.9 * font_px, 1.7 * font_px
    panel_width = width / panels
    return font, [(k * panel_width, top, panel_width, height - top - bottom) for k in range(panels)]


def _view(positions, up, names):
    """Screen right and screen up world directions shared by all motions (see the module docstring)."""
    vertical = np.eye(3)[up]
    horizontal = [a for a in range(3) if a != up]
    spread = np.concatenate([(p - p.mean(axis=(0, 1)))[..., horizontal].reshape(-1, 2) for p in positions])
    _, vectors = np.linalg.eigh(spread.T @ spread)
    travel = np.zeros(3)
    travel[horizontal] = vectors[:, -1]
    side = np.cross(vertical, travel)
    azimuth, elevation = np.radians(AZIMUTH), np.radians(ELEVATION)
    behind = np.sin(azimuth) * travel - np.cos(azimuth) * side  # horizontal direction from the body to the camera
    lower = [name.lower() for name in names]
    left = [k for k, name in enumerate(lower) if "left" in name]
    right = [k for k, name in enumerate(lower) if "right" in name]
    facing = np.zeros(3)
    if left and right:  # the body's left is up x facing, so facing = left x up
        facing = np.sum(
            [np.cross((p[:, left].mean(axis=(0, 1)) - p[:, right].mean(axis=(0, 1))), vertical) for p in positions],
            axis=0,
        )
    if np.linalg.norm(facing) < 1e-9:
        facing = np.sum([p[-1, 0] - p[0, 0] for p in positions], axis=0)
    if float(behind @ facing) < 0:
        travel, side, behind = -travel, -side, -behind
    forward = -np.cos(elevation) * behind - np.sin(elevation) * vertical
    screen_right = np.cross(forward, vertical)
    screen_right /= np.linalg.norm(screen_right)
    return screen_right, np.cross(screen_right, forward / np.linalg.norm(forward))


def _horizontal_extent(points, up) -> float:
    horizontal = [a for a in range(3) if a != up]
    flat = points.reshape(-1, 3)[:, horizontal]
    return max(float(np.max(flat.max(axis=0) - flat.min(axis=0))), 1e-9)


def _grid_step(positions, up) -> float:
    """One round grid spacing (1, 2 or 5 times a power of ten) for all panels: about 1/8 of the largest extent."""
    raw = max(_horizontal_extent(p, up) for p in positions) / 8
    return min((m * 10 ** math.floor(math.log10(raw)) for m in (1, 2, 5, 10)), key=lambda s: abs(s - raw))


def _grid(points, up, step=None):
    """Ground grid segments (lines, 2, 3) on the plane through the lowest point, perpendicular to ``up``; lines
    ``step`` file units apart (default from these points alone)."""
    horizontal = [a for a in range(3) if a != up]
    flat = points.reshape(-1, 3)
    low, high = flat[:, horizontal].min(axis=0), flat[:, horizontal].max(axis=0)
    extent = _horizontal_extent(points, up)
    low, high = low - 0.08 * extent, high + 0.08 * extent
    step = _grid_step([points], up) if step is None else step
    ticks = [np.arange(math.floor(lo / step), math.ceil(hi / step) + 1) * step for lo, hi in zip(low, high)]
    level = float(flat[:, up].min())
    segments = []
    for axis in (0, 1):
        a, b = horizontal[axis], horizontal[1 - axis]
        for value in ticks[axis]:
            ends = np.full((2, 3), level)
            ends[:, a], ends[:, b] = value, (ticks[1 - axis][0], ticks[1 - axis][-1])
            segments.append(ends)
    return np.array(segments)


def _shown_points(motion: Motion) -> np.ndarray:
    """Indices of the points drawn: all but a static reference root chain (:func:`body_root`)."""
    hidden = set(body_root(motion)[:-1])
    return np.array([p for p in range(len(motion.skeleton.point_parents)) if p not in hidden], dtype=np.int64)


def _tracks(motions: list[Motion], camera: str) -> list[np.ndarray] | None:
    """Each motion's follow track (frames, 3): its carrier's horizontal path smoothed, relative to its first frame;
    None for a fixed camera ("auto" decides by the travel, see the module docstring)."""
    if camera not in CAMERAS:
        raise ArgumentError(f"camera must be one of {', '.join(CAMERAS)}, got {camera!r}")
    if camera == "fixed":
        return None
    up = motions[0].up_axis()
    paths = []
    for motion in motions:
        path = motion.world_positions()[:, body_root(motion)[-1]].copy()
        path[:, up] = 0.0
        sigma = FOLLOW_SMOOTHING / motion.frame_time
        if len(path) > 1:
            path = gaussian_filter1d(path, sigma, axis=0, mode="nearest")
        paths.append(path - path[:1])
    travel = max(float(np.ptp(path, axis=0).max()) / m.body_height() for path, m in zip(paths, motions))
    if camera == "auto" and travel <= FOLLOW_BODY_HEIGHTS:
        return None
    return paths


def fit_cameras(motions: list[Motion], size: tuple[int, int] = (640, 480), camera: str = "auto") -> list[Camera]:
    """The cameras :func:`render_motions` uses for ``motions`` (already cut to the frame range), one per panel.

    ``size`` is the (width, height) of one frame in pixels; the up axis is the first motion's ``up_axis()``;
    ``camera`` is "auto", "follow" or "fixed" (see the module docstring).
    """
    positions = [m.world_positions()[:, _shown_points(m)] for m in motions]
    names = [motions[0].skeleton.point_names[p] for p in _shown_points(motions[0])]
    return _fit(positions, motions[0].up_axis(), names, size, _tracks(motions, camera))


def _fit(positions, up, names, size, tracks=None):
    if not all(np.all(np.isfinite(p)) and np.abs(p).max(initial=0) < 1e150 for p in positions):
        raise MotionDataError("joint positions are too large or not finite to draw")
    right, screen_up = _view(positions, up, names)
    _, panels = _layout(size, len(positions))
    if tracks is not None:  # frame the body around its track, with a floor patch of one body span around it
        relative = [p - t[:, None] for p, t in zip(positions, tracks)]
        step = _grid_step(relative, up)
        clouds = [np.concatenate([r.reshape(-1, 3), _grid(r, up, step).reshape(-1, 3)]) for r in relative]
    else:
        step = _grid_step(positions, up)
        clouds = [np.concatenate([p.reshape(-1, 3), _grid(p, up, step).reshape(-1, 3)]) for p in positions]
    heights = np.concatenate([cloud @ screen_up for cloud in clouds])  # one vertical placement for all panels
    low, high = heights.min(), heights.max()
    fits = []
    for cloud, (x0, y0, width, height) in zip(clouds, panels):
        x = cloud @ right
        pad = 0.06 * min(width, height)
        scale = min((width - 2 * pad) / max(np.ptp(x), 1e-9), (height - 2 * pad) / max(high - low, 1e-9))
        center = (x.min() + x.max()) / 2 * right + (low + high) / 2 * screen_up
        fits.append((scale, center, (x0 + width / 2, y0 + height / 2)))
    scale = min(f[0] for f in fits)
    return [
        Camera(right, screen_up, center, scale, pixel, None if tracks is None else tracks[k])
        for k, (_, center, pixel) in enumerate(fits)
    ]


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


def _planted(motion: Motion) -> list[tuple[np.ndarray, tuple[int, ...], float]]:
    """Per foot, the frames it is in contact (frames,), its points and the floor's height; none for a skeleton
    without feet or a motion too short to tell."""
    if motion.frame_count < 3:
        return []
    try:
        found = detect_contacts(motion)
    except MotionDataError:
        return []
    return [(foot.contact, foot.leg.foot_points, found.floor) for foot in found.feet]


class _Scene:
    """A figure with one panel per motion whose line data are updated for each frame."""

    def __init__(self, motions, labels, starts, size, camera="auto", contacts=None):
        self.positions = [m.world_positions() for m in motions]
        shown = [_shown_points(m) for m in motions]
        up = motions[0].up_axis()
        tracks = _tracks(motions, camera)
        names = [motions[0].skeleton.point_names[p] for p in shown[0]]
        cameras = _fit([p[:, kept] for p, kept in zip(self.positions, shown)], up, names, size, tracks)
        font, panels = _layout(size, len(motions))
        self.figure = Figure(figsize=(size[0] / _DPI, size[1] / _DPI), dpi=_DPI, facecolor="white")
        self.canvas = FigureCanvasAgg(self.figure)
        axes = self.figure.add_axes((0, 0, 1, 1))
        axes.set_xlim(0, size[0])
        axes.set_ylim(size[1], 0)
        axes.set_axis_off()
        body_px = cameras[0].scale * motions[0].skeleton.characteristic_length()
        line_px, dot_px = float(np.clip(body_px / 100, 1.2, 3.5)), float(np.clip(body_px / 45, 2.5, 7))
        step = _grid_step([p[:, kept] for p, kept in zip(self.positions, shown)], up)
        self.panels = []
        for k, (motion, camera_k, (x0, y0, width, height)) in enumerate(zip(motions, cameras, panels)):
            skeleton = motion.skeleton
            ends = skeleton.end_sites
            child = np.concatenate([np.flatnonzero(skeleton.parents >= 0), skeleton.joint_count + np.arange(len(ends))])
            parent = np.concatenate([skeleton.parents[skeleton.parents >= 0], [e.parent for e in ends]]).astype(int)
            hidden = set(body_root(motion)[:-1])  # a static reference root and its link to the body
            keep = np.array([c not in hidden and p not in hidden for c, p in zip(child, parent)], dtype=bool)
            child, parent = child[keep], parent[keep]
            frames = motion.frame_count
            offsets = np.zeros((frames, 2))
            if camera_k.track is not None:  # the camera's move, in pixels, per frame
                offsets = np.stack(
                    [camera_k.scale * camera_k.track @ camera_k.right, -camera_k.scale * camera_k.track @ camera_k.up],
                    axis=1,
                )
            pixels = project(self.positions[k], camera_k) - offsets[:, None]
            grid = project(_grid(self.positions[k][:, shown[k]], up, step), camera_k)
            clip = Rectangle((x0, y0), width, height, transform=axes.transData, fill=False, visible=False)
            axes.add_patch(clip)
            floor = LineCollection(list(grid), colors=GRID_COLOR, linewidths=0.8 * 72 / _DPI, zorder=1)
            floor.set_clip_path(clip)
            axes.add_collection(floor)
            bones = LineCollection(
                [], colors=BONE_COLORS[k % len(BONE_COLORS)], linewidths=line_px * 72 / _DPI, capstyle="round", zorder=2
            )
            bones.set_clip_path(clip)
            axes.add_collection(bones)
            planted = LineCollection(
                [], colors=CONTACT_COLOR, linewidths=2.2 * line_px * 72 / _DPI, capstyle="round", zorder=2.5
            )
            planted.set_clip_path(clip)
            axes.add_collection(planted)
            (marks,) = axes.plot(
                [], [], "s", color=CONTACT_COLOR, markersize=1.6 * dot_px * 72 / _DPI, markeredgewidth=0, zorder=1.5
            )
            marks.set_clip_path(clip)
            (joints,) = axes.plot(
                [], [], "o", color=JOINT_COLOR, markersize=dot_px * 72 / _DPI, markeredgewidth=0, zorder=3
            )
            joints.set_clip_path(clip)
            feet = []
            if contacts is not None:
                for contact, points, level in contacts[k]:
                    members = set(points)
                    foot_bones = np.flatnonzero([c in members and p in members for c, p in zip(child, parent)])
                    # the mark: the foot's lowest point dropped onto the floor (the contacts' floor)
                    dropped = self.positions[k][:, list(points)].copy()
                    dropped[..., up] = level
                    lowest = np.argmin(self.positions[k][:, list(points), up], axis=1)
                    mark = project(dropped[np.arange(frames), lowest], camera_k) - offsets
                    feet.append((contact, foot_bones, mark))
            fits = max(int(width / (0.72 * font * _DPI / 72)), 4)  # characters of bold text that fit the panel
            label = labels[k] if len(labels[k]) <= fits else labels[k][: fits - 1] + "\u2026"
            axes.text(
                x0 + width / 2, font * 0.5 * _DPI / 72, label, ha="center", va="top", fontsize=font, fontweight="bold"
            )
            text = axes.text(
                x0 + 0.5 * font,
                size[1] - 0.4 * font * _DPI / 72,
                "",
                ha="left",
                va="bottom",
                fontsize=font * 0.9,
                color="#333333",
            )
            if k:
                axes.plot([x0, x0], [0, size[1]], color="#999999", linewidth=0.8)
            shown_joints = shown[k][shown[k] < skeleton.joint_count]
            self.panels.append(
                {
                    "pixels": pixels,
                    "child": child,
                    "parent": parent,
                    "bones": bones,
                    "joints": joints,
                    "joint_points": shown_joints,
                    "text": text,
                    "start": starts[k],
                    "frame_time": motion.frame_time,
                    "floor": floor,
                    "grid": grid,
                    "offsets": offsets,
                    "planted": planted,
                    "marks": marks,
                    "feet": feet,
                }
            )

    def draw(self, frames) -> np.ndarray:
        """RGB pixels (height, width, 3) with each motion at its frame ``frames[k]``."""
        for panel, frame in zip(self.panels, frames):
            points = panel["pixels"][frame]
            segments = np.stack([points[panel["child"]], points[panel["parent"]]], axis=1)
            panel["bones"].set_segments(segments)
            panel["joints"].set_data(points[panel["joint_points"], 0], points[panel["joint_points"], 1])
            if np.any(panel["offsets"]):
                panel["floor"].set_segments(panel["grid"] - panel["offsets"][frame])
            down = [(bones, mark[frame]) for contact, bones, mark in panel["feet"] if contact[frame]]
            panel["planted"].set_segments(segments[np.concatenate([b for b, _ in down])] if down else [])
            panel["marks"].set_data([m[0] for _, m in down], [m[1] for _, m in down])
            number = panel["start"] + int(frame)
            panel["text"].set_text(f"frame {number}   {number * panel['frame_time']:.3f} s")
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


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
    OutputError
        Unknown suffix, ``.mp4`` without ffmpeg, a missing folder, a size under 32 pixels (per panel), fps <= 0.
    MotionDataError
        An empty frame range.
    """
    motions = [motions] if isinstance(motions, Motion) else list(motions)
    if not motions:
        raise ArgumentError("nothing to render")
    kind = Path(path).suffix.lower()
    if kind not in (".gif", ".mp4", ".png"):
        raise OutputError(f"{path}: cannot render to {kind or 'a file without suffix'!r}; use .gif, .mp4 or .png")
    if kind == ".mp4" and not ffmpeg_available():
        raise OutputError(
            f"{path}: writing MP4 needs ffmpeg (on the PATH, or pip install imageio-ffmpeg); write .gif instead"
        )
    folder = Path(path).parent
    if not folder.is_dir():
        raise OutputError(f"{path}: cannot write, folder {folder} does not exist")
    size = (int(size[0]), int(size[1]))
    if size[0] < 32 * len(motions) or size[1] < 32:
        raise OutputError(f"{path}: picture size {size[0]}x{size[1]} is too small")
    if fps is not None and not fps > 0:
        raise OutputError(f"{path}: fps must be positive, got {fps}")
    labels = list(labels) if labels is not None else [_label(m, k) for k, m in enumerate(motions)]
    if len(labels) != len(motions):
        raise ArgumentError(f"{len(labels)} labels for {len(motions)} motions")
    window = frame_range if isinstance(frame_range, slice) else slice(*(frame_range or (None, None)))
    starts = [range(m.frame_count)[window].start for m in motions]
    # contacts come from whole motions (a range of one frame has no speeds), then are cut to the range
    planted = [[(c[window], p, f) for c, p, f in _planted(m)] for m in motions] if contacts else None
    motions = [m.frames(window.start, window.stop) for m in motions]
    rate, plan = frame_plan(motions, fps, gif=kind == ".gif")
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
