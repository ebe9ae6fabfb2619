"""Recognition (the thesis's function 2): which learned classes occur in a take, and where.

Three steps, each a question and a function of :mod:`~mocapclass.recognition.windows`:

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
take's best class is its moving part's judged whole, where the take is one learned motion and a
segment has that class, else the one covering most frames, if it covers ``best_coverage`` of the
moving ones. Where the store has classes on the lower body and classes on the arms (their parts,
:func:`~mocapclass.recognition.model.class_parts`), the found segments are composed with the other lane's
(:func:`~mocapclass.recognition.lanes.composed`: walking while waving is walk and bye over the same frames). The numbers are the
operating point's (:class:`~mocapclass.parameters.Parameters`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from ..body.layout import TakeFeatures
from ..body.scene import stated_rate
from ..body.tracks import key_pose_track
from ..parameters import DEFAULT, Parameters
from . import fitting
from .compare import ReferenceSet
from .deciders import DECIDERS
from .fitting import Fitted, SavedFit, fit_key
from .lanes import composed as composed_segments
from .lanes import parent_of
from .model import Background, ClassModel, class_parts, references
from .naming import name_stretches
from .results import Recognition, Segment, take_answer
from .segments import (airborne, flown, flying, grounded_s, held_s, joined, moving_by_part, moving_frames, probabilities,
                       last_source_frame, runs, segment_details, segments_of, stepping)
from .windows import Matches, Reuse, how_well, is_learned, which_one


def check_options(min_score: float | None = None, best_coverage: float | None = None) -> None:
    """Refuse a recognizer option out of its range, with a ValueError naming it."""
    if min_score is not None and not (isinstance(min_score, (int, float)) and 0 < min_score <= 1):
        raise ValueError(f"min_score: a score in (0, 1], got {min_score!r}")
    if best_coverage is not None and not (isinstance(best_coverage, (int, float)) and 0 <= best_coverage <= 1):
        raise ValueError(f"best_coverage: a share in [0, 1], got {best_coverage!r}")


def _lost(why: dict[str, str], before: list[str], after: list[Segment], reason: str) -> None:
    """Say ``reason`` for each top-level class that had segments ``before`` (their classes, taken
    before a stage that may rename them) and has none ``after``."""
    kept = {s.class_path for s in after}
    for name in set(before) - kept:
        if "/" not in name:
            why[name] = reason


def _unknown_frames(segments: list[Segment], frames: int, first_frame: int) -> int:
    """How many of a take's ``frames`` (from source frame ``first_frame``) no top-level segment covers."""
    covered = np.zeros(frames, dtype=bool)
    for s in segments:
        if "/" not in s.class_path:
            covered[s.start_frame - first_frame:s.end_frame - first_frame + 1] = True
    return int((~covered).sum())


def _best_reason(result: Recognition, whole: str | None, least: float) -> str:
    """The rule that named a take's best class, or none (``whole``: the take's moving part judged
    whole; ``least``: best_coverage)."""
    if result.best is not None and result.best.cls == whole:
        return f"{whole}: the take's moving part, judged whole, is one {whole} (a segment has it)"
    if result.best is not None:
        return (f"{result.best.cls}: covers {result.coverage[result.best.cls]:.0%} of the moving frames, the most, "
                f"at least {least:.0%} (best_coverage)")
    if result.coverage:
        top = max(result.coverage, key=result.coverage.get)
        return (f"none: the class covering most, {top}, covers {result.coverage[top]:.0%} of the moving frames, "
                f"under {least:.0%} (best_coverage)")
    return "none: no class has a segment"


