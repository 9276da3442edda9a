"""Writing output files safely: atomically (temporary file, then rename), never over an input unless asked, and
never replacing anything but a regular file.

An output path that names a character device (``/dev/null``, a terminal) or a FIFO, directly or through symbolic
links (``/dev/stdout``), is written in place, as a shell redirection would; a symbolic link to a file is followed
(the file is replaced, the link kept); a block device, a folder, a socket or a loop of links is refused (exit 73).

Public names: atomic_write, check_outputs, check_stream_target, check_cache_folder, same_file, json_text,
REPORT_VERSION.
"""

import errno
import json
import os
import stat
import sys
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..errors import ArgumentError, MotionDataError, OutputError
from .archives import split_member

REPORT_VERSION = 2  # of every JSON report mocapshape writes (2: one elastic distance per pair, analysis settings)


def atomic_write(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename; ``"-"`` means stdout.

    A failure leaves any existing file at ``path`` untouched and no partial file behind. A character device or a
    FIFO is written in place; a symbolic link to a file is followed; anything else that is not a regular file is
    refused (:func:`destination`).
    """
    if str(path) == "-":
        try:
            if isinstance(data, bytes):
                sys.stdout.buffer.write(data)
            else:
                sys.stdout.write(data)
            sys.stdout.flush()
        except BrokenPipeError:
            raise  # the reader went away: the command line ends quietly, as under ``head``
        except OSError as error:
            raise OutputError(f"stdout: cannot write ({error.strerror or error})") from None
        return
    streamed, target = destination(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    if streamed:
        try:
            with open(target, "wb") as stream:
                stream.write(payload)
        except OSError as error:
            raise OutputError(f"{path}: cannot write ({error.strerror or error})") from None
        return
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"{path}: cannot write, folder {folder} does not exist")
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as error:
        raise OutputError(f"{path}: cannot write ({error.strerror})") from None
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(payload)
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, target)
    except OSError as error:
        Path(temporary).unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write ({error.strerror or error})") from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def destination(path: str | Path) -> tuple[bool, Path]:
    """Where a write to ``path`` goes: ``(True, path)`` for an existing character device or FIFO (written in
    place), ``(False, file)`` for a regular file or a new name, through symbolic links (their target is written,
    the links kept). Raises OutputError (exit 73) for a folder, a block device, a socket or a loop of links."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise OutputError(f"{path}: cannot write, a loop of symbolic links") from None
        if error.errno == errno.ENOTDIR:
            raise OutputError(f"{path}: cannot write, a part of the path is a file, not a folder") from None
        raise OutputError(f"{path}: cannot write ({error.strerror or error})") from None
    if mode is not None:
        if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
            return True, Path(path)
        for test, what in ((stat.S_ISDIR, "a folder"), (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
            if test(mode):
                raise OutputError(f"{path}: is {what}, not a file name (outputs are files, character devices or FIFOs)")
        if not stat.S_ISREG(mode):
            raise OutputError(f"{path}: is not a regular file; only files, character devices and FIFOs are written")
    return False, Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)


def check_stream_target(path: str | Path, what: str) -> bool:
    """Check an output that is written as a stream (the pair log): whether it is a character device or FIFO
    (else a regular file or a new name in an existing folder); OutputError otherwise (``what`` names it)."""
    streamed, target = destination(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not streamed and not folder.is_dir():
        raise OutputError(f"{path}: cannot write the {what}, folder {folder} does not exist")
    return streamed


def check_cache_folder(path: str | Path) -> None:
    """Before any work: the cache folder ``path`` exists (or is created here) and takes files; OutputError (exit
    73) naming what is in the way otherwise (a file, a file above it, no permission)."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{path}: cannot keep the cache there, it is a file, not a folder") from None
    except NotADirectoryError:
        raise OutputError(f"{path}: cannot keep the cache there, a part of the path is a file") from None
    except OSError as error:
        raise OutputError(f"{path}: cannot create the cache folder ({error.strerror or error})") from None
    _probe_folder(path, folder, "cannot write the cache in folder")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether two paths name one file: the same path after resolving symbolic links, or one (device, inode)
    (hard links). Never raises (symbolic-link loops compare by their resolved text)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        first, second = os.stat(a), os.stat(b)
    except (OSError, ValueError):
        return False
    return (first.st_dev, first.st_ino) == (second.st_dev, second.st_ino)


def _container(path: str | Path) -> str | Path:
    """The file an input is read from: the archive of a member name ``archive::member``, else the path."""
    member = split_member(path) if not os.path.lexists(path) else None
    return member[0] if member is not None else path


def check_outputs(outputs: Iterable[str | Path | None], inputs: Iterable[str | Path], *, force: bool = False) -> None:
    """Before any work, refuse (OutputError, exit 73): an output whose folder does not exist or cannot be written
    in, an output that is a folder, a block device, a socket or a loop of links (:func:`destination`), an output
    that is another output (same path, symbolic or hard link; character devices such as ``/dev/null`` may be
    named twice), and an output that is an input (unless ``force``). Two outputs to stdout (``-``) are a usage
    error."""
    inputs = [_container(p) for p in inputs if p is not None and str(p) != "-"]
    checked: list[str | Path] = []
    to_stdout = 0
    probed: set[str] = set()
    for output in outputs:
        if output is None:
            continue
        if str(output) == "-":
            to_stdout += 1
            if to_stdout > 1:
                raise ArgumentError("two outputs would go to stdout ('-'); name a file for one of them")
            continue
        streamed, target = destination(output)
        folder = target.parent
        if not streamed and not folder.is_dir():
            raise OutputError(f"{output}: cannot write, folder {folder} does not exist")
        device = streamed and stat.S_ISCHR(os.stat(output).st_mode)
        for other in [] if device else checked:
            if same_file(output, other):
                same = "" if str(other) == str(output) else f" ({other})"
                raise OutputError(f"{output}: is also another output of this run{same}; give each output its own name")
        for source in inputs:
            if same_file(output, source) and not force:
                same = "" if str(source) == str(output) else f" ({source})"
                raise OutputError(
                    f"{output}: would overwrite an input file{same}; choose another output or pass --force"
                )
        if not streamed and os.path.realpath(folder) not in probed:
            _probe_folder(output, folder)
            probed.add(os.path.realpath(folder))
        checked.append(output)


def _probe_folder(output: str | Path, folder: Path, problem: str = "cannot write in folder") -> None:
    """Create and remove a temporary file in ``folder``: the only check that tells what the rename will meet."""
    try:
        handle, probe = tempfile.mkstemp(prefix=".mocapshape-probe.", dir=folder)
    except OSError as error:
        raise OutputError(f"{output}: {problem} {folder} ({error.strerror or error})") from None
    os.close(handle)
    Path(probe).unlink(missing_ok=True)


def json_text(document: Any, indent: int | None = 2) -> str:
    """``document`` as strict JSON text with a final newline: never NaN or Infinity (they are not JSON); a
    non-finite number is refused as bad data (MotionDataError, exit 65) rather than written."""
    try:
        return json.dumps(document, indent=indent, allow_nan=False) + "\n"
    except ValueError:
        raise MotionDataError(
            "the result holds a non-finite number (NaN or infinity), which JSON cannot carry; nothing was written"
        ) from None
