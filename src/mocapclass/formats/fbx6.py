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
"""

from __future__ import annotations

import numpy as np

from ..errors import MocapFormatError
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
        transform = next((c for c in model.find_all("Channel") if c.values and c.values[0] == "Transform"), None)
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
                count = int(_number(axis.find("KeyCount"), 0))
                if keys is None or count <= 0:
                    continue
                key_version = int(_number(axis.find("KeyVer"), 4005 if version >= 6000 else 4004))
                times, values, constant = parse_keys(path, list(keys.values), count, key_version)
                curve = FbxNode("AnimationCurve", [next_id, "AnimCurve::", ""], [
                    FbxNode("Default", [default]), FbxNode("KeyTime", [times]), FbxNode("KeyValueFloat", [values])])
                if constant:
                    curve.children.append(FbxNode("KeyAttrFlags", [np.full(1, 0x02, dtype=np.int32)]))
                new_objects.children.append(curve)
                connections.children.append(FbxNode("C", ["OP", next_id, node_id, f"d|{letter}"]))
                next_id += 1
    return out
