"""The ``mocapshape`` command line: parse arguments, make one library call, print.

The only module that imports click or rich. Data (tables, JSON, CSV) goes to stdout; messages go to stderr.
Exit codes: 0 ok, 1 other error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output.
"""

import json
import sys

import click
from rich.console import Console
from rich.table import Table

from . import __version__
from .analysis import Settings, align_time, distance_report, read_joint_weights, report_csv, warp_report
from .bvh import read_bvh, write_bvh
from .errors import MocapshapeError
from .export import EXPORT_SUFFIXES, describe, export_positions
from .output import atomic_write, check_outputs

EXIT_CODES_HELP = "Exit codes: 0 ok, 1 error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output."

stderr = Console(stderr=True, highlight=False, soft_wrap=True)


class _Failure(click.ClickException):
    """A mocapshape error on its way out: click prints ``Error: message`` to stderr and exits with our code."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code


class _Group(click.Group):
    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except MocapshapeError as error:
            raise _Failure(str(error), error.exit_code) from None


class FrameRange(click.ParamType):
    """``START:END`` frame slice, 0-based, END exclusive, either side optional (``1:`` drops frame 0)."""

    name = "START:END"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = str(value).split(":")
        try:
            if len(parts) != 2:
                raise ValueError
            return tuple(int(p) if p.strip() else None for p in parts)
        except ValueError:
            self.fail(f"{value!r} is not a frame range like 1:200, 1: or :-1", param, ctx)


FRAMES = FrameRange()
strict_option = click.option("--strict", is_flag=True, help="Refuse files whose 'Frames:' count disagrees with the rows.")
force_option = click.option("--force", is_flag=True, help="Allow writing over an input file.")


def read_motion(path, strict: bool = False, frames=None):
    """Read a BVH file, print its warnings on stderr, optionally keep a frame range."""
    notes = []
    motion = read_bvh(path, strict=strict, warnings=notes)
    for note in notes:
        stderr.print(f"warning: {note}")
    return motion.frames(*frames) if frames else motion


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
        notes = []
        try:
            reports.append(describe(read_bvh(path, strict=strict, warnings=notes), notes))
        except MocapshapeError as error:
            stderr.print(f"Error: {error}")
            reports.append({"file": path, "error": str(error)})
            worst = max(worst, error.exit_code)
    if as_json:
        click.echo(json.dumps(reports, indent=2))
    else:
        console = Console(highlight=False)
        for report in reports:
            if "error" not in report:
                click.echo(f"{report['file']}: {report['joints']} joints, {report['channels']} channels, "
                           f"{report['frames']} frames at {report['fps']:.6g} fps "
                           f"(frame time {report['frame_time']!r} s), {report['duration']:.3f} s")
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
        table.add_row(joint["name"], joint["parent"] or "-", position or "-", joint["rotation_order"] or "-",
                      " ".join(f"{v:.6g}" for v in joint["offset"]))
    return table


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("source", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, help=f"BVH file, '-' for stdout, or positions as {', '.join(EXPORT_SUFFIXES)}.")
@click.option("--frames", type=FRAMES, help="Keep frames START:END (0-based, END exclusive), e.g. 1: to drop a T-pose.")
@strict_option
@force_option
def convert(source, output, frames, strict, force):
    """Rewrite SOURCE through mocapshape's reader and writer, or export world joint positions."""
    check_outputs([output], [source], force=force)
    motion = read_motion(source, strict, frames)
    if output.lower().endswith(EXPORT_SUFFIXES):
        export_positions(motion, output)
    else:
        write_bvh(motion, output)


def analysis_options(function):
    """Options shared by the commands that compare motions; they become a Settings object."""
    options = [
        click.option("--frames", type=FRAMES, help="Use frames START:END of every input (1: drops a CMU T-pose)."),
        click.option("--joints", help="Comma-separated joints to compare (default: all)."),
        click.option("--exclude", help="Comma-separated joints to leave out."),
        click.option("--joint-weights", type=click.Path(dir_okay=False),
                     help="JSON {joint: weight} or lines 'joint,weight' (default weight 1)."),
        click.option("--translation-weight", type=click.FloatRange(min=0),
                     help="Weight of translations (default 1/L^2, L the rest-pose span; 0 ignores the root path)."),
        click.option("--max-step", type=click.IntRange(1, 20), default=7, show_default=True,
                     help="Warp steps (a, b) coprime with a, b <= this (7 gives 35 slopes)."),
        click.option("--exact", is_flag=True, help="Always solve the full DP table (no coarse-to-fine)."),
        strict_option,
    ]
    for option in reversed(options):
        function = option(function)
    return function


