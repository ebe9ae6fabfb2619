"""The shipped default model (walk, run, jump from data/samples) on every other walk/run/jump take.

Usage: python benchmarks/bench_default_model.py [--data DIR] [--list]

Every walk, run or jump take of the shared set (BVH and FBX) whose origin is not one of the
samples the default model was learned from is recognized with the model in ./learned, as
``mocapclass recognize take`` does without ``--store``; and so is every take of other motions
(gestures, kicks, punches, dances, ...; not the variants of locomotion, which are neither: dash,
side and back steps, hops; not the shipped background's takes), which should come out unknown.
Printed: the share whose best class is the labelled one, the share of the others unknown, the
confusion, the share of the takes' frames inside a segment (of the other motions: what is claimed
that is not there), the lowest score of a reported segment, and with ``--list`` one line per take. The plain
baseline (benchmarks/bench_baseline.py) learned from the same 18 samples is printed beside it.
"""

from __future__ import annotations

import argparse
import collections
import csv
from pathlib import Path

from bench_baseline import nearest_neighbour
from mocapclass.library.evaluation import UNKNOWN, read_labels
from mocapclass.library.pipeline import read_features
from mocapclass.store.learned import LearnedStore

ROOT = Path(__file__).resolve().parent.parent
CLASSES = ("walk", "run", "jump")
VARIANTS = ("dash", "walk-back", "walk-left", "walk-right", "hop")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--list", action="store_true")
    args = parser.parse_args()
    with open(ROOT / "data" / "samples" / "labels.csv", newline="", encoding="utf-8") as f:
        samples = list(csv.DictReader(f))
    learned_from = {r["origin"] for r in samples if r["frames"] == "all"}
    with open(ROOT / "data" / "samples" / "background" / "labels.csv", newline="", encoding="utf-8") as f:
        background = {r["origin"] for r in csv.DictReader(f)}
    every = read_labels(args.data / "labels.csv")
    rows = [r for r in every if r["class"] in CLASSES and r["file"] not in learned_from]
    others = [r for r in every if r["class"] not in CLASSES + VARIANTS and r["file"] not in background]
    recognizer = LearnedStore(ROOT / "learned").recognizer()
    sample_takes = [read_features(str(ROOT / "data" / "samples" / r["file"])) for r in samples]
    lowest = float("inf")
    for title, subset, truth in (("walk/run/jump", rows, lambda r: r["class"]), ("other motions", others, lambda r: UNKNOWN)):
        takes = [read_features(r["path"]) for r in subset]
        ours, inside, frames = [], 0, 0
        for row, take in zip(subset, takes):
            result = recognizer.recognize(take)
            ours.append(result.best.cls if result.best else UNKNOWN)
            lowest = min([lowest] + [s.score for s in result.segments])
            inside += result.frames - result.unknown_frames
            frames += result.frames
        base = nearest_neighbour(sample_takes, [r["class"] for r in samples], takes, list(CLASSES))
        if args.list:
            for row, mine, theirs in zip(subset, ours, base):
                print(f"{row['file']:60s} {row['class']:5s} -> {mine:8s} (baseline {theirs})")
        for name, predicted in (("default model", ours), ("baseline 1-NN DTW", base)):
            right = sum(truth(r) == p for r, p in zip(subset, predicted))
            confusion = collections.Counter(f"{r['class']}->{p}" for r, p in zip(subset, predicted) if truth(r) != p)
            print(f"{title}, {name}: {right}/{len(subset)} = {right / len(subset):.3f} right; wrong: {dict(confusion)}")
        print(f"{title}: {inside / frames:.3f} of the takes' frames inside a segment")
    print(f"lowest score of a reported segment: {lowest:.3f}")


if __name__ == "__main__":
    main()
