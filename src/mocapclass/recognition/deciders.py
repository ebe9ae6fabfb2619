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
    members: dict | None = None  # the deciders fit before this one (what ``combined`` weighs together)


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
        """The decider :meth:`fit` made of ``samples``, from its leave-one-out ``counts`` and :meth:`arrays`."""
        self._fit_common(samples)
        self.left_out_ = counts
        self.left_out_scores_ = None  # measured only by a fit
        return self

    def _fit_common(self, samples: Samples) -> None:
        self.classes_ = list(samples.classes)
        self.scale_ = samples.scale

    def arrays(self) -> dict[str, np.ndarray]:
        return {}

    def _leave_one_out(self, samples: Samples) -> dict[str, list[int]]:
        """[samples named right, samples] per class, each sample left out with its group (one with
        no other of its class left is not counted: nothing could name it); each counted sample's
        :meth:`decision` so left out is kept in ``left_out_scores_`` (samples, classes; NaN rows
        for those not counted)."""
        out = {n: [0, 0] for n in self.classes_}
        self.left_out_scores_ = np.full((len(samples.labels), len(self.classes_)), np.nan)
        for i, (name, k) in enumerate(zip(samples.labels, samples.indices)):
            truth = self.classes_.index(name)
            if not np.isfinite(samples.group_out[i][truth]):
                continue
            scores = self.left_out_scores_[i] = self._left_out_decision(samples, i, k)
            out[name][0] += int(int(np.argmax(scores)) == truth)
            out[name][1] += 1
        return out

    def _left_out_decision(self, samples: Samples, i: int, k: int) -> np.ndarray:
        """Sample ``i``'s :meth:`decision` with its group left out."""
        raise NotImplementedError

    def _track_score(self, distances: np.ndarray) -> np.ndarray:
        return -self.parameters.fusion_weight * (distances / self.scale_) ** 2

    def decision(self, evidence: Evidence) -> np.ndarray:
        """Per class, how likely the stretch is of it (higher likelier; ties go to the first)."""
        return self._track_score(evidence.distances)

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

    def _left_out_decision(self, samples, i, k):
        name = samples.labels[i]
        posteriors = None
        if samples.left_out is not None and name in samples.left_out and k < len(samples.left_out[name]):
            posteriors = np.asarray(samples.left_out[name][k])
        return self._fused(samples.group_out[i], posteriors)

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

    def _left_out_decision(self, samples, i, k):
        return self._track_score(samples.group_out[i])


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

    def _left_out_decision(self, samples, i, k):
        return -self._group_out[i]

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
        scores = getattr(self.rocket_, "left_out_", None)  # by the rocket's classes: the decider's order
        self.left_out_scores_ = None if scores is None else np.column_stack(
            [scores[:, self.rocket_.classes_.index(n)] if n in self.rocket_.classes_ else np.full(len(scores), -np.inf)
             for n in self.classes_])
        return self

    def restore(self, samples, counts, arrays):
        self._fit_common(samples)
        self.rocket_ = Rocket.from_arrays(arrays)
        self.left_out_ = counts
        self.left_out_scores_ = None
        return self

    def arrays(self):
        return self.rocket_.arrays()

    def decision(self, evidence):
        rocket = getattr(self, "rocket_", None)
        if evidence.plain is None or rocket is None:
            return super().decision(evidence)
        scores = dict(zip(rocket.classes_, rocket.decision(evidence.plain)))
        return np.array([scores.get(n, -np.inf) for n in self.classes_])


