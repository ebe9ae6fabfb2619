"""Canonical joints: map any skeleton's joints to one shared set of names.

The tree's shape finds the body parts (the joint where the legs and the spine branch is the hips,
a joint named hips first, as control rigs can fork above it; the joint where the arms and the neck
branch is the chest); names decide, along each limb, which joint is which (``LeftUpLeg``,
``UpperLeg_L``, ``LThigh``, ``lfemur``, ``l_hip`` all say thigh), and where a name says nothing,
bone lengths do. Left and right come from the names, or from the
posed geometry (the body's left is up x forward, forward being where the feet point). Joints that
get no canonical name are reported, never guessed.
"""

from __future__ import annotations

import os
import re
from types import SimpleNamespace
from dataclasses import dataclass, field

import numpy as np

from .kinematics import axis_label, forward_kinematics, rest_positions, up_axis
from .scene import Motion, Scene, Skeleton

ARM_ROLES = ("shoulder", "upper_arm", "forearm", "hand")
LEG_ROLES = ("thigh", "shin", "foot", "toe")
SIDES = ("left", "right")
CANONICAL_JOINTS = ("hips", "spine", "chest", "neck", "head") + tuple(
    f"{side}_{role}" for side in SIDES for role in ARM_ROLES + LEG_ROLES)
CORE_JOINTS = ("hips", "chest", "head") + tuple(
    f"{side}_{role}" for side in SIDES for role in ("thigh", "shin", "foot", "upper_arm", "forearm", "hand"))

# Patterns on a joint's stem (its name lower-cased, without side, namespace, separators, digits).
# Along a limb, roles are taken in order, so "shoulder" after a "collar" is the upper arm (CMU).
_ROLE_PATTERNS = {
    "shoulder": r"collar|clavicle|shoulder|scapula",
    "upper_arm": r"upperarm|uparm|^arm$|humerus|shoulder",
    "forearm": r"forearm|lowerarm|lowarm|loarm|elbow|radius|ulna",
    "hand": r"hand|wrist|palm",
    "thigh": r"upleg|upperleg|thigh|femur|^hip$",
    "shin": r"^leg$|lowerleg|lowleg|loleg|knee|shin|tibia|calf",
    "foot": r"foot|ankle",
    "toe": r"toe",
}
_LEG_WORDS = re.compile(r"leg|thigh|femur|knee|shin|tibia|calf|foot|ankle|toe")
_ARM_OR_HEAD_WORDS = re.compile(r"arm|hand|wrist|elbow|shoulder|collar|clavicle|finger|thumb|neck|head")
_BODY_WORDS = re.compile(r"(thigh|femur|hip|upleg|leg|knee|shin|tibia|foot|ankle|toe|collar|clavicle|"
                         r"shoulder|humerus|uparm|arm|forearm|elbow|radius|hand|wrist|finger|thumb)")


def name_side(name: str) -> str | None:
    """'left', 'right' or None, from a joint name's side token (Left, _L, L prefix, l_, lhand)."""
    tokens = _tokens(name)
    for token in tokens:
        low = token.lower()
        if low in ("left", "l"):
            return "left"
        if low in ("right", "r"):
            return "right"
    first = tokens[0] if tokens else ""
    if first[:1] in ("l", "r") and first[1:] and _BODY_WORDS.fullmatch(first[1:]):
        return "left" if first[0] == "l" else "right"
    return None


def name_stem(name: str) -> str:
    """A joint name reduced to its body-part words: ``mixamorig:LeftUpLeg`` -> ``upleg``."""
    tokens = _tokens(name)
    kept = [t for t in tokens if t.lower() not in ("left", "right", "l", "r") and not t.isdigit()]
    stem = "".join(kept).lower()
    if name_side(name) and tokens and tokens == kept and stem[:1] in "lr" and _BODY_WORDS.fullmatch(stem[1:]):
        stem = stem[1:]  # lhand, rfemur
    return stem


