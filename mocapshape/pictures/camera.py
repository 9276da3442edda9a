"""The camera of the stick-figure pictures: an orthographic view per panel, fixed or following the body.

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
- Several motions are drawn side by side, one panel each, with one view direction, one scale (pixels per file unit)
  and one vertical placement (a height is on the same pixel row in every panel); each panel is centred
  horizontally on its own motion (all its frames and its ground grid fit). A static reference root
  (:func:`mocapshape.model.configuration.body_root`) is left out of the framing, as it is not drawn. Each panel
  uses its own skeleton: its left/right joints for the side it faces, its feet, its carrier; motions whose up axes
  differ (a Y-up and a Z-up file) each get their own view direction, from their own up axis.

Public names: Camera, project, fit_cameras, CAMERAS, AZIMUTH, ELEVATION, FOLLOW_BODY_HEIGHTS, FOLLOW_SMOOTHING.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..errors import ArgumentError, MotionDataError
from ..model.configuration import body_root
from ..model.motion import Motion

AZIMUTH, ELEVATION = 30.0, 15.0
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
    """Screen right and screen up world directions shared by all motions (see the module docstring); ``names`` are
    each motion's own point names (skeletons may differ: each panel's sides come from its own)."""
    vertical = np.eye(3)[up]
    horizontal = [a for a in range(3) if a != up]
    spread = np.concatenate([(p - p.mean(axis=(0, 1)))[..., horizontal].reshape(-1, 2) for p in positions])
    _, vectors = np.linalg.eigh(spread.T @ spread)
    travel = np.zeros(3)
    travel[horizontal] = vectors[:, -1]
    side = np.cross(vertical, travel)
    azimuth, elevation = np.radians(AZIMUTH), np.radians(ELEVATION)
    behind = np.sin(azimuth) * travel - np.cos(azimuth) * side  # horizontal direction from the body to the camera
    facing = np.zeros(3)
    for p, own in zip(positions, names):
        lower = [name.lower() for name in own]
        left = [k for k, name in enumerate(lower) if "left" in name]
        right = [k for k, name in enumerate(lower) if "right" in name]
        if left and right:  # the body's left is up x facing, so facing = left x up
            facing = facing + np.cross(p[:, left].mean(axis=(0, 1)) - p[:, right].mean(axis=(0, 1)), vertical)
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
    """One round grid spacing (1, 2 or 5 times a power of ten) for all panels: about 1/8 of the largest extent
    (``up``: one axis for all, or each panel's)."""
    ups = [up] * len(positions) if isinstance(up, (int, np.integer)) else list(up)
    raw = max(_horizontal_extent(p, u) for p, u in zip(positions, ups)) / 8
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
    paths = []
    for motion in motions:
        path = motion.world_positions()[:, body_root(motion)[-1]].copy()
        path[:, motion.up_axis()] = 0.0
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

    ``size`` is the (width, height) of one frame in pixels; each motion's up axis is its ``up_axis()``;
    ``camera`` is "auto", "follow" or "fixed" (see the module docstring).
    """
    positions = [m.world_positions()[:, _shown_points(m)] for m in motions]
    names = [[m.skeleton.point_names[p] for p in _shown_points(m)] for m in motions]
    return _fit(positions, [m.up_axis() for m in motions], names, size, _tracks(motions, camera))


def _fit(positions, ups, names, size, tracks=None):
    """The cameras of the panels: ``ups`` is each motion's up axis, ``names`` each one's point names."""
    if not all(np.all(np.isfinite(p)) and np.abs(p).max(initial=0) < 1e150 for p in positions):
        raise MotionDataError("joint positions are too large or not finite to draw")
    if len(set(ups)) == 1:  # one view direction for every panel
        views = [_view(positions, ups[0], names)] * len(positions)
    else:  # up axes differ: each motion is seen the same way round its own
        views = [_view([p], up, [own]) for p, up, own in zip(positions, ups, names)]
    _, panels = _layout(size, len(positions))
    if tracks is not None:  # frame the body around its track, with a floor patch of one body span around it
        relative = [p - t[:, None] for p, t in zip(positions, tracks)]
        step = _grid_step(relative, ups)
        clouds = [np.concatenate([r.reshape(-1, 3), _grid(r, u, step).reshape(-1, 3)]) for r, u in zip(relative, ups)]
    else:
        step = _grid_step(positions, ups)
        clouds = [np.concatenate([p.reshape(-1, 3), _grid(p, u, step).reshape(-1, 3)]) for p, u in zip(positions, ups)]
    # one vertical placement for all panels
    heights = np.concatenate([cloud @ screen_up for cloud, (_, screen_up) in zip(clouds, views)])
    low, high = heights.min(), heights.max()
    fits = []
    for cloud, (right, screen_up), (x0, y0, width, height) in zip(clouds, views, panels):
        x = cloud @ right
        pad = 0.06 * min(width, height)
        scale = min((width - 2 * pad) / max(np.ptp(x), 1e-9), (height - 2 * pad) / max(high - low, 1e-9))
        center = (x.min() + x.max()) / 2 * right + (low + high) / 2 * screen_up
        fits.append((scale, center, (x0 + width / 2, y0 + height / 2)))
    scale = min(f[0] for f in fits)
    return [
        Camera(right, screen_up, center, scale, pixel, None if tracks is None else tracks[k])
        for k, ((_, center, pixel), (right, screen_up)) in enumerate(zip(fits, views))
    ]
