"""Archives as inputs: ``.zip``, ``.tar``, ``.tar.gz``, ``.tar.xz``, ``.tar.bz2`` (and ``.tgz``, ``.txz``, ``.tbz2``)
libraries of BVH files, and single ``.bvh.gz`` files, read in memory with the standard library.

A member is named ``archive.zip::path/inside.bvh`` (:data:`SEPARATOR`), in reports as on the command line, and that
name is an input wherever a BVH path is. Only regular members whose names end in ``.bvh`` (any case) are BVH
members; folders, links and other files in an archive are passed over. Nothing is ever extracted to disk.

Bounds (README "Bounds and limits"), the same as for files and checked on what is actually read, never only on what
an archive declares:

- a member of at most :data:`~mocapshape.limits.MAX_FILE_BYTES` uncompressed (declared and counted);
- at most :data:`MAX_ARCHIVE_BYTES` uncompressed in one archive (declared, for a zip; counted as the stream is read,
  for a tar);
- a compression ratio of at most :data:`MAX_RATIO` beyond :data:`RATIO_FLOOR` bytes (deflate cannot exceed 1032:1;
  real BVH text compresses 3-10:1), per zip member and over a whole compressed tar or ``.bvh.gz``;
- zip entries whose data overlap (one compressed stream counted by many entries: the overlapping zip bomb) are
  refused, and so are member names that reach outside the archive (a ``..`` part, an absolute path, a drive) and
  BVH members named twice.

Each of these, like an archive that cannot be read (corrupt, truncated, not the format its suffix says), is a
:class:`~mocapshape.errors.MotionDataError` (exit 65) with one line naming the archive and, where there is one, the
member; a member that is not there is :class:`~mocapshape.errors.InputNotFoundError` (exit 66).

Public names: SEPARATOR, MAX_ARCHIVE_BYTES, MAX_RATIO, RATIO_FLOOR, archive_kind, is_library, split_member,
member_name, list_members, read_members, read_member, read_gzip.
"""

import bz2
import gzip
import io
import lzma
import os
import tarfile
import zipfile
import zlib
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import IO, Any, BinaryIO

from ..errors import InputNotFoundError, MotionDataError
from ..limits import MAX_FILE_BYTES

SEPARATOR = "::"
MAX_ARCHIVE_BYTES = 16 << 30  # uncompressed bytes in one archive
MAX_RATIO = 1000  # uncompressed / compressed, beyond RATIO_FLOOR bytes
RATIO_FLOOR = 16 << 20

_TAR_SUFFIXES = {
    ".tar": "",
    ".tar.gz": "gz",
    ".tgz": "gz",
    ".tar.xz": "xz",
    ".txz": "xz",
    ".tar.bz2": "bz2",
    ".tbz2": "bz2",
}
_OPENERS: dict[str, Any] = {"gz": gzip.open, "xz": lzma.open, "bz2": bz2.open}
_READ_ERRORS = (OSError, EOFError, zipfile.BadZipFile, tarfile.TarError, lzma.LZMAError, zlib.error, ValueError)


def archive_kind(path: str | Path) -> str | None:
    """By the name's suffix: ``"zip"``, ``"tar"`` (plain or compressed), ``"gzip"`` (a single ``.bvh.gz``), or None."""
    name = str(path).lower()
    if name.endswith(".zip"):
        return "zip"
    if any(name.endswith(suffix) for suffix in _TAR_SUFFIXES):
        return "tar"
    if name.endswith(".bvh.gz"):
        return "gzip"
    return None


def is_library(path: str | Path) -> bool:
    """Whether ``path`` names an archive of many members (a zip or a tar), by its suffix."""
    return archive_kind(path) in ("zip", "tar")


def split_member(name: str | Path) -> tuple[str, str] | None:
    """``(archive, member)`` of a member name ``archive::member`` whose archive part has an archive suffix, else
    None (a name is split at the first separator after which the rest is a member)."""
    text = str(name)
    start = text.find(SEPARATOR)
    while start >= 0:
        archive, member = text[:start], text[start + len(SEPARATOR) :]
        if is_library(archive) and member:
            return archive, member
        start = text.find(SEPARATOR, start + 1)
    return None


def member_name(archive: str | Path, member: str) -> str:
    """The name of ``member`` of ``archive`` in reports and as an input: ``archive::member``."""
    return f"{archive}{SEPARATOR}{member}"


def _tar_compression(path: str | Path) -> str:
    """ "" (plain tar), "gz", "xz" or "bz2", by the suffix."""
    name = str(path).lower()
    return (
        next(kind for suffix, kind in _TAR_SUFFIXES.items() if suffix != ".tar" and name.endswith(suffix))
        if not name.endswith(".tar")
        else ""
    )


def _safe_name(archive: str | Path, raw: str) -> str:
    """A member's name as reported (``./`` and repeated slashes dropped); refused when it reaches outside."""
    name = raw.replace("\\", "/")
    parts = [part for part in name.split("/") if part not in ("", ".")]
    if name.startswith("/") or ".." in parts or (parts and len(parts[0]) == 2 and parts[0][1] == ":"):
        raise MotionDataError(
            f"{archive}: member {raw!r} has a path outside the archive ('..', absolute or a drive); refused"
        )
    return "/".join(parts)


