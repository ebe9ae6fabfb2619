"""Transitions with the shipped model: do run -> walk, walk -> run and run -> walk -> run come out in order?

Usage: python benchmarks/bench_transitions.py [--data DIR] [--no-baseline]

Issue 46's transition takes on the shared data: for each Bandai-Namco style none of whose walk or
run takes the shipped model (./learned) was learned from, that style's run and walk takes joined
(bench_joined.py's join) as run-walk, walk-run and run-walk-run: 36 takes of a rig the shipped
model holds, but other styles. A take is right when its segments (not composed), in time order,
consecutive ones of one class counted once, give exactly the classes joined. Beside it the plain
baseline of bench_joined.py (sliding-window 1-NN with majority smoothing) learned from the shipped
model's own samples (data/samples, its labels.csv), its frames' labels read the same way.
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_joined import join, sliding_nearest  # noqa: E402
from mocapclass import write_bvh  # noqa: E402
from mocapclass.body.layout import FEATURE_RATE_HZ  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.store.learned import LearnedStore  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ORDERS = (("run", "walk"), ("walk", "run"), ("run", "walk", "run"))


def in_order(labels) -> list[str]:
    """Classes in time order, each run of one class once, unknown left out."""
    out = []
    for label in labels:
        if label != "unknown" and (not out or out[-1] != label):
            out.append(label)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--no-baseline", action="store_true")
    args = parser.parse_args()
    samples = ROOT / "data" / "samples"
    with open(samples / "labels.csv", newline="", encoding="utf-8") as f:
        learned = [r for r in csv.DictReader(f)]
    shipped_styles = {Path(r["file"]).stem.split("_")[2] for r in learned if r["file"].startswith("dataset-1_")}
    with open(args.data / "labels.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["file"].startswith("bandai1/") and r["class"] in ("walk", "run")
                and r["file"].endswith("_001.bvh")]
    styles = sorted({r["detail"].replace("style ", "") for r in rows} - shipped_styles)
    recognizer = LearnedStore(ROOT / "learned").recognizer()
    train = [read_features(str(samples / r["file"])) for r in learned]
    labels = [r["class"] for r in learned]
    ours = base = total = 0
    with tempfile.TemporaryDirectory() as folder:
        for style in styles:
            files = {r["class"]: r["file"] for r in rows if r["detail"] == f"style {style}"}
            if set(files) != {"walk", "run"}:
                continue
            for order in ORDERS:
                scene, _ = join([args.data / files[c] for c in order], 0.2)
                path = Path(folder) / "joined.bvh"
                write_bvh(scene, path)
                take = read_features(str(path))
                result = recognizer.recognize(take)
                found = in_order(s.class_path for s in sorted(result.segments, key=lambda s: s.start_frame)
                                 if not s.composed and "/" not in s.class_path)
                total += 1
                ours += found == list(order)
                line = f"{style:14s} {'-'.join(order):14s} {'-'.join(found) or 'unknown'}"
                if not args.no_baseline:
                    per_frame = sliding_nearest(train, labels, take)
                    at = np.minimum((np.arange(scene.motion.frame_count) * scene.motion.frame_time_s
                                     * FEATURE_RATE_HZ).astype(int), len(per_frame) - 1)
                    theirs = in_order(per_frame[at])
                    base += theirs == list(order)
                    line += f"   baseline {'-'.join(theirs) or 'unknown'}"
                print(line, flush=True)
    print(f"\nin the right order: mocapclass {ours} of {total}" +
          ("" if args.no_baseline else f", sliding-window 1-NN {base} of {total}"))


if __name__ == "__main__":
    main()
