"""glTF 2.0 takes (``.gltf`` with its buffers, ``.glb``) into the scene model, through pygltflib.

Reading (:func:`read_gltf`): the skeleton is a skin's joints (the skin with the most joints where
there are several; without a skin, the nodes the animation moves), each joint's parent the nearest
of its ancestors that is a joint; the take is one animation (the first, or ``FILE.glb#NAME``, a name
or an index), its samplers (``LINEAR``, quaternions by spherical interpolation; ``STEP``;
``CUBICSPLINE``, Hermite between keys) sampled at the keyframes' own rate (or ``fps``) from its
first key to its last. Every node's transform is its ``matrix`` or its translation, rotation and
scale (``T * R * S``), animated where a channel targets it; a joint's world transform holds its
ancestors' that are not joints too (an armature's axis change and scale). glTF is in metres with
+Y up: positions become centimetres, as the FBX reader's. A file with several animations or skins
says which it read (in the scene's warnings), and every animation is listed in
:attr:`~mocapclass.body.scene.Scene.contents`.

Writing (:func:`write_gltf`): one node per joint (its offset, or its position channels, as
translation; its rotation channels as a quaternion), End Sites as leaf nodes marked so in their
``extras``, one skin over them and one animation sampled at every frame (``LINEAR``); ``.glb`` as
binary, ``.gltf`` with its buffer inside as a data URI, so each is one file.

pygltflib is imported when such a file is read or written.
"""

from __future__ import annotations

import base64
import os
import urllib.parse

import numpy as np

from ...errors import MocapFormatError
from ...body.scene import POSITION_CHANNELS, Scene
from .bvh_hierarchy import LARGEST_VALUE
from .world import BVH_ORDER, local_motion, rigid, rotation, scaling, translation, world_scene

COMPONENT_TYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
NORMALIZED_BY = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
PATH_SIZES = {"translation": 3, "rotation": 4, "scale": 3}
END_SITE = "end site"  # the value of a node's ``extras["mocapclass"]`` this writer gives End Sites
MAX_FRAMES = 10_000_000  # and at most 4 per key plus 3600: a short file cannot ask for gigabytes
METRES = 100.0  # glTF's metres in the scene's centimetres
COMMON_RATES = (24.0, 25.0, 30.0, 48.0, 50.0, 60.0, 72.0, 90.0, 100.0, 120.0, 240.0,
                24000 / 1001, 30000 / 1001, 60000 / 1001)


def _document(path: str):
    """The file's glTF document and its buffers' bytes."""
    import warnings
    import pygltflib
    try:
        with open(path, "rb") as f:
            head = f.read(20)
        size = os.path.getsize(path)
        if head[:4] == b"glTF" and head[16:20] == b"JSON":  # a cut anywhere, in its JSON chunk too, is said as a cut
            declared = int.from_bytes(head[8:12], "little")
            json_end = 20 + int.from_bytes(head[12:16], "little")
            if size < min(declared, json_end):
                raise MocapFormatError(path, None, f"truncated: {size} bytes of the {declared} its header declares"
                                       + (" (cut inside its JSON chunk)" if size < json_end else ""))
        head = head[:4]
        with warnings.catch_warnings():  # its notes on odd chunks and versions: what we refuse says more
            warnings.simplefilter("ignore")
            doc = pygltflib.GLTF2().load_binary(path) if head == b"glTF" else pygltflib.GLTF2().load_json(path)
    except (OSError, MocapFormatError):
        raise
    except Exception as exc:  # pygltflib's json, struct and dataclass errors alike: the file is not glTF
        message = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
        raise MocapFormatError(path, None, f"not a glTF file ({message})") from None
    if doc is None or not isinstance(doc.nodes, list):
        raise MocapFormatError(path, None, "not a glTF file (no nodes)")
    blobs = []
    for k, buffer in enumerate(doc.buffers or []):
        uri, length = buffer.uri, buffer.byteLength or 0
        if uri is None:
            data = doc.binary_blob() if k == 0 else None
            if data is None:
                raise MocapFormatError(path, None, f"buffer {k} has no data (no uri, no binary chunk)")
        elif uri.startswith("data:"):
            try:
                data = base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (IndexError, ValueError):
                raise MocapFormatError(path, None, f"buffer {k}'s data URI is not base64") from None
        else:
            target = os.path.join(os.path.dirname(path), urllib.parse.unquote(uri))
            try:
                with open(target, "rb") as f:
                    data = f.read()
            except OSError as exc:
                raise MocapFormatError(path, None, f"buffer {k} ({uri}) cannot be read: {exc.strerror or exc}") from None
        if len(data) < length:
            raise MocapFormatError(path, None, f"buffer {k} holds {len(data)} bytes of its {length} (truncated)")
        blobs.append(data)
    return doc, blobs


