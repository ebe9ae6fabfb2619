"""Class models: combining samples, importances, the estimator-style learner."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from conftest import SAMPLES, sample_labels
from mocapclass.body.layout import FEATURE_COUNT, GROUPS, group_slices
from mocapclass.library.pipeline import read_features
from mocapclass.recognition.model import ClassLearner, combine

GROUP_NAMES = [g for g, _ in GROUPS]


def _sample_takes(label):
    return [read_features(str(SAMPLES / r["file"])) for r in sample_labels() if r["class"] == label]


def test_combine_averages_vectors_and_rescales_them_to_the_mean_length():
    samples = np.zeros((2, 1, FEATURE_COUNT))
    knee = group_slices()["left_shin"]
    samples[0, 0, knee.start:knee.start + 3] = [1, 0, 0]
    samples[1, 0, knee.start:knee.start + 3] = [0, 3, 0]
    samples[:, 0, group_slices()["angles"].start] = [1.0, 2.0]  # an angle: averaged as a number
    model = combine(samples)[0]
    vector = model[knee.start:knee.start + 3]
    assert np.isclose(np.linalg.norm(vector), 2.0)  # mean of lengths 1 and 3
    assert np.allclose(vector / np.linalg.norm(vector), np.array([1, 3, 0]) / np.sqrt(10))
    assert model[group_slices()["angles"].start] == 1.5


def test_learner_fits_one_model_per_label():
    takes = _sample_takes("walk") + _sample_takes("run")
    labels = ["walk"] * 6 + ["run"] * 6
    learner = ClassLearner(keyposes="reversal")
    assert learner.fit(takes, labels) is learner
    assert set(learner.models_) == {"walk", "run"}
    walk = learner.models_["walk"]
    assert walk.key_poses.shape == (walk.length, FEATURE_COUNT) and walk.length >= 10
    assert np.all(np.diff(walk.times_s) >= 0)
    assert walk.importances.max() == 1.0 and walk.importances.min() > 0
    assert len(walk.exemplars) == 6 and all(0 < e.score <= 1 for e in walk.exemplars)
    assert walk.extractor == "reversal" and walk.extractor_params["tau"] == 0.06
    assert 1.0 < walk.duration_s < 7.0


def test_cluster_extractor_learns_too():
    model = ClassLearner(keyposes="cluster", delta=0.15).fit(_sample_takes("jump"), ["jump"] * 6).models_["jump"]
    assert model.extractor == "cluster" and model.extractor_params == {"delta": 0.15}
    assert model.length >= 3


def _assert_legs_above_toes(model):
    weight = dict(zip(GROUP_NAMES, model.importances))
    legs = [weight[f"{side}_{part}"] for side in ("left", "right") for part in ("shin", "foot")]
    toes = [weight["left_toe"], weight["right_toe"]]
    assert min(legs) > max(toes), model.ranked_importances()


def test_importances_rank_legs_above_toes_on_sample_walks():
    _assert_legs_above_toes(ClassLearner().fit(_sample_takes("walk"), ["walk"] * 6).models_["walk"])


def test_importances_rank_legs_above_toes_on_shared_walks(shared):
    with open(shared / "labels.csv", newline="") as f:
        files = [r["file"] for r in csv.DictReader(f) if r["class"] == "walk" and r["file"].endswith(".bvh")]
    takes = [read_features(str(shared / name)) for name in files]
    for keyposes in ("reversal", "cluster"):
        _assert_legs_above_toes(ClassLearner(keyposes=keyposes).fit(takes, ["walk"] * len(takes)).models_["walk"])


def test_bad_fit_arguments():
    with pytest.raises(ValueError, match="2 takes but 1 labels"):
        ClassLearner().fit(_sample_takes("run")[:2], ["run"])
    with pytest.raises(ValueError, match="no takes"):
        ClassLearner().fit([], [])
