"""Questions 1 to 3 of recognition, over a take's windows of key poses: how well each class
matches at each key pose (:func:`how_well`), which frames a window reaching its class's limit
covers (:func:`is_learned`), and which class the discriminant finds most probable there
(:func:`which_one`).

The functions take the recognizer ``r``
(:class:`~mocapclass.recognition.recognizer.Recognizer`) as their first argument, fitted: its
``models_``, ``references_``, ``parameters_`` and ``fitted_``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body.layout import TakeFeatures, activity
from ..body.keyposes import KeyPoses, make_extractor
from ..kernels import compiled, filters, signals
from .compare import RememberedColumns, match_references
from .discriminant import Discriminant, describe_windows, log_softmax, sample_windows
from .model import ClassModel, moving_key_poses, trim_still
from .segments import trim_still_ends



def extractor_key(model: ClassModel) -> tuple:
    return model.extractor, tuple(sorted(model.extractor_params.items()))


DEFAULT_EXTRACTOR = (make_extractor("reversal").name, tuple(sorted(make_extractor("reversal").params.items())))


def trimmed_windows(kp: KeyPoses, describe_s: float, lo: int = 0, hi: int | None = None) -> np.ndarray:
    """The descriptors of the ``describe_s`` windows of key poses ``lo..hi`` (all by default), their
    still ends left out as the training samples' are
    (:func:`~mocapclass.recognition.discriminant.sample_windows`)."""
    return sample_windows(*trim_still(kp.values[lo:hi], kp.times_s[lo:hi]), describe_s)


class Reuse:
    """What the recognitions of overlapping windows of one stream share: per class, the similarity
    of the references with each key pose before feature frame ``final`` (where the stream's features
    no longer change). ``first`` is the stream's feature frame of the window's first; windows are at
    most ``window`` feature frames long."""

    def __init__(self, window: int):
        self.window, self.first, self.final = window, 0, 0
        self.columns: dict[str, RememberedColumns] = {}
        self._calibration = None
        self._assessed: dict[tuple[int, int], tuple] = {}  # by the stream's feature frames

    def next_window(self, first: int, final: int, calibration) -> None:
        """The next window starts at the stream's feature frame ``first``, its frames before
        ``final`` are final; what was kept is dropped when the ``calibration`` is not the last one."""
        if calibration is not self._calibration:
            self.columns, self._calibration, self._assessed = {}, calibration, {}
        self.first, self.final = first, final

    def assessments(self) -> dict[tuple[int, int], tuple]:
        """The stretches of this window assessed in earlier ones
        (:func:`~mocapclass.recognition.naming.assess`), by the window's feature frames."""
        return {(a - self.first, b - self.first): v for (a, b), v in self._assessed.items() if a >= self.first}

    def keep_assessments(self, assessed: dict[tuple[int, int], tuple]) -> None:
        """Keeps the window's assessed stretches whose frames are final, for the windows after it."""
        self._assessed = {(a + self.first, b + self.first): v for (a, b), v in assessed.items()
                          if b + self.first < self.final}

    def keys(self, name: str, frames: np.ndarray) -> dict:
        """The options of :func:`~mocapclass.recognition.compare.match_references` for class ``name``'s key
        poses at the window's feature ``frames``."""
        frames = frames + self.first
        remembered = self.columns.setdefault(name, RememberedColumns(2 * self.window + 2))
        return {"remembered": remembered, "keys": np.where(frames < self.final, frames, -1)}


@dataclass
class Matches:
    """Question 1's answer for one take: per class (``names``), the best window ending at each key
    pose of ``timeline`` (``end_score``) and the key pose it starts at (``end_start``); ``halfway``
    bounds the feature frames each key pose's window claims."""

    scores: dict[str, tuple[np.ndarray, np.ndarray]]
    timeline: KeyPoses
    names: list[str]
    end_score: np.ndarray
    end_start: np.ndarray
    halfway: np.ndarray


def key_poses(r, take: TakeFeatures) -> dict[tuple, KeyPoses]:
    out = {}
    for model in r.models_.values():
        key = extractor_key(model)
        if key not in out:
            out[key] = make_extractor(model.extractor, **model.extractor_params).extract(take)
    return out


def window_scores(r, take: TakeFeatures, reuse: Reuse | None = None) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict]:
    """Per class, (score, start key pose) of the best window ending at each key pose of the take."""
    found = key_poses(r, take)

    def scored(name: str) -> tuple[np.ndarray, np.ndarray]:
        model = r.models_[name]
        kp = found[extractor_key(model)]
        return match_references(r.references_[name], kp.values, kp.times_s, model.importances,
                                **({} if reuse is None else reuse.keys(name, kp.frames)))

    work = sum(len(kp) for kp in found.values()) * sum(len(ref.rows) for ref in r.references_.values() if ref.count)
    names = list(r.models_)
    return dict(zip(names, compiled.mapped(scored, names, 0 if reuse is not None else work))), found