def _accessor(path: str, doc, blobs: list[bytes], index, what: str) -> np.ndarray:
    """Accessor ``index`` as floats (count, components), normalized integers scaled as the spec says."""
    def bad(message):
        return MocapFormatError(path, None, f"{what}: accessor {index} {message}")

    if not isinstance(index, int) or not 0 <= index < len(doc.accessors or []):
        raise bad("does not exist")
    accessor = doc.accessors[index]
    size, kind = TYPE_SIZES.get(accessor.type), COMPONENT_TYPES.get(accessor.componentType)
    count = accessor.count
    if size is None or kind is None or not isinstance(count, int) or count < 0:
        raise bad(f"has an unknown type ({accessor.type}, {accessor.componentType}) or count")

    def view_values(view_index, offset, n, dtype, columns):
        if not isinstance(view_index, int) or not 0 <= view_index < len(doc.bufferViews or []):
            raise bad("refers to a missing buffer view")
        view = doc.bufferViews[view_index]
        if not isinstance(view.buffer, int) or not 0 <= view.buffer < len(blobs):
            raise bad("refers to a missing buffer")
        data, start = blobs[view.buffer], (view.byteOffset or 0) + (offset or 0)
        item = np.dtype(dtype).itemsize
        stride = view.byteStride or item * columns
        end = start + (stride * (n - 1) + item * columns if n else 0)
        if start < 0 or end > (view.byteOffset or 0) + (view.byteLength or 0) or end > len(data):
            raise bad("reaches past its buffer (truncated)")
        if n == 0:
            return np.zeros((0, columns))
        with np.errstate(invalid="ignore"):  # NaN is refused just below
            return np.ndarray((n, columns), dtype=dtype, buffer=data, offset=start, strides=(stride, item)).astype(float)

    values = (view_values(accessor.bufferView, accessor.byteOffset, count, kind, size)
              if accessor.bufferView is not None else np.zeros((count, size)))
    sparse = accessor.sparse
    if sparse is not None and sparse.count:
        at = view_values(sparse.indices.bufferView, sparse.indices.byteOffset, sparse.count,
                         COMPONENT_TYPES.get(sparse.indices.componentType, "<u4"), 1)[:, 0].astype(int)
        if at.min() < 0 or at.max() >= count:
            raise bad("has sparse indices out of range")
        values[at] = view_values(sparse.values.bufferView, sparse.values.byteOffset, sparse.count, kind, size)
    if accessor.normalized and accessor.componentType in NORMALIZED_BY:
        values = np.maximum(values / NORMALIZED_BY[accessor.componentType], -1.0)
    if not np.all(np.isfinite(values)) or np.abs(values).max(initial=0) > LARGEST_VALUE:
        raise bad(f"holds values that are not finite numbers up to {LARGEST_VALUE:g}")
    return values


def quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) as glTF keeps them (x, y, z, w), normalized
    first (a zero one is no rotation)."""
    norm = np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    q = np.where(norm > 1e-12, q / np.maximum(norm, 1e-12), [0.0, 0.0, 0.0, 1.0])
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def _sample(times: np.ndarray, keys: np.ndarray, values: np.ndarray, interpolation: str, is_rotation: bool) -> np.ndarray:
    """A sampler's output at ``times`` (keys: its input; values: its output, per key, or per key
    in-tangent, value, out-tangent for ``CUBICSPLINE``); held before its first key and after its last."""
    n = len(keys)
    cubic = interpolation == "CUBICSPLINE"
    points = values[1::3] if cubic else values
    if n == 1:
        return np.repeat(points[:1], len(times), axis=0)
    i = np.clip(np.searchsorted(keys, times, side="right") - 1, 0, n - 2)
    span = np.maximum(keys[i + 1] - keys[i], 1e-12)
    u = np.clip((times - keys[i]) / span, 0.0, 1.0)[:, None]
    a, b = points[i], points[i + 1]
    if interpolation == "STEP":
        return np.where(times[:, None] >= keys[i + 1][:, None], b, a)
    if cubic:
        out_tangent, in_tangent = values[2::3][i], values[0::3][i + 1]
        u2, u3, dt = u * u, u * u * u, span[:, None]
        out = ((2 * u3 - 3 * u2 + 1) * a + (u3 - 2 * u2 + u) * dt * out_tangent
               + (-2 * u3 + 3 * u2) * b + (u3 - u2) * dt * in_tangent)
        return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12) if is_rotation else out
    if not is_rotation:
        return a + (b - a) * u
    a = a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-12)
    b = b / np.maximum(np.linalg.norm(b, axis=1, keepdims=True), 1e-12)
    dot = np.sum(a * b, axis=1, keepdims=True)
    b = np.where(dot < 0, -b, b)  # the shorter way round
    dot = np.clip(np.abs(dot), -1.0, 1.0)
    angle = np.arccos(dot)
    near = angle < 1e-6
    sin = np.where(near, 1.0, np.sin(angle))
    wa = np.where(near, 1 - u, np.sin((1 - u) * angle) / sin)
    wb = np.where(near, u, np.sin(u * angle) / sin)
    return wa * a + wb * b


SPARSE_RATE = 30.0  # the rate of keys set by hand, far apart (under MIN_KEY_RATE): sampled densely
MIN_KEY_RATE = 10.0


def _frame_rate(inputs: list[np.ndarray]) -> float:
    """The keyframes' own rate: the median step of all key times, snapped to the common rate it
    rounds to (a 24 fps export keeps its times as float32); keys further apart than a capture's
    (under :data:`MIN_KEY_RATE` a second: set by hand) are sampled at :data:`SPARSE_RATE`."""
    times = np.unique(np.concatenate([t for t in inputs if len(t)] or [np.zeros(1)]))
    steps = np.diff(times)
    steps = steps[steps > 1e-6]
    if not len(steps):
        return SPARSE_RATE
    rate = 1.0 / float(np.median(steps))
    if rate < MIN_KEY_RATE:
        return SPARSE_RATE
    near = min(COMMON_RATES, key=lambda r: abs(r - rate))
    if abs(near - rate) <= 0.002 * near:
        return near
    return float(round(rate)) if abs(rate - round(rate)) < 0.01 else rate


def _name(animation, k: int) -> str:
    return animation.name if animation.name else f"animation{k}"


def _animation_index(path: str, doc, member: str | None) -> int | None:
    animations = doc.animations or []
    if not animations:
        if member is not None:
            raise MocapFormatError(path, None, f"holds no animation (asked for {member!r})")
        return None
    if member is None:
        return 0
    names = [_name(a, k) for k, a in enumerate(animations)]
    if member in names:
        return names.index(member)
    if member.isdigit() and int(member) < len(animations):
        return int(member)
    raise MocapFormatError(path, None, f"no animation {member!r} (it holds {', '.join(map(repr, names))})")


def _channels(path: str, doc, blobs, animation, count: int) -> list[tuple[int, str, np.ndarray, np.ndarray, str]]:
    """An animation's channels as (node, path, key times, values, interpolation), those that
    move a node's translation, rotation or scale (morph weights and extensions' are left out)."""
    out = []
    for c, channel in enumerate(animation.channels or []):
        target = channel.target
        if target is None or target.path not in PATH_SIZES or target.node is None:
            continue
        if not isinstance(target.node, int) or not 0 <= target.node < count:
            raise MocapFormatError(path, None, f"animation channel {c} targets a missing node {target.node}")
        samplers = animation.samplers or []
        if not isinstance(channel.sampler, int) or not 0 <= channel.sampler < len(samplers):
            raise MocapFormatError(path, None, f"animation channel {c} refers to a missing sampler")
        sampler = samplers[channel.sampler]
        interpolation = sampler.interpolation or "LINEAR"
        if interpolation not in ("LINEAR", "STEP", "CUBICSPLINE"):
            raise MocapFormatError(path, None, f"animation sampler {channel.sampler}: unknown interpolation {interpolation!r}")
        keys = _accessor(path, doc, blobs, sampler.input, f"animation sampler {channel.sampler}'s key times")[:, 0]
        values = _accessor(path, doc, blobs, sampler.output, f"animation sampler {channel.sampler}'s values")
        size = PATH_SIZES[target.path]
        per_key = 3 if interpolation == "CUBICSPLINE" else 1
        if values.shape[1] != size or len(values) != per_key * len(keys) or not len(keys):
            raise MocapFormatError(path, None, f"animation sampler {channel.sampler} has {len(keys)} key times "
                                               f"but {len(values)} {target.path} values")
        if np.any(np.diff(keys) < 0):
            raise MocapFormatError(path, None, f"animation sampler {channel.sampler}'s key times go backwards")
        out.append((target.node, target.path, keys, values, interpolation))
    return out


def _contents(path: str, doc, blobs, channels_of: list | None = None) -> list[dict]:
    """Every animation of the file: its name, frames and rate (what ``info`` lists);
    ``channels_of``: each animation's :func:`_channels`, where read already."""
    out = []
    for k, animation in enumerate(doc.animations or []):
        channels = _channels(path, doc, blobs, animation, len(doc.nodes)) if channels_of is None else channels_of[k]
        inputs = [keys for _, _, keys, _, _ in channels]
        rate = _frame_rate(inputs)
        span = (max(t[-1] for t in inputs) - min(t[0] for t in inputs)) if inputs else 0.0
        out.append({"name": _name(animation, k), "frames": int(round(span * rate)) + 1, "frame_rate_hz": round(rate, 6)})
    return out


