"""Which class a found stretch of motion is, judged whole: its motion track aligned with every
training sample's (what makes a plain nearest neighbour strong across performers and rigs), weighed
together with the discriminant's view of the stretch.

The recognizer finds where motions start and end from key poses and windows; this module names
each stretch it found. Per class, the distance of the stretch is that of its nearest training
sample (:func:`track_distance`); the class chosen maximises the discriminant's mean log-posterior
over the stretch's windows less ``fusion_weight`` times the squared distance in units of the
training samples' own typical nearest distance. A stretch is a learned motion only if its distance
is within ``limit_factor`` times the ``limit_quantile`` of the training samples'
leave-one-out nearest same-class distances, and not beyond ``background_margin`` times its
distance to the nearest piece of the shipped background of other motion (the background competes
as one more class). Every training sample also counts mirrored (left for right,
:func:`~mocapclass.body.tracks.mirrored_track`): a wave learned with one hand is the same class with the
other; not those of a class that travels to one side (a walk to the left mirrored is a walk to the right).
And every sample counts done slower and faster (``tempo_factors``). The numbers are the operating
point's (:class:`~mocapclass.parameters.Parameters`), measured as the comments beside their
defaults there and in docs/decisions.md say.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np

from .compare import BOUND_SLACK, SampleBank, posture_distances, track_bounds, track_distances
from ..body.layout import POSTURE_COUNT, POSTURE_JOINTS, column
from ..body.tracks import mirrored_track
from .model import ClassModel
from ..parameters import DEFAULT, Parameters
from .deciders import DECIDERS, Evidence, Samples, masked
from .rocket import Rocket

TRACK_VELOCITY = slice(POSTURE_COUNT - 1, POSTURE_COUNT + 1)  # a motion track's forward and leftward speed
_YAW_RATE = column("root", "yaw_rate")


def track_distance(stretch: np.ndarray, sample: np.ndarray) -> float:
    """How far a stretch's motion track is from a sample's, aligned whole; a stretch more than twice
    the sample's length is cut into pieces of the sample's length (half overlapping) and its
    distance is their mean, so a long walk is compared step by step, not warped onto one sample
    (:func:`~mocapclass.recognition.compare.track_distances`)."""
    return float(track_distances(stretch, SampleBank([sample]))[0])


def _turned(rate: np.ndarray, times: np.ndarray) -> float:
    """How far the heading turns (radians, signed) at this turning rate over these times."""
    return float(np.sum(np.diff(times) * (rate[1:] + rate[:-1]) / 2.0))


def _one_sided(model: ClassModel, p: Parameters = DEFAULT) -> bool:
    """Whether a class's samples travel to one side (mean leftward speed over ``sideways_share``
    of their speed) or turn one way (mean turning rate at their key poses over ``turning_rate``,
    or the mean change of their heading over ``turning_angle``: a walk in a wide circle turns
    slowly but far): a walk to the left, or one turning left, is not the same class mirrored."""
    tracks = [e.track for e in model.exemplars if e.track is not None and len(e.track)]
    velocities = np.concatenate(tracks)[:, TRACK_VELOCITY]
    speed = float(np.linalg.norm(velocities, axis=1).mean())
    sideways = speed > 0 and abs(float(velocities[:, 1].mean())) > p.sideways_share * speed
    turning = float(np.concatenate([e.key_poses.values[:, _YAW_RATE] for e in model.exemplars]).mean())
    heading = float(np.mean([_turned(e.key_poses.values[:, _YAW_RATE], e.key_poses.times_s)
                             for e in model.exemplars] or [0.0]))
    return (sideways or abs(turning) > p.turning_rate or abs(heading) > p.turning_angle
            or _one_handed(tracks, p.lateral_share))


# A class one side's hand or foot moves more in (a wave with the right hand, a kick with the left
# foot) is not the same class mirrored: its samples' difference of the two sides' extents, over the
# extent of the limb that moves most, summed over the samples. Measured per take (benchmarks'
# shared takes): Bandai's bye 0.63-0.98, guide 0.12-0.94 (pooled 0.89 and 0.75), kicks' feet
# 0.37-0.44; walks, runs, dashes, bows and two-hand waves pooled 0.10 or less (single takes up to
# 0.68): the parameters' lateral_share 0.3.
_LIMBS = [slice(3 * POSTURE_JOINTS.index(j), 3 * POSTURE_JOINTS.index(j) + 3)
          for j in ("left_hand", "right_hand", "left_foot", "right_foot")]


def _one_handed(tracks: list[np.ndarray], share: float = DEFAULT.lateral_share) -> bool:
    """Whether the samples' tracks move one side's hand or foot more (by ``share`` of the most moving limb's extent)."""
    if not tracks:
        return False
    extents = np.array([[np.linalg.norm(t[:, limb].std(axis=0)) for limb in _LIMBS] for t in tracks])
    top = extents.max(axis=1).sum()
    if top <= 0:
        return False
    hands, feet = extents[:, :2].sum(axis=0), extents[:, 2:].sum(axis=0)
    return max(abs(hands[0] - hands[1]), abs(feet[0] - feet[1])) / top >= share


# Every sample also counts done this many times as fast (fewer frames, faster travel): a proud or sad
# walk is slower than the normal one it was learned from, a happy walk faster. Chosen on the tuning
# half of benchmarks/bench_generalize.py from (0.9, 1.1), (0.8, 1.25), (0.7, 1.4), (0.6, 1.6),
# (0.5, 2.0) and (0.7, 0.85, 1.2, 1.4): the parameters' tempo_factors (0.7, 1.4).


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


# Another decider than the first needs a lead of the parameters' min_lead (2) samples: one sample
# more is no evidence (on the samples' own store, 17 takes, "track" named 16 left-out samples right
# against fused's 15 on one fold, and recognized the take left out worse). single_scale 0.35, the
# fusion's unit where no class has two samples, was chosen on the tune half: 0.1 0.375, 0.25-0.5
# 0.500, 1.0 (the old one body height) 0.417, 2.0 0.333 (vocabulary few); 1 style 0.742 throughout.


_TOKEN = re.compile(r"[A-Za-z]+|[0-9]+")
_RANGE = re.compile(r":\d+-\d+$")  # FILE:START-END


def file_groups(sources: list[str], labels: list[str]) -> list[str] | None:
    """The performer or style of each sample where the file names say it, else None. Each source's
    folder and the runs of letters or digits in its file name are its tokens; a token position
    names groups where its values split the samples into two groups or more, each with samples of
    two classes or more, and every class with two samples or more falls in two groups or more
    (``dataset-1_bow_active_001`` and ``dataset-1_bye_active_001`` are style ``active``;
    ``HDM_bd_...`` performer ``bd``; ``13/13_17`` subject 13), counted from the start of the
    tokens or from their end (``walk-back_active_001``). The position with most groups wins."""
    tokens = []
    for source in sources:
        path = Path(_RANGE.sub("", source))
        tokens.append([path.parent.name] + _TOKEN.findall(path.stem))
    classes = set(labels)
    several = {c for c in classes if labels.count(c) >= 2}
    best = None
    shortest = min(len(t) for t in tokens)
    for position in [*range(shortest), *range(-1, -shortest - 1, -1)]:  # from the start, then from the end
        values = [t[position].lower() for t in tokens]
        groups = set(values)
        if not 2 <= len(groups) < len(values):
            continue
        in_group = {g: {c for v, c in zip(values, labels) if v == g} for g in groups}
        if any(len(c) < 2 for c in in_group.values()):
            continue
        if any(sum(c in members for members in in_group.values()) < 2 for c in several):
            continue
        if best is None or len(groups) > len(set(best)):
            best = values
    return best


# What leave-one-out left out at once (:func:`grouping`), as the store's figures say it.
LEFT_OUT = {"rig": "each rig's samples left out at once",
            "performer": "each performer's or style's samples left out at once (as the file names tell them)",
            "take": "each sample left out alone: one performer and rig as far as the store can tell, so this "
                    "does not measure another performer's takes"}


def grouping(models: dict[str, ClassModel]) -> tuple[str, dict[str, list]]:
    """What leave-one-out leaves out at once, per class and exemplar, and its kind (a key of
    :data:`LEFT_OUT`): where the samples come from several rigs (skeletons), every sample of the
    left-out one's rig, so that the choice measures how each decider carries across rigs; else
    where the file names tell performers or styles apart (:func:`file_groups`), every sample of the
    left-out one's, so that it measures how each carries to another performer (a sample left alone
    has the same performer's other classes beside it, which draws a style-sensitive decider to
    them); else each sample alone."""
    exemplars = [(n, k, e) for n, m in models.items() for k, e in enumerate(m.exemplars)]
    rigs = {e.rig for _, _, e in exemplars}
    if len(rigs) >= 2 and "" not in rigs:
        return "rig", {n: [e.rig for e in m.exemplars] for n, m in models.items()}
    performers = file_groups([e.source for _, _, e in exemplars], [n for n, _, _ in exemplars])
    if performers is not None:
        out: dict[str, list] = {n: [] for n in models}
        for (n, _, _), group in zip(exemplars, performers):
            out[n].append(f"performer {group}")
        return "performer", out
    return "take", {n: [f"{n}#{k}" for k in range(len(m.exemplars))] for n, m in models.items()}


def sample_groups(models: dict[str, ClassModel]) -> dict[str, list]:
    """The groups of :func:`grouping`."""
    return grouping(models)[1]


def agreed_score(confidence: float, agreement: float) -> float:
    """A named stretch's score: the mean of the naming's confidence and the share of the
    candidate deciders that name it the same. Measured on the held-out takes of
    bench_generalize.py and bench_vocabulary.py (every protocol, the best class's score against
    whether it was right): Brier score 0.160 (tune) / 0.147 (report) for the confidence alone,
    0.155 / 0.113 for the share alone, 0.141 / 0.110 for their mean; a constant, the share right,
    0.154 / 0.124 (docs/decisions.md). Rounded to nine places, as :meth:`StretchClassifier.confidence`."""
    return round((float(confidence) + float(agreement)) / 2.0, 9)


class StretchClassifier:
    """Names stretches by their nearest training samples, by the decider the store's samples
    choose (:mod:`~mocapclass.recognition.deciders`), estimator-style."""

    def __init__(self, parameters: Parameters = DEFAULT, *, mirror: bool = True, decider: str | None = None,
                 rocket: bool = True, saved_rocket: Rocket | None = None):
        """``parameters``: the operating point (its fusion weight, limit, background margin,
        laterality, tempos, lead and floors); ``mirror``: count mirrored copies of the samples;
        ``decider``: one of :data:`~mocapclass.recognition.deciders.DECIDERS`, or None to choose by
        leave-one-out; ``rocket``: fit (or take the store's) MiniRocket classifier as a candidate;
        ``saved_rocket``: a store's, used where it is of the same samples."""
        if decider is not None and decider not in DECIDERS:
            raise ValueError(f"decider: one of {', '.join(DECIDERS)} or None (chosen by leave-one-out), got {decider!r}")
        self.parameters = parameters
        self.mirror = mirror
        self.decider = decider
        self.rocket = rocket
        self.saved_rocket = saved_rocket

    def fit(self, models: dict[str, ClassModel], background: list[np.ndarray],
            left_out: dict[str, list[np.ndarray]] | None = None) -> "StretchClassifier":
        """``left_out``: per class, per exemplar, the discriminant's log posteriors (classes,) of the
        exemplar fit without its group (:func:`sample_groups`;
        :meth:`~mocapclass.recognition.discriminant.Discriminant.left_out`), for the leave-one-out measure of
        ``fused``; without them ``fused`` is measured as ``track``."""
        kept = self._samples(models, background)
        originals = [e.track for _, _, e in kept]
        p = self.parameters
        own = []  # leave-one-out: a sample's nearest other sample of its class (not its own mirror or tempo)
        self._left_out_distances, every = [], [track_distances(track, self._bank) for track in originals]
        for i, (name, _, _) in enumerate(kept):
            distances = masked(every[i], self._origin == i, self._names, len(self.classes_))
            self._left_out_distances.append(distances)
            if np.isfinite(distances[self.classes_.index(name)]):
                own.append(float(distances[self.classes_.index(name)]))
        self.limit_ = p.limit_factor * float(np.quantile(own, p.limit_quantile)) if own else np.inf
        self.scale_ = float(np.median(own)) if own else self._between_scale()
        group_out = self._left_out_distances
        if len(set(self.groups_)) < len(kept):  # samples of several rigs: each rig left out at once
            of_original = np.array([self.groups_[o] for o in self._origin], dtype=object)
            group_out = [masked(every[i], of_original == self.groups_[i], self._names, len(self.classes_))
                         for i in range(len(originals))]
        self._group_out_distances = group_out
        samples = self.decider_samples_ = self._deciders_samples(kept, group_out, left_out)
        self.candidates_ = {name: kind(parameters=p).fit(samples) for name, kind in DECIDERS.items()
                            if kind.applies(samples)}
        self._choose_decider(samples)
        return self

    def _deciders_samples(self, kept, group_out, left_out) -> Samples:
        """What the deciders are fit on (:class:`~mocapclass.recognition.deciders.Samples`)."""
        plain = [e.plain for _, _, e in kept] if kept and all(
            e.plain is not None and len(e.plain) for _, _, e in kept) else None
        return Samples(self.classes_, [n for n, _, _ in kept], [k for _, k, _ in kept], self.groups_, plain,
                       group_out, left_out, self.scale_, self.rocket, self.saved_rocket)

    def _choose_decider(self, samples: Samples) -> None:
        self.leave_one_out_ = {name: d.left_out_ for name, d in self.candidates_.items()}
        self.decider_ = self.decider or self._choose()
        chosen = self.candidates_.get(self.decider_)
        if chosen is None:  # asked for one its samples cannot measure: it names as its fallback does
            chosen = DECIDERS[self.decider_](parameters=self.parameters)
            chosen._fit_common(samples)
        self.chosen_ = chosen

    def _samples(self, models: dict[str, ClassModel], background: list[np.ndarray]) -> list:
        """What a fit starts from, all from the models: the samples with tracks (returned), their
        mirrored copies where the class has no side, every one retimed, the background's pieces,
        the leave-one-out groups."""
        self.classes_ = [n for n in models if any(e.track is not None and len(e.track) for e in models[n].exemplars)]
        kept = [(n, k, e) for n in self.classes_ for k, e in enumerate(models[n].exemplars)
                if e.track is not None and len(e.track)]
        originals = [(n, e.track) for n, _, e in kept]
        p = self.parameters
        self.one_sided_ = {n for n in self.classes_ if _one_sided(models[n], p)}
        mirrored = [k for k, (n, _) in enumerate(originals) if self.mirror and n not in self.one_sided_]
        self.samples_ = originals + [(originals[k][0], mirrored_track(originals[k][1])) for k in mirrored]
        origin = list(range(len(originals))) + mirrored  # the original each sample comes from
        base, base_origin = list(self.samples_), list(origin)
        for factor in p.tempo_factors:
            self.samples_ += [(n, retimed_track(t, factor)) for n, t in base]
            origin += base_origin
        self._origin = np.array(origin, dtype=int)
        self._names = np.array([self.classes_.index(n) for n, _ in self.samples_], dtype=int)
        self._bank = SampleBank([sample for _, sample in self.samples_])
        length = int(np.median([len(t) for _, t in self.samples_])) if self.samples_ else 1
        self.background_ = background_pieces(background, length)
        self.left_out_kind_, groups = grouping(models)
        self.groups_ = [groups[n][k] for n, k, _ in kept]
        return kept

    def arrays(self) -> dict[str, np.ndarray]:
        """What a store keeps of the fit, beyond what the models hold (:meth:`restore` reads it back):
        the limits and the fusion's unit, the leave-one-out counts, the deciders' own (the rocket
        classifier)."""
        deciders = list(self.leave_one_out_)
        counts = np.array([[self.leave_one_out_[d].get(n, [0, 0]) for n in self.classes_] for d in deciders],
                          dtype=np.int64).reshape(len(deciders), len(self.classes_), 2)
        out = {"classes": np.array(self.classes_), "limit": np.array(self.limit_), "scale": np.array(self.scale_),
               "deciders": np.array(deciders), "leave_one_out": counts}
        for name, decider in self.candidates_.items():
            out.update({f"{name}.{k}": v for k, v in decider.arrays().items()})
        return out

    def restore(self, models: dict[str, ClassModel], background: list[np.ndarray], arrays) -> "StretchClassifier":
        """The classifier :meth:`fit` made of these models and background, from its :meth:`arrays`."""
        kept = self._samples(models, background)
        if [str(c) for c in arrays["classes"]] != self.classes_:
            raise ValueError("the stretch classifier's classes are not the models'")
        self.limit_, self.scale_ = float(arrays["limit"]), float(arrays["scale"])
        samples = self._deciders_samples(kept, [], None)
        self.candidates_ = {}
        for name, counts in zip(arrays["deciders"], arrays["leave_one_out"]):
            name = str(name)
            kind = DECIDERS.get(name)
            if kind is None:
                raise ValueError(f"decider {name!r} is not one of this version's")
            own = {k[len(name) + 1:]: v for k, v in arrays.items() if k.startswith(f"{name}.")}
            if name == "rocket" and not (own and self.rocket):
                continue  # a classifier the samples could not measure, or one not asked for
            by_class = {n: [int(r), int(t)] for n, (r, t) in zip(self.classes_, counts)}
            self.candidates_[name] = kind(parameters=self.parameters).restore(samples, by_class, own)
        self._choose_decider(samples)
        return self

    @property
    def rocket_(self) -> Rocket | None:
        """The ``rocket`` decider's classifier (None where the samples cannot measure it)."""
        rocket = self.candidates_.get("rocket")
        return None if rocket is None else rocket.rocket_

    def uses_plain(self) -> bool:
        """Whether a candidate decider reads a stretch's plain track (made only then): the chosen
        one names by it, the others vote by it (:meth:`agreement`)."""
        return any(d.uses_plain() for d in self.candidates_.values()) or self.chosen_.uses_plain()

    def agreement(self, evidences: list[Evidence]) -> np.ndarray:
        """Per stretch and class, the share of the candidate deciders that name the stretch of each
        of ``evidences`` (its plain track and the discriminant's log posteriors in it) that class:
        (stretches, classes), each decider over all the stretches at once."""
        votes = np.zeros((len(evidences), len(self.classes_)))
        for decider in self.candidates_.values():
            for row, decision in zip(votes, decider.decisions(evidences)):
                row[int(np.argmax(decision))] += 1.0
        return votes / max(len(self.candidates_), 1)

    def _choose(self) -> str:
        """The first decider unless another names at least the parameters' ``min_lead`` more of the store's
        samples right, left out one at a time (then the one naming most)."""
        order = list(DECIDERS)
        right = {d: sum(r for r, _ in counts.values()) for d, counts in self.leave_one_out_.items()}
        best = max(right, key=lambda d: (right[d], -order.index(d)))
        first = right.get(order[0], 0)
        return best if right[best] >= first + self.parameters.min_lead else order[0]

    def _between_scale(self) -> float:
        """The fusion's unit when no class has two samples: ``single_scale`` times the median distance
        of a sample to its nearest sample of another class (one body height with a single class)."""
        between = [float(np.min(np.delete(d, self.classes_.index(n)))) for (n, _), d in
                   zip(self.samples_, self._left_out_distances) if len(self.classes_) > 1]
        between = [b for b in between if np.isfinite(b)]
        return self.parameters.single_scale * float(np.median(between)) if between else 1.0

    def validation(self, limits: dict[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The chosen decider's leave-one-out as a segment would report it: per sample counted, the
        score of its naming (:func:`agreed_score` of its :meth:`confidence` at its track distance
        to the class named, the class's window limit ``limits`` at the stretch limit, and the share
        of the candidates that named it the same), whether it was right and the class it was named;
        None where the decider kept no picks (restored)."""
        picks = getattr(self.chosen_, "picks_", None)
        if picks is None or not hasattr(self, "_group_out_distances"):
            return None
        others = [d.picks_ for d in self.candidates_.values() if getattr(d, "picks_", None) is not None]
        order = sorted(picks)
        scores = [agreed_score(self.confidence(float(self._group_out_distances[i][picks[i]]),
                                               limits[self.classes_[picks[i]]]),
                               np.mean([o.get(i) == picks[i] for o in others]))
                  for i in order]
        truths = [self.classes_.index(self.decider_samples_.labels[i]) for i in order]
        return (np.array(scores, dtype=float), np.array([picks[i] == t for i, t in zip(order, truths)], dtype=bool),
                np.array([self.classes_[picks[i]] for i in order], dtype=str))

    def accuracy(self, decider: str | None = None) -> float:
        """Leave-one-out share of the store's samples the decider (the chosen one) names right (NaN: none counted)."""
        counts = self.leave_one_out_.get(decider or self.decider_, {})
        total = sum(t for _, t in counts.values())
        return sum(r for r, _ in counts.values()) / total if total else float("nan")

    def distances(self, track: np.ndarray) -> np.ndarray:
        """Distance of a stretch to each class (its nearest sample): (classes,)."""
        return masked(track_distances(track, self._bank), np.zeros(len(self.samples_), dtype=bool), self._names,
                      len(self.classes_))

    def assess(self, track: np.ndarray, plain: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, Evidence]:
        """Per class, a stretch's distance to its nearest sample by its motion track, as the chosen
        decider measures it (the plain track's for ``plain``, else the same), and the evidence the
        decider names it by."""
        distances = self.distances(track)
        evidence = Evidence(distances, plain)
        return distances, self.chosen_.measured(evidence), evidence

    def reaches(self, track: np.ndarray, limit: float, plain: np.ndarray | None = None) -> bool:
        """Whether the stretch's distance to some class, as :meth:`assess` measures it (its second),
        may be ``limit`` or less: no when each sample's lower bound
        (:func:`~mocapclass.recognition.compare.track_bounds`) is above the limit, or its alignment is; only the
        samples the bounds leave are aligned (a 10-minute take's moving part: 6 of 240)."""
        bank, stretch = self.chosen_.bank(Evidence(np.zeros(0), plain)) or (self._bank, track)
        near = np.flatnonzero(track_bounds(stretch, bank) <= limit)
        if not near.size:
            return False
        # the fewer samples' products round otherwise than all of them: a near miss is a yes
        noise = np.sqrt(BOUND_SLACK * (float((stretch * stretch).sum(axis=1).max()) + float(bank.most.max())))
        return bool(np.any(track_distances(stretch, bank.subset(near)) <= limit * (1.0 + BOUND_SLACK) + noise))

    def likeliest(self, track: np.ndarray, log_posteriors: dict[str, float] | None = None,
                  plain: np.ndarray | None = None, assessed: tuple | None = None) -> tuple[str, float]:
        """The most likely class of a stretch (by the chosen decider) and its track distance to that
        class; ``assessed``: the stretch's :meth:`assess`, when known."""
        distances, _, evidence = assessed or self.assess(track, plain)
        best = int(np.argmax(self.chosen_.decision(replace(evidence, log_posteriors=log_posteriors))))
        return self.classes_[best], float(distances[best])

    def confidence(self, distance: float, at_limit: float = 0.0) -> float:
        """How sure a naming at this track distance is, in (0, 1]: 1 at distance 0 falling in a line
        to ``at_limit`` at the limit (the class's window limit: a stretch named within the limit
        scores at least what a window must), ``confidence_floor`` at least; where no limit was
        measured (or it is 0), 1 over 1 + the distance over the fusion's unit. Rounded to nine places: the
        distance's last bits depend on how many threads the matrix products ran on (a Dask worker
        runs one), and a score must not."""
        if not np.isfinite(self.limit_) or self.limit_ <= 0:
            sure = 1.0 / (1.0 + distance / self.scale_)
        else:
            sure = 1.0 - (1.0 - at_limit) * distance / self.limit_
        return round(float(max(sure, self.parameters.confidence_floor)), 9)

    def is_known(self, track: np.ndarray, distance: float) -> bool:
        """Whether a stretch this far from its likeliest class is a learned motion at all."""
        return distance <= self.limit_ and bool(np.all(self.parameters.background_margin * posture_distances(
            track, self.background_) >= distance))

    def decide(self, track: np.ndarray, log_posteriors: dict[str, float] | None = None,
               plain: np.ndarray | None = None, assessed: tuple[np.ndarray, np.ndarray] | None = None
               ) -> tuple[str | None, str, float]:
        """(the class if the stretch is a learned motion else None, the most likely class, its distance)."""
        cls, distance = self.likeliest(track, log_posteriors, plain, assessed)
        return (cls if self.is_known(track, distance) else None), cls, distance
