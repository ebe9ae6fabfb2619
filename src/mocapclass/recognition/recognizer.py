"""Recognition (the thesis's function 2): which learned classes occur in a take, and where.

Three steps, each a question and a method of :class:`Recognizer`:

1. **How well does each class match here?** (``how_well``) For every class, each of its references (the moving
   parts of the training samples it keeps, cut into 1 s stretches for a cyclic class) is aligned,
   whole, to every stretch of the take's key poses it could match (subsequence dynamic time
   warping, :func:`~mocapclass.recognition.compare.match_references`), so slower or faster performers still
   match. A window's score is the thesis's importance-weighted similarity along the alignment.
2. **Is it a learned motion at all?** (``is_learned``) A frame is where a window of some class reaching that
   class's limit covers it; other frames are unknown.
   A limit is the lower of two scores: how low the class's own samples score when left out (the
   lowest, less the parameters' ``limit_margin``; the thesis's 0.5 for a class of one take), and how high
   motion that is none of the learned classes scores against it (the ``background_quantile``
   of the window scores of the background takes shipped with the package), never below
   ``lowest_limit``. Samples of one performer are alike, so their own scores alone make a limit
   that only that performer passes; the background says how low the limit can go before unrelated
   motion passes too. ``min_score`` overrides all limits.
3. **Which one?** (``which_one``) The class the :class:`~mocapclass.recognition.discriminant.Discriminant` over all learned
   classes finds most probable (not only those reaching their limits there, measured: 1 style
   learned 0.606 against 0.576 on the tuning half of benchmarks/bench_generalize.py), its
   posteriors taken at each key pose over the ``describe_s`` window before or after it,
   whichever is surer, and averaged over ``describe_s`` of frames. The discriminant is fit on
   every such window of the training samples, so even one take per class gives it the spread
   within the class (a class nested in another is looked for inside its parent's segments).

Runs of frames given to one class become segments, without the still frames at their ends. Each
is then named whole (:class:`~mocapclass.recognition.stretches.StretchClassifier`: its motion track aligned
with the training samples', fused with the discriminant), and moving stretches no window found,
``gap_s`` or longer, become segments where, judged whole, they are a learned motion. The
take's best class is the one covering most frames, if it covers ``best_coverage`` of the moving
ones. Where the store has classes on the lower body and classes on the arms (their parts,
:func:`~mocapclass.recognition.model.class_parts`), the found segments are composed with the other lane's
(``_composed``: walking while waving is walk and bye over the same frames). The numbers are the
operating point's (:class:`~mocapclass.parameters.Parameters`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from ..kernels import compiled, filters
from .compare import ReferenceSet, RememberedColumns, match_references
from .discriminant import ANATOMY_COLUMNS, Discriminant, describe_windows, descriptor_columns, sample_windows
from ..body.features import (BODY_PARTS, FEATURE_COUNT, FEATURE_RATE_HZ, LANES, MIN_MOVING_FRAMES, MOVING_SPEED,
                       TakeFeatures, activity, column, columns, key_pose_track, lane_activity, lane_columns, lane_of,
                       lane_track, motion_track, moving_span, part_activity, plain_track)
from ..body.keyposes import KeyPoses, make_extractor
from .model import (FITTED, Background, ClassModel, Exemplar, class_parts, fingerprint, moving_key_poses, references,
                    trim_still)
from ..parameters import DEFAULT, Parameters
from .stretches import StretchClassifier, sample_groups

# The operating point (limits, windows, segments, the take's answer) is one Parameters object
# (mocapclass.parameters), passed to the Recognizer and kept in the store.
NONE = "\0background"  # the background's motion, as a class of the discriminant that says unknown (_is_none)
_NO_KEY_POSES = KeyPoses(np.zeros(0, dtype=int), np.zeros((0, FEATURE_COUNT)), FEATURE_RATE_HZ, 0.0)


def class_limit(model: ClassModel, parameters: Parameters = DEFAULT) -> float:
    # a sample no other sample matches at all (score 0) is an outlier, not a measure of the class
    scores = [e.score for e in model.exemplars if np.isfinite(e.score) and e.score > 0]
    if not scores:
        return parameters.thesis_limit
    return float(np.clip(min(scores) - parameters.limit_margin, parameters.lowest_limit, 0.95))


def background_level(references: list, importances: np.ndarray, background: list[KeyPoses],
                     quantile: float = DEFAULT.background_quantile) -> float:
    """How well motion that is none of the learned classes matches a class: the ``quantile`` of
    the class's window scores over the background takes (0 when no window there matches at all)."""
    scores = np.concatenate([match_references(references, kp.values, kp.times_s, importances)[0]
                             for kp in background])
    scores = scores[scores > 0]
    return float(np.quantile(scores, quantile)) if len(scores) else 0.0


@dataclass(frozen=True)
class Best:
    """A take's best class and its score (the mean of its segments' scores, weighted by length)."""

    cls: str
    score: float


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
    parts: tuple[str, ...] = ()  # the body parts its class is about (mocapclass.recognition.model.class_parts)

    @property
    def frames(self) -> int:
        return self.end_frame - self.start_frame + 1

    @property
    def cls(self) -> str:
        return self.class_path

    @property
    def steps(self) -> int | None:
        """Steps taken (cyclic classes), else None."""
        return self.details.get("steps")


@dataclass
class Recognition:
    source: str
    frames: int
    fps: float
    duration_s: float
    segments: list[Segment]
    best: Best | None
    unknown_frames: int
    probabilities: dict[str, float] = field(default_factory=dict)  # the thesis's running update
    class_scores: dict[str, float] = field(default_factory=dict)  # best window score per class
    limits: dict[str, float] = field(default_factory=dict)
    key_poses: KeyPoses | None = None
    first_frame: int = 0  # the take's frame where the recognized stretch starts (FILE:START-END)
    score_curves: dict[str, np.ndarray] = field(default_factory=dict)  # per class, at each key pose
    coverage: dict[str, float] = field(default_factory=dict)  # share of the moving frames per top-level class
    key_pose_track: np.ndarray | None = None  # (key poses, KEY_POSE_TRACK_COUNT): what search by example compares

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
    details = {"speed_leg_lengths_per_s": float(np.linalg.norm(
        values[:, columns("root", "velocity_forward", "velocity_left")], axis=1).mean())}
    for part, speed in zip(BODY_PARTS, part_activity(values).mean(axis=0)):
        details[f"{part}_speed_leg_lengths_per_s"] = float(speed)
    if cyclic:
        swing = values[:, column("left_foot", "forward")] - values[:, column("right_foot", "forward")]
        signs = np.sign(swing[np.abs(swing) > 0.05])  # feet passing each other, ignoring near-ties
        details["steps"] = int(np.count_nonzero(np.diff(signs)))
    return details


