"""Recognition (the thesis's function 2): which learned classes occur in a take, and where.

Three steps, each a question:

1. **How well does each class match here?** For every class, each of its references (the moving
   parts of the training samples it keeps, cut into 1 s stretches for a cyclic class) is aligned,
   whole, to every stretch of the take's key poses it could match (subsequence dynamic time
   warping, :func:`~mocapclass.compare.match_references`), so slower or faster performers still
   match. A window's score is the thesis's importance-weighted similarity along the alignment.
2. **Is it a learned motion at all?** A frame is where a window of some class reaching that
   class's limit covers it; other frames are unknown.
   A limit is the lower of two scores: how low the class's own samples score when left out (the
   lowest, less :data:`LIMIT_MARGIN`; the thesis's 0.5 for a class of one take), and how high
   motion that is none of the learned classes scores against it (the :data:`BACKGROUND_QUANTILE`
   of the window scores of the background takes shipped with the package), never below
   :data:`LOWEST_LIMIT`. Samples of one performer are alike, so their own scores alone make a limit
   that only that performer passes; the background says how low the limit can go before unrelated
   motion passes too. ``min_score`` overrides all limits.
3. **Which one?** The class the :class:`~mocapclass.discriminant.Discriminant` over all learned
   classes finds most probable (not only those reaching their limits there, measured: 1 style
   learned 0.606 against 0.576 on the tuning half of benchmarks/bench_generalize.py), its
   posteriors taken at each key pose over the :data:`DESCRIBE_S` window before or after it,
   whichever is surer, and averaged over :data:`DESCRIBE_S` of frames. The discriminant is fit on
   every such window of the training samples, so even one take per class gives it the spread
   within the class (a class nested in another is looked for inside its parent's segments).

Runs of frames given to one class become segments, without the still frames at their ends. Each
is then named whole (:class:`~mocapclass.stretches.StretchClassifier`: its motion track aligned
with the training samples', fused with the discriminant), and moving stretches no window found,
:data:`GAP_S` or longer, become segments where, judged whole, they are a learned motion. The
take's best class is the one covering most frames, if it covers :data:`BEST_COVERAGE` of the moving
ones."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.ndimage import uniform_filter1d

from .compare import match_references
from .discriminant import ANATOMY_COLUMNS, Discriminant, describe_windows, sample_windows
from .errors import MocapFormatError
from .features import (BODY_PARTS, MIN_MOVING_FRAMES, MOVING_SPEED, TakeFeatures, activity, group_slices, motion_track, moving_span, part_activity,
                       take_features)
from .formats import TAKE_EXTENSIONS
from .keyposes import KeyPoses, make_extractor
from .learned_store import STORE_FILE, LearnedStore
from .model import ClassModel, moving_key_poses, references, trim_still
from .stretches import StretchClassifier

THESIS_LIMIT = 0.5
LIMIT_MARGIN = 0.05
LOWEST_LIMIT = 0.3
BEST_COVERAGE = 0.4  # the best class must cover this share of the take's moving frames, else unknown
STANDING_SPEED = 0.1  # joint speed below which a frame counts as standing still, not moving
STILL_SHARE = 0.4  # a run's end frames moving less than this share of its brisk (90th percentile) frames
DESCRIBE_S = 2.0  # a window is described to the discriminant over at least this long
MIN_PAUSE_S = 0.5  # standing this long inside a run of one class separates two motions
GAP_S = 1.0  # a moving stretch no window found, at least this long, is judged whole
BACKGROUND_QUANTILE = 0.9  # of the background's window scores against a class: its negative evidence
MIN_SEGMENT_S = 0.3  # shorter segments are a window's edge, not a motion: left unknown
MOVING_LEAD = 0.5  # a window this much more often moving than the other one describes the key pose


BACKGROUND_STORE = Path(__file__).resolve().parent / "background"
_BACKGROUND: list = []  # the background store's exemplars, read once


def class_limit(model: ClassModel) -> float:
    # a sample no other sample matches at all (score 0) is an outlier, not a measure of the class
    scores = [e.score for e in model.exemplars if np.isfinite(e.score) and e.score > 0]
    if not scores:
        return THESIS_LIMIT
    return float(np.clip(min(scores) - LIMIT_MARGIN, LOWEST_LIMIT, 0.95))


def background_level(references: list, importances: np.ndarray, background: list[KeyPoses]) -> float:
    """How well motion that is none of the learned classes matches a class: the
    :data:`BACKGROUND_QUANTILE` of the class's window scores over the background takes (0 when no
    window there matches at all)."""
    scores = np.concatenate([match_references(references, kp.values, kp.times_s, importances)[0]
                             for kp in background])
    scores = scores[scores > 0]
    return float(np.quantile(scores, BACKGROUND_QUANTILE)) if len(scores) else 0.0


def default_background() -> list[KeyPoses]:
    """The key poses of the background takes shipped with the package (ordinary motion that is none
    of the usual classes; see data/samples/background/ATTRIBUTION.md), read once."""
    return [e.key_poses for e in _background_exemplars()]


def default_background_tracks() -> list[np.ndarray]:
    """The motion tracks of the background takes shipped with the package."""
    return [e.track for e in _background_exemplars() if e.track is not None]


def _background_exemplars() -> list:
    if not _BACKGROUND:
        models = LearnedStore(BACKGROUND_STORE).load() if (BACKGROUND_STORE / STORE_FILE).exists() else {}
        _BACKGROUND.extend(e for m in models.values() for e in m.exemplars)
    return _BACKGROUND


@dataclass
class Segment:
    class_path: str
    start_frame: int  # source frames of the take, inclusive
    end_frame: int
    start_s: float
    end_s: float
    score: float
    first_feature: int  # the take's feature frames (FEATURE_RATE_HZ) the segment covers, inclusive
    last_feature: int
    details: dict[str, float] = field(default_factory=dict)  # steps (cyclic classes), speeds

    @property
    def frames(self) -> int:
        return self.end_frame - self.start_frame + 1


@dataclass
class Recognition:
    source: str
    frames: int
    fps: float
    duration_s: float
    segments: list[Segment]
    best: tuple[str, float] | None
    unknown_frames: int
    probabilities: dict[str, float] = field(default_factory=dict)  # the thesis's running update
    class_scores: dict[str, float] = field(default_factory=dict)  # best window score per class
    limits: dict[str, float] = field(default_factory=dict)
    key_poses: KeyPoses | None = None
    first_frame: int = 0  # the take's frame where the recognized stretch starts (FILE:START-END)
    score_curves: dict[str, np.ndarray] = field(default_factory=dict)  # per class, at each key pose
    coverage: dict[str, float] = field(default_factory=dict)  # share of the moving frames per top-level class

    def unknown_stretches(self, min_s: float = 1.0) -> list[tuple[int, int]]:
        """Frame ranges (inclusive) that no class claimed, at least ``min_s`` long."""
        end = self.first_frame + self.frames
        claimed = sorted((s.start_frame, s.end_frame) for s in self.segments if "/" not in s.class_path)
        stretches, cursor = [], self.first_frame
        for start, last in claimed + [(end, end)]:
            if start - cursor >= min_s * self.fps:
                stretches.append((cursor, start - 1))
            cursor = max(cursor, last + 1)
        return stretches


def segment_details(take: TakeFeatures, segment: Segment, cyclic: bool) -> dict[str, float]:
    """Speed over ground, how fast each body part moves (leg lengths per second), steps if cyclic."""
    values = take.values[segment.first_feature:segment.last_feature + 1]
    slices = group_slices()
    details = {"speed_leg_lengths_per_s": float(np.linalg.norm(values[:, slices["root"]][:, :2], axis=1).mean())}
    for part, speed in zip(BODY_PARTS, part_activity(values).mean(axis=0)):
        details[f"{part}_speed_leg_lengths_per_s"] = float(speed)
    if cyclic:
        swing = values[:, slices["left_foot"].start] - values[:, slices["right_foot"].start]
        signs = np.sign(swing[np.abs(swing) > 0.05])  # feet passing each other, ignoring near-ties
        details["steps"] = int(np.count_nonzero(np.diff(signs)))
    return details


def _moving_frames(take: TakeFeatures) -> float:
    """How many of the take's frames are not standing still (at least one), in source frames."""
    moving = float(np.mean(activity(take.values) >= STANDING_SPEED)) if take.frame_count else 0.0
    return max(moving * take.source_frame_count, 1.0)


