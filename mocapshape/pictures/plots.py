"""PNG plots of the reports that align, distance, close and blend produce (the JSON-ready dicts).

Conventions
- Each function draws with matplotlib's object-oriented API (no pyplot, Agg canvas), renders the PNG into memory
  and writes it with :func:`mocapshape.io.output.atomic_write`. ``size`` is the picture's (width, height) in pixels.
- Distances and closure gaps of rotations are in radians; positions in file units.

Public names: plot_warp, plot_distances, plot_close, plot_blend, pose_distance_curve, plot_contacts, plot_bands,
plot_cycles, plot_search.
"""

import io
import re
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..feet.contacts import Contacts
from ..geometry import so3
from ..io.output import atomic_write
from ..model.motion import Motion
from ..operations.comparison import corresponding

_DPI = 100


def _figure(size):
    figure = Figure(figsize=(size[0] / _DPI, size[1] / _DPI), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure, path):
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=_DPI, facecolor="white")
    atomic_write(path, buffer.getvalue())


def _stem(source) -> str:
    """A file's name without ``.bvh`` (also before a ``[start:stop]`` suffix); ``?`` for None."""
    return re.sub(r"\.bvh(?=$|\[)", "", Path(str(source)).name, flags=re.I) if source else "?"


def plot_warp(report: dict, path: str | Path, *, size: tuple[int, int] = (800, 560)) -> None:
    """The warp of an ``align`` report: fractional frame of the moving motion against each reference frame."""
    warp = np.asarray(report["frames_of_moving"], dtype=float)
    reference, moving = report["reference_frames"], report["moving_frames"]
    figure = _figure(size)
    axes = figure.add_subplot()
    axes.plot([0, reference - 1], [0, moving - 1], "--", color="#888888", label="uniform timing (diagonal)")
    axes.plot(np.arange(len(warp)), warp, color="#1f77b4", linewidth=2, label="optimal warp")
    axes.set(
        xlim=(0, reference - 1),
        ylim=(0, moving - 1),
        xlabel=f"frame of reference {_stem(report['reference'])}",
        ylabel=f"frame of moving {_stem(report['moving'])}",
    )
    axes.set_title(
        f"Time warp of {_stem(report['moving'])} onto {_stem(report['reference'])}\n"
        f"distance {report['distance_before']:.4g} unaligned -> {report['distance_after']:.4g} aligned"
    )
    axes.grid(alpha=0.3)
    axes.legend(loc="upper left")
    _save(figure, path)


def plot_distances(
    report: dict,
    path: str | Path,
    labels: list[str] | None = None,
    *,
    size: tuple[int, int] = (800, 640),
    top: int = 20,
) -> None:
    """A ``distance`` report: per-joint shares for a pair, else the distance matrix as a heatmap.

    A report of one reference against all (``distance`` a vector) is drawn as bars, nearest 40 files.

    For a pair the ``top`` joints by share of the squared distance are shown. For more files the matrix is ordered
    by class label (``labels`` or the report's ``"labels"``, one per file; stable within a class), with the
    class boundaries drawn; file names label the rows and columns when there are at most 30.
    """
    files = [_stem(f) for f in report["files"]]
    matrix = np.asarray(report["distance"], dtype=float)
    labels = labels if labels is not None else report.get("labels")
    figure = _figure(size)
    axes = figure.add_subplot()
    if matrix.ndim == 1:  # one reference against all files
        order = np.argsort(matrix, kind="stable")[:40][::-1]
        axes.barh([files[k] for k in order], matrix[order], color="#1f77b4")
        axes.tick_params(axis="y", labelsize=8 if len(order) > 14 else 10)
        axes.set(
            xlabel="elastic distance",
            title=f"Elastic distance to {_stem(report.get('reference'))}"
            + (f" (the {len(order)} nearest)" if len(order) < len(files) else ""),
        )
        axes.grid(axis="x", alpha=0.3)
        _save(figure, path)
        return
    if len(files) == 2 and report.get("pair"):
        rows = sorted(report["pair"]["per_joint"], key=lambda row: -row["share"])[:top][::-1]
        axes.barh([row["joint"] for row in rows], [100 * row["share"] for row in rows], color="#1f77b4")
        axes.set_xlabel("share of the squared elastic distance (%)")
        axes.tick_params(axis="y", labelsize=8 if len(rows) > 14 else 10)
        axes.set_title(
            f"{files[0]} vs {files[1]}\nelastic distance {matrix[0][1]:.4g} (unaligned "
            f"{np.asarray(report['unaligned'])[0][1]:.4g}); the {len(rows)} largest joint shares"
        )
        axes.grid(axis="x", alpha=0.3)
        _save(figure, path)
        return
    order = np.argsort(labels, kind="stable") if labels is not None else np.arange(len(files))
    image = axes.imshow(matrix[np.ix_(order, order)], cmap="viridis", interpolation="nearest")
    figure.colorbar(image, ax=axes, shrink=0.85, label="elastic distance")
    if len(files) <= 30:
        names = [files[k] for k in order]
        axes.set_xticks(range(len(files)), names, rotation=60, ha="right", fontsize=8 if len(files) > 12 else 9)
        axes.set_yticks(range(len(files)), names, fontsize=8 if len(files) > 12 else 9)
    if labels is not None:
        ordered = [str(labels[k]) for k in order]
        edges = [k for k in range(1, len(ordered)) if ordered[k] != ordered[k - 1]]
        for edge in edges:
            axes.axhline(edge - 0.5, color="white", linewidth=2)
            axes.axvline(edge - 0.5, color="white", linewidth=2)
        bounds = [0] + edges + [len(ordered)]
        top_axis = axes.secondary_xaxis("top")
        top_axis.set_xticks(
            [(a + b - 1) / 2 for a, b in zip(bounds, bounds[1:])], [ordered[a] for a in bounds[:-1]], fontweight="bold"
        )
    if len(files) <= 12:
        for i, row in enumerate(matrix[np.ix_(order, order)]):
            for j, value in enumerate(row):
                axes.text(
                    j,
                    i,
                    f"{value:.3g}",
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if value < 0.6 * matrix.max() else "black",
                )
    axes.set_title(f"Elastic distances between {len(files)} motions")
    _save(figure, path)


