"""FBX takes (binary or ASCII) into the scene model.

Reading (:func:`read_fbx`): the skeleton is the ``Model`` objects of type ``LimbNode``, ``Limb``,
``Root`` or ``Null`` joined by object-object ``Connections``, from the scene root down (a mesh and
what hangs from it is left out; a file with no such objects, a rig of bone meshes, uses its
meshes), the largest such hierarchy when there are several. FBX 3.0-6.x is first rewritten in FBX 7's
object model (:mod:`.fbx6`). Each node's transform follows the FBX convention::

    T * Roff * Rp * Rpre * R * Rpost^-1 * Rp^-1 * Soff * Sp * S * Sp^-1

with ``R`` from ``Lcl Rotation`` in the node's ``RotationOrder`` (``XYZ`` = X applied first) and
``T``, ``R``, ``S`` animated by the ``AnimationCurveNode``/``AnimationCurve`` objects of the first
animation stack's first layer (object-property connections), sampled at the file's frame rate
(``GlobalSettings`` ``TimeMode``/``CustomFrameRate``; ``KeyTime`` in ticks of 1/46186158000 s; linear
between keys, constant keys held; cubic keys are taken as linear, which is exact for captures baked
at every frame). World transforms are then turned into the BVH-like scene model: every joint
rotates, its channels in its ``RotationOrder`` (the file's own angles where nothing stands between
them and the joint's rotation, else angles of the rotation, continuous over the take); the root,
a joint with translation curves and one whose bone length changes get position channels; a leaf
this writer marked (the user property ``mocapclass|EndSite``) is an End Site. A BVH written as FBX
and read back has the same joints, channels, End Sites and values. Positions are in centimetres (``UnitScaleFactor``) with +Y up
(``UpAxis``/``FrontAxis``/``CoordAxis`` and their signs).

Writing is :mod:`.fbx_write`.
"""

from __future__ import annotations

import os

import numpy as np

from ...errors import MocapFormatError
from ...body.scene import Scene
from .bvh_hierarchy import LARGEST_VALUE
from .fbx6 import as_fbx7, file_version, legacy_as_fbx6
from .fbx_tree import FbxNode, object_name, read_tree
from . import world
from .world import euler_matrices, rigid, scaling, translation, world_scene

TICKS_PER_SECOND = 46186158000
SKELETON_TYPES = ("LimbNode", "Limb", "Root", "Null", "Skeleton")
# GlobalSettings TimeMode -> frames per second (14: CustomFrameRate; 0, the default mode: 30)
TIME_MODES = {1: 120.0, 2: 100.0, 3: 60.0, 4: 50.0, 5: 48.0, 6: 30.0, 7: 30.0, 8: 30000 / 1001,
              9: 30000 / 1001, 10: 25.0, 11: 24.0, 12: 1000.0, 13: 24000 / 1001, 15: 96.0, 16: 72.0,
              17: 60000 / 1001, 18: 120000 / 1001, 19: 240.0}
ROTATION_ORDERS = ("XYZ", "XZY", "YZX", "YXZ", "ZXY", "ZYX")  # RotationOrder enum; X.. = X first
END_SITE = "mocapclass|EndSite"  # a user property on the leaf Models this writer makes of End Sites
MAX_FRAMES = 10_000_000  # and at most 4 per key plus 3600: a short file cannot ask for gigabytes


def _properties(node: FbxNode | None) -> dict[str, list]:
    """``Properties70`` of a node: name -> its values after the four type fields."""
    out = {}
    block = node.find("Properties70") if node is not None else None
    for p in block.children if block is not None else []:
        if p.name == "P" and p.values and isinstance(p.values[0], str):
            out[p.values[0]] = p.values[4:]
    return out


def _number(values, default: float) -> float:
    try:
        return float(values[0])
    except (IndexError, TypeError, ValueError):
        return default


def _integer(values, default: int) -> int:
    value = _number(values, default)
    return int(value) if np.isfinite(value) and abs(value) < 2 ** 62 else default


def _vector(values, default) -> np.ndarray:
    try:
        out = np.array([float(v) for v in values[:3]])
    except (TypeError, ValueError):
        return np.array(default, dtype=float)
    return out if out.shape == (3,) else np.array(default, dtype=float)


