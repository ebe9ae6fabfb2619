"""A second development vocabulary: actions that are not locomotion, beside the floor on the same folds.

Usage: python benchmarks/bench_vocabulary.py [--data DIR] [--half tune|report|all] [--only NAME...] [--jobs N]
                                              [--decider fused|track|plain]

The classes are Bandai-Namco dataset 1's gestures (bow, bye, byebye, guide), performed in 15
styles; the halves are bench_generalize.py's (its first seven styles tune, the other eight report),
so no style of one half is seen by the other. Protocols:

- ``several``: the gestures learned from the half's first 3 styles, the half's other styles recognized;
- ``few``: learned from the half's first style only (one take a class);
- ``loso``: leave one style of the half out;
- ``open``: learned from the first 3 styles; the other styles' gestures recognized, and every
  locomotion take and every other action of the shared set (CMU, m21, Xia, SNU, Bandai's walks,
  runs, kicks, punches, ...) expected to come out unknown; the figure is min(known, unknown).

Every figure is printed beside the plain 1-NN DTW floor (benchmarks/bench_baseline.py) on the same
folds; ``--verbose`` adds the decider each fold's store chose and each candidate's leave-one-out accuracy.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from bench_baseline import nearest_neighbour
from bench_generalize import HALVES, ROOT, family, figure, stores_line, style
from mocapclass.evaluation import evaluate, read_labels

ACTIONS = ("bow", "bye", "byebye", "guide")


def protocols(rows: list[dict], half: str, background: set[str]):
    styles = HALVES[half]
    in_half = [r for r in rows if family(r) != "bandai" or style(r) in styles]
    if half == "tune":
        in_half = [r for r in in_half if family(r) != "woody2"]
    gestures = [r for r in in_half if family(r) == "bandai" and r["class"] in ACTIONS]
    pattern = lambda names: "|".join(f"style {s}" for s in names)  # noqa: E731
    classes = list(ACTIONS)
    yield "several", gestures, dict(classes=classes, train_filter=f"detail={pattern(styles[:3])}",
                                    test_filter=f"detail={pattern(styles[3:])}")
    yield "few", gestures, dict(classes=classes, train_filter=f"detail={pattern(styles[:1])}",
                                test_filter=f"detail={pattern(styles[1:])}")
    yield "loso", gestures, dict(classes=classes, group_by="detail")
    others = sorted({r["class"] for r in in_half} - set(ACTIONS))
    open_rows = [dict(r, role="train" if r["class"] in ACTIONS and style(r) in styles[:3] else "test")
                 for r in in_half if r["file"] not in background]
    yield "open", open_rows, dict(classes=classes, unknown=others, train_filter="role=train", test_filter="role=test")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--half", choices=tuple(HALVES), default="tune")
    parser.add_argument("--only", nargs="*")
    parser.add_argument("--no-baseline", action="store_true")
    parser.add_argument("--no-recognizer", action="store_true", help="the floor alone")
    parser.add_argument("--verbose", action="store_true", help="also what leave-one-out measured on each protocol's stores")
    parser.add_argument("--decider", choices=("fused", "track", "plain"),
                        help="name stretches this way on every store (default: chosen per store by leave-one-out)")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    with open(ROOT / "data" / "samples" / "background" / "labels.csv", newline="", encoding="utf-8") as f:
        background = {r["origin"] for r in csv.DictReader(f)}
    rows = read_labels(args.data / "labels.csv")
    print(f"{'protocol':10s} {'takes':>5s}  {'mocapclass':40s} baseline")
    for name, subset, options in protocols(rows, args.half, background):
        if args.only and name not in args.only:
            continue
        ours = None if args.no_recognizer else evaluate(subset, jobs=args.jobs, recognizer={"decider": args.decider},
                                                         **options)
        base = "-" if args.no_baseline else figure(name, evaluate(subset, jobs=args.jobs, method=nearest_neighbour,
                                                                  **options))
        takes = len(ours.predictions) if ours else "-"
        print(f"{name:10s} {takes:>5}  {figure(name, ours) if ours else '-':40s} {base}", flush=True)
        if ours and args.verbose:
            print(stores_line(ours), flush=True)


if __name__ == "__main__":
    main()