def _without_common_prefix(names: list[str]) -> list[str]:
    """Names without the prefix every one of them shares up to a separator (``Character1_`` of a
    HumanIK rig), so ``Character1_LeftArm`` reads as ``LeftArm``."""
    prefix = os.path.commonprefix(names) if len(names) > 1 else ""
    cut = max(prefix.rfind(c) for c in "_ .|-:") + 1
    if cut <= 0 or any(len(n) <= cut for n in names):
        return list(names)
    return [n[cut:] for n in names]


def _tokens(name: str) -> list[str]:
    base = name.split(":")[-1]
    return re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+", base)


@dataclass
class JointMapping:
    """Canonical name -> joint name, with how each was found and what stayed unmapped."""

    joints: dict[str, str]
    unmapped: list[str] = field(default_factory=list)
    methods: dict[str, str] = field(default_factory=dict)  # canonical -> "name", "topology" or "annotation"
    up_axis: str | None = None  # "+Y", "-Z", ...: head above feet over the take

    @property
    def missing(self) -> list[str]:
        return [c for c in CANONICAL_JOINTS if c not in self.joints]

    @property
    def missing_core(self) -> list[str]:
        return [c for c in CORE_JOINTS if c not in self.joints]

    def indices(self, skeleton: Skeleton) -> dict[str, int]:
        return {c: skeleton.index(j) for c, j in self.joints.items()}


def reference_positions(scene: Scene, max_frames: int = 64) -> np.ndarray:
    """FK positions (F, J + E, 3) on up to ``max_frames`` evenly spread frames (the rest pose if none)."""
    frames = scene.motion.frame_count
    if frames == 0:
        return rest_positions(scene.skeleton)[None]
    picked = np.unique(np.linspace(0, frames - 1, min(frames, max_frames)).astype(int))
    sub = Motion(scene.motion.frame_time_s, scene.motion.values[picked])
    return forward_kinematics(scene.skeleton, sub)


class _Tree:
    def __init__(self, skeleton: Skeleton, positions: np.ndarray):
        self.skeleton = skeleton
        self.positions = positions
        joints = skeleton.joint_count
        self.children = [[] for _ in range(joints)]
        for j, p in enumerate(skeleton.parents):
            if p >= 0:
                self.children[p].append(j)
        self.ends = [[] for _ in range(joints)]
        for e, p in enumerate(skeleton.end_site_parents):
            self.ends[p].append(joints + e)
        self.size = np.ones(joints, dtype=int)
        for j in range(joints - 1, -1, -1):
            if skeleton.parents[j] >= 0:
                self.size[skeleton.parents[j]] += self.size[j]

    def bone_length(self, a: int, b: int) -> float:
        return float(np.median(np.linalg.norm(self.positions[:, b] - self.positions[:, a], axis=1)))

    def chain(self, start: int) -> tuple[list[int], int]:
        """The longest path (by bone length) from ``start`` to a leaf: its joints and its end point."""
        best: dict[int, tuple[float, list[int], int]] = {}

        def walk(j: int) -> tuple[float, list[int], int]:
            if j in best:
                return best[j]
            options = [(self.bone_length(j, e), [j], e) for e in self.ends[j]] or [(0.0, [j], j)]
            for c in self.children[j]:
                length, path, end = walk(c)
                options.append((length + self.bone_length(j, c), [j] + path, end))
            best[j] = max(options, key=lambda o: o[0])
            return best[j]

        _, path, end = walk(start)
        return path, end

    def subtree_points(self, j: int) -> list[int]:
        out, todo = [], [j]
        while todo:
            k = todo.pop()
            out.append(k)
            out.extend(self.ends[k])
            todo.extend(self.children[k])
        return out


UP_AXES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


