"""Canonical joint mapping: name patterns, one real take per skeleton family, the topology fallback."""

from __future__ import annotations

import dataclasses

import numpy as np

import pytest
from scipy.spatial.transform import Rotation

from conftest import SAMPLES, sample, shared_bvh_files
from mocapclass import Scene, read_bvh
from mocapclass.body.canonical import CORE_JOINTS, map_joints, name_side, name_stem


@pytest.mark.parametrize("name, side, stem", [
    ("LeftUpLeg", "left", "upleg"), ("UpperLeg_L", "left", "upperleg"), ("mixamorig:LeftUpLeg", "left", "upleg"),
    ("LThigh", "left", "thigh"), ("l_hip", "left", "hip"), ("lfemur", "left", "femur"),
    ("RightForeArm", "right", "forearm"), ("rhand", "right", "hand"), ("Hand_R", "right", "hand"),
    ("LeftShoulder1", "left", "shoulder"), ("LHipJoint", "left", "hipjoint"),
    ("lowerback", None, "lowerback"), ("Hips", None, "hips"), ("joint_Root", None, "jointroot"),
])
def test_name_side_and_stem(name, side, stem):
    assert name_side(name) == side
    assert name_stem(name) == stem


def _core(prefix_pairs):
    """Expand {role: (left name, right name)} plus centre joints into a canonical -> joint dict."""
    out = {}
    for role, value in prefix_pairs.items():
        if isinstance(value, tuple):
            out[f"left_{role}"], out[f"right_{role}"] = value
        else:
            out[role] = value
    return out


# CMU (01_01), m21, Xia and woody2 all use the MotionBuilder-style names
CMU_STYLE = _core({
    "hips": "Hips", "chest": "Spine1", "head": "Head", "thigh": ("LeftUpLeg", "RightUpLeg"),
    "shin": ("LeftLeg", "RightLeg"), "foot": ("LeftFoot", "RightFoot"),
    "upper_arm": ("LeftArm", "RightArm"), "forearm": ("LeftForeArm", "RightForeArm"),
    "hand": ("LeftHand", "RightHand")})
FAMILIES = {
    "bandai": ("dataset-1_walk_normal_001.bvh", _core({
        "hips": "Hips", "chest": "Chest", "head": "Head", "thigh": ("UpperLeg_L", "UpperLeg_R"),
        "shin": ("LowerLeg_L", "LowerLeg_R"), "foot": ("Foot_L", "Foot_R"),
        "upper_arm": ("UpperArm_L", "UpperArm_R"), "forearm": ("LowerArm_L", "LowerArm_R"),
        "hand": ("Hand_L", "Hand_R")})),
    "cmu": ("cmu_01_01_forward_jumps_turn_around_frames160-319.bvh", CMU_STYLE),
    "m21": ("m21_walk.bvh", CMU_STYLE),
    "xia": ("xia_angry_13_000.bvh", CMU_STYLE),
    "woody2": ("snu_wd2_WalkForwardNormal00.bvh", CMU_STYLE),
}

# CMU 131: "LeftShoulder" is the upper arm (after "LeftCollar"), "LeftHip" the thigh, "LeftWrist" the hand.
CMU_131 = _core({
    "hips": "Hips", "chest": "Chest2", "head": "Head", "thigh": ("LeftHip", "RightHip"),
    "shin": ("LeftKnee", "RightKnee"), "foot": ("LeftAnkle", "RightAnkle"),
    "upper_arm": ("LeftShoulder", "RightShoulder"), "forearm": ("LeftElbow", "RightElbow"),
    "hand": ("LeftWrist", "RightWrist")})


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_core_joints_of_each_family(family):
    take, expected = FAMILIES[family]
    mapping = map_joints(read_bvh(sample(take)))
    assert {c: mapping.joints.get(c) for c in CORE_JOINTS} == expected
    assert mapping.up_axis == "+Y"


def test_core_joints_of_cmu_131(shared):
    mapping = map_joints(read_bvh(shared / "cmu" / "cmu_131_01_start_walk_stop.bvh"))
    assert {c: mapping.joints.get(c) for c in CORE_JOINTS} == CMU_131
    assert {"LHipJoint", "lhand", "LFingers"} <= set(mapping.unmapped)


def test_unmapped_joints_are_reported_not_guessed():
    mapping = map_joints(read_bvh(sample("xia_angry_13_000.bvh")))
    assert {"LHipJoint", "RHipJoint", "LeftFingerBase", "LThumb"} <= set(mapping.unmapped)
    assert not set(mapping.unmapped) & set(mapping.joints.values())


