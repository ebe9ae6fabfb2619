"""FBX 6.x (binary or ASCII) rewritten as the FBX 7 object model :func:`~.fbx.read_fbx` reads.

FBX 6 names objects (``Model::Hips``) where FBX 7 numbers them, keeps properties in
``Properties60`` (``Property: name, type, flags, values``), joins objects with ``Connect: "OO",
child, parent``, and stores animation per take: ``Takes/Take/Model/Channel "Transform"/Channel
"T"|"R"|"S"/Channel "X"|"Y"|"Z"`` with ``Default`` and a ``Key`` list of ``time, value, mode, ...``
where the mode (``C`` constant, ``L`` linear, ``U`` cubic) says how many tangent and weight fields
follow. :func:`as_fbx7` turns that into numbered ``Model`` objects with ``Properties70``, ``C``
connections, and ``AnimationCurveNode``/``AnimationCurve`` objects (key times and values, constant
keys flagged), so one reader serves both. Cubic tangents are dropped (curves are sampled linearly
between keys, as for FBX 7: exact for captures baked at every frame).

FBX 3.0-5.x (binary files say 3000 in their header, 5.x ones ``FBXVersion`` 5000/5800 in their
header extension) has no ``Objects`` section: each ``Model`` is a top-level node with a ``Type``
(none for a mesh), its rest transform as the defaults of its own ``Channel "Transform"``, and a
``Children`` list of names; the frame rate is the top-level ``Settings``' ``FrameRate`` (else 30).
:func:`legacy_as_fbx6` turns that into the 6.x layout; ``Takes`` are already the 6.x ones.
"""

from __future__ import annotations

import numpy as np

from ...errors import MocapFormatError
from .fbx_tree import FbxNode, object_name

CHANNELS = {"T": "Lcl Translation", "R": "Lcl Rotation", "S": "Lcl Scaling"}


def _key_name(value) -> str:
    """An object's name value in one spelling for binary (``Hips\\0\\x01Model``) and text (``Model::Hips``)."""
    cls, name = object_name(value)
    return f"{cls}::{name}"


def _properties70(node: FbxNode) -> FbxNode:
    block = FbxNode("Properties70")
    for p in node.find("Properties60").children if node.find("Properties60") is not None else []:
        if p.name == "Property" and len(p.values) >= 3 and isinstance(p.values[0], str):
            block.children.append(FbxNode("P", [p.values[0], p.values[1], "", p.values[2], *p.values[3:]]))
    return block


def _mode(value) -> str:
    if isinstance(value, str):
        return value[:1]
    if isinstance(value, (int, np.integer)) and 0 < value < 128:
        return chr(int(value))
    return "?"


