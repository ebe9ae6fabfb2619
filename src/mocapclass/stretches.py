"""Which class a found stretch of motion is, judged whole: its motion track aligned with every
training sample's (what makes a plain nearest neighbour strong across performers and rigs), weighed
together with the discriminant's view of the stretch.

The recognizer finds where motions start and end from key poses and windows; this module names
each stretch it found. Per class, the distance of the stretch is that of its nearest training
sample (:func:`track_distance`); the class chosen maximises the discriminant's mean log-posterior
over the stretch's windows less :data:`FUSION_WEIGHT` times the squared distance in units of the
training samples' own typical nearest distance. A stretch is a learned motion only if its distance
is within :data:`LIMIT_FACTOR` times the :data:`LIMIT_QUANTILE` of the training samples'
leave-one-out nearest same-class distances, and not beyond :data:`BACKGROUND_MARGIN` times its
distance to the nearest piece of the shipped background of other motion (the background competes
as one more class). Every training sample also counts mirrored (left for right,
:func:`~mocapclass.features.mirrored_track`): a wave learned with one hand is the same class with the
other; not those of a class that travels to one side (a walk to the left mirrored is a walk to the right).
And every sample counts done slower and faster (:data:`TEMPO_FACTORS`).
"""

from __future__ import annotations

import numpy as np

from .compare import SampleBank, posture_distances, track_distances
from .features import POSTURE_COUNT, ROOT_FEATURES, group_slices, mirrored_track
from .model import ClassModel

FUSION_WEIGHT = 10.0
LIMIT_FACTOR = 2.0
LIMIT_QUANTILE = 0.95
BACKGROUND_MARGIN = 1.15  # a class's distance may be this times the nearest background piece's
SIDEWAYS_SHARE = 0.25
TURNING_RATE = 0.3  # radians per second: a class whose samples turn one way this fast on average
TRACK_VELOCITY = slice(POSTURE_COUNT - 1, POSTURE_COUNT + 1)  # a motion track's forward and leftward speed
_YAW_RATE = group_slices()["root"].start + ROOT_FEATURES.index("yaw_rate")


def track_distance(stretch: np.ndarray, sample: np.ndarray) -> float:
    """How far a stretch's motion track is from a sample's, aligned whole; a stretch more than twice
    the sample's length is cut into pieces of the sample's length (half overlapping) and its
    distance is their mean, so a long walk is compared step by step, not warped onto one sample
    (:func:`~mocapclass.compare.track_distances`)."""
    return float(track_distances(stretch, SampleBank([sample]))[0])


def sample_distances(stretch: np.ndarray, samples: list[np.ndarray]) -> np.ndarray:
    """:func:`track_distance` of a stretch to each sample, in one pass."""
    return track_distances(stretch, SampleBank(samples))


def _one_sided(model: ClassModel) -> bool:
    """Whether a class's samples travel to one side (mean leftward speed over
    :data:`SIDEWAYS_SHARE` of their speed) or turn one way (mean turning rate at their key poses
    over :data:`TURNING_RATE`): a walk to the left, or one turning left, is not the same class
    mirrored."""
    tracks = [e.track for e in model.exemplars if e.track is not None and len(e.track)]
    velocities = np.concatenate(tracks)[:, TRACK_VELOCITY]
    speed = float(np.linalg.norm(velocities, axis=1).mean())
    sideways = speed > 0 and abs(float(velocities[:, 1].mean())) > SIDEWAYS_SHARE * speed
    turning = float(np.concatenate([e.key_poses.values[:, _YAW_RATE] for e in model.exemplars]).mean())
    return sideways or abs(turning) > TURNING_RATE


# Every sample also counts done this many times as fast (fewer frames, faster travel): a proud or sad
# walk is slower than the normal one it was learned from, a happy walk faster. Chosen on the tuning
# half of benchmarks/bench_generalize.py from (0.9, 1.1), (0.8, 1.25), (0.7, 1.4), (0.6, 1.6),
# (0.5, 2.0) and (0.7, 0.85, 1.2, 1.4).
TEMPO_FACTORS = (0.7, 1.4)


def retimed_track(track: np.ndarray, factor: float) -> np.ndarray:
    """The track of the same motion done ``factor`` times as fast: fewer frames, faster travel."""
    length = max(2, int(round(len(track) / factor)))
    at = np.linspace(0, len(track) - 1, length)
    out = np.stack([np.interp(at, np.arange(len(track)), column) for column in track.T], axis=1)
    out[:, TRACK_VELOCITY] *= factor
    return out