def _anonymised(scene: Scene) -> Scene:
    names = [f"joint{i}" for i in range(scene.skeleton.joint_count)]
    return Scene(dataclasses.replace(scene.skeleton, names=names), scene.motion, scene.source_path)


def _by_index(scene, mapping):
    return {c: scene.skeleton.index(j) for c, j in mapping.joints.items()}


@pytest.mark.parametrize("path", sorted(SAMPLES.glob("*.bvh")), ids=lambda p: p.name)
def test_topology_alone_finds_the_same_joints_and_sides(path):
    """With every name replaced by 'jointN', shape and geometry must still give the same mapping."""
    scene = read_bvh(path)
    anonymous = _anonymised(scene)
    named, blind = map_joints(scene), map_joints(anonymous)
    assert _by_index(anonymous, blind) == _by_index(scene, named)
    assert all(method == "topology" for method in blind.methods.values())


def test_z_up_take_maps_the_same():
    """Turn a real take onto its back (Y-up to Z-up) through its root channels."""
    scene = read_bvh(sample("xia_angry_13_000.bvh"))
    values = scene.motion.values.copy()
    turn = Rotation.from_euler("X", 90, degrees=True)
    values[:, 0:3] = turn.apply(values[:, 0:3])
    root = Rotation.from_euler("ZYX", values[:, 3:6], degrees=True)
    values[:, 3:6] = (turn * root).as_euler("ZYX", degrees=True)
    z_up = Scene(scene.skeleton, dataclasses.replace(scene.motion, values=values), scene.source_path)
    mapping, original = map_joints(z_up), map_joints(scene)
    assert mapping.up_axis == "+Z"
    assert mapping.joints == original.joints


@pytest.mark.parametrize("path", shared_bvh_files(), ids=lambda p: p.name)
def test_all_core_joints_on_every_shared_take(path, shared):
    scene = read_bvh(path)
    mapping = map_joints(scene)
    assert mapping.missing_core == []
    # sides: a left joint's name never carries a right side token, and vice versa
    for canonical, joint in mapping.joints.items():
        side = canonical.split("_")[0]
        if side in ("left", "right"):
            assert name_side(joint) in (side, None), (canonical, joint)


def test_take_without_frames_maps_from_its_rest_pose():
    scene = read_bvh(sample("xia_angry_13_000.bvh"))
    empty = Scene(scene.skeleton, dataclasses.replace(scene.motion, values=scene.motion.values[:0]),
                  scene.source_path)
    assert map_joints(empty).joints == map_joints(scene).joints


def test_any_tree_gets_a_mapping_or_a_named_refusal():
    """Random joint trees (synthetic: this is about the mapping's control flow, not about bodies),
    some with humanoid names, never make the mapping raise; the ones that lack core joints say which."""
    from mocapclass.body.canonical import CANONICAL_JOINTS
    from mocapclass.body.scene import Motion, Skeleton

    rng = np.random.default_rng(14)
    words = ["Hips", "Spine", "Chest", "Neck", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg",
             "RightLeg", "RightFoot", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm",
             "RightHand", "Breast", "Twist", "finger", "Bone", "joint"]
    for case in range(300):
        joints = int(rng.integers(1, 60))
        parents = [-1] + [int(rng.integers(0, j)) for j in range(1, joints)]
        names = [f"{words[int(rng.integers(len(words)))]}{j}" for j in range(joints)]
        offsets = rng.normal(0, 10, (joints, 3)) * (rng.random((joints, 1)) > 0.1)
        channels = [("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")] + [
            ("Zrotation", "Xrotation", "Yrotation")] * (joints - 1)
        ends = [j for j in range(joints) if j not in parents and rng.random() < 0.5]
        skeleton = Skeleton(names, parents, offsets, channels, ends, rng.normal(0, 5, (len(ends), 3)))
        values = rng.normal(0, 20, (3, skeleton.channel_count))
        mapping = map_joints(Scene(skeleton, Motion(1 / 30, values), f"case{case}.bvh"))
        assert set(mapping.joints) <= set(CANONICAL_JOINTS)
        assert all(name in names for name in mapping.joints.values())
        assert set(mapping.missing_core) == set(CORE_JOINTS) - set(mapping.joints)


