"""The discriminant over learned classes: window descriptors, and telling real classes apart."""

from __future__ import annotations

import numpy as np

from conftest import sample, sample_labels
from mocapclass.recognition.discriminant import Discriminant, describe, describe_windows
from mocapclass.library.pipeline import read_features
from mocapclass.body.keyposes import make_extractor
from mocapclass.recognition.model import trim_still


def test_window_descriptors_equal_describing_each_window():
    rng = np.random.default_rng(0)
    values = rng.normal(size=(40, 100))
    times = np.cumsum(rng.uniform(0.05, 0.3, size=40))
    starts = rng.integers(0, 40, size=40)
    ends = np.maximum(starts, rng.integers(0, 40, size=40))
    fast = describe_windows(values, times, starts, ends)
    for k in range(40):
        assert np.allclose(fast[k], describe(values[starts[k]:ends[k] + 1], times[starts[k]:ends[k] + 1]), atol=1e-6)  # sqrt of rounding


def test_posteriors_are_probabilities_and_follow_the_separating_feature():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(30, 6))
    b = rng.normal(size=(30, 6))
    b[:, 2] += 4.0  # only feature 2 tells the classes apart; the others are noise
    disc = Discriminant().fit({"a": a, "b": b})
    probe = np.zeros((2, 6))
    probe[1, 2] = 4.0
    posterior = np.exp(disc.log_posteriors(probe))
    assert np.allclose(posterior.sum(axis=1), 1.0)
    assert posterior[0, 0] > 0.9 and posterior[1, 1] > 0.9


def test_sample_takes_told_apart_when_each_is_left_out():
    """Walk, run and jump of five skeletons (data/samples): each take, left out of the fit, is
    given its own class by the discriminant over its moving key poses."""
    extractor = make_extractor("reversal")
    rows = sample_labels()
    described = []
    for row in rows:
        kp = extractor.extract(read_features(str(sample(row["file"]))))
        described.append(describe(*trim_still(kp.values, kp.times_s)))
    described = np.array(described)
    classes = np.array([row["class"] for row in rows])
    right = 0
    for k in range(len(rows)):
        keep = np.arange(len(rows)) != k
        disc = Discriminant().fit({c: described[keep & (classes == c)] for c in ("walk", "run", "jump")})
        right += disc.classes_[int(np.argmax(disc.log_posteriors(described[k:k + 1])))] == classes[k]
    assert right >= 15, f"{right} of {len(rows)}"