def parse_up(text: str) -> str:
    """An up axis as the user writes it (``+Y``, ``y``, ``-z``) in :data:`UP_AXES`' form, or
    ValueError naming the ones there are."""
    label = str(text).strip().upper()
    label = label if label[:1] in "+-" else "+" + label
    if label not in UP_AXES:
        raise ValueError(f"up axis: one of {', '.join(UP_AXES)}, got {text!r}")
    return label


def map_joints(scene: Scene, positions: np.ndarray | None = None, up: str | None = None) -> JointMapping:
    """Map a scene's joints to :data:`CANONICAL_JOINTS` (see the module docstring for how).
    ``up``: the world's up axis (:data:`UP_AXES`) where the user knows it (a take that lies or
    crawls, where the head is not above the feet), else found from the motion."""
    skeleton = scene.skeleton
    if positions is None:
        positions = reference_positions(scene)
    tree = _Tree(skeleton, positions)
    joints: dict[str, int] = {}
    methods: dict[str, str] = {}
    words = SimpleNamespace(names=_without_common_prefix(skeleton.names))  # what the names say

    # Helper and soft-tissue bones (a breast, a twist joint) are single leaves on the trunk: a fork
    # counts only branches of two or more joints, and the chest needs two of three or more (arms).
    def branches(j: int, joints: int) -> list[int]:
        return sorted((c for c in tree.children[j] if tree.size[c] >= joints), key=lambda c: -tree.size[c])

    def not_a_leg(b: int) -> bool:  # its names say arm or head, never leg: the rig has no legs here
        stems = [name_stem(words.names[k]) for k in tree.subtree_points(b) if k < skeleton.joint_count]
        return any(map(_ARM_OR_HEAD_WORDS.search, stems)) and not any(map(_LEG_WORDS.search, stems))

    def named_hips(j: int) -> bool:
        return name_stem(words.names[j]) in ("hips", "hip", "pelvis")

    trunk = _trunk(skeleton.joint_count, branches, not_a_leg, named_hips)
    if trunk is None:
        return _finish(skeleton, joints, methods)
    hips, spine_branch, leg_branches = trunk
    joints["hips"], methods["hips"] = hips, "topology"
    legs = [tree.chain(b) for b in leg_branches]
    if up is None:
        axis, sign = up_axis(positions, np.array(tree.subtree_points(spine_branch)),
                             np.array([end for _, end in legs]))
    else:
        label = parse_up(up)
        axis, sign = "XYZ".index(label[1]), 1 if label[0] == "+" else -1
    up = np.zeros(3)
    up[axis] = sign
    up_label = axis_label(axis, sign)

    chest = None
    j = spine_branch  # up the trunk by its largest branch (the longest bone path may end in a helper)
    while tree.children[j]:
        if len(tree.children[j]) >= 3 and len(branches(j, 3)) >= 2:
            chest = j
            break
        j = max(tree.children[j], key=lambda c: tree.size[c])
    arms: list[tuple[list[int], int]] = []
    if chest is not None:
        joints["chest"], methods["chest"] = chest, "topology"
        if spine_branch != chest:
            joints["spine"], methods["spine"] = spine_branch, "topology"
        kids = tree.children[chest]
        chains = {c: tree.chain(c) for c in kids}
        named = [c for c in kids if any(re.search("neck|head", name_stem(words.names[k])) for k in chains[c][0])]
        if len(named) == 1:
            neck_branch = named[0]
        else:  # the arms are the most alike pair of branches; the neck is the branch left over
            length = {c: tree.bone_length(c, chains[c][1]) + 1e-9 for c in kids}
            pairs = [(a, b) for i, a in enumerate(kids) for b in kids[i + 1:]]
            a, b = min(pairs, key=lambda p: abs(tree.size[p[0]] - tree.size[p[1]])
                       + abs(length[p[0]] - length[p[1]]) / max(length[p[0]], length[p[1]]))
            rest = [c for c in kids if c not in (a, b)]
            neck_branch = max(rest, key=lambda c: float(np.mean(positions[:, chains[c][1]] @ up)))
        arm_branches = sorted((c for c in kids if c != neck_branch), key=lambda c: -tree.size[c])[:2]
        arms = [tree.chain(b) for b in arm_branches]
        _map_neck(words, chains[neck_branch][0], joints, methods, tree)

    # Roles along each limb, then sides.
    leg_roles = [_limb_roles(words, tree, path, end, LEG_ROLES) for path, end in legs]
    arm_roles = [_limb_roles(words, tree, path, end, ARM_ROLES) for path, end in arms]
    forward = _forward_direction(positions, leg_roles, legs, up)
    for limbs, anchor in ((leg_roles, "thigh"), (arm_roles, "upper_arm")):
        if len(limbs) != 2 or not all(limbs):  # a limb with no joint found stays unmapped
            continue
        sides = _sides(words, positions, limbs, anchor, up, forward)
        for roles, side in zip(limbs, sides):
            for role, (j, method) in roles.items():
                joints[f"{side}_{role}"], methods[f"{side}_{role}"] = j, method
    return _finish(skeleton, joints, methods, up_label)


