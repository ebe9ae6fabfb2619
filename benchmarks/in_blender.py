"""A scenario run in a fresh Blender: the ``bpy`` module of this Python in a process of its own,
the add-on installed from the zip ``mocapclass blender-addon`` writes and enabled, its command set
to this Python's mocapclass, a take imported with Blender's own importer (BVH, FBX or glTF), Blender's
user folders in a folder of the caller's. What the scenario puts in ``out`` comes back. Shared by
``bench_blender.py``, ``scripts/blender_picture.py`` and ``tests/test_blender.py``.

In a scenario: ``bpy``, ``scene``, ``obj`` (the imported armature, active), ``extra`` (the
caller's further arguments), ``out`` (a dict, returned as JSON) and ``call(operator, **options)``
(an operator's result; one that reports an error raises in a script, where the UI would show it in
the status bar: its report is printed and ``["CANCELLED"]`` returned).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

SETUP = """
import json, sys
import bpy
zip_path, take, command, *extra = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
bpy.ops.preferences.addon_enable(module="mocapclass_blender")
bpy.context.preferences.addons["mocapclass_blender"].preferences.command = command
if take.endswith(".bvh"):
    bpy.ops.preferences.addon_enable(module="io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=take, update_scene_duration=True, update_scene_fps=True)
elif take.endswith(".fbx"):
    bpy.ops.preferences.addon_enable(module="io_scene_fbx")
    bpy.context.scene.render.fps = 120
    bpy.ops.import_scene.fbx(filepath=take)
else:  # keys on Blender's frames where the take's rate is the scene's (the glTF samples are 30 fps)
    bpy.context.scene.render.fps = 30
    bpy.ops.import_scene.gltf(filepath=take)
scene = bpy.context.scene
bpy.context.view_layer.objects.active = next(o for o in scene.objects if o.type == "ARMATURE")
obj = bpy.context.active_object
out = {}


def call(operator, **options):
    try:
        return sorted(operator(**options))
    except RuntimeError as exc:
        print(str(exc).strip())
        return ["CANCELLED"]
"""


def run_scenario(scenario: str, folder: Path, take: Path, *extra: str, command: str | None = None,
                 timeout: float = 900) -> tuple[dict | None, subprocess.CompletedProcess]:
    """Run ``scenario`` (indented as in the caller's source, or not) after SETUP in a fresh Blender;
    its ``out`` (None where it never printed it) and the finished process."""
    folder = Path(folder)
    addon = folder / "mocapclass_blender.zip"
    if not addon.exists():
        subprocess.run([sys.executable, "-m", "mocapclass", "blender-addon", str(addon)], check=True,
                       capture_output=True)
    script = folder / "scenario.py"
    # out, then leave at once: bpy's teardown at exit can crash after the glTF importer ran
    script.write_text(SETUP + textwrap.dedent(scenario)
                      + '\nprint("OUT " + json.dumps(out), flush=True)\nimport os\nos._exit(0)\n')
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(folder / "scripts"), BLENDER_USER_CONFIG=str(folder / "config"))
    done = subprocess.run([sys.executable, str(script), "--", str(addon), str(take),
                           command or f"{sys.executable} -m mocapclass", *map(str, extra)],
                          capture_output=True, text=True, env=env, timeout=timeout)
    lines = [line for line in done.stdout.splitlines() if line.startswith("OUT ")]
    return (json.loads(lines[-1][4:]) if lines else None), done
