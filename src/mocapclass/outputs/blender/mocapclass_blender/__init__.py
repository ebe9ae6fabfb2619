"""mocapclass inside Blender: recognize the active armature's action, learn a class from marked ranges.

Blender's own Python lacks mocapclass's dependencies, so this add-on runs mocapclass's command line
(found on PATH, or the command set in the add-on's preferences) on the armature's evaluated motion,
sampled frame by frame and written as a BVH take of its bones' world positions, and reads back
what the command prints. It needs nothing inside Blender but this folder. Errors go to Blender's
report; the scene is changed only once the command has answered.

Written by ``mocapclass blender-addon OUT.zip``; install it in Preferences > Add-ons > Install.
"""

bl_info = {
    "name": "mocapclass",
    "author": "mocapclass",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "Dope Sheet / NLA editor > Sidebar > mocapclass",
    "description": "Find learned motion classes (walk, run, jump, ...) in the active action; learn classes from marked ranges",
    "category": "Animation",
}

import json
import os
import re
import shlex
import shutil
import subprocess
import tempfile

import bpy
import numpy as np
from bpy.props import StringProperty

try:  # the command of the mocapclass that wrote this add-on (mocapclass blender-addon)
    from .installed import COMMAND as INSTALLED
except ImportError:
    INSTALLED = None

CENTIMETRES = 100.0  # the take is written in centimetres of the scene's metres


class MocapclassError(Exception):
    """What an operator reports instead of doing anything."""


class MocapclassPreferences(bpy.types.AddonPreferences):
    bl_idname = __name__

    command: StringProperty(
        name="mocapclass command",
        description="The command that runs mocapclass (a path, or a command line such as "
                    "'/path/to/python -m mocapclass'); empty: 'mocapclass' found on PATH",
        default="")

    def draw(self, context):
        self.layout.prop(self, "command")


def command_line(context) -> list:
    addon = context.preferences.addons.get(__name__)
    given = addon.preferences.command.strip() if addon is not None else ""
    if given:
        return shlex.split(given)
    found = shutil.which("mocapclass")
    if found is not None:
        return [found]
    if INSTALLED and os.path.exists(INSTALLED[0]):  # the Python whose mocapclass wrote this add-on
        return list(INSTALLED)
    wrote = f" (this add-on was written by '{' '.join(INSTALLED)}', which is gone)" if INSTALLED else ""
    raise MocapclassError(f"mocapclass is not on PATH{wrote}: set the command that runs it in the add-on's "
                          "preferences, e.g. '/path/to/venv/bin/python -m mocapclass'")


def active_armature(context):
    obj = context.active_object
    if obj is None or obj.type != "ARMATURE":
        raise MocapclassError("select an armature (the active object is "
                              + ("none" if obj is None else f"{obj.name}, a {obj.type.lower()}") + ")")
    if obj.animation_data is None or obj.animation_data.action is None:
        raise MocapclassError(f"{obj.name} has no action to read")
    return obj


def take_bones(obj) -> tuple:
    """The bones the take holds: the deform bones where the rig marks some (a Rigify rig's DEF-
    bones), else all. Each one's parent is its nearest ancestor among them, or the deform twin of
    that ancestor (a Rigify DEF- bone hangs from ORG- and MCH- bones: ``ORG-spine``'s twin is
    ``DEF-spine``), so the deform bones keep the body's tree."""
    bones = list(obj.pose.bones)
    chosen = [b for b in bones if b.bone.use_deform] or bones
    if len(chosen) < len(bones) and len(chosen) < 2:
        chosen = bones
    index = {b.name: k for k, b in enumerate(chosen)}
    parents = []
    for b in chosen:
        up, found = b.parent, -1
        while up is not None and found < 0:
            twin = re.sub(r"^[A-Z]{2,4}[-_.]", "DEF-", up.name)
            for name in (up.name, twin):
                if name in index and name != b.name:
                    found = index[name]
                    break
            up = up.parent
        parents.append(found)
    # the tree of bones the twins make, its parents before its children
    order, seen = [], set()
    for k in range(len(chosen)):
        chain = []
        while k >= 0 and k not in seen:
            chain.append(k)
            seen.add(k)
            k = parents[k]
        order += reversed(chain)
    position = {k: i for i, k in enumerate(order)}
    return ([bones.index(chosen[k]) for k in order], [chosen[k].name for k in order],
            [position[parents[k]] if parents[k] >= 0 else -1 for k in order])