def contents_of(path: str | os.PathLike) -> list[dict]:
    """Every animation of a glTF file (:func:`_contents`), none sampled."""
    path = os.fspath(path)
    return _contents(path, *_document(path))


def _hierarchy(path: str, doc) -> np.ndarray:
    """Each node's parent (-1 for a root); refuses children out of range, shared or in a cycle."""
    count = len(doc.nodes)
    parent = np.full(count, -1)
    for k, node in enumerate(doc.nodes):
        for child in node.children or []:
            if not isinstance(child, int) or not 0 <= child < count or child == k:
                raise MocapFormatError(path, None, f"node {k} has a child {child} that is no other node")
            if parent[child] >= 0:
                raise MocapFormatError(path, None, f"node {child} is the child of two nodes ({parent[child]}, {k})")
            parent[child] = k
    for k in range(count):  # every chain of parents ends at a root
        seen, j = 0, k
        while j >= 0:
            j, seen = parent[j], seen + 1
            if seen > count:
                raise MocapFormatError(path, None, f"the nodes' children form a cycle (through node {k})")
    return parent


def _local(node, animated: dict[str, np.ndarray], frames: int) -> np.ndarray:
    """A node's local transform: (4, 4), or (frames, 4, 4) where a channel animates it."""
    if not animated and node.matrix is not None and len(node.matrix) == 16:
        return np.asarray(node.matrix, dtype=float).reshape(4, 4).T  # column-major
    t = animated.get("translation", np.asarray(node.translation or (0.0, 0.0, 0.0), dtype=float))
    r = animated.get("rotation", np.asarray(node.rotation or (0.0, 0.0, 0.0, 1.0), dtype=float))
    s = animated.get("scale", np.asarray(node.scale or (1.0, 1.0, 1.0), dtype=float))
    if not all(np.all(np.isfinite(v)) and np.abs(v).max(initial=0) <= LARGEST_VALUE for v in (t, r, s)):
        raise ValueError("not finite")
    return translation(t) @ rotation(quaternion_matrices(r)) @ scaling(s)