class _Curve:
    def __init__(self, path: str, node: FbxNode):
        times, values = node.find("KeyTime"), node.find("KeyValueFloat")
        self.default = _number(node.find("Default").values if node.find("Default") else [], 0.0)
        if times is None or values is None or not times.values or not values.values:
            self.times = np.zeros(0, dtype=np.int64)
            self.values = np.zeros(0)
        else:
            self.times = np.asarray(times.values[0]).ravel()
            self.values = np.asarray(values.values[0], dtype=float).ravel()
            if self.times.dtype.kind not in "iu":
                raise MocapFormatError(path, None, "an animation curve's key times are not whole ticks")
            self.times = self.times.astype(np.int64)
        if len(self.times) != len(self.values):
            raise MocapFormatError(path, None, f"an animation curve has {len(self.times)} key times but "
                                               f"{len(self.values)} key values")
        if len(self.times) > 1 and np.any(np.diff(self.times) < 0):
            raise MocapFormatError(path, None, "an animation curve's key times go backwards")
        if not np.all(np.isfinite(self.values)):
            raise MocapFormatError(path, None, "an animation curve has a non-finite key value")
        flags = node.find("KeyAttrFlags")
        flags = np.ravel(flags.values[0]) if flags is not None and flags.values else np.zeros(0)
        self.constant = bool(len(flags) and flags.dtype.kind in "iu" and np.all(flags & 0x02))

    def sample(self, ticks: np.ndarray) -> np.ndarray:
        if len(self.times) == 0:
            return np.full(len(ticks), self.default)
        if self.constant:
            index = np.clip(np.searchsorted(self.times, ticks, side="right") - 1, 0, len(self.times) - 1)
            return self.values[index]
        return np.interp(ticks.astype(float), self.times.astype(float), self.values)


def _axes(settings: dict) -> np.ndarray:
    """Rows: the file's axes expressed in ours (+X coord, +Y up, +Z front)."""
    def axis(name, default):
        index = _integer(settings.get(name, []), default)
        sign = 1.0 if _number(settings.get(name + "Sign", []), 1) >= 0 else -1.0
        return index, sign
    up, front, coord = axis("UpAxis", 1), axis("FrontAxis", 2), axis("CoordAxis", 0)
    if sorted((up[0], front[0], coord[0])) != [0, 1, 2]:
        return np.eye(3)
    m = np.zeros((3, 3))
    m[0, coord[0]], m[1, up[0]], m[2, front[0]] = coord[1], up[1], front[1]
    return m