def _skeleton_scene(tree, name="rig.bvh") -> Scene:
    """A one-frame rest-pose scene from (name, offset, children) tuples (synthetic: a rig's layout)."""
    from mocapclass.body.scene import Motion, Skeleton

    names, parents, offsets = [], [], []

    def add(node, parent):
        names.append(node[0])
        parents.append(parent)
        offsets.append(node[1])
        me = len(names) - 1
        for child in node[2]:
            add(child, me)

    add(tree, -1)
    channels = [("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")] + [
        ("Zrotation", "Xrotation", "Yrotation")] * (len(names) - 1)
    skeleton = Skeleton(names, parents, np.array(offsets, float), channels, [], np.zeros((0, 3)))
    return Scene(skeleton, Motion(1 / 30, np.zeros((1, skeleton.channel_count))), name)


def _limb(names, offsets):
    node = (names[-1], offsets[-1], [])
    for name, offset in zip(names[-2::-1], offsets[-2::-1]):
        node = (name, offset, [node])
    return node


def test_kinect_layout_shoulder_without_clavicle_is_the_upper_arm():
    """Kinect SDK tools write ShoulderLeft -> ElbowLeft -> WristLeft -> HandLeft off the spine's top:
    no clavicle, so the joint named shoulder is the upper arm (CMU's LeftCollar -> LeftShoulder stays)."""
    arm = lambda side, s: _limb([f"Shoulder{side}", f"Elbow{side}", f"Wrist{side}", f"Hand{side}"],
                                [(18 * s, -5, 0), (28 * s, 0, 0), (25 * s, 0, 0), (8 * s, 0, 0)])
    leg = lambda side, s: _limb([f"Hip{side}", f"Knee{side}", f"Ankle{side}", f"Foot{side}"],
                                [(10 * s, -5, 0), (0, -42, 0), (0, -40, 0), (0, -5, 12)])
    tree = ("Hip", (0, 90, 0), [
        ("Spine", (0, 10, 0), [("ShoulderCenter", (0, 35, 0), [("Head", (0, 15, 0), []), arm("Left", 1),
                                                              arm("Right", -1)])]),
        leg("Left", 1), leg("Right", -1)])
    mapping = map_joints(_skeleton_scene(tree))
    assert mapping.missing_core == []
    assert [mapping.joints[f"left_{r}"] for r in ("upper_arm", "forearm", "hand", "thigh", "shin", "foot")] == [
        "ShoulderLeft", "ElbowLeft", "WristLeft", "HipLeft", "KneeLeft", "AnkleLeft"]
    assert "left_shoulder" not in mapping.joints


