"""Segments of continuous takes of another actor: HDM05 cuts of one actor joined end to end,
learned from the two other actors (the cross-performer suite's joined row).

Usage: python benchmarks/bench_joined_hdm.py [--data DIR] [--half tune|report|all] [--takes N] [--no-baseline]
                                             [--set NAME=VALUE]

For each of the development actors (``DIR/hdm05_dev``: bd, bk, dg) in turn: the half's actions
(``class_halves``, which bench_performers.py's halves are) learned from every cut of the two others, and ``--takes``
(default 2) joined takes of the actor's own cuts recognized, each one cut of every action joined
end to end (bench_joined.py's join: the root continued, rotations cross-faded over 0.2 s; each
cut converted to BVH first), in an order turned by one for each. Printed: per action frames named
right, wrongly claimed and missed, precision, recall and F1, the macro F1 and the boundary error;
beside it bench_joined.py's sliding-window 1-NN on the same takes.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_generalize import add_set_option, parameters_set  # noqa: E402
from bench_joined import join, predicted_frames, report, score, sliding_nearest, truth_frames  # noqa: E402
from mocapclass.library.evaluation import read_labels  # noqa: E402
from mocapclass import write_bvh  # noqa: E402
from mocapclass.body.layout import FEATURE_RATE_HZ  # noqa: E402
from mocapclass.io.formats import convert  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.recognition.model import ClassLearner  # noqa: E402
from mocapclass.recognition.recognizer import Recognizer  # noqa: E402
from mocapclass.store.learned import shipped_background  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
HDM = "hdm05_dev"
CYCLIC = ("jogLeftCircle4StepsRstart", "sneak2StepsLStart")  # the actions that repeat a step


def class_halves(classes: list[str]) -> dict[str, list[str]]:
    ordered = sorted(classes)
    return {"tune": ordered[0::2], "report": ordered[1::2], "all": ordered}


def hdm_rows(data: Path) -> list[dict]:
    return read_labels(data / HDM / "labels.csv")


def joined(data: Path, half: str, parameters, takes: int = 2, baseline: bool = True, say=print) -> dict:
    """The joined takes' frame counts per action and boundary errors, the product's and (with
    ``baseline``) the sliding-window 1-NN's: {"ours": (counts, errors), "base": ..., "takes": N}."""
    rows = hdm_rows(data)
    classes = class_halves(sorted({r["class"] for r in rows}))[half]
    rows = [r for r in rows if r["class"] in classes]
    ours = {c: {"right": 0, "claimed": 0, "missed": 0} for c in classes}
    base = {c: {"right": 0, "claimed": 0, "missed": 0} for c in classes}
    our_errors, base_errors, count = [], [], 0
    with tempfile.TemporaryDirectory() as folder:
        for actor in sorted({r["actor"] for r in rows}):
            train = [r for r in rows if r["actor"] != actor]
            features = [read_features(r["path"]) for r in train]
            labels = [r["class"] for r in train]
            models = ClassLearner(cyclic=set(CYCLIC) & set(classes)).fit(features, labels).models_
            recognizer = Recognizer(parameters=parameters).fit(models, shipped_background())
            own = {c: [r for r in rows if r["actor"] == actor and r["class"] == c] for c in classes}
            for k in range(min(takes, min(len(v) for v in own.values()))):
                order = classes[k % len(classes):] + classes[:k % len(classes)]
                cuts = []
                for c in order:
                    bvh = Path(folder) / f"{actor}_{c}_{k}.bvh"
                    convert(own[c][k]["path"], bvh)
                    cuts.append(bvh)
                scene, starts = join(cuts, 0.2)
                path = Path(folder) / f"joined_{actor}_{k}.bvh"
                write_bvh(scene, path)
                take = read_features(str(path))
                result = recognizer.recognize(take)
                frames, frame_time = scene.motion.frame_count, scene.motion.frame_time_s
                truth = truth_frames(order, starts, frames)
                score(truth, predicted_frames(result, frames), starts, frame_time, ours, our_errors)
                count += 1
                say(f"{actor} #{k}: " + ", ".join(f"{s.class_path} {s.start_s:.1f}-{s.end_s:.1f}"
                                                  for s in result.segments if not s.composed))
                say("  truth: " + ", ".join(f"{label} {a * frame_time:.1f}-{b * frame_time:.1f}"
                                            for label, a, b in zip(order, starts, starts[1:] + [frames])))
                if baseline:
                    per_feature = sliding_nearest(features, labels, take)
                    at = np.minimum((np.arange(frames) * frame_time * FEATURE_RATE_HZ).astype(int), len(per_feature) - 1)
                    score(truth, per_feature[at], starts, frame_time, base, base_errors)
    return {"ours": (ours, our_errors), "base": (base, base_errors) if baseline else None, "takes": count,
            "classes": classes}


def macro_f1(counts: dict) -> float:
    f1s = []
    for n in counts.values():
        precision = n["right"] / max(n["right"] + n["claimed"], 1)
        recall = n["right"] / max(n["right"] + n["missed"], 1)
        f1s.append(2 * precision * recall / max(precision + recall, 1e-9))
    return float(np.mean(f1s))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--half", choices=("tune", "report", "all"), default="tune")
    parser.add_argument("--takes", type=int, default=2, help="joined takes an actor")
    parser.add_argument("--no-baseline", action="store_true")
    add_set_option(parser)
    args = parser.parse_args()
    found = joined(args.data, args.half, parameters_set(parser, args), args.takes, not args.no_baseline,
                   say=lambda line: print(line, flush=True))
    print(f"\n{found['takes']} joined takes of {len(found['classes'])} actions, each learned from the two other actors")
    report("mocapclass", *found["ours"], targets="")
    if found["base"]:
        report("sliding-window 1-NN with majority smoothing", *found["base"], targets="")

if __name__ == "__main__":
    main()
