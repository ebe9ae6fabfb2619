"""Acclaim ASF/AMC reader (the CMU database's own format): a skeleton file and a motion file.

The ``.asf`` gives each bone a direction and length in the rest pose (world axes), a local axis
frame ``C`` (Euler angles in the order its ``axis`` line names) and the rotations it may have
(``dof``); ``:hierarchy`` says which bone hangs from which. The ``.amc`` lists per frame each
bone's dof values. A bone's rotation relative to its parent is ``C M C^-1``, where ``M`` applies the
dofs in their listed order about the world axes. That is written into the scene model as a joint at
the bone's start with ``Z Y X`` Euler channels (the CMU database's BVH conversions use the same
layout), its offset the parent bone's direction times its length; bones without dofs are fixed
joints, and a bone with no children ends in an End Site. Units are the file's (the CMU's are
``length 0.45``: inches over 0.45).

An AMC file holds no frame rate; takes are read at :data:`AMC_FRAME_RATE_HZ`, the CMU database's.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np

from ...errors import MocapFormatError
from ...body.scene import Motion, Scene, Skeleton
from .bvh_hierarchy import Repairs, decode_text

AMC_FRAME_RATE_HZ = 120.0
_ROTATION_DOFS = ("rx", "ry", "rz")
_ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")
_BONE_CHANNELS = ("Zrotation", "Yrotation", "Xrotation")


if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation


def _rotation():
    """scipy's Rotation, imported where an ASF or AMC file is read (0.05 s a process)."""
    from scipy.spatial.transform import Rotation
    return Rotation


@dataclass
class _Bone:
    name: str
    line: int
    direction: np.ndarray = field(default_factory=lambda: np.zeros(3))
    length: float = 0.0
    axis: Rotation = field(default_factory=lambda: _rotation().identity())
    dofs: tuple[str, ...] = ()


@dataclass
class AsfSkeleton:
    """What an ``.asf`` file says: root layout, bones (by name) and the hierarchy (parent -> children)."""

    path: str
    root_order: tuple[str, ...]
    root_position: np.ndarray
    root_axis: Rotation
    bones: dict[str, _Bone]
    children: dict[str, list[str]]
    degrees: bool


def _lines(path: str) -> list[tuple[int, list[str]]]:
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc.strerror or exc}") from None
    out = []
    for number, text in enumerate(decode_text(raw).splitlines(), start=1):
        tokens = text.split("#", 1)[0].split()
        if tokens:
            out.append((number, tokens))
    return out


def _numbers(path, line: int, tokens: list[str], count: int, what: str) -> np.ndarray:
    if len(tokens) < count:
        raise MocapFormatError(path, line, f"{what} needs {count} numbers, found {len(tokens)}")
    try:
        values = np.array([float(t) for t in tokens[:count]])
    except ValueError:
        raise MocapFormatError(path, line, f"non-numeric {what}: {' '.join(tokens[:count])!r}") from None
    if not np.isfinite(values).all() or (np.abs(values) > 1e9).any():
        raise MocapFormatError(path, line, f"{what} is not a finite number up to 1e9: {' '.join(tokens[:count])!r}")
    return values


def _axis(path, line: int, tokens: list[str], degrees: bool, what: str) -> Rotation:
    angles = _numbers(path, line, tokens, 3, what)
    order = tokens[3].lower() if len(tokens) > 3 else "xyz"
    if sorted(order) != ["x", "y", "z"]:
        raise MocapFormatError(path, line, f"{what} order {tokens[3]!r} is not a permutation of XYZ")
    return _rotation().from_euler(order, angles, degrees=degrees)  # lower case: about the world axes