def _moving_frames(take: TakeFeatures, standing_speed: float) -> float:
    """How many of the take's frames are not standing still (at least one), in source frames."""
    moving = float(np.mean(activity(take.values) >= standing_speed)) if take.frame_count else 0.0
    return max(moving * take.source_frame_count, 1.0)


def _end_frame(take: TakeFeatures, last: int) -> int:
    """The last source frame (inclusive) of a stretch ending at feature frame ``last``."""
    if last == take.frame_count - 1:
        return take.first_source_frame + take.source_frame_count - 1
    return int(take.source_frame(last + 1)) - 1


def _runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """(label, first, last) of every run of one label >= 0."""
    edges = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [len(labels) - 1]])
    return [(int(labels[a]), int(a), int(b)) for a, b in zip(starts, ends) if len(labels) and labels[a] >= 0]


def _trim_still(winner: np.ndarray, motion: np.ndarray, pause: int, still_share: float) -> np.ndarray:
    """Unclaim still frames at the ends of every run of one class, and still stretches of at least
    ``pause`` frames inside it: standing before, after or between motions is not part of them (the
    training samples' still ends were trimmed too, see :func:`~mocapclass.recognition.model.trim_still`). Still is
    relative to the run itself: below
    ``still_share`` of its brisk frames' joint speed (a wave moves less than a run, and standing
    fidgets)."""
    winner = winner.copy()
    for label, first, last in _runs(winner):
        run = motion[first:last + 1]
        still = np.concatenate([[True], run < still_share * np.percentile(run, 90), [True]])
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


COVER_COMPILED_WINDOWS = 2_000  # windows (classes x key poses) from which the compiled loop covers frames


def _cover_numpy(value, start, halfway, limits, frames):
    """:func:`_cover_loops`, a window at a time."""
    known = np.zeros(frames, dtype=bool)
    matched = np.zeros((value.shape[0], frames))
    for m, k in zip(*np.nonzero(value > 0)):
        first, stop = halfway[start[m, k]], halfway[k + 1]
        np.maximum(matched[m, first:stop], value[m, k], out=matched[m, first:stop])
        if value[m, k] >= limits[m]:
            known[first:stop] = True
    return known, matched


def _cover(value, start, halfway, limits, frames):
    return (_cover_loops if compiled.large(value.size, COVER_COMPILED_WINDOWS) else _cover_numpy)(
        value, start, halfway, limits, frames)


@compiled.njit()
def _cover_loops(value, start, halfway, limits, frames):
    """The loops of :meth:`Recognizer.is_learned`: window k of class m claims frames
    halfway[start[m, k]]..halfway[k + 1] - 1 with its score ``value[m, k]``; a frame is known where
    such a window reaches its class's limit."""
    known = np.zeros(frames, dtype=np.bool_)
    matched = np.zeros((value.shape[0], frames))
    for m in range(value.shape[0]):
        for k in range(value.shape[1]):
            if value[m, k] <= 0:
                continue
            reached = value[m, k] >= limits[m]
            for f in range(halfway[start[m, k]], halfway[k + 1]):
                matched[m, f] = max(matched[m, f], value[m, k])
                if reached:
                    known[f] = True
    return known, matched


def _extractor_key(model: ClassModel) -> tuple:
    return model.extractor, tuple(sorted(model.extractor_params.items()))


_DEFAULT_EXTRACTOR = (make_extractor("reversal").name, tuple(sorted(make_extractor("reversal").params.items())))


def _parent(path: str) -> str:
    return path.rsplit("/", 1)[0] if "/" in path else ""


def check_options(min_score: float | None = None, best_coverage: float | None = None) -> None:
    """Refuse a recognizer option out of its range, with a ValueError naming it."""
    if min_score is not None and not (isinstance(min_score, (int, float)) and 0 < min_score <= 1):
        raise ValueError(f"min_score: a score in (0, 1], got {min_score!r}")
    if best_coverage is not None and not (isinstance(best_coverage, (int, float)) and 0 <= best_coverage <= 1):
        raise ValueError(f"best_coverage: a share in [0, 1], got {best_coverage!r}")


class Reuse:
    """What the recognitions of overlapping windows of one stream share: per class, the similarity
    of the references with each key pose before feature frame ``final`` (where the stream's features
    no longer change). ``first`` is the stream's feature frame of the window's first; windows are at
    most ``window`` feature frames long."""

    def __init__(self, window: int):
        self.window, self.first, self.final = window, 0, 0
        self.columns: dict[str, RememberedColumns] = {}
        self._calibration = None

    def next_window(self, first: int, final: int, calibration) -> None:
        """The next window starts at the stream's feature frame ``first``, its frames before
        ``final`` are final; what was kept is dropped when the ``calibration`` is not the last one."""
        if calibration is not self._calibration:
            self.columns, self._calibration = {}, calibration
        self.first, self.final = first, final

    def keys(self, name: str, frames: np.ndarray) -> dict:
        """The options of :func:`~mocapclass.recognition.compare.match_references` for class ``name``'s key
        poses at the window's feature ``frames``."""
        frames = frames + self.first
        remembered = self.columns.setdefault(name, RememberedColumns(2 * self.window + 2))
        return {"remembered": remembered, "keys": np.where(frames < self.final, frames, -1)}