def _trunk(joint_count: int, branches, not_a_leg, named_hips) -> tuple[int, int, list[int]] | None:
    """The pelvis, the spine's first joint and the two legs' first joints, or None.

    A joint named hips or pelvis where three branches meet; else the first joint (parents come
    first) where three branches meet, a leg being three joints or more (thigh, shin, foot: IK
    targets and props of one or two joints are not legs); or, on rigs that split the fork (a root
    holding the spine and a hips joint holding the legs), the first joint with two branches one of
    which forks into two legs: that one is the pelvis. A fork whose "legs" are named arms or a
    head (the chest of an upper-body rig) is not the pelvis.
    """
    def fork(j: int) -> tuple[int, int, list[int]] | None:
        kids = branches(j, 3)
        if len(kids) >= 3 and not any(map(not_a_leg, kids[1:3])):
            return j, kids[0], kids[1:3]
        return None

    for j in filter(named_hips, range(joint_count)):  # an IK control rig can fork above the body
        if (found := fork(j)) is not None:
            return found
    for j in range(joint_count):
        if (found := fork(j)) is not None:
            return found
        kids = branches(j, 2)
        if len(kids) == 2:
            spine, pelvis = kids
            legs = branches(pelvis, 3)
            if len(legs) == 2 and len(branches(spine, 2)) != 2 and not any(map(not_a_leg, legs)):
                return pelvis, spine, legs
    return None


def _map_neck(skeleton, path, joints, methods, tree=None):
    """The head (a joint named so, not a forehead; else the first joint of the neck's chain that
    holds a face rig, three or more branches: Rigify's DEF-spine.006; else the chain's end) and the
    neck before it."""
    stems = [name_stem(skeleton.names[j]) for j in path]
    head = next((j for j, s in zip(path, stems) if re.search(r"(?<!fore)head", s)), None)
    method = "name"
    if head is None:
        face = [j for j in path if tree is not None and len(tree.children[j]) >= 3]
        head, method = (face[0] if face else path[-1]), "topology"
    joints["head"], methods["head"] = head, method
    before = path[:path.index(head)]
    neck = next((j for j in before if "neck" in name_stem(skeleton.names[j])), None)
    if neck is not None:
        joints["neck"], methods["neck"] = neck, "name"
    elif before:
        joints["neck"], methods["neck"] = before[0], "topology"


