"""USD skeletal animation (UsdSkel): real sample takes written as .usda/.usdc and read back, a
Z-up stage in metres, several skeletons, and malformed stages."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, UsdSkel

from conftest import run_cli, sample
from mocapclass.body.canonical import map_joints
from mocapclass.body.kinematics import forward_kinematics
from mocapclass.errors import MocapFormatError
from mocapclass.io.formats import convert, load_scene, read_bvh
from mocapclass.io.reading import Reading



def positions(scene):
    return forward_kinematics(scene.skeleton, scene.motion)


def test_a_usd_take_is_recognized_as_its_bvh_and_converts_to_bvh(tmp_path):
    take = sample("dataset-1_walk_normal_001.bvh")
    assert run_cli("convert", take, tmp_path / "walk.usda").returncode == 0
    assert run_cli("convert", tmp_path / "walk.usda", tmp_path / "back.bvh").returncode == 0
    out = run_cli("recognize", "--json", take, tmp_path / "walk.usda", tmp_path / "back.bvh")
    assert out.returncode == 0, out.stderr
    answers = [json.loads(line) for line in out.stdout.splitlines()]
    assert {a["best"]["class"] for a in answers} == {"walk"}
    assert len({tuple((s["class"], s["start_frame"], s["end_frame"]) for s in a["segments"]) for a in answers}) == 1


def z_up_in_metres(source, target) -> None:
    """The stage of ``source`` (written by mocapclass: Y up, centimetres) as a Z-up stage in
    metres: the skeleton under a prim turned +90 degrees about X, its transforms scaled."""
    stage = Usd.Stage.Open(str(source))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Take/Skeleton"))
    animation = UsdSkel.Animation(stage.GetPrimAtPath("/Take/Skeleton/Animation"))
    rest = [Gf.Matrix4d(m) for m in skel.GetRestTransformsAttr().Get()]
    for m in rest:
        m.SetTranslateOnly(m.ExtractTranslation() * 0.01)
    skel.GetRestTransformsAttr().Set(rest)
    attr = animation.GetTranslationsAttr()
    for t in attr.GetTimeSamples():
        attr.Set([v * 0.01 for v in attr.Get(t)], t)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.Xformable(skel.GetPrim()).AddRotateXOp().Set(90.0)  # the body's up (+Y) along the stage's +Z
    stage.GetRootLayer().Export(str(target))


def test_a_z_up_stage_in_metres_reads_as_the_same_body(tmp_path):
    take = sample("snu_wd2_WalkForwardNormal00.bvh")
    convert(take, tmp_path / "plain.usda")
    z_up_in_metres(tmp_path / "plain.usda", tmp_path / "z.usda")
    a, b = positions(read_bvh(take)), positions(load_scene(tmp_path / "z.usda"))
    assert np.abs(a - b).max() < 1e-3 * np.ptp(a[0], axis=0).max()
    info = run_cli("info", "--json", tmp_path / "z.usda")
    assert json.loads(info.stdout)["up_axis"] == "+Y" and map_joints(load_scene(tmp_path / "z.usda")).missing_core == []


def test_several_skeletons_say_which_was_read_and_each_is_read_by_name(tmp_path):
    convert(sample("m21_walk.bvh"), tmp_path / "walk.usda")
    convert(sample("dataset-1_run_active_001.bvh"), tmp_path / "run.usda")
    stage = Usd.Stage.CreateNew(str(tmp_path / "both.usda"))
    for name in ("walk", "run"):
        stage.DefinePrim(f"/{name}").GetReferences().AddReference(str(tmp_path / f"{name}.usda"))
    stage.SetTimeCodesPerSecond(60)
    stage.GetRootLayer().Save()
    with pytest.warns(Warning, match="holds 2 skeletons"):
        first = load_scene(tmp_path / "both.usda")
    assert first.skeleton.joint_count == 22  # Bandai's 22 joints over m21's 21
    walk = load_scene(f"{tmp_path / 'both.usda'}#/walk/Skeleton")
    assert walk.skeleton.joint_count == 21 and walk.warnings == []
    with pytest.raises(MocapFormatError, match=re.escape("no skeleton 'jog' (it holds '/walk/Skeleton', '/run/Skeleton')")):
        load_scene(f"{tmp_path / 'both.usda'}#jog")


def test_fps_resamples_a_stage(tmp_path):
    convert(sample("dataset-1_run_active_001.bvh"), tmp_path / "run.usdc")  # 30 fps, 72 frames
    back = load_scene(tmp_path / "run.usdc", Reading(fps=60))
    assert back.motion.frame_rate_hz == 60 and back.motion.frame_count == 143


@pytest.mark.parametrize("content, message", [
    ("", "not a USD file"), ("#usda 1.0\n(\n  bad = \n", ":3: not a USD file (Expected )"),
    ("not usd at all", "not a USD file"), ('#usda 1.0\ndef Xform "S"\n{\n}\n', "no skeleton"),
    ('#usda 1.0\ndef Skeleton "S"\n{\n    uniform token[] joints = ["A/B", "A"]\n}\n', "no valid joints")])
def test_a_malformed_stage_is_a_one_line_error_naming_the_file(content, message, tmp_path):
    path = tmp_path / "bad.usda"
    path.write_text(content)
    with pytest.raises(MocapFormatError, match=re.escape(message)) as caught:
        load_scene(path)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)


def test_usd_s_own_diagnostics_do_not_reach_the_user(tmp_path):
    path = tmp_path / "bad.usda"
    path.write_text('#usda 1.0\ndef Skeleton "S"\n{\n    uniform token[] joints = ["A/B", "A"]\n}\n')
    result = run_cli("info", path)
    assert result.returncode != 0 and result.stderr.count("\n") == 1 and "no valid joints" in result.stderr, result.stderr


def test_a_truncated_binary_stage_is_refused_in_one_line(tmp_path):
    convert(sample("m21_walk.bvh"), tmp_path / "take.usdc")
    data = (tmp_path / "take.usdc").read_bytes()
    (tmp_path / "cut.usdc").write_bytes(data[:len(data) // 2])
    result = run_cli("recognize", tmp_path / "cut.usdc")
    assert result.returncode != 0 and "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and "cut.usdc" in errors[0], result.stderr


def test_a_bvh_user_s_commands_do_not_import_pxr():
    code = ("import sys; from mocapclass.library.pipeline import read_features; "
            f"read_features({str(sample('m21_walk.bvh'))!r}); print('pxr' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_a_stage_of_several_skeletons_is_described_a_take_a_skeleton(tmp_path):
    convert(sample("m21_walk.bvh"), tmp_path / "walk.usda")
    convert(sample("dataset-1_run_active_001.bvh"), tmp_path / "run.usda")
    library = tmp_path / "library"
    library.mkdir()
    stage = Usd.Stage.CreateNew(str(library / "both.usda"))
    for name in ("walk", "run"):
        stage.DefinePrim(f"/{name}").GetReferences().AddReference(str(tmp_path / f"{name}.usda"))
    stage.GetRootLayer().Save()
    described = run_cli("describe", library)
    assert described.returncode == 0 and "described 2 takes" in described.stdout, described.stdout + described.stderr
    assert sorted(p.name for p in library.glob("*.mpeg7.xml")) == ["both.usda#_run_Skeleton.mpeg7.xml",
                                                                   "both.usda#_walk_Skeleton.mpeg7.xml"]