def plot_close(report: dict, path: str | Path, *, size: tuple[int, int] = (1000, 560)) -> None:
    """A ``close`` report: the closure functional per iteration and each joint's rotation gap before and after.

    Gaps are on log scales; joints without a gap before and after are left out, a gap of exactly 0 after is drawn
    at the axis' left end. Position gaps (``"<joint> position"``, file units) are listed in the title.
    """
    history = np.asarray(report["phi_history"], dtype=float)
    before, after = report["closure_error_before"], report["closure_error_after"]
    rotations = [k for k in before if not k.endswith(" position")]
    joints = sorted((k for k in rotations if before[k] > 0 or after.get(k, 0.0) > 0), key=lambda k: -before[k])
    omitted = len(rotations) - len(joints)
    figure = _figure(size)
    curve, bars = figure.subplots(1, 2, width_ratios=(1, 1.4))
    positive = history > 0
    curve.semilogy(np.flatnonzero(positive), history[positive], "o-", markersize=3, color="#1f77b4")
    curve.set(xlabel="iteration", ylabel="closure error functional", title="Gradient flow")
    curve.grid(alpha=0.3, which="both")
    values = [v for k in joints for v in (before[k], after.get(k, 0.0)) if v > 0]
    floor = min(values, default=1.0) / 10
    y = np.arange(len(joints))
    bars.barh(y + 0.2, [max(before[k], floor) for k in joints], height=0.4, color="#d62728", label="before")
    bars.barh(y - 0.2, [max(after.get(k, 0.0), floor) for k in joints], height=0.4, color="#2ca02c", label="after")
    bars.set_xscale("log")
    bars.set_xlim(left=floor)
    bars.set_yticks(y, joints, fontsize=7 if len(joints) > 20 else 9)
    bars.invert_yaxis()
    bars.set(
        xlabel="end-to-start rotation gap (rad)",
        title="Gap per joint" + (f" ({omitted} joints without a gap left out)" if omitted else ""),
    )
    bars.legend(loc="lower right")
    bars.grid(axis="x", alpha=0.3, which="both")
    positions = [
        f"{k} gap (file units): {before[k]:.3g} -> {after.get(k, 0.0):.3g}" for k in before if k.endswith(" position")
    ]
    figure.suptitle(
        f"close: {report.get('iterations', len(history) - 1)} iterations; max rotation gap "
        f"{max((before[k] for k in joints), default=0):.3g} -> "
        f"{max((after.get(k, 0.0) for k in joints), default=0):.3g} rad"
        + (f"\n{'; '.join(positions)}" if positions else "")
    )
    _save(figure, path)