def evaluated_pose(context, obj, first: int, last: int) -> np.ndarray:
    """Every pose bone's armature-space matrix (frames, bones, 4, 4) over ``first..last``, as
    Blender evaluates the scene at each frame (constraints, drivers, NLA: any rig). The current
    frame is restored."""
    scene = context.scene
    count = len(obj.pose.bones)
    flat = np.empty(count * 16, dtype=np.float32)
    out = np.empty((last - first + 1, count, 4, 4))
    current = scene.frame_current
    try:
        for k, frame in enumerate(range(first, last + 1)):
            scene.frame_set(frame)
            obj.pose.bones.foreach_get("matrix", flat)
            out[k] = flat.reshape(count, 4, 4).transpose(0, 2, 1)  # column vectors
    finally:
        scene.frame_set(current)
    return out


def _rotation(mode: str, values: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotations of a pose bone's channel values in its ``rotation_mode``."""
    if mode == "QUATERNION":
        w, x, y, z = (values[:, k] / np.linalg.norm(values, axis=1) for k in range(4))
        return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                         np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                         np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)
    if mode == "AXIS_ANGLE":
        angle, axis = values[:, 0], values[:, 1:4] / np.maximum(np.linalg.norm(values[:, 1:4], axis=1, keepdims=True), 1e-12)
        return _rotation("QUATERNION", np.column_stack([np.cos(angle / 2), axis * np.sin(angle / 2)[:, None]]))
    out = np.broadcast_to(np.eye(3), (len(values), 3, 3)).copy()
    for axis in mode:  # Blender's XYZ: X first, then Y, then Z
        k = "XYZ".index(axis)
        c, s = np.cos(values[:, k]), np.sin(values[:, k])
        turn = np.broadcast_to(np.eye(3), (len(values), 3, 3)).copy()
        i, j = [(1, 2), (2, 0), (0, 1)][k]
        turn[:, i, i], turn[:, i, j], turn[:, j, i], turn[:, j, j] = c, -s, s, c
        out = turn @ out
    return out


def baked_pose(obj, first: int, last: int) -> np.ndarray | None:
    """The pose bones' armature-space matrices over ``first..last`` straight from the action's
    keys, where the action alone moves the rig and is keyed at every frame (what a capture
    imported from BVH, FBX or glTF is): no constraints, drivers or NLA strips, default bone
    inheritance. None where any of that does not hold: Blender must evaluate the scene."""
    data = obj.animation_data
    bones = obj.pose.bones
    playing = [t for t in data.nla_tracks if not t.mute] if data.use_nla else []  # a glTF import's stash is muted
    if (data.drivers or playing or any(b.constraints for b in bones)
            or any(not b.bone.use_inherit_rotation or b.bone.inherit_scale != "FULL" or not b.bone.use_local_location
                   for b in bones)):
        return None
    frames = np.arange(first, last + 1)
    channels = {}
    for curve in data.action.fcurves:
        if not curve.data_path.startswith("pose.bones[") or curve.modifiers:
            return None
        keys = np.empty(len(curve.keyframe_points) * 2)
        curve.keyframe_points.foreach_get("co", keys)
        keys = keys.reshape(-1, 2)
        on = np.round(keys[:, 0])  # a glTF import's keys sit within float error of Blender's frames
        at = np.searchsorted(on, frames)
        if (len(keys) == 0 or np.any(np.abs(keys[:, 0] - on) > 1e-3) or np.any(at >= len(keys))
                or np.any(on[np.minimum(at, len(keys) - 1)] != frames)):
            return None  # not keyed at every frame: Blender's interpolation decides in between
        channels[curve.data_path, curve.array_index] = keys[at, 1]
    out = np.empty((len(frames), len(bones), 4, 4))
    index = {b.name: k for k, b in enumerate(bones)}
    for k, b in enumerate(bones):
        def values(prop, default):
            path = f'pose.bones["{b.name}"].{prop}'
            return np.column_stack([channels.get((path, i), np.full(len(frames), v)) for i, v in enumerate(default)])
        mode = b.rotation_mode
        prop = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(mode, "rotation_euler")
        basis = np.broadcast_to(np.eye(4), (len(frames), 4, 4)).copy()
        basis[:, :3, :3] = _rotation(mode, values(prop, tuple(getattr(b, prop)))) * values("scale", tuple(b.scale))[:, None, :]
        basis[:, :3, 3] = values("location", tuple(b.location))
        rest = np.array(b.bone.matrix_local)
        if b.parent is None:
            out[:, k] = rest @ basis
        else:
            out[:, k] = out[:, index[b.parent.name]] @ (np.linalg.inv(np.array(b.parent.bone.matrix_local)) @ rest) @ basis
    return out


