"""The JSON Lines log of a batch: a header naming the files and the metric, then one line per finished pair.

A long run leaves usable partial results, and ``resume`` computes only the pairs missing from the log.

Public names: PairLog.
"""

import json
from pathlib import Path
from typing import Any

from ..errors import InputNotFoundError, MotionDataError, OutputError
from .backends import Row

Values = tuple[float, float, float, bool]  # distance, unaligned, heading angle, identity fallback


class PairLog:
    """Append finished pairs to ``path``; with ``resume``, first read the pairs already there."""

    def __init__(self, path: str | Path, header: dict[str, Any], resume: bool):
        self.path, self.header = Path(path), header
        self.done: dict[tuple[int, int], Values] = self._read() if resume else {}
        try:
            self.stream = open(self.path, "a" if resume else "w", encoding="utf-8")  # noqa: SIM115 (kept open)
        except OSError as error:
            raise OutputError(f"{self.path}: cannot write the pair log ({error.strerror})") from None
        if not resume:
            self._write(header)

    def _read(self) -> dict[tuple[int, int], Values]:
        try:
            lines = self.path.read_text(encoding="utf-8").split("\n")
        except OSError:
            raise InputNotFoundError(f"{self.path}: cannot resume, no such JSON Lines file") from None
        try:
            header = json.loads(lines[0])
        except json.JSONDecodeError:
            raise MotionDataError(f"{self.path}:1: not a mocapshape pair log") from None
        if header != self.header:
            raise MotionDataError(f"{self.path}: was written for other inputs or settings; cannot resume from it")
        done = {}
        for line in lines[1:]:
            try:
                row = json.loads(line)
                done[(row["i"], row["j"])] = (
                    float(row["distance"]),
                    float(row["unaligned"]),
                    float(row["angle"]),
                    bool(row["fallback"]),
                )
            except (json.JSONDecodeError, KeyError, TypeError):
                continue  # a partial last line of an interrupted run
        if lines[-1].strip():
            with open(self.path, "a", encoding="utf-8") as stream:
                stream.write("\n")  # so appended rows start on a line of their own
        return done

    def _write(self, row: dict[str, Any]) -> None:
        self.stream.write(json.dumps(row) + "\n")
        self.stream.flush()

    def add(self, rows: list[Row], files: list[str]) -> None:
        """Log finished rows ``(i, j, distance, unaligned, angle, fallback, ...)`` of the batch over ``files``."""
        for i, j, distance, unaligned, angle, fallback, *_ in rows:
            self._write(
                {
                    "i": i,
                    "j": j,
                    "a": files[i],
                    "b": files[j],
                    "distance": distance,
                    "unaligned": unaligned,
                    "angle": angle,
                    "fallback": fallback,
                }
            )

    def close(self) -> None:
        """Close the log file."""
        self.stream.close()
