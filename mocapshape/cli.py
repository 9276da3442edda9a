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
from .bvh import read_bvh, write_bvh
from .errors import MocapshapeError
from .export import EXPORT_SUFFIXES, describe, export_positions
from .output import check_outputs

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


def main():
    cli(prog_name="mocapshape")
