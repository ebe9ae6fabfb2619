"""Segments of a take: runs of frames given to one class turned into segments in the take's own
frames, still ends unclaimed, each segment's details (speeds, steps), and the thesis's running
probabilities."""

from __future__ import annotations

import numpy as np

from ..body.layout import BODY_PARTS, TakeFeatures, activity, column, columns, keypose_part_motion, part_activity
from ..body.tracks import gait_columns
from ..kernels import filters
from ..parameters import REPRESENTATION as R
from .results import Segment


def steps_in(values: np.ndarray) -> int:
    """How many times the feet pass each other (forward) over these feature rows (or a sample's
    key poses): the steps of a gait, near-ties ignored."""
    swing = values[:, column("left_foot", "forward")] - values[:, column("right_foot", "forward")]
    signs = np.sign(swing[np.abs(swing) > 0.05])
    return int(np.count_nonzero(np.diff(signs)))


def stepping(exemplars, rate: float) -> bool:
    """Whether a class's samples step (median steps a second, counted at their key poses, at least
    ``rate``): walks and runs, side and back steps do (1-2.8 a second on the shared takes), waves,
    bows and jumps not (0); a segment of such a class with no step is none of it (a bow's sway)."""
    rates = [steps_in(e.key_poses.values) / max(float(e.key_poses.times_s[-1] - e.key_poses.times_s[0]), 1e-6)
             for e in exemplars if len(e.key_poses.times_s) >= 2]
    return bool(rates) and float(np.median(rates)) >= rate


def flying(exemplars) -> bool:
    """Whether every sample of a class leaves the ground: both feet in the air at some frame, the
    motion track's flight column (:func:`~mocapclass.body.tracks.gait_columns`) above 0 (the
    shared runs and jumps do; a walk's samples, a wave's, a bow's do not all)."""
    tracks = [e.track for e in exemplars if e.track is not None and len(e.track)]
    return len(tracks) == len(exemplars) > 0 and all(float(t[:, -1].max()) > 0 for t in tracks)


def grounded_s(exemplars) -> float:
    """The longest a class's samples stay on the ground (no flight in the motion track's flight
    column, :func:`flying`'s measure), in seconds: a one-foot-contact run's 1.4 s, a jump's run-up."""
    longest = 0
    for e in exemplars:
        if e.track is not None and len(e.track):
            longest = max([longest] + [b - a + 1 for _, a, b in runs(np.where(e.track[:, -1] > 0, -1, 0))])
    return longest / R.track_rate_hz


def moving_by_part(take: TakeFeatures, standing_speed: float, pause: int) -> np.ndarray:
    """Per feature frame, whether some body part moves at ``standing_speed`` or more, pauses under
    ``pause`` frames bridged: a gesture moves its arms, its body hardly at all."""
    return filters.uniform((part_activity(take.values).max(axis=1) >= standing_speed).astype(float), pause) > 0


def held_s(exemplars, standing_speed: float) -> tuple[float, float, float]:
    """How a class's samples hold still and how long they last, in seconds, from their first to
    their last key pose where some body part moves at ``standing_speed`` or more (a gesture moves its
    arms, its body hardly at all): the longest they go between two key poses there (a bow's or a
    guide's hold at the top: up to 2.2 s; a walk's steps: under 0.5 s), their shortest such part
    and their longest."""
    hold, spans = 0.0, []
    for e in exemplars:
        times = e.key_poses.times_s
        moving = np.flatnonzero(keypose_part_motion(e.key_poses.values, times).max(axis=1) >= standing_speed)
        if len(moving) > 1:
            times = times[moving[0]:moving[-1] + 1]
            hold = max(hold, float(np.diff(times).max()))
            spans.append(float(times[-1] - times[0]))
    return (hold, min(spans), max(spans)) if spans else (0.0, 0.0, 0.0)


