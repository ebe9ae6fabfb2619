"""Naming found stretches whole: each segment the windows found takes the class its stretch is
nearest (:class:`~mocapclass.recognition.stretches.StretchClassifier`, fused with the discriminant),
the take's moving part judged whole where it is one motion, and moving stretches no window found
judged too (:func:`name_stretches`).

The functions take the fitted recognizer ``r`` as their first argument."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..parameters import REPRESENTATION as R
from ..body.tracks import motion_track, moving_span, plain_track
from ..body.layout import TakeFeatures, activity
from ..body.keyposes import KeyPoses
from .discriminant import Discriminant
from .results import Segment
from .segments import airborne, last_source_frame, moving_by_part, runs
from .segments import segment as make_segment
from .stretches import agreed_score
from .windows import Reuse, trimmed_windows


NONE = "\0background"  # the background's motion, as a class of the discriminant that says unknown (is_none)


def is_none(r, timeline: KeyPoses, first: int, last: int) -> bool:
    """Whether the discriminant over the classes and the background finds the stretch's windows
    likelier the background's motion than any class's."""
    if r.fitted_.none is None:
        return False
    lo = max(int(np.searchsorted(timeline.frames, first)) - 1, 0)
    hi = int(np.searchsorted(timeline.frames, last, side="right")) + 1
    if hi - lo < 2:
        return False
    windows = trimmed_windows(timeline, r.parameters_.describe_s, lo, hi)
    mean = np.exp(r.fitted_.none.log_posteriors(windows)).mean(axis=0)
    return r.fitted_.none.classes_[int(np.argmax(mean))] == NONE


def stretch_posteriors(r, timeline: KeyPoses, first: int, last: int,
                        discriminant: Discriminant | None = None) -> dict[str, float]:
    """The top-level discriminant's (or ``discriminant``'s) mean posterior over the windows of the
    key poses of feature frames ``first..last`` and the one before and after, without still
    ones at the ends as the samples it was fit on, as logs ({} without a discriminant)."""
    discriminant = discriminant or r.fitted_.discriminants.get("")
    lo = max(int(np.searchsorted(timeline.frames, first)) - 1, 0)  # and the key pose before and after
    hi = int(np.searchsorted(timeline.frames, last, side="right")) + 1
    if discriminant is None or hi - lo < 2:
        return {}
    windows = trimmed_windows(timeline, r.parameters_.describe_s, lo, hi)
    mean = np.exp(discriminant.log_posteriors(windows)).mean(axis=0)
    return dict(zip(discriminant.classes_, np.log(mean + 1e-12).tolist()))


def name_stretches(r, take: TakeFeatures, timeline: KeyPoses, segments: list[Segment],
                    matched: dict[str, np.ndarray], decided: int = -1,
                    reuse: Reuse | None = None) -> tuple[list[Segment], str | None]:
    """Each top-level segment takes the class its stretch is nearest, judged whole
    (:class:`~mocapclass.recognition.stretches.StretchClassifier`), then the take's moving part judged
    whole where it is one motion (:func:`as_the_whole`); a take where no class reached its
    limit anywhere is judged whole over its moving part, and is one segment if that names a
    class (not when the user set ``min_score``). A segment moving in fewer than
    :data:`R.min_moving_frames` frames keeps its class (CMU 131_01's standing after the walk was
    named walk). Moving stretches between the segments are judged too (:func:`name_gaps`).
    Each segment named whole is scored by how sure the naming is and how many of the deciders
    agree (:func:`agreed`). Segments ending at source frame ``decided`` or before are left as the
    windows found them. Returns the segments and the class of the take's moving part judged whole
    where the take is one learned motion (:func:`as_the_whole`; None otherwise, and with
    ``min_score``): the take's best class wherever its segments have it. ``reuse``: a stream's, whose
    windows share the assessments of stretches they hold alike."""
    if not r.fitted_.stretches.classes_:
        return segments, None
    top = [s for s in segments if "/" not in s.class_path]
    assessed = {} if reuse is None else reuse.assessments()
    named = _named(r, take, timeline, segments, top, matched, decided, assessed)
    if reuse is not None:
        reuse.keep_assessments(assessed)
    return named


def _named(r, take, timeline, segments, top, matched, decided, assessed) -> tuple[list[Segment], str | None]:
    """:func:`name_stretches`' work, the stretches' assessments kept in ``assessed``."""
    if not top:
        if r.min_score is not None:  # the user's limit said no
            return segments, None
        first, last = moving_span(take.values)
        whole = judged(r, take, timeline, first, last, matched, assessed)
        if whole is None:
            return segments, None
        agreed(r, take, timeline, [whole], assessed, decided)
        return [whole] + segments, whole.class_path
    for segment in top:
        if segment.end_frame <= decided or not moving(take, segment):
            continue  # standing: nothing to align; the windows' class stays
        a, b = segment.first_feature, segment.last_feature
        if (a, b) not in assessed:
            assessed[a, b] = assess(r, take, a, b)
        if assessed[a, b][2].log_posteriors is None:
            distances, measured, evidence = assessed[a, b]
            assessed[a, b] = distances, measured, replace(evidence, log_posteriors=stretch_posteriors(r, timeline, a, b))
        cls, distance = r.fitted_.stretches.likeliest(None, assessed[a, b][2].log_posteriors, assessed=assessed[a, b])
        if cls != segment.class_path:
            segment.why = f"its windows said {segment.class_path}; "
            renamed(r, segment, take, cls, matched, distance)
        else:  # the stretch judged whole names it too: as sure as the surer of the two
            segment.score = max(segment.score, r.fitted_.stretches.confidence(distance, r.fitted_.limits[cls]))
    whole = as_the_whole(r, take, timeline, top, matched, decided, assessed)
    gaps = [] if r.min_score is not None else name_gaps(r, take, timeline, top, matched, decided, assessed)
    agreed(r, take, timeline, top + gaps, assessed, decided)  # (no gaps where the user's limit said no)
    return sorted(segments + gaps, key=lambda s: (s.start_frame, s.class_path)), whole if r.min_score is None else None


def moving(take: TakeFeatures, segment: Segment) -> bool:
    """Whether a segment moves in :data:`R.min_moving_frames` frames or more (else nothing to align)."""
    values = take.values[segment.first_feature:segment.last_feature + 1]
    return np.count_nonzero(activity(values) >= R.moving_speed) >= R.min_moving_frames


def agreed(r, take: TakeFeatures, timeline: KeyPoses, segments: list[Segment],
           assessed: dict[tuple[int, int], tuple], decided: int = -1) -> None:
    """Each moving segment ending after source frame ``decided`` scored
    :func:`~mocapclass.recognition.stretches.agreed_score`: its score (the surer of its windows' and
    its naming's confidence) with the share of the candidate deciders that name its stretch its
    class (``assessed``: the stretches' assessments by feature frames, where made already)."""
    stretches = r.fitted_.stretches
    scored = [s for s in segments if s.end_frame > decided and s.class_path in stretches.classes_ and moving(take, s)]
    evidences = []
    for segment in scored:
        a, b = segment.first_feature, segment.last_feature
        if (a, b) not in assessed:
            assessed[a, b] = assess(r, take, a, b)
        evidence = assessed[a, b][2]
        evidences.append(evidence if evidence.log_posteriors is not None else
                         replace(evidence, log_posteriors=stretch_posteriors(r, timeline, a, b)))
    for segment, shares in zip(scored, stretches.agreement(evidences)):
        share = shares[stretches.classes_.index(segment.class_path)]
        named = (segment.why if segment.why and not segment.why.endswith("; ") else
                 f"{segment.why}named whole by the {stretches.decider_} decider, {segment.score:.2f} sure")
        segment.why = f"{named}; {share:.0%} of the deciders name it so"
        segment.score = agreed_score(segment.score, share)


def as_the_whole(r, take: TakeFeatures, timeline: KeyPoses, top: list[Segment],
                  matched: dict[str, np.ndarray], decided: int = -1,
                  assessed: dict[tuple[int, int], tuple] | None = None) -> str | None:
    """A segment named otherwise than the take's moving part judged whole takes the whole's class
    unless it is clearly its own (its distance to the whole's class more than
    the parameters' ``merge_ratio`` times the one to its own), when the take is one motion: the
    whole as near its class as the segments are to theirs (within ``whole_ratio``). A short stretch
    of a gesture holds less of it than the whole (a bow's straightening up is like a guide's
    lowering of the arm); a walk, a run and a jump laid end to end are nearer none of the three
    whole. Standing before or after the motion keeps its class, as in :func:`name_stretches`.
    ``assessed``: the segments' :meth:`~mocapclass.recognition.stretches.StretchClassifier.assess` by
    feature frames, where known. Returns the whole's class where the take is one motion and the
    whole a learned one (within the limit, not nearer the background:
    :meth:`~mocapclass.recognition.stretches.StretchClassifier.is_known`, :func:`is_none`), else None."""
    if r.parameters_.merge_ratio <= 1.0 or not any(s.end_frame > decided for s in top):
        return None
    assessed = {} if assessed is None else assessed
    first, last = moving_span(take.values)
    names = r.fitted_.stretches.classes_

    def inside(s: Segment) -> bool:  # moving, or standing within the take's moving part (a bow's pause)
        overlap = min(s.last_feature, last) - max(s.first_feature, first) + 1
        return moving(take, s) or overlap > (s.last_feature - s.first_feature + 1) / 2

    parts = [s for s in top if s.class_path in names and inside(s)]
    if not parts:
        return None
    for s in parts:
        key = (s.first_feature, s.last_feature)
        if key not in assessed:
            assessed[key] = assess(r, take, *key)
    measured = [assessed[s.first_feature, s.last_feature][1] for s in parts]
    own = np.average([d[names.index(s.class_path)] for s, d in zip(parts, measured)],
                     weights=[s.last_feature - s.first_feature + 1 for s in parts])
    track = motion_track(take, first, last)
    plain = plain_track(take, first, last) if r.fitted_.stretches.uses_plain() else None
    if not r.fitted_.stretches.reaches(track, r.parameters_.whole_ratio * own, plain):
        return None  # several motions (below): the whole is far from every class, bounds say, unaligned
    whole_assessed = r.fitted_.stretches.assess(track, plain)
    whole, _ = r.fitted_.stretches.likeliest(None, stretch_posteriors(r, timeline, first, last),
                                         assessed=whole_assessed)
    if whole_assessed[1][names.index(whole)] > r.parameters_.whole_ratio * own:
        return None  # several motions: the whole is nearer none of them than its parts are to theirs
    for segment, d in zip(parts, measured):
        if segment.end_frame <= decided or segment.class_path == whole or flies_as_its_own(r, take, segment, whole):
            continue
        if d[names.index(whole)] <= r.parameters_.merge_ratio * d[names.index(segment.class_path)]:
            distances = assessed[segment.first_feature, segment.last_feature][0]
            was = segment.class_path
            renamed(r, segment, take, whole, matched, float(distances[names.index(whole)]))
            segment.why = (f"its stretch named {was}, but the take's moving part judged whole is one {whole} "
                           f"and the stretch is within merge_ratio ({r.parameters_.merge_ratio:g}) as near it")
    known = (r.fitted_.stretches.is_known(track, float(whole_assessed[0][names.index(whole)]))
             and not is_none(r, timeline, first, last))
    return whole if known else None


def flies_as_its_own(r, take: TakeFeatures, segment: Segment, other: str) -> bool:
    """Whether a segment leaves the ground as every sample of its class does and those of ``other``
    do not all (a run's segment in a take that is mostly walk: its flight is no walk's)."""
    return segment.class_path in r.flying_ and other not in r.flying_ and airborne(take, segment)


def name_gaps(r, take: TakeFeatures, timeline: KeyPoses, top: list[Segment],
               matched: dict[str, np.ndarray], decided: int = -1,
               assessed: dict[tuple[int, int], tuple] | None = None) -> list[Segment]:
    """Segments for the moving stretches between and around the found ones (some body part
    moving at ``standing_speed`` or more, pauses under ``min_pause_s`` bridged) that last ``gap_s``
    or more and, judged whole, are a learned motion (within the floor's limit, not nearer the
    background): where another performer's motion is too unlike the samples' key poses for a
    window to reach its limit, but aligned whole it is theirs. A gesture moves its arms slowly,
    its body hardly at all (Bandai's guides and waves: the arms' median speed 0.07-0.28, the mean
    joint's under 0.3 in every frame of a sad guide), so a stretch moves by its most moving part. ``assessed``: where the gaps' assessments are kept."""
    covered = np.zeros(take.frame_count, dtype=bool)
    for s in top:
        covered[s.first_feature:s.last_feature + 1] = True
    moving = moving_by_part(take, r.parameters_.standing_speed, int(round(r.parameters_.min_pause_s * take.rate_hz)))
    out = []
    for _, first, last in runs(np.where(moving & ~covered, 1, -1)):
        if (last - first + 1) / take.rate_hz < r.parameters_.gap_s or last_source_frame(take, last) <= decided:
            continue
        gap = judged(r, take, timeline, first, last, matched, assessed)
        if gap is not None:
            out.append(gap)
    return out


def assess(r, take: TakeFeatures, first: int, last: int, track: np.ndarray | None = None,
           posteriors: dict[str, float] | None = None):
    """:meth:`~mocapclass.recognition.stretches.StretchClassifier.assess` of feature frames ``first..last``
    (``track``: their motion track, when made already; the plain track only where it is used;
    ``posteriors``: the stretch's :func:`stretch_posteriors`, kept in its evidence where given)."""
    track = motion_track(take, first, last) if track is None else track
    plain = plain_track(take, first, last) if r.fitted_.stretches.uses_plain() else None
    distances, measured, evidence = r.fitted_.stretches.assess(track, plain)
    return distances, measured, evidence if posteriors is None else replace(evidence, log_posteriors=posteriors)


def judged(r, take: TakeFeatures, timeline: KeyPoses, first: int, last: int,
            matched: dict[str, np.ndarray], assessed: dict[tuple[int, int], tuple] | None = None) -> Segment | None:
    """A segment over feature frames ``first..last`` judged whole (no window found it), or None
    when it is no learned motion; scored by the confidence of that judgement. ``assessed``: where
    the stretch's assessment is kept, by feature frames."""
    track = motion_track(take, first, last)
    made = (assessed or {}).get((first, last))
    if made is None or made[2].log_posteriors is None:
        made = assess(r, take, first, last, track, stretch_posteriors(r, timeline, first, last))
    if assessed is not None:
        assessed[first, last] = made
    cls, _, distance = r.fitted_.stretches.decide(track, made[2].log_posteriors, assessed=made)
    if cls is None or is_none(r, timeline, first, last):
        return None
    found = make_segment(take, cls, first, last, matched)
    found.score = r.fitted_.stretches.confidence(distance, r.fitted_.limits[cls])
    return found


def renamed(r, segment: Segment, take: TakeFeatures, cls: str, matched: dict[str, np.ndarray],
             distance: float) -> None:
    """``segment`` named ``cls`` by its stretch: scored by its windows of that class or the
    stretch's confidence, whichever is higher."""
    renamed = make_segment(take, cls, segment.first_feature, segment.last_feature, matched)
    segment.class_path = cls
    segment.score = max(renamed.score, r.fitted_.stretches.confidence(distance, r.fitted_.limits[cls]))