def background_pieces(tracks: list[np.ndarray], length: int) -> list[np.ndarray]:
    """The background's tracks cut into pieces of ``length`` frames, half overlapping."""
    out = []
    for track in tracks:
        if len(track) <= 1.5 * length:
            out.append(track)
            continue
        out += [track[s:s + length] for s in range(0, len(track) - length + 1, max(length // 2, 1))]
    return out


class StretchClassifier:
    """Names stretches by their nearest training samples and the discriminant, estimator-style."""

    def __init__(self, fusion_weight: float = FUSION_WEIGHT, limit_factor: float = LIMIT_FACTOR,
                 limit_quantile: float = LIMIT_QUANTILE, background_margin: float = BACKGROUND_MARGIN,
                 mirror: bool = True, tempos: tuple[float, ...] = TEMPO_FACTORS):
        self.fusion_weight = fusion_weight
        self.limit_factor = limit_factor
        self.limit_quantile = limit_quantile
        self.background_margin = background_margin
        self.mirror = mirror
        self.tempos = tempos

    def fit(self, models: dict[str, ClassModel], background: list[np.ndarray]) -> "StretchClassifier":
        self.classes_ = [n for n in models if any(e.track is not None and len(e.track) for e in models[n].exemplars)]
        originals = [(n, e.track) for n in self.classes_ for e in models[n].exemplars
                     if e.track is not None and len(e.track)]
        one_sided = {n for n in self.classes_ if _one_sided(models[n])}
        mirrored = [k for k, (n, _) in enumerate(originals) if self.mirror and n not in one_sided]
        self.samples_ = originals + [(originals[k][0], mirrored_track(originals[k][1])) for k in mirrored]
        origin = list(range(len(originals))) + mirrored  # the original each sample comes from
        base, base_origin = list(self.samples_), list(origin)
        for factor in self.tempos:
            self.samples_ += [(n, retimed_track(t, factor)) for n, t in base]
            origin += base_origin
        own = []  # leave-one-out: a sample's nearest other sample of its class (not its own mirror or tempo)
        for i, (name, track) in enumerate(originals):
            same = sample_distances(track, [other for j, (n, other) in enumerate(self.samples_)
                                            if origin[j] != i and n == name])
            if len(same):
                own.append(float(same.min()))
        self.limit_ = self.limit_factor * float(np.quantile(own, self.limit_quantile)) if own else np.inf
        self.scale_ = float(np.median(own)) if own else 1.0  # one body height when no class has two samples
        length = int(np.median([len(t) for _, t in self.samples_])) if self.samples_ else 1
        self.background_ = background_pieces(background, length)
        self._bank = SampleBank([sample for _, sample in self.samples_])
        return self

    def distances(self, track: np.ndarray) -> np.ndarray:
        """Distance of a stretch to each class (its nearest sample): (classes,)."""
        distance = track_distances(track, self._bank)
        nearest = {n: np.inf for n in self.classes_}
        for (name, _), d in zip(self.samples_, distance):
            nearest[name] = min(nearest[name], d)
        return np.array([nearest[n] for n in self.classes_])

    def likeliest(self, track: np.ndarray, log_posteriors: dict[str, float] | None = None) -> tuple[str, float]:
        """The most likely class of a stretch and its distance to that class."""
        distances = self.distances(track)
        score = -self.fusion_weight * (distances / self.scale_) ** 2
        if log_posteriors:
            score = score + np.array([log_posteriors.get(n, -np.inf) for n in self.classes_])
        best = int(np.argmax(score))
        return self.classes_[best], float(distances[best])

    def is_known(self, track: np.ndarray, distance: float) -> bool:
        """Whether a stretch this far from its likeliest class is a learned motion at all."""
        return distance <= self.limit_ and bool(np.all(self.background_margin * posture_distances(
            track, self.background_) >= distance))

    def decide(self, track: np.ndarray, log_posteriors: dict[str, float] | None = None) -> tuple[str | None, str, float]:
        """(the class if the stretch is a learned motion else None, the most likely class, its distance)."""
        cls, distance = self.likeliest(track, log_posteriors)
        return (cls if self.is_known(track, distance) else None), cls, distance
