"""BVH file I/O: ``read_bvh(path) -> Motion``, ``write_bvh(motion, path)``, and their text forms.

Reading accepts the grammar real files use (see ../shared/docs/BVH.md): several ROOTs, End Sites, any number and
order of channels per joint, case-insensitive keywords, CRLF/tabs/blank lines/no final newline, every float
spelling Python and C accept, names with ``:`` or spaces. The MOTION block is parsed with numpy in one pass.

Policies
- ``Frames:`` disagreeing with the number of frame rows: the complete rows are read and a warning names both
  numbers; ``strict=True`` refuses instead.
- Anything else malformed raises :class:`BvhSyntaxError` whose message is ``path:line: problem``.
- Values are kept exactly as read (degrees for angles); writing uses the shortest decimal that reads back to the same
  float, so read -> write -> read is bit-identical. Keywords are written canonically (``End Site``), one tab per
  level up to ``MAX_INDENT`` levels (deeper joints stay at that indentation, so the output grows linearly with the
  depth; readers go by the braces), no trailing spaces, Frame Time at full precision.
- Bounds (:mod:`mocapshape.limits`): files of at most 1 GiB (devices are refused), frame times from 1e-6 to 10 s,
  values and offsets at most 1e9 in magnitude. Old Mac files with CR-only line endings are read.
- Compressed inputs (:mod:`.archives`): a ``.bvh.gz`` file, and a member of a zip or tar archive named
  ``archive.zip::path/inside.bvh``, are read in memory under the same bounds (per uncompressed member) and named
  so in messages; :func:`read_many` reads each archive once for many of its members.

Parsing is in :mod:`.bvh_parse`; this module reads and writes files and formats the text.

Public functions: read_bvh, read_many, read_input, write_bvh, format_bvh, as_motion.
"""

import errno
import hashlib
import os
import stat
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import ArgumentError, BvhSyntaxError, InputNotFoundError, MocapshapeError, MotionDataError, listed
from ..limits import MAX_FILE_BYTES, MAX_FRAME_TIME, MAX_VALUE, MIN_FRAME_TIME
from ..model.motion import Motion
from ..model.skeleton import EndSite, name_problem
from . import archives
from .bvh_parse import parse_bvh
from .output import atomic_write


def read_bvh(path: str | Path, *, strict: bool = False, warnings: list[str] | None = None) -> Motion:
    """Read a BVH file (or a ``.bvh.gz`` file, or an archive member ``archive.zip::path/inside.bvh``).

    Parameters
    ----------
    path : str or Path
    strict : bool
        Refuse files whose ``Frames:`` count disagrees with the rows, instead of warning.
    warnings : list, optional
        Warning messages (``path:line: text``) are appended here; without it they go to Python's warnings.

    ``"-"`` reads standard input (named ``stdin`` in messages), up to the same size as a file.
    """
    source = "stdin" if str(path) == "-" else str(path)
    return parse_bvh(read_input(path), source=source, strict=strict, warnings=warnings)


def read_input(path: str | Path) -> bytes:
    """The bytes of a BVH input: a file (at most MAX_FILE_BYTES; devices refused), a ``.bvh.gz`` file
    (uncompressed) or an archive member ``archive::member`` (a name that is not an existing file).

    Raises InputNotFoundError (exit 66) for what is not there or cannot be read, BvhSyntaxError or MotionDataError
    (exit 65) for what breaks a bound or cannot be decompressed. ``"-"`` is standard input.
    """
    if str(path) == "-":
        try:
            return _read_stream(sys.stdin.buffer, "stdin")
        except OSError as error:
            raise InputNotFoundError(f"stdin: cannot read ({error.strerror or error})") from None
    member = archives.split_member(path) if not os.path.lexists(path) else None
    if member is not None:
        return archives.read_member(path)
    if archives.archive_kind(path) == "gzip" and os.path.isfile(path):
        return archives.read_gzip(path)
    if archives.is_library(path) and os.path.isfile(path):
        raise InputNotFoundError(
            f"{path}: is an archive; name one of its members as {path}{archives.SEPARATOR}path/inside.bvh"
        )
    path = Path(path)
    try:
        return _read_bounded(path)
    except (InputNotFoundError, BvhSyntaxError):
        raise
    except FileNotFoundError:
        raise InputNotFoundError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputNotFoundError(f"{path}: is a directory, not a BVH file") from None
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise InputNotFoundError(f"{path}: cannot read, a loop of symbolic links") from None
        raise InputNotFoundError(f"{path}: cannot read ({error.strerror})") from None


