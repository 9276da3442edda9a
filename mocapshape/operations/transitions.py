"""Blend fractions that vary over the blend's time: a transition window and a weight curve.

A fraction is a float in [0, 1] (0 gives the first motion, 1 the second), an array sampled uniformly over the
blend's time line, or a function of the blend's time in seconds: :class:`Transition` (a smoothstep window, in
seconds or frames of the blend) or :class:`WeightCurve` (knots, linear in between).

Public names: Transition, WeightCurve, read_weight_curve, Fraction, checked_fraction, TIME_UNITS.
"""

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..easing import smoothstep
from ..errors import ArgumentError, MotionDataError
from ..io.tables import read_number_pairs

TIME_UNITS = ("seconds", "frames")


@dataclass(frozen=True)
class Transition:
    """A blend fraction over the blend's time: 0 until ``start``, then the smoothstep ``3 x^2 - 2 x^3`` (x the share
    of the window gone) up to 1 at ``start + length``, then 1; continuous with its first derivative.

    ``start`` and ``length`` are in seconds, or in frames of the blend where ``units`` says so: "seconds",
    "frames", or a pair (the start's units, the length's); a blend converts frames with its own frame time
    (:meth:`in_seconds`).
    """

    start: float
    length: float
    units: str | tuple[str, str] = "seconds"

    def __post_init__(self) -> None:
        units = (self.units, self.units) if isinstance(self.units, str) else tuple(self.units)
        if len(units) != 2 or any(unit not in TIME_UNITS for unit in units):
            raise ArgumentError(f"transition units must be 'seconds', 'frames' or a pair of them, got {self.units!r}")
        object.__setattr__(self, "units", units[0] if units[0] == units[1] else units)
        if not (math.isfinite(self.start) and self.start >= 0 and math.isfinite(self.length) and self.length > 0):
            raise ArgumentError(
                f"a transition needs a start >= 0 and a length > 0 ({self.units}), got {self.start!r} and "
                f"{self.length!r}"
            )

    @property
    def _unit_pair(self) -> tuple[str, str]:
        return (self.units, self.units) if isinstance(self.units, str) else self.units

    def in_seconds(self, frame_time: float) -> "Transition":
        """The same window in seconds, frames counted at ``frame_time`` seconds each."""
        if self.units == "seconds":
            return self
        start, length = (
            value * frame_time if unit == "frames" else value
            for value, unit in zip((self.start, self.length), self._unit_pair)
        )
        return Transition(start, length)

    def __call__(self, seconds: np.ndarray) -> np.ndarray:
        if self.units != "seconds":
            raise ArgumentError("a transition in frames needs the blend's frame time: use in_seconds(frame_time)")
        return smoothstep((np.asarray(seconds, dtype=float) - self.start) / self.length)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description for reports."""
        start_unit, length_unit = self._unit_pair
        return {
            "transition": {
                f"start_{start_unit}": self.start,
                f"length_{length_unit}": self.length,
                "ease": "smoothstep",
            }
        }

    describe = to_dict  # the former name


@dataclass(frozen=True, eq=False)
class WeightCurve:
    """A blend fraction over the blend's time: knots (``seconds``, ``weights``), linear between them, constant
    before the first and after the last; weights in [0, 1], seconds strictly increasing."""

    seconds: np.ndarray
    weights: np.ndarray
    source: str | None = None

    def __post_init__(self) -> None:
        seconds, weights = np.asarray(self.seconds, dtype=float), np.asarray(self.weights, dtype=float)
        where = f"{self.source}: " if self.source else ""
        if seconds.ndim != 1 or seconds.shape != weights.shape or not len(seconds):
            raise ArgumentError(f"{where}a weight curve needs as many times as weights, at least one")
        if not (np.all(np.isfinite(seconds)) and np.all(np.isfinite(weights))):
            raise ArgumentError(f"{where}weight-curve times and weights must be finite numbers")
        if np.any(np.diff(seconds) <= 0):
            raise ArgumentError(f"{where}weight-curve times must increase strictly")
        if np.any((weights < 0) | (weights > 1)):
            raise ArgumentError(f"{where}weights must be in [0, 1]")
        object.__setattr__(self, "seconds", seconds)
        object.__setattr__(self, "weights", weights)

    def __call__(self, seconds: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(seconds, dtype=float), self.seconds, self.weights)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description for reports."""
        return {
            "weight_curve": {"source": self.source, "seconds": self.seconds.tolist(), "weights": self.weights.tolist()}
        }

    describe = to_dict  # the former name


def read_weight_curve(path: str | Path) -> WeightCurve:
    """A :class:`WeightCurve` from JSON ``[[seconds, weight], ...]`` or CSV lines ``seconds,weight`` (a header
    line and ``#`` comments allowed); bad files raise :class:`MotionDataError` naming the line."""
    knots = read_number_pairs(path, what="weight curve", columns=("seconds", "weight"), item="knot")
    try:
        return WeightCurve(np.array([k[0] for k in knots]), np.array([k[1] for k in knots]), str(path))
    except ArgumentError as error:
        raise MotionDataError(str(error)) from None


Fraction = float | np.ndarray | Transition | WeightCurve


def checked_fraction(s: Fraction) -> Fraction:
    """``s`` checked: a Transition or WeightCurve, a float in [0, 1] or a 1-D array of them."""
    if isinstance(s, (Transition, WeightCurve)):
        return s
    values = np.asarray(s, dtype=float)
    if values.ndim > 1 or values.size == 0 or not np.all(np.isfinite(values)) or np.any((values < 0) | (values > 1)):
        raise ArgumentError(f"a blend fraction must be a number or a 1-D array of numbers in [0, 1], got {s!r}")
    return float(values) if values.ndim == 0 else values