def write_take(context, obj, path: str, first: int, last: int) -> None:
    """The armature's motion over frames ``first..last`` as BVH: each bone a joint with position
    channels (its head's world position against its parent's), no rotations, which is all
    mocapclass reads; from the action's keys where they alone move the rig (:func:`baked_pose`),
    else as Blender evaluates each frame."""
    scene = context.scene
    chosen, names, parents = take_bones(obj)
    world = np.array(obj.matrix_world, dtype=float)
    unit = (scene.unit_settings.scale_length or 1.0) * CENTIMETRES
    pose = baked_pose(obj, first, last)
    if pose is None:
        pose = evaluated_pose(context, obj, first, last)
    placed = world @ pose[:, chosen]
    heads = placed[:, :, :3, 3] * unit
    lengths = np.array([[0.0, obj.pose.bones[j].bone.length, 0.0, 1.0] for j in chosen])  # a bone's tail: along its Y
    tails = np.einsum("bij,bj->bi", placed[0], lengths)[:, :3] * unit if len(placed) else np.zeros((len(chosen), 3))
    roots = [j for j, p in enumerate(parents) if p < 0]
    if len(roots) > 1:  # one root for the BVH: the armature's origin holds the bones' tops
        names, parents = ["armature"] + names, [-1] + [p + 1 if p >= 0 else 0 for p in parents]
        heads = np.concatenate([np.broadcast_to(world[:3, 3] * unit, (len(heads), 1, 3)), heads], axis=1)
        tails = np.concatenate([[world[:3, 3] * unit], tails])
    local = heads.copy()
    for j, p in enumerate(parents):
        if p >= 0:
            local[:, j] = heads[:, j] - heads[:, p]
    children = {j: [c for c, p in enumerate(parents) if p == j] for j in range(len(names))}
    lines = ["HIERARCHY"]

    def joint(j, depth):
        pad = "\t" * depth
        lines.append(f"{pad}{'ROOT' if parents[j] < 0 else 'JOINT'} {names[j].replace(' ', '_')}")
        lines.append(pad + "{")
        offset = local[0, j] if len(local) else np.zeros(3)
        lines.append(f"{pad}\tOFFSET {offset[0]:.6f} {offset[1]:.6f} {offset[2]:.6f}")
        lines.append(f"{pad}\tCHANNELS 3 Xposition Yposition Zposition")
        for c in children[j]:
            joint(c, depth + 1)
        if not children[j]:
            end = tails[j] - (heads[0, j] if len(heads) else 0)
            lines.extend([f"{pad}\tEnd Site", pad + "\t{", f"{pad}\t\tOFFSET {end[0]:.6f} {end[1]:.6f} {end[2]:.6f}",
                          pad + "\t}"])
        lines.append(pad + "}")

    joint(0, 0)
    rate = scene.render.fps / (scene.render.fps_base or 1.0)
    lines += ["MOTION", f"Frames: {len(local)}", f"Frame Time: {1.0 / rate:.7f}"]
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
        np.savetxt(f, local.reshape(len(local), -1), fmt="%.4f")


def run(context, arguments: list) -> str:
    """mocapclass's output for ``arguments``; its one-line error as a MocapclassError."""
    try:
        done = subprocess.run(command_line(context) + arguments, capture_output=True, text=True)
    except OSError as exc:
        raise MocapclassError(f"mocapclass could not be run: {exc}") from None
    if done.returncode != 0:
        said = [line for line in done.stderr.splitlines() if "error:" in line] or done.stderr.splitlines()[-1:]
        raise MocapclassError((said[0].split("error:", 1)[-1].strip() if said else f"mocapclass exited {done.returncode}"))
    return done.stdout


def store_arguments(store: str) -> list:
    return ["--store", bpy.path.abspath(store)] if store.strip() else []


def plain(value):
    """A JSON answer as ID properties hold it (no None)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [plain(v) for v in value if v is not None]
    return value


class MOCAPCLASS_OT_recognize(bpy.types.Operator):
    """Find the learned motion classes in the active armature's action: a timeline marker at each
    segment's start, the recognition kept on the action as action["mocapclass"]"""
    bl_idname = "mocapclass.recognize"
    bl_label = "Recognize"
    bl_options = {"REGISTER", "UNDO"}

    store: StringProperty(name="Store", description="A learned store (empty: the model shipped with mocapclass)",
                          default="", subtype="DIR_PATH")

    def execute(self, context):
        try:
            obj = active_armature(context)
            action = obj.animation_data.action
            first, last = (int(round(v)) for v in action.frame_range)
            with tempfile.TemporaryDirectory() as folder:
                take = os.path.join(folder, "take.bvh")
                write_take(context, obj, take, first, last)
                answer = json.loads(run(context, ["recognize", "--json", take] + store_arguments(self.store)))
        except (MocapclassError, ValueError) as exc:
            self.report({"ERROR"}, f"mocapclass: {exc}")
            return {"CANCELLED"}
        segments = [s for s in answer.get("segments", []) if "/" not in s["class"]]
        markers = context.scene.timeline_markers
        for s in segments:
            markers.new(f"{s['class']} {s['score']:.2f}", frame=first + int(s["start_frame"]))
        answer["frame_start"] = first
        action["mocapclass"] = plain(answer)
        said = ", ".join(f"{s['class']} {first + s['start_frame']}-{first + s['end_frame']}" for s in segments)
        self.report({"INFO"}, said or "no learned class found")
        return {"FINISHED"}


