"""What recognition answers, as every writer (text, JSON, MPEG-7, labels, timeline, catalog, report)
names it: a take's :class:`Recognition`, its :class:`Segment` s and :class:`Best` class, and a
batch's :class:`TakeResult`. Plain data: nothing here computes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..body.keyposes import KeyPoses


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
    composed: bool = False  # found on the other lane's parts during another segment (walking while waving)
    why: str = ""  # how it was named (recognize -v): by its stretch judged whole, or by its windows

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
    reasons: dict[str, str] = field(default_factory=dict)  # per top-level class not found: the rule that decided it
    best_reason: str = ""  # the rule that named the best class, or that named none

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


@dataclass
class TakeResult:
    """One take of a batch: its recognition, or the one-line error that kept it from one."""

    spec: str
    recognition: Recognition | None
    error: str | None = None
    page: str | None = None  # what ``recognize_takes(page=)`` made of the take and its recognition

    def __iter__(self):  # spec, recognition, error = result
        return iter((self.spec, self.recognition, self.error))


def take_answer(segments: list[Segment], moving: float, best_coverage: float, whole: str | None = None
                ) -> tuple[Best | None, dict[str, float]]:
    """The take's best class and each class's coverage, the one rule for a file and a stream: the
    top-level class covering most frames (segments composed on other parts left out: a walk with a
    wave is a walk first), if it covers ``best_coverage`` of the ``moving`` frames, scored by its
    segments' scores weighted by length; coverage is each top-level class's share of the moving
    frames, composed segments counted too. ``whole``: the class of the take's moving part judged
    whole where the take is one learned motion: the best wherever a segment has it, however little
    it covers (a take of jumps with pauses and steps between is a take of jumps, as a whole-take
    classifier names it)."""
    own = [s for s in segments if "/" not in s.class_path and not s.composed]
    frames_by_class: dict[str, int] = {}
    for s in own:
        frames_by_class[s.class_path] = frames_by_class.get(s.class_path, 0) + s.frames
    coverage = {name: min(count / moving, 1.0) for name, count in frames_by_class.items()}
    for s in segments:
        if s.composed:
            coverage[s.class_path] = min(coverage.get(s.class_path, 0.0) + s.frames / moving, 1.0)
    best = None
    if frames_by_class:
        top = whole if whole in frames_by_class else max(frames_by_class, key=frames_by_class.get)
        if top == whole or frames_by_class[top] >= best_coverage * moving:
            weights = [(s.score, s.frames) for s in own if s.class_path == top]
            best = Best(top, float(sum(a * b for a, b in weights) / sum(b for _, b in weights)))
    return best, coverage