def airborne(take: TakeFeatures, segment: Segment) -> bool:
    """Whether both feet leave the ground somewhere in the segment (:func:`flying`'s measure)."""
    return float(gait_columns(take, segment.first_feature, segment.last_feature)[:, 1].max()) > 0


def across_a_hold(gap: int, shorter: int, span: int, held: tuple[int, float, float]) -> bool:
    """Whether two pieces of one class ``gap`` frames apart, the shorter ``shorter`` frames long and
    ``span`` frames from the first's start to the second's end, may be one motion across a hold
    (``held``: the class's most frames apart, fewest frames of a whole motion, most; see :func:`joined`)."""
    hold, least, most = held
    return gap <= hold and shorter < least and span < most


def joined(segments: list[Segment], decided: int = -1, held: dict[str, tuple[int, float, float]] | None = None,
           still=lambda before, after: True) -> list[Segment]:
    """Touching segments of one class as one: a stretch renamed to its neighbour's class, a bow
    found in three pieces, a walk's first steps apart from the rest. Per class, segments each
    starting by the frame after the one before ends become one over them all, scored by their
    scores weighted by length (a cyclic class's steps are counted over the whole, in
    :func:`segment_details`; a segment composed on a lane joins one of the class's own as its own); a
    segment ending at source frame ``decided`` or before is left as it was (a stream decided it).
    ``held``: per class, (the most source frames apart two of its segments may be and still be
    one, the fewest frames a whole motion of it lasts, the most): where one of the two is shorter
    than a whole motion, no segment of another class lies between, ``still(before, after)`` says the
    body holds between them and the one is no longer than the most (its samples' longest hold and
    their moving parts, :func:`held_s`: a bow's pause at the bottom that no window claims; not three
    bows in a row, two jumps with a pause between, nor a kick between two waves). The order kept:
    by start frame, then class."""
    held = held or {}
    out: list[Segment] = []
    last: dict[str, Segment] = {}  # per class, the segment the next may join
    ends: dict[str, int] = {}  # per class, the last frame of its segments so far (not a lane's)
    for s in sorted(segments, key=lambda s: (s.start_frame, s.class_path)):
        before = last.get(s.class_path)
        between = max((e for c, e in ends.items() if c != s.class_path), default=-1)
        if before is not None and before.end_frame > decided and (s.start_frame <= before.end_frame + 1 or (
                s.class_path in held and between < before.end_frame
                and across_a_hold(s.start_frame - before.end_frame - 1, min(before.frames, s.frames),
                                  s.end_frame - before.start_frame, held[s.class_path]) and still(before, s))):
            weight = before.frames + s.frames
            before.score = round((before.score * before.frames + s.score * s.frames) / weight, 9)
            before.composed = before.composed and s.composed  # a lane's piece beside the class's own is its own
            if s.end_frame > before.end_frame:
                before.end_frame, before.end_s, before.last_feature = s.end_frame, s.end_s, s.last_feature
            if not s.composed and "/" not in s.class_path:
                ends[s.class_path] = max(ends.get(s.class_path, -1), before.end_frame)
            continue
        out.append(s)
        last[s.class_path] = s
        if not s.composed and "/" not in s.class_path:
            ends[s.class_path] = max(ends.get(s.class_path, -1), s.end_frame)
    return out


def flown(take: TakeFeatures, found: Segment, matched: dict[str, np.ndarray], still: int) -> list[Segment]:
    """A segment of a class that always leaves the ground (:func:`flying`) without its stretches
    of ``still`` feature frames or more where the feet never both leave it (longer than the class's
    samples stay down, :func:`grounded_s`: a run's windows that reach into the walk after it): the
    pieces that fly, each a segment of the class; the stretches left are for the naming of gaps to
    judge."""
    flight = gait_columns(take, found.first_feature, found.last_feature)[:, 1] > 0
    grounded = [(a, b) for _, a, b in runs(np.where(flight, -1, 0)) if b - a + 1 >= still]
    if not grounded:
        return [found]
    out, first = [], 0
    for a, b in grounded + [(len(flight), len(flight))]:
        if a > first:
            out.append(segment(take, found.class_path, found.first_feature + first, found.first_feature + a - 1, matched))
        first = b + 1
    return out


