"""C3D marker files: Plug-in Gait trials made of real captures (each sample take's joints placed as
the full-body set's markers would sit, resampled to 100 Hz, written by the c3d package), occluded markers,
another marker set, and malformed files. Real C3D files of other systems (ezc3d's test files:
Vicon, Qualisys, BTS, Optotrak) are read where MOCAPCLASS_C3D_SAMPLES gives a folder of them."""

from __future__ import annotations

import json
import os
import re
import warnings
from pathlib import Path

import c3d
import numpy as np
import pytest

from conftest import run_cli, sample
from mocapclass.body.canonical import map_joints
from mocapclass.body.kinematics import forward_kinematics
from mocapclass.errors import MocapFormatError
from mocapclass.io.formats import load_scene, read_bvh

C3D_FILES = Path(os.environ.get("MOCAPCLASS_C3D_SAMPLES", "/nonexistent"))


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def plug_in_gait_markers(take: Path, rate: float = 100.0, skin: bool = False) -> tuple[dict[str, np.ndarray],
                                                                                   dict[str, np.ndarray]]:
    """A real take's canonical joints (F, 3, centimetres) and Plug-in Gait markers placed on them
    (the pelvis markers where the Bell hip centres are those joints), resampled to ``rate``;
    ``skin``: where the set's markers sit on the skin (the knee's 5 cm and the ankle's 3.5 cm
    lateral of the joint, the shoulder's 4 cm above it)."""
    scene = read_bvh(take)
    mapping = map_joints(scene)
    fk = forward_kinematics(scene.skeleton, scene.motion)
    index = {n: k for k, n in enumerate(scene.skeleton.names)}
    times = np.arange(scene.motion.frame_count) * scene.motion.frame_time_s
    at = np.arange(0, times[-1], 1 / rate)
    joints = {c: np.stack([np.interp(at, times, fk[:, index[j], a]) for a in range(3)], axis=1)
              for c, j in mapping.joints.items()}
    up_axis = "XYZ".index(mapping.up_axis[1])
    up = np.zeros(3)
    up[up_axis] = 1.0 if mapping.up_axis[0] == "+" else -1.0
    left, right_hip = joints["left_thigh"], joints["right_thigh"]
    right = unit(right_hip - left)
    upward = unit(up - np.sum(up * right, axis=1, keepdims=True) * right)
    ahead = np.cross(upward, right)
    width = np.linalg.norm(right_hip - left, axis=1, keepdims=True) / 0.72
    front = (left + right_hip) / 2 + width * (0.19 * ahead + 0.30 * upward)
    back = front - 0.8 * width * ahead
    side = 2.0 * right  # 2 cm
    m = {"LASI": front - width / 2 * right, "RASI": front + width / 2 * right,
         "LPSI": back - 0.2 * width * right, "RPSI": back + 0.2 * width * right}
    for s, name in (("L", "left"), ("R", "right")):
        m |= {f"{s}KNE": joints[f"{name}_shin"], f"{s}ANK": joints[f"{name}_foot"],
              f"{s}TOE": joints.get(f"{name}_toe", joints[f"{name}_foot"] + 10 * ahead),
              f"{s}SHO": joints[f"{name}_upper_arm"], f"{s}ELB": joints[f"{name}_forearm"],
              f"{s}WRA": joints[f"{name}_hand"] - side, f"{s}WRB": joints[f"{name}_hand"] + side,
              f"{s}FHD": joints["head"] + 8 * ahead + (4 if s == "R" else -4) * right,
              f"{s}BHD": joints["head"] - 8 * ahead + (4 if s == "R" else -4) * right}
    m |= {"C7": joints["chest"] - 8 * ahead + 12 * upward, "CLAV": joints["chest"] + 8 * ahead + 12 * upward,
          "T10": joints["chest"] - 8 * ahead - 12 * upward, "STRN": joints["chest"] + 8 * ahead - 12 * upward}
    if skin:
        for s, sign in (("L", -1.0), ("R", 1.0)):
            m[f"{s}KNE"] = m[f"{s}KNE"] + sign * 5.0 * right
            m[f"{s}ANK"] = m[f"{s}ANK"] + sign * 3.5 * right
            m[f"{s}SHO"] = m[f"{s}SHO"] + 4.0 * upward
    return joints, m


def write_c3d(markers: dict[str, np.ndarray], path: Path, rate: float = 100.0, prefix: str = "") -> None:
    """Markers (F, 3, centimetres; NaN where occluded) as a C3D file in millimetres, float data."""
    writer = c3d.Writer(point_rate=rate, point_units="mm  ")
    xyz = np.stack([v * 10.0 for v in markers.values()], axis=1)  # (F, M, 3)
    frames = []
    for frame in xyz:
        points = np.zeros((len(markers), 5))
        seen = np.all(np.isfinite(frame), axis=1)
        points[seen, :3] = frame[seen]
        points[~seen, 3] = -1.0  # the residual of an occluded marker
        frames.append((points, np.zeros((0, 0))))
    writer.add_frames(frames)
    writer.set_point_labels([prefix + n for n in markers])
    with open(path, "wb") as f, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no analog data": none is meant
        writer.write(f)


