"""Find takes like this one: the stretches of a described library most like a clip, from the
catalog's key poses.

A clip's moving key poses are aligned, whole, with some stretch of each candidate (a take, or a
segment of one class): subsequence alignment (:func:`~mocapclass.recognition.compare.subsequence_alignment`)
minimising the mean distance between aligned key poses on the recognizer's motion track at them
(:func:`~mocapclass.body.tracks.key_pose_track`: the body's posture in its own frame over its height,
half of the take's median posture removed, its speed forward and leftward, two measures of gait,
and the direction of travel), so the rig, the performer's size and build, the style and the facing count little. Most of
a library is never aligned: a candidate's lower bound (each clip key pose's distance to the box
bounding the candidate's track, in the manner of LB_Keogh with the whole candidate as the
envelope) already exceeds the k-th best distance found.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..parameters import REPRESENTATION as R
from ..store.catalog import Catalog
from ..recognition.compare import subsequence_alignment
from ..io.reading import AS_THEY_ARE, Reading
from ..body.tracks import KEY_POSE_TRACK_COUNT, key_pose_track
from ..body.keyposes import make_extractor
from ..recognition.model import trim_still
from .pipeline import read_features
from .search import class_matches

CHUNK = 256  # candidates aligned at once, in lower-bound order


@dataclass
class Match:
    """One stretch like the clip: the take, its source frames (inclusive), seconds, the distance."""

    take: str
    first_frame: int
    last_frame: int
    start_s: float
    end_s: float
    distance: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def as_dict(self) -> dict:
        return {"take": self.take, "first_frame": self.first_frame, "last_frame": self.last_frame,
                "start_s": round(self.start_s, 4), "end_s": round(self.end_s, 4),
                "duration_s": round(self.duration_s, 4), "distance": round(self.distance, 4)}


@dataclass
class SimilarResult:
    matches: list[Match]
    candidates: int  # stretches of the library that could match
    aligned: int  # of which were aligned; the others were pruned by their lower bound
    clip_key_poses: int = 0  # the clip's moving key poses
    least_key_poses: int = 0  # a match spans at least this many key poses (or its whole candidate)

    @property
    def pruned_share(self) -> float:
        return 1.0 - self.aligned / self.candidates if self.candidates else 0.0


def clip_key_poses(clip, reading: Reading = AS_THEY_ARE) -> np.ndarray:
    """The track (:func:`~mocapclass.body.tracks.key_pose_track`) at the moving key poses of a clip (a
    take, ``take.bvh:START-END``, or features)."""
    features = read_features(clip, reading)
    kp = make_extractor("reversal").extract(features)
    if len(kp) == 0:
        return np.zeros((0, KEY_POSE_TRACK_COUNT))
    _, times = trim_still(kp.values, kp.times_s)
    moving = (kp.times_s >= times[0]) & (kp.times_s <= times[-1])
    return key_pose_track(features, kp.frames[moving])


def _box_bound(query: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Lower bound of the mean aligned distance of ``query`` (K, D) to candidates bounded by boxes
    ``low``/``high`` (C, D): the mean over the query's key poses of their distance to the box."""
    out = np.zeros(len(low))
    for q in query:  # (C, D) at a time keeps memory at the library's size, not K times it
        gap = np.maximum(low - q, 0.0) + np.maximum(q - high, 0.0)
        out += np.sqrt(np.einsum("cd,cd->c", gap, gap))
    return out / len(query)


def _align(query: np.ndarray, candidates: list[np.ndarray]) -> list[tuple[float, int, int]]:
    """(mean distance, first key pose, last key pose) of the best stretch of each candidate, all
    candidates side by side, ``R.max_advance`` impassable columns between them. A stretch spans at
    least 1/``R.clip_tempo_ratio`` as many key poses as the clip (or the whole candidate where it
    is shorter): the best alignment that long; where the best alignment ending at each key pose is
    shorter (the clip's poses heaped on a few of the candidate's), the best with at most that
    ratio of clip key poses on each of the candidate's (:func:`_paced_alignment`), or the whole
    candidate aligned."""
    gap, rows = R.max_advance, len(query)
    lengths = np.array([len(c) for c in candidates])
    offsets = np.concatenate([[0], np.cumsum(lengths + gap)])[:-1]
    columns = np.concatenate([np.vstack([c, np.zeros((gap, c.shape[1]))]) for c in candidates])
    distance = np.sqrt(np.maximum(((query[:, None, :] - columns[None, :, :]) ** 2).sum(axis=2), 0.0))
    blocked = np.ones(len(columns), dtype=bool)
    for offset, length in zip(offsets, lengths):
        blocked[offset:offset + length] = False
    distance[:, blocked] = np.inf
    score, start = subsequence_alignment(-distance, R.max_advance)
    shortest = np.concatenate([np.full(n + gap, min(rows / R.clip_tempo_ratio, n)) for n in lengths])
    score = np.where(np.arange(len(columns)) - start + 1 >= shortest - 1e-9, score, -np.inf)
    ends = [offset + int(np.argmax(score[offset:offset + length])) if length else -1
            for offset, length in zip(offsets, lengths)]
    unheld = np.array([length > 0 and not np.isfinite(score[end]) for end, length in zip(ends, lengths)], dtype=bool)
    per_column = max(1, int(R.clip_tempo_ratio))
    paced = unheld & (lengths * per_column >= rows)
    if paced.any():
        total, paced_start = _paced_alignment(distance, per_column)
        for c in np.flatnonzero(paced):
            end = offsets[c] + int(np.argmin(total[offsets[c]:offsets[c] + lengths[c]]))
            score[end], start[end], ends[c] = -total[end] / rows, paced_start[end], end
    whole = unheld & ~paced
    if whole.any():
        firsts = distance.copy()
        firsts[0] = np.inf
        firsts[0, offsets[whole]] = distance[0, offsets[whole]]  # from the candidate's first key pose
        whole_score, whole_start = subsequence_alignment(-firsts, R.max_advance)
        for c in np.flatnonzero(whole):
            end = ends[c] = offsets[c] + lengths[c] - 1
            score[end], start[end] = whole_score[end], whole_start[end]
    return [(np.inf, 0, 0) if length == 0 else (float(-score[end]), int(start[end] - offset), int(end - offset))
            for offset, length, end in zip(offsets, lengths, ends)]