def parse_keys(path: str, values: list, count: int, key_version: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """Key times (ticks), values and whether every key is constant, from a 6.x ``Key`` list."""
    times, out, constant = [], [], True
    i, n = 0, len(values)

    def take(k: int) -> list:
        nonlocal i
        if i + k > n:
            raise MocapFormatError(path, None, f"an animation channel's Key list ends inside key {len(times) + 1} "
                                   f"of {count}")
        part = values[i:i + k]
        i += k
        return part

    for _ in range(count):
        time, value, mode = take(3)
        if not isinstance(time, (int, float, np.integer, np.floating)) or not isinstance(
                value, (int, float, np.integer, np.floating)):
            raise MocapFormatError(path, None, f"an animation key's time or value is not a number: {time!r}, {value!r}")
        if not abs(time) < 2**62:  # KTime ticks: a key at inf or nan is no time
            raise MocapFormatError(path, None, f"an animation key's time is {time!r}")
        times.append(int(time))
        out.append(float(value))
        mode = _mode(mode)
        if mode == "C":
            if key_version >= 4004:
                take(1)
            continue
        constant = False
        if mode == "L":
            continue
        if mode != "U":
            raise MocapFormatError(path, None, f"unknown animation key mode {mode!r}")
        slope = _mode(take(1)[0])
        weights = 1
        if slope in ("s", "b"):
            take(2)
            weights = 0 if key_version == 4003 else 1
        elif slope == "a":
            weights = 0 if key_version <= 4004 else 1
        elif slope in ("p", "q"):
            take(2)
            weights = 1 if key_version <= 4004 else 2
        elif slope == "t":
            take(3)
            weights = 0
        elif slope == "d":
            take(1)
        else:
            raise MocapFormatError(path, None, f"unknown animation key slope mode {slope!r}")
        for _ in range(weights):
            weight = _mode(take(1)[0])
            if weight == "a":
                take(2)
            elif weight in ("l", "r"):
                take(1)
            elif weight not in ("n", "c"):
                raise MocapFormatError(path, None, f"unknown animation key weight mode {weight!r}")
    return np.array(times, dtype=np.int64), np.array(out, dtype=float), constant and bool(times)


def _number(node: FbxNode | None, default):
    if node is None or not node.values:
        return default
    value = node.values[0]
    return value if isinstance(value, (int, float, np.integer, np.floating)) else default


def _whole(path: str, node: FbxNode | None, default: int) -> int:
    """A count or version field as an int; one that is not a finite number of sane size is an error."""
    value = _number(node, default)
    if not abs(value) < 2**62:  # also false for nan
        raise MocapFormatError(path, None, f"{node.name} {value!r} is not a whole number")
    return int(value)


def file_version(path: str, root: FbxNode, version: int) -> int:
    """The FBX version a tree says it is: a binary header's 3000 also stands for 5.x files."""
    header = root.find("FBXHeaderExtension")
    stated = header.find("FBXVersion") if header is not None else None
    if version < 6000 and stated is not None and stated.values:
        return _whole(path, stated, version)
    return version


def _transform(model: FbxNode) -> FbxNode | None:
    """A model's ``Channel "Transform"`` (its T, R and S channels), in a take or, before 6.0, in itself."""
    return next((c for c in model.find_all("Channel") if c.values and c.values[0] == "Transform"), None)


def _channel_defaults(model: FbxNode) -> dict[str, list[float]]:
    transform = _transform(model)
    out: dict[str, list[float]] = {}
    for channel in transform.find_all("Channel") if transform is not None else []:
        prop = CHANNELS.get(channel.values[0] if channel.values else None)
        if prop is not None:
            axes = {a.values[0]: float(_number(a.find("Default"), 0.0)) for a in channel.find_all("Channel") if a.values}
            out[prop] = [axes.get(axis, 1.0 if prop == "Lcl Scaling" else 0.0) for axis in "XYZ"]
    return out


def legacy_as_fbx6(path: str, root: FbxNode) -> FbxNode:
    """The 6.x-shaped tree of an FBX 3.0-5.x file (see the module docstring)."""
    models = [m for m in root.find_all("Model") if m.values]
    raw = {object_name(m.values[0])[1]: m.values[0] for m in models}  # Children lists give bare names
    objects, connections = FbxNode("Objects"), FbxNode("Connections")
    children_of: dict[str, list[str]] = {}
    for model in models:
        if model.values[0] in children_of:  # a name written twice: the first model
            continue
        kind = model.find("Type")
        kind = str(kind.values[0]) if kind is not None and kind.values else (
            "Mesh" if model.find("Vertices") is not None else "")
        props = FbxNode("Properties60", [], [FbxNode("Property", [name, name, "A+", *values])
                                              for name, values in _channel_defaults(model).items()])
        objects.children.append(FbxNode("Model", [model.values[0], kind], [props]))
        listed = model.find("Children")
        children_of[model.values[0]] = [raw[object_name(c)[1]] for c in (listed.values if listed else [])
                                        if isinstance(c, str) and object_name(c)[1] in raw]
    parented = {c for kids in children_of.values() for c in kids}
    for parent, kids in children_of.items():
        connections.children += [FbxNode("Connect", ["OO", kid, parent]) for kid in kids]
        if parent not in parented:
            connections.children.append(FbxNode("Connect", ["OO", parent, "Model::Scene"]))
    if not objects.children:
        raise MocapFormatError(path, None, "no Model in this FBX 3.0-5.x file")
    out = FbxNode("", [], [objects, connections])
    settings = root.find("Settings")  # its FrameRate ("30") is read where 6.x keeps it, Version5/Settings
    if settings is not None:
        out.children.append(FbxNode("Version5", [], [settings]))
    if root.find("Takes") is not None:
        out.children.append(root.find("Takes"))
    return out


def as_fbx7(path: str, root: FbxNode, version: int) -> FbxNode:
    """The 7.x-shaped tree of a 6.x file (see the module docstring)."""
    objects = root.find("Objects")
    if objects is None:
        raise MocapFormatError(path, None, "no Objects section")
    ids: dict[str, int] = {"Model::Scene": 0}
    new_objects = FbxNode("Objects")
    out = FbxNode("", [], [new_objects, FbxNode("Connections")])
    settings = None
    for node in objects.children:
        if node.name == "GlobalSettings":
            settings = FbxNode("GlobalSettings", [], [_properties70(node)])
            continue
        if node.name != "Model" or not node.values:
            continue
        key = _key_name(node.values[0])
        if key in ids:
            continue
        ids[key] = len(ids)
        kind = node.values[1] if len(node.values) > 1 else ""
        new_objects.children.append(FbxNode("Model", [ids[key], node.values[0], kind], [_properties70(node)]))
    if settings is None:
        settings = FbxNode("GlobalSettings", [], [FbxNode("Properties70")])
    rate = root.find("Version5")
    rate = rate.find("Settings") if rate is not None else None
    rate = rate.find("FrameRate") if rate is not None else None
    props = settings.children[0].children
    if rate is not None and rate.values and not any(p.values[0] == "TimeMode" for p in props):
        try:
            props += [FbxNode("P", ["TimeMode", "enum", "", "", 14]),
                      FbxNode("P", ["CustomFrameRate", "double", "", "", float(rate.values[0])])]
        except (TypeError, ValueError):
            pass
    out.children.append(settings)

    connections = out.children[1]
    for c in root.find("Connections").children if root.find("Connections") is not None else []:
        if c.name == "Connect" and len(c.values) >= 3 and c.values[0] == "OO":
            child, parent = _key_name(c.values[1]), _key_name(c.values[2])
            if child in ids and parent in ids:
                connections.children.append(FbxNode("C", ["OO", ids[child], ids[parent]]))

    takes = root.find("Takes")
    chosen = None
    if takes is not None:
        current = takes.find("Current")
        name = current.values[0] if current is not None and current.values else None
        options = takes.find_all("Take")
        chosen = next((t for t in options if t.values and t.values[0] == name), options[0] if options else None)
    if chosen is None:
        return out
    span = chosen.find("LocalTime")
    if span is not None and len(span.values) >= 2:
        new_objects.children.append(FbxNode("AnimationStack", [len(ids) + 1, "AnimStack::take", ""], [
            FbxNode("Properties70", [], [FbxNode("P", ["LocalStart", "KTime", "Time", "", span.values[0]]),
                                         FbxNode("P", ["LocalStop", "KTime", "Time", "", span.values[1]])])]))
    next_id = len(ids) + 2
    for model in chosen.find_all("Model"):
        target = ids.get(_key_name(model.values[0])) if model.values else None
        transform = _transform(model)
        if target is None or transform is None:
            continue
        for channel in transform.find_all("Channel"):
            prop = CHANNELS.get(channel.values[0] if channel.values else None)
            if prop is None:
                continue
            curve_node = FbxNode("AnimationCurveNode", [next_id, "AnimCurveNode::" + channel.values[0], ""],
                                 [FbxNode("Properties70")])
            node_id, next_id = next_id, next_id + 1
            new_objects.children.append(curve_node)
            connections.children.append(FbxNode("C", ["OP", node_id, target, prop]))
            for axis in channel.find_all("Channel"):
                letter = axis.values[0] if axis.values else None
                if letter not in ("X", "Y", "Z"):
                    continue
                default = float(_number(axis.find("Default"), 0.0))
                curve_node.children[0].children.append(FbxNode("P", [f"d|{letter}", "Number", "", "A", default]))
                keys = axis.find("Key")
                count = _whole(path, axis.find("KeyCount"), 0)
                if keys is None or count <= 0:
                    continue
                key_version = _whole(path, axis.find("KeyVer"), 4005 if version >= 6000 else 4004 if version >= 5000
                                     else 4003)
                times, values, constant = parse_keys(path, list(keys.values), count, key_version)
                curve = FbxNode("AnimationCurve", [next_id, "AnimCurve::", ""], [
                    FbxNode("Default", [default]), FbxNode("KeyTime", [times]), FbxNode("KeyValueFloat", [values])])
                if constant:
                    curve.children.append(FbxNode("KeyAttrFlags", [np.full(1, 0x02, dtype=np.int32)]))
                new_objects.children.append(curve)
                connections.children.append(FbxNode("C", ["OP", next_id, node_id, f"d|{letter}"]))
                next_id += 1
    return out
