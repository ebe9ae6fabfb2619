"""BVH reader throughput against numpy.loadtxt alone on the same numeric blocks.

Usage: python benchmarks/bench_io.py [--data DIR] [--largest N] [--repeat R] [--scale K]

For each take (the N largest BVH files under DIR, default ../shared/data, else data/samples) it
prints the reader's full parse time (header, hierarchy, numbers, checks) as MB/s, the time
``numpy.loadtxt`` needs for the numeric block alone (already in memory), and their ratio; best of R
runs each. ``--scale K`` adds one large take made by repeating the largest take's real frames K
times (written to a temporary folder), to see the ratio at studio file sizes. Then, for every FBX
take under DIR: the time to read it into a scene, binary as it is and as ASCII (written by our
writer), and the share of that spent on the node tree. Last, one real take repeated to
``--minutes`` of capture (default 10) written as GLB, .usdc, .usda and C3D (its joints as
markers) by our writers: the time to read each into a scene beside the BVH's.
"""

from __future__ import annotations

import argparse
import io
import tempfile
import time
from pathlib import Path

import numpy as np

from mocapclass import read_bvh
from mocapclass.body.kinematics import forward_kinematics
from mocapclass.body.scene import Motion, Scene
from mocapclass.io.formats import load_scene, read_fbx, write_bvh, write_gltf, write_usd
from mocapclass.io.formats.fbx_tree import read_tree, write_text

ROOT = Path(__file__).resolve().parent.parent


def numeric_block(path: Path) -> bytes:
    raw = path.read_bytes()
    return raw[raw.index(b"\n", raw.index(b"Frame Time")) + 1:]


def best_time(work, repeat: int) -> float:
    return best_times([work], repeat)[0]


def best_times(works, repeat: int) -> list[float]:
    """The best of ``repeat`` runs of each; the works take turns, so a noisy spell hits them alike."""
    best = [float("inf")] * len(works)
    for _ in range(repeat):
        for k, work in enumerate(works):
            start = time.perf_counter()
            work()
            best[k] = min(best[k], time.perf_counter() - start)
    return best


def scaled_take(path: Path, times: int, folder: Path) -> Path:
    raw = path.read_bytes()
    block = numeric_block(path)
    header = raw[:len(raw) - len(block)]
    frames = read_bvh(path).motion.frame_count
    header = header.replace(f"Frames: {frames}".encode(), f"Frames: {frames * times}".encode(), 1)
    header = header.replace(f"Frames:\t{frames}".encode(), f"Frames:\t{frames * times}".encode(), 1)
    if not block.endswith(b"\n"):
        block += b"\n"
    out = folder / f"{path.stem}_x{times}.bvh"
    out.write_bytes(header + block * times)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = ROOT.parent / "shared" / "data"
    parser.add_argument("--data", type=Path, default=default if default.exists() else ROOT / "data" / "samples")
    parser.add_argument("--largest", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--scale", type=int, default=40)
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args()

    takes = sorted(args.data.rglob("*.bvh"), key=lambda p: p.stat().st_size, reverse=True)[:args.largest]
    with tempfile.TemporaryDirectory() as tmp:
        if args.scale > 1 and takes:
            takes.append(scaled_take(takes[0], args.scale, Path(tmp)))
        print(f"{'take':52s} {'MB':>7s} {'reader s':>9s} {'MB/s':>7s} {'loadtxt s':>10s} {'ratio':>6s}")
        total_reader = total_loadtxt = 0.0
        for path in takes:
            size_mb = path.stat().st_size / 1e6
            block = numeric_block(path)
            reader, loadtxt = best_times([lambda: read_bvh(path), lambda: np.loadtxt(io.BytesIO(block), ndmin=2)],
                                         args.repeat)
            total_reader += reader
            total_loadtxt += loadtxt
            print(f"{path.name[:52]:52s} {size_mb:7.2f} {reader:9.4f} {size_mb / reader:7.1f} {loadtxt:10.4f} "
                  f"{reader / loadtxt:6.2f}")
        print(f"all: reader / loadtxt = {total_reader / total_loadtxt:.2f} (target <= 1.3)")

    fbx = sorted(args.data.rglob("*.fbx"))
    if fbx:
        print(f"\n{'FBX take':24s} {'MB':>6s} {'s of capture':>13s} {'binary s':>9s} {'tree':>6s} "
              f"{'ASCII MB':>9s} {'ASCII s':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        for path in fbx:
            scene = read_fbx(path)
            binary = best_time(lambda: read_fbx(path), args.repeat)
            tree_time = best_time(lambda: read_tree(path), args.repeat)
            text = Path(tmp) / path.name
            write_text(*read_tree(path)[:1], text)
            ascii_time = best_time(lambda: read_fbx(text), args.repeat)
            print(f"{path.name[:24]:24s} {path.stat().st_size / 1e6:6.2f} {scene.motion.duration_s:13.2f} "
                  f"{binary:9.3f} {tree_time / binary:6.0%} {text.stat().st_size / 1e6:9.2f} {ascii_time:8.3f}")

    formats(ROOT / "data" / "samples" / "m21_walk.bvh", args.minutes, args.repeat)


def write_markers(scene: Scene, path: Path) -> None:
    """The scene's joints as C3D markers (millimetres), one a joint, by the c3d package."""
    import warnings
    import c3d
    positions = forward_kinematics(scene.skeleton, scene.motion)[:, :scene.skeleton.joint_count]
    writer = c3d.Writer(point_rate=scene.motion.frame_rate_hz, point_units="mm  ")
    points = np.zeros((len(positions), positions.shape[1], 5))
    points[:, :, :3] = positions * 10
    writer.add_frames([(frame, np.zeros((0, 0))) for frame in points])
    writer.set_point_labels(scene.skeleton.names)
    with open(path, "wb") as f, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        writer.write(f)


def formats(take: Path, minutes: float, repeat: int) -> None:
    scene = read_bvh(take)
    times = max(1, int(round(minutes * 60 / scene.motion.duration_s)))
    long = Scene(scene.skeleton, Motion(scene.motion.frame_time_s, np.tile(scene.motion.values, (times, 1))), "long")
    print(f"\n{take.name} x{times}: {long.motion.duration_s / 60:.1f} min, {long.motion.frame_count} frames, "
          f"{long.skeleton.joint_count} joints")
    with tempfile.TemporaryDirectory() as tmp:
        files = {ext: Path(tmp) / f"long{ext}" for ext in (".bvh", ".glb", ".usdc", ".usda", ".c3d")}
        write_bvh(long, files[".bvh"])
        write_gltf(long, files[".glb"])
        write_usd(long, files[".usdc"])
        write_usd(long, files[".usda"])
        write_markers(long, files[".c3d"])
        spent = best_times([lambda p=p: load_scene(p) for p in files.values()], max(1, repeat // 2))
        print(f"{'format':8s} {'MB':>7s} {'read s':>8s} {'x BVH':>6s}")
        for (ext, path), seconds in zip(files.items(), spent):
            print(f"{ext:8s} {path.stat().st_size / 1e6:7.1f} {seconds:8.2f} {seconds / spent[0]:6.2f}")


if __name__ == "__main__":
    main()