def _probabilities(scores: np.ndarray) -> np.ndarray:
    """Softmax over the last axis, -inf scores given nothing (a row of only -inf: uniform)."""
    scores = np.asarray(scores, dtype=float)
    top = np.max(np.where(np.isfinite(scores), scores, -np.inf), axis=-1, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    weights = np.where(np.isfinite(scores), np.exp(np.where(np.isfinite(scores), scores, 0.0) - top), 0.0)
    total = weights.sum(axis=-1, keepdims=True)
    return np.where(total > 0, weights / np.where(total > 0, total, 1.0), 1.0 / scores.shape[-1])


def temperature(scores: np.ndarray, truth: np.ndarray) -> float:
    """The temperature T that makes softmax(scores / T) likeliest for the samples' own classes
    (``truth``, indices), on a grid around the scores' own spread: a decider's scores made
    probabilities (leave-one-out scores, so the calibration is of samples it did not see)."""
    finite = np.where(np.isfinite(scores), scores, np.nan)
    spread = np.nanmax(finite, axis=1) - np.nanmin(finite, axis=1)
    spread = spread[np.isfinite(spread) & (spread > 0)]
    unit = float(np.median(spread)) if len(spread) else 1.0
    grid = unit * 2.0 ** np.arange(-8.0, 4.5, 0.5)
    rows = np.arange(len(truth))
    losses = [-np.mean(np.log(np.maximum(_probabilities(scores / t)[rows, truth], 1e-9))) for t in grid]
    return float(grid[int(np.argmin(losses))])


class CombinedDecider(Decider):
    """The other deciders weighed together, not one picked (HIVE-COTE 2's CAWPE): each member's
    scores made probabilities by its :func:`temperature` on its leave-one-out scores, the
    probabilities summed with weights of its leave-one-out accuracy to the ``power``-th."""

    name = "combined"
    power = 4

    @classmethod
    def applies(cls, samples):
        return samples.members is not None and sum(
            getattr(m, "left_out_scores_", None) is not None for m in samples.members.values()) >= 2

    def uses_plain(self):
        return any(m.uses_plain() for m in self.members_.values())

    def fit(self, samples):
        self._fit_common(samples)
        self.members_ = {n: m for n, m in samples.members.items() if getattr(m, "left_out_scores_", None) is not None}
        truth = np.array([self.classes_.index(n) for n in samples.labels])
        self.temperatures_, self.weights_ = {}, {}
        for name, member in self.members_.items():
            counted = ~np.all(np.isnan(member.left_out_scores_), axis=1)
            right = sum(r for r, _ in member.left_out_.values())
            total = sum(t for _, t in member.left_out_.values())
            self.temperatures_[name] = temperature(member.left_out_scores_[counted], truth[counted]) if counted.any() else 1.0
            self.weights_[name] = (right / total) ** self.power if total else 0.0
        self.left_out_scores_ = np.full((len(truth), len(self.classes_)), np.nan)
        self.left_out_ = {n: [0, 0] for n in self.classes_}
        for i, name in enumerate(samples.labels):
            rows = {m: member.left_out_scores_[i] for m, member in self.members_.items()
                    if not np.all(np.isnan(member.left_out_scores_[i]))}
            if not rows:
                continue
            scores = self.left_out_scores_[i] = self._combined(rows)
            self.left_out_[name][0] += int(int(np.argmax(scores)) == truth[i])
            self.left_out_[name][1] += 1
        return self

    def _combined(self, scores: dict[str, np.ndarray]) -> np.ndarray:
        """The log of the weighed mean of the members' probabilities from their ``scores``."""
        weights = {m: self.weights_[m] for m in scores}
        total = sum(weights.values())
        if total <= 0:
            weights, total = {m: 1.0 for m in scores}, float(len(scores))
        mean = sum(w * _probabilities(scores[m] / self.temperatures_[m]) for m, w in weights.items()) / total
        with np.errstate(divide="ignore"):
            return np.log(mean)

    def decision(self, evidence):
        return self._combined({m: np.asarray(member.decision(evidence), dtype=float)
                               for m, member in self.members_.items()})

    def arrays(self):
        names = list(self.members_)
        return {"members": np.array(names), "temperatures": np.array([self.temperatures_[n] for n in names]),
                "weights": np.array([self.weights_[n] for n in names])}

    def restore(self, samples, counts, arrays):
        self._fit_common(samples)
        names = [str(n) for n in arrays["members"]]
        if not set(names) <= set(samples.members or {}):
            raise ValueError("the combined decider's members are not among the store's deciders")
        self.members_ = {n: samples.members[n] for n in names}
        self.temperatures_ = dict(zip(names, map(float, arrays["temperatures"])))
        self.weights_ = dict(zip(names, map(float, arrays["weights"])))
        self.left_out_, self.left_out_scores_ = counts, None
        return self


# The registry: every decider by name, in the order that breaks ties (the first is the default);
# ``combined`` comes after its members.
DECIDERS: dict[str, type[Decider]] = {d.name: d for d in (FusedDecider, TrackDecider, PlainDecider, RocketDecider,
                                                          CombinedDecider)}
