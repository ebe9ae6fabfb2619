"""Trials for search by example that were not kept: other representations ranked on the same
retrieval benchmarks as bench_library.py's part 4, from the takes themselves (not the catalog).

Usage: python benchmarks/trials_retrieval.py [--data DIR] [--diffusion]

Each labelled take's moving part, as the recognizer's motion track (10 Hz), ranked against the
others by: the track aligned whole (DTW, ``posture_distances``); in the recognizer's pieces
(``track_distances``, the mean of both ways); a summary (each column's mean and spread, Euclidean);
the sum of the whole alignment and the summary over their medians; each also with the columns
standardized over the library, and with less of the median posture removed. Printed: precision@10
on the ten Bandai-Namco contents and on walk/run/jump of every rig, and across rigs (precision at
min(10, the library's takes of its class), the library every labelled take of the other rig
families), each as all / tune half / report half (bench_library.py's halves).

``--diffusion``: instead, ``similar``'s own distances (the shared takes described into a temporary
catalog) re-ranked by diffusion over the library's graph (manifold ranking: each take joined to its
k nearest, self-tuned weights; the query's k nearest as the seed; f = (I - a S)^-1 y), the graph
of each query's library, and one graph of the whole catalog as discover makes it (a = 0.9, k = 5).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import csv
import os
import statistics
from pathlib import Path

import numpy as np

import mocapclass.body.tracks as tracks_module
from mocapclass.recognition.compare import SampleBank, posture_distances, track_distances
from mocapclass.library.pipeline import read_features

ROOT = Path(__file__).resolve().parent.parent
CONTENTS = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right", "bow", "bye", "byebye", "guide")


def rig_family(name: str) -> str:
    return "bandai" if name.startswith("bandai1/") else "snu" if name.startswith("extra/") else "cmu"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--diffusion", action="store_true", help="similar's distances re-ranked over the library's graph")
    args = parser.parse_args()
    with open(args.data / "labels.csv", newline="") as f:
        rows = [dict(r, path=os.path.abspath(args.data / r["file"])) for r in csv.DictReader(f)]
    paths = [r["path"] for r in rows]
    if args.diffusion:
        return diffusion_trials(args.data, rows, paths)
    takes = {r["path"]: read_features(r["path"]) for r in rows}
    at = {p: i for i, p in enumerate(paths)}
    label = {r["path"]: r["class"] for r in rows}
    family = {r["path"]: rig_family(r["file"]) for r in rows}

    def precision(group, distance, library=None):
        order = {}
        for r in sorted(group, key=lambda r: r["file"]):
            order.setdefault(r["class"], []).append(r["path"])
        tune = {p for members in order.values() for p in members[0::2]}
        members, out = {r["path"] for r in group}, {}
        for r in group:
            among = (library(r) if library else members) - {r["path"]}
            relevant = sum(label[p] == r["class"] for p in among)
            if relevant:
                k = min(10, relevant)
                nearest = sorted(among, key=lambda p: distance[at[r["path"]], at[p]])[:k]
                out[r["path"]] = sum(label[p] == r["class"] for p in nearest) / k
        return (statistics.mean(out.values()), statistics.mean(v for p, v in out.items() if p in tune),
                statistics.mean(v for p, v in out.items() if p not in tune))

    bandai = [r for r in rows if r["file"].startswith("bandai1/") and r["class"] in CONTENTS]
    locomotion = [r for r in rows if r["class"] in ("walk", "run", "jump")]
    every = set(paths)

    def show(name, distance):
        a, b = precision(bandai, distance), precision(locomotion, distance)
        c = precision(locomotion, distance, lambda r: {p for p in every if family[p] != family[r["path"]]})
        print(f"{name:36s} Bandai {a[0]:.3f} ({a[1]:.3f} / {a[2]:.3f})  walk/run/jump {b[0]:.3f} ({b[1]:.3f} / "
              f"{b[2]:.3f})  across rigs {c[0]:.3f} ({c[1]:.3f} / {c[2]:.3f})", flush=True)

    representation = tracks_module.R
    kept = representation.track_posture_share
    for share in (kept, 0.25, 0.0):
        tracks_module.R = replace(representation, track_posture_share=share)
        tracks = [tracks_module.motion_track(takes[p], *tracks_module.moving_span(takes[p].values)) for p in paths]
        spread = np.concatenate(tracks).std(axis=0)
        for scaling in ("as the recognizer", "standardized^0.5") if share == kept else ("as the recognizer",):
            weights = np.ones(len(spread)) if scaling == "as the recognizer" else 1.0 / np.maximum(spread, 1e-3) ** 0.5
            weights = weights / np.sqrt((weights ** 2).mean())
            scaled = [t * weights for t in tracks]
            whole = np.array([posture_distances(t, scaled) for t in scaled])
            summary = np.array([np.concatenate([t.mean(axis=0), t.std(axis=0)]) for t in scaled])
            apart = np.sqrt(((summary[:, None] - summary[None]) ** 2).sum(axis=-1))
            tag = f"share {share:.2f}, {scaling}"
            show(f"whole, {tag}", whole)
            show(f"summary, {tag}", apart)
            show(f"whole + summary, {tag}", whole / np.median(whole) + apart / np.median(apart))
            if share == kept and scaling == "as the recognizer":
                pieces = np.array([track_distances(t, SampleBank(scaled)) for t in scaled])
                show(f"pieces (both ways), {tag}", (pieces + pieces.T) / 2)
    tracks_module.R = representation


def _ranked(distance: np.ndarray, query: int, among: list[int], alpha: float | None, k: int) -> list[int]:
    """``among`` nearest first by ``distance``, or by diffusion from the query over their graph."""
    if alpha is None:
        return sorted(among, key=lambda j: distance[query, j])
    pairs = np.minimum(distance[np.ix_(among, among)], distance[np.ix_(among, among)].T)
    scale = np.sort(pairs, axis=1)[:, min(k, len(among) - 1)]
    weights = np.exp(-pairs ** 2 / (scale[:, None] * scale[None, :] + 1e-12))
    np.fill_diagonal(weights, 0.0)
    nearest = np.zeros_like(weights, dtype=bool)
    np.put_along_axis(nearest, np.argsort(-weights, axis=1)[:, :k], True, axis=1)
    weights = np.where(nearest | nearest.T, weights, 0.0)
    degree = weights.sum(axis=1)
    graph = weights / np.sqrt(np.outer(degree, degree) + 1e-12)
    seed_distance = distance[query, among]
    reach = np.sort(seed_distance)[min(k, len(among) - 1)]
    seed = np.exp(-seed_distance ** 2 / (reach ** 2 + 1e-12))
    seed[np.argsort(seed_distance)[k:]] = 0.0
    scores = np.linalg.solve(np.eye(len(among)) - alpha * graph, seed)
    return [among[i] for i in np.argsort(-scores)]


def diffusion_trials(data: Path, rows: list[dict], paths: list[str]) -> None:
    import tempfile

    from mocapclass.store.catalog import Catalog
    from mocapclass.store.learned import LearnedStore
    from mocapclass.library.search import describe
    from mocapclass.library.similar import similar

    at = {p: i for i, p in enumerate(paths)}
    label = {r["path"]: r["class"] for r in rows}
    family = {r["path"]: rig_family(r["file"]) for r in rows}
    from scipy import sparse
    from scipy.sparse.linalg import spsolve

    from mocapclass.library.discover import affinity, library_stretches, nearest

    distance = np.full((len(paths), len(paths)), np.inf)
    with tempfile.TemporaryDirectory() as folder:
        catalog = Path(folder) / "catalog.sqlite"
        describe([str(data)], LearnedStore(ROOT / "learned"), catalog=catalog, mpeg7=False, jobs=2)
        with Catalog(catalog, create=False) as book:
            for p in paths:
                for m in similar(p, book, k=len(paths), exclude=p).matches:
                    if m.take in at:
                        distance[at[p], at[m.take]] = m.distance
            whole = {s.take: s for s in library_stretches(book, [str(data)], everything=True, min_s=0.0)}
    nodes = [p for p in paths if p in whole]  # the catalog's one graph, as discover makes it: each take whole
    node = {p: i for i, p in enumerate(nodes)}
    graph = affinity(*nearest([whole[p] for p in nodes]), 5)
    degree = np.asarray(graph.sum(axis=1)).ravel()
    scaled = sparse.diags(1.0 / np.sqrt(np.maximum(degree, 1e-12)))
    system = (sparse.eye(len(nodes)) - 0.9 * (scaled @ graph @ scaled)).tocsc()

    def over_the_catalog(query: int, among: list[int]) -> list[int]:
        seeds = sorted((j for j in among if paths[j] in node), key=lambda j: distance[query, j])[:5]
        reach = distance[query, seeds[-1]]
        seed = np.zeros(len(nodes))
        for j in seeds:
            seed[node[paths[j]]] = np.exp(-distance[query, j] ** 2 / (reach ** 2 + 1e-12))
        scores = spsolve(system, seed)
        return sorted(among, key=lambda j: -scores[node[paths[j]]] if paths[j] in node else np.inf)
    np.fill_diagonal(distance, 0.0)
    bandai = [r for r in rows if r["file"].startswith("bandai1/") and r["class"] in CONTENTS]
    locomotion = [r for r in rows if r["class"] in ("walk", "run", "jump")]

    def precision(group, alpha, k, across=False):
        order = {}
        for r in sorted(group, key=lambda r: r["file"]):
            order.setdefault(r["class"], []).append(r["path"])
        tune = {p for members in order.values() for p in members[0::2]}
        members, out = [r["path"] for r in group], {}
        for r in group:
            among = [at[p] for p in (paths if across else members) if p != r["path"]
                     and (not across or family[p] != family[r["path"]])]
            relevant = sum(label[paths[j]] == r["class"] for j in among)
            if relevant:
                n = min(10, relevant)
                ranked = over_the_catalog(at[r["path"]], among) if alpha == "catalog" else \
                    _ranked(distance, at[r["path"]], among, alpha, k)
                top = ranked[:n]
                out[r["path"]] = sum(label[paths[j]] == r["class"] for j in top) / n
        return (statistics.mean(out.values()), statistics.mean(v for p, v in out.items() if p in tune),
                statistics.mean(v for p, v in out.items() if p not in tune))

    for alpha, k in ((None, 0), (0.5, 5), (0.9, 5), (0.9, 10), ("catalog", 5)):
        a, b, c = precision(bandai, alpha, k), precision(locomotion, alpha, k), precision(locomotion, alpha, k, True)
        name = ("similar's ranking" if alpha is None else "diffusion over the catalog's graph" if alpha == "catalog"
                else f"diffusion, a = {alpha}, k = {k}")
        print(f"{name:36s} Bandai {a[0]:.3f} ({a[1]:.3f} / {a[2]:.3f})  walk/run/jump {b[0]:.3f} ({b[1]:.3f} / "
              f"{b[2]:.3f})  across rigs {c[0]:.3f} ({c[1]:.3f} / {c[2]:.3f})", flush=True)


if __name__ == "__main__":
    main()