def _runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """(label, first, last) of every run of one label >= 0."""
    edges = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [len(labels) - 1]])
    return [(int(labels[a]), int(a), int(b)) for a, b in zip(starts, ends) if len(labels) and labels[a] >= 0]


def _trim_still(winner: np.ndarray, motion: np.ndarray, pause: int) -> np.ndarray:
    """Unclaim still frames at the ends of every run of one class, and still stretches of at least
    ``pause`` frames inside it: standing before, after or between motions is not part of them (the
    training samples' still ends were trimmed too, see :func:`~mocapclass.model.trim_still`). Still is
    relative to the run itself: below
    :data:`STILL_SHARE` of its brisk frames' joint speed (a wave moves less than a run, and standing
    fidgets)."""
    winner = winner.copy()
    for label, first, last in _runs(winner):
        run = motion[first:last + 1]
        still = np.concatenate([[True], run < STILL_SHARE * np.percentile(run, 90), [True]])
        edges = np.flatnonzero(np.diff(still.astype(int)))  # alternating: a move starts, a move ends
        starts, ends = edges[0::2], edges[1::2]
        keep = np.zeros(len(run), dtype=bool)
        for a, b in zip(starts, ends):
            keep[a:b] = True
        for gap_start, gap_end in zip(ends[:-1], starts[1:]):  # short pauses stay in the motion
            if gap_end - gap_start < pause:
                keep[gap_start:gap_end] = True
        winner[first:last + 1][~keep] = -1
    return winner


