"""Readers and writers, one module per file format; all produce :class:`mocapclass.body.scene.Scene`."""

from __future__ import annotations

import os
import tempfile
import warnings
from contextlib import contextmanager
from dataclasses import replace

from ...errors import MocapFormatError, RepairWarning
from ...body.scene import Scene
from ..files import FILE_MODE
from ..reading import AS_THEY_ARE, MEMBER_EXTENSIONS, Reading, split_member
from .asf_amc import read_amc, read_asf_take
from .bvh import read_bvh, write_bvh
from .fbx import read_fbx
from .fbx_write import write_fbx
from .fbx_tree import read_tree, write_text
from .c3d import read_c3d
from .gltf import read_gltf, write_gltf
from .usd import read_usd, write_usd

READERS = {".bvh": read_bvh, ".fbx": read_fbx, ".amc": read_amc, ".asf": read_asf_take, ".gltf": read_gltf,
           ".glb": read_gltf, ".usd": read_usd, ".usda": read_usd, ".usdc": read_usd, ".usdz": read_usd,
           ".c3d": read_c3d}
# what a folder scan picks up (an .asf is a skeleton, not a take)
TAKE_EXTENSIONS = (".bvh", ".fbx", ".amc", ".gltf", ".glb", ".usd", ".usda", ".usdc", ".usdz", ".c3d")


def takes_in(path: str) -> list[str]:
    """The takes of a motion file found in a folder: the file, or ``FILE#NAME`` for each of the
    takes of a file that holds several (a glTF file's animations)."""
    if os.path.splitext(path)[1].lower() not in MEMBER_EXTENSIONS:
        return [path]
    try:
        contents = load_contents(path)
    except MocapFormatError:
        return [path]  # read, and refused, as the take it is
    return [path] if len(contents) < 2 else [f"{path}#{c['name']}" for c in contents]


def load_contents(path: str) -> list[dict]:
    """The takes a file holds (:attr:`~mocapclass.body.scene.Scene.contents`), without sampling any."""
    from . import gltf, usd
    return (usd if os.path.splitext(path)[1].lower().startswith(".usd") else gltf).contents_of(path)


def load_scene(path: str | os.PathLike, reading: Reading = AS_THEY_ARE) -> Scene:
    """Read any supported motion file, choosing the reader by extension, as ``reading`` says
    (:class:`~mocapclass.io.reading.Reading`).

    What the reader repaired is in ``Scene.warnings`` and is also issued as :class:`RepairWarning`
    (one per repair); ``reading.strict`` refuses such files instead.
    """
    path, member = split_member(os.fspath(path))
    ext = os.path.splitext(path)[1].lower()
    reader = READERS.get(ext)
    if reader is None:
        known = ", ".join(sorted(READERS))
        raise MocapFormatError(path, None, f"unsupported file type {ext or '(none)'!r} (supported: {known})")
    strict = reading.strict
    if reader is read_amc:
        scene = reader(path, strict=strict, skeleton=reading.skeleton)
    elif ext in MEMBER_EXTENSIONS:  # files of several takes, sampled at --fps, not retimed
        scene = reader(path, strict=strict, member=member, fps=reading.fps)
    else:
        scene = reader(path, strict=strict)
    for repair in scene.warnings:
        warnings.warn(RepairWarning(repair), stacklevel=2)
    if reading.fps is not None and ext not in MEMBER_EXTENSIONS:
        scene = replace(scene, motion=replace(scene.motion, frame_time_s=1.0 / reading.fps))
    return scene


WRITERS = {".bvh": write_bvh, ".fbx": write_fbx, ".gltf": write_gltf, ".glb": write_gltf, ".usd": write_usd,
           ".usda": write_usd, ".usdc": write_usd}


@contextmanager
def _replacing(target: str):
    """A temporary path beside ``target``, renamed over it when the block ends without an error
    (and removed when it does not): the target appears complete or not at all."""
    ext = os.path.splitext(target)[1].lower()
    if ext not in WRITERS:
        raise MocapFormatError(target, None, f"cannot write {ext or '(none)'!r} (writable: {', '.join(sorted(WRITERS))})")
    try:
        handle, temporary = tempfile.mkstemp(prefix=".write-", suffix=ext, dir=os.path.dirname(os.path.abspath(target)))
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, target) from None
    os.close(handle)
    try:
        yield temporary
        os.chmod(temporary, FILE_MODE)  # mkstemp made it 0600: the target gets the mode any new file would
        os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def write_take(scene: Scene, target: str | os.PathLike) -> None:
    """Write a scene as ``target``, the format by extension (BVH, or FBX as ASCII), complete or not at all."""
    target = os.fspath(target)
    with _replacing(target) as temporary:
        WRITERS[os.path.splitext(target)[1].lower()](scene, temporary)


def convert(source: str | os.PathLike, target: str | os.PathLike, reading: Reading = AS_THEY_ARE) -> None:
    """Write the take ``source`` as ``target``, formats by extension (BVH, FBX; FBX is written as
    ASCII). FBX to FBX keeps the whole node tree; otherwise the skeleton and motion are converted
    (``source`` read as :func:`load_scene` would, as ``reading`` says).
    The target appears complete or not at all (written beside it, then renamed)."""
    source, target = os.fspath(source), os.fspath(target)
    with _replacing(target) as temporary:
        if target.lower().endswith(".fbx") and source.lower().endswith(".fbx"):
            tree, version = read_tree(source)
            write_text(tree, temporary, version)
        else:
            WRITERS[os.path.splitext(target)[1].lower()](load_scene(source, reading),
                                                         temporary)


def frames_of(scene: Scene, first: int, last: int) -> Scene:
    """The take's frames ``first..last`` (inclusive) as a take of their own."""
    if not 0 <= first <= last < scene.motion.frame_count:
        raise ValueError(f"frames {first}-{last} are not within the take's 0-{scene.motion.frame_count - 1}")
    return replace(scene, motion=replace(scene.motion, values=scene.motion.values[first:last + 1]), warnings=[])


__all__ = ["RepairWarning", "convert", "frames_of", "load_scene", "write_take", "read_amc", "TAKE_EXTENSIONS", "read_bvh", "write_bvh", "read_fbx", "write_fbx", "read_gltf", "write_gltf", "read_usd", "write_usd", "read_c3d", "READERS", "split_member", "takes_in"]