def test_plug_in_gait_markers_become_the_joints_they_sit_on(tmp_path):
    joints, markers = plug_in_gait_markers(sample("xia_neutral_01_000.bvh"))
    write_c3d(markers, tmp_path / "walk.c3d", prefix="Subject01:")
    scene = load_scene(tmp_path / "walk.c3d")
    assert scene.motion.frame_rate_hz == 100.0 and scene.warnings == []
    mapping = map_joints(scene)
    assert mapping.missing_core == []
    fk = forward_kinematics(scene.skeleton, scene.motion)
    index = {n: k for k, n in enumerate(scene.skeleton.names)}
    for canonical in ("left_thigh", "right_thigh", "left_shin", "right_foot", "left_forearm", "right_upper_arm"):
        placed = fk[:, index[mapping.joints[canonical]]]
        assert np.abs(placed - joints[canonical]).max() < 0.05, canonical  # centimetres; the hips by Bell's rule


@pytest.mark.parametrize("take, cls", [("xia_neutral_01_000.bvh", "walk"), ("snu_wd2_WalkForwardFast00.bvh", "walk"),
                                       ("xia_old_13_000.bvh", "run")])
def test_plug_in_gait_trials_of_real_takes_are_named_with_the_shipped_model(take, cls, tmp_path):
    _, markers = plug_in_gait_markers(sample(take), skin=True)
    lab = {name: np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1) for name, v in markers.items()}  # a Z-up lab
    write_c3d(lab, tmp_path / "trial.c3d")
    result = run_cli("recognize", "--json", tmp_path / "trial.c3d")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["best"]["class"] == cls


def test_occluded_markers_are_filled_and_long_gaps_named(tmp_path):
    _, markers = plug_in_gait_markers(sample("xia_neutral_01_000.bvh"))
    markers["LTOE"] = markers["LTOE"].copy()
    markers["LTOE"][40:50] = np.nan  # 0.1 s: filled, said nothing of
    markers["RKNE"] = markers["RKNE"].copy()
    markers["RKNE"][60:110] = np.nan  # 0.5 s: filled, named
    write_c3d(markers, tmp_path / "occluded.c3d")
    with pytest.warns(Warning, match="RKNE 60-109"):
        scene = load_scene(tmp_path / "occluded.c3d")
    assert len(scene.warnings) == 1 and "RKNE 60-109" in scene.warnings[0]
    assert f"1 of {len(markers)} markers missing longer than 0.25 s" in scene.warnings[0]
    values = scene.motion.values
    assert np.all(np.isfinite(values))
    result = run_cli("recognize", tmp_path / "occluded.c3d")
    assert result.returncode == 0 and ": walk (score" in result.stdout


def test_another_marker_set_is_listed_by_info_and_refused_by_recognize_naming_what_it_lacks(tmp_path):
    _, markers = plug_in_gait_markers(sample("xia_neutral_01_000.bvh"))
    cluster = {f"cluster{k}": v for k, v in enumerate(markers.values())}  # a set it does not know
    write_c3d(cluster, tmp_path / "cluster.c3d")
    info = run_cli("info", "--json", tmp_path / "cluster.c3d")
    assert info.returncode == 0, info.stderr
    found = json.loads(info.stdout)
    assert found["joints"] == len(cluster) + 1 and "cluster0" in found["unmapped_joints"]
    recognized = run_cli("recognize", tmp_path / "cluster.c3d")
    errors = [line for line in recognized.stderr.splitlines() if "error:" in line]
    assert recognized.returncode != 0 and len(errors) == 1 and "Traceback" not in recognized.stderr
    assert "cluster.c3d" in errors[0] and "hips" in errors[0] and "left_thigh" in errors[0]
    exported = run_cli("export", tmp_path / "cluster.c3d")
    assert exported.returncode == 0 and f'"cluster{len(cluster) - 1}"' in (tmp_path / "cluster.c3d.xml").read_text()


def test_a_plug_in_gait_trial_converts_to_bvh(tmp_path):
    _, markers = plug_in_gait_markers(sample("xia_neutral_01_000.bvh"))
    write_c3d(markers, tmp_path / "walk.c3d")
    assert run_cli("convert", tmp_path / "walk.c3d", tmp_path / "walk.bvh").returncode == 0
    a, b = load_scene(tmp_path / "walk.c3d"), read_bvh(tmp_path / "walk.bvh")
    pa, pb = forward_kinematics(a.skeleton, a.motion), forward_kinematics(b.skeleton, b.motion)
    order = [b.skeleton.names.index(n) for n in a.skeleton.names]  # BVH writes the tree depth first
    assert np.abs(pa[:, :a.skeleton.joint_count] - pb[:, order]).max() < 1e-3


