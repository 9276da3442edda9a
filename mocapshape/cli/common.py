"""What every command shares: the consoles, the error path and exit codes, reading a motion, the summary line.

Exit codes: 0 ok, 1 other error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output. Data (tables,
JSON, CSV) goes to stdout; messages go to stderr.
"""

import errno
import sys
from pathlib import Path

import click
from rich.console import Console

from ..errors import MocapshapeError, OutputError
from ..io.output import atomic_write, json_text
from ..limits import MAX_FILE_BYTES, MAX_FRAME_TIME, MAX_VALUE, MIN_FRAME_TIME

EXIT_CODES_HELP = (
    "Exit codes: 0 ok, 1 error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output. "
    f"Inputs: BVH files of at most {MAX_FILE_BYTES >> 30} GiB, Frame Time {MIN_FRAME_TIME:g} to {MAX_FRAME_TIME:g} s, "
    f"values at most {MAX_VALUE:g} in magnitude."
)

stderr = Console(stderr=True, highlight=False, soft_wrap=True)


class StdoutConsole(Console):
    """rich on stdout; a closed pipe is the one-line error and exit 73 of every stdout that cannot take data."""

    def on_broken_pipe(self) -> None:
        raise OutputError("stdout: cannot write (Broken pipe)")


class Failure(click.ClickException):
    """A mocapshape error on its way out: click prints ``Error: message`` to stderr and exits with our code."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code  # type: ignore[misc]  # click declares a class default; ours varies


class Group(click.Group):
    """The command group: library errors become one line on stderr and their exit code."""

    def invoke(self, ctx):
        import numpy as np

        try:
            # overflow in absurd inputs is caught by explicit finiteness checks, not printed as numpy warnings
            with np.errstate(all="ignore"):
                return super().invoke(ctx)
        except MocapshapeError as error:
            raise Failure(str(error), error.exit_code) from None
        except OSError as error:
            # files are written through atomic_write and the pair log, which name them (OutputError); a bare
            # write error without a file name is what stdout raises when it cannot take the data
            if error.filename is not None or error.errno not in _WRITE_ERRORS:
                raise
            raise Failure(f"stdout: cannot write ({error.strerror or error})", 73) from None


_WRITE_ERRORS = {errno.EPIPE, errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EBADF}


def stdout_broken() -> bool:
    """Whether stdout still holds data it cannot take (a full device, a closed pipe): a flush fails."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        return True
    return False


def note_matching(name: str, matching, first: str | None = None) -> None:
    """Say on stderr which preset a joint map used for file ``name`` and which joints ``--common-joints`` left out
    of it (and of the ``first`` file, for a pair)."""
    if matching.preset:
        stderr.print(f"{name}: joints renamed by the {matching.preset!r} joint map")
    for path, dropped in ((first, matching.dropped_first), (name, matching.dropped_second)):
        if dropped and path:
            stderr.print(f"warning: {path}: --common-joints leaves out {', '.join(dropped)}")


def read_motion(path, strict: bool = False, frames=None):
    """Read a BVH file, print its warnings on stderr, optionally keep a frame range."""
    from ..io.bvh import read_bvh

    notes: list[str] = []
    motion = read_bvh(path, strict=strict, warnings=notes)
    for note in notes:
        stderr.print(f"warning: {note}")
    return motion.frames(*frames) if frames else motion


def pose_summary(entry, names) -> str:
    """'; pose change ...' against each input, for a synthesis' stderr line ('' without a pose report)."""
    changes = entry.get("pose_change")
    if not changes:
        return ""
    parts = [f"{changes[n]['mean_degrees']:.1f} / {changes[n]['max_degrees']:.1f}" for n in names if n in changes]
    return f"; pose change mean / max {', '.join(parts)} deg against the {' and '.join(names)} input frames"


def short(path) -> str:
    """A file's name without folder and suffix, for tables."""
    return Path(str(path)).stem


def finish(report: dict, report_path, plot_name, plot_path, as_json: bool, summary: str) -> None:
    """Write the JSON report and the plot if asked; print the report (--json) or the one-line summary (stderr)."""
    if report_path:
        atomic_write(report_path, json_text(report))
    if plot_name:
        from ..pictures import plots

        getattr(plots, plot_name)(report, plot_path)
    if as_json:
        click.echo(json_text(report), nl=False)
    else:
        stderr.print(summary)
