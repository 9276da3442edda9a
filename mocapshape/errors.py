"""Exceptions of mocapshape and the exit codes the command line maps them to.

Every mocapshape error subclasses :class:`MocapshapeError` and also the builtin it resembles, so library users can
keep ``except ValueError``. Exit codes follow BSD ``sysexits.h``:

====  ==========================================================
0     success
1     other mocapshape error (e.g. loop closing did not converge)
2     usage: a bad command-line option or library argument
65    bad input data (malformed BVH, incompatible skeletons)   EX_DATAERR
66    an input file does not exist or cannot be read           EX_NOINPUT
73    an output file cannot be created                         EX_CANTCREAT
====  ==========================================================
"""

from collections.abc import Iterable


def located(source: object, line: int | None = None) -> str:
    """The start of a message about ``source`` (a file) at ``line``: ``"path:line: "``, ``"path: "`` when there is
    no line, or ``""`` when there is no source (a motion made in memory): never ``None`` in a location."""
    parts = [str(part) for part in (source, line) if part is not None and str(part) != ""]
    return ":".join(parts) + ": " if parts else ""


def listed(names: Iterable[object], limit: int = 5) -> str:
    """``names`` for a message: the first ``limit`` joined by commas, then "and N more" (a list of thousands of
    joints stays one short line)."""
    names = [str(name) for name in names]
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


class MocapshapeError(Exception):
    """Base class of every error mocapshape raises on purpose."""

    exit_code = 1


class ArgumentError(MocapshapeError, ValueError):
    """A library argument or command-line option value that cannot be used (a NaN weight, an unknown preset, ...)."""

    exit_code = 2


class BvhSyntaxError(MocapshapeError, ValueError):
    """A BVH file that cannot be read; the message is ``path:line: problem``."""

    exit_code = 65

    def __init__(self, problem: str, path: str | None = None, line: int | None = None):
        self.problem, self.path, self.line = problem, path, line
        where = ":".join(str(part) for part in (path, line) if part is not None)
        super().__init__(f"{where}: {problem}" if where else problem)


class SkeletonMismatchError(MocapshapeError, ValueError):
    """Two motions that an operation needs on one skeleton do not share it."""

    exit_code = 65


class MotionDataError(MocapshapeError, ValueError):
    """Motion data that an operation cannot use (too few frames, a channel it cannot write, ...)."""

    exit_code = 65


class InputNotFoundError(MocapshapeError, FileNotFoundError):
    """An input path that does not exist or cannot be read."""

    exit_code = 66


class OutputError(MocapshapeError, OSError):
    """An output file that cannot be written (or would overwrite an input)."""

    exit_code = 73


class MemoryBudgetError(MocapshapeError, ValueError):
    """Work whose large arrays would need more memory than the budget (:mod:`mocapshape.memory`): exit 2 when an
    option asked for the size, 65 when the input did."""

    def __init__(self, message: str, exit_code: int = 65):
        super().__init__(message)
        self.exit_code = exit_code


class NotConvergedError(MocapshapeError):
    """An iteration (loop closing) stopped before its tolerance; ``result`` holds where it got to."""

    exit_code = 1

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result
