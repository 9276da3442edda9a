"""Inputs of a batch: files, folders, glob patterns and list files, with optional class labels.

Public names: Entry, collect_inputs, BatchInputError.
"""

import collections
import fnmatch
import glob
import os
import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import ArgumentError, InputNotFoundError, MotionDataError
from ..io import archives


class BatchInputError(MotionDataError):
    """Some inputs of a batch cannot be used; ``problems`` lists (path, message) for each."""

    def __init__(self, problems: list[tuple[str, str]], codes: list[int] | tuple[int, ...] = ()):
        self.problems = problems
        # every input missing: 66 (EX_NOINPUT) like a single missing file; otherwise bad data, 65
        self.exit_code = 66 if codes and all(code == 66 for code in codes) else 65
        counts: dict[str, int] = {}
        for _, message in problems:  # a file named twice has one problem, said once
            counts[message] = counts.get(message, 0) + 1
        messages = [message + (f" (named {n} times)" if n > 1 else "") for message, n in counts.items()]
        lines = "; ".join(messages[:5])
        more = f" (and {len(messages) - 5} more)" if len(messages) > 5 else ""
        hint = "; fix them or pass --skip-bad" if len(messages) > 1 else ""
        super().__init__(
            f"{lines}{more}{hint}"
            if len(messages) == 1
            else f"{len(messages)} inputs cannot be used: {lines}{more}{hint}"
        )


@dataclass(frozen=True)
class Entry:
    """One input of a batch: its path and optional class label."""

    path: str
    label: str | None = None


def collect_inputs(
    items: list[str] | tuple[str, ...], list_file: str | None = None, label_pattern: str | None = None
) -> list[Entry]:
    """Expand files, folders (recursively, ``*.bvh``), archives, archive members and glob patterns, plus the lines of
    ``list_file``.

    An archive (``.zip``, ``.tar``, ``.tar.gz``, ``.tar.xz``, ...; :mod:`mocapshape.io.archives`) expands like a
    folder, to its ``*.bvh`` members sorted, each named ``archive::path/inside.bvh``; a member name is an input
    as it is, and ``archive::pattern`` (``*``, ``?``, ``[...]``) or ``archive::folder`` expands to the members that
    match or lie in that folder. A ``.bvh.gz`` file is one input. Nothing is extracted.

    List lines are ``path`` or ``path<TAB or ,>label``; relative paths are relative to the list file. Files keep
    the order given; folders and patterns expand sorted, and add a file they have already added only once (the same
    file by another path, through a symbolic or hard link, included). ``**`` in a pattern follows symbolic links to
    folders, each folder once, so a link loop ends.
    ``label_pattern`` is a regular expression searched in each file name; its first group (or group ``label``) is
    the label.
    """
    found: list[tuple[str, str | None]] = []  # files named twice stay twice; folders and patterns add each once
    expanded = set()
    for item in items:
        folder = Path(item)
        member = archives.split_member(item) if not os.path.lexists(item) else None
        if member is not None:
            matches = _members(*member)
        elif folder.is_dir():
            matches = sorted(str(p) for p in folder.rglob("*") if p.suffix.lower() == ".bvh" and p.is_file())
        elif folder.exists() or not glob.has_magic(item):
            matches = [item]
        else:
            matches = _recursive_glob(item) if "**" in item.split(os.sep) else sorted(glob.glob(item))
            if not matches:
                raise InputNotFoundError(f"{item}: no file matches this pattern")
        if any(archives.is_library(match) and os.path.isfile(match) for match in matches):
            matches = [name for match in matches for name in _expanded(match)]
        explicit = matches == [item]
        for match in matches:
            key = _identity(match)
            if explicit or key not in expanded:
                found.append((match, None))
                expanded.add(key)
    if list_file:
        position = {path: k for k, (path, _) in enumerate(found)}
        for path, label in _read_list(list_file).items():
            if path in position:
                found[position[path]] = (path, label)  # the list labels a file also named or expanded
            else:
                found.append((path, label))
    entries = [Entry(path, label) for path, label in found]
    if label_pattern:
        try:
            pattern = re.compile(label_pattern)
        except (re.error, RecursionError, OverflowError) as error:
            raise ArgumentError(f"label pattern {label_pattern!r} is not a regular expression ({error})") from None
        entries = [Entry(e.path, e.label if e.label is not None else _label_from(pattern, e.path)) for e in entries]
    return entries