def _is_bvh(name: str) -> bool:
    return name.lower().endswith(".bvh")


def _open_zip(archive: str | Path) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(archive)
    except FileNotFoundError:
        raise InputNotFoundError(f"{archive}: no such file") from None
    except IsADirectoryError:
        raise InputNotFoundError(f"{archive}: is a directory, not an archive") from None
    except PermissionError as error:
        raise InputNotFoundError(f"{archive}: cannot read ({error.strerror})") from None
    except _READ_ERRORS as error:
        raise MotionDataError(f"{archive}: not a readable zip archive ({_reason(error)})") from None


def _reason(error: BaseException) -> str:
    text = str(error).strip().rstrip(".")
    return text or type(error).__name__


def _zip_members(archive: str | Path, book: zipfile.ZipFile) -> dict[str, zipfile.ZipInfo]:
    """The BVH members of an open zip by reported name, after the bomb and name checks of the whole archive."""
    infos = book.infolist()
    total = 0
    for info in infos:
        total += info.file_size
        if total > MAX_ARCHIVE_BYTES:
            raise MotionDataError(
                f"{archive}: declares more than {MAX_ARCHIVE_BYTES >> 30} GiB uncompressed; "
                "refused as a possible zip bomb"
            )
    ordered = sorted(infos, key=lambda info: info.header_offset)
    for info, following in zip(ordered, ordered[1:]):
        end = info.header_offset + 30 + len(info.filename.encode("utf-8", "replace")) + info.compress_size
        if end > following.header_offset:
            raise MotionDataError(
                f"{archive}: entries {info.filename!r} and {following.filename!r} overlap; "
                "refused as a possible zip bomb"
            )
    members: dict[str, zipfile.ZipInfo] = {}
    for info in infos:
        if info.is_dir():
            continue
        name = _safe_name(archive, info.filename)
        if not _is_bvh(name):
            continue
        if name in members:
            raise MotionDataError(f"{archive}: member {name!r} appears twice; refused")
        _check_declared(archive, name, info.file_size, info.compress_size)
        members[name] = info
    return members


def _check_declared(archive: str | Path, name: str, size: int, compressed: int | None) -> None:
    if size > MAX_FILE_BYTES:
        raise MotionDataError(
            f"{member_name(archive, name)}: {size:,} bytes uncompressed, more than the limit of "
            f"{MAX_FILE_BYTES >> 30} GiB for a BVH file"
        )
    if compressed is not None and size > RATIO_FLOOR and size > MAX_RATIO * max(compressed, 1):
        raise MotionDataError(
            f"{member_name(archive, name)}: {size:,} bytes from {compressed:,} compressed (more than {MAX_RATIO}:1); "
            "refused as a possible zip bomb"
        )


class _Counted(io.RawIOBase):
    """A decompressed stream that counts what it yields and stops past the archive's bounds."""

    def __init__(self, stream: Any, archive: str | Path, compressed: int | None):
        self.stream, self.archive, self.compressed, self.count = stream, archive, compressed, 0

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        data = self.stream.read(len(buffer))
        size = len(data)
        buffer[:size] = data
        self.count += size
        if self.count > MAX_ARCHIVE_BYTES:
            raise MotionDataError(
                f"{self.archive}: more than {MAX_ARCHIVE_BYTES >> 30} GiB uncompressed; refused as a possible bomb"
            )
        if self.compressed is not None and self.count > RATIO_FLOOR and self.count > MAX_RATIO * self.compressed:
            raise MotionDataError(
                f"{self.archive}: uncompresses more than {MAX_RATIO}:1 ({self.count:,} bytes from "
                f"{self.compressed:,}); refused as a possible bomb"
            )
        return size


def _open_input(path: str | Path, what: str) -> BinaryIO:
    """``path`` opened for reading; a missing or unreadable one is InputNotFoundError (the caller closes it)."""
    try:
        return open(path, "rb")  # handed to the caller, which closes it
    except FileNotFoundError:
        raise InputNotFoundError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputNotFoundError(f"{path}: is a directory, not {what}") from None
    except OSError as error:
        raise InputNotFoundError(f"{path}: cannot read ({error.strerror})") from None


def _tar_stream(archive: str | Path) -> tuple[tarfile.TarFile, BinaryIO]:
    """A tar archive opened as a stream (one pass, in order) through the counting reader, and its file."""
    raw = _open_input(archive, "an archive")
    compression = _tar_compression(archive)
    try:
        size = os.fstat(raw.fileno()).st_size
        inner: IO[bytes] = _OPENERS[compression](raw) if compression else raw
        counted = io.BufferedReader(_Counted(inner, archive, size if compression else None), 1 << 16)
        return tarfile.open(fileobj=counted, mode="r|"), raw
    except _READ_ERRORS as error:
        raw.close()
        raise MotionDataError(f"{archive}: not a readable tar archive ({_reason(error)})") from None


