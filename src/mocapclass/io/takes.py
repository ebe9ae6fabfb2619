"""Takes as the user names them: a motion file, its annotation file, ``FILE:START-END``, or a folder.

The last reading stage: it turns a name into a :class:`Take` (the scene, its joint mapping and the
frames asked for) and computes nothing. How a file is read is passed down as one
:class:`~mocapclass.io.reading.Reading`, never set globally, so worker processes read as the caller asked.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from .annotation import ANNOTATION_SUFFIX, read_annotation
from ..body.canonical import JointMapping, map_joints
from ..errors import MocapFormatError
from .reading import AS_THEY_ARE, Reading, split_member
from .formats import TAKE_EXTENSIONS, load_scene, takes_in
from ..body.scene import Scene

_RANGE = re.compile(r"^(?P<path>.+):(?P<first>\d+)-(?P<last>\d+)$")


@dataclass
class Take:
    """A take read from a file: its scene, its joint mapping, and the source frames asked for
    (``frame_range`` = (first, last), inclusive; None for all)."""

    spec: str  # as the user gave it
    scene: Scene
    mapping: JointMapping
    frame_range: tuple[int, int] | None = None

    @property
    def path(self) -> str:
        return parse_take_spec(self.spec)[0]


def parse_take_spec(spec: str | os.PathLike) -> tuple[str, tuple[int, int] | None]:
    """``take.bvh`` -> (path, None); ``take.bvh:120-480`` -> (path, (120, 480)), frames inclusive.
    A file whose name really ends in ``:A-B`` is that file."""
    spec = os.fspath(spec)
    match = _RANGE.match(spec)
    if match and not os.path.exists(spec):
        first, last = int(match["first"]), int(match["last"])
        if last < first:
            raise MocapFormatError(match["path"], None, f"frame range {first}-{last} ends before it starts")
        return match["path"], (first, last)
    return spec, None


def read_take(path: str | os.PathLike, reading: Reading = AS_THEY_ARE) -> tuple[Scene, JointMapping]:
    """A take and its joint mapping, from a motion file (automatic mapping) or an annotation file
    (the user's mapping, and its up axis where it gives one), read as ``reading`` says
    (:class:`~mocapclass.io.reading.Reading`; its ``up`` over every other)."""
    path = os.fspath(path)
    if not path.lower().endswith(ANNOTATION_SUFFIX):
        scene = load_scene(path, reading)
        return scene, map_joints(scene, up=reading.up)
    annotation = read_annotation(path)
    if not os.path.exists(split_member(annotation.source_path)[0]):
        raise MocapFormatError(path, None, f"the take it describes is missing: {annotation.source_path}")
    scene = load_scene(annotation.source_path, reading)
    named = set(annotation.joints.values()) | {n for names in annotation.centres.values() for n in names}
    missing = sorted(n for n in named if n not in scene.skeleton.names)
    if missing:
        raise MocapFormatError(path, None, f"annotated joints not in {annotation.source_path}: {', '.join(missing)}")
    joints = dict(annotation.joints)
    if annotation.centres:
        scene = with_centres(scene, annotation.centres)
        joints.update({unified: centre_name(names) for unified, names in annotation.centres.items()})
    auto = map_joints(scene, up=reading.up or annotation.up_axis)
    return scene, JointMapping(
        joints=joints,
        unmapped=[n for n in scene.skeleton.names if n not in named and n not in joints.values()],
        methods={c: "annotation" for c in annotation.joints},
        up_axis=auto.up_axis or annotated_up(scene, joints),
    )


def annotated_up(scene: Scene, joints: dict[str, str]) -> str | None:
    """The up axis the annotated head and feet give (the head above the feet over the take), where
    the tree alone told none (a marker file's markers under one root); None without them."""
    feet = [joints[c] for c in ("left_foot", "right_foot") if c in joints]
    if "head" not in joints or not feet:
        return None
    from ..body.kinematics import axis_label, forward_kinematics, up_axis
    names = scene.skeleton.names
    positions = forward_kinematics(scene.skeleton, scene.motion)
    return axis_label(*up_axis(positions, [names.index(joints["head"])], [names.index(f) for f in feet]))


def centre_name(names: list[str]) -> str:
    return "centre of " + "+".join(names)


def with_centres(scene: Scene, centres: dict[str, list[str]]) -> Scene:
    """``scene`` with one more root joint for each group of joints in ``centres``' values, at their
    centre in every frame (position channels only): a joint an annotation makes of several markers."""
    from dataclasses import replace
    import numpy as np
    from ..body.kinematics import forward_kinematics
    from ..body.scene import POSITION_CHANNELS, Skeleton
    skeleton = scene.skeleton
    positions = forward_kinematics(skeleton, scene.motion)
    groups = list(centres.values())
    columns = [positions[:, [skeleton.index(n) for n in names]].mean(axis=1) for names in groups]
    grown = Skeleton(skeleton.names + [centre_name(names) for names in groups],
                     np.concatenate([skeleton.parents, np.full(len(groups), -1)]),
                     np.concatenate([skeleton.offsets, [c[0] if len(c) else np.zeros(3) for c in columns]]),
                     skeleton.channels + [POSITION_CHANNELS] * len(groups),
                     skeleton.end_site_parents, skeleton.end_site_offsets)
    values = np.concatenate([scene.motion.values, *columns], axis=1)
    return replace(scene, skeleton=grown, motion=replace(scene.motion, values=values))


def load_take(spec: str | os.PathLike, reading: Reading = AS_THEY_ARE) -> Take:
    """Read a take given as a motion file, an annotation file, or ``FILE:START-END``, as ``reading``
    says (:class:`~mocapclass.io.reading.Reading`)."""
    if not isinstance(spec, (str, os.PathLike)):
        raise TypeError(f"spec: a path or 'FILE:START-END', got {type(spec).__name__}")
    spec = os.fspath(spec)
    path, frame_range = parse_take_spec(spec)
    scene, mapping = read_take(path, reading)
    return Take(spec, scene, mapping, frame_range)


def collect_takes(paths: list[str | os.PathLike], recursive: bool = False, annotations: bool = True) -> list[str]:
    """Take specs from files and folders, in the order given: a folder gives the takes in it
    (``recursive``: and in its subfolders).

    In a folder, every motion file is taken (each take of a file that holds several, as
    ``FILE#NAME``); where ``FILE.xml`` (its annotation) lies beside it, the annotation is used
    instead (unless not ``annotations``), so the user's joint mapping applies.
    """
    out = []
    for path in map(os.fspath, paths):
        if not os.path.isdir(path):
            out.append(path)
            continue
        for folder, subfolders, files in os.walk(path):
            subfolders.sort()
            if not recursive:
                subfolders.clear()
            for name in sorted(files):
                if os.path.splitext(name)[1].lower() in TAKE_EXTENSIONS:
                    for take in takes_in(os.path.join(folder, name)):
                        annotation = take + ".xml"
                        out.append(annotation if annotations and os.path.exists(annotation) else take)
    return out
