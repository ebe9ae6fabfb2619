"""MiniRocket over a stretch's plain track, and a ridge classifier over its features: one of the
ways a found stretch is named (:mod:`~mocapclass.recognition.stretches`), chosen per store where it names the
store's own samples best when they are left out.

MiniRocket (Dempster, Schmidt and Webb, "MiniRocket: a very fast (almost) deterministic transform
for time series classification", KDD 2021) convolves a series with the 84 kernels of nine taps that
weigh three taps 2 and the other six -1, at dilations spread exponentially up to the series'
length; each kernel and dilation sums the convolutions of a random few of the channels, and each
feature is the share of the sums above a bias, the biases being quantiles of the sums over one
random training series. :class:`Rocket` fits them and the classifier with numpy alone, so a
command applies a store's without importing a machine-learning library; tests/test_rocket.py checks
the transform against aeon's ``MiniRocket`` given the same kernels and the classifier against
scikit-learn's ``RidgeClassifierCV`` (both in the test extras only: aeon pins numba and numpy below
their current releases, and importing both costs 2.5 s a process).
"""

from __future__ import annotations

import hashlib
from itertools import combinations

import numpy as np

LENGTH = 64  # every series is resampled to this many points (a 6.4 s stretch at the plain track's 10 Hz)
FEATURES = 10_000  # asked for: 84 kernels times the biases a kernel has (9,996 in all)
MOST_DILATIONS = 32
MOST_CHANNELS = 9  # a kernel and dilation sums the convolutions of 1 to this many channels
ALPHAS = np.logspace(-3, 3, 10)  # the ridge penalties the leave-one-out error chooses among
SEED = 0
TAPS = np.array(list(combinations(range(9), 3)), dtype=np.int64)  # per kernel, the three taps weighing 2
_GOLDEN = (np.sqrt(5.0) + 1.0) / 2.0


def resampled(track: np.ndarray) -> np.ndarray:
    """A (frames, channels) track as (channels, :data:`LENGTH`) float32, linearly resampled."""
    track = np.asarray(track, dtype=float)
    if len(track) == 1:
        return np.repeat(track.T, LENGTH, axis=1).astype(np.float32)
    at = np.linspace(0.0, len(track) - 1.0, LENGTH)
    return np.stack([np.interp(at, np.arange(len(track)), column) for column in track.T]).astype(np.float32)


def fingerprint(tracks: list[np.ndarray], labels: list[str], groups: list | None = None) -> str:
    """What a fit depends on: the samples' plain tracks, classes and leave-one-out groups, hashed."""
    digest = hashlib.sha1()
    for k, (track, label) in enumerate(zip(tracks, labels)):
        group = k if groups is None else groups[k]
        digest.update(f"{label}\0{group}\0".encode() + np.ascontiguousarray(track, dtype=np.float64).tobytes())
    return digest.hexdigest()[:16]


def dilations(length: int = LENGTH, features: int = FEATURES, most: int = MOST_DILATIONS) -> tuple[np.ndarray, np.ndarray]:
    """The dilations (spread exponentially from 1 to where a kernel spans the series) and how many
    biases each kernel has at each: two int arrays."""
    per_kernel = features // len(TAPS)
    count = min(per_kernel, most)
    spread = np.logspace(0, np.log2((length - 1) / 8), count, base=2).astype(np.int64)
    values, repeats = np.unique(spread, return_counts=True)
    biases = (repeats * (per_kernel / count)).astype(np.int64)
    for i in range(per_kernel - int(biases.sum())):
        biases[i % len(biases)] += 1
    return values, biases