def read_fbx(path: str | os.PathLike, strict: bool = False) -> Scene:
    """Read a binary or ASCII FBX take into the scene model (see the module docstring).

    Nothing in an FBX file is repaired yet, so ``strict`` (kept for the readers' common signature)
    changes nothing."""
    path = os.fspath(path)
    root, version = read_tree(path)
    version = file_version(path, root, version)
    if version < 6000:
        root = legacy_as_fbx6(path, root)
    if version < 7000:
        root = as_fbx7(path, root, version)
    objects = root.find("Objects")
    if objects is None:
        raise MocapFormatError(path, None, "no Objects section")
    by_id: dict[int, FbxNode] = {}
    for node in objects.children:
        if node.values and isinstance(node.values[0], int):
            by_id[node.values[0]] = node
    children: dict[int, list[int]] = {}
    parent_of: dict[int, int] = {}
    properties_of: dict[int, list[tuple[int, str]]] = {}  # object -> (source, property name)
    connections = root.find("Connections")
    for c in connections.children if connections is not None else []:
        if c.name != "C" or len(c.values) < 3 or not all(isinstance(v, int) for v in c.values[1:3]):
            continue
        kind, source, target = c.values[0], c.values[1], c.values[2]
        if kind == "OO":
            children.setdefault(target, []).append(source)
            parent_of.setdefault(source, target)
        elif kind == "OP" and len(c.values) > 3:
            properties_of.setdefault(target, []).append((source, str(c.values[3])))

    def model_type(i):
        node = by_id.get(i)
        return node.values[2] if node is not None and node.name == "Model" and len(node.values) > 2 else None

    # Skeleton nodes; a file without any (bones written as meshes, 3ds Max rigs) uses its mesh tree
    kinds = SKELETON_TYPES if any(model_type(i) in SKELETON_TYPES for i in by_id) else SKELETON_TYPES + ("Mesh",)

    def is_joint(i):
        return model_type(i) in kinds

    # the joints, in hierarchy order, from the scene root (0) down; iterative (deep trees are fine)
    order, parents, seen = [], [], set()
    roots = [i for i in children.get(0, []) if is_joint(i)]
    if not roots:  # no connection to the root: joints whose parent is not a joint
        roots = [i for i in sorted(by_id) if is_joint(i) and not is_joint(parent_of.get(i, 0))]

    def tree_size(i):
        size, todo, seen_here = 0, [i], set()
        while todo:
            k = todo.pop()
            if k in seen_here:
                break
            seen_here.add(k)
            size += 1
            todo += [c for c in children.get(k, []) if is_joint(c)]
        return size

    # several hierarchies (a character beside props, lights' nulls): the largest is the performer
    stack = [(max(roots, key=tree_size), -1)] if roots else []
    while stack:
        i, parent = stack.pop()
        if i in seen:
            raise MocapFormatError(path, None, "the Model connections form a cycle")
        seen.add(i)
        order.append(i)
        parents.append(parent)
        stack += [(c, len(order) - 1) for c in reversed(children.get(i, [])) if is_joint(c)]
    if not order:
        raise MocapFormatError(path, None, "no skeleton: no Model of type LimbNode, Root or Null")

    settings = _properties(root.find("GlobalSettings"))
    mode = _integer(settings.get("TimeMode", []), 0)
    custom = _number(settings.get("CustomFrameRate", []), -1.0)  # -1 where the mode is not custom
    rate = TIME_MODES.get(mode) or (custom if mode == 14 or custom > 0 else 30.0)  # 0: the SDK's default, 30
    if not 0.1 <= rate <= 10000:
        raise MocapFormatError(path, None, f"implausible frame rate {rate}")
    unit = _number(settings.get("UnitScaleFactor", []), 1.0)
    if not 1e-6 <= unit <= 1e6:
        raise MocapFormatError(path, None, f"implausible UnitScaleFactor {unit}")

    layer_curves = _first_layer_curve_nodes(by_id, children)
    animated: dict[int, dict[str, dict[str, _Curve]]] = {}
    key_times = []
    for joint in order:
        for curve_node_id, prop in properties_of.get(joint, []):
            if curve_node_id not in by_id or by_id[curve_node_id].name != "AnimationCurveNode":
                continue
            if layer_curves is not None and curve_node_id not in layer_curves:
                continue
            components = {}
            for curve_id, channel in properties_of.get(curve_node_id, []):
                node = by_id.get(curve_id)
                if node is not None and node.name == "AnimationCurve":
                    curve = _Curve(path, node)
                    components[channel.split("|")[-1].upper()] = curve
                    key_times.append(curve.times)
            defaults = _properties(by_id[curve_node_id])
            for axis in "XYZ":
                if axis not in components and f"d|{axis}" in defaults:
                    # no curve for this axis: the curve node's own value holds for the whole take
                    default = FbxNode("Default", [_number(defaults[f"d|{axis}"], 0.0)])
                    components[axis] = _Curve(path, FbxNode("AnimationCurve", [], [default]))
            animated.setdefault(joint, {})[prop] = components

    step = TICKS_PER_SECOND / rate
    start, stop = _time_span(by_id, children, settings, key_times)
    frames = int(round((stop - start) / step)) + 1 if stop > start else 1
    keys = sum(len(t) for t in key_times)
    if frames > min(MAX_FRAMES, 4 * keys + 3600):  # memory follows the frames, not the file's size
        raise MocapFormatError(path, None, f"the animation spans {frames} frames but holds only {keys} keys")
    ticks = start + np.round(np.arange(frames) * step).astype(np.int64)

    world = np.empty((frames, len(order), 4, 4))
    with np.errstate(all="ignore"):  # bad values become NaN or inf here and are refused just below
        for k, joint in enumerate(order):
            local = _local_transforms(by_id[joint], animated.get(joint, {}), ticks)
            world[:, k] = local if parents[k] < 0 else world[:, parents[k]] @ local
    if not np.all(np.abs(world) <= LARGEST_VALUE):  # also NaN and inf
        raise MocapFormatError(path, None, f"the transforms are not finite numbers up to {LARGEST_VALUE:g} "
                                           "(bad values in the file)")

    positions, rotations = rigid(world, _axes(settings) * unit)
    names = [object_name(by_id[i].values[1])[1] or f"joint{i}" for i in order]
    has_children = np.zeros(len(order), dtype=bool)
    has_children[[p for p in parents if p >= 0]] = True
    # a leaf with no curves that says it is an End Site (this writer's) is one; every other node,
    # Blender's and Mixamo's *_end leaf bones too, is a joint (their rigs are mapped with them)
    end_sites = [k for k, i in enumerate(order) if parents[k] >= 0 and not has_children[k]
                 and i not in animated and _number(_properties(by_id[i]).get(END_SITE, []), 0.0) == 1]
    layouts = [_channel_layout(by_id[i], animated.get(i, {}), ticks) for i in order]
    return world_scene(path, names, np.array(parents), positions, rotations, rate, layouts, end_sites)