def settings_from(options: dict, align: bool = True) -> Settings:
    split = lambda text: tuple(n.strip() for n in text.split(",") if n.strip()) if text else None
    return Settings(
        translation_weight=options["translation_weight"],
        joint_weights=read_joint_weights(options["joint_weights"]) if options["joint_weights"] else {},
        joints=split(options["joints"]),
        exclude=split(options["exclude"]) or (),
        align=align,
        max_step=options["max_step"],
        coarse_to_fine=not options["exact"],
    )


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--no-align", is_flag=True, help="Unaligned (parametrized) distances only: no time warping.")
@click.option("--json", "as_json", is_flag=True, help="Print the full report as JSON.")
@click.option("--csv", "as_csv", is_flag=True, help="Print the distance matrix as CSV.")
@click.option("-o", "--output", help="Write the report here instead of stdout (.json or .csv by suffix).")
@analysis_options
def distance(files, no_align, as_json, as_csv, output, **options):
    """Elastic (reparametrization-invariant) distances between BVH FILES of one skeleton.

    Reports the symmetric elastic distance (mean of both warp directions), the unaligned SRV distance, and for a
    pair each joint's share of the squared distance.
    """
    if len(files) < 2:
        raise click.UsageError("distance needs at least two files")
    if as_json and as_csv:
        raise click.UsageError("choose one of --json and --csv")
    motions = [read_motion(path, options["strict"], options["frames"]) for path in files]
    report = distance_report(motions, settings_from(options, align=not no_align))
    if output and not (as_json or as_csv):
        as_csv = output.lower().endswith(".csv")
        as_json = not as_csv
    if as_json or as_csv:
        text = report_csv(report) if as_csv else json.dumps(report, indent=2) + "\n"
        atomic_write(output or "-", text)
    else:
        _print_distance_tables(report)


def _print_distance_tables(report: dict) -> None:
    console = Console(highlight=False)
    labels = [_short(f) for f in report["files"]]
    for key, title in (("distance", "elastic distance (symmetric)"), ("unaligned", "unaligned SRV distance d_P")):
        table = Table(title=title, title_justify="left")
        table.add_column("")
        for label in labels:
            table.add_column(label, justify="right")
        for label, row in zip(labels, report[key]):
            table.add_row(label, *(f"{v:.4f}" for v in row))
        console.print(table)
    if "pair" in report:
        table = Table(title=f"per-joint share of the squared distance ({labels[1]} warped onto {labels[0]})",
                      title_justify="left")
        for column in ("joint", "squared", "share"):
            table.add_column(column, justify="left" if column == "joint" else "right")
        for row in report["pair"]["per_joint"][:12]:
            table.add_row(row["joint"], f"{row['squared']:.4g}", f"{100 * row['share']:.1f}%")
        console.print(table)


def _short(path) -> str:
    from pathlib import Path as _Path
    return _Path(str(path)).stem


@cli.command(epilog=EXIT_CODES_HELP)
@click.argument("reference", type=click.Path(dir_okay=False))
@click.argument("moving", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, help="The retimed MOVING motion as BVH ('-' for stdout).")
@click.option("--warp", "warp_path", help="Write the warp (fractional frame of MOVING per frame of REFERENCE) as JSON.")
@click.option("--json", "as_json", is_flag=True, help="Print the warp report as JSON on stdout.")
@force_option
@analysis_options
def align(reference, moving, output, warp_path, as_json, force, **options):
    """Retime MOVING onto REFERENCE's frames by the optimal elastic time warp."""
    if as_json and output == "-":
        raise click.UsageError("--json and -o - would both use stdout")
    check_outputs([output, warp_path], [reference, moving], force=force)
    first = read_motion(reference, options["strict"], options["frames"])
    second = read_motion(moving, options["strict"], options["frames"])
    settings = settings_from(options)
    aligned, frames_of_moving, pair = align_time(first, second, settings)
    report = warp_report(first, second, frames_of_moving, pair, settings)
    write_bvh(aligned, output)
    if warp_path:
        atomic_write(warp_path, json.dumps(report, indent=2) + "\n")
    if as_json:
        click.echo(json.dumps(report, indent=2))
    else:
        stderr.print(f"aligned {moving} onto {reference}: {aligned.frame_count} frames at {aligned.fps:.6g} fps; "
                     f"distance {pair.unaligned:.4f} before, {pair.forward.distance:.4f} after")


def main():
    cli(prog_name="mocapshape")
