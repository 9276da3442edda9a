"""The JSON Lines log of a batch: a header naming the files and the metric, then one line per finished pair.

A long run leaves usable partial results, and ``resume`` computes only the pairs missing from the log. Every pair
row carries the run's key (:func:`run_key`: a hash of the metric's canonical JSON, the other settings and each
input's contents), so rows of another run cannot be mixed in: resuming refuses (exit 65, naming the line) a row
with another key and a second row for one pair, and otherwise gives the report of an uninterrupted run byte for
byte. Heading angles are logged in degrees (``angle_degrees``), as in the reports.

Public names: PairLog, run_key.
"""

import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ArgumentError, InputNotFoundError, MotionDataError, OutputError
from ..io.output import check_stream_target
from .backends import Row

Values = tuple[float, float, float, bool]  # distance, unaligned, heading angle (radians), identity fallback


def run_key(header: dict[str, Any], digests: list[str]) -> str:
    """The key of a run: a SHA-256 (first 24 hex digits) of its settings (``header``: files, the metric's canonical
    JSON, frame range, joint map, match) and of each input's content digest, in order."""
    settings = json.dumps([header, digests], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(settings.encode()).hexdigest()[:24]


def radians_of(degrees: float) -> float:
    """The angle in radians whose ``numpy.degrees`` is exactly ``degrees`` (a logged angle), so a resumed report
    prints the same digits as the run that logged it (``radians`` alone can be one unit in the last place off)."""
    guess = float(np.radians(degrees))
    candidates = [guess]
    for direction in (math.inf, -math.inf):
        step = guess
        for _ in range(4):
            step = math.nextafter(step, direction)
            candidates.append(step)
    return next((c for c in candidates if float(np.degrees(c)) == degrees), guess)


class PairLog:
    """Append finished pairs to ``path``; with ``resume``, first read the pairs already there."""

    def __init__(self, path: str | Path, header: dict[str, Any], resume: bool):
        self.path, self.header = Path(path), header
        if check_stream_target(path, "pair log") and resume:  # a device or FIFO: written, never read back
            raise ArgumentError(f"{path}: --resume reads the pair log back; it must be a regular file")
        self.windows: dict[tuple[int, int], tuple[int, float, float, bool]] = {}  # window-matched pairs read back
        self.done: dict[tuple[int, int], Values] = self._read() if resume else {}
        try:
            self.stream = open(self.path, "a" if resume else "w", encoding="utf-8")  # noqa: SIM115 (kept open)
        except OSError as error:
            raise OutputError(f"{self.path}: cannot write the pair log ({error.strerror})") from None
        if not resume:
            self._write(header)

    def _read(self) -> dict[tuple[int, int], Values]:
        """The pairs of the log, every line checked: its header must be this run's, each row a pair of this run
        with finite, non-negative distances. Only the last line may be cut short (an interrupted write); any other
        bad line refuses the resume (MotionDataError, exit 65) naming its line."""
        try:
            lines = self.path.read_bytes().split(b"\n")
        except OSError:
            raise InputNotFoundError(f"{self.path}: cannot resume, no such JSON Lines file") from None
        try:
            header = _strict_json(lines[0])
        except ValueError:
            raise MotionDataError(f"{self.path}:1: not a mocapshape pair log") from None
        if header != self.header:
            differ = [k for k in self.header if not isinstance(header, dict) or header.get(k) != self.header[k]]
            what = "the inputs' contents" if differ == ["key"] else ", ".join(k for k in differ if k != "key")
            if isinstance(header, dict) and header.get("type") == self.header["type"] and "key" not in header:
                what = "an older mocapshape's log, without run keys: its settings"
            raise MotionDataError(
                f"{self.path}: was written for other inputs or settings ({what} differ); cannot resume from it"
            )
        files = list(self.header.get("files", []))
        reference = bool(self.header.get("reference"))
        done: dict[tuple[int, int], Values] = {}
        lines_of: dict[tuple[int, int], int] = {}
        last = max((k for k, line in enumerate(lines) if line.strip()), default=0)
        offset, partial_at = len(lines[0]) + 1, None
        for number, line in enumerate(lines[1:], 2):
            start, offset = offset, offset + len(line) + 1
            if not line.strip():
                continue
            try:
                row = _strict_json(line)
            except ValueError as error:
                if number - 1 == last and not line.rstrip().endswith(b"}"):
                    partial_at = start  # the partial last line of an interrupted run: dropped below
                    continue
                raise MotionDataError(
                    f"{self.path}:{number}: not a pair row ({error}); delete the line, or the log to start again"
                ) from None
            problem = _row_problem(row, files, reference, self.header["key"])
            if not problem and (row["i"], row["j"]) in lines_of:
                first = lines_of[(row["i"], row["j"])]
                problem = f"a second row for pair ({row['i']}, {row['j']}) (the first is line {first})"
            if problem:
                raise MotionDataError(f"{self.path}:{number}: {problem}; delete the line, or the log to start again")
            lines_of[(row["i"], row["j"])] = number
            done[(row["i"], row["j"])] = (
                float(row["distance"]),
                float(row["unaligned"]),
                radians_of(float(row["angle_degrees"])),
                row["fallback"],
            )
            window = row.get("window")
            if isinstance(window, dict):
                self.windows[(row["i"], row["j"])] = (
                    int(window["axis"]),
                    float(window["start"]),
                    float(window["stop"]),
                    bool(window["searched"]),
                )
        try:
            if partial_at is not None:
                os.truncate(self.path, partial_at)  # so the log stays valid when appended to
            elif lines[-1].strip():
                with open(self.path, "a", encoding="utf-8") as stream:
                    stream.write("\n")  # so appended rows start on a line of their own
        except OSError as error:
            raise OutputError(f"{self.path}: cannot write the pair log ({error.strerror or error})") from None
        return done

    def _write(self, row: dict[str, Any]) -> None:
        try:
            self.stream.write(json.dumps(row, allow_nan=False) + "\n")
            self.stream.flush()
        except OSError as error:
            raise OutputError(f"{self.path}: cannot write the pair log ({error.strerror or error})") from None
        except ValueError:
            raise MotionDataError(f"{self.path}: a pair's distance is not a finite number; not logged") from None

    def add(self, rows: list[Row], files: list[str]) -> None:
        """Log finished rows ``(i, j, distance, unaligned, angle, fallback, ...)`` of the batch over ``files``."""
        for i, j, distance, unaligned, angle, fallback, *rest in rows:
            row = {
                "i": i,
                "j": j,
                "a": files[i],
                "b": files[j],
                "key": self.header["key"],
                "distance": distance,
                "unaligned": unaligned,
                "angle_degrees": float(np.degrees(angle)),  # as the reports print it
                "fallback": fallback,
            }
            window = rest[0] if rest else None
            if window is not None:  # a window-matched pair: whose window, its ends on [0, 1], minimum enforced
                row["window"] = {
                    "axis": window.axis,
                    "start": window.start,
                    "stop": window.stop,
                    "searched": window.searched,
                }
            self._write(row)

    def close(self) -> None:
        """Close the log file."""
        try:
            self.stream.close()
        except OSError as error:
            raise OutputError(f"{self.path}: cannot write the pair log ({error.strerror or error})") from None


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a JSON number")


def _strict_json(line: bytes) -> Any:
    """One line of strict JSON (UTF-8, no NaN or Infinity); ValueError otherwise."""
    try:
        return json.loads(line.decode("utf-8"), parse_constant=_refuse_constant)
    except UnicodeDecodeError:
        raise ValueError("not UTF-8 text") from None
    except json.JSONDecodeError as error:
        raise ValueError(error.msg) from None


_NUMBER_KEYS = ("distance", "unaligned", "angle_degrees")


def _row_problem(row: Any, files: list[str], reference: bool, key: str) -> str | None:
    """What is wrong with a logged pair row of a run over ``files`` whose key is ``key``, or None."""
    if not isinstance(row, dict):
        return "not a pair row (a JSON object)"
    missing = [name for name in ("i", "j", "key", *_NUMBER_KEYS, "fallback") if name not in row]
    if missing:
        return f"a pair row without {', '.join(missing)}"
    if row["key"] != key:
        return (
            f"a row of another run (key {str(row['key'])[:24]!r}, this run's {key!r}: other settings or input contents)"
        )
    i, j = row["i"], row["j"]
    if not all(isinstance(k, int) and not isinstance(k, bool) for k in (i, j)):
        return f"pair indices must be whole numbers, found {i!r} and {j!r}"
    valid = (i == 0 and 1 <= j < len(files)) if reference else (0 <= i < j < len(files))
    if not valid:
        return f"pair ({i}, {j}) is not a pair of this run's {len(files)} files"
    if ("a" in row and row["a"] != files[i]) or ("b" in row and row["b"] != files[j]):
        return f"pair ({i}, {j}) names other files than this run's"
    for key in _NUMBER_KEYS:
        value = row[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"{key} must be a finite number, found {value!r}"
    if row["distance"] < 0 or row["unaligned"] < 0:
        return f"distances cannot be negative, found {row['distance']!r} and {row['unaligned']!r}"
    if not isinstance(row["fallback"], bool):
        return f"fallback must be true or false, found {row['fallback']!r}"
    return None
