"""Writing output files safely: atomically (temporary file, then rename), never over an input unless asked.

Public names: atomic_write, check_outputs, REPORT_VERSION.
"""

import os
import sys
import tempfile
from collections.abc import Iterable
from pathlib import Path

from .errors import OutputError

REPORT_VERSION = 2  # of every JSON report mocapshape writes (2: one elastic distance per pair, analysis settings)


def atomic_write(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename; ``"-"`` means stdout.

    A failure leaves any existing file at ``path`` untouched and no partial file behind.
    """
    if str(path) == "-":
        if isinstance(data, bytes):
            sys.stdout.buffer.write(data)
        else:
            sys.stdout.write(data)
        sys.stdout.flush()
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
        raise OutputError(f"{path}: cannot write ({error.strerror})") from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_outputs(outputs: Iterable[str | Path | None], inputs: Iterable[str | Path], *, force: bool = False) -> None:
    """Before any work: refuse outputs whose folder does not exist, and outputs over an input unless ``force``."""
    resolved_inputs = {Path(p).resolve() for p in inputs if str(p) != "-"}
    for output in outputs:
        if output is None or str(output) == "-":
            continue
        folder = Path(output).parent
        if not folder.is_dir():
            raise OutputError(f"{output}: cannot write, folder {folder} does not exist")
        if Path(output).is_dir():
            raise OutputError(f"{output}: is a folder, not a file name")
        if Path(output).resolve() in resolved_inputs and not force:
            raise OutputError(f"{output}: would overwrite an input file; choose another output or pass --force")
