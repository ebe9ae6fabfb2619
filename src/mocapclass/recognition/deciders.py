"""The ways a found stretch can be named: one class each behind one interface, registered in
:data:`DECIDERS` (their order breaks ties; the first is the default). A store chooses one by how
well each names the store's own samples, each left out with its group
(:class:`~mocapclass.recognition.stretches.StretchClassifier`); whatever names a stretch, its track
distance to the class named says whether it is a learned motion and how sure.

- ``fused``: the motion track's nearest samples (mirrored and retimed copies among them) weighed
  with the discriminant's posteriors;
- ``track``: the same nearest samples alone;
- ``plain``: the plain nearest neighbour (the floor of benchmarks/bench_baseline.py): the whole
  posture and the turning rate of the stretch against each sample's, nothing mirrored or retimed;
- ``rocket``: MiniRocket's features of the same plain track and a ridge classifier over them
  (:mod:`~mocapclass.recognition.rocket`).

A decider is fit on :class:`Samples` (what the stretch classifier made of the models) and answers
for a stretch's :class:`Evidence`: ``decision`` (per class, the likeliest highest, ties to the
first), ``predict_proba`` (the same as probabilities), ``measured`` (the distances it measures a
stretch by). ``__init__`` only stores its parameters (:meth:`Decider.get_params`); what a store
keeps of a fit is :meth:`Decider.arrays`, read back by :meth:`Decider.restore`. A new decider is
one class here and one line in :data:`DECIDERS`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parameters import DEFAULT, Parameters
from .compare import SampleBank, track_distances
from .rocket import Rocket
from .rocket import fingerprint as rocket_fingerprint


@dataclass
class Evidence:
    """What a stretch shows a decider: its track distance to each class (its nearest sample),
    its plain track (None where not made) and the discriminant's log posteriors by class;
    ``measured``, (the decider, its :meth:`Decider.measured`) once a decider measured it, so a
    stretch assessed and then named is aligned once."""

    distances: np.ndarray
    plain: np.ndarray | None = None
    log_posteriors: dict[str, float] | None = None
    measured: tuple | None = None


@dataclass
class Samples:
    """What deciders are fit on: the classes; per sample its class, its exemplar's index in it, its
    leave-one-out group, its plain track (all None where one lacks it: an older store) and, per
    class, its track distance to the nearest sample outside its group; the discriminant's
    posteriors of each exemplar fit without its group (by class, by exemplar; None: not measured);
    the fusion's unit (``scale``); whether a store's rocket classifier may be used or fitted."""

    classes: list[str]
    labels: list[str]
    indices: list[int]
    groups: list
    plain: list[np.ndarray] | None
    group_out: list[np.ndarray]
    left_out: dict[str, list[np.ndarray]] | None
    scale: float
    rocket: bool = True
    saved_rocket: Rocket | None = None


def masked(distance: np.ndarray, skip: np.ndarray, names: np.ndarray, classes: int) -> np.ndarray:
    """Per class, the nearest of its samples not in ``skip``: (classes,)."""
    out = np.full(classes, np.inf)
    keep = ~skip
    np.minimum.at(out, names[keep], distance[keep])
    return out


class Decider:
    """The interface (see the module). ``parameters``: the operating point (the fusion weight)."""

    name = ""

    def __init__(self, parameters: Parameters = DEFAULT):
        self.parameters = parameters

    def get_params(self) -> dict:
        return {"parameters": self.parameters}

    @classmethod
    def applies(cls, samples: Samples) -> bool:
        """Whether leave-one-out can measure this decider on ``samples``."""
        return True

    def uses_plain(self) -> bool:
        """Whether it reads a stretch's plain track (made only then)."""
        return False

    def fit(self, samples: Samples) -> "Decider":
        self._fit_common(samples)
        self.left_out_ = self._leave_one_out(samples)
        return self

    def restore(self, samples: Samples, counts: dict[str, list[int]], arrays: dict) -> "Decider":
        """The decider :meth:`fit` made of ``samples``, from its leave-one-out ``counts`` and
        :meth:`arrays` (not :attr:`picks_`: what a store keeps of those is measured from them)."""
        self._fit_common(samples)
        self.left_out_ = counts
        self.picks_ = None
        return self

    def _fit_common(self, samples: Samples) -> None:
        self.classes_ = list(samples.classes)
        self.scale_ = samples.scale

    def arrays(self) -> dict[str, np.ndarray]:
        return {}

    def _leave_one_out(self, samples: Samples) -> dict[str, list[int]]:
        """[samples named right, samples] per class, each sample left out with its group (one with
        no other of its class left is not counted: nothing could name it)."""
        out = {n: [0, 0] for n in self.classes_}
        self.picks_ = {}  # sample -> the class it was named, left out: what the store's reliability is measured by
        for i, (name, k) in enumerate(zip(samples.labels, samples.indices)):
            truth = self.classes_.index(name)
            if not np.isfinite(samples.group_out[i][truth]):
                continue
            self.picks_[i] = self._left_out_pick(samples, i, k)
            out[name][0] += int(self.picks_[i] == truth)
            out[name][1] += 1
        return out

    def _left_out_pick(self, samples: Samples, i: int, k: int) -> int:
        raise NotImplementedError

    def _track_score(self, distances: np.ndarray) -> np.ndarray:
        return -self.parameters.fusion_weight * (distances / self.scale_) ** 2

    def decision(self, evidence: Evidence) -> np.ndarray:
        """Per class, how likely the stretch is of it (higher likelier; ties go to the first)."""
        return self._track_score(evidence.distances)

    def decisions(self, evidences: list[Evidence]) -> list[np.ndarray]:
        """:meth:`decision` of several stretches (one pass where the decider can batch them)."""
        return [self.decision(e) for e in evidences]

    def predict_proba(self, evidence: Evidence) -> np.ndarray:
        """:meth:`decision` as probabilities over :attr:`classes_` (summing to one)."""
        score = np.asarray(self.decision(evidence), dtype=float)
        finite = np.isfinite(score)
        if not finite.any():
            return np.full(len(score), 1.0 / len(score))
        weights = np.where(finite, np.exp(np.where(finite, score, 0.0) - score[finite].max()), 0.0)
        return weights / weights.sum()

    def measured(self, evidence: Evidence) -> np.ndarray:
        """The distances this decider measures a stretch by, per class."""
        return evidence.distances

    def bank(self, evidence: Evidence):
        """The samples and the stretch's track that :meth:`measured` aligns (None: the motion track's)."""
        return None