def how_well(r, take: TakeFeatures, reuse: Reuse | None = None) -> Matches:
    """Question 1: how well does each class match here? The best window of each class ending at
    each key pose of the take's timeline, and where it starts."""
    scores, found = window_scores(r, take, reuse)
    # one key-pose timeline for the take: the first extractor's (all models share one by default)
    timeline = next(iter(found.values()))
    names = list(r.models_)
    end_score = np.zeros((len(names), len(timeline)))  # best window of each class ending at key pose k
    end_start = np.tile(np.arange(len(timeline)), (len(names), 1))
    for c, name in enumerate(names):
        kp = found[extractor_key(r.models_[name])]
        score, start = scores[name]
        on_timeline = np.searchsorted(timeline.frames, kp.frames) if kp is not timeline else np.arange(len(kp))
        end_score[c, on_timeline] = score
        end_start[c, on_timeline] = on_timeline[start]
    # the frames a window from key pose s to key pose k claims: from halfway to the key pose
    # before s to halfway to the key pose after k, so consecutive windows of a class touch
    frames = timeline.frames
    halfway = np.concatenate([[0], (frames[:-1] + frames[1:] + 1) // 2, [take.frame_count]])
    return Matches(scores, timeline, names, end_score, end_start, halfway)


def is_learned(r, take: TakeFeatures, matches: Matches, members: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Question 2: is it a learned motion at all? Frames covered by a window of one of the
    ``members`` classes reaching that class's limit; and per member, its best window score over
    each frame."""
    value = matches.end_score[members]
    limits = np.array([r.fitted_.limits[matches.names[c]] for c in members])
    return signals.cover(value, matches.end_start[members], matches.halfway, limits, take.frame_count)


def scaled_scores(models, names: list[str], matched: np.ndarray, limits: dict[str, float]) -> np.ndarray:
    """(frames, classes): each class's best window score over ``matched``'s frames (classes, frames)
    above its limit, in units of how far its own samples score above it (their median left-out
    score): comparable across classes whose limits differ."""
    at_limit = np.array([limits[n] for n in names])
    typical = np.array([np.median([e.score for e in models[n].exemplars if np.isfinite(e.score)] or [1.0])
                        for n in names])
    return (matched.T - at_limit) / np.maximum(typical - at_limit, 1e-3)


def which_one(r, take: TakeFeatures, matches: Matches, parent: str, known: np.ndarray,
              matched: np.ndarray | None = None, members: np.ndarray | None = None) -> np.ndarray:
    """Question 3: which one? Per frame, the index among ``parent``'s members of the class the
    discriminant finds most probable there, averaged over ``describe_s`` of frames (-1 for
    frames not known); still frames at the ends of each run are left out. At the top level, where
    the store calibrated them (:mod:`~mocapclass.recognition.calibration`), the discriminant's log
    posteriors at each key pose and the members' scaled window scores there (``matched``, per
    member and frame) are weighed by the calibration."""
    if parent in r.fitted_.discriminants:
        posterior = posteriors(r, r.fitted_.discriminants[parent], matches.timeline)
        calibration = r.fitted_.calibration if parent == "" else None
        if calibration is not None and matched is not None:
            names = [matches.names[c] for c in members]
            inputs = np.column_stack([posterior, scaled_scores(r.models_, names, matched[:, matches.timeline.frames],
                                                               r.fitted_.limits)])
            posterior = log_softmax(inputs @ calibration[0] + calibration[1])
        around = np.repeat(np.arange(len(matches.timeline)), np.diff(matches.halfway))  # nearest key pose
        span = max(1, int(round(r.parameters_.describe_s * take.rate_hz)))
        framewise = filters.uniform(np.exp(posterior)[around], span)
        winner = np.where(known, np.argmax(framewise, axis=1), -1)
    else:
        winner = np.where(known, 0, -1)
    p = r.parameters_
    return trim_still_ends(winner, activity(take.values), int(round(p.min_pause_s * take.rate_hz)), p.still_share)


def posteriors(r, discriminant: Discriminant, timeline: KeyPoses) -> np.ndarray:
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
    back = np.searchsorted(times, times - r.parameters_.describe_s)
    ahead = np.searchsorted(times, times + r.parameters_.describe_s, side="right") - 1
    options = np.stack([discriminant.log_posteriors(describe_windows(timeline.values, times, back, here)),
                        discriminant.log_posteriors(describe_windows(timeline.values, times, here, ahead))])
    moving = np.concatenate([[0], np.cumsum(moving_key_poses(timeline.values, times))])
    share = np.stack([(moving[here + 1] - moving[back]) / (here + 1 - back),
                      (moving[ahead + 1] - moving[here]) / (ahead + 1 - here)])
    surer = np.argmax(options.max(axis=2), axis=0)
    pick = np.where(np.abs(share[0] - share[1]) > r.parameters_.moving_lead, np.argmax(share, axis=0), surer)
    return options[pick, here]
