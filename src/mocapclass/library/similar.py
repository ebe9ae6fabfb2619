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

    def as_dict(self) -> dict:
        return {"take": self.take, "first_frame": self.first_frame, "last_frame": self.last_frame,
                "start_s": round(self.start_s, 4), "end_s": round(self.end_s, 4), "distance": round(self.distance, 4)}


@dataclass
class SimilarResult:
    matches: list[Match]
    candidates: int  # stretches of the library that could match
    aligned: int  # of which were aligned; the others were pruned by their lower bound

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
    candidates side by side in one alignment, ``R.max_advance`` impassable columns between them."""
    gap = R.max_advance
    lengths = np.array([len(c) for c in candidates])
    offsets = np.concatenate([[0], np.cumsum(lengths + gap)])[:-1]
    columns = np.concatenate([np.vstack([c, np.zeros((gap, c.shape[1]))]) for c in candidates])
    distance = np.sqrt(np.maximum(((query[:, None, :] - columns[None, :, :]) ** 2).sum(axis=2), 0.0))
    blocked = np.ones(len(columns), dtype=bool)
    for offset, length in zip(offsets, lengths):
        blocked[offset:offset + length] = False
    distance[:, blocked] = np.inf
    score, start = subsequence_alignment(-distance, R.max_advance)
    shortest = np.concatenate([np.full(n + gap, min(len(query) / R.clip_tempo_ratio, n)) for n in lengths])
    held = np.where(np.arange(len(columns)) - start + 1 >= shortest - 1e-9, score, -np.inf)
    out = []
    for offset, length in zip(offsets, lengths):
        if length == 0:
            out.append((np.inf, 0, 0))
            continue
        end = offset + int(np.argmax(held[offset:offset + length]))
        if not np.isfinite(held[end]):  # no stretch long enough ends anywhere: its best, however short
            end = offset + int(np.argmax(score[offset:offset + length]))
        out.append((float(-score[end]), int(start[end] - offset), int(end - offset)))
    return out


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
    if not candidates or len(query) == 0:
        return SimilarResult([], len(candidates), 0)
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
    return SimilarResult(matches, len(candidates), aligned)