def pose_distance_curve(motion: Motion, reference: Motion) -> np.ndarray:
    """Per-frame pose distance (radians), shape (frames of ``motion``,), to ``reference`` at the same normalized time.

    Frame i of ``motion`` (at u = i / (frames - 1)) is compared with ``reference`` sampled on its geodesics at
    fractional frame ``u (reference frames - 1)``: ``sqrt(sum_j |log(R_j R_ref,j^T)|^2)`` over the rotation
    joints (translations ignored). Their joints must correspond by name and tree (:func:`corresponding`).
    """
    reference, motion, _ = corresponding(reference, motion)
    joints = reference.skeleton.rotation_joints
    u = np.arange(motion.frame_count) / max(motion.frame_count - 1, 1)
    rotations = reference.sample(u * (reference.frame_count - 1)).local_rotations()[:, joints]
    angles = so3.log(motion.local_rotations()[:, joints] @ np.swapaxes(rotations, -1, -2))
    return np.sqrt(np.einsum("fjk,fjk->f", angles, angles))


def plot_blend(
    blended: Motion,
    first: Motion,
    second: Motion,
    path: str | Path,
    fraction: float | None = None,
    *,
    size: tuple[int, int] = (800, 500),
) -> None:
    """Pose distance of each frame of ``blended`` to ``first`` and to ``second`` at the same normalized time.

    The distance between ``first`` and ``second`` themselves (unaligned, same normalized time) is drawn for scale.
    """
    names = [_stem(first.source) if first.source else "A", _stem(second.source) if second.source else "B"]
    figure = _figure(size)
    axes = figure.add_subplot()
    u = np.linspace(0, 1, blended.frame_count)
    axes.plot(u, pose_distance_curve(blended, first), color="#1f77b4", linewidth=2, label=f"blend to A ({names[0]})")
    axes.plot(u, pose_distance_curve(blended, second), color="#ff7f0e", linewidth=2, label=f"blend to B ({names[1]})")
    v = np.linspace(0, 1, first.frame_count)
    axes.plot(v, pose_distance_curve(first, second), "--", color="#888888", label="A to B (no alignment)")
    axes.set(xlim=(0, 1), xlabel="normalized time u", ylabel="pose distance (rad)")
    axes.set_ylim(bottom=0)
    axes.set_title(
        "Blend"
        + (f" with weight {fraction:g}" if fraction is not None else "")
        + ": pose distance to A and B at the same normalized time"
    )
    axes.grid(alpha=0.3)
    axes.legend(loc="upper left")
    _save(figure, path)


def plot_contacts(
    contacts: Contacts, path: str | Path, *, first_frame: int = 0, size: tuple[int, int] = (1000, 560)
) -> None:
    """Each foot's lowest point above the floor (% of body height) and horizontal speed (body heights/s) over the
    file's frames, contact intervals shaded and footstrikes marked; one panel per foot."""
    figure = _figure(size)
    panels = figure.subplots(len(contacts.feet), 1, sharex=True, squeeze=False)[:, 0]
    frames = first_frame + np.arange(contacts.frame_count)
    for axes, foot in zip(panels, contacts.feet):
        for start, stop in foot.intervals:
            axes.axvspan(first_frame + start - 0.5, first_frame + stop - 0.5, color="#2ca02c", alpha=0.15, linewidth=0)
        axes.plot(frames, 100 * foot.height, color="#1f77b4", linewidth=1.5, label="lowest foot point above floor")
        for strike in foot.footstrikes:
            axes.axvline(first_frame + strike, color="#2ca02c", linewidth=1)
        axes.set_ylabel("height (% body height)")
        axes.set_ylim(bottom=min(0.0, 100 * float(foot.height.min())))
        speed = axes.twinx()
        speed.plot(frames, foot.speed, color="#ff7f0e", linewidth=1, alpha=0.8, label="slowest foot point's speed")
        speed.set_ylabel("speed (body heights/s)")
        speed.set_ylim(bottom=0)
        axes.set_title(
            f"{foot.leg.side} foot: {len(foot.intervals)} contacts ({100 * float(np.mean(foot.contact)):.0f} % of the "
            f"frames), {len(foot.footstrikes)} footstrikes",
            fontsize=10,
        )
        axes.grid(alpha=0.3)
        lines = axes.get_lines()[:1] + speed.get_lines()
        axes.legend(lines, [line.get_label() for line in lines], loc="upper right", fontsize=8)
    panels[-1].set_xlabel("file frame")
    figure.suptitle(f"Contacts of {_stem(contacts.source)} (shaded; lines: footstrikes); floor {contacts.floor:.4g}")
    _save(figure, path)


