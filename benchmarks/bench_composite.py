"""Composite motions: walking or running while waving, each class found on the body parts it uses.

Usage: python benchmarks/bench_composite.py [--data DIR] [--half tune|report|all] [--protocol loso|several]
                                            [--out DIR] [--verbose]

The material is real Bandai-Namco dataset 1 captures layered as an animator layers them
(:func:`layering.layered (tests/layering.py)`): the lower body (legs, pelvis, spine, head) of a walk or run
and the arms of a bye, byebye or guide of the same style, as long as the shorter of the two. The
truth of each class is where its own take moves (the locomotion's legs, the gesture's arms:
:func:`truth_span`), in the layered take's frames. The store learns walk, run, bye, byebye and guide from one-class takes of other
styles, never layered: ``loso`` leaves one style of the half out at a time (the store learns the
half's other styles), ``several`` learns the half's first 3 styles and recognizes the others. The
halves are bench_generalize.py's (constants chosen on ``tune``, figures reported on ``report``).
``--layered-training`` learns each walk and run with another take's gesture on its arms: what the
arms do must not matter to walk (its learned parts, and one-class walks still named walk).

Printed per half: frame F1 of the locomotion class and of the gesture class over all layered
takes, with composition (mocapclass) and without it (the one-class recognizer: the same store
and takes, composed segments left out); and how many one-class takes of the tested styles gained
a composed segment they should not have (a walk's arm swing taken for a wave).
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np

from bench_generalize import HALVES
from mocapclass.body.layout import lane_activity
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from layering import layered  # noqa: E402
from mocapclass.store.learned import shipped_background
from mocapclass.recognition.model import ClassLearner
from mocapclass.library.pipeline import read_features
from mocapclass.recognition.recognizer import Recognizer

ROOT = Path(__file__).resolve().parent.parent
LOWER, UPPER = ("walk", "run"), ("bye", "byebye", "guide")
TRUTH_SHARE = 0.2


def takes(data: Path, cls: str, style: str) -> list[Path]:
    return sorted((data / "bandai1").glob(f"dataset-1_{cls}_{style}_*.bvh"))


def truth_span(path: Path, frames: int, lane: str) -> tuple[int, int]:
    """Where a take's motion is, in its source frames within the layered take's ``frames``: from the
    first to the last frame its lane's joints (the locomotion's legs and torso, the gesture's arms)
    move at a fifth of their 95th-percentile speed or more (a threshold of the take's own, not the
    recognizer's; a sad wave's arms move at a tenth of a normal one's)."""
    features = read_features(str(path))
    speed = lane_activity(features.values, lane)
    moving = np.flatnonzero(speed >= TRUTH_SHARE * np.percentile(speed, 95))
    first, last = (int(f) for f in features.source_frame(moving[[0, -1]]))
    return min(first, frames - 1), min(last, frames - 1)


def layered_takes(data: Path, style: str, folder: Path) -> list[dict]:
    """Every locomotion take of the style layered with every gesture of the style."""
    out = []
    for lower_class in LOWER:
        for lower in takes(data, lower_class, style):
            for upper_class in UPPER:
                for upper in takes(data, upper_class, style):
                    path = folder / f"{lower.stem}+{upper_class}.bvh"
                    frames = layered(lower, upper, path)
                    out.append({"path": path, "frames": frames, "style": style,
                                "truth": {lower_class: truth_span(lower, frames, "lower"),
                                          upper_class: truth_span(upper, frames, "upper")}})
    return out


def store(data: Path, styles, layered_in: Path | None = None) -> Recognizer:
    """Walk, run, bye, byebye and guide learned from the styles' takes; with ``layered_in``, each
    walk and run learned with the arms of one of the style's gestures instead (in turn), layered
    into that folder: what the arms do must not matter to walk."""
    features, labels = [], []
    for style in styles:
        gestures = [g for cls in UPPER for g in takes(data, cls, style)]
        for cls in LOWER + UPPER:
            for k, path in enumerate(takes(data, cls, style)):
                if layered_in is not None and cls in LOWER and gestures:
                    arms = gestures[(k + LOWER.index(cls)) % len(gestures)]
                    layered(path, arms, layered_in / f"train-{path.stem}+{arms.stem}.bvh")
                    path = layered_in / f"train-{path.stem}+{arms.stem}.bvh"
                features.append(read_features(str(path)))
                labels.append(cls)
    models = ClassLearner(cyclic=set(LOWER)).fit(features, labels).models_
    return Recognizer().fit(models, shipped_background())


def one_class(recognizer: Recognizer) -> Recognizer:
    """The same recognizer without composition (what recognition gave before it)."""
    plain = copy.copy(recognizer)
    plain.fitted_ = copy.copy(recognizer.fitted_)
    plain.fitted_.lanes = {}
    return plain


def frame_f1(items: list[dict], found: list[list[tuple[str, int, int]]], role: tuple[str, ...]) -> float:
    """F1 over all layered takes' frames of the class of ``role`` (LOWER or UPPER) they hold."""
    tp = fp = fn = 0
    for item, segments in zip(items, found):
        cls = next(c for c in item["truth"] if c in role)
        truth, predicted = np.zeros(item["frames"], bool), np.zeros(item["frames"], bool)
        first, last = item["truth"][cls]
        truth[first:last + 1] = True
        for name, a, b in segments:
            if name == cls:
                predicted[a:b + 1] = True
        tp += int((truth & predicted).sum())
        fp += int((~truth & predicted).sum())
        fn += int((truth & ~predicted).sum())
    return 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else float("nan")


def folds(half: str, protocol: str):
    styles = HALVES[half]
    if protocol == "several":
        yield styles[:3], styles[3:]
        return
    for style in styles:
        yield [s for s in styles if s != style], [style]


def run(data: Path, half: str, protocol: str, folder: Path, verbose: bool, layered_training: bool = False) -> None:
    items, found, plain_found, names = [], [], [], Counter()
    false_layers, one_class_takes, parts, walks_named = [], 0, Counter(), Counter()
    for train, test in folds(half, protocol):
        recognizer = store(data, train, folder if layered_training else None)
        parts.update(f"{cls} on {'+'.join(recognizer.parts_[cls])}" for cls in LOWER + UPPER)
        plain = one_class(recognizer)
        for style in test:
            for item in layered_takes(data, style, folder):
                features = read_features(str(item["path"]))
                segments = [(s.class_path, s.start_frame, s.end_frame) for s in recognizer.recognize(features).segments]
                items.append(item)
                found.append(segments)
                plain_found.append([(s.class_path, s.start_frame, s.end_frame)
                                    for s in plain.recognize(features).segments])
                gesture = next(c for c in item["truth"] if c in UPPER)
                named = [n for n, _, _ in segments if n in UPPER]
                names[(gesture, named[0] if named else "-")] += 1
                if verbose:
                    print(f"  {item['path'].name}: truth {item['truth']}; found {segments}", flush=True)
            for cls in LOWER + UPPER:
                for path in takes(data, cls, style):
                    features = read_features(str(path))
                    with_layers, without = (len(r.recognize(features).segments) for r in (recognizer, plain))
                    if cls in LOWER:
                        best = recognizer.recognize(features).best
                        walks_named[best.cls == cls if best else False] += 1
                    one_class_takes += 1
                    if with_layers > without:
                        false_layers.append(f"{path.name}: {[s.class_path for s in recognizer.recognize(features).segments]}")
        print(f"  fold {train[0]}..: {len(items)} layered takes so far", file=sys.stderr, flush=True)
    print(f"{half} half, {protocol}{', walk and run learned from layered takes' if layered_training else ''}: "
          f"{len(items)} layered takes")
    print(f"  body parts of the folds' classes: {dict(sorted(parts.items()))}")
    print(f"  one-class walks and runs of the tested styles named right: {walks_named[True]} of {sum(walks_named.values())}")
    print(f"  locomotion frame F1  {frame_f1(items, found, LOWER):.3f}   one-class recognizer {frame_f1(items, plain_found, LOWER):.3f}")
    print(f"  gesture frame F1     {frame_f1(items, found, UPPER):.3f}   one-class recognizer {frame_f1(items, plain_found, UPPER):.3f}")
    anyname = [[(next((c for c in it["truth"] if c in UPPER)) if n in UPPER else n, a, b) for n, a, b in f] for it, f in zip(items, found)]
    print(f"  gesture frames, any gesture's name counted: F1 {frame_f1(items, anyname, UPPER):.3f}")
    print(f"  gestures named (truth -> first named): {dict(sorted(names.items()))}")
    print(f"  one-class takes given a composed segment: {len(false_layers)} of {one_class_takes}")
    for line in false_layers:
        print(f"    {line}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--half", choices=tuple(HALVES), default="tune")
    parser.add_argument("--protocol", choices=("loso", "several"), default="loso")
    parser.add_argument("--out", type=Path, help="keep the layered takes here (default: a temporary folder)")
    parser.add_argument("--verbose", action="store_true")
    parser.add_argument("--layered-training", action="store_true",
                        help="learn walk and run from layered takes (their arms another take's gesture)")
    args = parser.parse_args()
    if not (args.data / "bandai1").is_dir():
        parser.error(f"no Bandai-Namco dataset 1 under {args.data}")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        run(args.data, args.half, args.protocol, args.out, args.verbose, args.layered_training)
        return
    with tempfile.TemporaryDirectory() as folder:
        run(args.data, args.half, args.protocol, Path(folder), args.verbose, args.layered_training)


if __name__ == "__main__":
    main()
