"""Segmentation check: labelled takes of one skeleton laid end to end, on every shared rig, recognized.

Usage: python benchmarks/bench_segments.py [--data DIR] [--half tune|report|all] [--blend-s 0.2]
                                           [--no-baseline] [--set NAME=VALUE]

Each sequence joins real takes of one skeleton (bench_joined.py's join: the second take's root
moved to continue where the first ended, rotations cross-faded over ``--blend-s``): per rig of
the shared set with walk, run or jump takes (the Xia CMU skeleton, woody2, Bandai-Namco, the
21-joint CMU retarget) one sequence for each half, no take in both halves (Bandai's styles are
bench_generalize.py's halves). walk, run and jump are learned, with the CLI's code, from every
shared walk/run/jump BVH take not in the sequence (nor a Bandai take of the sequence's styles).
Printed per class: frames named right, wrongly claimed, missed, precision, recall and F1; the median
distance from each true boundary to the nearest change of the predicted label (unknown counts as
a label); beside it the plain baseline on the same takes and training (bench_joined.py's
sliding-window 1-NN with majority smoothing). Issue 46's target: every class >= 0.85 on the
report half.
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_generalize import add_set_option, parameters_set  # noqa: E402
from bench_joined import join, predicted_frames, report, score, sliding_nearest, truth_frames  # noqa: E402
from mocapclass import write_bvh  # noqa: E402
from mocapclass.body.layout import FEATURE_RATE_HZ  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.recognition.model import ClassLearner  # noqa: E402
from mocapclass.recognition.recognizer import Recognizer  # noqa: E402
from mocapclass.store.learned import shipped_background  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CLASSES = ("walk", "run", "jump")
SEQUENCES = {
    "tune": {
        "xia (CMU skeleton, 120 fps)": [("cmu/xia_neutral_01_000.bvh", "walk"), ("cmu/xia_angry_13_000.bvh", "run"),
                                        ("cmu/xia_sexy_01_000.bvh", "walk"), ("cmu/xia_neutral_16_000.bvh", "jump")],
        "woody2 (30 fps)": [("extra/snu_wd2_WalkForwardNormal00.bvh", "walk"),
                            ("extra/snu_wd2_1foot_contact_run.bvh", "run"),
                            ("extra/snu_wd2_long_broad_jump.bvh", "jump")],
        "Bandai-Namco (30 fps)": [("bandai1/dataset-1_walk_happy_001.bvh", "walk"),
                                  ("bandai1/dataset-1_run_happy_001.bvh", "run"),
                                  ("bandai1/dataset-1_walk_proud_001.bvh", "walk"),
                                  ("bandai1/dataset-1_run_proud_001.bvh", "run")],
        "m21 (CMU retargeted, 21 joints)": [("cmu/m21_walk.bvh", "walk"), ("cmu/m21_jump-across.bvh", "jump")],
    },
    "report": {
        "xia (CMU skeleton, 120 fps)": [("cmu/xia_strutting_01_000.bvh", "walk"), ("cmu/xia_old_13_000.bvh", "run"),
                                        ("cmu/xia_sexy_01_001.bvh", "walk"), ("cmu/xia_depressed_13_000.bvh", "run")],
        "woody2 (30 fps)": [("extra/snu_wd2_WalkForwardFast00.bvh", "walk"),
                            ("extra/snu_wd2_1foot_contact_run2.bvh", "run"),
                            ("extra/snu_wd2_short_broad_jump.bvh", "jump")],
        "Bandai-Namco (30 fps)": [("bandai1/dataset-1_run_masculinity_001.bvh", "run"),
                                  ("bandai1/dataset-1_walk_masculinity_001.bvh", "walk"),
                                  ("bandai1/dataset-1_run_giant_001.bvh", "run"),
                                  ("bandai1/dataset-1_walk_giant_001.bvh", "walk")],
        "m21 (CMU retargeted, 21 joints)": [("cmu/m21_jump.bvh", "jump"), ("cmu/m21_female-walk.bvh", "walk")],
    },
}


def bandai_style(file: str) -> str | None:
    return file.split("_")[2] if file.startswith("bandai1/") else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--half", choices=("tune", "report", "all"), default="tune")
    parser.add_argument("--blend-s", type=float, default=0.2)
    parser.add_argument("--no-baseline", action="store_true")
    add_set_option(parser)
    args = parser.parse_args()
    parameters = parameters_set(parser, args)
    with open(args.data / "labels.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["class"] in CLASSES and r["file"].endswith(".bvh")]
    sequences = [(half, title, parts) for half in ("tune", "report") if args.half in (half, "all")
                 for title, parts in SEQUENCES[half].items()]
    ours = {c: {"right": 0, "claimed": 0, "missed": 0} for c in CLASSES}
    base = {c: {"right": 0, "claimed": 0, "missed": 0} for c in CLASSES}
    our_errors, base_errors = [], []
    with tempfile.TemporaryDirectory() as folder:
        for half, title, parts in sequences:
            used = {p for p, _ in parts}
            styles = {bandai_style(p) for p in used} - {None}
            train = [r for r in rows if r["file"] not in used and bandai_style(r["file"]) not in styles]
            features = [read_features(str(args.data / r["file"])) for r in train]
            labels = [r["class"] for r in train]
            models = ClassLearner(cyclic=("walk", "run")).fit(features, labels).models_
            scene, starts = join([args.data / p for p, _ in parts], args.blend_s)
            path = Path(folder) / "joined.bvh"
            write_bvh(scene, path)
            take = read_features(str(path))
            result = Recognizer(parameters=parameters).fit(models, shipped_background()).recognize(take)
            frames, frame_time = scene.motion.frame_count, scene.motion.frame_time_s
            truth = truth_frames([label for _, label in parts], starts, frames)
            predicted = predicted_frames(result, frames)
            score(truth, predicted, starts, frame_time, ours, our_errors)
            print(f"{half}, {title}: " + ", ".join(f"{s.class_path} {s.start_s:.1f}-{s.end_s:.1f} s"
                                                  for s in result.segments if not s.composed))
            print("  truth: " + ", ".join(f"{label} {a * frame_time:.1f}-{b * frame_time:.1f} s"
                                          for (_, label), a, b in zip(parts, starts, starts[1:] + [frames])), flush=True)
            if not args.no_baseline:
                per_feature = sliding_nearest(features, labels, take)
                at = np.minimum((np.arange(frames) * frame_time * FEATURE_RATE_HZ).astype(int), len(per_feature) - 1)
                score(truth, per_feature[at], starts, frame_time, base, base_errors)
    print(f"\n{len(sequences)} sequences ({args.half} half)")
    report("mocapclass", ours, our_errors)
    if not args.no_baseline:
        report("sliding-window 1-NN with majority smoothing", base, base_errors)
    print("(issue 46's target: every class >= 0.85 on the report half)")


if __name__ == "__main__":
    main()
