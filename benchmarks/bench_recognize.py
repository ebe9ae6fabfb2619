"""Recognition speed against 10 learned classes, on long 120 fps takes.

Usage: python benchmarks/bench_recognize.py [--data DIR] [--minutes 1 2 10]

Classes: the ten Bandai-Namco contents with all 15 styles (walk, run, dash, walk-back, walk-left,
walk-right, bow, bye, byebye, guide), each learned from 5 styles. Long takes: the real frames of the
CMU 120 fps takes (01_01, 131_01-03) laid end to end until the length is reached, written as BVH.
Printed per take: the time of ``take_features`` + ``Recognizer.recognize`` (parse, joints, features,
key poses, comparison), the time per minute of capture, and the ratio between the 2- and 1-minute
takes (linear: 2.0; target at most 2.2). Target for 10 minutes: under 10 s on this machine.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

import numpy as np

from mocapclass.learned_store import shipped_background
from mocapclass import read_bvh, write_bvh
from mocapclass.pipeline import read_features
from mocapclass.model import ClassLearner
from mocapclass.recognize import Recognizer
from mocapclass.scene import Motion, Scene

ROOT = Path(__file__).resolve().parent.parent
CLASSES = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right", "bow", "bye", "byebye", "guide")
CYCLIC = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right")
LONG_SOURCES = ("cmu_01_01_forward_jumps_turn_around.bvh", "cmu_131_01_start_walk_stop.bvh",
                "cmu_131_02_start_walk_stop.bvh", "cmu_131_03_start_hop_stop.bvh")


def learn_ten(data: Path) -> Recognizer:
    with open(data / "labels.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["file"].startswith("bandai1/") and r["class"] in CLASSES
                and r["file"].endswith("_001.bvh")]
    chosen = []
    for label in CLASSES:
        chosen += [r for r in rows if r["class"] == label][:5]
    takes = [read_features(str(data / r["file"])) for r in chosen]
    models = ClassLearner(cyclic=CYCLIC).fit(takes, [r["class"] for r in chosen]).models_
    return Recognizer(models, shipped_background())


def long_take(data: Path, minutes: float, folder: Path) -> Path:
    scenes = [read_bvh(data / "cmu" / name) for name in LONG_SOURCES]
    skeleton, frame_time = scenes[0].skeleton, scenes[0].motion.frame_time_s
    needed = int(round(minutes * 60 / frame_time))
    blocks, total = [], 0
    while total < needed:
        for scene in scenes:
            blocks.append(scene.motion.values)
            total += scene.motion.frame_count
    values = np.concatenate(blocks)[:needed]
    path = folder / f"long_{minutes:g}min.bvh"
    write_bvh(Scene(skeleton, Motion(frame_time, values), str(path)), path)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--minutes", type=float, nargs="+", default=[1, 2, 10])
    args = parser.parse_args()
    recognizer = learn_ten(args.data)
    print(f"{len(recognizer.models)} classes, {sum(len(r) for r in recognizer._references.values())} references")
    times = {}
    with tempfile.TemporaryDirectory() as folder:
        for minutes in args.minutes:
            path = long_take(args.data, minutes, Path(folder))
            start = time.perf_counter()
            result = recognizer.recognize(read_features(str(path)))
            times[minutes] = time.perf_counter() - start
            print(f"{minutes:g} min ({result.frames} frames at 120 fps): {times[minutes]:.2f} s, "
                  f"{times[minutes] / minutes:.2f} s per minute, {len(result.segments)} segments")
    if 1 in times and 2 in times:
        print(f"2 min / 1 min = {times[2] / times[1]:.2f} (target <= 2.2)")
    if 10 in times:
        print(f"10 min: {times[10]:.2f} s (target < 10 s)")


if __name__ == "__main__":
    main()
