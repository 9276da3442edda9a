"""The ``mocapshape`` command line: parse arguments, make one library call, print.

The only module that imports click or rich. Data (tables, JSON, CSV) goes to stdout; messages go to stderr.
Exit codes: 0 ok, 1 other error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output.
"""

import errno
import logging
import math
import os
import signal
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import click
import numpy as np
from rich.console import Console
from rich.table import Table

from .batch import Entry, collect_inputs, distance_matrix
from .errors import MocapshapeError, MotionDataError, NotConvergedError, OutputError
from .io.bvh import read_bvh, write_bvh
from .io.export import EXPORT_SUFFIXES, describe, export_positions
from .io.output import atomic_write, check_outputs, json_text
from .limits import FPS_RANGE, MAX_FILE_BYTES, MAX_FRAME_TIME, MAX_FRAMES, MAX_VALUE, MIN_FRAME_TIME
from .model.editing import INTERPOLATIONS, renamed, resample, with_euler_order
from .model.editing import mirror as mirror_motion
from .model.joint_maps import PRESETS, parse_joint_map, preset_map
from .model.metric import GEOMETRIES, HEADINGS, Metric, read_joint_weights
from .operations.alignment import align as align_motions
from .operations.closing import ROOT_MODES
from .operations.closing import close as close_motion
from .operations.comparison import corresponding
from .operations.concat import concatenate_with_seams
from .version import __version__

EXIT_CODES_HELP = (
    "Exit codes: 0 ok, 1 error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output. "
    f"Inputs: BVH files of at most {MAX_FILE_BYTES >> 30} GiB, Frame Time {MIN_FRAME_TIME:g} to {MAX_FRAME_TIME:g} s, "
    f"values at most {MAX_VALUE:g} in magnitude."
)

stderr = Console(stderr=True, highlight=False, soft_wrap=True)


class _StdoutConsole(Console):
    """rich on stdout; a closed pipe is the one-line error and exit 73 of every stdout that cannot take data."""

    def on_broken_pipe(self) -> None:
        raise OutputError("stdout: cannot write (Broken pipe)")


class _Failure(click.ClickException):
    """A mocapshape error on its way out: click prints ``Error: message`` to stderr and exits with our code."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code  # type: ignore[misc]  # click declares a class default; ours varies


class _Group(click.Group):
    def invoke(self, ctx):
        try:
            # overflow in absurd inputs is caught by explicit finiteness checks, not printed as numpy warnings
            with np.errstate(all="ignore"):
                return super().invoke(ctx)
        except MocapshapeError as error:
            raise _Failure(str(error), error.exit_code) from None
        except OSError as error:
            # files are written through atomic_write and the pair log, which name them (OutputError); a bare
            # write error without a file name is what stdout raises when it cannot take the data
            if error.filename is not None or error.errno not in _WRITE_ERRORS:
                raise
            raise _Failure(f"stdout: cannot write ({error.strerror or error})", 73) from None


_WRITE_ERRORS = {errno.EPIPE, errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EBADF}


def _stdout_broken() -> bool:
    """Whether stdout still holds data it cannot take (a full device, a closed pipe): a flush fails."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        return True
    return False


class _ColonPair(click.ParamType):
    """Two values written ``A:B``; subclasses read one side (``side``, ValueError when bad) and say what a good
    value looks like (``example``)."""

    example = ""

    def side(self, text: str):
        raise NotImplementedError

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = str(value).split(":")
        try:
            if len(parts) != 2:
                raise ValueError
            return tuple(self.side(part.strip()) for part in parts)
        except ValueError:
            self.fail(f"{value!r} is not {self.example}", param, ctx)


class FrameRange(_ColonPair):
    """``START:END`` frame slice, 0-based, END exclusive, either side optional (``1:`` drops frame 0)."""

    name = "START:END"
    example = "a frame range like 1:200, 1: or :-1"

    def side(self, text: str) -> int | None:
        return int(text) if text else None


class Number(click.ParamType):
    """A finite number (NaN and infinities are refused), optionally bounded: ``minimum <= x`` (``< x`` when
    ``open_minimum``) and ``x <= maximum``."""

    name = "NUMBER"

    def __init__(self, minimum: float | None = None, maximum: float | None = None, open_minimum: bool = False):
        self.minimum, self.maximum, self.open_minimum = minimum, maximum, open_minimum

    def convert(self, value, param, ctx):
        try:
            number = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        low_ok = self.minimum is None or (number > self.minimum if self.open_minimum else number >= self.minimum)
        if not low_ok or (self.maximum is not None and number > self.maximum):
            bounds = f"{'>' if self.open_minimum else '>='} {self.minimum:g}" if self.minimum is not None else ""
            if self.maximum is not None:
                bounds += (" and " if bounds else "") + f"<= {self.maximum:g}"
            self.fail(f"{value!r} is out of range: it must be {bounds}", param, ctx)
        return number


class EulerOrder(click.ParamType):
    """A permutation of XYZ (any case), e.g. ``ZXY``."""

    name = "ORDER"

    def convert(self, value, param, ctx):
        order = str(value).upper()
        if len(order) != 3 or set(order) != set("XYZ"):
            self.fail(f"{value!r} is not an Euler order like ZXY (a permutation of X, Y, Z)", param, ctx)
        return order


FRAMES = FrameRange()
EULER_ORDER = EulerOrder()
FILE_PATH = click.Path(dir_okay=False)
CORES = os.cpu_count() or 1
MAX_JOBS = 256  # local worker processes (each holds every SRV of the batch)
MAX_ANALYSIS_RATE = 1000.0  # Hz: above the rate of any capture; frames made by resampling are bounded too
MAX_ITERATIONS = 1_000_000  # of close's gradient flow (the report keeps one error per iteration)
JOBS_HELP = f"Local worker processes (or Dask workers with --dask local), at most {MAX_JOBS}."
strict_option = click.option(
    "--strict", is_flag=True, help="Refuse files whose 'Frames:' count disagrees with the rows."
)
force_option = click.option("--force", is_flag=True, help="Allow writing over an input file.")
plot_option = click.option(
    "--plot", "plot_path", type=click.Path(dir_okay=False), help="Also draw what was computed to this PNG."
)


class JointMapOption(click.ParamType):
    """A joint map: a preset's name, 'auto', or a JSON/CSV file (loaded here, so a bad one stops before any work)."""

    name = "FILE|PRESET|auto"

    def convert(self, value, param, ctx):
        return parse_joint_map(value)


map_option = click.option(
    "--map",
    "joint_map",
    type=JointMapOption(),
    metavar="FILE|PRESET|auto",
    help="Rename the second motion's joints into the first's names: a JSON {theirs: ours} or CSV theirs,ours file, "
    f"a preset ({', '.join(PRESETS)}), or 'auto' (the one preset that makes the trees match).",
)
common_joints_option = click.option(
    "--common-joints", is_flag=True, help="Compare on the joints both motions have (the others are named on stderr)."
)