class Recognizer:
    """Finds learned classes in takes, estimator-style: options in ``__init__`` (only stored),
    :meth:`fit` on the models, then :meth:`recognize`."""

    def __init__(self, *, min_score: float | None = None, best_coverage: float | None = None,
                 decider: str | None = None, parameters: Parameters = DEFAULT):
        """``min_score``: one limit for every class instead of the learned ones; ``best_coverage``:
        the share of the moving frames the best class must cover (the parameters' by default);
        ``parameters``: the operating point (:class:`~mocapclass.parameters.Parameters`, a store's
        :meth:`~mocapclass.store.learned.LearnedStore.parameters`); ``decider``: how found stretches
        are named (one of :data:`~mocapclass.recognition.deciders.DECIDERS`; by default the one that
        names the store's own samples best, left out one at a time, or a rig at a time where they
        come from several: :func:`~mocapclass.recognition.stretches.sample_groups`)."""
        self.min_score = min_score
        self.best_coverage = best_coverage
        self.decider = decider
        self.parameters = parameters

    def get_params(self) -> dict:
        return {"min_score": self.min_score, "best_coverage": self.best_coverage, "decider": self.decider,
                "parameters": self.parameters}

    def fit(self, models: Mapping[str, ClassModel], background: Background | None = None,
            saved: SavedFit | None = None) -> "Recognizer":
        """Measure what recognition needs on ``models`` (class name ->
        :class:`~mocapclass.recognition.model.ClassModel`: a store's
        :meth:`~mocapclass.store.learned.LearnedStore.load`, a learner's ``models_``) and
        ``background`` (motion that is none of them, which calibrates the limits and competes as
        one more class: :func:`~mocapclass.store.learned.shipped_background`), or take it from
        ``saved`` (a store's :meth:`~mocapclass.store.learned.LearnedStore.saved_fit`) where that is
        the fit of the same models, background, options, package version and
        :data:`~mocapclass.recognition.fitting.FIT_FORMAT`; anything else saved is refused and the
        fit measured again (:attr:`remeasured_` says so). Returns ``self``."""
        if not isinstance(models, Mapping) or not all(isinstance(m, ClassModel) for m in models.values()):
            raise TypeError(f"models: a dict of class name -> ClassModel (a learner's models_), got {type(models).__name__}")
        if not models:
            raise ValueError("models: no learned classes to recognize")
        if background is not None and not isinstance(background, Background):
            raise TypeError(f"background: a Background or None, got {type(background).__name__}")
        check_options(self.min_score, self.best_coverage)
        if not isinstance(self.parameters, Parameters):
            raise TypeError(f"parameters: a Parameters, got {type(self.parameters).__name__}")
        if self.decider is not None and self.decider not in DECIDERS:
            raise ValueError(f"decider: one of {', '.join(DECIDERS)} or None (chosen by leave-one-out), got {self.decider!r}")
        if saved is not None and not isinstance(saved, SavedFit):
            raise TypeError(f"saved: a SavedFit (a store's saved_fit()) or None, got {type(saved).__name__}")
        p = self.parameters
        self.parameters_ = p if self.best_coverage is None else p.with_(best_coverage=float(self.best_coverage))
        background = background or Background()
        self.models_ = dict(models)
        self.references_ = {name: ReferenceSet(references(m) or [(m.key_poses, m.times_s)])
                            for name, m in models.items()}
        self.parts_ = {name: class_parts(m) for name, m in models.items()}
        self.stepping_ = {name for name, m in models.items() if m.cyclic and stepping(m.exemplars, p.stepping_rate)}
        self.flying_ = {name for name, m in models.items() if flying(m.exemplars)}
        self.grounded_s_ = {name: max(p.gap_s, grounded_s(models[name].exemplars)) / min((1.0, *p.tempo_factors))
                            for name in self.flying_}
        slowest, fastest = min((1.0, *p.tempo_factors)), max((1.0, *p.tempo_factors))
        self.held_s_ = {name: (hold / slowest, shortest / fastest, np.inf if m.cyclic else longest / slowest)
                        for name, m in models.items() for hold, shortest, longest in [held_s(m.exemplars, p.standing_speed)]}
        key = fit_key(self.models_, background, self.min_score, self.parameters_)
        self.fitted_: Fitted | None = None
        if saved is not None and saved.key == key:
            try:
                self.fitted_ = fitting.restore(self, background, saved.arrays)
            except (KeyError, ValueError, IndexError):  # not what Fitted.arrays writes: measured again
                self.fitted_ = None
        self.remeasured_ = self.fitted_ is None and saved is not None and saved.arrays is not None
        if self.fitted_ is None:
            self.fitted_ = fitting.measure(self, background, key, None if saved is None else saved.rocket)
        self.base_ = self._base(models, background, saved)
        return self

    def _base(self, models, background, saved: SavedFit | None) -> "Recognizer | None":
        """The recognizer of the classes a grown store started with (``saved.base``: their fit,
        measured again where it is not this version's), where classes were added to them; else None."""
        if saved is None or saved.base is None:
            return None
        top = {name.split("/")[0] for name in models}
        if not set(saved.base_classes) < top:
            return None
        own = {name: m for name, m in models.items() if name.split("/")[0] in saved.base_classes}
        return Recognizer(**self.get_params()).fit(own, background, saved.base)  # measured again where it changed

    @property
    def limits_(self) -> dict[str, float]:
        return self.fitted_.limits

    @property
    def background_levels_(self) -> dict[str, float]:
        return self.fitted_.background_levels

    @property
    def decider_(self) -> str:
        """How found stretches are named on this store (:data:`~mocapclass.recognition.deciders.DECIDERS`)."""
        return self.fitted_.stretches.decider_

    @property
    def rocket_(self):
        """The ``rocket`` decider's fitted classifier (:class:`~mocapclass.recognition.rocket.Rocket`;
        None where the store's samples cannot measure it), what a store saves of it."""
        return self.fitted_.stretches.rocket_

    def leave_one_out(self, decider: str | None = None) -> dict[str, tuple[int, int]]:
        """Per top-level class: (samples named right, samples counted) when each of the store's
        samples is left out (with its rig's, where the store holds several) and named by
        ``decider`` (the chosen one); a sample with no other of its class left is not counted."""
        counts = self.fitted_.stretches.leave_one_out_.get(decider or self.decider_, {})
        return {name: (int(r), int(t)) for name, (r, t) in counts.items()}

    def reliability(self) -> dict | None:
        """How far the scores of this store's segments are the chance they are right, measured on
        its own samples left out as :meth:`leave_one_out` leaves them
        (:func:`~mocapclass.recognition.fitting.reliability`: the Brier score, and per score band
        the samples and those named right); None where no class has two samples."""
        return fitting.reliability(self.fitted_.validation)

    def left_out(self) -> str:
        """What :meth:`leave_one_out` left out at once: ``rig``, ``performer`` (or style, as the
        file names tell them) or ``take`` (:data:`~mocapclass.recognition.stretches.LEFT_OUT`)."""
        return self.fitted_.stretches.left_out_kind_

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
        matches = how_well(self, take, reuse)
        names = matches.names
        segments, matched_by_class = [], {}
        for parent in sorted({parent_of(n) for n in names}, key=lambda p: p.count("/") if p else -1):
            members = np.array([c for c, n in enumerate(names) if parent_of(n) == parent])
            known, matched = is_learned(self, take, matches, members)
            matched_by_class.update({names[c]: matched[m] for m, c in enumerate(members)})
            winner = which_one(self, take, matches, parent, known, matched, members)
            if parent in self.models_:  # a nested class only inside its parent's segments
                inside = np.zeros(take.frame_count, dtype=bool)
                for s in segments:
                    if s.class_path == parent:
                        inside[s.first_feature:s.last_feature + 1] = True
                winner = np.where(inside, winner, -1)
            segments += segments_of(take, winner, [names[c] for c in members], matched)
        streamed, decided = decided is not None, -1 if decided is None else decided
        # a leap's segment without its stretches on the ground longer than its samples' (a run's
        # windows reaching into the walk after it): those are judged as gaps
        found = [s.class_path for s in segments]
        segments = [piece for s in segments for piece in (
            flown(take, s, matched_by_class, int(round(self.grounded_s_[s.class_path] * take.rate_hz)))
            if s.class_path in self.flying_ and s.end_frame > decided else [s])]
        # a segment is its class's only where the class's own samples match somewhere in it: the
        # discriminant chooses among all classes, also where only another one matches
        why = {}
        for name in (n for n in names if "/" not in n):
            best, limit = float(matched_by_class[name].max(initial=0.0)), self.limits_[name]
            why[name] = (f"no window reached its limit (best {best:.2f}, limit {limit:.2f}: too far from its samples, "
                         "or nearer the background of ordinary motion)" if best < limit else
                         f"its windows reach its limit (best {best:.2f}, limit {limit:.2f}), but the discriminant "
                         "named another class there")
        _lost(why, found, segments, "its stretches stay on the ground longer than its samples ever do (no flight "
                                    "where a leap's is due)")
        found = [s.class_path for s in segments]
        segments = [s for s in segments if s.score > 0]
        _lost(why, found, segments, "the discriminant named it where none of its own windows reach its limit")
        found = [s.class_path for s in segments]
        segments = [s for s in segments if s.end_s - s.start_s >= self.parameters_.min_segment_s]
        _lost(why, found, segments, f"its stretches are shorter than {self.parameters_.min_segment_s:g} s (min_segment_s)")
        found = [s.class_path for s in segments]
        segments, whole = name_stretches(self, take, matches.timeline, segments, matched_by_class, decided, reuse)
        _lost(why, found, segments, "its stretches judged whole are nearer another class's samples "
                                    f"(named by the {self.decider_} decider)")
        composed = composed_segments(self, take, matches.timeline, segments, matched_by_class, decided)

        def detailed(found: list[Segment]) -> list[Segment]:
            for segment in found:
                segment.parts = self.parts_[segment.class_path]
                if segment.end_frame > decided:
                    segment.details = segment_details(take, segment, self.models_[segment.class_path].cyclic)
            return found

        def not_there(s: Segment) -> bool:
            """A gait's segment where the feet never pass each other, or a leap's (a run's) where they
            never both leave the ground; a segment decided before (a stream's) stays as it was."""
            if s.end_frame <= decided:
                return False
            return ((s.class_path in self.stepping_ and s.details.get("steps", 1) == 0)
                    or (s.class_path in self.flying_ and not airborne(take, s)))

        # each piece held to its class first (a stepless piece of a walk is none of it), then
        # touching pieces of one class joined: one motion, one segment, its steps counted whole
        found = detailed(segments)
        segments, composed = [s for s in found if not not_there(s)], [s for s in detailed(composed) if not not_there(s)]
        for stepless in (True, False):  # which of the two a class's segments failed
            _lost(why, [s.class_path for s in found
                        if (s.class_path in self.stepping_ and s.details.get("steps", 1) == 0) == stepless],
                  segments, "no step: the feet never pass each other in its stretches (its samples step)" if stepless
                  else "no flight: both feet never leave the ground in its stretches (its samples leave it)")
        # a stream's window leaves pieces a hold apart to the stream, which joins them as it decides
        # them (a chain of pieces in the window would not end while the next keeps coming)
        together = joined(segments + composed, decided)
        if not streamed:  # touching pieces first, then those a hold apart: what a stream's windows give it to join
            fps = 1.0 / take.source_frame_time_s
            moving = moving_by_part(take, self.parameters_.standing_speed,
                                    int(round(self.parameters_.min_pause_s * take.rate_hz)))
            gap = int(round(self.parameters_.gap_s * take.rate_hz))

            def still(before: Segment, after: Segment) -> bool:
                """No moving stretch between two pieces as long as a gap judged on its own (``gap_s``)."""
                between = np.where(moving[before.last_feature + 1:after.first_feature], 1, -1)
                return all(last - first + 1 < gap for _, first, last in runs(between))

            together = joined(together, decided, {name: (int(round(hold * fps)), least * fps, most * fps)
                                                  for name, (hold, least, most) in self.held_s_.items()}, still)
        together = detailed(together)
        segments, composed = [s for s in together if not s.composed], [s for s in together if s.composed]
        result = self._result(take, matches, segments, track, composed, whole)
        claimed = {s.class_path for s in result.segments}
        moving = moving_frames(take, self.parameters_.standing_speed)
        result.reasons = {n: ("the take stands still: no frame moves at standing_speed or faster" if not moving else text)
                          for n, text in why.items() if n not in claimed}
        result.best_reason = _best_reason(result, whole, self.parameters_.best_coverage)
        base = getattr(self, "base_", None)
        if base is not None and not streamed and reuse is None:  # what the store started with answers as it did
            result = self._grown(take, base.recognize(take, track=track), result, set(base.models_), moving)
        return result

    def _grown(self, take: TakeFeatures, own: Recognition, whole: Recognition, started: set[str],
               moving: float) -> Recognition:
        """The answer of a store grown from another: the classes it ``started`` with answer on
        their own (``own``) as they did, but over the frames where the whole store (``whole``)
        finds a class added to them, which that segment has (their segments cut around it)."""
        added = [s for s in whole.segments if s.class_path.split("/")[0] not in started]
        tops = [s for s in added if "/" not in s.class_path]
        if not tops:
            return replace(own, best_reason=own.best_reason + "; by the classes the store started with, on their own "
                           "(none of the classes added to them is found)")
        fps = own.fps
        kept = []
        for s in own.segments:
            pieces, first = [], s.first_feature
            for a in sorted((t for t in tops if t.last_feature >= s.first_feature and t.first_feature <= s.last_feature),
                            key=lambda t: t.first_feature):
                if a.first_feature > first:
                    pieces.append((first, a.first_feature - 1))
                first = max(first, a.last_feature + 1)
            if first <= s.last_feature:
                pieces.append((first, s.last_feature))
            for a, b in pieces:
                if (a, b) == (s.first_feature, s.last_feature):
                    kept.append(s)
                    continue
                start, end = int(take.source_frame(a)), last_source_frame(take, b)
                piece = replace(s, start_frame=start, end_frame=end, start_s=start / fps, end_s=(end + 1) / fps,
                                first_feature=a, last_feature=b)
                if piece.end_s - piece.start_s >= self.parameters_.min_segment_s:
                    kept.append(replace(piece, details=segment_details(take, piece, self.models_[s.class_path].cyclic)))
        segments = sorted(kept + added, key=lambda s: (s.start_frame, s.class_path))
        best, coverage = take_answer(segments, moving, self.parameters_.best_coverage)
        found = {s.class_path for s in segments}
        named = sorted({s.class_path for s in tops})
        return replace(own, segments=segments, best=best, coverage=coverage,
                       unknown_frames=_unknown_frames(segments, own.frames, own.first_frame),
                       limits=whole.limits, class_scores={**whole.class_scores, **own.class_scores},
                       probabilities={**whole.probabilities, **own.probabilities},
                       reasons={n: text for n, text in {**own.reasons, **whole.reasons}.items() if n not in found},
                       best_reason=_best_reason(replace(own, best=best, coverage=coverage), None,
                                                self.parameters_.best_coverage)
                       + f"; {', '.join(named)} (added to the classes the store started with) found by the whole "
                         "store, the rest as those classes answer on their own")

    def _result(self, take: TakeFeatures, matches: Matches, segments: list[Segment], track: bool,
                composed: list[Segment] = (), whole: str | None = None) -> Recognition:
        """The take's recognition: its segments, the frames none covers, and its best class
        (:func:`~mocapclass.recognition.results.take_answer`); ``composed``: segments on other parts
        during those (:func:`~mocapclass.recognition.lanes.composed`), among the segments and in the
        coverage, but not the take's best (a walk with a wave is a walk first)."""
        fps = stated_rate(take.source_frame_time_s)  # what the answer reports; the analysis kept the file's time

        def timed(s: Segment) -> Segment:
            return replace(s, start_s=s.start_frame / fps, end_s=(s.end_frame + 1) / fps)

        segments, composed = [timed(s) for s in segments], [timed(s) for s in composed]
        total_frames = take.source_frame_count
        best, coverage = take_answer(segments + list(composed), moving_frames(take, self.parameters_.standing_speed),
                                     self.parameters_.best_coverage, whole)
        scores, names, count = matches.scores, matches.names, len(matches.timeline)
        return Recognition(
            source=take.source, frames=total_frames, fps=fps, duration_s=total_frames / fps,
            segments=sorted(segments + list(composed), key=lambda s: (s.start_frame, s.class_path)) if composed else segments,
            best=best, unknown_frames=_unknown_frames(segments, total_frames, take.first_source_frame),
            probabilities=probabilities(scores, names), limits=dict(self.limits_), key_poses=matches.timeline,
            first_frame=take.first_source_frame,
            class_scores={n: float(scores[n][0].max()) if len(scores[n][0]) else 0.0 for n in names},
            score_curves={n: scores[n][0] for n in names if len(scores[n][0]) == count}, coverage=coverage,
            key_pose_track=None if take.posture is None or not track else key_pose_track(take, matches.timeline.frames))