def read_asf(path: str | os.PathLike) -> AsfSkeleton:
    """Parse an Acclaim skeleton file; raise :class:`MocapFormatError` naming the line."""
    path = os.fspath(path)
    lines = _lines(path)
    if not lines:
        raise MocapFormatError(path, None, "empty file, expected an Acclaim skeleton (:version, :root, :bonedata)")
    section = None
    degrees = True
    root_order, root_position, root_axis = ("TX", "TY", "TZ", "RX", "RY", "RZ"), np.zeros(3), _rotation().identity()
    bones: dict[str, _Bone] = {}
    children: dict[str, list[str]] = {}
    bone: _Bone | None = None
    seen_root = seen_hierarchy = False
    root_axis_order, orientation = "XYZ", None
    for line, tokens in lines:
        key = tokens[0].lower()
        if key.startswith(":"):
            section = key
            if section == ":root":
                seen_root = True
            if section == ":hierarchy":
                seen_hierarchy = True
            continue
        if section == ":units":
            if key == "angle":
                if len(tokens) < 2 or tokens[1].lower() not in ("deg", "rad"):
                    raise MocapFormatError(path, line, "angle unit must be deg or rad")
                degrees = tokens[1].lower() == "deg"
        elif section == ":root":
            if key == "order":
                root_order = tuple(t.upper() for t in tokens[1:])
                if sorted(root_order) != sorted(("TX", "TY", "TZ", "RX", "RY", "RZ")):
                    raise MocapFormatError(path, line, f"root order must list TX TY TZ RX RY RZ, found "
                                           f"{' '.join(tokens[1:])!r}")
            elif key == "position":
                root_position = _numbers(path, line, tokens[1:], 3, "root position")
            elif key == "axis":
                root_axis_order = tokens[1] if len(tokens) > 1 else "XYZ"
            elif key == "orientation":
                orientation = (line, tokens[1:4])
        elif section == ":bonedata":
            if key == "begin":
                if bone is not None:
                    raise MocapFormatError(path, line, f"'begin' inside bone {bone.name!r} (line {bone.line})")
                bone = _Bone("", line)
            elif key == "end":
                if bone is None:
                    raise MocapFormatError(path, line, "'end' without 'begin'")
                if not bone.name:
                    raise MocapFormatError(path, bone.line, "bone without a name")
                if bone.name in bones or bone.name == "root":
                    raise MocapFormatError(path, bone.line, f"duplicate bone name {bone.name!r}")
                bones[bone.name] = bone
                bone = None
            elif bone is None:
                raise MocapFormatError(path, line, f"unexpected {tokens[0]!r} outside a bone's begin/end")
            elif key == "name":
                bone.name = " ".join(tokens[1:])
            elif key == "direction":
                direction = _numbers(path, line, tokens[1:], 3, "direction")
                norm = float(np.linalg.norm(direction))
                bone.direction = direction / norm if norm > 0 else direction
            elif key == "length":
                bone.length = float(_numbers(path, line, tokens[1:], 1, "length")[0])
            elif key == "axis":
                bone.axis = _axis(path, line, tokens[1:], degrees, "axis")
            elif key == "dof":
                dofs = tuple(t.lower() for t in tokens[1:])
                other = [d for d in dofs if d not in _ROTATION_DOFS]
                if other:
                    raise MocapFormatError(path, line, f"bone {bone.name!r}: dof {other[0]!r} is not read "
                                           "(only rotations rx, ry, rz)")
                bone.dofs = dofs
        elif section == ":hierarchy":
            if key in ("begin", "end"):
                continue
            parent = tokens[0]
            if parent != "root" and parent not in bones:
                raise MocapFormatError(path, line, f"hierarchy names unknown bone {parent!r}")
            for child in tokens[1:]:
                if child not in bones:
                    raise MocapFormatError(path, line, f"hierarchy names unknown bone {child!r}")
                children.setdefault(parent, []).append(child)
    if bone is not None:
        raise MocapFormatError(path, bone.line, f"bone {bone.name or '(unnamed)'!r} has no 'end'")
    if orientation is not None:
        root_axis = _axis(path, orientation[0], orientation[1] + [root_axis_order], degrees, "root orientation")
    if not seen_root or not bones:
        raise MocapFormatError(path, None, "not an Acclaim skeleton: no :root or no :bonedata bones")
    if not seen_hierarchy or "root" not in children:
        raise MocapFormatError(path, None, "no :hierarchy hanging bones from root")
    return AsfSkeleton(path, root_order, root_position, root_axis, bones, children, degrees)


