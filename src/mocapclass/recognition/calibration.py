"""The per-frame class, calibrated on the store's own samples: how far to trust the discriminant's
posteriors and how far the windows' scores, fit per store (:func:`fit`).

At each key pose of a take, two sources name the class: the discriminant's log posteriors over
the 2 s windows around it (:func:`~mocapclass.recognition.windows.posteriors`) and, per class, the
best window score covering it over the class's limit, scaled by how far the class's own samples
score above it (:func:`~mocapclass.recognition.windows.scaled_scores`). Each fails where the other
holds: a motion shorter than the 2 s windows between two others takes its neighbours' posteriors,
while its own windows still match it; a class whose limit is low matches everywhere. A logistic
regression over both, fit on every key pose of every sample, each named with its own references
and its own discriminant windows left out and the classes weighed alike, says which to believe
(where every class has :data:`LEAST_SAMPLES` samples or more)."""

from __future__ import annotations

import numpy as np

from ..kernels import signals
from .compare import ReferenceSet, match_references
from .discriminant import Discriminant, log_softmax
from .model import references
from .windows import posteriors, scaled_scores


LEAST_SAMPLES = 3
"""Samples a class needs for a calibration: a sample left out of two leaves one reference, whose
window scores are not those of the store's two (bench_joined.py --train-styles 2, tune half:
macro F1 0.704 without the calibration, 0.543 with it; report 0.853 and 0.852)."""


def sample_features(r, names: list[str], key_poses, discriminant: Discriminant, refs: dict,
                    limits: dict[str, float]) -> np.ndarray:
    """A sample's (key poses, 2 classes) inputs: the discriminant's log posteriors, then each class's
    scaled window score over the key poses (windows of ``refs``, a class's references)."""
    n = len(key_poses)
    value, start = [], []
    for name in names:
        score, first = match_references(refs[name], key_poses.values, key_poses.times_s, r.models_[name].importances)
        value.append(score)
        start.append(first)
    at_limit = np.array([limits[name] for name in names])
    _, matched = signals.cover(np.array(value), np.array(start), np.arange(n + 1), at_limit, n)
    return np.column_stack([posteriors(r, discriminant, key_poses), scaled_scores(r.models_, names, matched, limits)])


def logistic(inputs: np.ndarray, labels: np.ndarray, classes: int, penalty: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Multinomial logistic regression, each class weighed alike, on standardised inputs with an L2
    ``penalty``: (weights (inputs, classes), offsets (classes,)) for the raw inputs."""
    count, width = inputs.shape
    onehot = np.eye(classes)[labels]
    weight = 1.0 / np.bincount(labels, minlength=classes)[labels]
    weight /= weight.mean()
    mean, scale = inputs.mean(axis=0), inputs.std(axis=0) + 1e-6
    z = (inputs - mean) / scale

    def loss(theta):
        w, b = theta[:width * classes].reshape(width, classes), theta[width * classes:]
        log_p = log_softmax(z @ w + b)
        residual = weight[:, None] * (np.exp(log_p) - onehot)
        value = -(weight[:, None] * onehot * log_p).sum() / count + 0.5 * penalty * (w ** 2).sum() / count
        gradient = np.concatenate([(z.T @ residual / count + penalty * w / count).ravel(), residual.sum(axis=0) / count])
        return value, gradient

    from scipy.optimize import minimize  # here: importing it costs a command 0.3 s at start
    from threadpoolctl import threadpool_limits
    with threadpool_limits(1):  # small products: a second BLAS thread made the fit 10x slower
        theta = minimize(loss, np.zeros(width * classes + classes), jac=True, method="L-BFGS-B").x
    w, b = theta[:width * classes].reshape(width, classes), theta[width * classes:]
    return w / scale[:, None], b - (mean / scale) @ w


def fit(r, discriminant: Discriminant, limits: dict[str, float]) -> tuple[np.ndarray, np.ndarray] | None:
    """The calibration of recognizer ``r``'s top-level classes (``discriminant``'s, fresh from
    :meth:`~Discriminant.fit_samples`; ``limits``, the classes' window limits): (weights, offsets)
    over :func:`sample_features`, or None where a class has fewer than :data:`LEAST_SAMPLES` samples."""
    names = list(discriminant.classes_)
    if any(len(r.models_[name].exemplars) < LEAST_SAMPLES for name in names):
        return None
    inputs, labels = [], []
    for c, name in enumerate(names):
        model = r.models_[name]
        for index, exemplar in enumerate(model.exemplars):
            rest = references(model, skip=index)
            if not rest or len(exemplar.key_poses) < 2:
                continue
            refs = {n: r.references_[n] for n in names} | {name: ReferenceSet(rest)}
            made = sample_features(r, names, exemplar.key_poses, discriminant.without(name, index), refs, limits)
            inputs.append(made)
            labels += [c] * len(made)
    if not inputs or len(set(labels)) < len(names):
        return None
    return logistic(np.concatenate(inputs), np.array(labels), len(names))