def _note_matching(name: str, matching, first: str | None = None) -> None:
    """Say on stderr which preset a joint map used for file ``name`` and which joints ``--common-joints`` left out
    of it (and of the ``first`` file, for a pair)."""
    if matching.preset:
        stderr.print(f"{name}: joints renamed by the {matching.preset!r} joint map")
    for path, dropped in ((first, matching.dropped_first), (name, matching.dropped_second)):
        if dropped and path:
            stderr.print(f"warning: {path}: --common-joints leaves out {', '.join(dropped)}")


def read_motion(path, strict: bool = False, frames=None):
    """Read a BVH file, print its warnings on stderr, optionally keep a frame range."""
    notes: list[str] = []
    motion = read_bvh(path, strict=strict, warnings=notes)
    for note in notes:
        stderr.print(f"warning: {note}")
    return motion.frames(*frames) if frames else motion


# --- contacts, landmarks, footplants, transitions in blend, align, close, distance (issue 11) ------------------------


class TransitionWindow(_ColonPair):
    """``START:LENGTH`` of a transition: seconds, or frames of the blend with an ``f`` suffix (``90f:30f``); each
    side becomes (number, in frames)."""

    name = "START:LENGTH"
    example = "a transition like 1.5:0.5 (seconds) or 90f:30f (frames)"

    def side(self, text: str) -> tuple[float, bool]:
        frames = text.lower().endswith("f")
        number = float(text[:-1] if frames else text)
        if not math.isfinite(number):
            raise ValueError
        return number, frames

    def convert(self, value, param, ctx):
        parsed = super().convert(value, param, ctx)
        if parsed[0][0] < 0 or parsed[1][0] <= 0:
            self.fail(f"{value!r}: the start must be >= 0 and the length > 0", param, ctx)
        return parsed


def match_option(default: str, choices: tuple[str, ...]):
    """``--match``: whole motions, or the shorter against its best window of the longer."""
    extra = " 'auto': window where one lasts more than 1.5 times the other, else whole." if "auto" in choices else ""
    return click.option(
        "--match",
        type=click.Choice(list(choices)),
        default=default,
        show_default=True,
        help="'whole': whole motion against whole motion; 'window': the shorter (in seconds) against its best "
        "window of the longer, at least half the shorter's duration." + extra,
    )


def landmarks_option(function):
    return click.option(
        "--landmarks",
        "landmarks",
        metavar="contacts|FILE",
        help="Pin the warp through frame pairs: 'contacts' (both motions' footstrikes and toe-offs of each foot, "
        "paired in order) or a JSON/CSV file of [first, second] file frames.",
    )(function)


def blend_footplant_options(function):
    """Options of blend for landmarks, footplants, transitions and the report."""
    options = [
        landmarks_option,
        click.option("--no-landmarks", is_flag=True, help="Do not pin the warp through the contacts."),
        click.option("--no-footplants", is_flag=True, help="Plain SRV blend: do not hold planted feet."),
        click.option(
            "--transition",
            type=TransitionWindow(),
            help="Play FIRST, move into SECOND over this window of the blend (START:LENGTH in seconds, or frames "
            "with an f suffix; smoothstep ease), then play SECOND; replaces --weight.",
        ),
        click.option(
            "--weights-curve",
            type=click.Path(dir_okay=False),
            help="Blend fraction over the blend's time: JSON [[seconds, weight], ...] or CSV lines seconds,weight.",
        ),
        click.option("--report", "report_path", type=click.Path(dir_okay=False), help="Write the blend report (JSON)."),
        click.option("--json", "as_json", is_flag=True, help="Print the blend report as JSON on stdout."),
    ]
    for option in reversed(options):
        function = option(function)
    return function


def _transition_fractions(fractions, feet) -> tuple:
    """The fractions to blend: the --weight values, or one transition (window or weight curve)."""
    from .operations.blending import read_weight_curve

    chosen = [name for name in ("transition", "weights_curve") if feet[name]]
    if len(chosen) > 1:
        raise click.UsageError("choose one of --transition and --weights-curve")
    if not chosen:
        return tuple(fractions)
    source = click.get_current_context().get_parameter_source("fractions")
    if source is not None and source.name != "DEFAULT":
        raise click.UsageError("--transition and --weights-curve replace --weight; give only one of them")
    if feet["weights_curve"]:
        return (read_weight_curve(feet["weights_curve"]),)
    return (feet["transition"],)


def _weight_name(weight) -> str:
    return f"{weight:g}" if isinstance(weight, float) else "transition"


def _read_with_offset(path, strict, frame_range):
    """The motion of ``path`` (its frame range kept) and the file frame of its frame 0."""
    motion = read_motion(path, strict)
    if not frame_range:
        return motion, 0
    kept = motion.frames(*frame_range)
    return kept, range(motion.frame_count)[slice(*frame_range)].start


def _landmark_spec(value, offsets, default):
    """The library's landmarks for a --landmarks value: 'contacts', a file of file frames (moved by ``offsets``,
    the file frames of both motions' frame 0), or ``default`` when not given."""
    from .feet.landmarks import Landmark, read_landmarks

    if value is None:
        return default
    if value.strip().lower() == "contacts":
        return "contacts"
    return [Landmark(mark.first - offsets[0], mark.second - offsets[1], mark.label) for mark in read_landmarks(value)]


def _blend_with_feet(
    motions, offsets, fractions, metric, frame_count, fps, outputs, feet, joint_map=None, common_joints=False
):
    """The blends, their report (landmarks, foot quality of inputs and outputs, footplants) and how the second
    motion's joints were matched."""
    from .operations.blending import Transition, blend_report, blend_with_plan, plan_blend

    spec = None if feet["no_landmarks"] else _landmark_spec(feet["landmarks"], offsets, "auto")
    if feet["no_landmarks"] and feet["landmarks"]:
        raise click.UsageError("choose one of --landmarks and --no-landmarks")
    frame_time = 1 / fps if fps else motions[0].frame_time
    plan = plan_blend(motions[0], motions[1], metric, joint_map=joint_map, common_joints=common_joints, landmarks=spec)
    chosen = []
    for fraction in fractions:
        if isinstance(fraction, tuple):  # a transition window, frames converted with the blend's frame time
            start, length = ((value * frame_time if frames else value) for value, frames in fraction)
            fraction = Transition(start, length)
        chosen.append(fraction)
    results = [
        blend_with_plan(
            plan,
            fraction,
            frames=frame_count,
            frame_time=1 / fps if fps else None,
            footplants=not feet["no_footplants"],
        )
        for fraction in chosen
    ]
    for fraction, result in zip(chosen, results):
        if isinstance(fraction, Transition) and result.fractions.max() < 1.0:
            end = (result.motion.frame_count - 1) * result.motion.frame_time
            stderr.print(
                f"warning: the blend ends at {end:.3g} s, before the transition ({fraction.start:.3g} s + "
                f"{fraction.length:.3g} s) reaches SECOND (weight {result.fractions.max():.3g} at the end)"
            )
    report = blend_report(plan, results, outputs)
    for mark in report["landmarks"]:  # file frames in the report
        mark["first"] += offsets[0]
        mark["second"] += offsets[1]
    return [result.motion for result in results], report, plan.matching


