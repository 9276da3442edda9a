"""The drawing of the stick-figure pictures: one matplotlib figure, a panel per motion, updated frame by frame.

Each panel draws the bones (one colour per motion, ``BONE_COLORS``), the joints (``JOINT_COLOR``), the ground grid
(``GRID_COLOR``), the motion's label and the frame number and time; views come from :mod:`.camera`.

- Planted feet (:func:`mocapshape.feet.contacts.detect_contacts`) are drawn in ``CONTACT_COLOR``, thicker, with a mark
  on the floor under them.
- A static reference root (a joint that never moves and hands the body on to its one child, as Bandai-Namco's
  ``joint_Root`` at the origin; :func:`mocapshape.model.configuration.body_root`) is not drawn, nor its link to the
  body.

Public names: JOINT_COLOR, BONE_COLORS, GRID_COLOR, CONTACT_COLOR.
"""

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ..errors import MotionDataError
from ..feet.contacts import detect_contacts
from ..model.configuration import body_root
from ..model.motion import Motion
from .camera import _DPI, _fit, _grid, _grid_step, _layout, _shown_points, _tracks, project

JOINT_COLOR = "#d62728"
BONE_COLORS = ("#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#17becf", "#e377c2")
GRID_COLOR = "#cfcfcf"
CONTACT_COLOR = "#ff7f0e"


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
        ups = [m.up_axis() for m in motions]  # each panel's own (its camera, grid and foot marks)
        tracks = _tracks(motions, camera)
        names = [[m.skeleton.point_names[p] for p in kept] for m, kept in zip(motions, shown)]  # each panel's own
        cameras = _fit([p[:, kept] for p, kept in zip(self.positions, shown)], ups, names, size, tracks)
        font, panels = _layout(size, len(motions))
        self.figure = Figure(figsize=(size[0] / _DPI, size[1] / _DPI), dpi=_DPI, facecolor="white")
        self.canvas = FigureCanvasAgg(self.figure)
        axes = self.figure.add_axes((0, 0, 1, 1))
        axes.set_xlim(0, size[0])
        axes.set_ylim(size[1], 0)
        axes.set_axis_off()
        body_px = cameras[0].scale * motions[0].skeleton.characteristic_length()
        line_px, dot_px = float(np.clip(body_px / 100, 1.2, 3.5)), float(np.clip(body_px / 45, 2.5, 7))
        step = _grid_step([p[:, kept] for p, kept in zip(self.positions, shown)], ups)
        self.panels = []
        for k, (motion, camera_k, (x0, y0, width, height)) in enumerate(zip(motions, cameras, panels)):
            skeleton, up = motion.skeleton, ups[k]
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
