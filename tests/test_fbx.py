"""FBX takes: binary and ASCII reading, the ASCII writer, conversion, malformed files."""

from __future__ import annotations

import csv
import struct
import zlib

import numpy as np
import pytest

from conftest import ROOT, run_cli, sample
from mocapclass.store.learned import shipped_background
from mocapclass.body.canonical import map_joints
from mocapclass.errors import MocapFormatError
from mocapclass.library.pipeline import read_features
from mocapclass.io.formats import convert, load_scene, read_bvh, read_fbx
from mocapclass.io.formats.fbx_write import scene_tree
from mocapclass.io.formats.fbx_tree import read_tree, write_text
from mocapclass.body.kinematics import forward_kinematics
from mocapclass.recognition.model import ClassLearner
from mocapclass.recognition.recognizer import Recognizer

SAMPLE_FBX = sample("fbx/cmu_09_11.fbx")
SHARED_FBX = ("cmu_01_01", "cmu_07_01", "cmu_08_02", "cmu_09_11", "cmu_49_08", "cmu_55_01")


def assert_same_scene(a, b):
    assert a.skeleton.names == b.skeleton.names
    assert np.array_equal(a.skeleton.parents, b.skeleton.parents)
    assert a.skeleton.channels == b.skeleton.channels
    assert np.array_equal(a.skeleton.offsets, b.skeleton.offsets)
    assert a.motion.frame_time_s == b.motion.frame_time_s
    assert np.array_equal(a.motion.values, b.motion.values)


def test_sample_fbx_loads_with_plausible_frames_rate_and_joints():
    scene = read_fbx(SAMPLE_FBX)
    assert scene.motion.frame_count == 166 and scene.motion.frame_rate_hz == 120.0
    assert scene.skeleton.joint_count == 39 and "Hips" in scene.skeleton.names
    mapping = map_joints(scene)
    assert mapping.up_axis == "+Y"
    assert {"hips", "head", "left_foot", "right_hand"} <= set(mapping.joints)


def test_cli_info_reads_fbx():
    out = run_cli("info", SAMPLE_FBX)
    assert out.returncode == 0, out.stderr
    assert "166 frames, 120 fps" in out.stdout and "39 joints" in out.stdout


@pytest.mark.parametrize("name", SHARED_FBX)
def test_shared_fbx_takes_load_and_read_the_same_as_ascii(shared, name, tmp_path):
    path = shared / "fbx" / f"{name}.fbx"
    binary = read_fbx(path)
    assert binary.motion.frame_rate_hz == 120.0 and binary.motion.frame_count > 100
    assert binary.skeleton.joint_count == 39
    tree, version = read_tree(path)
    write_text(tree, tmp_path / "ascii.fbx", version)
    assert (tmp_path / "ascii.fbx").read_text().startswith("; FBX 7.4.0 project file")
    assert_same_scene(binary, read_fbx(tmp_path / "ascii.fbx"))


def test_ascii_and_binary_sample_read_identically(tmp_path):
    convert(SAMPLE_FBX, tmp_path / "ascii.fbx")  # FBX to FBX: the node tree, as text
    assert_same_scene(read_fbx(SAMPLE_FBX), read_fbx(tmp_path / "ascii.fbx"))


def test_fbx_twin_of_a_bvh_take_agrees_with_it(shared):
    fbx = read_fbx(shared / "fbx" / "cmu_01_01.fbx")
    bvh = read_bvh(shared / "cmu" / "cmu_01_01_forward_jumps_turn_around.bvh")
    assert abs(fbx.motion.duration_s - bvh.motion.duration_s) <= bvh.motion.frame_time_s
    positions = []
    for scene in (fbx, bvh):
        indices = map_joints(scene).indices(scene.skeleton)
        names = sorted(indices)
        world = forward_kinematics(scene.skeleton, scene.motion)[:, [indices[c] for c in names]]
        height = np.median(np.ptp(world[:, :, 1], axis=1))  # both are +Y up
        positions.append((names, world / height))
    assert positions[0][0] == positions[1][0]
    frames = min(len(positions[0][1]), len(positions[1][1]))
    error = np.linalg.norm(positions[0][1][:frames] - positions[1][1][:frames], axis=2).mean()
    assert error < 0.02  # measured 0.0007 of the height


RIGS = ("dataset-1_walk_normal_001.bvh", "cmu_01_01_forward_jumps_turn_around_frames160-319.bvh", "m21_walk.bvh",
        "xia_neutral_01_000.bvh", "snu_wd2_long_broad_jump.bvh", "fbx/cmu_09_11.fbx")  # one take of each rig


def _hierarchy(scene):
    k = scene.skeleton
    return k.names, k.parents.tolist(), k.channels, k.end_site_parents.tolist(), scene.motion.frame_count


