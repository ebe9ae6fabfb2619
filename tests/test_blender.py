"""The Blender add-on, run headless in Blender itself (the ``bpy`` module, which ``.ci/run``
installs where the Python version has a wheel; these tests skip, saying so, without it): the zip
``mocapclass blender-addon`` writes is installed and enabled as Blender installs add-ons, a real
sample take is imported with Blender's own BVH (or glTF) importer, and both operators run. Each
scenario is a fresh Blender process, its user folders in the test's temporary folder."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from conftest import run_cli, sample

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from in_blender import run_scenario  # noqa: E402

needs_bpy = pytest.mark.skipif(importlib.util.find_spec("bpy") is None,
                                reason="bpy (Blender as a Python module) is not installed: pip install bpy==4.2.0 "
                                       "(Python 3.11), as .ci/run does")

def blender(tmp_path, scenario: str, take, store=None, command=None) -> tuple[dict, str]:
    """Run ``scenario`` in a fresh Blender (``in_blender.run_scenario``; ``extra[0]``: the store);
    what it put in ``out``, and its output."""
    out, done = run_scenario(scenario, tmp_path, take, str(store or tmp_path / "store"), command=command, timeout=600)
    assert done.returncode == 0 and out is not None, done.stdout[-2000:] + done.stderr[-2000:]
    return out, done.stdout


def test_the_zip_holds_one_add_on_folder_blender_installs(tmp_path):
    import zipfile
    assert run_cli("blender-addon", tmp_path / "addon.zip").returncode == 0
    with zipfile.ZipFile(tmp_path / "addon.zip") as archive:
        names = archive.namelist()
        source = archive.read("mocapclass_blender/__init__.py").decode()
    assert names == ["mocapclass_blender/__init__.py", "mocapclass_blender/installed.py"]
    assert "bl_info" in source and "def register" in source and "def unregister" in source
    assert run_cli("blender-addon", tmp_path / "addon.zip").returncode == 2  # kept without --force


@needs_bpy
def test_recognize_marks_the_segments_and_learn_adds_the_class(tmp_path):
    out, said = blender(tmp_path, """
        frame = scene.frame_current
        out["recognize"] = call(bpy.ops.mocapclass.recognize)
        out["markers"] = [(m.name, m.frame) for m in scene.timeline_markers]
        kept = obj.animation_data.action["mocapclass"]
        out["segments"] = [(s["class"], s["start_frame"], s["end_frame"]) for s in kept["segments"]]
        out["best"] = kept["best"]["class"]
        out["frame_kept"] = scene.frame_current == frame
        out["learn"] = call(bpy.ops.mocapclass.learn, class_name="stroll", store=extra[0])
    """, sample("snu_wd2_WalkForwardNormal00.bvh"))
    assert out["recognize"] == ["FINISHED"] and out["best"] == "walk" and out["frame_kept"]
    assert out["markers"] and out["markers"][0][0].startswith("walk ")
    assert out["markers"][0][1] == 1 + out["segments"][0][1]  # Blender's frames start at 1
    first, last = out["segments"][0][1] + 1, out["segments"][0][2] + 1
    assert f"Info: walk {first}-{last}" in said
    assert out["learn"] == ["FINISHED"]
    listed = run_cli("classes", "--store", tmp_path / "store")
    assert listed.returncode == 0 and "stroll" in listed.stdout


@needs_bpy
def test_learn_takes_each_range_between_a_marker_name_and_name_end(tmp_path):
    out, said = blender(tmp_path, """
        for name, frame in (("stroll", 5), ("stroll end", 70), ("stroll", 90), ("stroll end", 150)):
            scene.timeline_markers.new(name, frame=frame)
        out["learn"] = call(bpy.ops.mocapclass.learn, class_name="stroll", store=extra[0])
    """, sample("m21_walk.bvh"))
    assert out["learn"] == ["FINISHED"] and "learned stroll from 2 ranges (5-70, 90-150)" in said
    assert "stroll" in run_cli("classes", "--store", tmp_path / "store").stdout


@needs_bpy
def test_an_imported_gltf_armature_is_recognized(tmp_path):
    assert run_cli("convert", sample("dataset-1_run_active_001.bvh"), tmp_path / "run.glb").returncode == 0
    out, _ = blender(tmp_path, """
        out["recognize"] = call(bpy.ops.mocapclass.recognize)
        out["markers"] = [m.name for m in scene.timeline_markers]
    """, tmp_path / "run.glb")
    assert out["recognize"] == ["FINISHED"] and out["markers"] and out["markers"][0].startswith("run ")


@needs_bpy
def test_a_failing_operator_reports_and_leaves_the_scene_as_it_was(tmp_path):
    out, said = blender(tmp_path, """
        out["no_cli"] = call(bpy.ops.mocapclass.recognize)
        out["markers_after_no_cli"] = len(scene.timeline_markers)
        out["kept"] = "mocapclass" in obj.animation_data.action
        bpy.context.preferences.addons["mocapclass_blender"].preferences.command = sys.executable + " -m mocapclass"
        bpy.context.view_layer.objects.active = None
        out["no_armature"] = call(bpy.ops.mocapclass.recognize)
        bpy.context.view_layer.objects.active = obj
        out["no_name"] = call(bpy.ops.mocapclass.learn, class_name=" ", store=extra[0])
        out["bad_store"] = call(bpy.ops.mocapclass.recognize, store=extra[0] + "/not-a-store")
        out["markers"] = len(scene.timeline_markers)
    """, sample("m21_walk.bvh"), command="/nowhere/mocapclass")
    assert out["no_cli"] == out["no_armature"] == out["no_name"] == out["bad_store"] == ["CANCELLED"]
    assert out["markers_after_no_cli"] == out["markers"] == 0 and not out["kept"]
    assert "Error: mocapclass: mocapclass could not be run" in said
    assert "Error: mocapclass: select an armature" in said and "Error: mocapclass: give the class a name" in said
    assert not (tmp_path / "store").exists()


@needs_bpy
@pytest.mark.parametrize("take", ["m21_walk.bvh", "dataset-1_run_active_001.bvh", "dataset-1_run_active_001.glb"])
def test_a_baked_action_read_from_its_keys_is_the_motion_blender_evaluates(tmp_path, take):
    """The fast path (the action's keys, where they alone move the rig) against Blender's own
    evaluation frame by frame, on real takes imported with Blender's BVH importer (Euler ZYX
    rotations) and glTF importer (quaternions)."""
    path = sample(take)
    if take.endswith(".glb"):
        path = tmp_path / take
        assert run_cli("convert", sample(take.replace(".glb", ".bvh")), path).returncode == 0
    out, _ = blender(tmp_path, """
        import numpy as np
        import mocapclass_blender as addon
        first, last = (int(v) for v in obj.animation_data.action.frame_range)
        fast = addon.baked_pose(obj, first, last)
        slow = addon.evaluated_pose(bpy.context, obj, first, last)
        out["euler"] = None if fast is None else float(np.abs(fast - slow).max())
        obj.animation_data.drivers.new('pose.bones["%s"].scale' % obj.pose.bones[0].name)
        out["driven"] = addon.baked_pose(obj, first, last) is None  # a driver: Blender must evaluate
        obj.animation_data.drivers.remove(obj.animation_data.drivers[0])
        out["size"] = float(np.ptp(slow[:, :, :3, 3]))
        out["modes"] = sorted({b.rotation_mode for b in obj.pose.bones})
    """, path)
    assert out["euler"] is not None and out["euler"] < 1e-4 * out["size"], out
    assert out["driven"]


@needs_bpy
def test_a_rigify_rig_s_deform_bones_make_a_body_the_mapping_reads(tmp_path):
    """A human rig generated by Rigify (Blender's own): its DEF- bones hang from ORG- and MCH-
    bones; the take the add-on writes of them keeps the body's tree, and every core joint maps."""
    out, _ = blender(tmp_path, """
        import mocapclass_blender as addon
        bpy.ops.preferences.addon_enable(module="rigify")
        bpy.ops.object.armature_human_metarig_add()
        meta = bpy.context.active_object
        bpy.ops.pose.rigify_generate()
        rig = next(o for o in scene.objects if o.type == "ARMATURE" and o.name not in (meta.name, obj.name))
        _, names, parents = addon.take_bones(rig)
        out["roots"] = [n for n, p in zip(names, parents) if p < 0]
        addon.write_take(bpy.context, rig, extra[0] + ".bvh", 1, 10)
    """, sample("m21_walk.bvh"))
    assert out["roots"] == ["DEF-spine"]
    info = run_cli("info", "--json", tmp_path / "store.bvh")
    found = json.loads(info.stdout)
    assert found["missing_core"] == [], found
    assert (found["mapping"]["left_thigh"], found["mapping"]["left_forearm"]) == ("DEF-thigh.L", "DEF-forearm.L")
    assert found["mapping"]["head"] == "DEF-spine.006"  # the bone that holds the face, not a forehead's


@needs_bpy
def test_an_fbx_armature_imported_with_blender_s_importer_is_recognized(tmp_path, shared):
    out, _ = blender(tmp_path, """
        out["recognize"] = call(bpy.ops.mocapclass.recognize)
        out["markers"] = [m.name for m in scene.timeline_markers]
    """, shared / "fbx" / "cmu_07_01.fbx")
    assert out["recognize"] == ["FINISHED"] and out["markers"] and out["markers"][0].startswith("walk "), out
