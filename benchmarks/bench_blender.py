"""The Blender add-on's recognize on a long take against the command line's own time on it.

Usage: python benchmarks/bench_blender.py [--minutes 10] [--runs 3]

Needs ``bpy`` (Blender as a Python module) in this Python. A real sample take (m21's walk, 60 fps,
21 joints) is repeated to ``--minutes`` and imported into a fresh Blender with Blender's BVH
importer; the add-on (``mocapclass blender-addon``) is installed and enabled. Timed, each the best
of ``--runs``: ``bpy.ops.mocapclass.recognize()`` on the imported action (sampling the armature
frame by frame, writing the take, running the command, marking the segments), and ``mocapclass
recognize`` run on the BVH file as a fresh process. Issue 48's target: at most 3x.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mocapclass import read_bvh, write_bvh
from mocapclass.body.scene import Motion, Scene

ROOT = Path(__file__).resolve().parent.parent

SCENARIO = """
import json, sys, time
import bpy
zip_path, take, runs, command = sys.argv[sys.argv.index("--") + 1:][:4]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
bpy.ops.preferences.addon_enable(module="mocapclass_blender")
bpy.context.preferences.addons["mocapclass_blender"].preferences.command = command
bpy.ops.preferences.addon_enable(module="io_anim_bvh")
bpy.ops.import_anim.bvh(filepath=take, update_scene_duration=True, update_scene_fps=True)
spent = []
for _ in range(int(runs)):
    for marker in list(bpy.context.scene.timeline_markers):
        bpy.context.scene.timeline_markers.remove(marker)
    start = time.perf_counter()
    bpy.ops.mocapclass.recognize()
    spent.append(time.perf_counter() - start)
print("OUT " + json.dumps({"seconds": spent, "markers": len(bpy.context.scene.timeline_markers)}), flush=True)
import os
os._exit(0)
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    scene = read_bvh(ROOT / "data" / "samples" / "m21_walk.bvh")
    times = max(1, int(round(args.minutes * 60 / scene.motion.duration_s)))
    long = Scene(scene.skeleton, Motion(scene.motion.frame_time_s, np.tile(scene.motion.values, (times, 1))), "long")
    command = f"{sys.executable} -m mocapclass"
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        take, addon, script = folder / "long.bvh", folder / "addon.zip", folder / "scenario.py"
        write_bvh(long, take)
        subprocess.run([sys.executable, "-m", "mocapclass", "blender-addon", str(addon)], check=True, capture_output=True)
        script.write_text(SCENARIO)
        env = dict(os.environ, BLENDER_USER_SCRIPTS=str(folder / "scripts"), BLENDER_USER_CONFIG=str(folder / "config"))
        done = subprocess.run([sys.executable, str(script), "--", str(addon), str(take), str(args.runs), command],
                              capture_output=True, text=True, env=env)
        line = next((x for x in done.stdout.splitlines() if x.startswith("OUT ")), None)
        if line is None:
            sys.exit(f"the Blender scenario failed:\n{done.stdout[-1500:]}\n{done.stderr[-1500:]}")
        addon_s = json.loads(line[4:])
        cli = []
        for _ in range(args.runs):
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "mocapclass", "recognize", str(take)], check=True, capture_output=True)
            cli.append(time.perf_counter() - start)
    best_addon, best_cli = min(addon_s["seconds"]), min(cli)
    print(f"{long.motion.frame_count} frames ({long.motion.duration_s / 60:.1f} min, {long.skeleton.joint_count} joints), "
          f"{addon_s['markers']} markers")
    print(f"add-on recognize {best_addon:.2f} s, CLI recognize {best_cli:.2f} s: {best_addon / best_cli:.2f}x "
          f"(target <= 3x)")


if __name__ == "__main__":
    main()