def _feet_summary(inputs, output) -> str:
    """'; feet: sliding ...' for the stderr summary line ('' without feet)."""
    if not output or not inputs.get("first") or not inputs.get("second"):
        return ""
    a, b = inputs["first"], inputs["second"]
    return (
        f"; feet sliding {output['sliding_percent_of_contact']:.0f} % of contact frames (inputs "
        f"{a['sliding_percent_of_contact']:.0f} %, {b['sliding_percent_of_contact']:.0f} %), contact "
        f"{output['contact_time_percent']:.0f} % (inputs {a['contact_time_percent']:.0f} %, "
        f"{b['contact_time_percent']:.0f} %), penetration {output['penetration_max_percent_body_height']:.2f} % "
        "of body height"
    )


def _pose_summary(entry, names) -> str:
    """'; pose change ...' against each input, for a synthesis' stderr line ('' without a pose report)."""
    changes = entry.get("pose_change")
    if not changes:
        return ""
    parts = [f"{changes[n]['mean_degrees']:.1f} / {changes[n]['max_degrees']:.1f}" for n in names if n in changes]
    return f"; pose change mean / max {', '.join(parts)} deg against the {' and '.join(names)} input frames"


def _blend_report_out(report, feet, outputs) -> None:
    if feet["as_json"] and "-" in outputs:
        raise click.UsageError("--json and -o - would both use stdout")
    if feet["report_path"]:
        atomic_write(feet["report_path"], json_text(report))
    if feet["as_json"]:
        click.echo(json_text(report), nl=False)


def _loop_window_summary(report) -> str:
    """The loop window, its seam and the pose change, for close's stderr line."""
    if "window" not in report:
        return ""
    window, seam, change = report["window"], report["seam"], report["pose_change"]
    what = {
        "contacts": f"{window['cycles']} gait cycle{'s' if window['cycles'] != 1 else ''} of the {window['foot']} foot",
        "self-similarity": "a repetition by self-similarity",
        "range": "--range",
    }.get(window["method"], window["reason"] if window["method"] == "whole" else window["method"])
    return (
        f"; loop window frames {window['start_frame']}:{window['stop_frame']} ({window['start_seconds']:.2f}-"
        f"{window['stop_seconds']:.2f} s, {what}); seam step {seam['step_degrees']:.1f} deg (input's 99th "
        f"percentile {seam['input_step_p99_degrees']:.1f}); "
        f"pose change mean {change['mean_degrees']:.1f}, max {change['max_degrees']:.1f} deg"
    )


def _loop_feet_summary(feet) -> str:
    if not feet:
        return ""
    before, after = feet["input"], feet["output"]
    return (
        f"; feet sliding {before['sliding_percent_of_contact']:.0f} % -> {after['sliding_percent_of_contact']:.0f} % "
        f"of contact frames, penetration {after['penetration_max_percent_body_height']:.2f} % of body height"
    )


def _distance_with_landmarks(
    inputs, list_file, reference, no_align, as_json, as_csv, output, force, landmarks, options
):
    """``distance A B --landmarks ...``: the pair's distance with the warp pinned, and each landmark's residual."""
    from .operations.comparison import distance as pair_distance

    if list_file or reference or len(inputs) != 2:
        raise click.UsageError("--landmarks compares one pair: give exactly two BVH files")
    if no_align:
        raise click.UsageError("--landmarks pins the time warp; it cannot be used with --no-align")
    if as_csv:
        raise click.UsageError("--landmarks reports a pair: use --json or the table")
    check_outputs([output], list(inputs), force=force)
    (a, offset_a), (b, offset_b) = (_read_with_offset(path, options["strict"], options["frames"]) for path in inputs)
    result = pair_distance(a, b, metric_from(options), landmarks=_landmark_spec(landmarks, (offset_a, offset_b), None))
    report = result.to_dict(inputs, (offset_a, offset_b))
    if as_json or output:
        atomic_write(output or "-", json_text(report))
        return
    click.echo(
        f"elastic distance {result.distance:.4f} through {len(result.landmarks)} landmarks "
        f"(unaligned {result.unaligned:.4f}); largest residual "
        f"{max((abs(r) for r in result.residuals), default=0.0):.3g} frames"
    )
    table = Table(title="landmarks (file frames)", title_justify="left")
    for column in ("label", "first", "second", "residual"):
        table.add_column(column, justify="left" if column == "label" else "right")
    for mark in report["landmarks"]:
        table.add_row(mark["label"], f"{mark['first']:g}", f"{mark['second']:g}", f"{mark['residual_frames']:.3g}")
    Console(highlight=False).print(table)


@click.group(cls=_Group, epilog=EXIT_CODES_HELP)
@click.version_option(__version__, prog_name="mocapshape")
def cli():
    """Elastic shape analysis of BVH motion capture: blend, close, distance, align."""


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of tables.")
@strict_option
def info(files, as_json, strict):
    """Show skeleton, channels, frames and timing of BVH FILES."""
    reports, worst = [], 0
    for path in files:
        notes: list[str] = []
        try:
            reports.append(describe(read_bvh(path, strict=strict, warnings=notes), notes))
        except MocapshapeError as error:
            stderr.print(f"Error: {error}")
            reports.append({"file": path, "error": str(error)})
            worst = max(worst, error.exit_code)
    if as_json:
        click.echo(json_text(reports), nl=False)
    else:
        console = _StdoutConsole(highlight=False)
        for report in reports:
            if "error" not in report:
                click.echo(
                    f"{report['file']}: {report['joints']} joints, {report['channels']} channels, "
                    f"{report['frames']} frames at {report['fps']:.6g} fps "
                    f"(frame time {report['frame_time']!r} s), {report['duration']:.3f} s"
                )
                for warning in report["warnings"]:
                    click.echo(f"  warning: {warning}")
                console.print(_info_table(report))
    if worst:
        sys.exit(worst)


