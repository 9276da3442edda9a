"""What every command shares: the consoles, the error path and exit codes, reading a motion, the summary line.

Exit codes: 0 ok, 1 other error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output. Data (tables,
JSON, CSV) goes to stdout; messages go to stderr.
"""

import contextlib
import errno
import io
import os
import sys
from pathlib import Path
from typing import Any

import click

from ..errors import ArgumentError, MocapshapeError, listed
from ..io.output import atomic_write, json_text
from ..limits import MAX_FILE_BYTES, MAX_FRAME_TIME, MAX_VALUE, MIN_FRAME_TIME

EXIT_CODES_HELP = (
    "Exit codes: 0 ok, 1 error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output. "
    f"Inputs: BVH files of at most {MAX_FILE_BYTES >> 30} GiB, Frame Time {MIN_FRAME_TIME:g} to {MAX_FRAME_TIME:g} s, "
    f"values at most {MAX_VALUE:g} in magnitude."
)


class _Stderr:
    """rich's Console on stderr, made on first use (:meth:`console`), so that ``mocapshape --help`` loads no rich;
    its attributes are the console's."""

    made: Any = None

    def console(self):
        if _Stderr.made is None:
            from rich.console import Console

            _Stderr.made = Console(stderr=True, highlight=False, soft_wrap=True)
        return _Stderr.made

    def __getattr__(self, name: str):
        return getattr(self.console(), name)


stderr = _Stderr()


def stdout_console(**options):
    """rich's Console on stdout; a closed pipe ends the command quietly (exit 0), as every write to a closed stdout
    does (rich's own handler would exit 1)."""
    from rich.console import Console

    class StdoutConsole(Console):
        def on_broken_pipe(self) -> None:
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

    return StdoutConsole(**options)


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
        except MemoryError:
            raise Failure(
                "out of memory: the work needed more than this process could get (--max-memory or "
                "MOCAPSHAPE_MAX_MEMORY below what is free makes such work refused before it starts)",
                1,
            ) from None
        except OSError as error:
            # files are written through atomic_write and the pair log, which name them (OutputError); a bare
            # write error without a file name is what stdout raises when it cannot take the data
            if error.filename is not None or error.errno not in _WRITE_ERRORS:
                raise
            if error.errno == errno.EPIPE:  # the reader went away (head): not an error, as for coreutils
                quiet_stdout()
                raise SystemExit(0) from None
            raise Failure(f"stdout: cannot write ({error.strerror or error})", 73) from None


_WRITE_ERRORS = {errno.EPIPE, errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EBADF}


def stdout_broken() -> int:
    """Whether stdout still holds data it cannot take, as the errno of the failing flush (EPIPE for a closed
    pipe, ENOSPC for a full device; -1 for a closed stream), or 0 when the flush works."""
    try:
        sys.stdout.flush()
    except OSError as error:
        return error.errno or -1
    except ValueError:
        return -1
    return 0


def quiet_stdout() -> None:
    """Point stdout at /dev/null, so that nothing more fails on it (at exit, Python flushes it again)."""
    # not a real file descriptor (an in-process test runner): nothing to fail at exit
    with contextlib.suppress(OSError, ValueError, io.UnsupportedOperation):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def note_matching(name: str, matching, first: str | None = None) -> None:
    """Say on stderr which preset a joint map used for file ``name`` and which joints ``--common-joints`` left out
    of it (and of the ``first`` file, for a pair)."""
    if matching.preset:
        stderr.print(f"{name}: joints renamed by the {matching.preset!r} joint map")
    for path, dropped in ((first, matching.dropped_first), (name, matching.dropped_second)):
        if dropped and path:
            stderr.print(f"warning: {path}: --common-joints leaves out {listed(dropped, 8)}")


MOTION, REPORT, PLOT, TABLE = (".bvh",), (".json",), (".png",), (".json", ".csv")


def check_kinds(*outputs: tuple[str | None, tuple[str, ...], str]) -> None:
    """Refuse (exit 2) an output (path, the suffixes it can take, what it is) whose suffix is none of them. A name
    without a suffix (or one of digits only, as in ``walk_0.5``) and ``-`` take the first kind."""
    for path, kinds, what in outputs:
        if path is None or str(path) == "-":
            continue
        suffix = Path(str(path)).suffix.lower()
        if suffix in kinds or not any(c.isalpha() for c in suffix):
            continue
        raise ArgumentError(
            f"{path}: cannot write {what} as a {suffix!r} file; it can be {' or '.join(kinds)} "
            f"({kinds[0]} for a name without a suffix)"
        )


def refuse_stdin_twice(paths) -> None:
    """'-' (standard input) can be read once: a usage error (exit 2) when ``paths`` name it more than once."""
    if sum(str(path) == "-" for path in paths if path is not None) > 1:
        raise click.UsageError("standard input ('-') can be read only once; name a file for the other inputs")


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """``warnings.showwarning`` for the command line: a warning the library raises where no caller collected it
    (a file read with a repair, deep inside a command) is one ``warning:`` line on stderr, as every other note,
    not Python's two lines with the library's source."""
    stderr.print(f"warning: {message}")


def read_motion(path, strict: bool = False, frames=None):
    """Read a BVH file ('-': standard input), print its warnings on stderr, optionally keep a frame range."""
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
