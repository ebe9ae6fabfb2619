"""Scenes out as ASCII FBX 7.4 (:func:`write_fbx`): one ``LimbNode`` per joint with its offset as
``Lcl Translation`` and its channels as curves in its rotation order, each End Site a leaf
``LimbNode`` marked so (:data:`~mocapclass.io.formats.fbx.END_SITE`) that :func:`~mocapclass.io.formats.fbx.read_fbx`
reads it back as one; written as text by :func:`~mocapclass.io.formats.fbx_tree.write_text`.
"""

from __future__ import annotations

import os

import numpy as np

from ...body.scene import POSITION_CHANNELS, ROTATION_CHANNELS, Scene
from .fbx import END_SITE, ROTATION_ORDERS, TICKS_PER_SECOND, TIME_MODES
from .fbx_tree import FbxNode, write_text


def _p(name: str, kind: str, label: str, flags: str, *values) -> FbxNode:
    return FbxNode("P", [name, kind, label, flags, *values])


def scene_tree(scene: Scene) -> FbxNode:
    """An FBX node tree (7.4) of a scene: one LimbNode per joint, curves for its channels."""
    skeleton, motion = scene.skeleton, scene.motion
    rate = motion.frame_rate_hz
    root = FbxNode("")
    root.children.append(FbxNode("FBXHeaderExtension", [], [FbxNode("FBXHeaderVersion", [1003]),
                                                             FbxNode("FBXVersion", [7400])]))
    custom = next((mode for mode, fps in TIME_MODES.items() if abs(fps - rate) < 1e-9), 14)
    root.children.append(FbxNode("GlobalSettings", [], [FbxNode("Version", [1000]), FbxNode("Properties70", [], [
        _p("UpAxis", "int", "Integer", "", 1), _p("UpAxisSign", "int", "Integer", "", 1),
        _p("FrontAxis", "int", "Integer", "", 2), _p("FrontAxisSign", "int", "Integer", "", 1),
        _p("CoordAxis", "int", "Integer", "", 0), _p("CoordAxisSign", "int", "Integer", "", 1),
        _p("UnitScaleFactor", "double", "Number", "", 1.0), _p("TimeMode", "enum", "", "", custom),
        _p("CustomFrameRate", "double", "Number", "", float(rate)),
        _p("TimeSpanStart", "KTime", "Time", "", 0),
        _p("TimeSpanStop", "KTime", "Time", "", int(round((motion.frame_count - 1) * TICKS_PER_SECOND / rate)))])]))
    objects, connections = FbxNode("Objects"), FbxNode("Connections")
    ids = iter(range(1_000_000, 10**9))
    stack_id, layer_id = next(ids), next(ids)
    objects.children += [FbxNode("AnimationStack", [stack_id, "AnimStack::Take 001", ""]),
                         FbxNode("AnimationLayer", [layer_id, "AnimLayer::BaseLayer", ""])]
    connections.children.append(FbxNode("C", ["OO", layer_id, stack_id]))
    ticks = np.round(np.arange(motion.frame_count) * TICKS_PER_SECOND / rate).astype(np.int64)
    joint_ids = []
    for j, name in enumerate(skeleton.names):
        layout, start = skeleton.channels[j], skeleton.channel_starts[j]
        rotation_axes = "".join(c[0] for c in layout if c in ROTATION_CHANNELS)
        rotation_axes += "".join(a for a in "XYZ" if a not in rotation_axes)  # absent axes: angle 0
        fbx_order = rotation_axes[::-1]  # intrinsic Z X Y (BVH) = Y applied first (FBX)
        model_id = next(ids)
        joint_ids.append(model_id)
        props = [_p("RotationOrder", "enum", "", "", ROTATION_ORDERS.index(fbx_order)),
                 _p("Lcl Translation", "Lcl Translation", "", "A+", *map(float, skeleton.offsets[j])),
                 _p("Lcl Rotation", "Lcl Rotation", "", "A+", 0.0, 0.0, 0.0)]
        objects.children.append(FbxNode("Model", [model_id, f"Model::{name}", "LimbNode"],
                                        [FbxNode("Version", [232]), FbxNode("Properties70", [], props)]))
        parent = skeleton.parents[j]
        connections.children.append(FbxNode("C", ["OO", model_id, joint_ids[parent] if parent >= 0 else 0]))
        for prop, kinds in (("Lcl Translation", POSITION_CHANNELS), ("Lcl Rotation", ROTATION_CHANNELS)):
            present = [c for c in kinds if c in layout]
            if not present:
                continue
            node_id = next(ids)
            objects.children.append(FbxNode("AnimationCurveNode", [node_id, f"AnimCurveNode::{prop[4]}", ""]))
            connections.children += [FbxNode("C", ["OO", node_id, layer_id]),
                                     FbxNode("C", ["OP", node_id, model_id, prop])]
            for channel in present:
                curve_id = next(ids)
                keys = motion.values[:, start + layout.index(channel)].astype(float)
                objects.children.append(FbxNode("AnimationCurve", [curve_id, "AnimCurve::", ""], [
                    FbxNode("Default", [float(keys[0]) if len(keys) else 0.0]), FbxNode("KeyVer", [4008]),
                    FbxNode("KeyTime", [ticks]), FbxNode("KeyValueFloat", [keys]),
                    FbxNode("KeyAttrFlags", [np.array([0x04], dtype=np.int32)])]))
                connections.children.append(FbxNode("C", ["OP", curve_id, node_id, f"d|{channel[0]}"]))
    for parent, offset in zip(skeleton.end_site_parents, skeleton.end_site_offsets):
        model_id = next(ids)
        props = [_p("Lcl Translation", "Lcl Translation", "", "A+", *map(float, offset)),
                 _p(END_SITE, "bool", "", "U", 1)]
        objects.children.append(FbxNode("Model", [model_id, f"Model::{skeleton.names[parent]}_end", "LimbNode"],
                                        [FbxNode("Version", [232]), FbxNode("Properties70", [], props)]))
        connections.children.append(FbxNode("C", ["OO", model_id, joint_ids[parent]]))
    root.children += [objects, connections]
    return root


def write_fbx(scene: Scene, path: str | os.PathLike) -> None:
    """Write a scene as an ASCII FBX 7.4 file (:func:`scene_tree`)."""
    write_text(scene_tree(scene), path)