def _expanded(path: str) -> list[str]:
    """An archive's BVH members as inputs (``archive::member``, sorted), or ``[path]`` for anything else."""
    if archives.is_library(path) and os.path.isfile(path):
        return [archives.member_name(path, name) for name in archives.list_members(path)]
    return [path]


def _members(archive: str, member: str) -> list[str]:
    """The inputs an ``archive::member`` item names: itself (a member, checked when it is read), or the members
    matching a pattern or lying in a folder of the archive (sorted; none is an error)."""
    if not glob.has_magic(member) and member.lower().endswith(".bvh"):
        return [archives.member_name(archive, member)]
    names = archives.list_members(archive)
    if glob.has_magic(member):
        found = [name for name in names if fnmatch.fnmatchcase(name, member)]
    else:
        prefix = member.rstrip("/") + "/"
        found = [name for name in names if name.startswith(prefix)]
    if not found:
        raise InputNotFoundError(f"{archives.member_name(archive, member)}: no BVH member of {archive} matches")
    return [archives.member_name(archive, name) for name in found]


def _identity(path: str) -> tuple:
    """What makes two paths one file: (device, inode), or the resolved path where it cannot be read; for an
    archive member, the archive's identity and the member's name."""
    member = archives.split_member(path) if not os.path.lexists(path) else None
    if member is not None:
        return ("member", _identity(member[0]), member[1])
    try:
        info = os.stat(path)
    except (OSError, ValueError):
        return ("path", os.path.realpath(path))
    return (info.st_dev, info.st_ino)


def _recursive_glob(pattern: str) -> list[str]:
    """The files matching a pattern with ``**`` (any number of folders), sorted; like ``glob(recursive=True)``
    (names starting with a dot only where the pattern says so), but every real folder is listed once, so a
    symbolic-link loop neither repeats files nor runs without end."""
    parts = pattern.split(os.sep)
    fixed = 0
    while fixed < len(parts) and not glob.has_magic(parts[fixed]):
        fixed += 1
    base = os.sep.join(parts[:fixed]) or (os.sep if pattern.startswith(os.sep) else "")
    segments = [part for part in parts[fixed:] if part]
    results, seen = [], set()
    pending = collections.deque([base])  # breadth first: a folder reached twice keeps its shortest path
    while pending:
        folder = pending.popleft()
        try:
            info = os.stat(folder or ".")
            entries = sorted(os.scandir(folder or "."), key=lambda entry: entry.name)
        except OSError:
            continue
        if (info.st_dev, info.st_ino) in seen:
            continue
        seen.add((info.st_dev, info.st_ino))
        for entry in entries:
            path = os.path.join(folder, entry.name) if folder else entry.name
            try:
                is_folder, is_file = entry.is_dir(), entry.is_file()
            except OSError:
                continue
            if is_folder:
                pending.append(path)
            elif is_file:
                relative = path[len(base) :].lstrip(os.sep) if base else path
                if _segments_match(relative.split(os.sep), segments):
                    results.append(path)
    return sorted(results)


def _segments_match(names: list[str], segments: list[str]) -> bool:
    if not segments:
        return not names
    head = segments[0]
    if head == "**":
        if _segments_match(names, segments[1:]):
            return True
        return bool(names) and not names[0].startswith(".") and _segments_match(names[1:], segments)
    return (
        bool(names)
        and fnmatch.fnmatchcase(names[0], head)
        and (head.startswith(".") or not names[0].startswith("."))
        and _segments_match(names[1:], segments[1:])
    )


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
