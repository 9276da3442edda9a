"""Writing output files safely: atomically (temporary file, then rename), never over an input unless asked.

Public names: atomic_write, check_outputs, same_file, json_text, REPORT_VERSION.
"""

import json
import os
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

    A failure leaves any existing file at ``path`` untouched and no partial file behind.
    """
    if str(path) == "-":
        try:
            if isinstance(data, bytes):
                sys.stdout.buffer.write(data)
            else:
                sys.stdout.write(data)
            sys.stdout.flush()
        except OSError as error:
            raise OutputError(f"stdout: cannot write ({error.strerror or error})") from None
        return
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"{path}: cannot write, folder {folder} does not exist")
    payload = data.encode("utf-8") if isinstance(data, str) else data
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
    in, an output that is a folder, an output that is another output (same path, symbolic or hard link), and an
    output that is an input (unless ``force``). Two outputs to stdout (``-``) are a usage error."""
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
        folder = Path(output).parent
        if not folder.is_dir():
            raise OutputError(f"{output}: cannot write, folder {folder} does not exist")
        if Path(output).is_dir():
            raise OutputError(f"{output}: is a folder, not a file name")
        for other in checked:
            if same_file(output, other):
                same = "" if str(other) == str(output) else f" ({other})"
                raise OutputError(f"{output}: is also another output of this run{same}; give each output its own name")
        for source in inputs:
            if same_file(output, source) and not force:
                same = "" if str(source) == str(output) else f" ({source})"
                raise OutputError(
                    f"{output}: would overwrite an input file{same}; choose another output or pass --force"
                )
        if os.path.realpath(folder) not in probed:
            _probe_folder(output, folder)
            probed.add(os.path.realpath(folder))
        checked.append(output)


def _probe_folder(output: str | Path, folder: Path) -> None:
    """Create and remove a temporary file in ``folder``: the only check that tells what the rename will meet."""
    try:
        handle, probe = tempfile.mkstemp(prefix=".mocapshape-probe.", dir=folder)
    except OSError as error:
        raise OutputError(f"{output}: cannot write in folder {folder} ({error.strerror or error})") from None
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