def read_gltf(path: str | os.PathLike, strict: bool = False, member: str | None = None,
              fps: float | None = None) -> Scene:
    """Read a glTF 2.0 file (``.gltf`` or ``.glb``) into the scene model (see the module docstring):
    the animation ``member`` (a name or an index; the first by default), sampled at ``fps`` or the
    keyframes' own rate. Nothing is repaired, so ``strict`` changes nothing."""
    path = os.fspath(path)
    doc, blobs = _document(path)
    notes = []
    count = len(doc.nodes)
    parent = _hierarchy(path, doc)
    chosen = _animation_index(path, doc, member)
    channels_of = [_channels(path, doc, blobs, animation, count) for animation in doc.animations or []]
    contents = _contents(path, doc, blobs, channels_of)
    if chosen is not None and len(contents) > 1 and member is None:
        notes.append(f"{path}: holds {len(contents)} animations ({', '.join(c['name'] for c in contents)}); "
                     f"read the first, {contents[0]['name']!r} (choose one as FILE#NAME)")
    channels = [] if chosen is None else channels_of[chosen]
    skins = [s for s in doc.skins or [] if s.joints]
    if skins:
        skin = max(skins, key=lambda s: len(s.joints))
        if any(set(s.joints) - set(skin.joints) for s in skins):  # skins over other joints than the one read
            notes.append(f"{path}: holds {len(skins)} skins; read {skin.name or 'skin ' + str(doc.skins.index(skin))!r} "
                         f"({len(skin.joints)} joints)")
        members = set(skin.joints)
        if not all(isinstance(j, int) and 0 <= j < count for j in members):
            raise MocapFormatError(path, None, "a skin's joints are not all nodes")
    else:
        members = {node for node, _, _, _, _ in channels}
        if not members:
            raise MocapFormatError(path, None, "no skeleton: no skin, and no animation moves a node")

    # the joints in hierarchy order (depth first from the roots, children in file order); where
    # they have several roots, their nearest common ancestor joins them as the root
    def ancestors(k):
        out = []
        while parent[k] >= 0:
            k = parent[k]
            out.append(k)
        return out

    tops = [j for j in members if not any(a in members for a in ancestors(j))]
    if len(tops) > 1:
        common = set.intersection(*(set(ancestors(t)) for t in tops))
        if common:
            members.add(max(common, key=lambda a: len(ancestors(a))))
    order = []
    stack = [k for k in reversed(range(count)) if parent[k] < 0]
    while stack:
        k = stack.pop()
        if k in members:
            order.append(k)
        stack += list(reversed(doc.nodes[k].children or []))
    position = {k: i for i, k in enumerate(order)}
    parents = np.array([next((position[a] for a in ancestors(k) if a in members), -1) for k in order])

    inputs = [keys for _, _, keys, _, _ in channels]
    rate = float(fps) if fps else _frame_rate(inputs)
    first = min((t[0] for t in inputs), default=0.0)
    last = max((t[-1] for t in inputs), default=0.0)
    frames = int(round((last - first) * rate)) + 1
    keys = sum(len(t) for t in inputs)
    if frames > min(MAX_FRAMES, 4 * keys + 3600):  # memory follows the frames, not the file's size
        raise MocapFormatError(path, None, f"the animation spans {frames} frames but holds only {keys} keys")
    times = first + np.arange(frames) / rate
    animated: dict[int, dict[str, np.ndarray]] = {}
    for node, what, keys_s, values, interpolation in channels:
        animated.setdefault(node, {})[what] = _sample(times, keys_s, values, interpolation, what == "rotation")

    needed = set(order) | {a for k in order for a in ancestors(k)}
    world: dict[int, np.ndarray] = {}
    try:
        for k in sorted(needed, key=lambda k: len(ancestors(k))):
            local = _local(doc.nodes[k], animated.get(k, {}), frames)
            world[k] = local if parent[k] < 0 else world[parent[k]] @ local
    except ValueError:
        raise MocapFormatError(path, None, f"a node's transform is not finite numbers up to {LARGEST_VALUE:g}") from None
    stacked = np.stack([np.broadcast_to(world[k], (frames, 4, 4)) for k in order], axis=1)
    positions, rotations = rigid(stacked, np.eye(3) * METRES)
    names, seen = [], {}
    for k in order:
        name = doc.nodes[k].name or f"node{k}"
        seen[name] = seen.get(name, 0) + 1
        names.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
    has_children = np.zeros(len(order), dtype=bool)
    has_children[[p for p in parents if p >= 0]] = True
    end_sites = [i for i, k in enumerate(order) if parents[i] >= 0 and not has_children[i] and k not in animated
                 and isinstance(doc.nodes[k].extras, dict) and doc.nodes[k].extras.get("mocapclass") == END_SITE]
    # a translation keyed at every frame but never changing (exporters key every bone) is no channel
    layouts = [(BVH_ORDER, False, None) for _ in order]
    scene = world_scene(path if member is None else f"{path}#{member}", names, parents, positions, rotations,
                        rate, layouts, end_sites, notes)
    scene.contents = contents
    return scene


