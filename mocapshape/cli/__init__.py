"""The ``mocapshape`` command line: each command parses its arguments, makes one library call, and prints or
writes what it got back.

The only package that imports click or rich. One module per command family: :mod:`.files` (info, convert, concat),
:mod:`.compare` (distance, align), :mod:`.library` (distance --nearest, index, query), :mod:`.synthesis` (blend,
close), :mod:`.feet` (contacts), :mod:`.takes` (cycles, search), :mod:`.statistics` (mean, modes),
:mod:`.pictures` (render); shared option types in :mod:`.types`, option decorators in :mod:`.options`, consoles
and the error path in :mod:`.common`. Library modules are imported inside the commands, so ``mocapshape --help``
loads no numerical library beyond what click needs. Data (tables, JSON, CSV) goes to stdout; messages go to
stderr. Exit codes: 0 ok, 1 other error, 2 usage, 65 bad input data, 66 missing input, 73 cannot write output.
"""

import errno
import logging
import os
import signal
import sys
import warnings

import click

from ..version import __version__
from . import compare, feet, files, library, pictures, statistics, synthesis, takes
from .common import EXIT_CODES_HELP, Group, quiet_stdout, show_warning, stderr, stdout_broken


@click.group(cls=Group, epilog=EXIT_CODES_HELP)
@click.version_option(__version__, prog_name="mocapshape")
def cli():
    """Elastic shape analysis of BVH motion capture: blend, close, distance, align, mean."""
    warnings.showwarning = show_warning


for _command in (
    files.info,
    files.convert,
    files.concat,
    compare.distance,
    compare.align,
    library.index_command,
    library.query_command,
    synthesis.blend,
    synthesis.close_command,
    feet.contacts_command,
    takes.cycles_command,
    takes.search_command,
    pictures.render,
    statistics.mean_command,
    statistics.modes_command,
):
    cli.add_command(_command)


def _terminate(signum, frame):
    """SIGTERM: leave as Ctrl-C does, through every cleanup (temporary files, worker processes)."""
    raise SystemExit(128 + signum)


def main():
    """The console entry point: SIGTERM cleans up like SIGINT; a stdout that cannot take the output (a full
    device) is one error line and exit 73, and a closed pipe (``| head``) ends quietly with the command's code,
    with nothing more printed at exit."""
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
    failed = stdout_broken()
    if failed:
        if code == 0 and failed != errno.EPIPE:
            stderr.print(f"Error: stdout: cannot write the output ({os.strerror(failed) if failed > 0 else 'closed'})")
            code = 73
        quiet_stdout()  # nothing more to fail at exit
    sys.exit(code)
