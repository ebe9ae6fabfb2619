"""Discover: the moving stretches of a described library grouped into clusters of like motion,
for a person to name and learn (``learn --labels``).

The stretches come from the catalog (:mod:`~mocapclass.store.catalog`), not from the takes: each run of
a take's key poses outside the learned classes' segments (the whole take with ``everything``),
``min_s`` or longer, less its still key poses at either end but one (still: no body part, legs,
arms or torso, moving at ``R.moving_speed``,
:func:`~mocapclass.body.layout.keypose_part_motion`). Where none moves so, the run is kept whole:
the key poses of a gentle wave are alike, so between them nothing seems to move. A stretch is its key poses' track
(:func:`~mocapclass.body.tracks.key_pose_track`, what ``similar`` compares: the posture in the body's
frame over its height, speed, gait and direction of travel).

Two stretches' distance is their tracks' dynamic time warping aligned whole
(:func:`~mocapclass.recognition.compare.posture_distances`). A library is never aligned pair by pair: each
stretch only with its ``R.discover_candidates`` nearest by a summary (each track column's mean and
spread), so N stretches cost N x R.discover_candidates alignments and one N x N product of summaries. The
clusters are scikit-learn's spectral clustering of the graph joining each stretch to its
``R.discover_neighbours`` nearest by alignment, weighted exp(-d^2 / (s_i s_j)) with s the distance to a
stretch's ``R.discover_neighbours``-th nearest (local scaling: dense groups and sparse ones alike).
Without ``k``, the number of clusters is the one after which the eigenvalues of the graph's
normalized Laplacian rise most (the eigengap), from 2 to ``R.discover_most_clusters``.
"""

from __future__ import annotations

import csv
import html
import io
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..parameters import REPRESENTATION as R
from ..io.reading import AS_THEY_ARE, Reading
from ..store.catalog import Catalog
from ..recognition.compare import posture_distances
from ..body.layout import keypose_part_motion
from ..body.scene import stated_rate

PREFIX = "cluster-"
SHOWN = 4  # members of a cluster whose takes its page plays


@dataclass
class Stretch:
    """A moving stretch of a take: source frames (inclusive), the take's rate, its key poses' track."""

    take: str
    first_frame: int
    last_frame: int
    fps: float
    track: np.ndarray = field(repr=False)

    @property
    def start_s(self) -> float:
        return self.first_frame / self.fps

    @property
    def end_s(self) -> float:
        return (self.last_frame + 1) / self.fps


@dataclass
class Clusters:
    """The stretches, the cluster of each (0 the largest), how typical each is of its cluster (the
    share of its graph's weight inside it, 0-1), how many clusters and how that was chosen."""

    stretches: list[Stretch]
    labels: np.ndarray
    typical: np.ndarray
    count: int
    chosen: str  # "given" or "eigengap"
    alignments: int

    def name(self, label: int) -> str:
        return f"{PREFIX}{label + 1:0{max(2, len(str(self.count)))}d}"

    def members(self, label: int) -> list[int]:
        """The stretches of a cluster, the most typical first."""
        inside = np.flatnonzero(self.labels == label)
        return [int(i) for i in inside[np.argsort(-self.typical[inside], kind="stable")]]


def library_stretches(catalog: Catalog, under: list[str] | None = None, everything: bool = False,
                      min_s: float = R.discover_min_s) -> list[Stretch]:
    """The moving stretches of the catalog's takes under ``under`` (all of them with
    ``everything``, else those outside the learned classes' segments), in path order."""
    claimed = {} if everything else catalog.segment_frames(under)
    out = []
    for path, fps, source, poses, track in catalog.key_pose_takes(under):
        times = poses.times_s
        free = np.ones(len(times), dtype=bool)
        for first, last in claimed.get(path, []):
            free &= ~((source >= first) & (source <= last))
        moves = keypose_part_motion(poses.values, times).max(axis=1) >= R.moving_speed
        for run in np.split(np.arange(len(times)), np.flatnonzero(np.diff(free.astype(int))) + 1):
            if not free[run[0]]:
                continue
            moving = run[moves[run]]
            a, b = (max(moving[0] - 1, run[0]), min(moving[-1] + 1, run[-1])) if len(moving) else (run[0], run[-1])
            if b > a and times[b] - times[a] >= min_s:
                out.append(Stretch(path, int(source[a]), int(source[b]), float(fps), track[a:b + 1]))
    return out


def _summaries(stretches: list[Stretch]) -> np.ndarray:
    return np.array([np.concatenate([s.track.mean(axis=0), s.track.std(axis=0)]) for s in stretches])


