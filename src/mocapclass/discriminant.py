"""Which of the learned classes a matched stretch is: a discriminant over all classes at once.

The thesis's similarity (:mod:`~mocapclass.compare`) asks how close a stretch is to one class's
samples, feature group by feature group, each class alone. That is good at saying whether a
stretch is a learned motion at all, but the style of a performer (arm carriage, posture) weighs
as much in it as what separates the classes (how fast the pelvis travels, how long both feet are
off the ground). Knowing all the learned classes, a linear discriminant finds the directions that
separate them: every stretch is summarised by the mean and spread of each feature over its key
poses (:func:`describe`), and the classes are told apart by their means under the spread that
samples of one class share (pooled covariance, shrunk towards its diagonal because there are more
features than samples of a class).
"""

from __future__ import annotations

import numpy as np

SHRINKAGE = 0.5  # share of the pooled covariance replaced by its diagonal


def describe(values: np.ndarray) -> np.ndarray:
    """Mean and standard deviation of every feature over key poses (n, D): (2 D,)."""
    return np.concatenate([values.mean(axis=0), values.std(axis=0)])


def describe_windows(values: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """:func:`describe` of key poses ``starts[k]..ends[k]`` (inclusive) for every k, by running sums."""
    sums = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    squares = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values ** 2, axis=0)])
    ends = ends + 1
    count = (ends - starts)[:, None]
    mean = (sums[ends] - sums[starts]) / count
    variance = np.maximum((squares[ends] - squares[starts]) / count - mean ** 2, 0.0)
    return np.concatenate([mean, np.sqrt(variance)], axis=1)


class Discriminant:
    """Linear discriminant over classes, fit on descriptors of their samples, estimator-style."""

    def __init__(self, shrinkage: float = SHRINKAGE):
        self.shrinkage = shrinkage

    def fit(self, descriptors: dict[str, np.ndarray]) -> "Discriminant":
        """``descriptors``: class -> (samples, 2 D). Each class weighs the same in the covariance."""
        self.classes_ = list(descriptors)
        pooled = np.concatenate(list(descriptors.values()))
        self.mean_ = pooled.mean(axis=0)
        self.scale_ = pooled.std(axis=0) + 1e-6
        standard = {c: (x - self.mean_) / self.scale_ for c, x in descriptors.items()}
        means = np.array([x.mean(axis=0) for x in standard.values()])
        covariance = sum(np.cov(x - m, rowvar=False, bias=True) if len(x) > 1 else np.zeros((len(m), len(m)))
                         for x, m in zip(standard.values(), means)) / len(means)
        covariance = (1 - self.shrinkage) * covariance + self.shrinkage * np.diag(np.diag(covariance))
        covariance += 1e-3 * np.eye(len(covariance))
        self.weights_ = np.linalg.solve(covariance, means.T)
        self.offsets_ = -0.5 * np.sum(means.T * self.weights_, axis=0)
        return self

    def log_posteriors(self, descriptors: np.ndarray) -> np.ndarray:
        """Log-probability of every class for descriptors (n, 2 D), equal priors: (n, classes)."""
        scores = ((descriptors - self.mean_) / self.scale_) @ self.weights_ + self.offsets_
        scores -= scores.max(axis=1, keepdims=True)
        return scores - np.log(np.exp(scores).sum(axis=1, keepdims=True))