@pytest.mark.parametrize("name", RIGS)
def test_round_trip_through_fbx_keeps_the_hierarchy_on_every_rig(name, tmp_path):
    """BVH -> FBX -> BVH through ``convert``: the same joints, channels and End Sites, offsets and
    motion within the files' rounding (an FBX take is first written as BVH, then round-tripped)."""
    source = sample(name)
    if source.suffix == ".fbx":
        assert run_cli("convert", source, tmp_path / "first.bvh").returncode == 0
        source = tmp_path / "first.bvh"
    for command in (("convert", source, tmp_path / "take.fbx"), ("convert", tmp_path / "take.fbx", tmp_path / "back.bvh")):
        out = run_cli(*command)
        assert out.returncode == 0, out.stderr
    before, after = read_bvh(source), read_bvh(tmp_path / "back.bvh")
    assert _hierarchy(after) == _hierarchy(before)
    written = (tmp_path / "back.bvh").read_text()
    assert written.count("End Site") == source.read_text().count("End Site") == len(before.skeleton.end_site_parents)
    assert abs(after.motion.frame_time_s - before.motion.frame_time_s) < 1e-12
    size = np.ptp(forward_kinematics(before.skeleton, before.motion).reshape(-1, 3), axis=0).max()
    fixed = [not any(c.endswith("position") for c in layout) for layout in before.skeleton.channels]
    assert np.allclose(after.skeleton.offsets[fixed], before.skeleton.offsets[fixed], rtol=0, atol=1e-5 * size)
    assert np.allclose(after.skeleton.end_site_offsets, before.skeleton.end_site_offsets, rtol=0, atol=1e-5 * size)
    assert np.abs(after.motion.values - before.motion.values).max() < 1e-5  # the file's angles, not others
    moved = forward_kinematics(after.skeleton, after.motion) - forward_kinematics(before.skeleton, before.motion)
    assert np.abs(moved).max() < 1e-5 * size  # BVH keeps 6 decimals


def test_other_tools_end_leaves_stay_joints(shared):
    """Leaf bones named *_end that this writer did not mark (Blender's, a converter's) are read as
    joints, as before: the rigs map with them."""
    scene = read_fbx(shared / "fbx" / "cmu_01_01.fbx")
    assert scene.skeleton.joint_count == 39 and len(scene.skeleton.end_site_parents) == 0


def test_convert_cli_between_bvh_and_fbx(tmp_path):
    out = run_cli("convert", SAMPLE_FBX, tmp_path / "run.bvh")
    assert out.returncode == 0, out.stderr
    a = forward_kinematics(*(lambda s: (s.skeleton, s.motion))(read_fbx(SAMPLE_FBX)))
    b = forward_kinematics(*(lambda s: (s.skeleton, s.motion))(read_bvh(tmp_path / "run.bvh")))
    assert np.abs(a - b).max() < 1e-3  # BVH keeps 6 decimals
    again = run_cli("convert", SAMPLE_FBX, tmp_path / "run.bvh")
    assert again.returncode == 2 and "exists" in again.stderr
    assert run_cli("convert", tmp_path / "run.bvh", tmp_path / "run.fbx").returncode == 0
    assert load_scene(tmp_path / "run.fbx").motion.frame_count == 166


def test_fbx_takes_recognized_with_classes_learned_from_bvh_only(shared):
    with open(shared / "labels.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["class"] in ("walk", "run", "jump") and r["file"].endswith(".bvh")
                and "cmu_01_01" not in r["file"]]  # not the BVH twin of the FBX jump take
    models = ClassLearner(cyclic=("walk", "run")).fit([read_features(str(shared / r["file"])) for r in rows],
                                                      [r["class"] for r in rows]).models_
    recognizer = Recognizer().fit(models, shipped_background())
    for name, expected in (("cmu_07_01", "walk"), ("cmu_08_02", "walk"), ("cmu_09_11", "run"), ("cmu_01_01", "jump")):
        result = recognizer.recognize(read_features(str(shared / "fbx" / f"{name}.fbx")))
        assert result.best is not None and result.best.cls == expected, (name, result.best)


# --- malformed files --------------------------------------------------------------------------------


def _value(v) -> bytes:
    if isinstance(v, str):
        return b"S" + struct.pack("<I", len(v.encode())) + v.encode()
    if isinstance(v, float):
        return b"D" + struct.pack("<d", v)
    if isinstance(v, int):
        return b"L" + struct.pack("<q", v)
    raise TypeError(v)


def _node(name: str, values: list[bytes], children: list[bytes] = (), wide=False, at: int = 0) -> bytes:
    """A binary node record whose own header starts at byte ``at``; children are already encoded."""
    head = struct.Struct("<QQQB" if wide else "<IIIB")
    props = b"".join(values)
    body = name.encode() + props
    nested = b"".join(children) + (b"\0" * head.size if children else b"")
    end = at + head.size + len(body) + len(nested)
    return head.pack(end, len(values), len(props), len(name)) + body + nested


