"""The README's picture of the Blender add-on: a take recognized in Blender, rendered at each
timeline marker the add-on put, each picture labelled with its marker's name.

Usage (a Python with both bpy and mocapclass installed):
    python scripts/blender_picture.py docs/blender_markers.png

The take is three real sample takes of one Bandai-Namco skeleton joined end to end (walk, run,
walk; ``benchmarks/bench_joined.py``'s join). Blender runs headless in a subprocess: the add-on
(``mocapclass blender-addon``) installed and enabled, the take imported with Blender's BVH
importer, ``bpy.ops.mocapclass.recognize()``, then at each marker's frame the posed skeleton drawn
as tubes from each joint to its parent and rendered with the Workbench engine; the renders are
put side by side.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_joined import join  # noqa: E402
from in_blender import run_scenario  # noqa: E402
from mocapclass import write_bvh  # noqa: E402

TAKES = ["dataset-1_walk_normal_001.bvh", "dataset-1_run_active_001.bvh", "dataset-1_walk_normal_001.bvh"]

BLENDER = r'''
import math
import numpy as np
out_prefix = extra[0]
bpy.ops.mocapclass.recognize()
markers = sorted(((m.frame, m.name) for m in scene.timeline_markers))
out["markers"] = markers
# a body to render, made anew at each frame: a bevelled curve from each joint to its parent
world = np.array(obj.matrix_world)
heads0 = np.array([world @ np.append(np.array(b.head), 1) for b in obj.pose.bones if b.parent])[:, :3]
height = float(np.ptp(heads0[:, 2]))
def body_at():
    curve = bpy.data.curves.new("body", "CURVE"); curve.dimensions = "3D"; curve.bevel_depth = 0.02 * height
    pts = []
    def at(p):
        return (world @ np.append(np.array(p), 1))[:3]
    segments = [(b.parent.head, b.head) for b in obj.pose.bones if b.parent is not None and b.parent.parent is not None]
    segments += [(b.head, b.tail) for b in obj.pose.bones if not b.children and b.parent is not None]
    for a, c in segments:
        ends = [at(a), at(c)]
        spline = curve.splines.new("POLY"); spline.points.add(1)
        for point, end in zip(spline.points, ends):
            point.co = (*end, 1.0)
        pts += ends
    body = bpy.data.objects.new("body", curve); scene.collection.objects.link(body)
    return body, np.array(pts)
scene.render.engine = "BLENDER_WORKBENCH"
scene.display.shading.light = "STUDIO"; scene.display.shading.color_type = "SINGLE"
scene.render.resolution_x, scene.render.resolution_y = 480, 480
scene.render.film_transparent = False
cam_data = bpy.data.cameras.new("cam"); cam = bpy.data.objects.new("cam", cam_data); scene.collection.objects.link(cam)
scene.camera = cam
cam_data.clip_start, cam_data.clip_end = 0.01 * height, 20 * height
text_data = bpy.data.curves.new("label", "FONT"); label = bpy.data.objects.new("label", text_data); scene.collection.objects.link(label)
text_data.size = 0.09 * height; text_data.align_x = "CENTER"
frames = []
for frame, name in markers + [(scene.frame_end, "")][:0]:
    scene.frame_set(frame)
    for old in [o for o in scene.objects if o.name.startswith("body")]:
        bpy.data.objects.remove(old)
    body, pts = body_at()
    centre = pts.mean(axis=0)

    cam.location = (centre[0] + 2.6 * height, centre[1], centre[2] + 0.2 * height); cam.rotation_euler = (math.radians(86), 0, math.radians(90))
    label.location = (centre[0], centre[1], pts[:, 2].max() + 0.12 * height); label.rotation_euler = (math.radians(90), 0, math.radians(90))
    text_data.body = f"frame {frame}: {name}"
    scene.render.filepath = f"{out_prefix}_{frame}.png"
    bpy.ops.render.render(write_still=True)
    frames.append(scene.render.filepath)
out["frames"] = frames
# the frames side by side, one picture
images = [bpy.data.images.load(f) for f in frames]
w, h = images[0].size
strip = np.concatenate([np.array(im.pixels[:]).reshape(h, w, 4) for im in images], axis=1)
joined = bpy.data.images.new("strip", width=w * len(images), height=h, alpha=True)
joined.pixels[:] = strip.ravel()
joined.filepath_raw = out_prefix + ".png"; joined.file_format = "PNG"; joined.save()
out["picture"] = out_prefix + ".png"
'''


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else ROOT / "docs" / "blender_markers.png").resolve()
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        scene, _ = join([ROOT / "data" / "samples" / t for t in TAKES], 0.2)
        write_bvh(scene, folder / "walk_run_walk.bvh")
        said, done = run_scenario(BLENDER, folder, folder / "walk_run_walk.bvh", str(out.with_suffix("")))
        if said is None:
            sys.exit(done.stdout[-2000:] + done.stderr[-2000:])
        print(f"markers {said['markers']}; {said['picture']}")
        for frame in said["frames"]:
            Path(frame).unlink()


if __name__ == "__main__":
    main()
