"""ASF/AMC (Acclaim, the CMU database's format): kinematics, finding the skeleton, conversion, errors."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import ROOT, run_cli
from mocapclass.io.reading import Reading
from mocapclass import MocapFormatError
from mocapclass.io.formats import load_scene, read_amc
from mocapclass.io.formats.asf_amc import read_asf
from mocapclass.body.kinematics import forward_kinematics

CORPUS = ROOT / "tests" / "compat" / "files"
ASF, AMC = CORPUS / "lambada.asf", CORPUS / "lambada_01.amc"  # CMU data, 40 frames


def _amc_frames(path):
    frames = []
    for line in path.read_text().splitlines():
        tokens = line.split()
        if not tokens or tokens[0].startswith(("#", ":")):
            continue
        if len(tokens) == 1 and tokens[0].isdigit():
            frames.append({})
        else:
            frames[-1][tokens[0]] = np.array([float(t) for t in tokens[1:]])
    return frames


def test_joint_positions_follow_the_acclaim_definition():
    """Each bone ends at its start plus length x (parent's frame C M C^-1) x direction, as the ASF
    definition says; the scene (offsets and ZYX channels) must give the same points."""
    asf, scene = read_asf(ASF), read_amc(AMC)
    positions = forward_kinematics(scene.skeleton, scene.motion)
    frames = _amc_frames(AMC)
    assert scene.motion.frame_count == len(frames) == 40
    for f in (0, 17, 39):
        root = dict(zip(asf.root_order, frames[f]["root"]))
        frame = {"root": asf.root_axis * Rotation.from_euler("xyz", [root["RX"], root["RY"], root["RZ"]],
                                                             degrees=True) * asf.root_axis.inv()}
        end = {"root": asf.root_position + [root["TX"], root["TY"], root["TZ"]]}
        todo = [("root", c) for c in asf.children["root"]]
        while todo:
            parent, name = todo.pop()
            bone = asf.bones[name]
            motion = (Rotation.from_euler("".join(d[1] for d in bone.dofs), frames[f][name], degrees=True)
                      if bone.dofs else Rotation.identity())
            frame[name] = frame[parent] * bone.axis * motion * bone.axis.inv()
            start = end[parent]
            end[name] = start + bone.length * frame[name].apply(bone.direction)
            assert np.allclose(positions[f, scene.skeleton.index(name)], start, atol=1e-9), name
            todo.extend((name, c) for c in asf.children.get(name, []))


def test_a_take_maps_and_converts_to_bvh_and_fbx(tmp_path):
    scene = load_scene(AMC)
    assert scene.motion.frame_rate_hz == 120 and scene.warnings == []
    info = run_cli("info", AMC)
    assert info.returncode == 0 and "canonical 21/21 (core 15/15)" in info.stdout
    points = forward_kinematics(scene.skeleton, scene.motion)
    for ext in (".bvh", ".fbx"):
        out = tmp_path / f"take{ext}"
        result = run_cli("convert", AMC, out)
        assert result.returncode == 0 and result.stderr == "", result.stderr
        again = load_scene(out)
        assert again.warnings == []
        moved = forward_kinematics(again.skeleton, again.motion)
        same = [again.skeleton.index(n) for n in scene.skeleton.names]
        assert np.abs(moved[:, same] - points[:, :scene.skeleton.joint_count]).max() < 1e-3


def test_the_skeleton_is_found_beside_the_take_or_given(tmp_path):
    (tmp_path / "01.asf").write_bytes(ASF.read_bytes())
    (tmp_path / "01_01.amc").write_bytes(AMC.read_bytes())
    assert load_scene(tmp_path / "01_01.amc").skeleton.joint_count == 31  # SUBJECT.asf for SUBJECT_TRIAL.amc
    (tmp_path / "dance.amc").write_bytes(AMC.read_bytes())
    assert load_scene(tmp_path / "dance.amc").motion.frame_count == 40  # the only .asf in the folder
    shutil.copy(CORPUS / "backflip.asf", tmp_path / "02.asf")
    with pytest.raises(MocapFormatError, match=r"which skeleton\? 2 \.asf files there, none named dance\.asf"):
        load_scene(tmp_path / "dance.amc")
    assert read_amc(tmp_path / "dance.amc", skeleton=tmp_path / "02.asf").motion.frame_count == 40
    result = run_cli("info", "--skeleton", tmp_path / "02.asf", tmp_path / "dance.amc")
    assert result.returncode == 0, result.stderr
    result = run_cli("info", tmp_path / "dance.amc")
    assert result.returncode == 2 and result.stderr.startswith("mocapclass: error: ") and "--skeleton" in result.stderr
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(AMC, alone / "x.amc")
    with pytest.raises(MocapFormatError, match="no .asf file beside it"):
        load_scene(alone / "x.amc")


def test_a_folder_scan_takes_the_amc_not_the_asf(tmp_path):
    shutil.copy(ASF, tmp_path / "lambada.asf")
    shutil.copy(AMC, tmp_path / "lambada_01.amc")
    result = run_cli("recognize", "-r", "--json", tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count('"file"') == 1 and "lambada_01.amc" in result.stdout


def _bent_asf(tmp_path, old, new):
    text = ASF.read_text()
    assert old in text
    (tmp_path / "s.asf").write_text(text.replace(old, new, 1))
    (tmp_path / "s_01.amc").write_bytes(AMC.read_bytes())
    return tmp_path / "s_01.amc"


@pytest.mark.parametrize("old, new, message", [
    ("lfemur ltibia", "lfemur shinbone", "s.asf:316: hierarchy names unknown bone 'shinbone'"),
    ("length 7.06802", "length seven", "s.asf:29: non-numeric length: 'seven'"),
    ("dof rx ry rz", "dof rx ry rz l", "s.asf:31: bone 'lfemur': dof 'l' is not read"),
    ("axis 0 0 20  XYZ", "axis 0 0 20  XYY", "s.asf:30: axis order 'XYY' is not a permutation of XYZ"),
    (":hierarchy", ":nothing", "no :hierarchy"),
])
def test_a_broken_skeleton_is_named_with_its_line(tmp_path, old, new, message):
    take = _bent_asf(tmp_path, old, new)
    with pytest.raises(MocapFormatError) as caught:
        load_scene(take)
    assert message in str(caught.value)
    result = run_cli("info", take)
    assert result.returncode == 2 and "Traceback" not in result.stderr


def test_a_broken_take_is_named_with_its_line(tmp_path):
    shutil.copy(ASF, tmp_path / "s.asf")
    lines = AMC.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("ltibia"))
    lines[at] = "ltibia 1 2"
    (tmp_path / "s_01.amc").write_text("\n".join(lines) + "\n")
    with pytest.raises(MocapFormatError, match=rf"s_01.amc:{at + 1}: bone 'ltibia' has 2 values, its dof list 1"):
        load_scene(tmp_path / "s_01.amc")
    lines[at] = "kneecap 1"
    (tmp_path / "s_01.amc").write_text("\n".join(lines) + "\n")
    with pytest.raises(MocapFormatError, match="bone 'kneecap' is not in the skeleton"):
        load_scene(tmp_path / "s_01.amc")
    (tmp_path / "s_01.amc").write_text(":FULLY-SPECIFIED\n:DEGREES\n")
    with pytest.raises(MocapFormatError, match="no frames"):
        load_scene(tmp_path / "s_01.amc")


def test_a_subject_whose_name_holds_underscores_finds_its_skeleton(tmp_path):
    """SUBJECT_A.asf and SUBJECT_B.asf beside SUBJECT_A_trial_01.amc: the longest prefix of the
    take's name, not the part before the first underscore (once 'which skeleton?')."""
    shutil.copy(ASF, tmp_path / "SUBJECT_A.asf")
    shutil.copy(CORPUS / "backflip.asf", tmp_path / "SUBJECT_B.asf")
    shutil.copy(CORPUS / "backflip.asf", tmp_path / "SUBJECT.asf")  # a shorter prefix loses to the longer
    shutil.copy(AMC, tmp_path / "SUBJECT_A_trial_01.amc")
    assert load_scene(tmp_path / "SUBJECT_A_trial_01.amc").skeleton.joint_count == read_amc(AMC).skeleton.joint_count
    assert run_cli("info", tmp_path / "SUBJECT_A_trial_01.amc").returncode == 0


def test_fps_sets_the_rate_of_a_take_that_holds_none(tmp_path):
    """AMC holds no rate (read at 120 Hz); --fps 60 makes the same frames last twice as long, on
    every command that reads takes, and info says which rate it used."""
    assert load_scene(AMC, Reading(fps=60)).motion.frame_rate_hz == 60
    assert load_scene(AMC, Reading(fps=60)).motion.frame_count == load_scene(AMC).motion.frame_count
    info = json.loads(run_cli("info", "--json", "--fps", "60", AMC).stdout)
    assert info["frame_rate_hz"] == 60 and info["frame_rate_from"] == "--fps"
    assert info["duration_s"] == pytest.approx(2 * json.loads(run_cli("info", "--json", AMC).stdout)["duration_s"], abs=0.002)
    assert "60 fps (--fps)" in run_cli("info", "--fps", "60", AMC).stdout
    out = tmp_path / "take.bvh"
    assert run_cli("convert", "--fps", "60", AMC, out).returncode == 0
    assert load_scene(out).motion.frame_rate_hz == pytest.approx(60)
    bad = run_cli("info", "--fps", "0", AMC)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
