"""Readers and writers, one module per file format; all produce :class:`mocapclass.scene.Scene`."""

from __future__ import annotations

import os

from ..errors import MocapFormatError
from ..scene import Scene
from .bvh import read_bvh, write_bvh

READERS = {".bvh": read_bvh}


def load_scene(path: str | os.PathLike) -> Scene:
    """Read any supported motion file, choosing the reader by extension."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    reader = READERS.get(ext)
    if reader is None:
        known = ", ".join(sorted(READERS))
        raise MocapFormatError(path, None, f"unsupported file type {ext or '(none)'!r} (supported: {known})")
    return reader(path)


__all__ = ["load_scene", "read_bvh", "write_bvh", "READERS"]
