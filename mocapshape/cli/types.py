"""Option types of the command line: frame ranges, bounded numbers, Euler orders, sizes, transition windows,
joint maps, and choices whose values are a library constant (read on first use).

Each type refuses a bad value with click's usage error (exit 2), naming what a good one looks like. Numbers are
ASCII only: Python's ``int`` and ``float`` also take other scripts' digits (``١٢``) and underscores (``1_0``),
which no option means.
"""

import math
import os
import re
from importlib import import_module

import click

_DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?", re.ASCII)
_WHOLE = re.compile(r"[+-]?\d+", re.ASCII)
_NON_FINITE = {"inf", "+inf", "-inf", "infinity", "+infinity", "-infinity", "nan", "+nan", "-nan"}


def ascii_float(text: str) -> float:
    """``float(text)`` for ASCII decimal text (``1.5``, ``-2e-3``, ``inf``, ``nan``); ValueError otherwise."""
    text = str(text).strip()
    if not _DECIMAL.fullmatch(text) and text.lower() not in _NON_FINITE:
        raise ValueError(text)
    return float(text)


def ascii_int(text: str) -> int:
    """``int(text)`` for ASCII digits with an optional sign; ValueError otherwise."""
    text = str(text).strip()
    if not _WHOLE.fullmatch(text):
        raise ValueError(text)
    return int(text)


class ColonPair(click.ParamType):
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


class FrameRange(ColonPair):
    """``START:END`` frame slice, 0-based, END exclusive, either side optional (``1:`` drops frame 0)."""

    name = "START:END"
    example = "a frame range like 1:200, 1: or :-1"

    def side(self, text: str) -> int | None:
        return ascii_int(text) if text else None


class Number(click.ParamType):
    """A finite number (NaN and infinities are refused), optionally bounded: ``minimum <= x`` (``< x`` when
    ``open_minimum``) and ``x <= maximum``."""

    name = "NUMBER"

    def __init__(self, minimum: float | None = None, maximum: float | None = None, open_minimum: bool = False):
        self.minimum, self.maximum, self.open_minimum = minimum, maximum, open_minimum

    def convert(self, value, param, ctx):
        try:
            number = value if isinstance(value, (int, float)) else ascii_float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number (ASCII digits, e.g. 0.5 or 1e-3)", param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        low_ok = self.minimum is None or (number > self.minimum if self.open_minimum else number >= self.minimum)
        if not low_ok or (self.maximum is not None and number > self.maximum):
            bounds = f"{'>' if self.open_minimum else '>='} {self.minimum:g}" if self.minimum is not None else ""
            if self.maximum is not None:
                bounds += (" and " if bounds else "") + f"<= {self.maximum:g}"
            self.fail(f"{value!r} is out of range: it must be {bounds}", param, ctx)
        return number


class Pattern(click.ParamType):
    """A regular expression (Python's ``re``), compiled here so that a bad one is a usage error; kept as text."""

    name = "REGEX"

    def convert(self, value, param, ctx):
        import re

        try:
            re.compile(value)
        except (re.error, RecursionError, OverflowError) as error:
            self.fail(f"{value!r} is not a regular expression ({error})", param, ctx)
        return value


class Integer(click.IntRange):
    """``click.IntRange`` of ASCII digits only."""

    def convert(self, value, param, ctx):
        if isinstance(value, str):
            try:
                value = ascii_int(value)
            except ValueError:
                self.fail(f"{value!r} is not a whole number (ASCII digits)", param, ctx)
        return super().convert(value, param, ctx)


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


def output_path() -> click.Path:
    """An output file name, unchecked here: what it names (a folder, a block device, a missing folder) is refused
    by :func:`~mocapshape.io.output.check_outputs` with exit 73, as for ``-o``."""
    path = click.Path()
    path.name = "file"
    return path


CORES = os.cpu_count() or 1
MAX_JOBS = 256  # local worker processes (each holds every SRV of the batch)
MAX_ANALYSIS_RATE = 1000.0  # Hz: above the rate of any capture; frames made by resampling are bounded too
MAX_ITERATIONS = 1_000_000  # of close's gradient flow (the report keeps one error per iteration)


class JointMapOption(click.ParamType):
    """A joint map: a preset's name, 'auto', or a JSON/CSV file (loaded here, so a bad one stops before any work)."""

    name = "FILE|PRESET|auto"

    def convert(self, value, param, ctx):
        from ..model.joint_maps import parse_joint_map

        return parse_joint_map(value)


class TransitionWindow(ColonPair):
    """``START:LENGTH`` of a transition: seconds, or frames of the blend with an ``f`` suffix (``90f:30f``); becomes
    a :class:`~mocapshape.operations.transitions.Transition` in those units."""

    name = "START:LENGTH"
    example = "a transition like 1.5:0.5 (seconds) or 90f:30f (frames)"

    def side(self, text: str) -> tuple[float, bool]:
        frames = text.lower().endswith("f")
        number = ascii_float(text[:-1] if frames else text)
        if not math.isfinite(number):
            raise ValueError
        return number, frames

    def convert(self, value, param, ctx):
        from ..operations.transitions import Transition

        if isinstance(value, Transition):
            return value
        (start, start_frames), (length, length_frames) = super().convert(value, param, ctx)
        if start < 0 or length <= 0:
            self.fail(f"{value!r}: the start must be >= 0 and the length > 0", param, ctx)
        return Transition(
            start, length, ("frames" if start_frames else "seconds", "frames" if length_frames else "seconds")
        )


class Size(click.ParamType):
    """``WIDTHxHEIGHT`` in pixels, e.g. 640x480."""

    name = "WxH"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            width, height = (ascii_int(part) for part in str(value).lower().split("x"))
            if not (32 <= width <= 8192 and 32 <= height <= 8192):
                raise ValueError
            return width, height
        except ValueError:
            self.fail(f"{value!r} is not a size like 640x480 (32 to 8192 pixels each way)", param, ctx)


class LibraryChoice(click.Choice):
    """``click.Choice`` among the values of a library constant (``module``, ``name``), imported when the choices
    are first needed (parsing or the command's help), so the group's help loads no numerical library."""

    def __init__(self, module: str, name: str, case_sensitive: bool = True):
        self._where = (module, name)
        self._choices: tuple[str, ...] | None = None
        super().__init__((), case_sensitive)

    @property
    def choices(self) -> tuple[str, ...]:
        if self._choices is None:
            module, name = self._where
            self._choices = tuple(getattr(import_module(module, __package__), name))
        return self._choices

    @choices.setter
    def choices(self, value) -> None:  # click's __init__ sets the (empty) choices; ours come from the library
        pass
