"""How many training takes a class needs: accuracy against the number of styles learned from.

Usage: python benchmarks/bench_training_size.py [--data DIR] [--sizes 1 2 3 5 8]

Bandai-Namco dataset 1, the ten contents with all 15 styles: learn from the first N styles (in the
order below, so every size adds to the last), test on the styles never learned from, with
``mocapclass evaluate``'s code (fixed split by the detail column).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mocapclass.library.evaluation import evaluate, read_labels

ROOT = Path(__file__).resolve().parent.parent
CYCLIC = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right")
CLASSES = list(CYCLIC) + ["bow", "bye", "byebye", "guide"]
STYLES = ("normal", "happy", "sad", "angry", "old", "proud", "tired", "childish", "feminine", "masculinity",
          "giant", "active", "chimpira", "musical", "not-confident")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 3, 5, 8])
    args = parser.parse_args()
    rows = [r for r in read_labels(args.data / "labels.csv") if r["file"].startswith("bandai1/")]
    print(f"{'styles learned':>15s} {'takes per class':>16s} {'accuracy':>9s} {'test takes':>11s}")
    for size in args.sizes:
        train = "|".join(f"style {s}" for s in STYLES[:size])
        test = "|".join(f"style {s}" for s in STYLES[size:])
        result = evaluate(rows, classes=CLASSES, train_filter=f"detail={train}", test_filter=f"detail={test}",
                          cyclic=CYCLIC)
        print(f"{size:15d} {size:16d} {result.accuracy:9.3f} {len(result.predictions):11d}")


if __name__ == "__main__":
    main()