@pytest.mark.parametrize("content, message", [
    (b"", "not a C3D file"), (b"\x02\x50" + bytes(600), "not a C3D file"), (b"\x02\x50" + bytes(1200), "not a C3D file"),
    (bytes(np.random.default_rng(3).integers(0, 256, 3000, dtype=np.uint8)), "not a C3D file")])
def test_a_malformed_c3d_is_a_one_line_error_naming_the_file(content, message, tmp_path):
    path = tmp_path / "bad.c3d"
    path.write_bytes(content)
    with pytest.raises(MocapFormatError, match=re.escape(message)) as caught:
        load_scene(path)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)


def test_a_truncated_c3d_is_read_as_far_as_it_goes_with_a_warning_and_refused_when_strict(tmp_path):
    _, markers = plug_in_gait_markers(sample("xia_neutral_01_000.bvh"))
    write_c3d(markers, tmp_path / "walk.c3d")
    data = (tmp_path / "walk.c3d").read_bytes()
    (tmp_path / "cut.c3d").write_bytes(data[:len(data) // 3])
    result = run_cli("info", tmp_path / "cut.c3d")
    assert result.returncode == 0 and "warning:" in result.stderr and "of the 272 frames its header declares" in result.stderr
    strict = run_cli("info", "--strict", tmp_path / "cut.c3d")
    errors = [line for line in strict.stderr.splitlines() if "error:" in line]
    assert strict.returncode != 0 and len(errors) == 1 and "cut.c3d" in errors[0] and "Traceback" not in strict.stderr


@pytest.fixture
def c3d_files() -> Path:
    if not (C3D_FILES / "Vicon.c3d").exists():
        pytest.skip("no folder of real C3D files (set MOCAPCLASS_C3D_SAMPLES to ezc3d's test files: Vicon.c3d, "
                    "Qualisys.c3d, BTS.c3d, Optotrak.c3d)")
    return C3D_FILES


@pytest.mark.parametrize("name, frames, rate", [("Vicon.c3d", 580, 100), ("Qualisys.c3d", 340, 200),
                                                ("BTS.c3d", 675, 100), ("Optotrak.c3d", 29, 30)])
def test_real_c3d_files_of_other_marker_sets_are_read_by_info(c3d_files, name, frames, rate):
    result = run_cli("info", "--json", c3d_files / name)
    assert result.returncode == 0, result.stderr
    found = json.loads(result.stdout)
    assert (found["frames"], found["frame_rate_hz"]) == (frames, rate)


def test_an_annotation_makes_joints_of_another_set_s_markers_and_their_centres(tmp_path):
    """A set the reader does not know: its annotation names each canonical joint's markers (several
    give their centre), and the trial is then recognized."""
    joints, markers = plug_in_gait_markers(sample("xia_neutral_01_000.bvh"))
    names = {m: f"M{k:02d}" for k, m in enumerate(markers)}
    write_c3d({names[m]: v for m, v in markers.items()}, tmp_path / "other.c3d")
    assert run_cli("export", "--empty", tmp_path / "other.c3d").returncode == 0
    mapping = {"hips": ["LASI", "RASI", "LPSI", "RPSI"], "chest": ["CLAV", "C7", "STRN", "T10"],
               "head": ["LFHD", "RFHD", "LBHD", "RBHD"]}
    for s, side in (("L", "left"), ("R", "right")):
        mapping |= {f"{side}_thigh": [f"{s}ASI", f"{s}PSI"], f"{side}_shin": [f"{s}KNE"], f"{side}_foot": [f"{s}ANK"],
                    f"{side}_upper_arm": [f"{s}SHO"], f"{side}_forearm": [f"{s}ELB"],
                    f"{side}_hand": [f"{s}WRA", f"{s}WRB"]}
    xml = tmp_path / "other.c3d.xml"
    nodes = "".join(f'<node name="{names[m]}" annotation="{unified}"/>' for unified, ms in mapping.items() for m in ms)
    xml.write_text(xml.read_text().replace("<annotation/>", f"<annotation>{nodes}</annotation>"))
    info = run_cli("info", "--json", xml)
    assert info.returncode == 0, info.stderr
    found = json.loads(info.stdout)
    assert found["missing_core"] == [] and found["mapping"]["hips"] == "centre of M00+M01+M02+M03"
    result = run_cli("recognize", "--json", xml)
    assert result.returncode == 0 and json.loads(result.stdout)["best"]["class"] == "walk", result.stdout + result.stderr
    # elsewhere one name for two joints stays the mistake it is
    convert_ok = run_cli("export", sample("m21_walk.bvh"), "--out", tmp_path)
    assert convert_ok.returncode == 0
    bvh_xml = tmp_path / "m21_walk.bvh.xml"
    text = bvh_xml.read_text()
    bvh_xml.write_text(text.replace('annotation="right_thigh"', 'annotation="left_thigh"'))
    refused = run_cli("info", bvh_xml)
    assert refused.returncode != 0 and "given twice" in refused.stderr