def _tree_order(asf: AsfSkeleton) -> list[tuple[str, str | None]]:
    """(bone, parent) with every parent before its children; a bone reached twice is an error."""
    order, todo, seen = [], [("root", None)], set()
    while todo:  # depth first, children in the order listed: the order a BVH file writes joints in
        name, parent = todo.pop()
        if name in seen:
            raise MocapFormatError(asf.path, None, f"bone {name!r} has two parents in :hierarchy (or a cycle)")
        seen.add(name)
        order.append((name, parent))
        todo.extend((c, name) for c in reversed(asf.children.get(name, [])))
    return order


def skeleton_scene(asf: AsfSkeleton, amc_path: str, frames: dict[str, np.ndarray], frame_count: int,
                   degrees: bool, warnings: list[str] | None = None) -> Scene:
    """The scene of an AMC take's dof values (``frames[bone]``: (F, dofs); ``root``: (F, 6))."""
    order = _tree_order(asf)
    index = {name: j for j, (name, _) in enumerate(order)}
    names, parents, offsets, channels, columns = [], [], [], [], []
    end_parents, end_offsets = [], []
    for name, parent in order:
        names.append(name)
        parents.append(-1 if parent is None else index[parent])
        if name == "root":
            offsets.append(asf.root_position)
            channels.append(_ROOT_CHANNELS)
            values = frames.get("root", np.zeros((frame_count, 6)))
            at = {dof: values[:, k] for k, dof in enumerate(asf.root_order)}
            position = np.stack([at["TX"], at["TY"], at["TZ"]], axis=1) + asf.root_position
            motion = _rotation().from_euler("".join(d[1].lower() for d in asf.root_order if d[0] == "R"),
                                         np.stack([at[d] for d in asf.root_order if d[0] == "R"], axis=1),
                                         degrees=degrees)
            local = asf.root_axis * motion * asf.root_axis.inv()
            columns.append(np.hstack([position, local.as_euler("ZYX", degrees=True)]))
            continue
        bone = asf.bones[name]
        up = asf.bones.get(parent)
        offsets.append(np.zeros(3) if up is None else up.direction * up.length)
        if not bone.dofs:
            channels.append(())
        else:
            channels.append(_BONE_CHANNELS)
            values = frames.get(name, np.zeros((frame_count, len(bone.dofs))))
            motion = _rotation().from_euler("".join(d[1] for d in bone.dofs), values, degrees=degrees)
            local = bone.axis * motion * bone.axis.inv()
            columns.append(local.as_euler("ZYX", degrees=True).reshape(frame_count, 3))
        if not asf.children.get(name):
            end_parents.append(index[name])
            end_offsets.append(bone.direction * bone.length)
    skeleton = Skeleton(names, np.array(parents), np.array(offsets), channels, np.array(end_parents, dtype=int),
                        np.array(end_offsets).reshape(-1, 3))
    values = np.hstack(columns) if frame_count else np.zeros((0, skeleton.channel_count))
    return Scene(skeleton, Motion(1.0 / AMC_FRAME_RATE_HZ, values), amc_path, list(warnings or []))


