"""USD skeletal animation (``.usd``, ``.usda``, ``.usdc``, ``.usdz``) into the scene model, through
usd-core (Pixar's own ``pxr``).

Reading (:func:`read_usd`): the take is a UsdSkel ``Skeleton`` (the one with the most joints where
the stage holds several, or ``FILE.usd#NAME``, a skeleton's prim name or path) and the
``SkelAnimation`` bound to it: its joints (``joints``' paths give the hierarchy, ``jointNames`` the
names where authored), each joint's local transform at every time code from the animation's first
time sample to its last (the animation's translations, rotations and scales, the rest transforms
where it has none; :meth:`UsdSkel.SkeletonQuery.ComputeJointLocalTransforms`), at the stage's
``timeCodesPerSecond`` (or ``fps``), placed by the skeleton prim's own transform. Units come from
the stage's ``metersPerUnit`` (positions become centimetres), up from its ``upAxis`` (Z up is
turned to +Y up).

Writing (:func:`write_usd`): a ``SkelRoot`` holding one ``Skeleton`` (its joints' paths from the
joint names made valid, the names themselves in ``jointNames``; End Sites as leaf joints listed in
the custom attribute ``mocapclass:endSites``) and its bound ``SkelAnimation`` sampled at every
frame, centimetres, +Y up; ``.usda`` as text, ``.usd`` and ``.usdc`` as binary.

``pxr`` is imported when such a file is read or written.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile

import numpy as np

from ...errors import MocapFormatError
from ...body.scene import Scene
from .bvh_hierarchy import LARGEST_VALUE
from .world import BVH_ORDER, local_motion, rigid, world_scene

END_SITES = "mocapclass:endSites"  # the custom attribute of a Skeleton this writer lists its End Sites in
MAX_FRAMES = 10_000_000
Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # rows: a Z-up stage's axes in ours


@contextlib.contextmanager
def _quiet():
    """USD's own diagnostics (printed to the process's stderr by its C++ core) held back: what is
    wrong with a file is said once, in the error that names it."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def _stage(path: str):
    from pxr import Tf, Usd
    if not os.path.exists(path):
        raise FileNotFoundError(2, "No such file or directory", path)
    try:
        with _quiet():
            stage = Usd.Stage.Open(path, Usd.Stage.LoadAll)
    except Tf.ErrorException as exc:
        try:
            text = str(exc)
        except UnicodeDecodeError:  # its message quotes the file's bytes, which are not UTF-8
            raise MocapFormatError(path, None, "not a USD file (it holds bytes that are not UTF-8 text)") from None
        # Tf's "Error in F at line L in file S : 'what'", one a line
        said = [w.strip() for w in re.findall(r" : '(.*?)'\s*(?:\n|$)", text, re.DOTALL)]
        placed = [m for m in (re.match(r".*?:(\d+):\d+: (.*)", w) for w in said) if m]  # the parser's, with its line
        line, what = ((int(placed[0][1]), placed[0][2]) if placed else
                      (None, said[0] if said else " ".join(text.split())))
        raise MocapFormatError(path, line, f"not a USD file ({what[:160]})") from None
    if stage is None:
        raise MocapFormatError(path, None, "not a USD file")
    return stage


def _skeletons(stage) -> list:
    from pxr import Usd, UsdSkel
    return [UsdSkel.Skeleton(p) for p in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies())
            if p.IsA(UsdSkel.Skeleton)]


def _time_samples(query) -> list[float]:
    animation = query.GetAnimQuery()
    return list(animation.GetJointTransformTimeSamples()) if animation else []


def _contents(stage, skeletons, cache) -> list[dict]:
    rate = stage.GetTimeCodesPerSecond()
    out = []
    for skeleton in skeletons:
        samples = _time_samples(cache.GetSkelQuery(skeleton))
        frames = int(round(max(samples) - min(samples))) + 1 if samples else 1
        out.append({"name": str(skeleton.GetPath()), "frames": frames, "frame_rate_hz": round(rate, 6)})
    return out


def contents_of(path: str | os.PathLike) -> list[dict]:
    """Every skeleton of a USD stage (by prim path) with its animation's frames and rate."""
    from pxr import UsdSkel
    path = os.fspath(path)
    stage = _stage(path)
    with _quiet():
        return _contents(stage, _skeletons(stage), UsdSkel.Cache())


def _matrices(values) -> np.ndarray:
    """Gf matrices (row vectors, translation in the last row) as column-vector (..., 4, 4) arrays."""
    return np.swapaxes(np.asarray(values, dtype=float), -1, -2)