def _limb_roles(skeleton, tree, path, end, roles) -> dict[str, tuple[int, str]]:
    """Assign ``roles`` (in body order) to joints of one limb chain: by name, then by bone length."""
    found: dict[str, tuple[int, str]] = {}
    next_role = 0
    previous = None
    points = path + [end] if end != path[-1] else path
    limb = sum(tree.bone_length(a, b) for a, b in zip(points, points[1:]))
    for j in path:
        stem = name_stem(skeleton.names[j])
        if previous and stem == previous[1]:
            # a helper and its bone share a name and a place (__UpLeg_L, UpLeg_L): the bone; a bone cut
            # in segments shares only the name (Rigify's DEF-thigh.L, DEF-thigh.L.001): its first
            if tree.bone_length(found[previous[0]][0], j) < 0.05 * limb:
                found[previous[0]] = (j, "name")
            continue
        previous = None
        for r in range(next_role, len(roles)):
            if re.search(_ROLE_PATTERNS[roles[r]], stem):
                found[roles[r]] = (j, "name")
                next_role = r + 1
                previous = (roles[r], stem)
                break
    for before, skipped, after in zip(roles, roles[1:], roles[2:]):
        # names that skip a role between a joint and its child (Kinect's ShoulderLeft -> ElbowLeft, no
        # clavicle): the first holds the skipped role when its name allows it (a shoulder is an upper arm)
        if before in found and after in found and skipped not in found:
            j = found[before][0]
            if path.index(found[after][0]) == path.index(j) + 1 and re.search(
                    _ROLE_PATTERNS[skipped], name_stem(skeleton.names[j])):
                found[skipped] = found.pop(before)
    lengths = [tree.bone_length(a, b) for a, b in zip(points, points[1:])]
    if len(lengths) >= 2:
        if roles is LEG_ROLES:  # thigh and shin are the two long bones in a row
            start = int(np.argmax([a + b for a, b in zip(lengths, lengths[1:])]))
        else:  # the upper arm is the longest bone (a clavicle can outdo the forearm); the shoulder before it
            start = (int(np.argmax(lengths[:-1])) if len(lengths) > 2 else 0) - 1
        taken = {j for j, _ in found.values()}
        for r, role in enumerate(roles):
            k = start + r
            if role not in found and 0 <= k < len(path) and path[k] not in taken:
                found[role] = (path[k], "topology")
    return found


def _forward_direction(positions, leg_roles, legs, up) -> np.ndarray:
    """Where the body faces, averaged over the take, flattened onto the ground plane.

    Knees bend forward and feet point forward; the knee alone is the steadier cue (Bandai-Namco's
    foot bones point down when the actor is on their toes), the feet help when legs are straight.
    """
    vectors = []
    for roles, (path, end) in zip(leg_roles, legs):
        if {"thigh", "shin", "foot"} <= roles.keys():
            hip, knee, ankle = (positions[:, roles[r][0]] for r in ("thigh", "shin", "foot"))
            vectors.append(knee - (hip + ankle) / 2)
            vectors.append(positions[:, end] - ankle)
    if not vectors:
        return np.zeros(3)
    forward = np.mean(vectors, axis=(0, 1))
    return forward - up * (forward @ up)


def _sides(skeleton, positions, limbs, anchor, up, forward) -> list[str]:
    """Left/right for a pair of limbs: from names if they agree on opposite sides, else geometry."""
    votes = []
    for roles in limbs:
        sides = [name_side(skeleton.names[j]) for j, _ in roles.values()]
        sides = [s for s in sides if s]
        votes.append(max(set(sides), key=sides.count) if sides else None)
    if set(votes) == {"left", "right"}:
        return votes
    left = np.cross(up, forward)
    a, b = (roles.get(anchor, next(iter(roles.values())))[0] for roles in limbs)
    lateral = float(np.mean((positions[:, a] - positions[:, b]) @ left))
    return ["left", "right"] if lateral >= 0 else ["right", "left"]


def _finish(skeleton, joints, methods, up_label=None) -> JointMapping:
    used = set(joints.values())
    return JointMapping(
        joints={c: skeleton.names[joints[c]] for c in CANONICAL_JOINTS if c in joints},
        unmapped=[n for j, n in enumerate(skeleton.names) if j not in used],
        methods={c: methods[c] for c in CANONICAL_JOINTS if c in methods},
        up_axis=up_label,
    )