def _file(version: int, nodes: list[tuple]) -> bytes:
    """A binary FBX of top-level nodes (name, values) without children."""
    wide = version >= 7500
    data = b"Kaydara FBX Binary  \x00\x1a\x00" + struct.pack("<I", version)
    for name, values in nodes:
        data += _node(name, values, wide=wide, at=len(data))
    return data + b"\0" * (25 if wide else 13)


def _array(code: str, items, encoding=0, count=None, corrupt=False) -> bytes:
    raw = np.asarray(items, dtype={"d": "<f8", "i": "<i4"}[code]).tobytes()
    data = zlib.compress(raw) if encoding == 1 else raw
    if corrupt:
        data = data[:2] + bytes(len(data) - 2)
    return code.encode() + struct.pack("<III", len(items) if count is None else count, encoding, len(data)) + data


@pytest.mark.parametrize("version", [7400, 7500])
def test_minimal_binary_files_of_both_record_widths_parse(version, tmp_path):
    path = tmp_path / "t.fbx"
    path.write_bytes(_file(version, [("A", [_value(1), _value("x"), _array("d", [1.5, 2.5], encoding=1)]),
                                      ("B", [_array("i", [3, 4])])]))
    tree, read_version = read_tree(path)
    assert read_version == version
    assert [n.name for n in tree.children] == ["A", "B"]
    assert tree.children[0].values[:2] == [1, "x"] and list(tree.children[0].values[2]) == [1.5, 2.5]
    assert list(tree.children[1].values[0]) == [3, 4]


@pytest.mark.parametrize("case, data, message", [
    ("unknown version", _file(2500, [("A", [_value(1)])]), "unsupported FBX version 2500"),
    ("bad zlib data", _file(7400, [("A", [_array("d", [1.0] * 50, encoding=1, corrupt=True)])]), "zlib"),
    ("wrong array length, raw", _file(7400, [("A", [_array("d", [1.0, 2.0], count=3)])]), "needs 24 bytes"),
    ("wrong array length, zlib", _file(7400, [("A", [_array("d", [1.0, 2.0], encoding=1, count=5)])]),
     "count says 40"),
    ("huge array from few bytes", _file(7400, [("A", [_array("d", [1.0], encoding=1, count=10**9)])]),
     "cannot come from"),
    ("unknown array encoding", _file(7400, [("A", [_array("d", [1.0], encoding=7)])]), "encoding 7"),
    ("unknown value type", _file(7400, [("A", [b"Q\x01\x02"])]), "unknown value type 'Q'"),
])
def test_malformed_binary_fbx_names_the_byte(case, data, message, tmp_path):
    path = tmp_path / "bad.fbx"
    path.write_bytes(data)
    with pytest.raises(MocapFormatError, match=f"byte \\d+: .*{message}") as info:
        read_tree(path)
    assert str(path) in str(info.value)


def test_bad_end_offset_is_a_format_error(tmp_path):
    data = bytearray(SAMPLE_FBX.read_bytes())
    struct.pack_into("<I", data, 27, len(data) + 1000)  # the first record claims to end past the file
    (tmp_path / "bad.fbx").write_bytes(bytes(data))
    with pytest.raises(MocapFormatError, match="byte 27: bad node record"):
        read_fbx(tmp_path / "bad.fbx")


@pytest.mark.parametrize("fraction", [0.0005, 0.01, 0.2, 0.5, 0.9, 0.999])
def test_truncated_real_fbx_is_a_format_error(fraction, tmp_path):
    data = SAMPLE_FBX.read_bytes()
    (tmp_path / "cut.fbx").write_bytes(data[:int(len(data) * fraction)])
    with pytest.raises(MocapFormatError, match="byte \\d+"):
        read_fbx(tmp_path / "cut.fbx")


@pytest.mark.parametrize("text, message", [
    ("; FBX 7.4.0 project file\nObjects:  {\n\tModel: 1, \"Model::a\", \"LimbNode\" {\n", "not closed"),
    ("; FBX 7.4.0 project file\nA: *3 {\n\ta: 1,2\n}\n", "says 3 values but holds 2"),
    ("; FBX 7.4.0 project file\nA: 1\n}\n", "without a matching"),
    ("; FBX 7.4.0 project file\nA: 1 @@\n", "unexpected text"),
    ("; FBX 9.1.0 project file\n", "unsupported FBX version"),
])
def test_malformed_ascii_fbx_names_the_line(text, message, tmp_path):
    path = tmp_path / "bad.fbx"
    path.write_text(text)
    with pytest.raises(MocapFormatError, match=message) as info:
        read_tree(path)
    assert info.value.line is not None


