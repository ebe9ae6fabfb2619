"""Lanes of the body (:data:`~mocapclass.body.layout.LANES`: the lower body, the arms): where a
store has classes in each, a segment found in one lane is composed with what the other lane's
classifier finds on its own parts during it (walking while waving is walk and bye over the same
frames). The lanes' fit (:func:`composing`, :func:`lane_samples`, :func:`lane_discriminant`) and
their use (:func:`composed`).

The functions take the recognizer ``r`` as their first argument (fitting it, or fitted)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..parameters import REPRESENTATION as R
from ..body.layout import FEATURE_COUNT, FEATURE_RATE_HZ, LANES, TakeFeatures, lane_activity, lane_columns, lane_of
from ..body.tracks import lane_track, motion_track
from ..body.keyposes import KeyPoses
from .discriminant import ANATOMY_COLUMNS, Discriminant, descriptor_columns
from .model import Background, ClassModel, Exemplar
from .naming import NONE, stretch_posteriors
from .results import Segment
from .segments import segment as make_segment
from .windows import trimmed_windows


_NO_KEY_POSES = KeyPoses(np.zeros(0, dtype=int), np.zeros((0, FEATURE_COUNT)), FEATURE_RATE_HZ, 0.0)


def parent_of(path: str) -> str:
    """The class a nested class path is inside ("" for a top-level class)."""
    return path.rsplit("/", 1)[0] if "/" in path else ""


def composing(r) -> list[str]:
    """The lanes (:data:`~mocapclass.body.layout.LANES`) a found segment can be composed with: where
    the store's top-level classes have some in each lane, both; else none."""
    held = {lane_of(r.parts_[n]) for n in r.models_ if not parent_of(n)}
    return [lane for lane in LANES if lane in held] if set(LANES) <= held else []


def lane_samples(r, lane: str, background: Background) -> dict[str, ClassModel]:
    """What a lane's classifier is fit on: its classes' models with their samples' tracks as the
    lane sees them (:func:`~mocapclass.body.tracks.lane_track`; no plain tracks), and one more
    class, :data:`NONE`, of what is none of them there: the other classes' samples and the
    background's tracks as the lane sees them (a walk's or a run's arm swing is no wave)."""
    models, others = {}, [Exemplar("background", _NO_KEY_POSES, track=lane_track(t, lane)) for t in background.tracks]
    for name, model in r.models_.items():
        if parent_of(name):
            continue
        tracks = [replace(e, track=lane_track(e.track, lane), plain=None)
                  for e in model.exemplars if e.track is not None and len(e.track)]
        if lane_of(r.parts_[name]) == lane:
            models[name] = replace(model, exemplars=tracks)
        else:
            others += tracks
    if models:
        models[NONE] = replace(next(iter(models.values())), name=NONE, exemplars=others)
    return models


def lane_discriminant(r, lane: str, top_windows: dict[str, list]) -> Discriminant | None:
    """What tells a lane's classes apart (None for fewer than two): a discriminant over the
    descriptors of their samples' windows (``top_windows``: those the top-level discriminant was
    fit on), of that lane's feature columns alone (the arms' for a wave, whatever the legs do),
    the rig's anatomy left out as everywhere."""
    windows = {name: top_windows.get(name) or [trimmed_windows(e.key_poses, r.parameters_.describe_s)
                                               for e in model.exemplars]
               for name, model in r.models_.items() if not parent_of(name) and lane_of(r.parts_[name]) == lane}
    if len(windows) < 2:
        return None
    width = next(iter(windows.values()))[0].shape[1]
    kept = descriptor_columns(lane_columns(lane), coordination=lane == "lower")
    ignored = tuple(sorted(set(range(width)) - set(kept.tolist()) | set(ANATOMY_COLUMNS)))
    return Discriminant(ignore=ignored).fit_samples(windows)


def lane_runs(r, take: TakeFeatures, segments: list[Segment], decided: int = -1) -> list[tuple[str, int, int]]:
    """(lane, first, last feature frame) of each run of top-level segments of classes in one lane
    that a composition can hold (:func:`composed`), with gaps under ``gap_s`` between them
    bridged: a wave that starts in one walk segment and ends in the next is one wave."""
    runs: list[list] = []
    bridge = r.parameters_.gap_s * take.rate_hz
    for segment in sorted((s for s in segments if "/" not in s.class_path), key=lambda s: s.first_feature):
        lane = lane_of(r.parts_[segment.class_path])
        if lane not in r.fitted_.lanes or segment.end_frame <= decided:
            continue
        if runs and runs[-1][0] == lane and segment.first_feature - runs[-1][2] <= bridge:
            runs[-1][2] = max(runs[-1][2], segment.last_feature)
        else:
            runs.append([lane, segment.first_feature, segment.last_feature])
    return [tuple(r) for r in runs]


def composed(r, take: TakeFeatures, timeline: KeyPoses, segments: list[Segment],
              matched: dict[str, np.ndarray], decided: int = -1) -> list[Segment]:
    """Segments of classes on the other lane's parts during the found ones (walking while waving):
    in each run of top-level segments of classes in one lane (:data:`~mocapclass.body.layout.LANES`;
    :func:`lane_runs`), the other lane's moving frames judged whole by that lane's classifier,
    on those parts alone, and a segment where it names a class (within its limit, nearer it than
    what is none of them: :func:`lane_samples`; which one, by :func:`lane_discriminant` too).
    Classes on the same parts compete there as everywhere; a whole-body class composes with none."""
    out = []
    for lane, a, b in lane_runs(r, take, segments, decided):
        other = next(x for x in r.fitted_.lanes if x != lane)
        moving = np.flatnonzero(lane_activity(take.values[a:b + 1], other) >= R.moving_speed)
        if len(moving) < R.min_moving_frames:
            continue
        first, last = a + int(moving[0]), a + int(moving[-1])
        classifier, view = r.fitted_.lanes[other], lane_track(motion_track(take, first, last), other)
        assessed = classifier.assess(view)
        cls, _, distance = classifier.decide(view, assessed=assessed)
        if cls is None or cls == NONE:
            continue  # no learned motion there, or the lane's motion of some other class (a walk's arm swing)
        if other in r.fitted_.lane_names:  # which one: the track fused with the lane's discriminant
            cls, distance = classifier.likeliest(
                None, stretch_posteriors(r, timeline, first, last, r.fitted_.lane_names[other]), assessed=assessed)
        found = make_segment(take, cls, first, last, matched)
        if found.end_s - found.start_s < r.parameters_.min_segment_s:
            continue
        found.score = r.fitted_.lanes[other].confidence(distance, r.fitted_.limits[cls])
        found.composed = True
        out.append(found)
    return out