def find_skeleton(amc_path: str) -> str:
    """The ``.asf`` of an ``.amc`` take: the one whose name is the longest prefix of the take's,
    ending where the take's name has an underscore (``SUBJECT.asf`` beside ``SUBJECT_TRIAL.amc``,
    CMU's naming, also when the subject's name holds underscores: ``SUBJECT_A.asf`` beside
    ``SUBJECT_A_trial_01.amc``), else the only ``.asf`` in its folder."""
    folder = os.path.dirname(os.path.abspath(amc_path))
    stem = os.path.basename(amc_path).rsplit(".", 1)[0]
    subject = stem.split("_", 1)[0]
    try:
        found = sorted(n for n in os.listdir(folder) if n.lower().endswith(".asf"))
    except OSError:
        found = []
    prefixes = [n for n in found if stem == n.rsplit(".", 1)[0] or stem.startswith(n.rsplit(".", 1)[0] + "_")]
    if prefixes:
        return os.path.join(os.path.dirname(amc_path), max(prefixes, key=len))
    if len(found) == 1:
        return os.path.join(os.path.dirname(amc_path), found[0])
    where = f"{len(found)} .asf files there, none named {subject}.asf" if found else "no .asf file beside it"
    raise MocapFormatError(amc_path, None, f"which skeleton? {where}; give one with --skeleton FILE.asf")


def read_amc(path: str | os.PathLike, strict: bool = False, skeleton: str | os.PathLike | None = None) -> Scene:
    """Read an ``.amc`` take with its ``.asf`` skeleton (``skeleton``, else :func:`find_skeleton`). Nothing is repaired in AMC yet, so ``strict`` changes nothing."""
    path = os.fspath(path)
    lines = _lines(path)
    asf_path = os.fspath(skeleton or find_skeleton(path))
    asf = read_asf(asf_path)
    repairs = Repairs(path, strict)
    degrees = asf.degrees
    dof_count = {name: len(b.dofs) for name, b in asf.bones.items()}
    dof_count["root"] = 6
    rows: dict[str, list[list[float]]] = {name: [] for name in dof_count}
    gaps: dict[str, int] = {}
    frame = 0
    for line, tokens in lines:
        key = tokens[0]
        if key.startswith(":"):
            if key.upper() == ":RADIANS":
                degrees = False
            elif key.upper() == ":DEGREES":
                degrees = True
            continue
        if len(tokens) == 1 and key.isascii() and key.isdigit():  # frame numbers, counted as they come
            frame += 1
            continue
        if frame == 0:
            raise MocapFormatError(path, line, f"{key!r} before the first frame number")
        if key not in dof_count:
            raise MocapFormatError(path, line, f"bone {key!r} is not in the skeleton {asf_path}")
        values = _numbers(path, line, tokens[1:], dof_count[key], f"bone {key!r}")
        if len(tokens) - 1 != dof_count[key]:
            raise MocapFormatError(path, line, f"bone {key!r} has {len(tokens) - 1} values, its dof list "
                                   f"{dof_count[key]}")
        target = rows[key]
        if len(target) >= frame:
            raise MocapFormatError(path, line, f"bone {key!r} twice in frame {frame}")
        if len(target) < frame - 1:
            gaps.setdefault(key, line)
        while len(target) < frame - 1:  # a bone left out of a frame keeps its previous values
            target.append(target[-1] if target else [0.0] * dof_count[key])
        target.append(list(values))
    if frame == 0:
        raise MocapFormatError(path, None, "no frames (an AMC take lists numbered frames of bone values)")
    frames = {}
    for name, values in rows.items():
        if values:
            if len(values) < frame:
                gaps.setdefault(name, None)
            while len(values) < frame:
                values.append(values[-1])
            frames[name] = np.array(values, dtype=float).reshape(frame, dof_count[name])
    if gaps:
        name, line = next(iter(gaps.items()))
        repairs.fix(line, f"{len(gaps)} bones missing from some frames (first {name!r}); they keep their previous "
                    "values", f"bone {name!r} is missing from a frame")
    return skeleton_scene(asf, path, frames, frame, degrees, repairs.done)


def read_asf_take(path: str | os.PathLike, strict: bool = False) -> Scene:
    """An ``.asf`` alone holds no motion: refuse it, pointing at the take."""
    path = os.fspath(path)
    read_asf(path)  # a broken skeleton is named as such
    raise MocapFormatError(path, None, "an .asf file is a skeleton only; give its .amc take (with --skeleton "
                           "if the .asf is not beside it)")