def test_ik_controls_above_the_hips_and_upper_body_rigs():
    """A control rig forking at the root (foot IK controls beside the body) maps the body's legs; an
    upper-body-only rig gets no legs from its arms."""
    arm = lambda side, s: _limb([f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand"],
                                [(8 * s, 28, 6), (26 * s, 0, 0), (47 * s, 0, 0), (52 * s, 0, 0)])
    leg = lambda side, s: _limb([f"{side}UpLeg", f"{side}Leg", f"{side}Foot", f"{side}Toes"],
                                [(20 * s, -6, 0), (0, -52, 0), (0, -60, 0), (0, -10, 30)])
    ik = lambda side, s: (f"{side}FootCtrl", (18 * s, 10, 20), [
        _limb([f"{side}HeelRoll", f"{side}ToeRoll", f"{side}FootIK"], [(7, 18, -2), (-3, 30, 0), (0, 24, 18)]),
        (f"{side}KneeCtrl", (-60, -58, 13), [(f"{side}KneeCtrl_end", (0, 33, 0), [])])])
    chest = ("Chest", (0, 30, 0), [("Neck", (0, 27, 0), [("Head", (0, 28, 0), [])]), arm("Left", 1),
                                   arm("Right", -1)])
    body = ("Hips", (0, 32, 0), [("Spine", (0, 32, 0), [chest]), leg("Left", 1), leg("Right", -1)])
    mapping = map_joints(_skeleton_scene(("Root", (0, 0, 0), [ik("Left", 1), ik("Right", -1), body])))
    assert mapping.missing_core == []
    assert mapping.joints["hips"] == "Hips" and mapping.joints["left_thigh"] == "LeftUpLeg"
    upper = map_joints(_skeleton_scene(("hip", (0, 90, 0), [("abdomen", (0, 10, 0), [chest])])))
    assert not any(c.endswith(("thigh", "shin", "foot")) for c in upper.joints)


def _rig(kind: str):
    """Layouts of common rigs (synthetic T-poses in cm): 3ds Max Biped, Unreal's mannequin, OptiTrack Motive."""
    if kind == "biped":  # the legs hang off the spine, a Footsteps node beside the pelvis
        arm = lambda s, k: _limb([f"Bip01 {s} {n}" for n in ("Clavicle", "UpperArm", "Forearm", "Hand", "Finger0")],
                                 [(3 * k, 0, 0), (15 * k, 0, 0), (28 * k, 0, 0), (25 * k, 0, 0), (5 * k, 0, 0)])
        leg = lambda s, k: _limb([f"Bip01 {s} {n}" for n in ("Thigh", "Calf", "Foot", "Toe0")],
                                 [(10 * k, 0, 0), (0, -44, 0), (0, -42, 0), (0, -6, 14)])
        neck = ("Bip01 Neck", (0, 20, 0), [arm("L", 1), arm("R", -1), ("Bip01 Head", (0, 8, 0), [])])
        spine = ("Bip01 Spine", (0, 5, 0), [leg("L", 1), leg("R", -1),
                                           ("Bip01 Spine1", (0, 15, 0), [("Bip01 Spine2", (0, 15, 0), [neck])])])
        return ("Bip01", (0, 95, 0), [("Bip01 Pelvis", (0, 0, 0), [spine]), ("Bip01 Footsteps", (0, -95, 0), [])]), {
            "left_thigh": "Bip01 L Thigh", "left_shin": "Bip01 L Calf", "left_upper_arm": "Bip01 L UpperArm",
            "head": "Bip01 Head"}
    if kind == "unreal":  # twist leaves on the limbs, IK bones under the root beside the pelvis
        arm = lambda s, k: _limb([f"{n}_{s}" for n in ("clavicle", "upperarm", "lowerarm", "hand", "index_01")],
                                 [(3 * k, 0, 0), (15 * k, 0, 0), (28 * k, 0, 0), (25 * k, 0, 0), (5 * k, 0, 0)])
        leg = lambda s, k: (f"thigh_{s}", (10 * k, 0, 0), [(f"thigh_twist_01_{s}", (0, -20, 0), []), (
            f"calf_{s}", (0, -44, 0), [(f"calf_twist_01_{s}", (0, -20, 0), []),
                                       (f"foot_{s}", (0, -42, 0), [(f"ball_{s}", (0, -6, 14), [])])])])
        top = ("spine_03", (0, 15, 0), [arm("l", 1), arm("r", -1), ("neck_01", (0, 15, 0), [("head", (0, 8, 0), [])])])
        pelvis = ("pelvis", (0, 95, 0), [("spine_01", (0, 10, 0), [("spine_02", (0, 15, 0), [top])]),
                                         leg("l", 1), leg("r", -1)])
        ik = [("ik_foot_root", (0, 0, 0), [("ik_foot_l", (10, 5, 0), []), ("ik_foot_r", (-10, 5, 0), [])]),
              ("ik_hand_root", (0, 0, 0), [("ik_hand_gun", (-50, 130, 0), [("ik_hand_r", (0, 0, 0), []),
                                                                           ("ik_hand_l", (20, 0, 10), [])])])]
        return ("root", (0, 0, 0), [pelvis, *ik]), {"hips": "pelvis", "left_shin": "calf_l",
                                                     "left_forearm": "lowerarm_l", "right_hand": "hand_r"}
    arm = lambda s, k: _limb([f"{s}{n}" for n in ("Shoulder", "UArm", "FArm", "Hand")],
                             [(3 * k, 18, 0), (15 * k, 0, 0), (28 * k, 0, 0), (25 * k, 0, 0)])
    leg = lambda s, k: _limb([f"{s}{n}" for n in ("Thigh", "Shin", "Foot", "Toe")],
                             [(10 * k, 0, 0), (0, -44, 0), (0, -42, 0), (0, -6, 14)])
    chest = ("Chest", (0, 20, 0), [("Neck", (0, 22, 0), [("Head", (0, 10, 0), [])]), arm("L", 1), arm("R", -1)])
    return ("Hip", (0, 95, 0), [("Ab", (0, 8, 0), [chest]), leg("L", 1), leg("R", -1)]), {
        "left_upper_arm": "LUArm", "left_forearm": "LFArm", "right_upper_arm": "RUArm", "left_thigh": "LThigh"}


@pytest.mark.parametrize("kind", ["biped", "unreal", "motive"])
def test_common_rig_layouts_map(kind):
    tree, expected = _rig(kind)
    mapping = map_joints(_skeleton_scene(tree))
    assert mapping.missing_core == []
    assert {c: mapping.joints[c] for c in expected} == expected
