"""Segments of continuous takes of styles never learned: Bandai-Namco contents joined end to end.

Usage: python benchmarks/bench_joined.py [--data DIR] [--half tune|report] [--train-styles N] [--no-baseline]
                                         [--set NAME=VALUE]

Issue 46's protocol on the shared data: walk, run, byebye (waving both hands) and guide (one arm
raised to show the way) are learned from the half's first N styles (default 1: one take a class;
the halves are bench_generalize.py's, so no style of one half is seen by the other), and each other
style of the half gives one take: its four takes of those contents joined end to end
(its join: the root continued, rotations cross-faded over 0.2 s), in an order turned
by one for each style so every class is sometimes first and last. Printed per class: frames named
right, frames wrongly claimed, frames missed, precision, recall and F1; the macro F1; the median
and 90th percentile of the distance from each true boundary to the nearest change of the predicted
label (unknown counts as a label). Beside it the plain baseline on the same takes: a sliding-window
1-NN (2 s windows every 0.5 s, each named by the nearest 2 s window of the training takes by DTW
over the floor's posture channels, benchmarks/bench_baseline.py's), each frame the majority of the
windows over it, then a 1 s majority filter.
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_generalize import HALVES, add_set_option, parameters_set, style  # noqa: E402
from mocapclass import read_bvh, write_bvh  # noqa: E402
from mocapclass.body.canonical import map_joints  # noqa: E402
from mocapclass.body.kinematics import forward_kinematics  # noqa: E402
from mocapclass.body.layout import FEATURE_RATE_HZ  # noqa: E402
from mocapclass.body.scene import Motion, Scene  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.recognition.compare import posture_distances  # noqa: E402
from mocapclass.recognition.model import ClassLearner  # noqa: E402
from mocapclass.recognition.recognizer import Recognizer  # noqa: E402
from mocapclass.store.learned import shipped_background  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CLASSES = ("walk", "run", "byebye", "guide")
CYCLIC = ("walk", "run")
WINDOW_S, HOP_S, SMOOTH_S = 2.0, 0.5, 1.0


def ground(positions: np.ndarray, ends: list[int]) -> float:
    """Where a take's floor is, along +Y (every shared BVH's up): the 5th percentile over its frames
    of its lowest foot or toe joint."""
    return float(np.percentile(positions[:, ends, 1].min(axis=1), 5))


def heading(positions: np.ndarray, thighs: tuple[int, int]) -> float:
    """The body's heading about +Y (radians) in a frame's joint positions: across the hips, turned a quarter."""
    across = positions[thighs[1]] - positions[thighs[0]]  # left to right
    return float(np.arctan2(-across[2], across[0]))


def join(paths: list[Path], blend_s: float) -> tuple[Scene, list[int]]:
    """One scene from several takes of one skeleton; returns it and each take's first frame. Each
    take after the first goes on as one capture would: turned about the vertical to the heading
    the one before ended with, moved to where it ended, on its floor (takes captured apart stand
    on floors up to 0.027 leg lengths apart, Xia's, as much as a walk lifts its feet), its joints'
    rotations cross-faded over ``blend_s``. A join that kept each take's own heading turned the
    body up to 21 rad/s at the cross-fade, which a second's description of the motion averages
    into the takes on either side."""
    scenes = [read_bvh(p) for p in paths]
    skeleton, frame_time = scenes[0].skeleton, scenes[0].motion.frame_time_s
    mapping = map_joints(scenes[0]).indices(skeleton)
    ends = [mapping[j] for j in ("left_foot", "right_foot", "left_toe", "right_toe") if j in mapping]
    thighs = (mapping["left_thigh"], mapping["right_thigh"])
    first = skeleton.channel_starts[0]
    layout = skeleton.channels[0]  # the root's: its position and rotation move everything below it
    position = [first + layout.index(f"{a}position") for a in "XYZ"]
    rotation = [first + k for k, c in enumerate(layout) if c.endswith("rotation")]
    order = "".join(layout[k - first][0] for k in rotation)  # BVH's intrinsic order, scipy's upper case
    others = [skeleton.channel_starts[j] + k for j in range(1, skeleton.joint_count)
              for k, c in enumerate(skeleton.channels[j]) if c.endswith("rotation")]

    def world(values: np.ndarray) -> np.ndarray:
        return forward_kinematics(skeleton, Motion(frame_time, values))

    floor = ground(world(scenes[0].motion.values), ends)
    blend = max(1, int(round(blend_s / frame_time)))
    values, starts = scenes[0].motion.values.copy(), [0]
    for scene in scenes[1:]:
        nxt = scene.motion.values.copy()
        last, own = world(values[-1:])[0], world(nxt[:1])[0]
        turn = Rotation.from_euler("y", heading(last, thighs) - heading(own, thighs))
        nxt[:, rotation] = (turn * Rotation.from_euler(order, nxt[:, rotation], degrees=True)).as_euler(order, degrees=True)
        nxt[:, position] = turn.apply(nxt[:, position])
        nxt[:, rotation] = np.unwrap(np.concatenate([values[-1:, rotation], nxt[:, rotation]]), period=360, axis=0)[1:]
        nxt[:, others] -= 360 * np.round((nxt[0, others] - values[-1, others]) / 360)
        moved = world(nxt[:1])[0]
        nxt[:, position[0]] += last[mapping["hips"], 0] - moved[mapping["hips"], 0]  # where the last take ended
        nxt[:, position[2]] += last[mapping["hips"], 2] - moved[mapping["hips"], 2]
        nxt[:, position[1]] += floor - ground(world(nxt), ends)  # on the first take's floor
        weight = np.linspace(0, 1, blend)[:, None]
        values[-blend:] = (1 - weight) * values[-blend:] + weight * nxt[:blend]
        starts.append(len(values) - blend // 2)
        values = np.concatenate([values, nxt[blend:]])
    return Scene(skeleton, Motion(frame_time, values), "joined"), starts


def pieces(posture: np.ndarray, window: int, hop: int) -> list[tuple[int, np.ndarray]]:
    """(first frame, window) of a posture sequence, every ``hop`` frames (the whole if shorter)."""
    if len(posture) <= window:
        return [(0, posture)]
    return [(a, posture[a:a + window]) for a in range(0, len(posture) - window + 1, hop)]


def sliding_nearest(train, labels, take) -> np.ndarray:
    """The baseline's label of each feature frame of ``take`` (see the module)."""
    window, hop = int(WINDOW_S * FEATURE_RATE_HZ), int(HOP_S * FEATURE_RATE_HZ)
    bank, names = [], []
    for features, label in zip(train, labels):
        for _, piece in pieces(features.posture, window, hop):
            bank.append(piece)
            names.append(label)
    votes = [Counter() for _ in range(take.frame_count)]
    for first, piece in pieces(take.posture, window, hop):
        label = names[int(np.argmin(posture_distances(piece, bank)))]
        for frame in range(first, first + len(piece)):
            votes[frame][label] += 1
    per_frame = [v.most_common(1)[0][0] if v else "unknown" for v in votes]
    half = int(SMOOTH_S * FEATURE_RATE_HZ) // 2
    return np.array([Counter(per_frame[max(0, k - half):k + half + 1]).most_common(1)[0][0]
                     for k in range(len(per_frame))], dtype=object)


def truth_frames(labels: list[str], starts: list[int], frames: int) -> np.ndarray:
    """The label of each frame of a joined take: each part's from its first frame on."""
    truth = np.empty(frames, dtype=object)
    for label, first, last in zip(labels, starts, starts[1:] + [frames]):
        truth[first:last] = label
    return truth


def predicted_frames(result, frames: int) -> np.ndarray:
    """The class a recognition gives each frame (its top-level segments, composed ones aside), else unknown."""
    predicted = np.full(frames, "unknown", dtype=object)
    for s in result.segments:
        if not s.composed and "/" not in s.class_path:
            predicted[s.start_frame:s.end_frame + 1] = s.class_path
    return predicted


def score(truth: np.ndarray, predicted: np.ndarray, starts: list[int], frame_time: float, counts: dict,
          errors: list) -> None:
    """Add a take's frame counts per class (``counts``' classes) and its boundary errors (seconds)
    to ``counts``, ``errors``."""
    for c in counts:
        counts[c]["right"] += int(np.sum((predicted == c) & (truth == c)))
        counts[c]["claimed"] += int(np.sum((predicted == c) & (truth != c)))
        counts[c]["missed"] += int(np.sum((predicted != c) & (truth == c)))
    changes = np.flatnonzero(predicted[1:] != predicted[:-1]) + 1
    for b in starts[1:]:
        errors.append(float(np.min(np.abs(changes - b))) * frame_time if len(changes) else float("inf"))


def report(name: str, counts: dict, errors: list,
           targets: str = "targets: F1 >= 0.85 with every class found, median <= 0.25 s") -> None:
    print(f"{name}")
    print(f"  {'class':8s}{'right':>7s}{'claimed':>9s}{'missed':>8s}{'precision':>11s}{'recall':>8s}{'F1':>7s}")
    f1s = []
    for c, n in counts.items():
        precision = n["right"] / max(n["right"] + n["claimed"], 1)
        recall = n["right"] / max(n["right"] + n["missed"], 1)
        f1 = 2 * precision * recall / max(precision + recall, 1e-9)
        f1s.append(f1)
        print(f"  {c:8s}{n['right']:7d}{n['claimed']:9d}{n['missed']:8d}{precision:11.3f}{recall:8.3f}{f1:7.3f}")
    print(f"  macro F1 {np.mean(f1s):.3f}; boundary error median {np.median(errors):.2f} s, "
          f"90th percentile {np.percentile(errors, 90, method='nearest'):.2f} s over {len(errors)} boundaries"
          + (f" ({targets})" if targets else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--half", choices=("tune", "report"), default="tune")
    parser.add_argument("--train-styles", type=int, default=1)
    parser.add_argument("--no-baseline", action="store_true")
    add_set_option(parser)
    args = parser.parse_args()
    parameters = parameters_set(parser, args)
    with open(args.data / "labels.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["file"].startswith("bandai1/") and r["class"] in CLASSES]
    styles = HALVES[args.half]
    train_styles, test_styles = styles[:args.train_styles], styles[args.train_styles:]
    train = [r for r in rows if style(r) in train_styles]
    features = [read_features(str(args.data / r["file"])) for r in train]
    labels = [r["class"] for r in train]
    models = ClassLearner(cyclic=CYCLIC).fit(features, labels).models_
    recognizer = Recognizer(parameters=parameters).fit(models, shipped_background())
    ours = {c: {"right": 0, "claimed": 0, "missed": 0} for c in CLASSES}
    base = {c: {"right": 0, "claimed": 0, "missed": 0} for c in CLASSES}
    our_errors, base_errors = [], []
    with tempfile.TemporaryDirectory() as folder:
        for k, test_style in enumerate(test_styles):
            order = CLASSES[k % len(CLASSES):] + CLASSES[:k % len(CLASSES)]
            files = {r["class"]: r["file"] for r in rows if style(r) == test_style and r["file"].endswith("_001.bvh")}
            if set(files) != set(CLASSES):
                continue
            scene, starts = join([args.data / files[c] for c in order], 0.2)
            path = Path(folder) / f"joined_{test_style}.bvh"
            write_bvh(scene, path)
            take = read_features(str(path))
            result = recognizer.recognize(take)
            frames = scene.motion.frame_count
            truth = truth_frames(order, starts, frames)
            score(truth, predicted_frames(result, frames), starts, scene.motion.frame_time_s, ours, our_errors)
            print(f"{test_style}: " + ", ".join(f"{s.class_path} {s.start_s:.1f}-{s.end_s:.1f}"
                                                 for s in result.segments if not s.composed))
            print("  truth: " + ", ".join(f"{label} {a * scene.motion.frame_time_s:.1f}-{b * scene.motion.frame_time_s:.1f}"
                                          for label, a, b in zip(order, starts, starts[1:] + [frames])), flush=True)
            if not args.no_baseline:
                per_feature = sliding_nearest(features, labels, take)
                at = np.minimum((np.arange(frames) * scene.motion.frame_time_s * FEATURE_RATE_HZ).astype(int),
                                len(per_feature) - 1)
                score(truth, per_feature[at], starts, scene.motion.frame_time_s, base, base_errors)
    print(f"\n{len(test_styles)} joined takes, learned from {len(train)} takes of {', '.join(train_styles)}")
    report("mocapclass", ours, our_errors)
    if not args.no_baseline:
        report("sliding-window 1-NN with majority smoothing", base, base_errors)


if __name__ == "__main__":
    main()
