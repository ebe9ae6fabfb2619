"""The plain baseline every accuracy figure is compared with: 1-nearest-neighbour DTW over whole takes.

Usage: python benchmarks/bench_baseline.py LABELS.csv [the split options of ``mocapclass evaluate``]

A take is its normalised, heading-aligned joint positions (the position columns of
:mod:`mocapclass.features`: relative to the pelvis, in a frame that turns with the body, in units
of the body part), at 10 Hz. Its class is the class of the training take nearest by dynamic time
warping (Euclidean frame distance, path cost divided by n + m), and ``unknown`` when that distance
is beyond the largest distance from a training take to its nearest other training take of its own
class (no limit when no class has two takes). It runs on exactly the folds ``mocapclass evaluate``
makes from the same options (``evaluate``'s ``method`` hook) and prints the same summary.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from mocapclass.evaluation import UNKNOWN, evaluate, read_labels
from mocapclass.features import FEATURE_JOINTS, FEATURE_RATE_HZ, group_slices

RATE_HZ = 10.0
_STEP = int(round(FEATURE_RATE_HZ / RATE_HZ))
_POSITIONS = np.concatenate([np.arange(group_slices()[j].start, group_slices()[j].start + 3) for j in FEATURE_JOINTS])


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """DTW cost of two sequences (n, D), (m, D) under Euclidean frame distance, divided by n + m."""
    cost = np.sqrt(np.maximum((a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2 * a @ b.T, 0.0))
    total = np.cumsum(cost[0])
    for row in cost[1:]:
        entry = np.minimum(total, np.concatenate([[np.inf], total[:-1]]))
        prefix = np.cumsum(row)
        total = prefix + np.minimum.accumulate(entry - np.concatenate([[0.0], prefix[:-1]]))
    return float(total[-1] / (len(a) + len(b)))


def nearest_neighbour(train, labels, test, classes) -> list[str]:
    sequences = [t.values[::_STEP, _POSITIONS] for t in train]
    own = []
    for i, (a, label) in enumerate(zip(sequences, labels)):
        same = [dtw_distance(a, b) for j, (b, other) in enumerate(zip(sequences, labels)) if j != i and other == label]
        if same:
            own.append(min(same))
    limit = max(own) if own else np.inf
    out = []
    for take in test:
        query = take.values[::_STEP, _POSITIONS]
        distances = [dtw_distance(query, b) for b in sequences]
        best = int(np.argmin(distances))
        out.append(labels[best] if distances[best] <= limit else UNKNOWN)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("labels")
    parser.add_argument("--classes")
    parser.add_argument("--unknown")
    parser.add_argument("--group-by")
    parser.add_argument("--train-filter")
    parser.add_argument("--test-filter")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    split = lambda text: text.split(",") if text else None  # noqa: E731
    result = evaluate(read_labels(args.labels), classes=split(args.classes), unknown=split(args.unknown),
                      group_by=args.group_by, train_filter=args.train_filter, test_filter=args.test_filter,
                      jobs=args.jobs, method=nearest_neighbour)
    if args.json:
        print(json.dumps(result.as_dict()))
        return
    line = f"baseline 1-NN DTW: accuracy {result.accuracy:.3f} ({len(result.predictions)} takes, {result.folds} folds)"
    if result.unknown_rate == result.unknown_rate:  # not NaN: there were takes of unlearned classes
        line += f"; known {result.known_accuracy:.3f}, unknown {result.unknown_rate:.3f}"
    print(line)


if __name__ == "__main__":
    main()