def _extractor_key(model: ClassModel) -> tuple:
    return model.extractor, tuple(sorted(model.extractor_params.items()))


_DEFAULT_EXTRACTOR = (make_extractor("reversal").name, tuple(sorted(make_extractor("reversal").params.items())))


def _parent(path: str) -> str:
    return path.rsplit("/", 1)[0] if "/" in path else ""


class Recognizer:
    """Finds learned classes in takes, estimator-style: parameters in ``__init__``, then ``recognize``."""

    def __init__(self, models: dict[str, ClassModel], min_score: float | None = None,
                 best_coverage: float = BEST_COVERAGE, background: list[KeyPoses] | None = None,
                 background_tracks: list[np.ndarray] | None = None):
        if not models:
            raise ValueError("no learned classes to recognize")
        self.models = models
        self.min_score = min_score
        self.best_coverage = best_coverage
        self.limits_ = {name: (min_score if min_score is not None else class_limit(m)) for name, m in models.items()}
        self._references = {name: references(m) or [(m.key_poses, m.times_s)] for name, m in models.items()}
        if background_tracks is None:  # the shipped background, unless another (or none) is given
            background_tracks = default_background_tracks() if background is None else []
        background = default_background() if background is None else background
        self.background_levels_ = {}
        if background and min_score is None:
            for name, model in models.items():
                if _extractor_key(model) == _DEFAULT_EXTRACTOR:  # the background's key poses are of this kind
                    level = background_level(self._references[name], model.importances, background)
                    self.background_levels_[name] = level
                    self.limits_[name] = max(LOWEST_LIMIT, min(self.limits_[name], level))
        self._discriminants = {}
        for parent in {_parent(n) for n in models}:
            members = [n for n in models if _parent(n) == parent]
            if len(members) > 1:
                self._discriminants[parent] = Discriminant(ignore=ANATOMY_COLUMNS).fit_samples(
                    {n: [sample_windows(*trim_still(e.key_poses.values, e.key_poses.times_s), DESCRIBE_S)
                         for e in models[n].exemplars] for n in members})
        self._stretches = StretchClassifier().fit({n: m for n, m in models.items() if not _parent(n)},
                                                  background_tracks)

    def _stretch_posteriors(self, timeline: KeyPoses, first: int, last: int) -> dict[str, float]:
        """The top-level discriminant's mean posterior over the windows of the key poses of feature
        frames ``first..last`` and the one before and after, without still ones at the ends as the
        samples it was fit on, as logs ({} without a discriminant)."""
        discriminant = self._discriminants.get("")
        lo = max(int(np.searchsorted(timeline.frames, first)) - 1, 0)  # and the key pose before and after
        hi = int(np.searchsorted(timeline.frames, last, side="right")) + 1
        if discriminant is None or hi - lo < 2:
            return {}
        windows = sample_windows(*trim_still(timeline.values[lo:hi], timeline.times_s[lo:hi]), DESCRIBE_S)
        mean = np.exp(discriminant.log_posteriors(windows)).mean(axis=0)
        return dict(zip(discriminant.classes_, np.log(mean + 1e-12).tolist()))

    def _name_stretches(self, take: TakeFeatures, timeline: KeyPoses, segments: list[Segment],
                        matched: dict[str, np.ndarray]) -> list[Segment]:
        """Each top-level segment takes the class its stretch is nearest, judged whole
        (:class:`~mocapclass.stretches.StretchClassifier`); a take where no class reached its limit
        anywhere is judged whole over its moving part, and is one segment if that names a class
        (not when the user set ``min_score``). A segment moving in fewer than
        :data:`MIN_MOVING_FRAMES` frames keeps its class (CMU 131_01's standing after the walk was
        named walk). Moving stretches between the segments are judged too (:meth:`_name_gaps`)."""
        if not self._stretches.classes_:
            return segments
        top = [s for s in segments if "/" not in s.class_path]
        if not top:
            if self.min_score is not None:  # the user's limit said no
                return segments
            first, last = moving_span(take.values)
            cls, _, _ = self._stretches.decide(motion_track(take, first, last),
                                               self._stretch_posteriors(timeline, first, last))
            if cls is None:
                return segments
            top = [self._segment(take, cls, first, last, matched)]
            return top + segments
        for segment in top:
            values = take.values[segment.first_feature:segment.last_feature + 1]
            if np.count_nonzero(activity(values) >= MOVING_SPEED) < MIN_MOVING_FRAMES:
                continue  # standing: nothing to align; the windows' class stays
            cls, _ = self._stretches.likeliest(motion_track(take, segment.first_feature, segment.last_feature),
                                               self._stretch_posteriors(timeline, segment.first_feature,
                                                                        segment.last_feature))
            if cls != segment.class_path:
                renamed = self._segment(take, cls, segment.first_feature, segment.last_feature, matched)
                segment.class_path, segment.score = renamed.class_path, renamed.score
        if self.min_score is None:  # not when the user's limit said no
            segments = segments + self._name_gaps(take, timeline, top, matched)
        return sorted(segments, key=lambda s: (s.start_frame, s.class_path))

    def _name_gaps(self, take: TakeFeatures, timeline: KeyPoses, top: list[Segment],
                   matched: dict[str, np.ndarray]) -> list[Segment]:
        """Segments for the moving stretches between and around the found ones (pauses under
        :data:`MIN_PAUSE_S` bridged) that last :data:`GAP_S` or more and, judged whole, are a
        learned motion (within the floor's limit, not nearer the background): where another
        performer's motion is too unlike the samples' key poses for a window to reach its limit,
        but aligned whole it is theirs."""
        covered = np.zeros(take.frame_count, dtype=bool)
        for s in top:
            covered[s.first_feature:s.last_feature + 1] = True
        moving = uniform_filter1d((activity(take.values) >= MOVING_SPEED).astype(float),
                                  int(round(MIN_PAUSE_S * take.rate_hz)), mode="nearest") > 0
        out = []
        for _, first, last in _runs(np.where(moving & ~covered, 1, -1)):
            if (last - first + 1) / take.rate_hz < GAP_S:
                continue
            cls, _, _ = self._stretches.decide(motion_track(take, first, last),
                                               self._stretch_posteriors(timeline, first, last))
            if cls is not None:
                out.append(self._segment(take, cls, first, last, matched))
        return out

    @staticmethod
    def _segment(take: TakeFeatures, cls: str, first: int, last: int, matched: dict[str, np.ndarray]) -> Segment:
        """A segment of ``cls`` over feature frames ``first..last``, scored by its best windows there."""
        fps = 1.0 / take.source_frame_time_s
        start_frame = int(take.source_frame(first))
        end_frame = (take.first_source_frame + take.source_frame_count - 1 if last == take.frame_count - 1
                     else int(take.source_frame(last + 1)) - 1)
        score = float(matched[cls][first:last + 1].mean()) if cls in matched else 0.0
        return Segment(cls, start_frame, end_frame, start_frame / fps, (end_frame + 1) / fps, score, first, last)

    @staticmethod
    def _posteriors(discriminant: Discriminant, timeline: KeyPoses) -> np.ndarray:
        """Log posteriors at each key pose (key poses, classes): of the :data:`DESCRIBE_S` window
        ending there or the one starting there, whichever is surer. Near a change of motion one of
        the two holds a single motion; a window across the change mixes two and looks like neither
        (a walk-to-run change was taken for a jump; median boundary error 0.53 s against 0.14 s).
        But where one window is mostly standing and the other mostly moving (their shares of moving
        key poses, :func:`~mocapclass.model.moving_key_poses`, differ by more than
        :data:`MOVING_LEAD`), the moving one: only jump's samples hold standing, so a window over
        a walk's stop and the standing after it was surely jump, and the last half second of CMU
        131_01's walk came out as jump."""
        times, here = timeline.times_s, np.arange(len(timeline))
        back = np.searchsorted(times, times - DESCRIBE_S)
        ahead = np.searchsorted(times, times + DESCRIBE_S, side="right") - 1
        options = np.stack([discriminant.log_posteriors(describe_windows(timeline.values, times, back, here)),
                            discriminant.log_posteriors(describe_windows(timeline.values, times, here, ahead))])
        moving = np.concatenate([[0], np.cumsum(moving_key_poses(timeline.values, times))])
        share = np.stack([(moving[here + 1] - moving[back]) / (here + 1 - back),
                          (moving[ahead + 1] - moving[here]) / (ahead + 1 - here)])
        surer = np.argmax(options.max(axis=2), axis=0)
        pick = np.where(np.abs(share[0] - share[1]) > MOVING_LEAD, np.argmax(share, axis=0), surer)
        return options[pick, here]

    def _key_poses(self, take: TakeFeatures) -> dict[tuple, KeyPoses]:
        out = {}
        for model in self.models.values():
            key = _extractor_key(model)
            if key not in out:
                out[key] = make_extractor(model.extractor, **model.extractor_params).extract(take)
        return out

    def window_scores(self, take: TakeFeatures) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict]:
        """Per class, (score, start key pose) of the best window ending at each key pose of the take."""
        key_poses = self._key_poses(take)
        scores = {}
        for name, model in self.models.items():
            kp = key_poses[_extractor_key(model)]
            scores[name] = match_references(self._references[name], kp.values, kp.times_s, model.importances)
        return scores, key_poses

    def recognize(self, take: TakeFeatures) -> Recognition:
        scores, key_poses = self.window_scores(take)
        # one key-pose timeline for the take: the first extractor's (all models share one by default)
        timeline = next(iter(key_poses.values()))
        count = len(timeline)
        names = list(self.models)
        end_score = np.zeros((len(names), count))  # best window of each class ending at key pose k
        end_start = np.tile(np.arange(count), (len(names), 1))
        for c, name in enumerate(names):
            kp = key_poses[_extractor_key(self.models[name])]
            score, start = scores[name]
            on_timeline = np.searchsorted(timeline.frames, kp.frames) if kp is not timeline else np.arange(len(kp))
            end_score[c, on_timeline] = score
            end_start[c, on_timeline] = on_timeline[start]
        limits = np.array([self.limits_[n] for n in names])
        motion = activity(take.values)  # per feature frame
        # the frames a window from key pose s to key pose k claims: from halfway to the key pose
        # before s to halfway to the key pose after k, so consecutive windows of a class touch
        frames = timeline.frames
        halfway = np.concatenate([[0], (frames[:-1] + frames[1:] + 1) // 2, [take.frame_count]])

        segments = []
        matched_by_class = {}
        for parent in sorted({_parent(n) for n in names}, key=lambda p: p.count("/") if p else -1):
            members = np.array([c for c, n in enumerate(names) if _parent(n) == parent])
            # 2. is it a learned motion? frames covered by a window of any member reaching its limit
            value = end_score[members]
            reached = value >= limits[members][:, None]
            known = np.zeros(take.frame_count, dtype=bool)
            matched = np.zeros((len(members), take.frame_count))  # best window score over each frame
            for m, c in enumerate(members):
                for k in np.flatnonzero(value[m] > 0):
                    first, last = halfway[end_start[c, k]], halfway[k + 1]
                    np.maximum(matched[m, first:last], value[m, k], out=matched[m, first:last])
                    if reached[m, k]:
                        known[first:last] = True
                matched_by_class[names[c]] = matched[m]
            # 3. which one? the discriminant at each key pose, averaged over DESCRIBE_S of frames
            if parent in self._discriminants:
                posterior = self._posteriors(self._discriminants[parent], timeline)
                around = np.repeat(np.arange(count), np.diff(halfway))  # the key pose nearest each frame
                span = max(1, int(round(DESCRIBE_S * take.rate_hz)))
                framewise = uniform_filter1d(np.exp(posterior)[around], span, axis=0, mode="nearest")
                winner = np.where(known, np.argmax(framewise, axis=1), -1)
            else:
                winner = np.where(known, 0, -1)
            winner = _trim_still(winner, motion, int(round(MIN_PAUSE_S * take.rate_hz)))
            if parent in self.models:  # a nested class only inside its parent's segments
                inside = np.zeros(take.frame_count, dtype=bool)
                for s in segments:
                    if s.class_path == parent:
                        inside[s.first_feature:s.last_feature + 1] = True
                winner = np.where(inside, winner, -1)
            segments += self._segments(take, winner, [names[c] for c in members], matched)
        # a segment is its class's only where the class's own samples match somewhere in it: the
        # discriminant chooses among all classes, also where only another one matches
        segments = [s for s in segments if s.end_s - s.start_s >= MIN_SEGMENT_S and s.score > 0]
        segments = self._name_stretches(take, timeline, segments, matched_by_class)
        for segment in segments:
            segment.details = segment_details(take, segment, self.models[segment.class_path].cyclic)

        fps = 1.0 / take.source_frame_time_s
        total_frames = take.source_frame_count
        covered = np.zeros(total_frames, dtype=bool)
        for s in segments:
            if "/" not in s.class_path:
                covered[s.start_frame - take.first_source_frame:s.end_frame - take.first_source_frame + 1] = True
        best = None
        frames_by_class: dict[str, int] = {}
        for s in segments:
            if "/" not in s.class_path:
                frames_by_class[s.class_path] = frames_by_class.get(s.class_path, 0) + s.frames
        moving = _moving_frames(take)
        coverage = {name: min(count / moving, 1.0) for name, count in frames_by_class.items()}
        if frames_by_class:
            top = max(frames_by_class, key=frames_by_class.get)
            if frames_by_class[top] >= self.best_coverage * moving:
                weights = [(s.score, s.frames) for s in segments if s.class_path == top]
                best = (top, float(sum(a * b for a, b in weights) / sum(b for _, b in weights)))
        return Recognition(
            source=take.source, frames=total_frames, fps=fps, duration_s=total_frames / fps, segments=segments,
            best=best, unknown_frames=int((~covered).sum()),
            probabilities=self._probabilities(scores, names), limits=dict(self.limits_), key_poses=timeline,
            first_frame=take.first_source_frame,
            class_scores={n: float(scores[n][0].max()) if len(scores[n][0]) else 0.0 for n in names},
            score_curves={n: scores[n][0] for n in names if len(scores[n][0]) == count}, coverage=coverage)

    @staticmethod
    def _segments(take, winner, names, matched) -> list[Segment]:
        """Runs of feature frames with the same winning class, as segments in the take's frames."""
        out = []
        fps = 1.0 / take.source_frame_time_s
        last_frame = take.first_source_frame + take.source_frame_count - 1
        for label, first, last in _runs(winner):
            start_frame = int(take.source_frame(first))
            end_frame = last_frame if last == len(winner) - 1 else int(take.source_frame(last + 1)) - 1
            out.append(Segment(names[label], start_frame, end_frame, float(start_frame / fps),
                               float((end_frame + 1) / fps), float(matched[label, first:last + 1].mean()),
                               first, last))
        return out

    @staticmethod
    def _probabilities(scores, names) -> dict[str, float]:
        """The thesis's per-class probability: all equal at first, then each window multiplies it by
        the class's score there, so better-matching classes gain as the take goes on."""
        probability = np.full(len(names), 1.0 / len(names))
        length = min(len(scores[n][0]) for n in names)
        for j in range(length):
            probability *= 0.05 + np.array([scores[n][0][j] for n in names])
            probability /= probability.sum()
        return {n: float(p) for n, p in zip(names, probability)}


# --- many takes ------------------------------------------------------------------------------------


def collect_takes(paths: list[str], recursive: bool = False) -> list[str]:
    """Take specs from files and folders (``-r``: folders and their subfolders), in the order given.

    In a folder, every motion file is taken; where ``FILE.xml`` (its annotation) lies beside it, the
    annotation is used instead, so the user's joint mapping applies.
    """
    out = []
    for path in paths:
        if not os.path.isdir(path):
            out.append(path)
            continue
        if not recursive:
            raise IsADirectoryError(f"{path}: is a folder (use -r to recognize the takes in it)")
        for folder, subfolders, files in os.walk(path):
            subfolders.sort()
            for name in sorted(files):
                if os.path.splitext(name)[1].lower() in TAKE_EXTENSIONS:
                    take = os.path.join(folder, name)
                    annotation = take + ".xml"
                    out.append(annotation if os.path.exists(annotation) else take)
    return out


_worker_recognizer: Recognizer | None = None


def _init_worker(recognizer: Recognizer) -> None:
    global _worker_recognizer
    _worker_recognizer = recognizer


def _recognize_one(spec: str):
    try:
        return spec, _worker_recognizer.recognize(take_features(spec)), None
    except MocapFormatError as exc:
        return spec, None, str(exc)
    except Exception as exc:  # one bad take must not stop a batch; report it with the file
        return spec, None, f"{spec}: {type(exc).__name__}: {exc}"


def recognize_takes(recognizer: Recognizer, specs: list[str], jobs: int = 1):
    """Yield (spec, Recognition or None, error or None) for every take, in input order."""
    if jobs <= 1 or len(specs) <= 1:
        _init_worker(recognizer)
        for spec in specs:
            yield _recognize_one(spec)
        return
    with ProcessPoolExecutor(max_workers=jobs, initializer=_init_worker, initargs=(recognizer,)) as pool:
        yield from pool.map(_recognize_one, specs, chunksize=1)