def _sums(series: np.ndarray, dilation: int, masks: np.ndarray) -> np.ndarray:
    """Each kernel's convolution at ``dilation``, zero-padded to the series' length, summed over
    the channels ``masks`` (kernels, channels) selects: (kernels, cases, length) float32."""
    cases, channels, length = series.shape
    shifted = np.zeros((9, cases, channels, length), dtype=np.float32)
    for tap in range(9):
        offset = (tap - 4) * dilation
        if offset >= 0:
            shifted[tap, :, :, :length - offset] = series[:, :, offset:]
        else:
            shifted[tap, :, :, -offset:] = series[:, :, :length + offset]
    per_tap = np.einsum("kc,gnct->gknt", masks, shifted, optimize=True)  # (taps, kernels, cases, length)
    kernels = np.arange(len(TAPS))
    weighted = 3.0 * (per_tap[TAPS[:, 0], kernels] + per_tap[TAPS[:, 1], kernels] + per_tap[TAPS[:, 2], kernels])
    return (weighted - per_tap.sum(axis=0)).astype(np.float32)


class Kernels:
    """MiniRocket's fitted parameters: per kernel and dilation the channels summed, per dilation
    the biases a kernel has, and the biases."""

    def __init__(self, channel_counts: np.ndarray, channels: np.ndarray, dilation_values: np.ndarray,
                 bias_counts: np.ndarray, biases: np.ndarray):
        self.channel_counts = np.asarray(channel_counts, dtype=np.int64)
        self.channels = np.asarray(channels, dtype=np.int64)
        self.dilations = np.asarray(dilation_values, dtype=np.int64)
        self.bias_counts = np.asarray(bias_counts, dtype=np.int64)
        self.biases = np.asarray(biases, dtype=np.float32)
        self._masks_at: dict[tuple[int, int], np.ndarray] = {}  # by (dilation index, channels)

    @classmethod
    def fit(cls, series: np.ndarray, seed: int = SEED) -> "Kernels":
        """Kernels for (cases, channels, :data:`LENGTH`) training series."""
        series = np.asarray(series, dtype=np.float32)
        cases, channels, length = series.shape
        rng = np.random.default_rng(seed)
        values, bias_counts = dilations(length)
        combos = len(values) * len(TAPS)
        counts = (2 ** rng.uniform(0, np.log2(min(channels, MOST_CHANNELS) + 1), combos)).astype(np.int64)
        chosen = np.concatenate([rng.choice(channels, c, replace=False) for c in counts])
        quantiles = (np.arange(1, len(TAPS) * int(bias_counts.sum()) + 1) * _GOLDEN) % 1.0
        kernels = cls(counts, chosen, values, bias_counts, np.zeros(len(quantiles), dtype=np.float32))
        examples = rng.integers(cases, size=combos)
        biases, start = [], 0
        for j, (dilation, many) in enumerate(zip(values, bias_counts)):
            sums = _sums(series, int(dilation), kernels._masks(j, channels))
            for k in range(len(TAPS)):
                biases.append(np.quantile(sums[k, examples[j * len(TAPS) + k]], quantiles[start:start + many]))
                start += many
        kernels.biases = np.concatenate(biases).astype(np.float32)
        return kernels

    def _masks(self, j: int, channels: int) -> np.ndarray:
        """Which channels each kernel at dilation index ``j`` sums: (kernels, channels) float32."""
        if (j, channels) not in self._masks_at:
            ends = np.cumsum(self.channel_counts)
            masks = np.zeros((len(TAPS), channels), dtype=np.float32)
            for k in range(len(TAPS)):
                combo = j * len(TAPS) + k
                masks[k, self.channels[ends[combo] - self.channel_counts[combo]:ends[combo]]] = 1.0
            self._masks_at[j, channels] = masks
        return self._masks_at[j, channels]

    def transform(self, series: np.ndarray) -> np.ndarray:
        """Features of (cases, channels, length) series: (cases, features) float32, each the share
        of a kernel's sums above one of its biases (over the whole zero-padded series for every
        other kernel and dilation, over the part without padding for the rest)."""
        series = np.asarray(series, dtype=np.float32)
        cases, channels, length = series.shape
        out, start = [], 0
        for j, (dilation, many) in enumerate(zip(self.dilations, self.bias_counts)):
            sums = _sums(series, int(dilation), self._masks(j, channels))  # (kernels, cases, length)
            padding = 4 * int(dilation)
            biases = self.biases[start:start + len(TAPS) * many].reshape(len(TAPS), many)
            block = np.empty((len(TAPS), cases, many), dtype=np.float32)
            for parity, span in ((0, slice(None)), (1, slice(padding, length - padding))):
                kernels = np.arange(len(TAPS))[(j + np.arange(len(TAPS))) % 2 == parity]
                values = sums[kernels][:, :, span]  # (kernels, cases, points)
                for first in range(0, cases, 32):  # a few cases at a time: the comparisons stay small
                    chunk = values[:, first:first + 32, :, None] > biases[kernels][:, None, None, :]
                    block[kernels, first:first + 32] = chunk.mean(axis=2)
            out.append(block.transpose(1, 0, 2).reshape(cases, -1))
            start += len(TAPS) * many
        return np.concatenate(out, axis=1)


