"""Segmentation check: labelled takes of one skeleton laid end to end with short blends, recognized.

Usage: python benchmarks/bench_segments.py [--data DIR] [--blend-s 0.2]

Each sequence joins real takes of one skeleton (the second take's root is moved to continue where
the first ended; rotations are cross-faded over ``--blend-s``). walk, run and jump are learned, with
the CLI's code, from every shared walk/run/jump BVH take not used in the sequence. Printed:
frame-level precision, recall and F1 per class over all sequences, and the median distance in
seconds from each true boundary to the nearest predicted segment boundary. Targets: F1 >= 0.90,
median boundary error <= 0.3 s.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from pathlib import Path

import numpy as np

from mocapclass.store.learned import shipped_background
from mocapclass import read_bvh, write_bvh
from mocapclass.library.pipeline import read_features
from mocapclass.recognition.model import ClassLearner
from mocapclass.recognition.recognizer import Recognizer
from mocapclass.body.scene import Motion, Scene

ROOT = Path(__file__).resolve().parent.parent
CLASSES = ("walk", "run", "jump")
SEQUENCES = {
    "xia (CMU skeleton, 120 fps)": [("cmu/xia_neutral_01_000.bvh", "walk"), ("cmu/xia_angry_13_000.bvh", "run"),
                                    ("cmu/xia_sexy_01_000.bvh", "walk"), ("cmu/xia_neutral_16_000.bvh", "jump")],
    "woody2 (30 fps)": [("extra/snu_wd2_WalkForwardNormal00.bvh", "walk"),
                        ("extra/snu_wd2_1foot_contact_run.bvh", "run"),
                        ("extra/snu_wd2_long_broad_jump.bvh", "jump"),
                        ("extra/snu_wd2_WalkForwardFast00.bvh", "walk")],
    "Bandai-Namco (30 fps)": [("bandai1/dataset-1_walk_happy_001.bvh", "walk"),
                              ("bandai1/dataset-1_run_happy_001.bvh", "run"),
                              ("bandai1/dataset-1_walk_proud_001.bvh", "walk"),
                              ("bandai1/dataset-1_run_proud_001.bvh", "run")],
}


def join(paths: list[Path], blend_s: float) -> tuple[Scene, list[int]]:
    """One scene from several takes of one skeleton; returns it and each take's first frame."""
    scenes = [read_bvh(p) for p in paths]
    skeleton, frame_time = scenes[0].skeleton, scenes[0].motion.frame_time_s
    # the horizontal position channels of every joint: the root's, and a child's that carries the
    # motion where the root stays put (Bandai-Namco: joint_Root still, Hips moving)
    root = [skeleton.channel_starts[j] + k for j, layout in enumerate(skeleton.channels)
            for k, c in enumerate(layout) if c in ("Xposition", "Zposition")]
    rotations = [skeleton.channel_starts[j] + k for j, layout in enumerate(skeleton.channels)
                 for k, c in enumerate(layout) if c.endswith("rotation")]
    blend = max(1, int(round(blend_s / frame_time)))
    values, starts = scenes[0].motion.values.copy(), [0]
    for scene in scenes[1:]:
        nxt = scene.motion.values.copy()
        nxt[:, root] += values[-1, root] - nxt[0, root]  # continue from where the last take ended
        nxt[:, rotations] -= 360 * np.round((nxt[0, rotations] - values[-1, rotations]) / 360)
        weight = np.linspace(0, 1, blend)[:, None]
        values[-blend:] = (1 - weight) * values[-blend:] + weight * nxt[:blend]
        starts.append(len(values) - blend // 2)
        values = np.concatenate([values, nxt[blend:]])
    return Scene(skeleton, Motion(frame_time, values), "joined"), starts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--blend-s", type=float, default=0.2)
    args = parser.parse_args()
    with open(args.data / "labels.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["class"] in CLASSES and r["file"].endswith(".bvh")]
    counts = {c: {"tp": 0, "fp": 0, "fn": 0} for c in CLASSES}
    boundary_errors = []
    with tempfile.TemporaryDirectory() as folder:
        for title, parts in SEQUENCES.items():
            used = {p for p, _ in parts}
            train = [r for r in rows if r["file"] not in used]
            takes = [read_features(str(args.data / r["file"])) for r in train]
            models = ClassLearner(cyclic=("walk", "run")).fit(takes, [r["class"] for r in train]).models_
            scene, starts = join([args.data / p for p, _ in parts], args.blend_s)
            path = Path(folder) / "joined.bvh"
            write_bvh(scene, path)
            result = Recognizer().fit(models, shipped_background()).recognize(read_features(str(path)))
            frames = scene.motion.frame_count
            truth = np.empty(frames, dtype=object)
            for (_, label), first, last in zip(parts, starts, starts[1:] + [frames]):
                truth[first:last] = label
            predicted = np.full(frames, "unknown", dtype=object)
            for s in result.segments:
                predicted[s.start_frame:s.end_frame + 1] = s.class_path
            for c in CLASSES:
                counts[c]["tp"] += int(np.sum((predicted == c) & (truth == c)))
                counts[c]["fp"] += int(np.sum((predicted == c) & (truth != c)))
                counts[c]["fn"] += int(np.sum((predicted != c) & (truth == c)))
            predicted_bounds = np.array(sorted({s.start_frame for s in result.segments}
                                               | {s.end_frame + 1 for s in result.segments}))
            for b in starts[1:]:
                error = np.min(np.abs(predicted_bounds - b)) * scene.motion.frame_time_s \
                    if len(predicted_bounds) else float("inf")
                boundary_errors.append(error)
            print(f"{title}: " + ", ".join(f"{s.class_path} {s.start_s:.1f}-{s.end_s:.1f} s" for s in result.segments))
            print("  truth: " + ", ".join(f"{label} {a * scene.motion.frame_time_s:.1f}-"
                                          f"{b * scene.motion.frame_time_s:.1f} s"
                                          for (_, label), a, b in zip(parts, starts, starts[1:] + [frames])))
    print(f"\n{'class':8s}{'precision':>10s}{'recall':>8s}{'F1':>7s}")
    for c, n in counts.items():
        precision = n["tp"] / max(n["tp"] + n["fp"], 1)
        recall = n["tp"] / max(n["tp"] + n["fn"], 1)
        f1 = 2 * precision * recall / max(precision + recall, 1e-9)
        print(f"{c:8s}{precision:10.3f}{recall:8.3f}{f1:7.3f}")
    print(f"median boundary error: {np.median(boundary_errors):.2f} s over {len(boundary_errors)} boundaries "
          f"(target <= 0.3 s; F1 target >= 0.90)")


if __name__ == "__main__":
    main()