def plot_bands(report: dict, path: str | Path, *, size: tuple[int, int] = (900, 900)) -> None:
    """Gait bands (:func:`mocapshape.statistics.cycles.gait_bands`): per joint angle, the mean +- 1 SD over 0-100 %
    of the cycle of the motions read at their elastic warps, beside the same of their plain time-normalized frames."""
    percent = np.asarray(report["percent"], dtype=float)
    names = list(report["angles"])
    figure = _figure(size)
    styles = (("plain", "#999999", "plain time-normalized"), ("elastic", "#1f77b4", "elastic (registered to the mean)"))
    for row, name in enumerate(names):
        axes = figure.add_subplot(len(names), 1, row + 1)
        for kind, colour, label in styles:
            band = report["angles"][name][kind]
            mean, sd = np.asarray(band["mean"]), np.asarray(band["sd"])
            shown = f"{label}, mean SD {report['mean_sd_degrees'][name][kind]:.1f} deg"
            axes.fill_between(percent, mean - sd, mean + sd, color=colour, alpha=0.25, linewidth=0)
            axes.plot(percent, mean, color=colour, linewidth=2, label=shown)
        axes.set(xlim=(0, 100), ylabel=f"{name} (deg)")
        axes.grid(alpha=0.3)
        axes.legend(loc="best", fontsize=8)
        if row == len(names) - 1:
            axes.set_xlabel("% of the gait cycle (footstrike to footstrike)")
    figure.suptitle(
        f"{report['side']} leg: mean +- 1 SD of {report['motions']} cycles, elastic registration against plain time "
        "normalization"
    )
    _save(figure, path)


def plot_cycles(report: dict, path: str | Path, *, size: tuple[int, int] = (1000, 360)) -> None:
    """The take's timeline (seconds of the file) with each cycle of a ``cycles`` report as a bar on its foot's lane
    (one lane for repetitions), labelled with its seam cost in degrees; footstrikes as ticks."""
    figure = _figure(size)
    axes = figure.add_subplot()
    rows = report["cycles"]
    lanes = sorted({row["foot"] or "repetitions" for row in rows}) or ["cycles"]
    step = report["frame_time"]
    begin = report["first_frame"] * step
    colours = ("#1f77b4", "#ff7f0e")
    for k, row in enumerate(rows):
        lane = lanes.index(row["foot"] or "repetitions")
        start, width = row["start_seconds"], row["seconds"]
        axes.broken_barh([(start, width)], (lane - 0.35, 0.7), color=colours[k % 2], alpha=0.75)
        axes.text(start + width / 2, lane, f"{row['seam_degrees']:.1f}", ha="center", va="center", fontsize=7)
    for side, strikes in (report.get("footstrikes") or {}).items():
        if side in lanes:
            lane = lanes.index(side)
            axes.plot([f * step for f in strikes], [lane + 0.45] * len(strikes), "|", color="#2ca02c", markersize=9)
    axes.set(xlim=(begin, begin + report["frames"] * step), ylim=(-0.7, len(lanes) - 0.3), xlabel="seconds of the file")
    axes.set_yticks(range(len(lanes)), lanes)
    axes.set_title(
        f"{len(rows)} cycles of {_stem(report['file'])} by {report['method']} (labels: seam cost, degrees; "
        "ticks: footstrikes)",
        fontsize=10,
    )
    axes.grid(axis="x", alpha=0.3)
    _save(figure, path)


def plot_search(panels: list[dict], path: str | Path, *, size: tuple[int, int] = (1000, 0)) -> None:
    """One panel per take searched: the screen's distance profile (the best window ending at each time) over the
    take's seconds, each match shaded and labelled with its rank. ``panels``: dicts with ``take``, ``query``,
    ``seconds``, ``values`` (lists) and ``matches`` (dicts with ``rank``, ``start_seconds``, ``stop_seconds``,
    ``distance``); the height grows with the panels when ``size[1]`` is 0."""
    height = size[1] or 160 + 200 * max(1, len(panels))
    figure = _figure((size[0], height))
    axes_list = figure.subplots(max(1, len(panels)), 1, squeeze=False)[:, 0]
    for axes, panel in zip(axes_list, panels):
        values = np.asarray(panel["values"], dtype=float)
        seconds = np.asarray(panel["seconds"], dtype=float)
        finite = np.isfinite(values)
        axes.plot(seconds[finite], values[finite], color="#1f77b4", linewidth=1, label="screen profile")
        for match in panel["matches"]:
            axes.axvspan(match["start_seconds"], match["stop_seconds"], color="#d62728", alpha=0.2, linewidth=0)
            axes.annotate(
                f"{match['rank']}: {match['distance']:.3g}",
                (match["start_seconds"], 1.0),
                xycoords=("data", "axes fraction"),
                va="top",
                fontsize=7,
                color="#d62728",
            )
        axes.set_ylabel("distance")
        axes.set_title(f"{_stem(panel['query'])} in {_stem(panel['take'])}", fontsize=9)
        axes.grid(alpha=0.3)
    axes_list[-1].set_xlabel("seconds of the take (a window ending there)")
    _save(figure, path)
