"""An on-disk cache of prepared SRVs, keyed by file content, frame range, metric and package version.

A cache entry is a disposable copy: one that cannot be read, was written for another key, or holds arrays of the
wrong type, shape or non-finite values is recomputed and replaced (with a warning), never used.

Public names: SrvCache.
"""

import contextlib
import hashlib
import json
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..io.output import check_cache_folder


class SrvCache:
    """SRVs and heading anchors stored as ``<key>.npz`` in ``folder``; the key hashes all they depend on."""

    def __init__(
        self, folder: str | Path, metric_json: str, version: str, frame_range: tuple | None, diagonal: np.ndarray
    ):
        self.folder = Path(folder)
        check_cache_folder(folder)
        self.dimension = len(diagonal)
        self.salt = json.dumps(
            [metric_json, version, list(frame_range) if frame_range else None, diagonal.tolist()]
        ).encode()

    def path_for(self, data: bytes) -> Path:
        """The cache file of a BVH input identified by ``data`` (its content, or the sha256 digest of its content, as
        the batch passes: :func:`~mocapshape.io.bvh.read_many`)."""
        digest = hashlib.sha256(data)
        digest.update(self.salt)
        return self.folder / f"{digest.hexdigest()[:32]}.npz"

    def load(self, data: bytes, warnings: list[str] | None = None) -> tuple[np.ndarray, np.ndarray] | None:
        """The cached (SRV, anchors) of a file with content ``data``, or None (not cached, or a bad entry: then a
        warning naming it is appended to ``warnings``)."""
        cached = self.path_for(data)
        if not cached.is_file():
            return None
        problem: str | None
        try:
            with np.load(cached, allow_pickle=False) as stored:
                key, q, anchors = str(stored["key"]), stored["q"], stored["anchors"]
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as error:  # damaged
            problem = f"cannot be read ({type(error).__name__})"
        else:
            problem = _entry_problem(key, cached.stem, q, anchors, self.dimension)
            if problem is None:
                return q, anchors
        if warnings is not None:
            warnings.append(f"{cached}: cache entry {problem}; recomputed")
        return None

    def store(self, data: bytes, q: np.ndarray, anchors: np.ndarray) -> None:
        """Cache ``q`` and ``anchors`` for a file with content ``data`` (atomically: temporary file, rename)."""
        cached = self.path_for(data)
        temporary = cached.with_suffix(f".{os.getpid()}.tmp.npz")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            with open(temporary, "wb") as stream:
                np.savez(stream, key=np.array(cached.stem), q=q, anchors=anchors)
            os.replace(temporary, cached)
        except OSError as error:
            raise OutputError(f"{self.folder}: cannot write the cache ({error.strerror or error})") from None
        finally:
            with contextlib.suppress(OSError):  # nothing was made where the folder cannot be
                temporary.unlink(missing_ok=True)


def _entry_problem(key: str, expected: str, q: np.ndarray, anchors: np.ndarray, dimension: int) -> str | None:
    """What is wrong with a loaded cache entry, or None."""
    if key != expected:
        return "was written for another file or settings"
    for name, array, width in (("SRV", q, dimension), ("anchors", anchors, 3)):
        if array.dtype != np.float64 or array.ndim != 2 or array.shape[1] != width or len(array) < 1:
            return f"holds {name} of type {array.dtype} and shape {array.shape}, expected (n, {width}) float64"
        if not np.all(np.isfinite(array)):
            return f"holds non-finite {name} values"
    return None
