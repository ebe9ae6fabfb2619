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
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from in_blender import run_scenario
from mocapclass import read_bvh, write_bvh
from mocapclass.body.scene import Motion, Scene

ROOT = Path(__file__).resolve().parent.parent

SCENARIO = """
import time
spent = []
for _ in range(int(extra[0])):
    for marker in list(scene.timeline_markers):
        scene.timeline_markers.remove(marker)
    start = time.perf_counter()
    bpy.ops.mocapclass.recognize()
    spent.append(time.perf_counter() - start)
out.update(seconds=spent, markers=len(scene.timeline_markers))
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
        take = folder / "long.bvh"
        write_bvh(long, take)
        addon_s, done = run_scenario(SCENARIO, folder, take, str(args.runs), command=command)
        if addon_s is None:
            sys.exit(f"the Blender scenario failed:\n{done.stdout[-1500:]}\n{done.stderr[-1500:]}")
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