def marked_ranges(scene, name: str) -> list:
    """(first, last) frames between each marker ``name`` and the next ``name end``."""
    starts = sorted(m.frame for m in scene.timeline_markers if m.name == name)
    ends = sorted(m.frame for m in scene.timeline_markers if m.name == f"{name} end")
    out = []
    for start in starts:
        after = [e for e in ends if e > start]
        if after:
            out.append((start, after[0]))
    return out


class MOCAPCLASS_OT_learn(bpy.types.Operator):
    """Learn a class from the scene's frame range, or from each range between a marker NAME and a
    marker NAME end, into a store"""
    bl_idname = "mocapclass.learn"
    bl_label = "Learn"
    bl_options = {"REGISTER"}

    class_name: StringProperty(name="Class", description="The class to learn (walk, stroll, ...)", default="")
    store: StringProperty(name="Store", description="The store to learn into (a folder)", default="",
                          subtype="DIR_PATH")

    def execute(self, context):
        name = self.class_name.strip()
        try:
            if not name:
                raise MocapclassError("give the class a name")
            store = self.store.strip() or ("//learned" if bpy.data.filepath else "")  # beside the .blend, as ./learned
            if not store:
                raise MocapclassError("give a store (a folder) to learn into, or save the .blend file (then ./learned beside it)")
            obj = active_armature(context)
            scene = context.scene
            ranges = marked_ranges(scene, name) or [(scene.frame_start, scene.frame_end)]
            first, last = min(a for a, _ in ranges), max(b for _, b in ranges)
            with tempfile.TemporaryDirectory() as folder:
                take = os.path.join(folder, f"{obj.name.replace(os.sep, '_')}.bvh")
                write_take(context, obj, take, first, last)
                specs = [f"{take}:{a - first}-{b - first}" for a, b in ranges]
                run(context, ["learn", name, *specs] + store_arguments(store))
        except MocapclassError as exc:
            self.report({"ERROR"}, f"mocapclass: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"learned {name} from {len(ranges)} range{'s' if len(ranges) > 1 else ''} "
                              f"({', '.join(f'{a}-{b}' for a, b in ranges)}) into {bpy.path.abspath(store)}")
        return {"FINISHED"}


class _Panel:
    bl_region_type = "UI"
    bl_category = "mocapclass"
    bl_label = "mocapclass"

    def draw(self, context):
        layout = self.layout
        scene = context.scene
        layout.prop(scene, "mocapclass_store")
        recognize = layout.operator(MOCAPCLASS_OT_recognize.bl_idname)
        recognize.store = scene.mocapclass_store
        layout.separator()
        layout.prop(scene, "mocapclass_class")
        learn = layout.operator(MOCAPCLASS_OT_learn.bl_idname)
        learn.class_name, learn.store = scene.mocapclass_class, scene.mocapclass_store


class MOCAPCLASS_PT_dopesheet(_Panel, bpy.types.Panel):
    bl_space_type = "DOPESHEET_EDITOR"
    bl_idname = "MOCAPCLASS_PT_dopesheet"


class MOCAPCLASS_PT_nla(_Panel, bpy.types.Panel):
    bl_space_type = "NLA_EDITOR"
    bl_idname = "MOCAPCLASS_PT_nla"


CLASSES = (MocapclassPreferences, MOCAPCLASS_OT_recognize, MOCAPCLASS_OT_learn, MOCAPCLASS_PT_dopesheet,
           MOCAPCLASS_PT_nla)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.mocapclass_store = StringProperty(
        name="Store", description="A learned store (empty: recognize with the shipped model)", default="",
        subtype="DIR_PATH")
    bpy.types.Scene.mocapclass_class = StringProperty(name="Class", description="The class to learn", default="")


def unregister():
    del bpy.types.Scene.mocapclass_class
    del bpy.types.Scene.mocapclass_store
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