def segment_details(take: TakeFeatures, segment: Segment, cyclic: bool) -> dict[str, float]:
    """Speed over ground, how fast each body part moves (leg lengths per second), steps if cyclic."""
    values = take.values[segment.first_feature:segment.last_feature + 1]
    details = {"speed_leg_lengths_per_s": float(np.linalg.norm(
        values[:, columns("root", "velocity_forward", "velocity_left")], axis=1).mean())}
    for part, speed in zip(BODY_PARTS, part_activity(values).mean(axis=0)):
        details[f"{part}_speed_leg_lengths_per_s"] = float(speed)
    if cyclic:
        details["steps"] = steps_in(values)
    return details


def moving_frames(take: TakeFeatures, standing_speed: float) -> float:
    """How many of the take's frames are not standing still (at least one), in source frames."""
    moving = float(np.mean(activity(take.values) >= standing_speed)) if take.frame_count else 0.0
    return max(moving * take.source_frame_count, 1.0)


def last_source_frame(take: TakeFeatures, last: int) -> int:
    """The last source frame (inclusive) of a stretch ending at feature frame ``last``."""
    if last == take.frame_count - 1:
        return take.first_source_frame + take.source_frame_count - 1
    return int(take.source_frame(last + 1)) - 1


def runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """(label, first, last) of every run of one label >= 0."""
    edges = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [len(labels) - 1]])
    return [(int(labels[a]), int(a), int(b)) for a, b in zip(starts, ends) if len(labels) and labels[a] >= 0]


def trim_still_ends(winner: np.ndarray, motion: np.ndarray, pause: int, still_share: float) -> np.ndarray:
    """Unclaim still frames at the ends of every run of one class, and still stretches of at least
    ``pause`` frames inside it: standing before, after or between motions is not part of them (the
    training samples' still ends were trimmed too, see :func:`~mocapclass.recognition.model.trim_still`). Still is
    relative to the run itself: below
    ``still_share`` of its brisk frames' joint speed (a wave moves less than a run, and standing
    fidgets)."""
    winner = winner.copy()
    for label, first, last in runs(winner):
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


def segment(take: TakeFeatures, cls: str, first: int, last: int, matched: dict[str, np.ndarray]) -> Segment:
    """A segment of ``cls`` over feature frames ``first..last``, scored by its best windows there."""
    fps = 1.0 / take.source_frame_time_s
    start_frame, end_frame = int(take.source_frame(first)), last_source_frame(take, last)
    score = float(matched[cls][first:last + 1].mean()) if cls in matched else 0.0
    return Segment(cls, start_frame, end_frame, start_frame / fps, (end_frame + 1) / fps, score, first, last)


def segments_of(take, winner, names, matched) -> list[Segment]:
    """Runs of feature frames with the same winning class, as segments in the take's frames."""
    out = []
    fps = 1.0 / take.source_frame_time_s
    for label, first, last in runs(winner):
        start_frame, end_frame = int(take.source_frame(first)), last_source_frame(take, last)
        out.append(Segment(names[label], start_frame, end_frame, float(start_frame / fps),
                           float((end_frame + 1) / fps), float(matched[label, first:last + 1].mean()),
                           first, last))
    return out


def probabilities(scores, names) -> dict[str, float]:
    """The thesis's per-class probability: all equal at first, then each window multiplies it by
    the class's score there, so better-matching classes gain as the take goes on."""
    length = min(len(scores[n][0]) for n in names)
    logs = np.log(0.05 + np.stack([scores[n][0][:length] for n in names])).sum(axis=1)  # the product, as logs
    probability = np.exp(logs - logs.max())
    return {n: float(p) for n, p in zip(names, probability / probability.sum())}