def _first_layer_curve_nodes(by_id, children) -> set[int] | None:
    """The curve nodes of the first animation stack's first layer (None: no stacks, take them all)."""
    stacks = [i for i, n in by_id.items() if n.name == "AnimationStack"]
    if not stacks:
        return None
    layers = [c for c in children.get(stacks[0], []) if c in by_id and by_id[c].name == "AnimationLayer"]
    if not layers:
        return None
    return set(children.get(layers[0], []))


def _time_span(by_id, children, settings, key_times) -> tuple[int, int]:
    stacks = [n for n in by_id.values() if n.name == "AnimationStack"]
    span = _properties(stacks[0]) if stacks else {}
    start = span.get("LocalStart") or settings.get("TimeSpanStart")
    stop = span.get("LocalStop") or settings.get("TimeSpanStop")
    keys = [t for t in key_times if len(t)]
    if keys and not (start and stop and _number(stop, 0) > _number(start, 0)):
        return int(min(t[0] for t in keys)), int(max(t[-1] for t in keys))
    return (_integer(start, 0), _integer(stop, 0)) if start and stop else (0, 0)


def _sampled(props: dict, animated: dict, name: str, default, ticks: np.ndarray) -> np.ndarray:
    """A node's property ``name`` (3 values) at ``ticks``: its curves where it has them, else its value."""
    out = np.tile(_vector(props.get(name, []), default), (len(ticks), 1))
    for axis, curve in animated.get(name, {}).items():
        if axis in "XYZ" and len(axis) == 1:
            out[:, "XYZ".index(axis)] = curve.sample(ticks)
    return out


def _rotation_order(props: dict) -> str:
    order = _integer(props.get("RotationOrder", []), 0)
    return ROTATION_ORDERS[order] if 0 <= order < 6 else "XYZ"


def _local_transforms(node: FbxNode, animated: dict, ticks: np.ndarray) -> np.ndarray:
    props = _properties(node)

    def value(name, default):
        return _sampled(props, animated, name, default, ticks)

    def static(name, default):
        return _vector(props.get(name, []), default)

    rotation = euler_matrices(value("Lcl Rotation", (0, 0, 0)), _rotation_order(props))
    pre = euler_matrices(static("PreRotation", (0, 0, 0))[None], "XYZ")[0]
    post = euler_matrices(static("PostRotation", (0, 0, 0))[None], "XYZ")[0]
    r_pivot, s_pivot = static("RotationPivot", (0, 0, 0)), static("ScalingPivot", (0, 0, 0))
    m = translation(value("Lcl Translation", (0, 0, 0)))
    m = m @ translation(static("RotationOffset", (0, 0, 0)) + r_pivot)
    m = m @ world.rotation(pre @ rotation @ post.T)
    m = m @ translation(static("ScalingOffset", (0, 0, 0)) - r_pivot + s_pivot)
    m = m @ scaling(value("Lcl Scaling", (1, 1, 1)))
    return m @ translation(-s_pivot)


def _channel_layout(node: FbxNode, animated: dict, ticks: np.ndarray) -> tuple[str, bool, np.ndarray]:
    """A joint's ``RotationOrder`` (``XYZ``: X applied first, BVH's ``Zrotation Yrotation
    Xrotation``), whether its translation is animated, and its ``Lcl Rotation`` angles at
    ``ticks`` (F, 3: X, Y, Z)."""
    props = _properties(node)
    return _rotation_order(props), "Lcl Translation" in animated, _sampled(props, animated, "Lcl Rotation", (0, 0, 0), ticks)
