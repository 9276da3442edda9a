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
    """SRVs stored as ``<key>.npy`` in ``folder``; the key hashes everything the SRV depends on."""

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
        return self.folder / f"{digest.hexdigest()[:32]}.npy"

    def load(self, data: bytes) -> np.ndarray | None:
        """The cached SRV of a file with content ``data``, or None."""
        cached = self.path_for(data)
        return np.load(cached) if cached.is_file() else None

    def store(self, data: bytes, q: np.ndarray) -> None:
        """Cache ``q`` for a file with content ``data`` (atomically: temporary file, then rename)."""
        cached = self.path_for(data)
        temporary = cached.with_suffix(f".{os.getpid()}.tmp.npy")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            np.save(temporary, q)
            os.replace(temporary, cached)
        except OSError as error:
            raise OutputError(f"{self.folder}: cannot write the cache ({error.strerror})") from None
