"""Inputs of a batch: files, folders, glob patterns and list files, with optional class labels.

Public names: Entry, collect_inputs, BatchInputError.
"""

import glob
import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputNotFoundError, MotionDataError


class BatchInputError(MotionDataError):
    """Some inputs of a batch cannot be used; ``problems`` lists (path, message) for each."""

    def __init__(self, problems: list[tuple[str, str]], codes: list[int] | tuple[int, ...] = ()):
        self.problems = problems
        # every input missing: 66 (EX_NOINPUT) like a single missing file; otherwise bad data, 65
        self.exit_code = 66 if codes and all(code == 66 for code in codes) else 65
        lines = "; ".join(message for _, message in problems[:5])
        more = f" (and {len(problems) - 5} more)" if len(problems) > 5 else ""
        hint = "; fix them or pass --skip-bad" if len(problems) > 1 else ""
        super().__init__(
            f"{lines}{more}{hint}"
            if len(problems) == 1
            else f"{len(problems)} inputs cannot be used: {lines}{more}{hint}"
        )


@dataclass(frozen=True)
class Entry:
    """One input of a batch: its path and optional class label."""

    path: str
    label: str | None = None


def collect_inputs(
    items: list[str] | tuple[str, ...], list_file: str | None = None, label_pattern: str | None = None
) -> list[Entry]:
    """Expand files, folders (recursively, ``*.bvh``) and glob patterns, plus the lines of ``list_file``.

    List lines are ``path`` or ``path<TAB or ,>label``; relative paths are relative to the list file. Files keep
    the order given; folders and patterns expand sorted, and add a file they have already added only once.
    ``label_pattern`` is a regular expression searched in each file name; its first group (or group ``label``) is
    the label.
    """
    found: list[tuple[str, str | None]] = []  # files named twice stay twice; folders and patterns add each once
    expanded = set()
    for item in items:
        folder = Path(item)
        if folder.is_dir():
            matches = sorted(str(p) for p in folder.rglob("*") if p.suffix.lower() == ".bvh" and p.is_file())
        elif folder.exists() or not glob.has_magic(item):
            matches = [item]
        else:
            matches = sorted(glob.glob(item, recursive=True))
            if not matches:
                raise InputNotFoundError(f"{item}: no file matches this pattern")
        explicit = matches == [item]
        for match in matches:
            if explicit or match not in expanded:
                found.append((match, None))
                expanded.add(match)
    if list_file:
        position = {path: k for k, (path, _) in enumerate(found)}
        for path, label in _read_list(list_file).items():
            if path in position:
                found[position[path]] = (path, label)  # the list labels a file also named or expanded
            else:
                found.append((path, label))
    entries = [Entry(path, label) for path, label in found]
    if label_pattern:
        pattern = re.compile(label_pattern)
        entries = [Entry(e.path, e.label if e.label is not None else _label_from(pattern, e.path)) for e in entries]
    return entries


def _read_list(list_file: str) -> dict[str, str | None]:
    base = Path(list_file).parent
    try:
        lines = Path(list_file).read_text().splitlines()
    except OSError:
        raise InputNotFoundError(f"{list_file}: cannot read the list file") from None
    result: dict[str, str | None] = {}
    for line in lines:
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        parts = re.split(r"\t|,", line.strip(), maxsplit=1)
        path = parts[0].strip()
        path = path if Path(path).is_absolute() else str(base / path)
        result[path] = parts[1].strip() if len(parts) > 1 and parts[1].strip() else None
    return result


def _label_from(pattern: re.Pattern, path: str) -> str | None:
    match = pattern.search(Path(path).name)
    if not match:
        return None
    return match.group("label") if "label" in pattern.groupindex else match.group(1 if pattern.groups else 0)