def nearest(stretches: list[Stretch], candidates: int = R.discover_candidates,
            progress: Callable[[int, int], None] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each stretch's nearest others by alignment, among its ``candidates`` nearest by summary:
    indices and distances (n, candidates), nearest first."""
    n = len(stretches)
    summary = _summaries(stretches)
    norms = (summary * summary).sum(axis=1)
    m = min(candidates, n - 1)
    index = np.empty((n, m), dtype=int)
    for start in range(0, n, 1024):  # (1024, n) at a time: memory in the library's size, not its square
        block = np.maximum(norms[start:start + 1024, None] + norms[None, :] - 2.0 * summary[start:start + 1024] @ summary.T, 0.0)
        block[np.arange(len(block)), np.arange(start, start + len(block))] = np.inf  # not itself
        part = np.argpartition(block, m - 1, axis=1)[:, :m]
        index[start:start + 1024] = part
    distance = np.empty((n, m))
    for i, s in enumerate(stretches):
        distance[i] = posture_distances(s.track, [stretches[j].track for j in index[i]])
        if progress and ((i + 1) % 200 == 0 or i + 1 == n):
            progress(i + 1, n)
    order = np.argsort(distance, axis=1, kind="stable")
    return np.take_along_axis(index, order, axis=1), np.take_along_axis(distance, order, axis=1)


def affinity(index: np.ndarray, distance: np.ndarray, neighbours: int = R.discover_neighbours):
    """The graph (sparse, symmetric) joining each stretch to its ``neighbours`` nearest, weighted
    exp(-d^2 / (s_i s_j))."""
    from scipy import sparse

    n, k = len(index), min(neighbours, index.shape[1])
    scale = np.maximum(distance[:, k - 1], 1e-9)
    rows = np.repeat(np.arange(n), k)
    columns = index[:, :k].ravel()
    weights = np.exp(-distance[:, :k].ravel() ** 2 / (scale[rows] * scale[columns]))
    graph = sparse.coo_matrix((weights, (rows, columns)), shape=(n, n)).tocsr()
    return graph.maximum(graph.T)


def eigengap(graph, most: int = R.discover_most_clusters) -> int:
    """The number of clusters after which the normalized Laplacian's eigenvalues rise most (2 to ``most``)."""
    from scipy.sparse.csgraph import laplacian

    n = graph.shape[0]
    most = max(2, min(most, n - 2))
    if n <= 2000:
        values = np.linalg.eigvalsh(laplacian(graph.toarray(), normed=True))[:most + 1]
    else:
        from scipy.sparse.linalg import eigsh

        values = np.sort(eigsh(laplacian(graph, normed=True), k=most + 1, sigma=-1e-3, which="LM")[0])
    return int(np.argmax(np.diff(values)[1:most])) + 2  # the rise after k eigenvalues, k = 2..most


def cluster(stretches: list[Stretch], k: int | None = None, candidates: int = R.discover_candidates,
            neighbours: int = R.discover_neighbours, progress: Callable[[int, int], None] | None = None) -> Clusters:
    """The stretches in ``k`` clusters of like motion (chosen by the eigengap when None)."""
    from sklearn.cluster import SpectralClustering

    n = len(stretches)
    if n < 3:
        raise ValueError(f"{n} moving stretches: too few to group (3 or more)")
    if k is not None and not 2 <= k <= n - 1:
        raise ValueError(f"--clusters {k}: between 2 and {n - 1} for {n} stretches")
    index, distance = nearest(stretches, candidates, progress)
    graph = affinity(index, distance, neighbours)
    chosen = "given" if k is not None else "eigengap"
    k = eigengap(graph) if k is None else k
    with warnings.catch_warnings():  # a library's kinds of motion need not be joined at all
        warnings.filterwarnings("ignore", message="Graph is not fully connected")
        raw = SpectralClustering(k, affinity="precomputed", random_state=0, assign_labels="cluster_qr").fit_predict(graph)
    sizes = np.bincount(raw, minlength=k)
    rank = np.empty(k, dtype=int)
    rank[np.argsort(-sizes, kind="stable")] = np.arange(k)  # cluster-01 the largest
    labels = rank[raw]
    coo = graph.tocoo()
    total = np.bincount(coo.row, weights=coo.data, minlength=n)
    inside = np.bincount(coo.row, weights=coo.data * (labels[coo.row] == labels[coo.col]), minlength=n)
    typical = np.where(total > 0, inside / np.maximum(total, 1e-300), 0.0)
    return Clusters(stretches, labels, typical, int(len(np.unique(labels))), chosen, int(index.size))


def clusters_csv(found: Clusters) -> str:
    """The labels CSV (``recognize --labels``'s columns, as ``learn --labels`` reads them) naming
    every stretch by its cluster, cluster by cluster, the most typical first (score: how typical)."""
    from ..outputs.labels import CSV_HEADER

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_HEADER)
    for label in range(found.count):
        for i in found.members(label):
            s = found.stretches[i]
            writer.writerow([s.take, found.name(label), s.first_frame, s.last_frame, f"{s.start_s:.6f}",
                             f"{s.end_s:.6f}", f"{s.fps:.6f}".rstrip("0").rstrip("."), f"{found.typical[i]:.4f}", ""])
    return out.getvalue()


