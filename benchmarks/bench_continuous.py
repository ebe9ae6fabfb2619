"""Real continuous takes with frame ranges marked by hand: where recognition starts and ends each motion.

Usage: python benchmarks/bench_continuous.py [--data DIR] [--no-baseline] [--set NAME=VALUE]

The ranges are benchmarks/continuous_labels.csv's (file, class, first and last frame, how it was
marked): CMU 131_01 and 131_02's walks between high steps, CMU 01_01's forward jumps between
turns, woody2's vertical and forward jumps (Physics_Jump00, 03) and the 21-joint CMU retarget's
hopping (m21_jump), each read off plots of the feet's and hips' heights over the frames (to about 10
frames); ``ignore`` marks frames that are neither the class nor clearly not (a lunge, a high step,
the small steps of a turn), left out of the counts; the rest of each take is none of the classes.
walk, run and jump are learned with the CLI's code from every shared walk/run/jump BVH take but those
of the take's session (CMU subject 131 or 01, woody2's Physics jumps, the take itself). Printed per
class: frames named right, wrongly claimed, missed, precision, recall, F1, and the median distance
from each marked boundary to the nearest change of the predicted label (unknown counts as a label);
beside it the plain baseline on the same takes and training (bench_joined.py's sliding-window 1-NN
with majority smoothing).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_generalize import add_set_option, parameters_set  # noqa: E402
from bench_joined import report, sliding_nearest  # noqa: E402
from mocapclass.body.layout import FEATURE_RATE_HZ  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.recognition.model import ClassLearner  # noqa: E402
from mocapclass.recognition.recognizer import Recognizer  # noqa: E402
from mocapclass.store.learned import shipped_background  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
LABELS = Path(__file__).resolve().parent / "continuous_labels.csv"
CLASSES = ("walk", "run", "jump")
SESSIONS = ("cmu/cmu_131_", "cmu/cmu_01_", "extra/snu_wd2_Physics_Jump")  # takes learned from none of one


def session(file: str) -> str:
    return next((s for s in SESSIONS if file.startswith(s)), file)


def count(truth: np.ndarray, predicted: np.ndarray, bounds: list[int], frame_time: float, counts: dict,
          errors: list) -> None:
    """Add a take's frame counts per class (frames marked ``ignore`` left out) and its boundary errors."""
    scored = truth != "ignore"
    for c in counts:
        counts[c]["right"] += int(np.sum(scored & (predicted == c) & (truth == c)))
        counts[c]["claimed"] += int(np.sum(scored & (predicted == c) & (truth != c)))
        counts[c]["missed"] += int(np.sum(scored & (predicted != c) & (truth == c)))
    changes = np.flatnonzero(predicted[1:] != predicted[:-1]) + 1
    errors += [float(np.min(np.abs(changes - b))) * frame_time if len(changes) else float("inf") for b in bounds]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--no-baseline", action="store_true")
    add_set_option(parser)
    args = parser.parse_args()
    parameters = parameters_set(parser, args)
    with open(LABELS, newline="", encoding="utf-8") as f:
        marked = list(csv.DictReader(f))
    with open(args.data / "labels.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["class"] in CLASSES and r["file"].endswith(".bvh")]
    ours = {c: {"right": 0, "claimed": 0, "missed": 0} for c in CLASSES}
    base = {c: {"right": 0, "claimed": 0, "missed": 0} for c in CLASSES}
    our_errors, base_errors = [], []
    for file in dict.fromkeys(m["file"] for m in marked):
        train = [r for r in rows if session(r["file"]) != session(file)]
        features = [read_features(str(args.data / r["file"])) for r in train]
        labels = [r["class"] for r in train]
        models = ClassLearner(cyclic=("walk", "run")).fit(features, labels).models_
        take = read_features(str(args.data / file))
        result = Recognizer(parameters=parameters).fit(models, shipped_background()).recognize(take)
        frames, frame_time = take.source_frame_count, take.source_frame_time_s
        truth = np.full(frames, "none", dtype=object)
        bounds = []
        for m in (m for m in marked if m["file"] == file):
            first, last = int(m["first_frame"]), int(m["last_frame"])
            truth[first:last + 1] = m["class"]
            if m["class"] != "ignore":
                bounds += [first, last + 1]
        bounds = [b for b in dict.fromkeys(bounds) if 0 < b < frames and truth[b - 1] != "ignore" != truth[min(b, frames - 1)]]
        predicted = np.full(frames, "unknown", dtype=object)
        for s in result.segments:
            if not s.composed and "/" not in s.class_path:
                predicted[s.start_frame - take.first_source_frame:s.end_frame - take.first_source_frame + 1] = s.class_path
        count(truth, predicted, bounds, frame_time, ours, our_errors)
        print(f"{file}: " + ", ".join(f"{s.class_path} {s.start_frame}-{s.end_frame}" for s in result.segments
                                      if not s.composed))
        print("  marked: " + ", ".join(f"{m['class']} {m['first_frame']}-{m['last_frame']}" for m in marked
                                       if m["file"] == file and m["class"] != "ignore"), flush=True)
        if not args.no_baseline:
            per_feature = sliding_nearest(features, labels, take)
            at = np.minimum((np.arange(frames) * frame_time * FEATURE_RATE_HZ).astype(int), len(per_feature) - 1)
            count(truth, per_feature[at], bounds, frame_time, base, base_errors)
    print()
    marked_classes = [c for c in CLASSES if ours[c]["right"] + ours[c]["missed"]]
    for name, counts, errors in (("mocapclass", ours, our_errors),
                                 ("sliding-window 1-NN with majority smoothing", base, base_errors)):
        if name == "mocapclass" or not args.no_baseline:
            report(name, {c: counts[c] for c in marked_classes}, errors, "")
            stray = {c: counts[c]["claimed"] for c in CLASSES if c not in marked_classes and counts[c]["claimed"]}
            if stray:
                print("  frames claimed by a class marked nowhere: " + ", ".join(f"{c} {n}" for c, n in stray.items()))


if __name__ == "__main__":
    main()
