"""Recognition while the frames arrive: a capture stream or a file still being written.

:class:`StreamRecognizer` keeps the last ``R.stream_window_s`` seconds of frames and, every
``R.stream_hop_s`` of new capture, recognizes that window with the same
:class:`~mocapclass.recognition.recognizer.Recognizer` as a finished file (one path, no second recognizer).
A frame's class is decided by the recognition in which it has just become ``R.stream_settle_s`` old
(it has that much capture after it and the rest of the window before it, as the offline decision
looks about 2 s either way); segments are the runs of decided frames. What is newer is
provisional: a class seen there first is announced as ``started`` (withdrawn if the decided
frames never take it), a segment is ``ended`` with its decided frames and score, and a moving
stretch with no class is reported once as ``unknown``. Work per frame is one recognition of the
window per hop, and memory the window, whatever the length of the stream. What the windows share
is not done again: each frame's features are computed once
(:class:`~mocapclass.body.features.FeatureStream`, in units measured again every window over all the
frames so far), the similarities of key poses already seen are kept
(:class:`~mocapclass.recognition.windows.Reuse`), and segments already decided are not named again.

When the whole stream still fits in the window at its end (a take shorter than ``R.stream_window_s``),
the final segments are the offline recognition of it, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parameters import REPRESENTATION as R
from ..body.canonical import map_joints
from ..errors import MocapFormatError
from ..body.layout import FEATURE_RATE_HZ, TakeFeatures, activity
from ..body.features import FeatureStream, extract_features
from ..recognition.recognizer import Recognizer
from ..recognition.results import Recognition, Segment, take_answer
from ..recognition.segments import across_a_hold, moving_by_part
from ..recognition.windows import Reuse
from ..body.scene import Motion, Scene, Skeleton, stated_rate



@dataclass(frozen=True)
class StreamEvent:
    """One thing that happened in the stream: ``kind`` is ``started`` (a segment of ``cls`` from
    ``frame``), ``ended`` (the segment of ``cls`` from ``start_frame`` to ``frame``, with its
    ``score``) or ``unknown`` (moving from ``frame`` with no learned class). ``at_frame`` is the
    newest frame received when it was known."""

    kind: str
    frame: int
    time_s: float
    at_frame: int
    cls: str | None = None
    score: float | None = None
    start_frame: int | None = None

    def record(self) -> dict:
        """The event as a JSON object (``mocapclass listen`` prints one a line)."""
        out = {"event": self.kind, "frame": self.frame, "time_s": round(self.time_s, 6), "at_frame": self.at_frame}
        if self.cls is not None:
            out["class"] = self.cls
        if self.start_frame is not None:
            out["start_frame"] = self.start_frame
        if self.score is not None:
            out["score"] = round(self.score, 6)
        return out


class StreamRecognizer:
    """Recognize frames of one skeleton as they arrive: :meth:`push` returns the events they cause,
    :meth:`close` ends the stream and :meth:`result` gives its segments as ``recognize`` would."""

    def __init__(self, recognizer: Recognizer, skeleton: Skeleton, frame_time_s: float, *, source: str = "stream",
                 window_s: float = R.stream_window_s, hop_s: float = R.stream_hop_s, settle_s: float = R.stream_settle_s):
        if not isinstance(recognizer, Recognizer):
            raise TypeError(f"recognizer: a Recognizer (a Classifier's .recognizer), got {type(recognizer).__name__}")
        if not isinstance(skeleton, Skeleton):
            raise TypeError(f"skeleton: a Skeleton (a BVH header's), got {type(skeleton).__name__}")
        if not (isinstance(frame_time_s, (int, float)) and 0 < frame_time_s <= 1):
            raise ValueError(f"frame_time_s: seconds per frame in (0, 1], got {frame_time_s!r}")
        for name, value in (("window_s", window_s), ("hop_s", hop_s), ("settle_s", settle_s)):
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"{name}: seconds > 0, got {value!r}")
        if not settle_s + hop_s < window_s:
            raise ValueError(f"window_s ({window_s}) must be longer than settle_s + hop_s ({settle_s + hop_s})")
        self.recognizer, self.skeleton, self.frame_time_s, self.source = recognizer, skeleton, float(frame_time_s), source
        self._stated_fps = stated_rate(self.frame_time_s)  # what events' seconds are reported at
        fps = 1.0 / self.frame_time_s
        self.window_s = float(window_s)
        self._window = max(int(round(window_s * fps)), 2)
        self._window_features = int(round(window_s * FEATURE_RATE_HZ))
        self._hop = max(int(round(hop_s * fps)), 1)
        self._settle = int(round(settle_s * fps))
        self._first_frames = max(int(round(R.stream_first_s * fps)), 2)
        self._buffer = np.zeros((2 * self._window, skeleton.channel_count))  # pushed a hop at most at a time
        self._size = 0
        self._first = 0  # the stream's frame number of _values[0]
        self._count = 0  # frames received
        self._last_run = 0  # _count at the last recognition
        self._features: FeatureStream | None = None  # from the first recognition on (its joints found then)
        self._reuse = Reuse(self._window_features)  # what the recognitions of the windows share
        self._pending: tuple[str, int] | None = None  # (class, start) of the segment under way at the settled line
        self._announced: str | None = None  # the class last announced as started
        self._announced_span = (0, -1)  # the stream frames of its segment, as the last window gave them
        self._done: list[Segment] = []
        self._last_end = -1  # the last frame of the last ended segment
        self._unknown_reported = False
        self._class_scores: dict[str, float] = {}
        self._moving = 0.0  # moving frames of the settled part
        self._feature_step = max(1.0, FEATURE_RATE_HZ ** -1 / self.frame_time_s)  # stream frames per feature frame
        self._settled = 0  # frames before this are final
        self._whole: Recognition | None = None
        self._last_window: TakeFeatures | None = None  # the features of the last window recognized
        self._part_moving: np.ndarray | None = None  # its stream frames where some body part moves, once asked
        self.closed = False

    @property
    def frames_received(self) -> int:
        return self._count

    # --- frames in -------------------------------------------------------------------------------
    def push(self, frames) -> list[StreamEvent]:
        """Take new frames (F, channels) (or one frame) and return the events they cause."""
        if self.closed:
            raise ValueError("the stream is closed")
        frames = np.asarray(frames, dtype=float)
        if frames.ndim == 1:
            frames = frames[None]
        if frames.ndim != 2 or frames.shape[1] != self.skeleton.channel_count:
            raise ValueError(f"frames: rows of {self.skeleton.channel_count} values (the skeleton's channels), "
                             f"got shape {frames.shape}")
        events = []
        for part in np.array_split(frames, max(1, -(-len(frames) // self._hop))):  # a recognition per hop
            self._append(part)
            if self._count >= self._first_frames and self._count - self._last_run >= self._hop:
                events += self._step()
        return events

    def _append(self, frames: np.ndarray) -> None:
        """Frames into the buffer of two windows; when it is full, its last window moves to the
        front (one copy per window of frames)."""
        if self._size + len(frames) > len(self._buffer):
            drop = self._size - self._window
            self._buffer[:self._window] = self._buffer[drop:self._size]
            self._size, self._first = self._window, self._first + drop
        self._buffer[self._size:self._size + len(frames)] = frames
        self._size += len(frames)
        self._count += len(frames)
        if self._features is not None:
            self._features.push(frames)

    @property
    def _values(self) -> np.ndarray:
        """The frames kept: at least the last window's."""
        return self._buffer[:self._size]

    # --- one recognition of the window -----------------------------------------------------------
    def _recognize(self, whole: bool = False) -> tuple[Recognition, np.ndarray] | None:
        """The last window recognized (its frames numbered as the stream's; ``whole``: all the
        frames received, measured as one take, when they are all kept), and the stream frames where
        a feature frame is moving; None while the frames cannot be measured (no motion yet)."""
        scene = Scene(self.skeleton, Motion(self.frame_time_s, self._values), self.source)
        try:
            if self._features is None:  # the joints found from the first frames
                stream = FeatureStream(self.skeleton, map_joints(scene), self.frame_time_s, keep_s=self.window_s,
                                       calibrate_s=self.window_s, source=self.source)
                stream.push(self._values)  # all of them so far: the first recognition comes within a window
                self._features = stream
            stream = self._features
            first = max(stream.kept, stream.count - self._window_features)
            features = extract_features(scene, stream.mapping) if whole else stream.take(first)
        except MocapFormatError:
            return None
        if whole:  # the offline answer: every segment named, decided already or not
            result = self.recognizer.recognize(features, track=False)
        else:
            self._reuse.next_window(first, stream.final, stream.calibration)
            result = self.recognizer.recognize(features, track=False, decided=self._last_end, reuse=self._reuse)
        moving = np.flatnonzero(activity(features.values) >= self.recognizer.parameters_.standing_speed)
        self._last_window, self._part_moving = features, None  # measured when a join asks (_still_between)
        for name, score in result.class_scores.items():
            self._class_scores[name] = max(self._class_scores.get(name, 0.0), score)
        return result, np.asarray(features.source_frame(moving))

    def _step(self) -> list[StreamEvent]:
        self._last_run = self._count
        recognized = self._recognize()
        return [] if recognized is None else self._follow(*recognized, final=False)

    def _follow(self, result: Recognition, moving: np.ndarray, final: bool) -> list[StreamEvent]:
        """Events from one recognition of the window. A segment whose end has settled is decided
        as this recognition gives it (class, start, end, score: named with all of it in view);
        one that began before the window began keeps the start it had in the recognition before;
        a class newly seen reaching into the provisional newest part is announced as started."""
        now = self._count - 1
        settled = now + 1 if final else max(self._settled, now - self._settle + 1)
        window_start = result.first_frame
        truncated = window_start + int(round(self.recognizer.parameters_.min_segment_s / self.frame_time_s))
        top = sorted((s for s in result.segments if "/" not in s.class_path), key=lambda s: s.start_frame)
        events, pending = [], None
        for s in top:
            if s.end_frame <= self._last_end:
                continue  # decided already
            start = max(s.start_frame, self._last_end + 1)
            if s.start_frame <= truncated and self._pending is not None and self._pending[0] == s.class_path:
                start = max(self._pending[1], self._last_end + 1)  # it began before this window
            if s.end_frame >= settled:
                if pending is None and start < settled:
                    pending = (s.class_path, start)
                continue
            events += self._unclaimed(moving, start, now)
            if self._announced != s.class_path:
                events += self._withdraw(start, now) + self._announce(s.class_path, start, now)
            events += self._decide(s.class_path, start, s.end_frame, s.score, now)
        self._pending = pending
        if final:
            events += self._unclaimed(moving, settled, now)
            events += self._withdraw(settled, now)
        newly = moving[(moving >= self._settled) & (moving < settled)]
        self._moving += len(newly) * self._feature_step
        self._settled = settled
        live = [s for s in top if s.end_frame >= settled and s.end_frame > self._last_end]
        newest = live[-1] if live else None
        if not final and newest is not None and newest.class_path != self._announced:
            events += self._withdraw(settled, now)
            events += self._announce(newest.class_path, max(newest.start_frame, self._last_end + 1), now, newest.end_frame)
        elif not final and newest is not None and newest.start_frame > self._announced_span[1] + 1:
            # a new segment of the class announced, after the one announced ended (that one still to be decided)
            events += self._announce(newest.class_path, newest.start_frame, now, newest.end_frame)
        elif not final and newest is not None:  # the segment announced, as this window gives it
            self._announced_span = (self._announced_span[0], newest.end_frame)
        elif not final and not live:
            events += self._withdraw(settled, now)
        if not final and not live:
            events += self._unclaimed(moving, settled, now)
        return events

    def _announce(self, cls: str, frame: int, now: int, end: int = -1) -> list[StreamEvent]:
        """``cls`` announced as started at stream frame ``frame`` (its segment, in this window, to ``end``)."""
        self._announced, self._announced_span = cls, (frame, max(end, frame))
        return [StreamEvent("started", frame, frame / self._stated_fps, now, cls=cls)]

    def _withdraw(self, frame: int, now: int) -> list[StreamEvent]:
        """The class announced, if any, taken back (its frames were not decided to be it)."""
        cls, self._announced = self._announced, None
        return [] if cls is None else [StreamEvent("withdrawn", frame, frame / self._stated_fps, now, cls=cls)]

    def _unclaimed(self, moving: np.ndarray, before: int, now: int) -> list[StreamEvent]:
        """An unknown event for moving frames since the last segment, up to ``before``, lasting
        ``R.stream_unknown_s`` (once per stretch between segments)."""
        if self._unknown_reported:
            return []
        unclaimed = moving[(moving > self._last_end) & (moving < before)]
        if not len(unclaimed) or (unclaimed[-1] - unclaimed[0]) * self.frame_time_s < R.stream_unknown_s:
            return []
        self._unknown_reported = True
        first = int(unclaimed[0])
        return [StreamEvent("unknown", first, first / self._stated_fps, now)]

    def _decide(self, cls: str, start: int, end: int, score: float, now: int) -> list[StreamEvent]:
        """A segment decided: kept (unless a sliver), ended. One that continues the segment ended
        last (its class, from the frame after it, or across a hold as a file's recognition joins
        two pieces, :func:`~mocapclass.recognition.segments.joined`: windows that cut one motion in
        two) is that segment, longer, ended again from its start: one motion, one segment."""
        fps = 1.0 / self.frame_time_s
        self._last_end = end
        self._unknown_reported = False
        if self._announced_span[0] <= end:  # not a later segment announced already
            self._announced = None
        stated = self._stated_fps
        last = self._done[-1] if self._done else None
        hold, least, most = self.recognizer.held_s_.get(cls, (0.0, 0.0, 0.0))
        if last is not None and last.class_path == cls and (last.end_frame + 1 >= start or (
                across_a_hold(start - last.end_frame - 1, min(last.end_frame - last.start_frame, end - start) + 1,
                              end - last.start_frame, (int(round(hold * fps)), least * fps, most * fps))
                and self._still_between(last.end_frame, start))):
            length, more = last.end_frame - last.start_frame + 1, end - last.end_frame
            start, score = last.start_frame, (last.score * length + score * more) / (length + more)
            self._done.pop()
        elif (end - start + 1) / fps < self.recognizer.parameters_.min_segment_s:  # a sliver left where windows disagreed
            return []
        self._done.append(Segment(cls, start, end, start / stated, (end + 1) / stated, score, -1, -1))
        return [StreamEvent("ended", end, (end + 1) / stated, now, cls=cls, score=score, start_frame=start)]

    def _still_between(self, after: int, before: int) -> bool:
        """No stretch between stream frames ``after`` and ``before`` where some body part moves for
        ``gap_s`` or longer (what a file's recognition asks of two pieces it joins across a hold)."""
        if self._part_moving is None:
            features, p = self._last_window, self.recognizer.parameters_
            by_part = moving_by_part(features, p.standing_speed, int(round(p.min_pause_s * features.rate_hz)))
            self._part_moving = np.asarray(features.source_frame(np.flatnonzero(by_part)))
        inside = self._part_moving[(self._part_moving > after) & (self._part_moving < before)]
        if not len(inside):
            return True
        breaks = np.flatnonzero(np.diff(inside) > 1.5 * self._feature_step)
        firsts, lasts = np.r_[inside[0], inside[breaks + 1]], np.r_[inside[breaks], inside[-1]]
        return bool(np.all((lasts - firsts + self._feature_step) * self.frame_time_s < self.recognizer.parameters_.gap_s))

    # --- the end ---------------------------------------------------------------------------------
    def close(self) -> list[StreamEvent]:
        """End the stream: the last frames recognized, every segment ended."""
        if self.closed:
            return []
        self.closed = True
        if self._count < 2:
            return []
        whole = self._first == 0 and len(self._values) <= self._window  # it all fits: the offline answer
        recognized = self._recognize(whole)
        if recognized is None:
            return []
        if whole:
            self._whole = recognized[0]
        return self._follow(*recognized, final=True)

    def result(self) -> Recognition:
        """The stream's segments as ``recognize`` gives them for a file (after :meth:`close`: all)."""
        if self._whole is not None:
            return self._whole
        fps = self._stated_fps
        segments = list(self._done)
        covered = np.zeros(self._count, dtype=bool)
        for s in segments:
            if "/" not in s.class_path:
                covered[s.start_frame:s.end_frame + 1] = True
        best, coverage = take_answer(segments, max(self._moving, 1.0), self.recognizer.parameters_.best_coverage)
        return Recognition(source=self.source, frames=self._count, fps=fps, duration_s=self._count / fps,
                           segments=segments, best=best, unknown_frames=int((~covered).sum()),
                           class_scores={n: self._class_scores.get(n, 0.0) for n in self.recognizer.models_},
                           limits=dict(self.recognizer.limits_), coverage=coverage)
