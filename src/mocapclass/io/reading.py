"""How motion files are read, one object every stage hands on: refuse files that bend their format
or read them with a warning, the Acclaim skeleton of ``.amc`` takes, a frame rate where the
file holds none or a wrong one, and the world's up axis where the motion cannot tell it."""

from __future__ import annotations

import os
from dataclasses import dataclass


@dataclass(frozen=True)
class Reading:
    """``strict``: refuse files that bend their format (else they are read with a
    :class:`~mocapclass.errors.RepairWarning`); ``skeleton``: the ``.asf`` of ``.amc`` takes
    (default: found beside each, :func:`~mocapclass.io.formats.asf_amc.find_skeleton`); ``fps``: the
    takes' frame rate where the file holds none or a wrong one (AMC holds none: read at 120 Hz);
    ``up``: the world's up axis of every take (``+Y``, ``-Z``, ...: where the motion cannot tell
    it, a take that lies or crawls), over the one found from the motion and an annotation's."""

    strict: bool = False
    skeleton: str | None = None
    fps: float | None = None
    up: str | None = None

    def __post_init__(self):
        if not isinstance(self.strict, bool):
            raise TypeError(f"strict: True or False, got {self.strict!r}")
        if self.skeleton is not None:
            if not isinstance(self.skeleton, (str, os.PathLike)):
                raise TypeError(f"skeleton: the path of an .asf file, got {type(self.skeleton).__name__}")
            object.__setattr__(self, "skeleton", os.fspath(self.skeleton))
        if self.fps is not None and not (isinstance(self.fps, (int, float)) and not isinstance(self.fps, bool)
                                         and 0 < self.fps <= 10000):
            raise ValueError(f"fps: a frame rate in (0, 10000], got {self.fps!r}")
        if self.up is not None:
            from ..body.canonical import parse_up
            object.__setattr__(self, "up", parse_up(self.up))


AS_THEY_ARE = Reading()

# files that hold several takes, one chosen as FILE#NAME (a glTF file's animations, a USD stage's
# skeletons), whose readers sample them at a rate (--fps) rather than retime them
MEMBER_EXTENSIONS = (".gltf", ".glb", ".usd", ".usda", ".usdc", ".usdz")


def split_member(path: str | os.PathLike) -> tuple[str, str | None]:
    """``walk.glb#Run`` -> (``walk.glb``, ``Run``): a take inside a file that holds several
    (:data:`MEMBER_EXTENSIONS`); any other path, or a file whose name really holds ``#``, -> (path, None)."""
    path = os.fspath(path)
    file, mark, member = path.rpartition("#")
    if mark and member and os.path.splitext(file)[1].lower() in MEMBER_EXTENSIONS and not os.path.exists(path):
        return file, member
    return path, None


def member_name(path: str | os.PathLike, stem: bool = False) -> str:
    """A take's file name for what is written of it (a description, a page): the file's name (its
    stem where ``stem``), and for a take inside a file that holds several its ``#NAME``, a USD
    prim path's ``/`` as ``_``: ``both.usda#_walk_Skeleton``."""
    file, member = split_member(path)
    name = os.path.splitext(os.path.basename(file))[0] if stem else os.path.basename(file)
    return name if member is None else f"{name}#{member.replace('/', '_')}"  # the default: files read with a warning for each repair, their own rates