def _info_table(report: dict) -> Table:
    table = Table()
    for column in ("joint", "parent", "position", "rotation", "offset"):
        table.add_column(column, overflow="fold")
    for joint in report["skeleton"]:
        position = "".join(name[0] for name in joint["channels"] if name.endswith("position"))
        table.add_row(
            joint["name"],
            joint["parent"] or "-",
            position or "-",
            joint["rotation_order"] or "-",
            " ".join(f"{v:.6g}" for v in joint["offset"]),
        )
    return table


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", required=True, help=f"BVH file, '-' for stdout, or positions as {', '.join(EXPORT_SUFFIXES)}."
)
@click.option(
    "--frames",
    "--range",
    "frames",
    type=FRAMES,
    help="Keep frames START:END (0-based, END exclusive), e.g. 1: to drop a T-pose.",
)
@click.option(
    "--map",
    "joint_map",
    type=JointMapOption(),
    metavar="FILE|PRESET",
    help=f"Rename joints: a JSON {{old: new}} or CSV old,new file, or a preset ({', '.join(PRESETS)}) to rename into.",
)
@click.option(
    "--euler-order", type=EULER_ORDER, help="Write every three-axis joint's rotations in this order, e.g. ZXY."
)
@click.option(
    "--mirror",
    type=click.Choice(["auto", "X", "Y", "Z"], case_sensitive=False),
    is_flag=False,
    flag_value="auto",
    help="Swap left and right (partners from the tree's symmetry, names breaking ties) and reflect through the world "
    "plane normal to this axis (default: the body's lateral axis, from the rest pose's left and right offsets).",
)
@click.option(
    "--fps",
    type=Number(*FPS_RANGE),
    help=f"Resample to this frame rate, {FPS_RANGE[0]:g} to {FPS_RANGE[1]:,.0f} (on the group; see --interpolation).",
)
@click.option(
    "--interpolation",
    type=click.Choice(INTERPOLATIONS),
    default="cubic",
    show_default=True,
    help="For --fps: cubic Hermite on the group (through every frame) or linear (slerp).",
)
@strict_option
@force_option
def convert(source, output, frames, joint_map, euler_order, mirror, fps, interpolation, strict, force):
    """Rewrite SOURCE through mocapshape's reader and writer (optionally renamed, reordered, mirrored, resampled,
    in that order), or export world joint positions."""
    if joint_map == "auto":
        raise click.UsageError("--map auto needs two motions; give a file or a preset to convert")
    check_outputs([output], [source], force=force)
    motion = read_motion(source, strict, frames)
    if joint_map:
        mapping = preset_map(joint_map, motion.skeleton.joint_names) if isinstance(joint_map, str) else joint_map
        missing = [name for name in mapping if name not in motion.skeleton.joint_names]
        if missing:
            raise MotionDataError(f"{joint_map}: names joints {source} does not have: {', '.join(missing)}")
        motion = renamed(motion, mapping)
    if euler_order:
        motion = with_euler_order(motion, euler_order)
    if mirror:
        motion = mirror_motion(motion, None if mirror == "auto" else "XYZ".index(mirror.upper()))
    if fps:
        motion = resample(motion, fps, interpolation=interpolation)
    if output.lower().endswith(EXPORT_SUFFIXES):
        export_positions(motion, output)
    else:
        write_bvh(motion, output)


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("sources", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, help="The concatenated BVH ('-' for stdout).")
@click.option(
    "--root",
    type=click.Choice(["continue", "keep"]),
    default="continue",
    show_default=True,
    help="continue: move each clip along the floor to start where the previous one ends; keep: as captured.",
)
@click.option(
    "--map",
    "joint_map",
    type=JointMapOption(),
    metavar="FILE|PRESET|auto",
    help="Rename the later clips' joints into the first's.",
)
@strict_option
@force_option
@click.option(
    "--transition",
    type=Number(minimum=0, maximum=MAX_FRAME_TIME * MAX_FRAMES),
    default=0.0,
    show_default=True,
    help="Seconds over which each clip's start overlaps the previous clip's end, played as the elastic transition "
    "from one into the other (0: a cut).",
)
@click.option(
    "--report",
    "report_path",
    type=click.Path(dir_okay=False),
    help="Write the seams' report (JSON: frames, footplants, pose change against both clips).",
)
def concat(sources, output, root, joint_map, strict, force, transition, report_path):
    """Play SOURCES one after another, in the first one's skeleton and frame rate.

    Joints correspond by name and parent (--map renames them); a clip of another layout is read through the
    correspondence (its translations scaled by the ratio of leg lengths), one of another frame rate is resampled.
    With --transition the seams are blended (see blend --transition) and the result is shorter by the overlaps.
    """
    if len(sources) < 2:
        raise click.UsageError("concat needs at least two clips")
    check_outputs([output, report_path], list(sources), force=force)
    motions = [read_motion(path, strict) for path in sources]
    motions = [motions[0]] + [corresponding(motions[0], m, joint_map)[1] for m in motions[1:]]
    result = concatenate_with_seams(motions, root=root, transition=transition)
    joined = result.motion
    write_bvh(joined, output)
    if report_path:
        atomic_write(report_path, json_text({"sources": list(sources), "output": output, **result.to_dict()}))
    if output != "-":
        seams = "".join(
            f"; seam {seam['start_frame']}:{seam['stop_frame']}" + _pose_summary(seam, ("first", "second"))
            for seam in result.seams
        )
        stderr.print(
            f"wrote {output}: {joined.frame_count} frames at {joined.fps:.6g} fps from {len(sources)} clips{seams}"
        )


def _rebuilt_geometry_option(verb: str):
    """``--geometry`` of the commands that write new rotations (blend, close): rotations by default."""
    return click.option(
        "--geometry",
        type=click.Choice(GEOMETRIES),
        default="rotations",
        show_default=True,
        help=f"{verb} joint rotations, or bone directions in the world (rotations rebuilt from them).",
    )


def _non_negative(flag: str, default: float, help_text: str, maximum: float | None = None):
    """A finite, non-negative number option (at most ``maximum``) with its default shown."""
    return click.option(
        flag, type=Number(minimum=0, maximum=maximum), default=default, show_default=True, help=help_text
    )


def analysis_options(function):
    """Options shared by the commands that compare motions; they become a Metric."""
    options = [
        click.option(
            "--frames",
            "--range",
            "frames",
            type=FRAMES,
            help="Use frames START:END of every input (1: drops a CMU T-pose).",
        ),
        click.option("--joints", help="Comma-separated joints to compare (default: all)."),
        click.option("--exclude", help="Comma-separated joints to leave out."),
        click.option(
            "--joint-weights",
            type=click.Path(dir_okay=False),
            help="JSON {joint: weight} or lines 'joint,weight' (default weight 1).",
        ),
        click.option(
            "--geometry",
            type=click.Choice(GEOMETRIES),
            default="directions",
            show_default=True,
            help="Compare bone directions in the world (S^2 per bone, plus the root path) or joint rotations "
            "(SO(3) per joint).",
        ),
        click.option(
            "--heading",
            type=click.Choice(HEADINGS),
            default="free",
            show_default=True,
            help="free: minimize over a turn of the second motion about the up axis (facing directions differ).",
        ),
        _non_negative(
            "--analysis-rate",
            60.0,
            f"Hz, at most {MAX_ANALYSIS_RATE:g}: distances and warps use each motion resampled to this rate "
            "(0: each file's own frames).",
            maximum=MAX_ANALYSIS_RATE,
        ),
        _non_negative(
            "--cutoff", 6.0, "Hz: low-pass filter on the group before resampling (-3 dB point; 0: no filter)."
        ),
        _non_negative(
            "--translation-weight",
            1.0,
            "Weight of the root path, in body heights (1 body height counts like 1 radian; 0 ignores it).",
        ),
        click.option(
            "--max-step",
            type=click.IntRange(1, 20),
            default=7,
            show_default=True,
            help="Warp steps (a, b) coprime with a, b <= this (7 gives 35 slopes).",
        ),
        click.option("--exact", is_flag=True, help="Always solve the full DP table (no coarse-to-fine)."),
        strict_option,
    ]
    for option in reversed(options):
        function = option(function)
    return function


