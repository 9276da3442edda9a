"""Small user tables of number pairs (landmark frames, weight-curve knots), read from JSON or CSV.

Public names: read_number_pairs, is_finite_number.
"""

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

from ..errors import InputNotFoundError, MotionDataError


def read_number_pairs(
    path: str | Path,
    *,
    what: str,
    columns: tuple[str, str],
    item: str,
    json_key: str | None = None,
    missing_hint: str = "",
) -> list[tuple[float, float, str]]:
    """The pairs of finite numbers in ``path``, each with a label naming its place (``file:line`` or ``file item k``).

    The file is JSON (a list of ``[a, b]`` pairs or of objects with the two ``columns`` as keys; with ``json_key``
    also ``{json_key: [...]}``) or CSV lines ``a,b`` (blank lines, ``#`` comments and a header line allowed). ``what``
    names the table in messages ("landmarks file"), ``item`` one entry ("pair"). Raises :class:`InputNotFoundError`
    for a missing file and :class:`MotionDataError`, naming the line or entry, for anything else wrong.
    """
    where, shape = str(path), f"'{columns[0]},{columns[1]}'"
    if not Path(path).is_file():
        raise InputNotFoundError(f"{where}: no such {what}{missing_hint}")
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError):
        raise MotionDataError(f"{where}: a {what} must be UTF-8 text (JSON or CSV lines {shape})") from None
    rows: list[tuple[Any, Any, str]] = []
    if text.lstrip()[:1] in ("[", "{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise MotionDataError(f"{where}:{error.lineno}: not valid JSON ({error.msg})") from None
        if isinstance(data, dict) and json_key is not None:
            data = data.get(json_key)
        if not isinstance(data, list):
            keyed = f' or {{"{json_key}": [...]}}' if json_key else ""
            raise MotionDataError(f"{where}: expected a JSON list of [{', '.join(columns)}] pairs{keyed}")
        for k, entry in enumerate(data):
            label = f"{where} {item} {k + 1}"
            if isinstance(entry, dict) and set(columns) <= set(entry):
                rows.append((entry[columns[0]], entry[columns[1]], label))
            elif isinstance(entry, list) and len(entry) == 2:
                rows.append((entry[0], entry[1], label))
            else:
                raise MotionDataError(f"{where}: {item} {k + 1} is {entry!r}; expected [{', '.join(columns)}]")
    else:
        for number, line in enumerate(csv.reader(io.StringIO(text)), 1):
            cells = [cell.strip() for cell in line]
            if not any(cells) or cells[0].startswith("#"):
                continue
            if len(cells) != 2:
                raise MotionDataError(f"{where}:{number}: expected two numbers {shape}, got {line!r}")
            if number == 1 and not is_finite_number(cells[0]):
                continue  # a header line
            rows.append((cells[0], cells[1], f"{where}:{number}"))
    pairs = []
    for a, b, label in rows:
        if not (is_finite_number(a) and is_finite_number(b)):
            raise MotionDataError(f"{label}: {columns[0]} and {columns[1]} must be finite numbers, got {a!r} and {b!r}")
        pairs.append((float(a), float(b), label))
    if not pairs:
        raise MotionDataError(f"{where}: no {item}s in the {what}")
    return pairs


def is_finite_number(value: Any) -> bool:
    """A finite number, or text that reads as one (not a bool)."""
    if isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False