def _as_recognition(take, stretch: Stretch, name: str, score: float):
    """What a take's page shows of a member: the take, its stretch a segment of the cluster."""
    from ..recognition.results import Best, Recognition, Segment

    motion = take.scene.motion
    fps = stated_rate(motion.frame_time_s)
    segment = Segment(name, stretch.first_frame, stretch.last_frame, stretch.first_frame / fps,
                      (stretch.last_frame + 1) / fps, score, 0, 0)
    return Recognition(stretch.take, motion.frame_count, fps, motion.frame_count / fps, [segment], Best(name, score),
                       motion.frame_count - segment.frames)


def write_discovered(found: Clusters, out: str | os.PathLike, shown: int = SHOWN,
                     progress: Callable[[str], None] | None = None,
                     reading: Reading = AS_THEY_ARE) -> list[Path]:
    """Into the folder ``out``: ``clusters.csv`` (:func:`clusters_csv`), for each cluster a page
    listing its members (``cluster-NN.html``) with links to the pages playing its ``shown`` most
    typical (``cluster-NN/NN_<take>.html``: the take's skeleton, the stretch a segment of the
    cluster), and ``index.html`` of the clusters. Returns the files written, each whole or not at
    all. ``reading``: how the takes are read, as :func:`~mocapclass.io.takes.load_take`."""
    from ..errors import MocapFormatError
    from ..io.files import write_atomic
    from ..outputs.records import counted
    from ..outputs.report import listing_page, take_page
    from ..io.takes import load_take

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for stale in sorted(out.glob(f"{PREFIX}*")):  # an earlier run's clusters, were there more of them
        if stale.is_dir():
            for page in stale.glob("*.html"):
                page.unlink()
            if not any(stale.iterdir()):
                stale.rmdir()
        elif stale.suffix == ".html":
            stale.unlink()
    written = [out / "clusters.csv"]
    write_atomic(written[0], clusters_csv(found).encode("utf-8"))
    clusters = []
    for label in range(found.count):
        name, members = found.name(label), found.members(label)
        rows = []
        for rank, i in enumerate(members):
            s = found.stretches[i]
            shown_as = html.escape(os.path.basename(s.take))
            if rank < shown:
                page = out / name / f"{rank + 1:02d}_{Path(s.take).stem}.html"
                try:
                    take = load_take(s.take, reading)
                    page.parent.mkdir(exist_ok=True)
                    write_atomic(page, take_page(take, _as_recognition(take, s, name, float(found.typical[i]))).encode())
                    written.append(page)
                    shown_as = f'<a href="{html.escape(name)}/{html.escape(page.name)}">{shown_as}</a>'
                except (MocapFormatError, OSError) as exc:  # moved or changed since it was described
                    shown_as += f" ({html.escape(str(exc))})"
            rows.append(f"<tr><td>{shown_as}</td><td>{s.first_frame}-{s.last_frame}</td>"
                        f"<td>{s.start_s:.2f}-{s.end_s:.2f} s</td><td>{found.typical[i]:.2f}</td></tr>")
        target = out / f"{name}.html"
        write_atomic(target, listing_page(f"{name}: {counted(len(members), 'stretch', 'stretches')}", ["take", "frames", "seconds", "typical"],
                                          rows, "members").encode())
        written.append(target)
        first = found.stretches[members[0]]
        clusters.append(f'<tr><td><a href="{name}.html">{name}</a></td><td>{len(members)}</td>'
                        f"<td>{html.escape(os.path.basename(first.take))} {first.first_frame}-{first.last_frame}</td></tr>")
        if progress:
            progress(name)
    write_atomic(out / "index.html", listing_page(f"{found.count} clusters of {len(found.stretches)} stretches",
                                                  ["cluster", "stretches", "most typical"], clusters, "clusters").encode())
    written.append(out / "index.html")
    return written