def read_many(
    paths: Sequence[str | Path], *, strict: bool = False, warnings: list[str] | None = None
) -> list[tuple[Motion | MocapshapeError, bytes | None]]:
    """Read many BVH inputs: per path, in order, ``(motion or the error that stops it, sha256 of its bytes)``.

    Files are read one by one; the members of each archive in one pass over it (a compressed tar is a stream:
    reading its members one at a time would decompress it once per member). An archive that cannot be read
    fails each of its members with its error. Warnings are appended in the order of ``paths``.
    """
    results: list[tuple[Motion | MocapshapeError, bytes | None] | None] = [None] * len(paths)
    notes: list[list[str]] = [[] for _ in paths]
    grouped: dict[str, dict[str, list[int]]] = {}
    for k, path in enumerate(paths):
        parts = archives.split_member(path) if not os.path.lexists(path) else None
        if parts is None:
            try:
                data = read_input(path)
            except MocapshapeError as error:
                results[k] = (error, None)
                continue
            results[k] = _parsed(data, str(path), strict, notes[k])
        else:
            grouped.setdefault(parts[0], {}).setdefault(parts[1], []).append(k)
    for archive, members in grouped.items():
        try:
            for member, data in archives.read_members(archive, members):
                for k in members.pop(member):
                    results[k] = _parsed(data, str(paths[k]), strict, notes[k])
        except MocapshapeError as error:
            for indices in members.values():
                for k in indices:
                    results[k] = (error, None)
            continue
        for member, indices in members.items():
            missing = InputNotFoundError(
                f"{archives.member_name(archive, member)}: no BVH member {member!r} in {archive}"
            )
            for k in indices:
                results[k] = (missing, None)
    if warnings is not None:
        for found in notes:
            warnings.extend(found)
    elif any(notes):
        import warnings as python_warnings

        for found in notes:
            for note in found:
                python_warnings.warn(note, stacklevel=2)
    return [result for result in results if result is not None]


def _parsed(data: bytes, source: str, strict: bool, notes: list[str]) -> tuple[Motion | MocapshapeError, bytes]:
    digest = hashlib.sha256(data).digest()
    try:
        return parse_bvh(data, source=source, strict=strict, warnings=notes), digest
    except MocapshapeError as error:
        return error, digest


def _read_bounded(path: Path) -> bytes:
    """The bytes of ``path``: at most MAX_FILE_BYTES; devices refused; pipes read in chunks, stopping at a NUL."""
    with open(path, "rb") as stream:
        mode = os.fstat(stream.fileno()).st_mode
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
            raise InputNotFoundError(f"{path}: is a device, not a BVH file")
        limit = f"more than the limit of {MAX_FILE_BYTES >> 30} GiB for a BVH file"
        if stat.S_ISREG(mode):
            size = os.fstat(stream.fileno()).st_size
            if size > MAX_FILE_BYTES:
                raise BvhSyntaxError(f"{size:,} bytes, {limit}", str(path))
            return stream.read()
        return _read_stream(stream, str(path))


def _read_stream(stream, name: str) -> bytes:
    """A pipe's bytes in chunks, at most MAX_FILE_BYTES, stopping at a NUL."""
    chunks: list[bytes] = []
    total = 0
    while total <= MAX_FILE_BYTES:
        chunk = stream.read(1 << 20)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)
        total += len(chunk)
        if b"\x00" in chunk:  # binary: the parser names the place; no need to read on
            return b"".join(chunks)
    raise BvhSyntaxError(f"more than the limit of {MAX_FILE_BYTES >> 30} GiB for a BVH file (read from a pipe)", name)


MAX_INDENT = 32  # tabs: deeper joints are written at this indentation (the braces carry the tree)