def _tar_walk(archive: str | Path, wanted: Collection[str] | None) -> Iterator[tuple[str, bytes | None]]:
    """One pass over a tar: each BVH member's reported name, with its bytes where ``wanted`` has it (all when None)."""
    book, raw = _tar_stream(archive)
    seen: set[str] = set()
    try:
        with raw, book:
            while True:
                try:
                    info = book.next()
                except _READ_ERRORS as error:
                    if isinstance(error, MotionDataError):
                        raise
                    raise MotionDataError(f"{archive}: not a readable tar archive ({_reason(error)})") from None
                if info is None:
                    return
                if not info.isfile():
                    continue
                name = _safe_name(archive, info.name)
                if not _is_bvh(name):
                    continue
                if name in seen:
                    raise MotionDataError(f"{archive}: member {name!r} appears twice; refused")
                seen.add(name)
                _check_declared(archive, name, info.size, None)
                if wanted is not None and name not in wanted:
                    yield name, None
                    continue
                try:
                    stream = book.extractfile(info)
                    data = stream.read(MAX_FILE_BYTES + 1) if stream is not None else b""
                except _READ_ERRORS as error:
                    if isinstance(error, MotionDataError):
                        raise
                    raise MotionDataError(
                        f"{member_name(archive, name)}: cannot be read from the archive ({_reason(error)})"
                    ) from None
                if len(data) != info.size:
                    raise MotionDataError(f"{member_name(archive, name)}: truncated in the archive")
                yield name, data
    except MotionDataError:
        raise
    except _READ_ERRORS as error:
        raise MotionDataError(f"{archive}: not a readable tar archive ({_reason(error)})") from None


def list_members(archive: str | Path) -> list[str]:
    """The BVH members of a zip or tar archive, sorted by name (the order a folder's files expand in).

    Reads a zip's directory, or a tar's headers (one pass through a compressed tar). Raises MotionDataError for an
    archive that cannot be read or breaks a bound, InputNotFoundError for one that is not there.
    """
    if archive_kind(archive) == "zip":
        with _open_zip(archive) as book:
            return sorted(_zip_members(archive, book))
    return sorted(name for name, _ in _tar_walk(archive, ()))


def read_members(archive: str | Path, members: Collection[str]) -> Iterator[tuple[str, bytes]]:
    """The bytes of the BVH ``members`` of ``archive`` that are there, one pass, in the archive's order.

    Members not in the archive are simply not yielded (the caller names them). Every bound of the module is
    checked; a zip member's CRC is checked as it is read.
    """
    wanted = set(members)
    if archive_kind(archive) == "zip":
        with _open_zip(archive) as book:
            found = _zip_members(archive, book)
            for name, info in sorted(found.items(), key=lambda item: item[1].header_offset):
                if name in wanted:
                    yield name, _read_zip_member(archive, name, book, info)
        return
    for name, data in _tar_walk(archive, wanted):
        if data is not None:
            yield name, data


def _read_zip_member(archive: str | Path, name: str, book: zipfile.ZipFile, info: zipfile.ZipInfo) -> bytes:
    try:
        with book.open(info) as stream:
            data = stream.read(info.file_size + 1)
    except _READ_ERRORS as error:
        raise MotionDataError(
            f"{member_name(archive, name)}: cannot be read from the archive ({_reason(error)})"
        ) from None
    if len(data) != info.file_size:
        raise MotionDataError(f"{member_name(archive, name)}: its size differs from what the archive declares")
    return data


def read_member(name: str | Path) -> bytes:
    """The bytes of one member ``archive::member`` (InputNotFoundError when the archive has no such BVH member)."""
    parts = split_member(name)
    if parts is None:
        raise InputNotFoundError(f"{name}: not a member name (archive{SEPARATOR}member)")
    archive, member = parts
    for _, data in read_members(archive, [member]):
        return data
    raise InputNotFoundError(f"{name}: no BVH member {member!r} in {archive}")


def read_gzip(path: str | Path) -> bytes:
    """The uncompressed bytes of a ``.bvh.gz`` file: at most MAX_FILE_BYTES, and at most MAX_RATIO times its size
    beyond RATIO_FLOOR (both counted as it is read, so a bomb stops early)."""
    chunks: list[bytes] = []
    with _open_input(path, "a BVH file") as raw:
        counted = _Counted(gzip.GzipFile(fileobj=raw), path, os.fstat(raw.fileno()).st_size)
        try:
            while chunk := counted.read(1 << 20):
                chunks.append(chunk)
                if counted.count > MAX_FILE_BYTES:
                    raise MotionDataError(
                        f"{path}: uncompresses to more than the limit of {MAX_FILE_BYTES >> 30} GiB for a BVH file"
                    )
        except MotionDataError:
            raise
        except _READ_ERRORS as error:
            raise MotionDataError(f"{path}: not a readable gzip file ({_reason(error)})") from None
    return b"".join(chunks)
