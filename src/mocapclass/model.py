"""Class models: a class's sample takes combined into one model, as the thesis did.

Each sample's key poses are aligned to a reference sample (the medoid under dynamic time warping)
and averaged per reference key pose: position and velocity vectors as vectors, rescaled to the mean
of the samples' lengths (the thesis's rule for translations), scalars (heights, angles) per axis.
Every feature group (one per canonical joint, plus ``root`` and ``angles``) gets an importance: high
when the samples agree on it relative to how much it moves, scaled down for joints on short bones
(toes), then normalised so the largest is 1. The aligned samples are kept as exemplars, with each
one's similarity to the model, for recognition to set the class limit from.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .compare import dtw, group_distances, group_norms, match_references
from .features import BONE_PARENT, FEATURE_COUNT, GROUPS, TakeFeatures, group_slices, take_features
from .keyposes import KeyPoses, make_extractor

MODEL_FORMAT = 1
AGREEMENT_FLOOR = 0.05  # leg lengths: a group that barely moves still counts when samples agree on it
BONE_REFERENCE = 0.25  # leg lengths: joints on bones shorter than this get proportionally less weight


@dataclass
class Exemplar:
    """One training sample as the model keeps it."""

    source: str
    key_poses: KeyPoses
    score: float = float("nan")  # how well the other samples find it (leave-one-out); NaN if alone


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

    @property
    def length(self) -> int:
        return int(self.key_poses.shape[0])

    def __repr__(self) -> str:
        return (f"ClassModel(name={self.name!r}, key_poses={self.length}, exemplars={len(self.exemplars)}, "
                f"cyclic={self.cyclic}, extractor={self.extractor!r})")

    def ranked_importances(self) -> list[tuple[str, float]]:
        return sorted(zip((g for g, _ in GROUPS), self.importances.tolist()), key=lambda p: -p[1])


def _scales(sequences: list[np.ndarray]) -> np.ndarray:
    """Typical size of each group over all key poses, to weigh groups equally when aligning."""
    return np.maximum(np.sqrt(np.mean(group_norms(np.concatenate(sequences)) ** 2, axis=0)), 1e-6)


def _alignment_cost(a: np.ndarray, b: np.ndarray, scales: np.ndarray) -> np.ndarray:
    return (group_distances(a, b) / scales).sum(axis=2)


def _vector_groups() -> list[slice]:
    """Feature slices averaged as vectors: every joint's position and velocity, the root velocity."""
    slices = group_slices()
    out = [slice(slices["root"].start, slices["root"].start + 3)]
    for name, _ in GROUPS:
        if name not in ("root", "angles"):
            out += [slice(slices[name].start, slices[name].start + 3),
                    slice(slices[name].start + 3, slices[name].start + 6)]
    return out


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


def fit_class(name: str, samples: list[tuple[str, KeyPoses, dict[str, float]]], *, extractor: str,
              extractor_params: dict[str, float], cyclic: bool = False) -> ClassModel:
    """Combine a class's samples (source, key poses, bone lengths) into a :class:`ClassModel`."""
    started = time.perf_counter()
    sequences = [kp.values for _, kp, _ in samples]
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
    for s, (_, kp, _) in enumerate(samples):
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
    agreement = (movement + AGREEMENT_FLOOR) / (movement + AGREEMENT_FLOOR + disagreement)
    bones = {joint: float(np.mean([b[joint] for _, _, b in samples])) for joint in BONE_PARENT}
    bone_factor = np.array([min(1.0, bones[g] / BONE_REFERENCE) if g in bones else 1.0 for g, _ in GROUPS])
    importances = agreement * bone_factor
    importances /= importances.max()

    exemplars = [Exemplar(source, kp, leave_one_out_score(s, samples, importances))
                 for s, (source, kp, _) in enumerate(samples)]
    return ClassModel(name=name, key_poses=model, times_s=aligned_times.mean(axis=0), importances=importances,
                      bone_lengths=bones, duration_s=float(np.mean([kp.duration_s for _, kp, _ in samples])),
                      extractor=extractor, extractor_params=dict(extractor_params), cyclic=cyclic,
                      exemplars=exemplars, learning_time_s=time.perf_counter() - started)


def leave_one_out_score(index: int, samples, importances: np.ndarray) -> float:
    """How well the other samples find this one, as recognition would: its best window score."""
    others = [(kp.values, kp.times_s) for s, (_, kp, _) in enumerate(samples) if s != index]
    if not others:
        return float("nan")
    own = samples[index][1]
    score, _ = match_references(others, own.values, own.times_s, importances)
    return float(score.max())


class ClassLearner:
    """Learns one :class:`ClassModel` per label, estimator-style.

    >>> learner = ClassLearner(keyposes="reversal").fit(takes, ["walk"] * len(takes))
    >>> learner.models_["walk"]
    """

    def __init__(self, keyposes: str = "reversal", tau: float | None = None, delta: float | None = None,
                 cyclic: bool = False):
        self.keyposes = keyposes
        self.tau = tau
        self.delta = delta
        self.cyclic = cyclic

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
            by_label.setdefault(label, []).append((take.source, extractor.extract(take), take.bone_lengths))
        self.models_ = {label: fit_class(label, samples, extractor=extractor.name,
                                         extractor_params=extractor.params, cyclic=self.cyclic)
                        for label, samples in by_label.items()}
        return self


def learn_class(class_path: str, specs: list[str], *, keyposes: str = "reversal", tau: float | None = None,
                delta: float | None = None, cyclic: bool = False, progress=None) -> tuple[ClassModel, list]:
    """Learn one class from take specs (motion files, annotation files, ``FILE:START-END``).

    Returns the model and the takes' features. ``progress(done, total, spec)`` is called per take.
    """
    takes = []
    for done, spec in enumerate(specs, start=1):
        takes.append(take_features(spec))
        if progress:
            progress(done, len(specs), spec)
    learner = ClassLearner(keyposes=keyposes, tau=tau, delta=delta, cyclic=cyclic)
    return learner.fit(takes, [class_path] * len(takes)).models_[class_path], takes