def test_fbx_without_a_skeleton_is_refused(tmp_path):
    path = tmp_path / "empty.fbx"
    path.write_text("; FBX 7.4.0 project file\nObjects:  {\n}\nConnections:  {\n}\n")
    with pytest.raises(MocapFormatError, match="no skeleton"):
        read_fbx(path)


def test_cli_reports_a_bad_fbx_in_one_line_and_goes_on(tmp_path):
    bad = tmp_path / "bad.fbx"
    bad.write_bytes(SAMPLE_FBX.read_bytes()[:5000])
    out = run_cli("info", bad, SAMPLE_FBX)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "bad.fbx" in out.stderr and "Traceback" not in out.stderr
    assert "166 frames" in out.stdout


def test_unit_scale_and_up_axis_come_from_global_settings(tmp_path):
    scene = read_bvh(sample("m21_walk.bvh"))
    tree = scene_tree(scene)
    settings = {p.values[0]: p for p in tree.find("GlobalSettings").find("Properties70").children}
    # the file now says: Z is up, -Y is front, X is across, and a unit is an inch
    for name, value in (("UpAxis", 2), ("FrontAxis", 1), ("FrontAxisSign", -1), ("UnitScaleFactor", 2.54)):
        settings[name].values[4] = value
    write_text(tree, tmp_path / "z_up.fbx")
    before = forward_kinematics(scene.skeleton, scene.motion)[:, :scene.skeleton.joint_count]
    moved = read_fbx(tmp_path / "z_up.fbx")
    after = forward_kinematics(moved.skeleton, moved.motion)[:, [moved.skeleton.index(n) for n in scene.skeleton.names]]
    # ours: x = file x, y (up) = file z, z (front) = -file y; centimetres
    expected = 2.54 * np.stack([before[..., 0], before[..., 2], -before[..., 1]], axis=-1)
    assert np.abs(after - expected).max() < 1e-9 * np.abs(expected).max()


def test_fbx_takes_work_in_export_and_learn(tmp_path):
    out = run_cli("export", "--out", tmp_path, SAMPLE_FBX)
    assert out.returncode == 0, out.stderr
    annotation = tmp_path / "cmu_09_11.fbx.xml"
    assert 'format="fbx"' in annotation.read_text()
    learned = run_cli("learn", "run", "--no-save", "--cyclic", SAMPLE_FBX, annotation)
    assert learned.returncode == 0, learned.stderr
    assert "run: 2 takes" in learned.stdout


def test_fbx6_take_curves_read_as_the_same_animation_in_fbx7():
    """ufbx's Maya export of one animation as FBX 6.1 ASCII, 6.1 binary and 7.5 ASCII (cubic keys)."""
    corpus = ROOT / "tests" / "compat" / "files"
    scenes = [read_fbx(corpus / f"ufbx_maya_transform_animation_{v}.fbx") for v in ("7500_ascii", "6100_ascii",
                                                                                  "6100_binary")]
    reference = scenes[0].motion.values
    assert reference.shape[0] == 120 and np.ptp(reference, axis=0).max() > 5  # it moves
    for scene in scenes[1:]:
        assert scene.skeleton.names == scenes[0].skeleton.names
        assert np.allclose(scene.motion.values, reference, atol=1e-9)


def test_fbx5_models_and_takes_read_as_the_6x_export_of_the_same_scene():
    """ufbx's 3ds Max 2009 cube animation as FBX 5.8 ASCII, 5.8 binary (header version 3000) and 6.1
    binary: 5.8 holds Max's own Z-up inches, 6.1 the exporter's Y-up centimetres (UnitScaleFactor 2.54)."""
    corpus = ROOT / "tests" / "compat" / "files"
    old = [read_fbx(corpus / f"ufbx_max2009_cube_anim_5800_{kind}.fbx") for kind in ("ascii", "binary")]
    new = read_fbx(corpus / "ufbx_max2009_cube_anim_6100_binary.fbx")
    assert np.allclose(old[0].motion.values, old[1].motion.values, atol=1e-9)
    before, after = ({c: v for c, v in zip(scene.skeleton.channels[0], scene.motion.values.T)} for scene in (old[0], new))
    assert old[0].motion.frame_count == new.motion.frame_count == 61 and np.ptp(before["Xposition"]) > 100  # it moves
    assert np.allclose(before["Xposition"] * 2.54, after["Xposition"])
    assert np.allclose(before["Zrotation"], after["Yrotation"])  # Max's turn about Z is the export's about Y
    bones = read_fbx(corpus / "ufbx_max7_skin_5000_binary.fbx")
    assert bones.skeleton.names[1:] == ["Bone01", "Bone02", "Bone03", "Bone04"] and bones.motion.frame_count > 1