def format_bvh(motion: Motion) -> str:
    """The BVH text of ``motion``: canonical keywords, tab indents, shortest round-trip numbers."""
    skeleton = motion.skeleton
    out = ["HIERARCHY"]
    ends: dict[int, list[EndSite]] = {}
    for end in skeleton.end_sites:
        ends.setdefault(end.parent, []).append(end)
    # Depth-first with an explicit stack (no recursion limit on deep skeletons). An item is a joint to open, or
    # (joint, depth) to close after its children: End Sites, then the brace.
    stack = [(int(root), 0, "open") for root in np.flatnonzero(skeleton.parents < 0)][::-1]
    while stack:
        joint, depth, action = stack.pop()
        indent = "\t" * min(depth, MAX_INDENT)
        if action == "close":
            for end in ends.get(joint, []):
                out += [
                    f"{indent}\tEnd Site",
                    f"{indent}\t{{",
                    f"{indent}\t\tOFFSET {_numbers(end.offset)}",
                    f"{indent}\t}}",
                ]
            out.append(indent + "}")
            continue
        keyword = "ROOT" if skeleton.parents[joint] < 0 else "JOINT"
        out += [
            f"{indent}{keyword} {skeleton.joint_names[joint]}",
            indent + "{",
            f"{indent}\tOFFSET {_numbers(skeleton.offsets[joint])}",
        ]
        if skeleton.channels[joint]:
            out.append(f"{indent}\tCHANNELS {len(skeleton.channels[joint])} {' '.join(skeleton.channels[joint])}")
        stack.append((joint, depth, "close"))
        stack += [(child, depth + 1, "open") for child in reversed(skeleton.children(joint))]
    out += ["MOTION", f"Frames: {motion.frame_count}", f"Frame Time: {_number(motion.frame_time)}"]
    header = "\n".join(out) + "\n"
    values = motion.channel_values
    if values.shape[1] == 0:
        return header + "\n" * motion.frame_count
    row = " ".join(["%r"] * values.shape[1]) + "\n"
    return header + (row * len(values)) % tuple(values.ravel().tolist())


def _number(value: float) -> str:
    return repr(float(value))


def _numbers(values) -> str:
    return " ".join(_number(v) for v in values)


def write_bvh(motion: Motion, path: str | Path) -> None:
    """Write ``motion`` to ``path`` atomically (temp file, then rename); ``"-"`` writes to stdout.

    Only what mocapshape reads back is written: a motion with a value that is not finite or beyond 1e9 in magnitude,
    or a frame time outside 1e-6 to 10 s (as an operation on data near those bounds can make), is refused
    (MotionDataError, exit 65) and nothing is written.
    """
    problem = _unwritable(motion)
    if problem:
        raise MotionDataError(f"{'stdout' if str(path) == '-' else path}: cannot write the result: {problem}")
    atomic_write(path, format_bvh(motion))


def _unwritable(motion: Motion) -> str | None:
    for name in motion.skeleton.joint_names:
        problem = name_problem(name)
        if problem:
            return f"joint name {name!r}: {problem}"
    names = motion.skeleton.joint_names
    if len(set(names)) != len(names):
        return f"joint names appear twice: {listed(sorted({n for n in names if names.count(n) > 1}))}"
    values = motion.channel_values
    bad = np.flatnonzero(~np.all(np.abs(values) <= MAX_VALUE, axis=1))
    if len(bad):
        column = int(np.flatnonzero(~(np.abs(values[bad[0]]) <= MAX_VALUE))[0])
        return (
            f"value {float(values[bad[0], column])!r} in channel {column + 1} of frame {bad[0]} is not a finite "
            f"number of at most {MAX_VALUE:g} in magnitude"
        )
    if not MIN_FRAME_TIME <= motion.frame_time <= MAX_FRAME_TIME:
        return f"frame time {motion.frame_time!r} s is outside {MIN_FRAME_TIME:g} to {MAX_FRAME_TIME:g} s"
    return None


def as_motion(motion_or_path: Motion | str | Path) -> Motion:
    """A :class:`Motion` as given, or read from a BVH path (its warnings go to Python's warnings)."""
    if isinstance(motion_or_path, Motion):
        return motion_or_path
    if isinstance(motion_or_path, (str, Path)):
        return read_bvh(motion_or_path)
    raise ArgumentError(f"expected a Motion or a BVH path, got {type(motion_or_path).__name__}")
