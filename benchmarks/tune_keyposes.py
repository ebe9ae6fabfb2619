"""How tau (reversal) and delta (cluster) were chosen: key poses per second, and their stability
under capture jitter, on the shared walk, run and jump takes.

Usage: python benchmarks/tune_keyposes.py [--data DIR] [--jitter-deg 0.5]

Jitter: every rotation channel gets Gaussian noise of ``--jitter-deg`` degrees (and positions 1 mm
worth of leg length), the kind of noise a marker system adds. A good threshold is the smallest one
whose key poses barely change under jitter (jitter ignored) while walking still gives a key pose per
step of each limb swing (real swings kept).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from mocapclass.io.takes import read_take
from mocapclass.body.features import extract_features
from mocapclass.body.keyposes import ClusterKeyPoses, ReversalKeyPoses
from mocapclass.body.scene import Motion, Scene

ROOT = Path(__file__).resolve().parent.parent


def jittered(scene: Scene, degrees: float, rng) -> Scene:
    values = scene.motion.values.copy()
    for j, layout in enumerate(scene.skeleton.channels):
        for k, channel in enumerate(layout):
            column = scene.skeleton.channel_starts[j] + k
            values[:, column] += rng.normal(0, degrees, len(values)) if channel.endswith("rotation") else 0
    return Scene(scene.skeleton, Motion(scene.motion.frame_time_s, values), scene.source_path)


def matched_share(a: np.ndarray, b: np.ndarray, tolerance: int = 2) -> float:
    """Share of key frames of a with a key frame of b within tolerance, and vice versa (mean)."""
    if not len(a) or not len(b):
        return 0.0
    ab = np.mean([np.min(np.abs(b - f)) <= tolerance for f in a])
    ba = np.mean([np.min(np.abs(a - f)) <= tolerance for f in b])
    return float((ab + ba) / 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--jitter-deg", type=float, default=0.5)
    parser.add_argument("--per-class", type=int, default=12)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    with open(args.data / "labels.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["class"] in ("walk", "run", "jump") and r["file"].endswith(".bvh")]
    takes = {}
    for label in ("walk", "run", "jump"):
        chosen = [r for r in rows if r["class"] == label][:: max(1, len([r for r in rows if r["class"] == label])
                                                              // args.per_class)][:args.per_class]
        for r in chosen:
            scene, mapping = read_take(args.data / r["file"])
            takes[r["file"]] = (label, extract_features(scene, mapping),
                                extract_features(jittered(scene, args.jitter_deg, rng), mapping))
    print(f"{len(takes)} takes; jitter {args.jitter_deg} deg on every rotation channel")
    for title, extractors in (
            ("reversal tau", [ReversalKeyPoses(tau=t) for t in (0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.15, 0.2, 0.3)]),
            ("cluster delta", [ClusterKeyPoses(delta=d) for d in (0.04, 0.06, 0.08, 0.1, 0.12, 0.15, 0.2, 0.3)])):
        print(f"\n{title:14s} {'walk kp/s':>10s} {'run kp/s':>9s} {'jump kp/s':>10s} {'same under jitter':>18s}")
        for extractor in extractors:
            rates = {label: [] for label in ("walk", "run", "jump")}
            same = []
            for label, clean, noisy in takes.values():
                a, b = extractor.key_frames(clean), extractor.key_frames(noisy)
                rates[label].append(len(a) / max(clean.duration_s, 1e-9))
                same.append(matched_share(a, b))
            value = next(iter(extractor.params.values()))
            print(f"{value:14.2f} {np.median(rates['walk']):10.2f} {np.median(rates['run']):9.2f} "
                  f"{np.median(rates['jump']):10.2f} {np.mean(same):18.3f}")


if __name__ == "__main__":
    main()
