"""A trial for issue 57's evidence: each member's class probabilities for a whole take, calibrated
by a temperature, alone and combined, on the cross-performer suite's whole-take folds.

Usage: python benchmarks/trials_evidence.py [--data DIR] [--only NAME...] [--none]

Members, for each test take of each fold of bench_performers.py's whole-take protocols (both
halves): ``nn``, the plain 1-NN DTW over the floor's posture channels (each class's nearest
training take's distance d, p proportional to exp(-d / T)); ``rocket``, MiniRocket + ridge over the
same channels (its ridge scores s, p proportional to exp(s / T)); ``product``, mocapclass's answer
(its best class worth a probability ``sure``, the rest shared; unknown: every class alike). The
temperatures, ``sure`` and the combinations' weights (log p = w log p_nn + (1 - w) log p_rocket;
and the three members' weighted sum) are chosen on the tune half by the test takes' log-likelihood, then the
report half is measured once with them. Printed per protocol and half: accuracy of each member
and of each combination (closed set: the likeliest class), and the expected calibration error of
each combination's top probability (10 bands). ``--none``: bench_generalize.py's open set and
performer rows instead, the shipped background's takes learned by both yardsticks as one more
class, *none*, which the takes of other classes should get (the product's unknown counts as none).
A trial, not the product: it says what a combination
of the yardsticks' evidence is worth across performers before the recognizer is built on it.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_generalize import protocols as generalize_protocols  # noqa: E402
from bench_performers import protocols  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.library.evaluation import UNKNOWN, evaluate, read_labels  # noqa: E402
from mocapclass.recognition.compare import posture_distance  # noqa: E402
from mocapclass.recognition.rocket import Rocket  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TEMPERATURES = np.geomspace(0.01, 100, 41)
WEIGHTS = np.linspace(0, 1, 11)
SURE = np.linspace(0.5, 0.99, 50)
NONE = "none"  # the shipped background's takes as a class: motion that is none of the learned ones


def answered(said: list[int], sizes: list[int], sure: float) -> list[np.ndarray]:
    """The product's answer as log probabilities: ``sure`` for the class it named, the rest shared
    by the others; unknown: every class alike."""
    out = []
    for s, k in zip(said, sizes):
        p = np.full(k, 1.0 / k) if s < 0 else np.full(k, (1 - sure) / max(k - 1, 1))
        if s >= 0:
            p[s] = sure
        out.append(np.log(p))
    return out


def evidence(records: list, none: list | None = None):
    """An ``evaluate`` method that keeps, per test take, the nn distances and rocket scores of
    each class in ``records`` and answers the nearest neighbour's class; ``none``: the shipped
    background's takes, learned as one more class, ``NONE``, last."""

    def method(train, labels, test, classes):
        classes = list(classes) + ([NONE] if none else [])
        train, labels = list(train) + list(none or []), list(labels) + [NONE] * len(none or [])
        rocket = Rocket().fit([t.posture for t in train], list(labels)) if len(set(labels)) > 1 else None
        scores = rocket.decisions([t.posture for t in test]) if rocket else None
        out = []
        for k, take in enumerate(test):
            distances = np.full(len(classes), np.inf)
            for other, label in zip(train, labels):
                c = classes.index(label)
                distances[c] = min(distances[c], posture_distance(take.posture, other.posture))
            ridge = np.full(len(classes), -np.inf)
            if scores is not None:
                for c, name in enumerate(rocket.classes_):
                    ridge[classes.index(name)] = scores[k][c]
            records.append({"nn": distances, "rocket": ridge})
            out.append(classes[int(np.argmin(distances))])
        return out

    return method


def log_softmax(x: np.ndarray) -> np.ndarray:
    finite = np.where(np.isfinite(x), x, -1e9)
    top = finite.max()
    return finite - top - np.log(np.exp(finite - top).sum())


def members(rows, temperature_nn, temperature_rocket):
    return ([log_softmax(-r["nn"] / temperature_nn) for r in rows],
            [log_softmax(r["rocket"] / temperature_rocket) for r in rows])


def likelihood(logs, truth) -> float:
    return float(sum(lp[t] for lp, t in zip(logs, truth)))


def ece(logs, truth, bands: int = 10) -> float:
    top = np.array([np.exp(lp.max()) for lp in logs])
    right = np.array([int(np.argmax(lp)) == t for lp, t in zip(logs, truth)])
    edges = np.linspace(0, 1, bands + 1)
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (top > a) & (top <= b)
        if inside.any():
            total += inside.sum() / len(top) * abs(top[inside].mean() - right[inside].mean())
    return total