def metric_from(options: dict, align: bool = True) -> Metric:
    """The Metric of the analysis options."""

    def split(text):
        return tuple(n.strip() for n in text.split(",") if n.strip()) if text else None

    return Metric(
        geometry=options["geometry"],
        heading=options["heading"],
        analysis_rate=options["analysis_rate"],
        cutoff=options["cutoff"],
        translation_weight=options["translation_weight"],
        joint_weights=read_joint_weights(options["joint_weights"]) if options["joint_weights"] else {},
        joints=split(options["joints"]),
        exclude=split(options["exclude"]) or (),
        align=align,
        max_step=options["max_step"],
        coarse_to_fine=not options["exact"],
    )


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("inputs", nargs=-1)
@click.option("--list", "list_file", type=FILE_PATH, help="A file of lines 'path' or 'path<tab or ,>label'.")
@click.option("--reference", type=FILE_PATH, help="Compare this motion with each input instead of all pairs.")
@click.option(
    "--label-pattern", help="Regular expression on file names; group 1 is the label, e.g. 'dataset-2_([^_]+)_'."
)
@click.option("--nearest", type=click.IntRange(min=0), default=0, help="List each file's K nearest neighbours.")
@click.option("--no-align", is_flag=True, help="Unaligned (parametrized) distances only: no time warping.")
@click.option("--json", "as_json", is_flag=True, help="Print the full report as JSON.")
@click.option("--csv", "as_csv", is_flag=True, help="Print the distance matrix as CSV.")
@click.option("-o", "--output", help="Write the report here instead of stdout (.json or .csv by suffix).")
@click.option("--jsonl", type=FILE_PATH, help="Stream every finished pair to this JSON Lines file.")
@click.option("--resume", is_flag=True, help="Continue the run logged in --jsonl; compute only missing pairs.")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False), help="Keep SRVs here for faster re-runs.")
@click.option("-j", "--jobs", type=click.IntRange(1, MAX_JOBS), default=CORES, show_default="all cores", help=JOBS_HELP)
@click.option("--scheduler", help="Run the pairs on the Dask cluster whose scheduler is at this address.")
@click.option("--dask", type=click.Choice(["local"]), help="'local': start an embedded local Dask cluster.")
@click.option(
    "--skip-bad", is_flag=True, help="Skip unreadable files (reported by name) instead of failing before any work."
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
@plot_option
@force_option
@map_option
@common_joints_option
@analysis_options
@landmarks_option
@match_option("whole", ("whole", "auto", "window"))
def distance(
    match,
    landmarks,
    inputs,
    list_file,
    reference,
    label_pattern,
    nearest,
    no_align,
    as_json,
    as_csv,
    output,
    jsonl,
    resume,
    cache_dir,
    jobs,
    scheduler,
    dask,
    skip_bad,
    quiet,
    plot_path,
    force,
    joint_map,
    common_joints,
    **options,
):
    """Elastic (reparametrization-invariant) distances between motions whose joints correspond.

    INPUTS are BVH files, folders (searched for *.bvh) or glob patterns. Joints correspond by name and parent, in
    any file order (--map renames them first). Reports the elastic distance, the unaligned SRV distance, for a pair
    each joint's share, and with labels the leave-one-out 1-nearest-neighbour accuracy and confusion matrix.
    """
    if as_json and as_csv:
        raise click.UsageError("choose one of --json and --csv")
    if resume and not jsonl:
        raise click.UsageError("--resume needs --jsonl FILE")
    if scheduler and dask:
        raise click.UsageError("choose one of --scheduler and --dask")
    if landmarks:
        if match == "window":
            raise click.UsageError("--landmarks pins the whole warp; it cannot be used with --match window")
        _distance_with_landmarks(
            inputs, list_file, reference, no_align, as_json, as_csv, output, force, landmarks, options
        )
        return
    entries = collect_inputs(inputs, list_file, label_pattern)
    if len(entries) + bool(reference) < 2:
        raise click.UsageError("distance needs at least two motions")
    check_outputs(
        [output, jsonl, plot_path],
        [e.path for e in entries] + [reference, list_file, options["joint_weights"]],
        force=force,
    )
    notes: list[str] = []
    with _progress(quiet) as advance:
        matrix = distance_matrix(
            entries,
            metric_from(options, align=not no_align),
            frame_range=options["frames"],
            reference=Entry(reference) if reference else None,
            jobs=jobs,
            scheduler=scheduler or dask,
            jsonl=jsonl,
            resume=resume,
            cache_dir=cache_dir,
            skip_bad=skip_bad,
            strict=options["strict"],
            warnings=notes,
            on_progress=advance,
            joint_map=joint_map,
            common_joints=common_joints,
            match=match,
        )
    report = matrix.to_dict(nearest=nearest)
    for name, matching in zip(matrix.names, matrix.matchings):
        _note_matching(name, matching)
    for note in notes:
        stderr.print(f"warning: {note}")
    for skipped in report["skipped"]:
        stderr.print(f"skipped: {skipped['error']}")
    if matrix.fallbacks:
        stderr.print(
            f"warning: {len(matrix.fallbacks)} pairs kept the identity warp (no grid path was cheaper); "
            "see 'fallbacks' in the JSON report"
        )
    if plot_path:
        from .pictures.plots import plot_distances

        plot_distances(report, plot_path)
    if output and not (as_json or as_csv):
        as_csv = output.lower().endswith(".csv")
        as_json = not as_csv
    if as_json or as_csv:
        text = matrix.to_csv() if as_csv else json_text(report)
        atomic_write(output or "-", text)
    else:
        _print_distance_tables(report)


class _progress:
    """A rich progress bar on stderr (pairs, rate, ETA), only when stderr is a terminal and not --quiet."""

    def __init__(self, quiet: bool):
        self.enabled = not quiet and stderr.is_terminal
        self.bar: Any = None

    def __enter__(self):
        if not self.enabled:
            return None
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self.bar = Progress(
            TextColumn("pairs"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeRemainingColumn(),
            console=stderr,
        )
        self.bar.start()
        self.task = self.bar.add_task("pairs", total=None, rate="")
        self.started = None
        return self.advance

    def advance(self, done: int, total: int) -> None:
        import time

        now = time.perf_counter()
        if self.started is None:
            self.started, self.first = now, done
        rate = (done - self.first) / (now - self.started) if now > self.started else 0.0
        self.bar.update(self.task, completed=done, total=total, rate=f"{rate:.1f} pairs/s")

    def __exit__(self, *exc):
        if self.bar:
            self.bar.stop()


def _print_distance_tables(report: dict) -> None:
    console = _StdoutConsole(highlight=False)
    labels = [_short(f) for f in report["files"]]
    if "reference" in report:
        table = Table(title=f"distances from {report['reference']}", title_justify="left")
        for column in ("file", "elastic", "unaligned"):
            table.add_column(column, justify="left" if column == "file" else "right")
        for label, d, u in zip(labels, report["distance"], report["unaligned"]):
            table.add_row(label, f"{d:.4f}", f"{u:.4f}")
        console.print(table)
        return
    if len(labels) <= 8:
        for key, title in (("distance", "elastic distance (symmetric)"), ("unaligned", "unaligned SRV distance d_P")):
            table = Table(title=title, title_justify="left")
            table.add_column("")
            for label in labels:
                table.add_column(label, justify="right")
            for label, row in zip(labels, report[key]):
                table.add_row(label, *(f"{v:.4f}" for v in row))
            console.print(table)
    else:
        click.echo(
            f"{len(labels)} motions, {len(labels) * (len(labels) - 1) // 2} pairs; use --json or --csv for the matrices"
        )
    _print_windows(report, labels, console)
    if "pair" in report:
        table = Table(
            title=f"per-joint share of the squared distance ({labels[1]} warped onto {labels[0]})", title_justify="left"
        )
        for column in ("joint", "squared", "share"):
            table.add_column(column, justify="left" if column == "joint" else "right")
        for row in report["pair"]["per_joint"][:12]:
            table.add_row(row["joint"], f"{row['squared']:.4g}", f"{100 * row['share']:.1f}%")
        console.print(table)
    for name, summary in report.get("classification", {}).items():
        click.echo(
            f"leave-one-out 1-NN accuracy ({name}): {100 * summary['accuracy']:.1f}% over "
            f"{sum(map(sum, summary['confusion']))} labelled motions"
        )
    for item in report.get("nearest", []):
        click.echo(
            f"{_short(item['file'])}: "
            + ", ".join(f"{_short(n['file'])} {n['distance']:.4f}" for n in item["neighbours"])
        )


def _print_windows(report: dict, labels: list[str], console) -> None:
    """The window-matched pairs: whose window, in file frames and seconds (at most 20 rows; all in --json)."""
    windows = report.get("windows", [])
    if not windows:
        return
    title = f"windows ({len(windows)} window-matched pairs; the shorter motion against a window of the longer)"
    table = Table(title=title, title_justify="left")
    for column in ("pair", "window of", "file frames", "seconds"):
        table.add_column(column, justify="left" if column in ("pair", "window of") else "right")
    reference = _short(report["reference"]) if "reference" in report else None
    for row in windows[:20]:
        first = reference if row["i"] < 0 else labels[row["i"]]
        pair = (first, labels[row["j"]])
        table.add_row(
            f"{pair[0]} / {pair[1]}",
            pair[0] if row["motion"] == "first" else pair[1],
            f"{row['start_frame']:.1f}-{row['stop_frame']:.1f}",
            f"{row['start_seconds']:.3f}-{row['stop_seconds']:.3f}" + (" (min)" if row["minimum_enforced"] else ""),
        )
    console.print(table)


def _short(path) -> str:
    return Path(str(path)).stem


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("reference", type=click.Path(dir_okay=False))
@click.argument("moving", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, help="The retimed MOVING motion as BVH ('-' for stdout).")
@click.option("--warp", "warp_path", help="Write the warp (fractional frame of MOVING per frame of REFERENCE) as JSON.")
@click.option("--json", "as_json", is_flag=True, help="Print the warp report as JSON on stdout.")
@force_option
@plot_option
@map_option
@common_joints_option
@analysis_options
@landmarks_option
@click.option("--footplants", is_flag=True, help="Hold MOVING's planted feet still in the retimed motion.")
@match_option("whole", ("whole", "window"))
def align(
    reference, moving, output, warp_path, as_json, force, plot_path, joint_map, common_joints, landmarks, footplants,
    match, **options,
):  # fmt: skip
    """Retime MOVING onto REFERENCE's frames by the optimal elastic time warp.

    The output is written in REFERENCE's layout (joint order, channels, offsets), MOVING read through the joint
    correspondence; with --common-joints, in MOVING's own.
    """
    if as_json and output == "-":
        raise click.UsageError("--json and -o - would both use stdout")
    check_outputs([output, warp_path, plot_path], [reference, moving, options["joint_weights"]], force=force)
    first, first_offset = _read_with_offset(reference, options["strict"], options["frames"])
    second, second_offset = _read_with_offset(moving, options["strict"], options["frames"])
    alignment = align_motions(
        first,
        second,
        metric_from(options),
        joint_map=joint_map,
        common_joints=common_joints,
        landmarks=_landmark_spec(landmarks, (first_offset, second_offset), None),
        footplants=footplants,
        match=match,
    )
    _note_matching(moving, alignment.matching, reference)
    write_bvh(alignment.motion, output)
    report = alignment.to_dict()
    window = ""
    if alignment.window is not None:  # in file frames of the motion whose window it is
        offset = first_offset if alignment.window.axis == 0 else second_offset
        report["window"] = alignment.window.to_dict(offset)
        first, last = report["window"]["start_frame"], report["window"]["stop_frame"]
        begin, end = report["window"]["start_seconds"], report["window"]["stop_seconds"]
        whose = reference if alignment.window.axis == 0 else moving
        window = f"; window of {whose}: file frames {first:.1f}-{last:.1f} ({begin:.3f}-{end:.3f} s)"
    _finish(
        report,
        warp_path,
        plot_path and "plot_warp",
        plot_path,
        as_json,
        f"aligned {moving} onto {reference}: {alignment.motion.frame_count} frames at "
        f"{alignment.motion.fps:.6g} fps; distance {alignment.before:.4f} before, {alignment.after:.4f} after"
        + window
        + _pose_summary({"pose_change": {"moving": report["pose_change"]}}, ("moving",)),
    )


def _finish(report: dict, report_path, plot_name, plot_path, as_json: bool, summary: str) -> None:
    """Write the JSON report and the plot if asked; print the report (--json) or the one-line summary (stderr)."""
    if report_path:
        atomic_write(report_path, json_text(report))
    if plot_name:
        from .pictures import plots

        getattr(plots, plot_name)(report, plot_path)
    if as_json:
        click.echo(json_text(report), nl=False)
    else:
        stderr.print(summary)


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("first", type=click.Path(dir_okay=False))
@click.argument("second", type=click.Path(dir_okay=False))
@click.option(
    "-w",
    "--weight",
    "--fraction",
    "fractions",
    type=Number(minimum=0, maximum=1),
    multiple=True,
    default=(0.5,),
    show_default=True,
    help="Blend fraction s (0 gives FIRST, 1 SECOND); repeat for a series.",
)
@click.option(
    "-o",
    "--output",
    required=True,
    help="Output BVH; with several weights it must contain {w}, e.g. out_{w}.bvh ('-' for one weight).",
)
@click.option("--no-align", is_flag=True, help="Plain SRV geodesic, without elastic time alignment.")
@_rebuilt_geometry_option("Interpolate")
@click.option(
    "--frame-count",
    "frame_count",
    type=click.IntRange(2, MAX_FRAMES),
    help=f"Frame count of the blend, 2 to {MAX_FRAMES:,} (default from the interpolated duration); "
    "--range is the input range.",
)
@click.option("--frames", "deprecated_frames", type=click.IntRange(2, MAX_FRAMES), hidden=True)
@click.option(
    "--fps",
    type=Number(*FPS_RANGE),
    help=f"Frame rate of the blend, {FPS_RANGE[0]:g} to {FPS_RANGE[1]:,.0f} (default FIRST's).",
)
@click.option(
    "--range", "frame_range", type=FRAMES, help="Input range: frames START:END of both inputs (1: drops a T-pose)."
)
@strict_option
@force_option
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    help="Also plot each blend's per-frame pose distance to FIRST and SECOND (PNG; with several weights "
    "it must contain {w}).",
)
@blend_footplant_options
@map_option
@common_joints_option
def blend(
    first,
    second,
    fractions,
    output,
    no_align,
    geometry,
    frame_count,
    deprecated_frames,
    fps,
    frame_range,
    strict,
    force,
    plot_path,
    joint_map,
    common_joints,
    **feet,
):
    """Blend FIRST into SECOND along the elastic SRV geodesic (time-aligned first).

    By default the warp passes through both motions' contact events (footstrikes and toe-offs of each foot,
    paired in order) when both show some, and planted feet are held still and on the floor afterwards. The blend
    has FIRST's skeleton; SECOND is read through the joint correspondence (by name and parent, --map to rename),
    its root translation scaled by the ratio of leg lengths so that strides fit; with --common-joints, both are
    restricted to the joints they share first (the blend has FIRST's skeleton without the others).
    """
    if deprecated_frames is not None:
        click.echo("warning: blend --frames is deprecated; use --frame-count", err=True)
        if frame_count is not None:
            raise click.UsageError("give the output frame count once: --frame-count (--frames is its old name)")
        frame_count = deprecated_frames
    fractions = _transition_fractions(fractions, feet)
    if len(set(fractions)) != len(fractions):
        raise click.UsageError("a --weight is given twice")
    if len(fractions) > 1 and "{w}" not in output:
        raise click.UsageError("with several --weight values, -o must contain {w}, e.g. blend_{w}.bvh")
    if plot_path and len(fractions) > 1 and "{w}" not in plot_path:
        raise click.UsageError("with several --weight values, --plot must contain {w}")
    outputs = [output.replace("{w}", _weight_name(w)) for w in fractions]
    plots = [plot_path.replace("{w}", _weight_name(w)) for w in fractions] if plot_path else []
    _refuse_colliding_names(outputs, fractions)
    check_outputs(outputs + plots + [feet["report_path"]], [first, second], force=force)
    motions, offsets = zip(*(_read_with_offset(path, strict, frame_range) for path in (first, second)))
    results, report, matching = _blend_with_feet(
        motions,
        offsets,
        fractions,
        Metric(geometry=geometry, align=not no_align),
        frame_count,
        fps,
        outputs,
        feet,
        joint_map,
        common_joints,
    )
    if common_joints:
        _note_matching(second, matching, first)
    for k, (path, motion, w) in enumerate(zip(outputs, results, fractions)):
        write_bvh(motion, path)
        if plots:
            from .pictures.plots import plot_blend

            shown_first, shown_second, _ = corresponding(motions[0], motions[1], joint_map, common_joints)
            plot_blend(
                motion,
                shown_first,
                shown_second,
                plots[k],
                fraction=w if isinstance(w, float) else None,
            )
        if path != "-":
            stderr.print(
                f"wrote {path}: weight {_weight_name(w)}, {motion.frame_count} frames at {motion.fps:.6g} fps"
                + _feet_summary(report["inputs"], report["blends"][k]["feet"])
                + _pose_summary(report["blends"][k], ("first", "second"))
            )
    _blend_report_out(report, feet, outputs)


@cli.command(name="close", epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, help="The looped motion as BVH ('-' for stdout).")
@click.option(
    "--root",
    type=click.Choice(ROOT_MODES),
    default="travel",
    show_default=True,
    help="travel: close the root's vertical position only (a walk walks on when repeated); "
    "closed: close its whole translation (loop in place); free: leave translations open.",
)
@click.option(
    "--up",
    type=click.Choice(["auto", "X", "Y", "Z"]),
    default="auto",
    show_default=True,
    help="Up axis for --root travel (auto: from the motion, centroid to head).",
)
@_rebuilt_geometry_option("Close")
@click.option(
    "--keep-last",
    is_flag=True,
    help="Keep the last frame (it repeats the first); by default it is dropped so the loop plays seamlessly.",
)
@click.option(
    "--tolerance",
    type=Number(minimum=0, open_minimum=True),
    default=1e-7,
    show_default=True,
    help="Stop when every joint's closure gap is at most this many radians.",
)
@click.option(
    "--max-iterations",
    type=click.IntRange(0, MAX_ITERATIONS),
    default=2000,
    show_default=True,
    help=f"At most {MAX_ITERATIONS:,}.",
)
@click.option("--report", "report_path", help="Write the closing report (iterations, gaps per joint) as JSON.")
@click.option("--json", "as_json", is_flag=True, help="Print the closing report as JSON on stdout.")
@click.option(
    "--range",
    "--frames",
    "frame_range",
    type=FRAMES,
    help="Close exactly frames START:END (1: drops a T-pose); by default the loop window is found.",
)
@click.option(
    "--whole",
    is_flag=True,
    help="Close the whole clip (or --range) as it is; by default the loop window of least seam cost is found "
    "(whole gait cycles, or repetitions) and only it is closed.",
)
@strict_option
@force_option
@plot_option
@click.option("--no-footplants", is_flag=True, help="Leave the loop as the flow made it: do not hold planted feet.")
def close_command(
    source,
    output,
    root,
    up,
    geometry,
    keep_last,
    tolerance,
    max_iterations,
    report_path,
    as_json,
    frame_range,
    whole,
    strict,
    force,
    plot_path,
    no_footplants,
):
    """Close SOURCE into a seamless loop: find the loop window (whole gait cycles whose end best continues into
    their start), then the gradient flow of its SRV onto the closed curves."""
    if as_json and output == "-":
        raise click.UsageError("--json and -o - would both use stdout")
    check_outputs([output, report_path, plot_path], [source], force=force)
    motion = read_motion(source, strict)
    first_frame = slice(*frame_range).indices(motion.frame_count)[0] if frame_range else 0
    if frame_range:
        motion = motion.frames(*frame_range)
    try:
        result = close_motion(
            motion,
            Metric(geometry=geometry),
            root=root,
            up=None if up == "auto" else "XYZ".index(up),
            tolerance=tolerance,
            max_iterations=max_iterations,
            keep_last=keep_last,
            footplants=not no_footplants,
            window="whole" if whole or frame_range else "auto",
        )
    except NotConvergedError as error:
        result = error.result
    if frame_range and result.window is not None:
        result = replace(result, window=replace(result.window, method="range", reason="the frames of --range"))
    report = {"source": source, "output": output, "root": root, **result.to_dict(first_frame)}
    write_bvh(result.motion, output)
    _finish(
        report,
        report_path,
        plot_path and "plot_close",
        plot_path,
        as_json,
        f"closed {source} in {result.iterations} iterations: largest joint gap "
        f"{report['max_rotation_error_before']:.3g} -> {report['max_rotation_error_after']:.3g} rad, "
        f"SRV moved {100 * result.relative_change:.2f} %; wrote {result.motion.frame_count} frames"
        + _loop_window_summary(report)
        + _loop_feet_summary(report.get("feet")),
    )
    if not result.converged:
        raise _Failure(
            f"{source}: closing did not reach the tolerance {tolerance:g} rad in {max_iterations} "
            "iterations (the output was written; see the report)",
            1,
        )


class Size(click.ParamType):
    """``WIDTHxHEIGHT`` in pixels, e.g. 640x480."""

    name = "WxH"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            width, height = (int(part) for part in str(value).lower().split("x"))
            if not (32 <= width <= 8192 and 32 <= height <= 8192):
                raise ValueError
            return width, height
        except ValueError:
            self.fail(f"{value!r} is not a size like 640x480 (32 to 8192 pixels each way)", param, ctx)


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--output",
    required=True,
    help="Picture: .gif (animation), .mp4 (needs ffmpeg) or .png (contact sheet of evenly spaced frames).",
)
@click.option(
    "--compare",
    "others",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="More motions drawn side by side on the same scale (repeat, e.g. --compare blend.bvh --compare b.bvh).",
)
@click.option("--frames", "--range", "frame_range", type=FRAMES, help="Render frames START:END.")
@click.option(
    "--fps",
    type=Number(*FPS_RANGE),
    help=f"Playback rate, {FPS_RANGE[0]:g} to {FPS_RANGE[1]:,.0f} (default the motion's; GIFs above 50 fps show "
    "every k-th frame).",
)
@click.option(
    "--size", type=Size(), default="640x480", show_default=True, help="Pixels of each picture (all panels together)."
)
@strict_option
@force_option
@click.option(
    "--camera",
    type=click.Choice(["auto", "follow", "fixed"]),
    default="auto",
    show_default=True,
    help="follow: move the view along the floor with the body; fixed: one view of the whole motion; auto: follow "
    "when the body travels more than 3 body heights.",
)
@click.option("--no-contacts", is_flag=True, help="Do not mark planted feet.")
def render(source, output, others, frame_range, fps, size, strict, force, camera, no_contacts):
    """Draw SOURCE (and --compare motions) as a stick figure from forward kinematics; planted feet are drawn in
    orange with a mark on the floor."""
    from .pictures.render import render_motions

    paths = [source, *others]
    check_outputs([output], paths, force=force)
    motions = [read_motion(path, strict) for path in paths]
    result = render_motions(
        motions,
        output,
        labels=[_short(p) for p in paths],
        frame_range=frame_range,
        fps=fps,
        size=size,
        camera=camera,
        contacts=not no_contacts,
    )
    stderr.print(f"wrote {output}: {result.frames} frames at {result.fps:.4g} fps")


