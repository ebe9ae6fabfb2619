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

from bench_generalize import HALVES, family, of_half, style, styles_pattern
from bench_generalize import main as run

ACTIONS = ("bow", "bye", "byebye", "guide")


def protocols(rows: list[dict], half: str, background: set[str]):
    styles, in_half, pattern = HALVES[half], of_half(rows, half), styles_pattern
    gestures = [r for r in in_half if family(r) == "bandai" and r["class"] in ACTIONS]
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


if __name__ == "__main__":
    run(protocols, __doc__.splitlines()[0])