def run_half(data: Path, half: str, only, background, none: list | None = None) -> dict:
    rows = read_labels(data / "labels.csv")
    out = {}
    for name, subset, options in (open_protocols if none else protocols)(rows, half, background):
        if callable(subset) or (only and name not in only):
            continue
        records: list = []
        plain = {k: v for k, v in options.items() if k != "cyclic"}
        result = evaluate(subset, method=evidence(records, none), **plain)
        classes = result.classes + ([NONE] if none else [])
        truth = [classes.index(row["class"] if row["class"] in classes else NONE) for row, _ in result.predictions]
        product = evaluate(subset, jobs=2, **options)  # the same folds in the same order
        said = [cls for _, cls in product.predictions]
        assert [r["path"] for r, _ in product.predictions] == [r["path"] for r, _ in result.predictions]
        unknown = classes.index(NONE) if none else -1  # the product's unknown is none where none is a class
        out[name] = {"records": records, "truth": truth, "classes": classes,
                     "said": [classes.index(c) if c != UNKNOWN else unknown for c in said]}
    return out


def open_protocols(rows, half, background):
    """bench_generalize.py's open set (walk, run and jump learned from the CMU family, every other
    class's takes to come out as none) and its performer row."""
    for name, subset, options in generalize_protocols(rows, half, background):
        if name in ("open", "performer"):
            yield name, subset, options


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--only", nargs="*")
    parser.add_argument("--none", action="store_true", help="the open set, the shipped background learned as none")
    args = parser.parse_args()
    with open(ROOT / "data" / "samples" / "background" / "labels.csv", newline="", encoding="utf-8") as f:
        background = {r["origin"] for r in csv.DictReader(f)}
    none = None
    if args.none:
        none = [read_features(str(p)) for p in sorted((ROOT / "data" / "samples" / "background").glob("*.bvh"))]
    halves = {half: run_half(args.data, half, args.only, background, none) for half in ("tune", "report")}
    tune = halves["tune"]
    every = [r for p in tune.values() for r in p["records"]]
    truth = [t for p in tune.values() for t in p["truth"]]
    t_nn = max(TEMPERATURES, key=lambda t: likelihood(members(every, t, 1.0)[0], truth))
    t_rocket = max(TEMPERATURES, key=lambda t: likelihood(members(every, 1.0, t)[1], truth))
    nn, rocket = members(every, t_nn, t_rocket)
    weight = max(WEIGHTS, key=lambda w: likelihood([log_softmax(w * a + (1 - w) * b) for a, b in zip(nn, rocket)], truth))
    said = [s for p in tune.values() for s in p["said"]]
    sizes = [len(p["classes"]) for p in tune.values() for _ in p["truth"]]
    sure = max(SURE, key=lambda a: likelihood(answered(said, sizes, a), truth))
    ours = answered(said, sizes, sure)
    triple = max(((u, v) for u in WEIGHTS for v in WEIGHTS if u + v <= 1 + 1e-9), key=lambda w: likelihood(
        [log_softmax(w[0] * a + w[1] * b + (1 - w[0] - w[1]) * c) for a, b, c in zip(nn, rocket, ours)], truth))
    print(f"chosen on the tune half: T_nn {t_nn:.3g}, T_rocket {t_rocket:.3g}, weight of nn {weight:.1f}; the product's "
          f"answer worth p {sure:.2f}; three members' weights nn {triple[0]:.1f}, rocket {triple[1]:.1f}, "
          f"product {1 - sum(triple):.1f}")
    print(f"{'half':7s} {'protocol':13s} {'takes':>5s} {'product':>8s} {'(unknown)':>9s} {'nn':>6s} {'rocket':>7s} "
          f"{'nn+rocket':>10s} {'ECE':>6s} {'all three':>10s} {'ECE':>6s}")
    for half, found in halves.items():
        for name, p in found.items():
            a, b = members(p["records"], t_nn, t_rocket)
            c = answered(p["said"], [len(p["classes"])] * len(p["said"]), sure)
            pair = [log_softmax(weight * x + (1 - weight) * y) for x, y in zip(a, b)]
            three = [log_softmax(triple[0] * x + triple[1] * y + (1 - sum(triple)) * z) for x, y, z in zip(a, b, c)]

            def accuracy(logs):
                return float(np.mean([int(np.argmax(lp)) == t for lp, t in zip(logs, p["truth"])]))
            product = float(np.mean([s == t for s, t in zip(p["said"], p["truth"])]))
            unknown = float(np.mean([s == -1 or p["classes"][s] == NONE for s in p["said"]]))
            print(f"{half:7s} {name:13s} {len(p['truth']):5d} {product:8.3f} {unknown:9.3f} {accuracy(a):6.3f} "
                  f"{accuracy(b):7.3f} {accuracy(pair):10.3f} {ece(pair, p['truth']):6.3f} {accuracy(three):10.3f} "
                  f"{ece(three, p['truth']):6.3f}", flush=True)


if __name__ == "__main__":
    main()