def balanced(labels) -> np.ndarray:
    """Sample weights that give every class the same total (scikit-learn's ``class_weight="balanced"``):
    without them a class with fewer samples (the left-out sample's, in leave-one-out) is named less."""
    labels = np.asarray(labels)
    names, counts = np.unique(labels, return_counts=True)
    per = dict(zip(names.tolist(), (len(labels) / (len(names) * counts)).tolist()))
    return np.array([per[label] for label in labels.tolist()])


def _centred(gram: np.ndarray, weights: np.ndarray, cross: np.ndarray | None = None) -> np.ndarray:
    """Inner products of the features less their weighted mean, from the Gram matrix of the
    samples (and ``cross``, other cases' products with the samples: those rows instead)."""
    total = weights.sum()
    means = gram @ weights / total  # each sample's product with the mean
    middle = weights @ means / total  # the mean's with itself
    if cross is None:
        return gram - means[None, :] - means[:, None] + middle
    return cross - (cross @ weights / total)[:, None] - means[None, :] + middle


def _ridge(gram: np.ndarray, targets: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Weighted ridge regression with an intercept, in its dual form over the samples' Gram matrix:
    the penalty among :data:`ALPHAS` whose closed-form leave-one-out squared error is least; returns
    the dual weights (cases, targets) that turn a case's centred products with the samples into
    its scores less the intercept, the targets' weighted mean (the intercept), and the penalty."""
    root = np.sqrt(weights)
    mean = weights @ targets / weights.sum()
    scaled = root[:, None] * (targets - mean)
    eigen, vectors = np.linalg.eigh(root[:, None] * _centred(gram, weights) * root[None, :])
    eigen = np.clip(eigen, 0.0, None)
    projected = vectors.T @ scaled
    best = None
    for alpha in ALPHAS:
        hat = weights / weights.sum() + (vectors ** 2) @ (eigen / (eigen + alpha))
        residual = vectors @ ((alpha / (eigen + alpha))[:, None] * projected)
        error = float(np.sum((residual / (1.0 - hat)[:, None]) ** 2))
        if best is None or error < best[0]:
            best = (error, alpha)
    alpha = best[1]
    return root[:, None] * (vectors @ ((1.0 / (eigen + alpha))[:, None] * projected)), mean, alpha


class Rocket:
    """MiniRocket features of a stretch's plain track and a ridge classifier over them (one-vs-rest
    targets of +1 and -1, features over their spread, classes weighed alike), estimator-style: :meth:`fit`, then
    :meth:`decision`; the leave-one-out counts of :meth:`fit` say how it names the samples left out."""

    def fit(self, tracks: list[np.ndarray], labels: list[str], groups: list | None = None) -> "Rocket":
        """``tracks``: the samples' plain tracks, (frames, channels) each; ``labels``: their
        classes; ``groups``: what leave-one-out leaves out at once (each sample alone by default)."""
        self.classes_ = sorted(set(labels))
        self.fingerprint_ = fingerprint(tracks, labels, groups)
        series = np.stack([resampled(t) for t in tracks])
        self.kernels_ = Kernels.fit(series)
        features = self.kernels_.transform(series).astype(np.float64)
        spread = features.std(axis=0)
        self.scale_ = np.where(spread > 0, spread, 1.0)
        scaled = features / self.scale_
        targets = np.where(np.array(labels)[:, None] == np.array(self.classes_)[None, :], 1.0, -1.0)
        gram = scaled @ scaled.T
        weights = balanced(labels)
        dual, mean_target, self.alpha_ = _ridge(gram, targets, weights)
        mean = weights @ scaled / weights.sum()
        coef = (scaled - mean).T @ dual  # (features, classes)
        self.weights_ = (coef / self.scale_[:, None]).astype(np.float32)
        self.intercept_ = mean_target - mean @ coef
        self.leave_one_out_ = self._leave_one_out(gram, targets, labels, groups or list(range(len(labels))))
        return self

    def _leave_one_out(self, gram, targets, labels, groups) -> dict[str, list[int]]:
        """Per class, [samples named right, samples] when each group is left out and the ridge
        refitted on the rest (the kernels and the features' spread stay those of every sample);
        samples of a class with no other sample left are not counted."""
        out = {c: [0, 0] for c in self.classes_}
        self.picks_ = {}  # sample -> index of the class it was named, left out (not saved)
        groups = np.array(groups, dtype=object)
        labels = np.array(labels)
        for group in dict.fromkeys(groups.tolist()):
            out_ = groups == group
            rest = ~out_
            known = set(labels[rest])
            if len(known) < 2:
                continue
            sub, weights = gram[np.ix_(rest, rest)], balanced(labels[rest])
            dual, mean_target, _ = _ridge(sub, targets[rest], weights)
            decision = _centred(sub, weights, gram[np.ix_(out_, rest)]) @ dual + mean_target
            decision[:, [c not in known for c in self.classes_]] = -np.inf
            for i, label, row in zip(np.flatnonzero(out_), labels[out_], decision):
                if label in known:
                    self.picks_[int(i)] = int(np.argmax(row))
                    out[label][0] += int(self.classes_[self.picks_[int(i)]] == label)
                    out[label][1] += 1
        return out

    def decision(self, track: np.ndarray) -> np.ndarray:
        """The classifier's score of each class (:attr:`classes_`) for one plain track: (classes,)."""
        return self.decisions([track])[0]

    def decisions(self, tracks: list[np.ndarray]) -> np.ndarray:
        """:meth:`decision` of several plain tracks, transformed together (a transform's cost is
        mostly per call): (tracks, classes)."""
        features = self.kernels_.transform(np.stack([resampled(t) for t in tracks]))
        return features.astype(np.float64) @ self.weights_ + self.intercept_

    def arrays(self) -> dict[str, np.ndarray]:
        """What a store saves of a fitted Rocket (:meth:`from_arrays` reads it back)."""
        k = self.kernels_
        counts = np.array([[r, t] for r, t in (self.leave_one_out_[c] for c in self.classes_)], dtype=np.int64)
        return {"classes": np.array(self.classes_), "fingerprint": np.array(self.fingerprint_),
                "channel_counts": k.channel_counts, "channels": k.channels, "dilations": k.dilations,
                "bias_counts": k.bias_counts, "biases": k.biases, "weights": self.weights_,
                "intercept": self.intercept_, "alpha": np.array(self.alpha_), "leave_one_out": counts}

    @classmethod
    def from_arrays(cls, arrays) -> "Rocket":
        rocket = cls()
        rocket.classes_ = [str(c) for c in arrays["classes"]]
        rocket.fingerprint_ = str(arrays["fingerprint"])
        rocket.kernels_ = Kernels(arrays["channel_counts"], arrays["channels"], arrays["dilations"],
                                  arrays["bias_counts"], arrays["biases"])
        rocket.weights_ = np.asarray(arrays["weights"], dtype=np.float32)
        rocket.intercept_ = np.asarray(arrays["intercept"], dtype=np.float64)
        rocket.alpha_ = float(arrays["alpha"])
        rocket.leave_one_out_ = {c: [int(r), int(t)] for c, (r, t) in zip(rocket.classes_, arrays["leave_one_out"])}
        if rocket.weights_.shape != (int(len(TAPS) * rocket.kernels_.bias_counts.sum()), len(rocket.classes_)):
            raise ValueError("the classifier's weights do not fit its kernels")
        return rocket
