"""glTF 2.0 takes (.gltf, .glb): real sample takes written as glTF and read back, a Blender-style
armature (an axis turn and a 0.01 scale above Mixamo-named bones), several animations, the
samplers' interpolation, and malformed files. The Khronos sample models (CesiumMan, RiggedFigure,
RiggedSimple; CC BY 4.0, Cesium) are read where a folder of them is given
(MOCAPCLASS_GLTF_SAMPLES), else those tests skip."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pygltflib
import pytest

from conftest import run_cli, sample
from mocapclass.body.canonical import map_joints
from mocapclass.body.kinematics import forward_kinematics
from mocapclass.errors import MocapFormatError
from mocapclass.io.formats import convert, load_scene, read_bvh, write_gltf
from mocapclass.io.formats.gltf import _sample, quaternion_matrices
from mocapclass.io.reading import Reading
from mocapclass.io.takes import collect_takes

KHRONOS = Path(os.environ.get("MOCAPCLASS_GLTF_SAMPLES", "/nonexistent"))


def positions(scene):
    return forward_kinematics(scene.skeleton, scene.motion)


def test_a_converted_take_is_recognized_as_its_bvh(tmp_path):
    files = [sample(n) for n in ("m21_walk.bvh", "dataset-1_run_active_001.bvh", "xia_neutral_16_000.bvh")]
    for f in files:
        convert(f, tmp_path / (f.stem + ".glb"))
    bvh = run_cli("recognize", "--json", *files)
    glb = run_cli("recognize", "--json", *[tmp_path / (f.stem + ".glb") for f in files])
    assert bvh.returncode == glb.returncode == 0, glb.stderr
    for a, b in zip(bvh.stdout.splitlines(), glb.stdout.splitlines()):
        a, b = json.loads(a), json.loads(b)
        assert a["best"]["class"] == b["best"]["class"] and a["best"]["class"] in ("walk", "run", "jump")
        assert [(s["class"], s["start_frame"], s["end_frame"]) for s in a["segments"]] == \
               [(s["class"], s["start_frame"], s["end_frame"]) for s in b["segments"]]
        assert np.allclose([s["score"] for s in a["segments"]], [s["score"] for s in b["segments"]], atol=1e-3)


def blender_style(source: Path, target: Path, fps: float | None = None) -> np.ndarray:
    """``source`` (a glTF written by mocapclass) as Blender writes a Mixamo character: the bones
    named ``mixamorig:...`` in centimetres under an ``Armature`` node scaled 0.01 and turned 90
    degrees about +Y, key times as float32. Returns the turn."""
    doc = pygltflib.GLTF2().load(str(source))
    names = {"Hips": "mixamorig:Hips", "Spine": "mixamorig:Spine", "Spine1": "mixamorig:Spine1",
             "Neck": "mixamorig:Neck", "Head": "mixamorig:Head"}
    for node in doc.nodes:
        node.name = names.get(node.name, node.name)
        node.translation = [100.0 * v for v in node.translation]
    blob = bytearray(doc.binary_blob())
    for channel in doc.animations[0].channels:  # translations in centimetres too
        if channel.target.path == "translation":
            accessor = doc.accessors[doc.animations[0].samplers[channel.sampler].output]
            view = doc.bufferViews[accessor.bufferView]
            values = np.frombuffer(bytes(blob[view.byteOffset:view.byteOffset + view.byteLength]), "<f4") * 100
            blob[view.byteOffset:view.byteOffset + view.byteLength] = values.astype("<f4").tobytes()
    doc.set_binary_blob(bytes(blob))
    turn = [0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)]
    doc.nodes.append(pygltflib.Node(name="Armature", children=list(doc.scenes[0].nodes), rotation=turn,
                                    scale=[0.01, 0.01, 0.01]))
    doc.scenes[0].nodes = [len(doc.nodes) - 1]
    doc.save_binary(str(target))
    return quaternion_matrices(np.array(turn))


def test_an_armature_s_turn_and_scale_above_mixamo_bones_are_applied(tmp_path):
    take = sample("snu_wd2_WalkForwardNormal00.bvh")
    convert(take, tmp_path / "plain.glb")
    turn = blender_style(tmp_path / "plain.glb", tmp_path / "mixamo.glb")
    original, back = read_bvh(take), load_scene(tmp_path / "mixamo.glb")
    a, b = positions(original), positions(back)
    assert np.abs(a @ turn.T - b).max() < 1e-3 * np.ptp(a[0], axis=0).max()
    mapping = map_joints(back)
    assert mapping.missing_core == [] and mapping.joints["hips"] == "mixamorig:Hips"
    result = run_cli("recognize", tmp_path / "mixamo.glb")
    assert result.returncode == 0 and ": walk (score" in result.stdout, result.stdout + result.stderr


def two_animations(tmp_path) -> Path:
    """One file holding a walk and a run (two real sample takes on one Bandai-Namco skeleton)."""
    convert(sample("dataset-1_walk_normal_001.bvh"), tmp_path / "walk.glb")
    convert(sample("dataset-1_run_active_001.bvh"), tmp_path / "run.glb")
    walk, run = pygltflib.GLTF2().load(str(tmp_path / "walk.glb")), pygltflib.GLTF2().load(str(tmp_path / "run.glb"))
    shift = len(walk.binary_blob())
    views, accessors = len(walk.bufferViews), len(walk.accessors)
    for view in run.bufferViews:
        view.byteOffset += shift
    for accessor in run.accessors:
        accessor.bufferView += views
    animation = run.animations[0]
    walk.animations[0].name, animation.name = "walk", "run"
    for sampler in animation.samplers:
        sampler.input += accessors
        sampler.output += accessors
    walk.bufferViews += run.bufferViews
    walk.accessors += run.accessors
    walk.animations.append(animation)
    blob = walk.binary_blob() + run.binary_blob()
    walk.buffers[0].byteLength = len(blob)
    walk.set_binary_blob(blob)
    walk.save_binary(str(tmp_path / "both.glb"))
    return tmp_path / "both.glb"


def test_a_file_of_several_animations_says_which_it_read_and_reads_each_by_name(tmp_path):
    both = two_animations(tmp_path)
    with pytest.warns(Warning, match="holds 2 animations"):
        first = load_scene(both)
    assert first.motion.frame_count == read_bvh(sample("dataset-1_walk_normal_001.bvh")).motion.frame_count
    assert [c["name"] for c in first.contents] == ["walk", "run"]
    run = load_scene(f"{both}#run")
    assert run.motion.frame_count == 72 and run.warnings == [] and run.source_path == f"{both}#run"
    assert load_scene(f"{both}#1").motion.frame_count == 72  # by index
    with pytest.raises(MocapFormatError, match="no animation 'jog' \\(it holds 'walk', 'run'\\)"):
        load_scene(f"{both}#jog")
    assert collect_takes([tmp_path], recursive=True)[:2] == [f"{both}#walk", f"{both}#run"]
    info = run_cli("info", "--json", both)
    assert [t["name"] for t in json.loads(info.stdout)["takes"]] == ["walk", "run"]
    result = run_cli("recognize", f"{both}#walk", f"{both}#run")
    assert result.returncode == 0
    lines = [line for line in result.stdout.splitlines() if not line.startswith(" ")]
    assert ": walk (score" in lines[0] and ": run (score" in lines[1], result.stdout


def test_a_take_inside_a_file_is_exported_learned_and_described(tmp_path):
    both = two_animations(tmp_path)
    assert run_cli("export", f"{both}#run", cwd=tmp_path).returncode == 0
    info = run_cli("info", f"{both}#run.xml")
    assert info.returncode == 0 and "72 frames" in info.stdout, info.stderr
    learned = run_cli("learn", "stroll", f"{both}#walk", "--store", tmp_path / "store")
    assert learned.returncode == 0, learned.stderr
    assert "stroll" in run_cli("classes", "--store", tmp_path / "store").stdout
    described = run_cli("describe", tmp_path, "--store", tmp_path / "store")
    assert described.returncode == 0 and "described 4 takes" in described.stdout, described.stdout + described.stderr
    assert (tmp_path / "both.glb#run.mpeg7.xml").exists() and (tmp_path / "both.glb#walk.mpeg7.xml").exists()


def test_keys_at_24_fps_in_float32_read_at_24_and_fps_resamples(tmp_path):
    scene = read_bvh(sample("m21_walk.bvh"))
    scene.motion.frame_time_s = 1 / 24
    write_gltf(scene, tmp_path / "t.glb")
    assert load_scene(tmp_path / "t.glb").motion.frame_rate_hz == 24.0
    resampled = load_scene(tmp_path / "t.glb", Reading(fps=48))
    assert resampled.motion.frame_rate_hz == 48.0
    assert resampled.motion.frame_count == 2 * (scene.motion.frame_count - 1) + 1
    a, b = positions(load_scene(tmp_path / "t.glb")), positions(resampled)
    assert np.abs(a - b[::2]).max() < 1e-3  # the keys themselves, and between them halfway


def test_samplers_step_linear_slerp_and_cubic_spline():
    keys = np.array([0.0, 1.0])
    times = np.array([-1.0, 0.0, 0.25, 0.5, 1.0, 2.0])
    values = np.array([[0.0, 0.0, 0.0], [4.0, 8.0, -4.0]])
    assert np.allclose(_sample(times, keys, values, "LINEAR", False)[:, 0], [0, 0, 1, 2, 4, 4])
    assert np.allclose(_sample(times, keys, values, "STEP", False)[:, 0], [0, 0, 0, 0, 4, 4])
    # zero tangents: the Hermite curve is smoothstep between the keys
    cubic = np.array([[0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3, [4.0, 8.0, -4.0], [0.0] * 3])
    u = np.clip(times, 0, 1)
    assert np.allclose(_sample(times, keys, cubic, "CUBICSPLINE", False)[:, 0], 4 * (3 * u ** 2 - 2 * u ** 3))
    # a quarter turn about Y: halfway is an eighth, on the short way round even from the other sign
    quarter = np.array([0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)])
    for end in (quarter, -quarter):
        half = _sample(np.array([0.5]), keys, np.array([[0.0, 0.0, 0.0, 1.0], end]), "LINEAR", True)[0]
        angle = 2 * np.degrees(np.arctan2(np.linalg.norm(half[:3]), abs(half[3])))
        assert abs(angle - 45.0) < 1e-9 and abs(np.linalg.norm(half) - 1) < 1e-12


def malformed(tmp_path) -> dict[str, Path]:
    write_gltf(read_bvh(sample("m21_walk.bvh")), tmp_path / "good.glb")
    data = (tmp_path / "good.glb").read_bytes()
    doc = pygltflib.GLTF2().load(str(tmp_path / "good.glb"))
    doc.accessors[doc.animations[0].samplers[0].output].count *= 50
    doc.save_binary(str(tmp_path / "overrun.glb"))
    doc = pygltflib.GLTF2().load(str(tmp_path / "good.glb"))
    doc.nodes[1].children = [0]
    doc.save_binary(str(tmp_path / "cycle.glb"))
    files = {"truncated.glb": data[:len(data) // 2], "junk.glb": b"glTF" + bytes(range(256)) * 4,
             "empty.gltf": b"", "not_json.gltf": b"{ nodes: [", "missing_bin.gltf":
             json.dumps({"asset": {"version": "2.0"}, "nodes": [{"name": "Hips"}],
                         "buffers": [{"uri": "gone.bin", "byteLength": 12}]}).encode()}
    out = {name: tmp_path / name for name in ("overrun.glb", "cycle.glb")}
    for name, content in files.items():
        (tmp_path / name).write_bytes(content)
        out[name] = tmp_path / name
    return out


@pytest.mark.parametrize("name, message", [
    ("truncated.glb", "truncated"), ("junk.glb", "not a glTF file"), ("empty.gltf", "not a glTF file"),
    ("not_json.gltf", "not a glTF file"), ("missing_bin.gltf", "buffer 0 (gone.bin) cannot be read"),
    ("overrun.glb", "reaches past its buffer"), ("cycle.glb", "the nodes' children form a cycle")])
def test_a_malformed_gltf_is_a_one_line_error_naming_the_file(name, message, tmp_path):
    path = malformed(tmp_path)[name]
    with pytest.raises(MocapFormatError, match=re.escape(message)) as caught:
        load_scene(path)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)


def test_the_cli_refuses_a_bad_gltf_without_a_traceback_and_keeps_the_store(tmp_path):
    files = malformed(tmp_path)
    store = tmp_path / "store"
    assert run_cli("learn", "walk", sample("m21_walk.bvh"), "--store", store).returncode == 0
    before = (store / "learned_data.xml").read_bytes()
    for command in (["info"], ["recognize"], ["learn", "walk", "--store", store]):
        result = run_cli(*command, files["truncated.glb"])
        assert result.returncode != 0 and "Traceback" not in result.stderr
        errors = [line for line in result.stderr.splitlines() if "error:" in line]
        assert len(errors) == 1 and "truncated.glb" in errors[0] and "truncated" in errors[0], result.stderr
    assert (store / "learned_data.xml").read_bytes() == before


def test_a_bvh_user_s_commands_do_not_import_the_gltf_library():
    code = ("import sys; from mocapclass.library.pipeline import read_features; "
            f"read_features({str(sample('m21_walk.bvh'))!r}); print('pygltflib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.fixture
def khronos() -> Path:
    if not (KHRONOS / "CesiumMan.glb").exists():
        pytest.skip("the Khronos glTF sample models are not here (set MOCAPCLASS_GLTF_SAMPLES to a folder "
                    "with CesiumMan.glb, RiggedFigure.glb, RiggedSimple.glb)")
    return KHRONOS


def test_khronos_sample_models_read_with_their_skins_and_rates(khronos):
    cesium = load_scene(khronos / "CesiumMan.glb")
    assert (cesium.skeleton.joint_count, cesium.motion.frame_count, cesium.motion.frame_rate_hz) == (19, 48, 24.0)
    assert map_joints(cesium).missing_core == []
    figure = load_scene(khronos / "RiggedFigure.glb")  # two keys 1.25 s apart: set by hand, sampled at 30
    assert figure.skeleton.joint_count == 19 and figure.motion.frame_rate_hz == 30.0
    assert map_joints(figure).missing_core == []
    simple = load_scene(khronos / "RiggedSimple.glb")  # a bending cylinder: two bones, not a body
    assert simple.skeleton.joint_count == 2 and simple.motion.frame_count == 50
