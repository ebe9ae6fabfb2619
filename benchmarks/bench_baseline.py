"""The floor every accuracy figure is compared with: 1-nearest-neighbour DTW over whole takes
(and the second yardstick, MiniRocket + ridge over the same channels: :func:`minirocket`).

Usage: python benchmarks/bench_baseline.py LABELS.csv [the split options of ``mocapclass evaluate``]

A take is its posture at 30 Hz (:data:`mocapclass.body.layout.POSTURE_JOINTS`: twelve joints relative
to the pelvis in a frame turned with the line between the thighs, the pelvis height and horizontal
speed, all over the body's height). Its class is the class of the training take nearest by dynamic
time warping (:func:`mocapclass.recognition.compare.posture_distance`: sqrt of the path's squared Euclidean
cost over n + m), and ``unknown`` when that distance is beyond ``LIMIT_FACTOR`` times the
``LIMIT_QUANTILE`` of the training takes' leave-one-out nearest same-class distances (no limit when
no class has two takes). One fixed setting for every protocol. It runs on exactly the folds
``mocapclass evaluate`` makes from the same options (``evaluate``'s ``method`` hook) and prints the
same summary.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from mocapclass.recognition.compare import posture_distance
from mocapclass.library.evaluation import UNKNOWN, evaluate, read_labels
from mocapclass.recognition.rocket import Rocket

LIMIT_FACTOR = 2.0
LIMIT_QUANTILE = 0.95


def nearest_neighbour(train, labels, test, classes) -> list[str]:
    sequences = [t.posture for t in train]
    own = []
    for i, (a, label) in enumerate(zip(sequences, labels)):
        same = [posture_distance(a, b) for j, (b, other) in enumerate(zip(sequences, labels)) if j != i and other == label]
        if same:
            own.append(min(same))
    limit = LIMIT_FACTOR * float(np.quantile(own, LIMIT_QUANTILE)) if own else np.inf
    out = []
    for take in test:
        distances = [posture_distance(take.posture, b) for b in sequences]
        best = int(np.argmin(distances))
        out.append(labels[best] if distances[best] <= limit else UNKNOWN)
    return out


def minirocket(train, labels, test, classes) -> list[str]:
    """The second yardstick: MiniRocket's features of each whole take's posture (the floor's
    channels; :mod:`mocapclass.recognition.rocket`, checked against aeon's there) and a ridge
    classifier over them; a closed set (no unknown). With one class learned, that class."""
    if len(set(labels)) < 2:
        return [labels[0]] * len(test)
    rocket = Rocket().fit([t.posture for t in train], list(labels))
    return [rocket.classes_[int(np.argmax(scores))] for scores in rocket.decisions([t.posture for t in test])]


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
