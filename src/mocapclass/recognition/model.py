"""Class models: a class's sample takes combined into one model, as the thesis did.

Each sample's key poses are aligned to a reference sample (the medoid under dynamic time warping)
and averaged per reference key pose: position and velocity vectors as vectors, rescaled to the mean
of the samples' lengths (the thesis's rule for translations), scalars (heights, angles) per axis.
Every feature group (one per canonical joint, plus ``root`` and ``angles``) gets an importance: high
when the samples agree on it relative to how much it moves, scaled down for joints on short bones
(toes), then normalised so the largest is 1. The samples are kept as exemplars: recognition compares
a take with their moving parts (cut into 1 s stretches for a cyclic class, :func:`references`), and
each exemplar's leave-one-out score (how well the other samples find it) sets the class's limit.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from ..parameters import REPRESENTATION as R
from .compare import dtw, group_distances, group_norms, match_references
from ..body.layout import (BONE_PARENT, FEATURE_COUNT, GROUPS, PARTS, TakeFeatures, columns, joints_of, keypose_motion,
                           parts_motion)
from ..body.tracks import motion_track, moving_span, plain_track
from ..body.keyposes import EXTRACTORS, KeyPoses, make_extractor

MODEL_FORMAT = 4

@dataclass
class Exemplar:
    """One training sample as the model keeps it."""

    source: str
    key_poses: KeyPoses
    score: float = float("nan")  # how well the other samples find it (leave-one-out median); NaN if alone
    track: np.ndarray | None = None  # its moving part's :func:`~mocapclass.body.tracks.motion_track`
    plain: np.ndarray | None = None  # its moving part's :func:`~mocapclass.body.tracks.plain_track`
    rig: str = ""  # its skeleton's :func:`~mocapclass.body.features.rig_of` ("" when not known: an older store)


@dataclass
class ClassModel:
    """A learned motion class (the thesis's motion object)."""

    name: str
    key_poses: np.ndarray  # (L, FEATURE_COUNT), the averaged aligned key poses
    times_s: np.ndarray  # (L,) mean time of each key pose from the sample's start
    importances: np.ndarray  # (groups,), max 1
    bone_lengths: dict[str, float]  # feature joint -> mean incoming bone length in leg lengths
    duration_s: float  # mean sample duration
    extractor: str = "reversal"
    extractor_params: dict[str, float] = field(default_factory=dict)
    cyclic: bool = False
    exemplars: list[Exemplar] = field(default_factory=list)
    learning_time_s: float = 0.0
    parts: tuple[str, ...] | None = None  # the body parts it is about, as the user set them; None: learned (class_parts)

    @property
    def length(self) -> int:
        return int(self.key_poses.shape[0])

    def __repr__(self) -> str:
        return (f"ClassModel(name={self.name!r}, key_poses={self.length}, exemplars={len(self.exemplars)}, "
                f"cyclic={self.cyclic}, extractor={self.extractor!r})")

    def ranked_importances(self, parts: tuple[str, ...] | None = None) -> list[tuple[str, float]]:
        """The feature groups by weight (how alike the class's samples move them: 1 the most),
        highest first; with ``parts``, only the joints on those body parts."""
        ranked = sorted(zip((g for g, _ in GROUPS), self.importances.tolist()), key=lambda p: -p[1])
        if parts is None:
            return ranked
        kept = set(joints_of(parts))
        return [(g, w) for g, w in ranked if g in kept]


def moving_key_poses(values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Which key poses (n,) move at ``R.moving_speed`` or faster (the others stand still)."""
    return keypose_motion(values, times) >= R.moving_speed


def trim_still(values: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop the still key poses at the start and end of a sample (standing before and after)."""
    moving = np.flatnonzero(moving_key_poses(values, times))
    if len(moving) < 2:
        return values, times
    first, last = max(moving[0] - 1, 0), min(moving[-1] + 1, len(values) - 1)  # keep one still pose each side
    return values[first:last + 1], times[first:last + 1]


def class_parts(model: "ClassModel") -> tuple[str, ...]:
    """The body parts (:data:`~mocapclass.body.layout.PARTS`) a class is about: the user's
    (``learn --parts``), else learned from its samples: the median over them of how far each part
    moves (:func:`~mocapclass.body.layout.parts_motion` over the moving key poses), each part moving
    at least ``R.part_share`` of the most moving one; the arms of a class whose legs are among
    them only where they move more than the legs (a walk's arm swing follows its steps; a jump's
    arms lead). The legs for a walk (among plain walks, also where some samples' arms gesture;
    not where all of theirs do), one arm for a wave."""
    if model.parts:
        return tuple(model.parts)
    moving = [parts_motion(trim_still(e.key_poses.values, e.key_poses.times_s)[0]) for e in model.exemplars]
    if not moving:
        return PARTS
    motion = dict(zip(PARTS, np.median(np.array(moving), axis=0)))
    most = max(motion.values())
    if most <= 0:
        return PARTS
    chosen = [p for p in PARTS if motion[p] >= R.part_share * most]
    if "legs" in chosen:
        chosen = [p for p in chosen if not p.endswith("_arm") or motion[p] > motion["legs"]]
    return tuple(chosen)


def pieces(values: np.ndarray, times: np.ndarray, cyclic: bool) -> list[tuple[np.ndarray, np.ndarray]]:
    """The references a sample gives: its moving part, cut into R.cyclic_unit_s stretches for a cyclic class."""
    values, times = trim_still(values, times)
    if not cyclic or times[-1] - times[0] <= R.cyclic_unit_s * 1.5:
        return [(values, times)]
    out, last_start = [], -np.inf
    for k in range(len(times)):
        if times[k] - last_start < R.cyclic_unit_s / 2:
            continue
        end = int(np.searchsorted(times, times[k] + R.cyclic_unit_s))
        if end >= len(times):
            break
        if end - k < R.min_piece_key_poses - 1:  # a long gap (a still pose before the first step): no swing
            continue
        out.append((values[k:end + 1], times[k:end + 1]))
        last_start = times[k]
    return out or [(values, times)]


def references(model: "ClassModel", skip: int | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Everything a window of a take is compared with: pieces of every sample (but ``skip``)."""
    out = []
    for index, exemplar in enumerate(model.exemplars):
        if index != skip:
            out += pieces(exemplar.key_poses.values, exemplar.key_poses.times_s, model.cyclic)
    return out


def _scales(sequences: list[np.ndarray]) -> np.ndarray:
    """Typical size of each group over all key poses, to weigh groups equally when aligning."""
    return np.maximum(np.sqrt(np.mean(group_norms(np.concatenate(sequences)) ** 2, axis=0)), 1e-6)


def _alignment_cost(a: np.ndarray, b: np.ndarray, scales: np.ndarray) -> np.ndarray:
    return (group_distances(a, b) / scales).sum(axis=2)


def _vector_groups() -> list[slice]:
    """Feature slices averaged as vectors: every joint's position and velocity, the root velocity."""
    out = [columns("root", "velocity_forward", "velocity_left", "velocity_up")]
    for name, _ in GROUPS:
        if name not in ("root", "angles"):
            out += [columns(name, "forward", "left", "up"), columns(name, "velocity_forward", "velocity_left", "velocity_up")]
    return [slice(c[0], c[-1] + 1) for c in out]  # each three columns side by side


_VECTORS = _vector_groups()


def combine(samples: np.ndarray) -> np.ndarray:
    """Average samples (S, ..., D): vectors averaged then rescaled to their mean length, scalars averaged."""
    mean = samples.mean(axis=0)
    for part in _VECTORS:
        vectors = samples[..., part]
        length = np.linalg.norm(vectors, axis=-1).mean(axis=0)
        norm = np.linalg.norm(mean[..., part], axis=-1)
        mean[..., part] *= (length / np.where(norm > 1e-12, norm, 1.0))[..., None]
    return mean


def fit_class(name: str, samples: list[tuple], *, extractor: str,
              extractor_params: dict[str, float], cyclic: bool = False) -> ClassModel:
    """Combine a class's samples (source, key poses, bone lengths, motion track[, plain track, rig])
    into a :class:`ClassModel`."""
    started = time.perf_counter()
    sequences = [kp.values for _, kp, *_ in samples]
    scales = _scales(sequences)
    count = len(samples)
    costs = np.zeros((count, count))
    paths: dict[tuple[int, int], np.ndarray] = {}
    for a in range(count):
        for b in range(a + 1, count):
            total, path = dtw(_alignment_cost(sequences[a], sequences[b], scales))
            costs[a, b] = costs[b, a] = total / len(path)
            paths[a, b] = path
    reference = int(np.argmin(costs.sum(axis=1)))
    length = len(sequences[reference])

    aligned = np.empty((count, length, FEATURE_COUNT))
    aligned_times = np.empty((count, length))
    for s, (_, kp, *_) in enumerate(samples):
        if s == reference:
            aligned[s], aligned_times[s] = kp.values, kp.times_s
            continue
        path = paths[min(s, reference), max(s, reference)]
        ref_index, own_index = (path[:, 0], path[:, 1]) if reference < s else (path[:, 1], path[:, 0])
        counts = np.bincount(ref_index, minlength=length)[:, None]
        aligned[s] = np.zeros((length, FEATURE_COUNT))
        np.add.at(aligned[s], ref_index, kp.values[own_index])
        aligned[s] /= counts
        aligned_times[s] = np.bincount(ref_index, weights=kp.times_s[own_index], minlength=length) / counts[:, 0]
    model = combine(aligned)

    disagreement = group_norms(aligned - model).mean(axis=(0, 1))
    movement = group_norms(model - model.mean(axis=0)).mean(axis=0)
    agreement = (movement + R.agreement_floor) / (movement + R.agreement_floor + disagreement)
    bones = {joint: float(np.mean([b[joint] for _, _, b, *_ in samples])) for joint in BONE_PARENT}
    bone_factor = np.array([min(1.0, bones[g] / R.bone_reference) if g in bones else 1.0 for g, _ in GROUPS])
    importances = agreement * bone_factor
    importances /= importances.max()

    result = ClassModel(name=name, key_poses=model, times_s=aligned_times.mean(axis=0), importances=importances,
                        bone_lengths=bones, duration_s=float(np.mean([kp.duration_s for _, kp, *_ in samples])),
                        extractor=extractor, extractor_params=dict(extractor_params), cyclic=cyclic,
                        exemplars=[Exemplar(source, kp, track=track, plain=rest[0] if rest else None,
                                            rig=rest[1] if len(rest) > 1 else "")
                                   for source, kp, _, track, *rest in samples])
    for index, exemplar in enumerate(result.exemplars):
        exemplar.score = leave_one_out_score(index, result)
    result.learning_time_s = time.perf_counter() - started
    return result


def leave_one_out_score(index: int, model: "ClassModel") -> float:
    """How well the other samples find this one, as recognition would: the median score of the
    windows over its moving part (NaN for a class of one sample)."""
    others = references(model, skip=index)
    if not others:
        return float("nan")
    own = model.exemplars[index].key_poses
    values, times = trim_still(own.values, own.times_s)
    score, _ = match_references(others, values, times, model.importances)
    valid = score[score > 0]
    return float(np.median(valid)) if len(valid) else 0.0


def fingerprint(*parts) -> str:
    """A hash of everything in ``parts`` (models, backgrounds, key poses, parameters, arrays,
    numbers, strings, and lists and dicts of them; a model's learning time left out)."""
    digest = hashlib.sha256()

    def add(value):
        if isinstance(value, np.ndarray):
            digest.update(f"a{value.dtype.str}{value.shape}".encode())
            digest.update(np.ascontiguousarray(value).tobytes())
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            digest.update(type(value).__name__.encode())
            for f in dataclasses.fields(value):  # a model's parts only where the user set them (older stores' hashes)
                if f.name != "learning_time_s" and not (f.name == "parts" and getattr(value, f.name) is None):
                    digest.update(f.name.encode())
                    add(getattr(value, f.name))
        elif isinstance(value, dict):
            digest.update(b"{")
            for key, item in value.items():
                add(key)
                add(item)
            digest.update(b"}")
        elif isinstance(value, (list, tuple)):
            digest.update(b"[")
            for item in value:
                add(item)
            digest.update(b"]")
        else:
            digest.update(f"{type(value).__name__}:{value!r};".encode())

    for part in parts:
        add(part)
    return digest.hexdigest()[:20]


@dataclass
class Background:
    """Motion that is none of the learned classes (ordinary takes of many kinds), handed to the
    recognizer as negative evidence: each take's key poses and its motion track."""

    key_poses: list[KeyPoses] = field(default_factory=list)
    tracks: list[np.ndarray] = field(default_factory=list)

    @classmethod
    def of(cls, exemplars: list[Exemplar]) -> "Background":
        return cls([e.key_poses for e in exemplars], [e.track for e in exemplars if e.track is not None])


def sample_of(take: TakeFeatures, extractor) -> tuple:
    """A take as :func:`fit_class` takes a sample: source, key poses, bone lengths, tracks, rig."""
    span = moving_span(take.values)
    return (take.source, extractor.extract(take), take.bone_lengths, motion_track(take, *span),
            plain_track(take, *span), take.rig)


def add_samples(model: ClassModel, takes: list[TakeFeatures]) -> ClassModel:
    """The class learned again from its own samples and ``takes`` (their key poses by the class's
    own extractor), as learning from all of them at once would learn it; its cyclic flag and
    parts kept."""
    if not takes:
        raise ValueError(f"{model.name}: no takes to add")
    extractor = make_extractor(model.extractor, **model.extractor_params)
    kept = [(e.source, e.key_poses, model.bone_lengths, e.track, e.plain, e.rig) for e in model.exemplars]
    grown = fit_class(model.name, kept + [sample_of(take, extractor) for take in takes], extractor=model.extractor,
                      extractor_params=model.extractor_params, cyclic=model.cyclic)
    grown.parts = model.parts
    return grown


class ClassLearner:
    """Learns one :class:`ClassModel` per label, estimator-style.

    >>> learner = ClassLearner(keyposes="reversal").fit(takes, ["walk"] * len(takes))
    >>> learner.models_["walk"]
    """

    def __init__(self, keyposes: str = "reversal", tau: float | None = None, delta: float | None = None,
                 cyclic: bool | Collection[str] = False):
        if keyposes not in EXTRACTORS:
            raise ValueError(f"keyposes: one of {', '.join(EXTRACTORS)}, got {keyposes!r}")
        for name, value, applies in (("tau", tau, "reversal"), ("delta", delta, "cluster")):
            if value is None:
                continue
            if keyposes != applies:
                raise ValueError(f"{name}: applies to keyposes={applies!r} only, not {keyposes!r}")
            if not (isinstance(value, (int, float)) and 0 < value < 1):
                raise ValueError(f"{name}: a number between 0 and 1 (exclusive), got {value!r}")
        if isinstance(cyclic, str) or not (isinstance(cyclic, bool) or isinstance(cyclic, Collection)):
            raise TypeError(f"cyclic: True, False or a set of class names, got {cyclic!r}")
        if not isinstance(cyclic, bool) and not all(isinstance(n, str) for n in cyclic):
            raise TypeError(f"cyclic: class names are strings, got {sorted(map(repr, cyclic))}")
        self.keyposes = keyposes
        self.tau = tau
        self.delta = delta
        self.cyclic = cyclic if isinstance(cyclic, bool) else frozenset(cyclic)

    def extractor(self):
        return make_extractor(self.keyposes, tau=self.tau, delta=self.delta)

    def fit(self, takes: list[TakeFeatures], labels: list[str]) -> "ClassLearner":
        if len(takes) != len(labels):
            raise ValueError(f"{len(takes)} takes but {len(labels)} labels")
        if not takes:
            raise ValueError("no takes to learn from")
        extractor = self.extractor()
        by_label: dict[str, list] = {}
        for take, label in zip(takes, labels):
            by_label.setdefault(label, []).append(sample_of(take, extractor))
        def is_cyclic(label):  # cyclic: True/False for every label, or the set of labels that are cyclic
            return self.cyclic if isinstance(self.cyclic, bool) else label in self.cyclic

        self.models_ = {label: fit_class(label, samples, extractor=extractor.name,
                                         extractor_params=extractor.params, cyclic=is_cyclic(label))
                        for label, samples in by_label.items()}
        return self
