"""Discover on real libraries with the labels hidden: how well its clusters match labels.csv.

Usage: python benchmarks/bench_discover.py [--data DIR] [--scale 1000 10000] [--skip-baseline]

1. Bandai-Namco dataset 1's ten contents, one take of each in each of 15 styles (150 takes), with
   ``K = 10`` and with K chosen by ``discover`` itself (the eigengap), on the tune half of the
   styles (bench_generalize.py's first seven, on which the constants were chosen), the report
   half (the other eight) and all of them; cluster purity and adjusted Rand index (scikit-learn)
   against the takes' classes, each stretch counted as its take's class, beside scikit-learn's
   average-linkage clustering of all pairs of the same distances, and the floor the issue gives:
   whole-take DTW on the plain 1-NN's channels with Ward linkage.
2. A second vocabulary: walk, run and jump of every rig in the shared set (CMU, Xia, SNU, m21,
   Bandai), K = 3 and chosen; and the same without Bandai's takes (four other rigs only).
3. Scale: the Bandai stretches copied (each copy's track jittered by 1%) to ``--scale`` stretches:
   seconds to align (each stretch with its 50 nearest by summary) and to cluster.

Every run describes the shared takes into a temporary catalog first (the shipped model), as a user would.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
from sklearn.metrics import adjusted_rand_score

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_generalize import HALVES, family, style  # noqa: E402
from mocapclass.store.catalog import Catalog  # noqa: E402
from mocapclass.library.discover import Stretch, cluster, library_stretches  # noqa: E402
from mocapclass.store.learned import LearnedStore  # noqa: E402
from mocapclass.library.search import describe  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CONTENTS = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right", "bow", "bye", "byebye", "guide")


def purity(truth: list[str], labels) -> float:
    return sum(max(Counter(t for t, p in zip(truth, labels) if p == c).values()) for c in set(labels)) / len(truth)


def floor(data: Path, rows: list[dict], k: int) -> tuple[float, float]:
    """The issue's floor: whole-take DTW on the plain 1-NN's channels, Ward linkage, K clusters."""
    from scipy.cluster.hierarchy import fcluster, linkage
    from scipy.spatial.distance import squareform

    from mocapclass.recognition.compare import posture_distances
    from mocapclass.body.tracks import moving_span, plain_track
    from mocapclass.library.pipeline import read_features

    tracks = []
    for r in rows:
        take = read_features(str(data / r["file"]))
        tracks.append(plain_track(take, *moving_span(take.values)))
    distance = np.array([posture_distances(t, tracks) for t in tracks])
    distance = np.minimum(distance, distance.T)
    np.fill_diagonal(distance, 0.0)
    labels = fcluster(linkage(squareform(distance, checks=False), "ward"), k, "maxclust")
    truth = [r["class"] for r in rows]
    return purity(truth, labels), adjusted_rand_score(truth, labels)


def linkage_of(stretches: list[Stretch], k: int) -> np.ndarray:
    """scikit-learn's agglomerative clustering (average linkage) of every pair's alignment distance."""
    from sklearn.cluster import AgglomerativeClustering

    from mocapclass.recognition.compare import posture_distances

    tracks = [s.track for s in stretches]
    distance = np.array([posture_distances(t, tracks) for t in tracks])
    distance = np.minimum(distance, distance.T)
    np.fill_diagonal(distance, 0.0)
    return AgglomerativeClustering(k, metric="precomputed", linkage="average").fit_predict(distance)


def measure(title: str, stretches: list[Stretch], label: dict[str, str], wanted: list[dict], k: int,
            data: Path, baseline: bool) -> None:
    paths = {os.path.abspath(data / r["file"]) for r in wanted}
    chosen = [s for s in stretches if s.take in paths]
    truth = [label[s.take] for s in chosen]
    covered = len({s.take for s in chosen})
    line = f"   {title:34s} {len(chosen):3d} stretches of {covered}/{len(paths)} takes:"
    for given in (k, None):
        found = cluster(chosen, given)
        line += (f"  K={found.count:2d} ({'given' if given else 'chosen'}) purity {purity(truth, found.labels):.3f}"
                 f" ARI {adjusted_rand_score(truth, found.labels):.3f}")
    agglomerative = linkage_of(chosen, k)  # the same stretches and distances, all pairs, the other way to cluster
    line += f"  | average linkage purity {purity(truth, agglomerative):.3f} ARI {adjusted_rand_score(truth, agglomerative):.3f}"
    if baseline:
        p, a = floor(data, wanted, k)
        line += f"  | floor (plain DTW, Ward, K={k}) purity {p:.3f} ARI {a:.3f}"
    print(line, flush=True)


def scale(stretches: list[Stretch], sizes: list[int]) -> None:
    rng = np.random.default_rng(0)
    print("\n3. scale: the Bandai stretches copied, each copy's track jittered by 1%")
    for size in sizes:
        copies = [Stretch(s.take, s.first_frame, s.last_frame, s.fps,
                          s.track * (1.0 + 0.01 * rng.standard_normal(s.track.shape)))
                  for s in (stretches[i % len(stretches)] for i in range(size))]
        started = time.perf_counter()
        found = cluster(copies, None)
        print(f"   {size:6d} stretches: {time.perf_counter() - started:6.1f} s, {found.alignments} alignments "
              f"({found.alignments / size:.0f} a stretch; all pairs would be {size * (size - 1) // 2}), "
              f"{found.count} clusters", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--scale", type=int, nargs="*", default=[1000, 10000])
    parser.add_argument("--skip-baseline", action="store_true")
    args = parser.parse_args()
    with open(args.data / "labels.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    label = {os.path.abspath(args.data / r["file"]): r["class"] for r in rows}
    with tempfile.TemporaryDirectory() as folder:
        catalog = Path(folder) / "catalog.sqlite"
        started = time.perf_counter()
        describe([str(args.data)], LearnedStore(ROOT / "learned"), catalog=catalog, mpeg7=False, jobs=2)
        print(f"described {args.data} in {time.perf_counter() - started:.0f} s")
        with Catalog(catalog, create=False) as book:
            stretches = library_stretches(book, [str(args.data)], everything=True)
    bandai = [r for r in rows if r["file"].startswith("bandai1/") and r["class"] in CONTENTS
              and r["file"].endswith("_001.bvh")]
    print("\n1. Bandai-Namco dataset 1, ten contents, 15 styles (discover --all, defaults)")
    for half in ("tune", "report", "all"):
        measure(f"{half} half ({len(HALVES[half])} styles)" if half != "all" else "all 15 styles", stretches, label,
                [r for r in bandai if style(r) in HALVES[half]], 10, args.data, not args.skip_baseline)
    locomotion = [r for r in rows if r["class"] in ("walk", "run", "jump")]
    print("\n2. a second vocabulary: walk, run and jump of every rig")
    measure("every rig", stretches, label, locomotion, 3, args.data, not args.skip_baseline)
    measure("without Bandai (four other rigs)", stretches, label, [r for r in locomotion if family(r) != "bandai"], 3,
            args.data, not args.skip_baseline)
    if args.scale:
        scale([s for s in stretches if s.take.startswith(str(args.data / "bandai1"))], args.scale)


if __name__ == "__main__":
    main()