def read_usd(path: str | os.PathLike, strict: bool = False, member: str | None = None,
             fps: float | None = None) -> Scene:
    """Read a USD stage's skeletal animation into the scene model (see the module docstring):
    the skeleton ``member`` (a prim name or path; the one with the most joints by default), sampled
    at ``fps`` or the stage's time codes. Nothing is repaired, so ``strict`` changes nothing."""
    from pxr import Tf
    path = os.fspath(path)
    stage = _stage(path)
    try:
        with _quiet():  # USD's warnings on what is refused below (an invalid topology)
            return _read(path, stage, member, fps)
    except UnicodeDecodeError:
        raise MocapFormatError(path, None, "a name or token in it is not UTF-8 text") from None
    except Tf.ErrorException:  # a value USD cannot read where it is asked for (a damaged binary file)
        raise MocapFormatError(path, None, "its skeleton or animation cannot be read (a damaged file)") from None


def _read(path: str, stage, member: str | None, fps: float | None) -> Scene:
    from pxr import Usd, UsdGeom, UsdSkel
    skeletons = _skeletons(stage)
    if not skeletons:
        raise MocapFormatError(path, None, "no skeleton: no UsdSkel Skeleton prim")
    cache = UsdSkel.Cache()
    contents = _contents(stage, skeletons, cache)
    notes = []
    if member is not None:
        chosen = [s for s in skeletons if member in (str(s.GetPath()), s.GetPrim().GetName())]
        if not chosen:
            raise MocapFormatError(path, None, f"no skeleton {member!r} (it holds "
                                               f"{', '.join(repr(c['name']) for c in contents)})")
        skeleton = chosen[0]
    else:
        skeleton = max(skeletons, key=lambda s: len(s.GetJointsAttr().Get() or []))
        if len(skeletons) > 1:
            notes.append(f"{path}: holds {len(skeletons)} skeletons ({', '.join(c['name'] for c in contents)}); "
                         f"read {str(skeleton.GetPath())!r} (choose one as FILE#NAME)")
    query = cache.GetSkelQuery(skeleton)
    joints = list(skeleton.GetJointsAttr().Get() or [])
    if not query or not joints:
        raise MocapFormatError(path, None, f"the skeleton {str(skeleton.GetPath())!r} has no valid joints "
                                           "(its joint paths must name each joint's parent before it)")
    topology = query.GetTopology()
    order = [str(j) for j in query.GetJointOrder()]
    parents = np.array([topology.GetParent(k) for k in range(len(order))], dtype=int)
    if np.any(parents >= np.arange(len(order))):
        raise MocapFormatError(path, None, "a joint comes before its parent in the skeleton's joints")

    samples = _time_samples(query)
    code_rate = stage.GetTimeCodesPerSecond()
    if not 0.1 <= code_rate <= 10000:
        raise MocapFormatError(path, None, f"implausible timeCodesPerSecond {code_rate}")
    rate = float(fps) if fps else float(code_rate)
    first, last = (min(samples), max(samples)) if samples else (stage.GetStartTimeCode(), stage.GetStartTimeCode())
    step = code_rate / rate
    frames = int(round((last - first) / step)) + 1
    if frames > min(MAX_FRAMES, 4 * len(samples) * max(1.0, 1.0 / step) + 3600):
        raise MocapFormatError(path, None, f"the animation spans {frames} frames but holds only {len(samples)} time samples")
    local = np.empty((frames, len(order), 4, 4))
    for k in range(frames):
        values = query.ComputeJointLocalTransforms(Usd.TimeCode(first + k * step))
        if values is None or len(values) != len(order):
            raise MocapFormatError(path, None, f"the joints' transforms cannot be computed at time code {first + k * step:g}")
        local[k] = _matrices(values)
    placed = _matrices(UsdGeom.Xformable(skeleton.GetPrim()).ComputeLocalToWorldTransform(Usd.TimeCode(first)))
    if not np.all(np.isfinite(local)) or np.abs(local).max(initial=0) > LARGEST_VALUE or not np.all(np.isfinite(placed)):
        raise MocapFormatError(path, None, f"the joints' transforms are not finite numbers up to {LARGEST_VALUE:g}")
    world = np.empty_like(local)
    for k, p in enumerate(parents):
        world[:, k] = (placed if p < 0 else world[:, p]) @ local[:, k]
    unit = UsdGeom.GetStageMetersPerUnit(stage) * 100.0
    if not 1e-6 <= unit <= 1e6:
        raise MocapFormatError(path, None, f"implausible metersPerUnit {unit / 100}")
    axes = (Z_UP if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else np.eye(3)) * unit
    positions, rotations = rigid(world, axes)
    authored = skeleton.GetJointNamesAttr().Get()
    names = ([str(n) for n in authored] if authored is not None and len(authored) == len(joints)
             else [j.rsplit("/", 1)[-1] for j in order])
    if authored is not None and len(authored) == len(joints):  # jointNames follow joints, the order may differ
        by_path = dict(zip(map(str, joints), names))
        names = [by_path.get(j, j.rsplit("/", 1)[-1]) for j in order]
    marked = skeleton.GetPrim().GetAttribute(END_SITES)
    listed = {int(i) for i in (marked.Get() or [])} if marked and marked.HasValue() else set()
    has_children = np.zeros(len(order), dtype=bool)
    has_children[[p for p in parents if p >= 0]] = True
    end_sites = [k for k in sorted(listed) if 0 <= k < len(order) and parents[k] >= 0 and not has_children[k]]
    layouts = [(BVH_ORDER, False, None) for _ in order]
    scene = world_scene(path if member is None else f"{path}#{member}", names, parents, positions, rotations, rate,
                        layouts, end_sites, notes)
    scene.contents = contents if len(contents) > 1 else []
    return scene