@dataclass
class _Matches:
    """Question 1's answer for one take: per class (``names``), the best window ending at each key
    pose of ``timeline`` (``end_score``) and the key pose it starts at (``end_start``); ``halfway``
    bounds the feature frames each key pose's window claims."""

    scores: dict[str, tuple[np.ndarray, np.ndarray]]
    timeline: KeyPoses
    names: list[str]
    end_score: np.ndarray
    end_start: np.ndarray
    halfway: np.ndarray


class Recognizer:
    """Finds learned classes in takes, estimator-style: parameters in ``__init__``, then ``recognize``."""

    def __init__(self, models: Mapping[str, ClassModel], background: Background | None = None, *,
                 min_score: float | None = None, best_coverage: float | None = None, decider: str | None = None,
                 parameters: Parameters = DEFAULT):
        """``models``: class name -> :class:`~mocapclass.recognition.model.ClassModel` (a store's
        :meth:`~mocapclass.store.learned.LearnedStore.load`, a learner's ``models_``);
        ``background``: motion that is none of them, which calibrates the limits and competes as
        one more class (the shipped one: :func:`~mocapclass.store.learned.shipped_background`);
        ``min_score``: one limit for every class instead of the learned ones; ``best_coverage``:
        the share of the moving frames the best class must cover (the parameters' by default);
        ``parameters``: the operating point (:class:`~mocapclass.parameters.Parameters`, a store's
        :meth:`~mocapclass.store.learned.LearnedStore.parameters`); ``decider``: how found stretches
        are named (one of :data:`~mocapclass.recognition.stretches.DECIDERS`; by default the one that names the
        store's own samples best, left out one at a time, or a rig at a time where they come from
        several: :func:`~mocapclass.recognition.stretches.sample_groups`)."""
        if not isinstance(models, Mapping) or not all(isinstance(m, ClassModel) for m in models.values()):
            raise TypeError(f"models: a dict of class name -> ClassModel (a learner's models_), got {type(models).__name__}")
        if not models:
            raise ValueError("models: no learned classes to recognize")
        if background is not None and not isinstance(background, Background):
            raise TypeError(f"background: a Background or None, got {type(background).__name__}")
        check_options(min_score, best_coverage)
        if not isinstance(parameters, Parameters):
            raise TypeError(f"parameters: a Parameters, got {type(parameters).__name__}")
        if best_coverage is not None:
            parameters = parameters.with_(best_coverage=float(best_coverage))
        self.parameters = parameters
        background = background or Background()
        self.models = dict(models)
        self.min_score = min_score
        p = parameters
        self._references = {name: ReferenceSet(references(m) or [(m.key_poses, m.times_s)])
                            for name, m in models.items()}
        self.parts_ = {name: class_parts(m) for name, m in models.items()}
        self.fingerprint_ = fingerprint(self.models, background, min_score, p)
        self._stretches = StretchClassifier(decider=decider, parameters=p)
        saved = FITTED.get(self.fingerprint_)
        if saved is not None:
            try:
                self._restore(background, saved)
                return
            except (KeyError, ValueError, IndexError):  # not what fitted_() writes: fitted again
                FITTED.pop(self.fingerprint_, None)
        self._fit(background)

    def _fit(self, background: Background) -> None:
        """Everything a recognition needs that is measured on the models: the limits, the
        discriminants, the stretch classifier and the decider it chooses (:meth:`fitted_`)."""
        models, p, min_score = self.models, self.parameters, self.min_score
        self.limits_ = {name: (min_score if min_score is not None else class_limit(m, p)) for name, m in models.items()}
        self.background_levels_ = {}
        if background.key_poses and min_score is None:
            for name, model in models.items():
                if _extractor_key(model) == _DEFAULT_EXTRACTOR:  # the background's key poses are of this kind
                    level = background_level(self._references[name], model.importances, background.key_poses,
                                             p.background_quantile)
                    self.background_levels_[name] = level
                    self.limits_[name] = max(p.lowest_limit, min(self.limits_[name], level))
        self._discriminants, left_out, top_windows = {}, None, {}
        for parent in {_parent(n) for n in models}:
            members = [n for n in models if _parent(n) == parent]
            if len(members) > 1:
                windows = {n: [sample_windows(*trim_still(e.key_poses.values, e.key_poses.times_s), p.describe_s)
                               for e in models[n].exemplars] for n in members}
                self._discriminants[parent] = Discriminant(ignore=ANATOMY_COLUMNS).fit_samples(windows)
                if parent == "":
                    top_windows = windows
                    classes = self._discriminants[parent].classes_
                    groups = sample_groups({n: models[n] for n in members})
                    left_out = {n: [dict(zip(classes, p.tolist())) for p in ps]
                                for n, ps in self._discriminants[parent].left_out(windows, groups).items()}
        top = {n: m for n, m in models.items() if not _parent(n)}
        # the top-level classes and the background's motion told apart, where every class has two
        # samples or more (with one, what is unlike it cannot be measured, as for leave-one-out):
        # a stretch judged whole that it finds likelier the background's is no learned motion
        self._none = None
        if background.key_poses and min_score is None and all(len(m.exemplars) >= 2 for m in top.values()):
            windows = {n: top_windows.get(n) or [sample_windows(*trim_still(e.key_poses.values, e.key_poses.times_s),
                                                                p.describe_s) for e in m.exemplars]
                       for n, m in top.items()}
            windows[NONE] = [sample_windows(*trim_still(kp.values, kp.times_s), p.describe_s) for kp in background.key_poses]
            self._none = Discriminant(ignore=ANATOMY_COLUMNS).fit_samples(windows)
        self._stretches.fit(
            top, background.tracks,
            None if left_out is None else {n: [np.array([p.get(c, -np.inf) for c in top]) for p in ps]
                                           for n, ps in left_out.items()})
        self._lanes, self._lane_names = {}, {}
        for lane in self._composing():
            self._lanes[lane] = StretchClassifier(parameters=p, decider="fused", rocket=False).fit(
                self._lane_samples(lane, background), [])
            names = self._lane_discriminant(lane, top_windows)
            if names is not None:
                self._lane_names[lane] = names

    def _lane_discriminant(self, lane: str, top_windows: dict[str, list]) -> Discriminant | None:
        """What tells a lane's classes apart (None for fewer than two): a discriminant over the
        descriptors of their samples' windows (``top_windows``: those the top-level discriminant was
        fit on), of that lane's feature columns alone (the arms' for a wave, whatever the legs do),
        the rig's anatomy left out as everywhere."""
        windows = {name: top_windows.get(name) or [sample_windows(*trim_still(e.key_poses.values, e.key_poses.times_s),
                                                                  self.parameters.describe_s) for e in model.exemplars]
                   for name, model in self.models.items() if not _parent(name) and lane_of(self.parts_[name]) == lane}
        if len(windows) < 2:
            return None
        width = next(iter(windows.values()))[0].shape[1]
        kept = descriptor_columns(lane_columns(lane), coordination=lane == "lower")
        ignored = tuple(sorted(set(range(width)) - set(kept.tolist()) | set(ANATOMY_COLUMNS)))
        return Discriminant(ignore=ignored).fit_samples(windows)

    def _composing(self) -> list[str]:
        """The lanes (:data:`~mocapclass.body.features.LANES`) a found segment can be composed with: where
        the store's top-level classes have some in each lane, both; else none."""
        held = {lane_of(self.parts_[n]) for n in self.models if not _parent(n)}
        return [lane for lane in LANES if lane in held] if set(LANES) <= held else []

    def _lane_samples(self, lane: str, background: Background) -> dict[str, ClassModel]:
        """What a lane's classifier is fit on: its classes' models with their samples' tracks as the
        lane sees them (:func:`~mocapclass.body.features.lane_track`; no plain tracks), and one more
        class, :data:`NONE`, of what is none of them there: the other classes' samples and the
        background's tracks as the lane sees them (a walk's or a run's arm swing is no wave)."""
        models, others = {}, [Exemplar("background", _NO_KEY_POSES, track=lane_track(t, lane)) for t in background.tracks]
        for name, model in self.models.items():
            if _parent(name):
                continue
            tracks = [replace(e, track=lane_track(e.track, lane), plain=None)
                      for e in model.exemplars if e.track is not None and len(e.track)]
            if lane_of(self.parts_[name]) == lane:
                models[name] = replace(model, exemplars=tracks)
            else:
                others += tracks
        if models:
            models[NONE] = replace(next(iter(models.values())), name=NONE, exemplars=others)
        return models

    def fitted_(self) -> dict[str, np.ndarray]:
        """What :meth:`_fit` measured, as arrays a store saves beside its models (with
        :attr:`fingerprint_`, what they were measured on); a recognizer built on the same models,
        background and parameters while :data:`~mocapclass.recognition.model.FITTED` holds them only loads them."""
        out = {"fingerprint": np.array(self.fingerprint_),
               "limits.names": np.array(list(self.limits_)), "limits.values": np.array(list(self.limits_.values())),
               "levels.names": np.array(list(self.background_levels_), dtype=str),
               "levels.values": np.array(list(self.background_levels_.values()), dtype=float),
               "discriminants": np.array(list(self._discriminants), dtype=str)}
        for k, discriminant in enumerate(self._discriminants.values()):
            out.update({f"discriminant{k}.{key}": v for key, v in discriminant.arrays().items()})
        if self._none is not None:
            out.update({f"none.{key}": v for key, v in self._none.arrays().items()})
        out.update({f"stretches.{key}": v for key, v in self._stretches.arrays().items()})
        for lane, classifier in self._lanes.items():
            out.update({f"lane.{lane}.{key}": v for key, v in classifier.arrays().items()})
        for lane, discriminant in self._lane_names.items():
            out.update({f"names.{lane}.{key}": v for key, v in discriminant.arrays().items()})
        return out

    def _restore(self, background: Background, saved: Mapping[str, np.ndarray]) -> None:
        def part(prefix):
            return {k[len(prefix):]: v for k, v in saved.items() if k.startswith(prefix)}

        self.limits_ = {str(n): float(v) for n, v in zip(saved["limits.names"], saved["limits.values"])}
        self.background_levels_ = {str(n): float(v) for n, v in zip(saved["levels.names"], saved["levels.values"])}
        if set(self.limits_) != set(self.models):
            raise ValueError("the saved limits are not of these classes")
        self._discriminants = {str(parent): Discriminant.from_arrays(part(f"discriminant{k}."))
                               for k, parent in enumerate(saved["discriminants"])}
        self._none = Discriminant.from_arrays(part("none.")) if "none.classes" in saved else None
        top = {n: m for n, m in self.models.items() if not _parent(n)}
        self._stretches.restore(top, background.tracks, part("stretches."))
        self._lanes, self._lane_names = {}, {}
        for lane in self._composing():
            arrays = part(f"lane.{lane}.")
            if not arrays:
                raise KeyError(f"lane.{lane}")  # saved before lanes: measured again
            self._lanes[lane] = StretchClassifier(parameters=self.parameters, decider="fused", rocket=False).restore(
                self._lane_samples(lane, background), [], arrays)
            if part(f"names.{lane}."):
                self._lane_names[lane] = Discriminant.from_arrays(part(f"names.{lane}."))

    @property
    def decider_(self) -> str:
        """How found stretches are named on this store (:data:`~mocapclass.recognition.stretches.DECIDERS`)."""
        return self._stretches.decider_

    @property
    def rocket_(self):
        """The ``rocket`` decider's fitted classifier (:class:`~mocapclass.recognition.rocket.Rocket`; None
        where the store's samples cannot measure it), what a store saves of it."""
        return self._stretches.rocket_

    def leave_one_out(self, decider: str | None = None) -> dict[str, tuple[int, int]]:
        """Per top-level class: (samples named right, samples counted) when each of the store's
        samples is left out (with its rig's, where the store holds several) and named by
        ``decider`` (the chosen one); a sample with no other of its class left is not counted."""
        counts = self._stretches.leave_one_out_.get(decider or self.decider_, {})
        return {name: (int(r), int(t)) for name, (r, t) in counts.items()}

    def _is_none(self, timeline: KeyPoses, first: int, last: int) -> bool:
        """Whether the discriminant over the classes and the background finds the stretch's windows
        likelier the background's motion than any class's."""
        if self._none is None:
            return False
        lo = max(int(np.searchsorted(timeline.frames, first)) - 1, 0)
        hi = int(np.searchsorted(timeline.frames, last, side="right")) + 1
        if hi - lo < 2:
            return False
        windows = sample_windows(*trim_still(timeline.values[lo:hi], timeline.times_s[lo:hi]), self.parameters.describe_s)
        mean = np.exp(self._none.log_posteriors(windows)).mean(axis=0)
        return self._none.classes_[int(np.argmax(mean))] == NONE

    def _stretch_posteriors(self, timeline: KeyPoses, first: int, last: int,
                            discriminant: Discriminant | None = None) -> dict[str, float]:
        """The top-level discriminant's (or ``discriminant``'s) mean posterior over the windows of the
        key poses of feature frames ``first..last`` and the one before and after, without still
        ones at the ends as the samples it was fit on, as logs ({} without a discriminant)."""
        discriminant = discriminant or self._discriminants.get("")
        lo = max(int(np.searchsorted(timeline.frames, first)) - 1, 0)  # and the key pose before and after
        hi = int(np.searchsorted(timeline.frames, last, side="right")) + 1
        if discriminant is None or hi - lo < 2:
            return {}
        windows = sample_windows(*trim_still(timeline.values[lo:hi], timeline.times_s[lo:hi]), self.parameters.describe_s)
        mean = np.exp(discriminant.log_posteriors(windows)).mean(axis=0)
        return dict(zip(discriminant.classes_, np.log(mean + 1e-12).tolist()))

    def _name_stretches(self, take: TakeFeatures, timeline: KeyPoses, segments: list[Segment],
                        matched: dict[str, np.ndarray], decided: int = -1) -> list[Segment]:
        """Each top-level segment takes the class its stretch is nearest, judged whole
        (:class:`~mocapclass.recognition.stretches.StretchClassifier`), then the take's moving part judged
        whole where it is one motion (:meth:`_as_the_whole`); a take where no class reached its
        limit anywhere is judged whole over its moving part, and is one segment if that names a
        class (not when the user set ``min_score``). A segment moving in fewer than
        :data:`MIN_MOVING_FRAMES` frames keeps its class (CMU 131_01's standing after the walk was
        named walk). Moving stretches between the segments are judged too (:meth:`_name_gaps`).
        Segments ending at source frame ``decided`` or before are left as the windows found them."""
        if not self._stretches.classes_:
            return segments
        top = [s for s in segments if "/" not in s.class_path]
        if not top:
            if self.min_score is not None:  # the user's limit said no
                return segments
            first, last = moving_span(take.values)
            whole = self._judged(take, timeline, first, last, matched)
            return segments if whole is None else [whole] + segments
        assessed: dict[tuple[int, int], tuple] = {}
        for segment in top:
            if segment.end_frame <= decided:
                continue
            values = take.values[segment.first_feature:segment.last_feature + 1]
            if np.count_nonzero(activity(values) >= MOVING_SPEED) < MIN_MOVING_FRAMES:
                continue  # standing: nothing to align; the windows' class stays
            a, b = segment.first_feature, segment.last_feature
            assessed[a, b] = self._assess(take, a, b)
            cls, distance = self._stretches.likeliest(None, self._stretch_posteriors(timeline, a, b),
                                                      assessed=assessed[a, b])
            if cls != segment.class_path:
                self._renamed(segment, take, cls, matched, distance)
            else:  # the stretch judged whole names it too: as sure as the surer of the two
                segment.score = max(segment.score, self._stretches.confidence(distance, self.limits_[cls]))
        self._as_the_whole(take, timeline, top, matched, decided, assessed)
        if self.min_score is None:  # not when the user's limit said no
            segments = segments + self._name_gaps(take, timeline, top, matched, decided)
        return sorted(segments, key=lambda s: (s.start_frame, s.class_path))

    def _as_the_whole(self, take: TakeFeatures, timeline: KeyPoses, top: list[Segment],
                      matched: dict[str, np.ndarray], decided: int = -1,
                      assessed: dict[tuple[int, int], tuple] | None = None) -> None:
        """A segment named otherwise than the take's moving part judged whole takes the whole's class
        unless it is clearly its own (its distance to the whole's class more than
        the parameters' ``merge_ratio`` times the one to its own), when the take is one motion: the
        whole as near its class as the segments are to theirs (within ``whole_ratio``). A short stretch
        of a gesture holds less of it than the whole (a bow's straightening up is like a guide's
        lowering of the arm); a walk, a run and a jump laid end to end are nearer none of the three
        whole. Standing before or after the motion keeps its class, as in :meth:`_name_stretches`.
        ``assessed``: the segments' :meth:`~mocapclass.recognition.stretches.StretchClassifier.assess` by
        feature frames, where known."""
        if self.parameters.merge_ratio <= 1.0 or not any(s.end_frame > decided for s in top):
            return
        assessed = {} if assessed is None else assessed
        first, last = moving_span(take.values)
        names = self._stretches.classes_

        def inside(s: Segment) -> bool:  # moving, or standing within the take's moving part (a bow's pause)
            moving = np.count_nonzero(activity(take.values[s.first_feature:s.last_feature + 1]) >= MOVING_SPEED)
            overlap = min(s.last_feature, last) - max(s.first_feature, first) + 1
            return moving >= MIN_MOVING_FRAMES or overlap > (s.last_feature - s.first_feature + 1) / 2

        parts = [s for s in top if s.class_path in names and inside(s)]
        if not parts:
            return
        for s in parts:
            key = (s.first_feature, s.last_feature)
            if key not in assessed:
                assessed[key] = self._assess(take, *key)
        measured = [assessed[s.first_feature, s.last_feature][1] for s in parts]
        own = np.average([d[names.index(s.class_path)] for s, d in zip(parts, measured)],
                         weights=[s.last_feature - s.first_feature + 1 for s in parts])
        track = motion_track(take, first, last)
        plain = plain_track(take, first, last) if self.decider_ in ("plain", "rocket") else None
        if not self._stretches.reaches(track, self.parameters.whole_ratio * own, plain):
            return  # several motions (below): the whole is far from every class, bounds say, unaligned
        whole_assessed = self._stretches.assess(track, plain)
        whole, _ = self._stretches.likeliest(None, self._stretch_posteriors(timeline, first, last),
                                             assessed=whole_assessed)
        if whole_assessed[1][names.index(whole)] > self.parameters.whole_ratio * own:
            return  # several motions: the whole is nearer none of them than its parts are to theirs
        for segment, d in zip(parts, measured):
            if segment.end_frame <= decided or segment.class_path == whole:
                continue
            if d[names.index(whole)] <= self.parameters.merge_ratio * d[names.index(segment.class_path)]:
                distances = assessed[segment.first_feature, segment.last_feature][0]
                self._renamed(segment, take, whole, matched, float(distances[names.index(whole)]))

    def _name_gaps(self, take: TakeFeatures, timeline: KeyPoses, top: list[Segment],
                   matched: dict[str, np.ndarray], decided: int = -1) -> list[Segment]:
        """Segments for the moving stretches between and around the found ones (pauses under
        ``min_pause_s`` bridged) that last ``gap_s`` or more and, judged whole, are a
        learned motion (within the floor's limit, not nearer the background): where another
        performer's motion is too unlike the samples' key poses for a window to reach its limit,
        but aligned whole it is theirs."""
        covered = np.zeros(take.frame_count, dtype=bool)
        for s in top:
            covered[s.first_feature:s.last_feature + 1] = True
        moving = filters.uniform((activity(take.values) >= MOVING_SPEED).astype(float),
                                 int(round(self.parameters.min_pause_s * take.rate_hz))) > 0
        out = []
        for _, first, last in _runs(np.where(moving & ~covered, 1, -1)):
            if (last - first + 1) / take.rate_hz < self.parameters.gap_s or _end_frame(take, last) <= decided:
                continue
            gap = self._judged(take, timeline, first, last, matched)
            if gap is not None:
                out.append(gap)
        return out

    def _assess(self, take: TakeFeatures, first: int, last: int, track: np.ndarray | None = None):
        """:meth:`~mocapclass.recognition.stretches.StretchClassifier.assess` of feature frames ``first..last``
        (``track``: their motion track, when made already; the plain track only where it is used)."""
        track = motion_track(take, first, last) if track is None else track
        plain = plain_track(take, first, last) if self.decider_ in ("plain", "rocket") else None
        return self._stretches.assess(track, plain)

    def _judged(self, take: TakeFeatures, timeline: KeyPoses, first: int, last: int,
                matched: dict[str, np.ndarray]) -> Segment | None:
        """A segment over feature frames ``first..last`` judged whole (no window found it), or None
        when it is no learned motion; scored by the confidence of that judgement."""
        track = motion_track(take, first, last)
        cls, _, distance = self._stretches.decide(track, self._stretch_posteriors(timeline, first, last),
                                                  assessed=self._assess(take, first, last, track))
        if cls is None or self._is_none(timeline, first, last):
            return None
        segment = self._segment(take, cls, first, last, matched)
        segment.score = self._stretches.confidence(distance, self.limits_[cls])
        return segment

    def _renamed(self, segment: Segment, take: TakeFeatures, cls: str, matched: dict[str, np.ndarray],
                 distance: float) -> None:
        """``segment`` named ``cls`` by its stretch: scored by its windows of that class or the
        stretch's confidence, whichever is higher."""
        renamed = self._segment(take, cls, segment.first_feature, segment.last_feature, matched)
        segment.class_path = cls
        segment.score = max(renamed.score, self._stretches.confidence(distance, self.limits_[cls]))

    @staticmethod
    def _segment(take: TakeFeatures, cls: str, first: int, last: int, matched: dict[str, np.ndarray]) -> Segment:
        """A segment of ``cls`` over feature frames ``first..last``, scored by its best windows there."""
        fps = 1.0 / take.source_frame_time_s
        start_frame, end_frame = int(take.source_frame(first)), _end_frame(take, last)
        score = float(matched[cls][first:last + 1].mean()) if cls in matched else 0.0
        return Segment(cls, start_frame, end_frame, start_frame / fps, (end_frame + 1) / fps, score, first, last)

    def _posteriors(self, discriminant: Discriminant, timeline: KeyPoses) -> np.ndarray:
        """Log posteriors at each key pose (key poses, classes): of the ``describe_s`` window
        ending there or the one starting there, whichever is surer. Near a change of motion one of
        the two holds a single motion; a window across the change mixes two and looks like neither
        (a walk-to-run change was taken for a jump; median boundary error 0.53 s against 0.14 s).
        But where one window is mostly standing and the other mostly moving (their shares of moving
        key poses, :func:`~mocapclass.recognition.model.moving_key_poses`, differ by more than
        ``moving_lead``), the moving one: only jump's samples hold standing, so a window over
        a walk's stop and the standing after it was surely jump, and the last half second of CMU
        131_01's walk came out as jump."""
        times, here = timeline.times_s, np.arange(len(timeline))
        back = np.searchsorted(times, times - self.parameters.describe_s)
        ahead = np.searchsorted(times, times + self.parameters.describe_s, side="right") - 1
        options = np.stack([discriminant.log_posteriors(describe_windows(timeline.values, times, back, here)),
                            discriminant.log_posteriors(describe_windows(timeline.values, times, here, ahead))])
        moving = np.concatenate([[0], np.cumsum(moving_key_poses(timeline.values, times))])
        share = np.stack([(moving[here + 1] - moving[back]) / (here + 1 - back),
                          (moving[ahead + 1] - moving[here]) / (ahead + 1 - here)])
        surer = np.argmax(options.max(axis=2), axis=0)
        pick = np.where(np.abs(share[0] - share[1]) > self.parameters.moving_lead, np.argmax(share, axis=0), surer)
        return options[pick, here]

    def _key_poses(self, take: TakeFeatures) -> dict[tuple, KeyPoses]:
        out = {}
        for model in self.models.values():
            key = _extractor_key(model)
            if key not in out:
                out[key] = make_extractor(model.extractor, **model.extractor_params).extract(take)
        return out

    def window_scores(self, take: TakeFeatures, reuse: Reuse | None = None) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict]:
        """Per class, (score, start key pose) of the best window ending at each key pose of the take."""
        key_poses = self._key_poses(take)

        def scored(name: str) -> tuple[np.ndarray, np.ndarray]:
            model = self.models[name]
            kp = key_poses[_extractor_key(model)]
            return match_references(self._references[name], kp.values, kp.times_s, model.importances,
                                    **({} if reuse is None else reuse.keys(name, kp.frames)))

        work = sum(len(kp) for kp in key_poses.values()) * sum(len(r.rows) for r in self._references.values() if r.count)
        names = list(self.models)
        return dict(zip(names, compiled.mapped(scored, names, 0 if reuse is not None else work))), key_poses

    def how_well(self, take: TakeFeatures, reuse: Reuse | None = None) -> "_Matches":
        """Question 1: how well does each class match here? The best window of each class ending at
        each key pose of the take's timeline, and where it starts."""
        scores, key_poses = self.window_scores(take, reuse)
        # one key-pose timeline for the take: the first extractor's (all models share one by default)
        timeline = next(iter(key_poses.values()))
        names = list(self.models)
        end_score = np.zeros((len(names), len(timeline)))  # best window of each class ending at key pose k
        end_start = np.tile(np.arange(len(timeline)), (len(names), 1))
        for c, name in enumerate(names):
            kp = key_poses[_extractor_key(self.models[name])]
            score, start = scores[name]
            on_timeline = np.searchsorted(timeline.frames, kp.frames) if kp is not timeline else np.arange(len(kp))
            end_score[c, on_timeline] = score
            end_start[c, on_timeline] = on_timeline[start]
        # the frames a window from key pose s to key pose k claims: from halfway to the key pose
        # before s to halfway to the key pose after k, so consecutive windows of a class touch
        frames = timeline.frames
        halfway = np.concatenate([[0], (frames[:-1] + frames[1:] + 1) // 2, [take.frame_count]])
        return _Matches(scores, timeline, names, end_score, end_start, halfway)

    def is_learned(self, take: TakeFeatures, matches: "_Matches", members: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Question 2: is it a learned motion at all? Frames covered by a window of one of the
        ``members`` classes reaching that class's limit; and per member, its best window score over
        each frame."""
        value = matches.end_score[members]
        limits = np.array([self.limits_[matches.names[c]] for c in members])
        return _cover(value, matches.end_start[members], matches.halfway, limits, take.frame_count)

    def which_one(self, take: TakeFeatures, matches: "_Matches", parent: str, known: np.ndarray) -> np.ndarray:
        """Question 3: which one? Per frame, the index among ``parent``'s members of the class the
        discriminant finds most probable there, averaged over ``describe_s`` of frames (-1 for
        frames not known); still frames at the ends of each run are left out."""
        if parent in self._discriminants:
            posterior = self._posteriors(self._discriminants[parent], matches.timeline)
            around = np.repeat(np.arange(len(matches.timeline)), np.diff(matches.halfway))  # nearest key pose
            span = max(1, int(round(self.parameters.describe_s * take.rate_hz)))
            framewise = filters.uniform(np.exp(posterior)[around], span)
            winner = np.where(known, np.argmax(framewise, axis=1), -1)
        else:
            winner = np.where(known, 0, -1)
        p = self.parameters
        return _trim_still(winner, activity(take.values), int(round(p.min_pause_s * take.rate_hz)), p.still_share)

    def recognize(self, take: TakeFeatures, *, track: bool = True, decided: int | None = None,
                  reuse: Reuse | None = None) -> Recognition:
        """The classes found in a take, with frame ranges: the three questions, per level of
        nesting (a nested class only inside its parent's segments), then each segment named whole.
        ``track=False`` leaves out the motion track at the key poses (what a catalog stores for
        search by example). ``decided``: segments ending at this source frame or before are returned
        as the windows found them, not named whole and without details (a stream has decided them
        already). ``reuse``: what recognitions of overlapping windows of one stream share."""
        if not isinstance(take, TakeFeatures):
            raise TypeError(f"take: the features of a take (mocapclass.read_features), got {type(take).__name__}; "
                            "mocapclass.Classifier.recognize takes files")
        matches = self.how_well(take, reuse)
        names = matches.names
        segments, matched_by_class = [], {}
        for parent in sorted({_parent(n) for n in names}, key=lambda p: p.count("/") if p else -1):
            members = np.array([c for c, n in enumerate(names) if _parent(n) == parent])
            known, matched = self.is_learned(take, matches, members)
            matched_by_class.update({names[c]: matched[m] for m, c in enumerate(members)})
            winner = self.which_one(take, matches, parent, known)
            if parent in self.models:  # a nested class only inside its parent's segments
                inside = np.zeros(take.frame_count, dtype=bool)
                for s in segments:
                    if s.class_path == parent:
                        inside[s.first_feature:s.last_feature + 1] = True
                winner = np.where(inside, winner, -1)
            segments += self._segments(take, winner, [names[c] for c in members], matched)
        # a segment is its class's only where the class's own samples match somewhere in it: the
        # discriminant chooses among all classes, also where only another one matches
        segments = [s for s in segments if s.end_s - s.start_s >= self.parameters.min_segment_s and s.score > 0]
        decided = -1 if decided is None else decided
        segments = self._name_stretches(take, matches.timeline, segments, matched_by_class, decided)
        composed = self._composed(take, matches.timeline, segments, matched_by_class, decided)
        for segment in segments + composed:
            segment.parts = self.parts_[segment.class_path]
            if segment.end_frame > decided:
                segment.details = segment_details(take, segment, self.models[segment.class_path].cyclic)
        return self._result(take, matches, segments, track, composed)

    def _lane_runs(self, take: TakeFeatures, segments: list[Segment], decided: int = -1) -> list[tuple[str, int, int]]:
        """(lane, first, last feature frame) of each run of top-level segments of classes in one lane
        that a composition can hold (:meth:`_composed`), with gaps under ``gap_s`` between them
        bridged: a wave that starts in one walk segment and ends in the next is one wave."""
        runs: list[list] = []
        bridge = self.parameters.gap_s * take.rate_hz
        for segment in sorted((s for s in segments if "/" not in s.class_path), key=lambda s: s.first_feature):
            lane = lane_of(self.parts_[segment.class_path])
            if lane not in self._lanes or segment.end_frame <= decided:
                continue
            if runs and runs[-1][0] == lane and segment.first_feature - runs[-1][2] <= bridge:
                runs[-1][2] = max(runs[-1][2], segment.last_feature)
            else:
                runs.append([lane, segment.first_feature, segment.last_feature])
        return [tuple(r) for r in runs]

    def _composed(self, take: TakeFeatures, timeline: KeyPoses, segments: list[Segment],
                  matched: dict[str, np.ndarray], decided: int = -1) -> list[Segment]:
        """Segments of classes on the other lane's parts during the found ones (walking while waving):
        in each run of top-level segments of classes in one lane (:data:`~mocapclass.body.features.LANES`;
        :meth:`_lane_runs`), the other lane's moving frames judged whole by that lane's classifier,
        on those parts alone, and a segment where it names a class (within its limit, nearer it than
        what is none of them: :meth:`_lane_samples`; which one, by :meth:`_lane_discriminant` too).
        Classes on the same parts compete there as everywhere; a whole-body class composes with none."""
        out = []
        for lane, a, b in self._lane_runs(take, segments, decided):
            other = next(x for x in self._lanes if x != lane)
            moving = np.flatnonzero(lane_activity(take.values[a:b + 1], other) >= MOVING_SPEED)
            if len(moving) < MIN_MOVING_FRAMES:
                continue
            first, last = a + int(moving[0]), a + int(moving[-1])
            classifier, view = self._lanes[other], lane_track(motion_track(take, first, last), other)
            assessed = classifier.assess(view)
            cls, _, distance = classifier.decide(view, assessed=assessed)
            if cls is None or cls == NONE:
                continue  # no learned motion there, or the lane's motion of some other class (a walk's arm swing)
            if other in self._lane_names:  # which one: the track fused with the lane's discriminant
                cls, distance = classifier.likeliest(
                    None, self._stretch_posteriors(timeline, first, last, self._lane_names[other]), assessed=assessed)
            found = self._segment(take, cls, first, last, matched)
            if found.end_s - found.start_s < self.parameters.min_segment_s:
                continue
            found.score = self._lanes[other].confidence(distance, self.limits_[cls])
            out.append(found)
        return out

    def _result(self, take: TakeFeatures, matches: "_Matches", segments: list[Segment], track: bool,
                composed: list[Segment] = ()) -> Recognition:
        """The take's recognition: its segments, the frames none covers, and its best class, the one
        covering most frames if it covers the parameters' ``best_coverage`` of the moving ones;
        ``composed``: segments on other parts during those (:meth:`_composed`), among the segments
        and in the coverage, but not the take's best (a walk with a wave is a walk first)."""
        fps = 1.0 / take.source_frame_time_s
        total_frames = take.source_frame_count
        top_level = [s for s in segments if "/" not in s.class_path]
        covered = np.zeros(total_frames, dtype=bool)
        frames_by_class: dict[str, int] = {}
        for s in top_level:
            covered[s.start_frame - take.first_source_frame:s.end_frame - take.first_source_frame + 1] = True
            frames_by_class[s.class_path] = frames_by_class.get(s.class_path, 0) + s.frames
        moving = _moving_frames(take, self.parameters.standing_speed)
        coverage = {name: min(count / moving, 1.0) for name, count in frames_by_class.items()}
        for s in composed:
            coverage[s.class_path] = min(coverage.get(s.class_path, 0.0) + s.frames / moving, 1.0)
        best = None
        if frames_by_class:
            top = max(frames_by_class, key=frames_by_class.get)
            if frames_by_class[top] >= self.parameters.best_coverage * moving:
                weights = [(s.score, s.frames) for s in segments if s.class_path == top]
                best = Best(top, float(sum(a * b for a, b in weights) / sum(b for _, b in weights)))
        scores, names, count = matches.scores, matches.names, len(matches.timeline)
        return Recognition(
            source=take.source, frames=total_frames, fps=fps, duration_s=total_frames / fps,
            segments=sorted(segments + list(composed), key=lambda s: (s.start_frame, s.class_path)) if composed else segments,
            best=best, unknown_frames=int((~covered).sum()),
            probabilities=self._probabilities(scores, names), limits=dict(self.limits_), key_poses=matches.timeline,
            first_frame=take.first_source_frame,
            class_scores={n: float(scores[n][0].max()) if len(scores[n][0]) else 0.0 for n in names},
            score_curves={n: scores[n][0] for n in names if len(scores[n][0]) == count}, coverage=coverage,
            key_pose_track=None if take.posture is None or not track else key_pose_track(take, matches.timeline.frames))

    @staticmethod
    def _segments(take, winner, names, matched) -> list[Segment]:
        """Runs of feature frames with the same winning class, as segments in the take's frames."""
        out = []
        fps = 1.0 / take.source_frame_time_s
        for label, first, last in _runs(winner):
            start_frame, end_frame = int(take.source_frame(first)), _end_frame(take, last)
            out.append(Segment(names[label], start_frame, end_frame, float(start_frame / fps),
                               float((end_frame + 1) / fps), float(matched[label, first:last + 1].mean()),
                               first, last))
        return out

    @staticmethod
    def _probabilities(scores, names) -> dict[str, float]:
        """The thesis's per-class probability: all equal at first, then each window multiplies it by
        the class's score there, so better-matching classes gain as the take goes on."""
        length = min(len(scores[n][0]) for n in names)
        logs = np.log(0.05 + np.stack([scores[n][0][:length] for n in names])).sum(axis=1)  # the product, as logs
        probability = np.exp(logs - logs.max())
        return {n: float(p) for n, p in zip(names, probability / probability.sum())}