def write_gltf(scene: Scene, path: str | os.PathLike) -> None:
    """Write a scene as glTF 2.0 (see the module docstring): ``.glb`` binary, else JSON with its
    buffer inside."""
    import pygltflib
    path = os.fspath(path)
    skeleton, motion = scene.skeleton, scene.motion
    frames = motion.frame_count
    chunks, views, accessors = [], [], []
    translations, rotations = local_motion(scene)

    def add(values: np.ndarray, kind: str, bounds: bool = False) -> int:
        data = np.ascontiguousarray(values, dtype="<f4")
        offset = views[-1].byteOffset + len(chunks[-1]) if chunks else 0
        chunks.append(data.tobytes() + b"\0" * (-data.nbytes % 4))
        views.append(pygltflib.BufferView(buffer=0, byteOffset=offset, byteLength=data.nbytes))
        extra = {"min": data.min(axis=0).reshape(-1).tolist(), "max": data.max(axis=0).reshape(-1).tolist()} if bounds else {}
        accessors.append(pygltflib.Accessor(bufferView=len(views) - 1, componentType=5126, count=len(data),
                                            type=kind, **extra))
        return len(accessors) - 1

    times = add(np.arange(frames, dtype=float) * motion.frame_time_s, "SCALAR", bounds=True)
    nodes, channels, samplers = [], [], []
    for j, name in enumerate(skeleton.names):
        layout, quaternions, moved = skeleton.channels[j], rotations[:, j], translations[:, j]
        node = pygltflib.Node(name=name, translation=((moved[0] if frames else skeleton.offsets[j]) / METRES).tolist(),
                              rotation=quaternions[0].tolist() if frames else [0.0, 0, 0, 1])
        nodes.append(node)
        for what, values, kind in (("rotation", quaternions, "VEC4"), ("translation", moved / METRES, "VEC3")):
            if what == "translation" and not any(c in layout for c in POSITION_CHANNELS):
                continue
            samplers.append(pygltflib.AnimationSampler(input=times, output=add(values, kind), interpolation="LINEAR"))
            channels.append(pygltflib.AnimationChannel(sampler=len(samplers) - 1,
                                                       target=pygltflib.AnimationChannelTarget(node=j, path=what)))
    for parent, offset in zip(skeleton.end_site_parents, skeleton.end_site_offsets):
        nodes.append(pygltflib.Node(name=f"{skeleton.names[parent]}_end", translation=(offset / METRES).tolist(),
                                    extras={"mocapclass": END_SITE}))
    children: dict[int, list[int]] = {}
    for j, p in enumerate(skeleton.parents):
        children.setdefault(int(p), []).append(j)
    for e, p in enumerate(skeleton.end_site_parents):
        children.setdefault(int(p), []).append(skeleton.joint_count + e)
    for k, node in enumerate(nodes):
        node.children = children.get(k, [])
    blob = b"".join(chunks)
    doc = pygltflib.GLTF2(
        asset=pygltflib.Asset(version="2.0", generator="mocapclass"), scene=0,
        scenes=[pygltflib.Scene(nodes=children.get(-1, []))], nodes=nodes,
        skins=[pygltflib.Skin(name="skeleton", joints=list(range(len(nodes))))],
        animations=[pygltflib.Animation(name=os.path.splitext(os.path.basename(scene.source_path.split("#")[0]))[0] or "take",
                                        channels=channels, samplers=samplers)] if frames else [],
        accessors=accessors, bufferViews=views, buffers=[pygltflib.Buffer(byteLength=len(blob))])
    if path.lower().endswith(".glb"):
        doc.set_binary_blob(blob)
        doc.save_binary(path)
    else:
        doc.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")
        doc.save_json(path)