class FusedDecider(Decider):
    name = "fused"

    def _left_out_pick(self, samples, i, k):
        name = samples.labels[i]
        posteriors = None
        if samples.left_out is not None and name in samples.left_out and k < len(samples.left_out[name]):
            posteriors = np.asarray(samples.left_out[name][k])
        return int(np.argmax(self._fused(samples.group_out[i], posteriors)))

    def _fused(self, distances, posteriors):
        score = self._track_score(distances)
        return score if posteriors is None else score + posteriors

    def decision(self, evidence):
        posteriors = None
        if evidence.log_posteriors:
            posteriors = np.array([evidence.log_posteriors.get(n, -np.inf) for n in self.classes_])
        return self._fused(evidence.distances, posteriors)


class TrackDecider(Decider):
    name = "track"

    def _left_out_pick(self, samples, i, k):
        return int(np.argmin(samples.group_out[i]))


class PlainDecider(Decider):
    name = "plain"

    @classmethod
    def applies(cls, samples):
        return samples.plain is not None

    def uses_plain(self):
        return True

    def _fit_common(self, samples):
        super()._fit_common(samples)
        self.bank_ = None
        if samples.plain is not None:
            self.bank_ = SampleBank(samples.plain)
            self.names_ = np.array([self.classes_.index(n) for n in samples.labels], dtype=int)

    def _leave_one_out(self, samples):
        groups = np.array(samples.groups, dtype=object)
        self._group_out = [masked(track_distances(plain, self.bank_), groups == groups[i], self.names_, len(self.classes_))
                           for i, plain in enumerate(samples.plain)]
        return super()._leave_one_out(samples)

    def _left_out_pick(self, samples, i, k):
        return int(np.argmin(self._group_out[i]))

    def _measures(self, evidence) -> bool:
        return evidence.plain is not None and self.bank_ is not None

    def measured(self, evidence):
        if not self._measures(evidence):
            return evidence.distances
        if evidence.measured is None or evidence.measured[0] is not self:
            evidence.measured = (self, masked(track_distances(evidence.plain, self.bank_),
                                              np.zeros(len(self.names_), dtype=bool), self.names_, len(self.classes_)))
        return evidence.measured[1]

    def decision(self, evidence):
        if not self._measures(evidence):
            return super().decision(evidence)
        return -self.measured(evidence)

    def bank(self, evidence):
        return (self.bank_, evidence.plain) if self._measures(evidence) else None


class RocketDecider(Decider):
    name = "rocket"

    @classmethod
    def applies(cls, samples):
        return (samples.rocket and samples.plain is not None and len(samples.classes) >= 2
                and any(samples.labels.count(n) >= 2 for n in samples.classes))

    def uses_plain(self):
        return True

    def fit(self, samples):
        self._fit_common(samples)
        saved = samples.saved_rocket
        if saved is not None and saved.fingerprint_ == rocket_fingerprint(samples.plain, samples.labels, samples.groups):
            self.rocket_ = saved
        else:
            self.rocket_ = Rocket().fit(samples.plain, samples.labels, samples.groups)
        self.left_out_ = {n: list(self.rocket_.leave_one_out_.get(n, [0, 0])) for n in self.classes_}
        picks = getattr(self.rocket_, "picks_", None)  # a store's classifier keeps none
        self.picks_ = None if picks is None else {i: self.classes_.index(self.rocket_.classes_[c])
                                                  for i, c in picks.items()}
        return self

    def restore(self, samples, counts, arrays):
        self._fit_common(samples)
        self.rocket_ = Rocket.from_arrays(arrays)
        self.left_out_ = counts
        self.picks_ = None
        return self

    def arrays(self):
        return self.rocket_.arrays()

    def decision(self, evidence):
        rocket = getattr(self, "rocket_", None)
        if evidence.plain is None or rocket is None:
            return super().decision(evidence)
        return self.decisions([evidence])[0]

    def decisions(self, evidences):
        rocket = getattr(self, "rocket_", None)
        if rocket is None or any(e.plain is None for e in evidences) or not evidences:
            return super().decisions(evidences)
        order = [rocket.classes_.index(n) if n in rocket.classes_ else -1 for n in self.classes_]
        scores = rocket.decisions([e.plain for e in evidences])
        return [np.array([row[k] if k >= 0 else -np.inf for k in order]) for row in scores]


# The registry: every decider by name, in the order that breaks ties (the first is the default).
DECIDERS: dict[str, type[Decider]] = {d.name: d for d in (FusedDecider, TrackDecider, PlainDecider, RocketDecider)}