def _joint_paths(skeleton) -> list[str]:
    """Each joint's path (its ancestors' then its own name, made valid and unique among its siblings)."""
    paths, used = [], set()
    for j, name in enumerate(skeleton.names):
        element = re.sub(r"[^A-Za-z0-9_]", "_", name) or "joint"
        if element[0].isdigit():
            element = "_" + element
        parent = skeleton.parents[j]
        prefix = paths[parent] + "/" if parent >= 0 else ""
        candidate, n = prefix + element, 1
        while candidate in used:
            n += 1
            candidate = f"{prefix}{element}_{n}"
        used.add(candidate)
        paths.append(candidate)
    return paths


def write_usd(scene: Scene, path: str | os.PathLike) -> None:
    """Write a scene as USD skeletal animation (see the module docstring)."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt
    path = os.fspath(path)
    skeleton, motion = scene.skeleton, scene.motion
    frames = motion.frame_count
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    stage.SetTimeCodesPerSecond(motion.frame_rate_hz)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(max(frames - 1, 0))
    root = UsdSkel.Root.Define(stage, "/Take")
    stage.SetDefaultPrim(root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, "/Take/Skeleton")
    paths = _joint_paths(skeleton)
    names = list(skeleton.names)
    parents = list(skeleton.parents)
    offsets = list(skeleton.offsets)
    for e, (parent, offset) in enumerate(zip(skeleton.end_site_parents, skeleton.end_site_offsets)):
        names.append(f"{skeleton.names[parent]}_end")
        parents.append(int(parent))
        offsets.append(offset)
        paths.append(f"{paths[parent]}/end{'' if e == 0 else e}" if f"{paths[parent]}/end" in paths
                     else f"{paths[parent]}/end")
    joints = Vt.TokenArray(paths)
    skel.CreateJointsAttr(joints)
    skel.CreateJointNamesAttr(Vt.TokenArray(names))
    moved, turned = local_motion(scene)  # the End Sites after the joints: their offsets, no rotation
    ends = len(names) - skeleton.joint_count
    translations = np.concatenate([moved, np.repeat(skeleton.end_site_offsets[None], frames, axis=0)], axis=1)
    quaternions = np.concatenate([turned, np.tile([0.0, 0.0, 0.0, 1.0], (frames, ends, 1))], axis=1)  # x, y, z, w
    rest = [Gf.Matrix4d(1.0).SetTranslate(Gf.Vec3d(*map(float, offsets[j]))) for j in range(len(names))]
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray(rest))
    world_rest = []
    for j, p in enumerate(parents):
        world_rest.append(rest[j] * world_rest[p] if p >= 0 else rest[j])  # row vectors: child * parent
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(world_rest))
    skel.GetPrim().CreateAttribute(END_SITES, Sdf.ValueTypeNames.IntArray).Set(
        Vt.IntArray(list(range(skeleton.joint_count, len(names)))))
    animation = UsdSkel.Animation.Define(stage, "/Take/Skeleton/Animation")
    animation.CreateJointsAttr(joints)
    t_attr, r_attr, s_attr = (animation.CreateTranslationsAttr(), animation.CreateRotationsAttr(),
                              animation.CreateScalesAttr())
    ones = Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * len(names))
    wxyz = np.ascontiguousarray(quaternions[..., [3, 0, 1, 2]], dtype=np.float32)
    for k in range(frames):
        t_attr.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(translations[k], dtype=np.float32)), k)
        r_attr.Set(Vt.QuatfArray([Gf.Quatf(*map(float, q)) for q in wxyz[k]]), k)
    s_attr.Set(ones)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([animation.GetPath()])
    if not stage.GetRootLayer().Export(path):
        raise OSError(f"{path}: USD could not write it")