# --- contacts (issue 11) -------------------------------------------------------------------------------------------


@cli.command(name="contacts", epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the contacts as JSON.")
@click.option("--csv", "as_csv", is_flag=True, help="Print one row per frame: 1/0 contact of each foot, airborne.")
@click.option("-o", "--output", help="Write the JSON or CSV here instead of stdout.")
@click.option("--frames", "--range", "frame_range", type=FRAMES, help="Use frames START:END (1: drops a T-pose).")
@strict_option
@force_option
@plot_option
def contacts_command(source, as_json, as_csv, output, frame_range, strict, force, plot_path):
    """Foot contacts of SOURCE: intervals, footstrikes, toe-offs and the floor, per foot.

    Frames are 0-based file frames; intervals are START:STOP with STOP exclusive. The rule (heights and speeds in
    body heights, hysteresis, minimum duration) is described in the README.
    """
    from .feet.contacts import detect_contacts

    if as_json and as_csv:
        raise click.UsageError("choose one of --json and --csv")
    check_outputs([output, plot_path], [source], force=force)
    motion, first = _read_with_offset(source, strict, frame_range)
    found = detect_contacts(motion)
    if plot_path:
        from .pictures.plots import plot_contacts

        plot_contacts(found, plot_path, first_frame=first)
    if output and not (as_json or as_csv):
        as_csv = output.lower().endswith(".csv")
        as_json = not as_csv
    if as_json or as_csv:
        text = found.to_csv(first) if as_csv else json_text(found.to_dict(first))
        atomic_write(output or "-", text)
        return
    report = found.to_dict(first)
    click.echo(
        f"{source}: floor at {report['floor']:.6g} ({'XYZ'[found.up]} up), body height {report['body_height']:.6g}, "
        f"{report['frames']} frames from file frame {first}"
    )
    for foot in report["feet"]:
        spans = ", ".join(f"{a}:{b}" for a, b in foot["intervals"]) or "none"
        click.echo(
            f"  {foot['side']} ({foot['joints']['ankle']}): in contact {100 * foot['contact_fraction']:.0f} % of the "
            f"frames; contacts {spans}; footstrikes {foot['footstrikes']}; toe-offs {foot['toe_offs']}"
        )
    click.echo("  airborne: " + (", ".join(f"{a}:{b}" for a, b in report["airborne"]) or "never"))


# --- shared by the commands ---------------------------------------------------------------------------------------


def _refuse_colliding_names(outputs: list[str], fractions) -> None:
    """Two weights whose {w} names are one file (0.1 and 0.1000001 both give 0.1): refuse before any work."""
    seen: dict[str, float] = {}
    for name, weight in zip(outputs, fractions):
        if name in seen and name != "-":
            raise _Failure(
                f"{name}: is the output of both -w {seen[name]!r} and -w {weight!r} ({{w}} is written with 6 "
                "significant digits); give weights that differ there",
                73,
            )
        seen[name] = weight


def _terminate(signum, frame):
    """SIGTERM: leave as Ctrl-C does, through every cleanup (temporary files, worker processes)."""
    raise SystemExit(128 + signum)


def main():
    """The console entry point: SIGTERM cleans up like SIGINT, and a stdout that cannot take the output (a full
    device, a closed pipe) is one error line and exit 73, with nothing more printed at exit."""
    signal.signal(signal.SIGTERM, _terminate)
    logging.getLogger("matplotlib").setLevel(logging.ERROR)  # e.g. its notes about an unwritable config folder
    try:
        cli(prog_name="mocapshape")
        code = 0
    except SystemExit as done:
        code = done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
        if code == 128 + signal.SIGTERM:
            stderr.print("Error: terminated (SIGTERM); no partial output was left")
    except KeyboardInterrupt:
        code = 128 + signal.SIGINT
    if _stdout_broken():
        if code == 0:
            stderr.print("Error: stdout: cannot write the output")
            code = 73
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nothing more to fail at exit
    sys.exit(code)
