"""The sha256 of a pretrained weights file, which checkpoints record to name the weights they expect."""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache


@lru_cache(maxsize=8)
def _sha256(path: str, size: int, mtime: float) -> str:
    digest = hashlib.sha256()
    with open(path, 'rb') as f:
        for block in iter(lambda: f.read(1 << 20), b''):
            digest.update(block)
    return digest.hexdigest()


def file_sha256(path: str | os.PathLike) -> str:
    """Hex sha256 of a file; cached per (path, size, mtime), since every checkpoint save and load asks."""
    stat = os.stat(path)
    return _sha256(str(path), stat.st_size, stat.st_mtime)
