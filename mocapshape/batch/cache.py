"""An on-disk cache of prepared SRVs, keyed by file content, frame range, metric and package version.

Public names: SrvCache.
"""

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from ..errors import OutputError


class SrvCache:
    """SRVs and heading anchors stored as ``<key>.npz`` in ``folder``; the key hashes all they depend on."""

    def __init__(
        self, folder: str | Path, metric_json: str, version: str, frame_range: tuple | None, diagonal: np.ndarray
    ):
        self.folder = Path(folder)
        self.salt = json.dumps(
            [metric_json, version, list(frame_range) if frame_range else None, diagonal.tolist()]
        ).encode()

    def path_for(self, data: bytes) -> Path:
        """The cache file of a BVH file with content ``data``."""
        digest = hashlib.sha256(data)
        digest.update(self.salt)
        return self.folder / f"{digest.hexdigest()[:32]}.npz"

    def load(self, data: bytes) -> tuple[np.ndarray, np.ndarray] | None:
        """The cached (SRV, anchors) of a file with content ``data``, or None."""
        cached = self.path_for(data)
        if not cached.is_file():
            return None
        with np.load(cached) as stored:
            return stored["q"], stored["anchors"]

    def store(self, data: bytes, q: np.ndarray, anchors: np.ndarray) -> None:
        """Cache ``q`` and ``anchors`` for a file with content ``data`` (atomically: temporary file, rename)."""
        cached = self.path_for(data)
        temporary = cached.with_suffix(f".{os.getpid()}.tmp.npz")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            with open(temporary, "wb") as stream:
                np.savez(stream, q=q, anchors=anchors)
            os.replace(temporary, cached)
        except OSError as error:
            raise OutputError(f"{self.folder}: cannot write the cache ({error.strerror})") from None