def _paced_alignment(distance: np.ndarray, per_column: int) -> tuple[np.ndarray, np.ndarray]:
    """Per column j, the least summed distance of aligning every row (clip key pose) in order to
    columns ending at j, each row on the column of the row before or up to ``R.max_advance``
    further, at most ``per_column`` rows on one column; and the column where it starts."""
    rows, count = distance.shape
    columns = np.arange(count)
    total = np.full((per_column, count), np.inf)  # by how many rows sit on the column so far
    start = np.tile(columns, (per_column, 1))
    total[0] = distance[0]
    for i in range(1, rows):
        pick = np.argmin(total, axis=0)
        best, best_start = total[pick, columns], start[pick, columns]
        advanced, advanced_start = np.full(count, np.inf), columns.copy()
        for step in range(1, R.max_advance + 1):
            better = best[:-step] < advanced[step:]
            advanced[step:] = np.where(better, best[:-step], advanced[step:])
            advanced_start[step:] = np.where(better, best_start[:-step], advanced_start[step:])
        total[1:], start[1:] = total[:-1] + distance[i], start[:-1]
        total[0], start[0] = advanced + distance[i], advanced_start
    pick = np.argmin(total, axis=0)
    return total[pick, columns], start[pick, columns]


def _candidates(catalog: Catalog, cls: str | None):
    """The stretches that could match: (take id, path, key-pose range or None for all, low, high)."""
    if cls is None:
        return [(take, path, None, low.astype(float), high.astype(float)) for take, path, low, high in catalog.boxes()]
    spans = catalog.class_spans(lambda name: class_matches(name, cls))
    poses = catalog.timed_key_poses(sorted({take for take, _, _, _ in spans}))
    out = []
    for take, path, first, last in spans:
        if take not in poses:
            continue
        frames, _, values = poses[take]
        inside = np.flatnonzero((frames >= first) & (frames <= last))
        if len(inside) >= 2:
            shape = values[inside[0]:inside[-1] + 1]
            out.append((take, path, (int(inside[0]), int(inside[-1])), shape.min(axis=0), shape.max(axis=0)))
    return out


def similar(clip, catalog: Catalog | str | os.PathLike, k: int = 10, cls: str | None = None,
            exclude: str | os.PathLike | None = None, among: set[str] | None = None,
            reading: Reading = AS_THEY_ARE) -> SimilarResult:
    """The ``k`` stretches of the catalog's takes most like ``clip`` (nearest first), at most one a
    take (or a segment, with ``cls``: only inside segments of that class or classes nested in it);
    ``exclude``: a take to leave out (the clip's own); ``among``: only these takes (absolute
    paths). ``reading`` as for
    :func:`~mocapclass.library.pipeline.read_features`."""
    if not isinstance(k, int) or isinstance(k, bool) or k < 1:
        raise ValueError(f"k: a whole number >= 1, got {k!r}")
    if not isinstance(catalog, Catalog):
        with Catalog(catalog, create=False) as opened:
            return similar(clip, opened, k, cls, exclude, among, reading)
    query = clip_key_poses(clip, reading)
    candidates = _candidates(catalog, cls)
    if exclude is not None:
        candidates = [c for c in candidates if c[1] != os.path.abspath(exclude)]
    if among is not None:
        candidates = [c for c in candidates if c[1] in among]
    least = int(np.ceil(len(query) / R.clip_tempo_ratio - 1e-9))
    if not candidates or len(query) == 0:
        return SimilarResult([], len(candidates), 0, len(query), least)
    bound = _box_bound(query, np.array([c[3] for c in candidates]), np.array([c[4] for c in candidates]))
    order = np.argsort(bound, kind="stable")
    best: list[tuple[float, int, int, int]] = []  # (distance, candidate, first key pose, last key pose)
    timing = {}
    aligned = 0
    for at in range(0, len(order), CHUNK):
        chunk = order[at:at + CHUNK]
        if len(best) >= k and bound[chunk[0]] > best[k - 1][0]:
            break  # every candidate left is bounded beyond the k-th best
        timing.update(catalog.timed_key_poses(sorted({candidates[i][0] for i in chunk} - set(timing))))
        pieces = []
        for i in chunk:
            values = timing[candidates[i][0]][2]
            span = candidates[i][2] or (0, len(values) - 1)
            pieces.append(values[span[0]:span[1] + 1])
        for i, (distance, first, last) in zip(chunk, _align(query, pieces)):
            offset = (candidates[i][2] or (0, 0))[0]
            if np.isfinite(distance):
                best.append((distance, int(i), offset + first, offset + last))
        aligned += len(chunk)
        best = sorted(best)[:k]
    matches = []
    for distance, i, first, last in best:
        frames, frame_time, _ = timing[candidates[i][0]]
        matches.append(Match(candidates[i][1], int(frames[first]), int(frames[last]), float(frames[first] * frame_time),
                             float((frames[last] + 1) * frame_time), distance))
    return SimilarResult(matches, len(candidates), aligned, len(query), least)
