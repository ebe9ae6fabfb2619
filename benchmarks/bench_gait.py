"""The gait columns of the motion track (features.gait_columns) per class, over every shared take.

Usage: python benchmarks/bench_gait.py [--data DIR]

Per class of walk, run, dash, jump, hop and the side and back walks: how many takes, and the
range (min, median, max) of the take's mean pendulum-against-spring column (walks near -1, runs
near +1) and flight column (share of frames with both feet off the ground), over its moving part.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mocapclass.library.evaluation import read_labels
from mocapclass.body.tracks import gait_columns, moving_span
from mocapclass.library.pipeline import read_features

ROOT = Path(__file__).resolve().parent.parent
CLASSES = ("walk", "run", "dash", "jump", "hop", "walk-back", "walk-left", "walk-right")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    args = parser.parse_args()
    by_class: dict[str, list[np.ndarray]] = {c: [] for c in CLASSES}
    for row in read_labels(args.data / "labels.csv"):
        if row["class"] in by_class:
            take = read_features(row["path"])
            by_class[row["class"]].append(gait_columns(take, *moving_span(take.values)).mean(axis=0))
    print(f"{'class':11s} {'takes':>5s}  {'pendulum min / median / max':30s} flight min / median / max")
    for name, rows in by_class.items():
        if rows:
            values = np.array(rows)
            cells = ["{:+.2f} / {:+.2f} / {:+.2f}".format(*np.percentile(values[:, k], [0, 50, 100])) for k in (0, 1)]
            print(f"{name:11s} {len(rows):5d}  {cells[0]:30s} {cells[1]}")


if __name__ == "__main__":
    main()
