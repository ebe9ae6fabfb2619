"""Every registered decider passes the same contract, on the shipped store's real samples and real
stretches of the sample takes: fit returns itself, its classes are the samples', its probabilities
are probabilities that name what its decision names, a clone from its parameters fit again answers
the same, and so does one restored from what a store keeps of it."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SAMPLES
from mocapclass.body.tracks import moving_span, motion_track, plain_track
from mocapclass.library.pipeline import read_features
from mocapclass.recognition.deciders import DECIDERS, Decider, Evidence
from mocapclass.recognition.stretches import StretchClassifier
from mocapclass.store.learned import LearnedStore, shipped_background

STORE = SAMPLES.parent.parent / "learned"


@pytest.fixture(scope="module")
def fitted():
    models = LearnedStore(STORE).load()
    classifier = StretchClassifier().fit(models, shipped_background().tracks)
    takes = [read_features(str(p)) for p in sorted(SAMPLES.glob("*.bvh"))[:8]]
    evidence = []
    for take in takes:
        first, last = moving_span(take.values)
        track = motion_track(take, first, last)
        posteriors = {n: float(np.log(1.0 / (1 + k))) for k, n in enumerate(classifier.classes_)}
        evidence.append(Evidence(classifier.distances(track), plain_track(take, first, last), posteriors))
        evidence.append(Evidence(classifier.distances(track)))  # no plain track made, no posteriors
    return classifier, evidence


def test_the_registry_names_each_decider_by_its_own_name():
    assert list(DECIDERS) == ["fused", "track", "plain", "rocket"]
    assert all(issubclass(kind, Decider) and kind.name == name for name, kind in DECIDERS.items())


@pytest.mark.parametrize("name", list(DECIDERS))
def test_a_decider_keeps_the_contract(fitted, name):
    classifier, evidence = fitted
    samples = classifier.decider_samples_
    kind = DECIDERS[name]
    assert kind.applies(samples)
    decider = kind(**kind().get_params())
    assert decider.fit(samples) is decider
    assert decider.classes_ == classifier.classes_
    for n, (right, counted) in decider.left_out_.items():
        assert n in decider.classes_ and 0 <= right <= counted <= samples.labels.count(n)
    clone = type(decider)(**decider.get_params()).fit(samples)
    restored = type(decider)(**decider.get_params()).restore(samples, decider.left_out_, decider.arrays())
    assert clone.left_out_ == decider.left_out_ == restored.left_out_
    for ev in evidence:
        proba = decider.predict_proba(ev)
        assert proba.shape == (len(decider.classes_),) and np.all(proba >= 0) and np.isclose(proba.sum(), 1.0)
        decision = decider.decision(ev)
        assert int(np.argmax(proba)) == int(np.argmax(decision))
        assert np.array_equal(decision, clone.decision(ev)) and np.array_equal(decision, restored.decision(ev))
        assert np.array_equal(decider.measured(ev), restored.measured(ev))


def test_the_store_s_choice_is_made_over_the_registered_deciders(fitted):
    """Each candidate's leave-one-out is what the store chooses by, and the chosen one names."""
    classifier, evidence = fitted
    assert set(classifier.leave_one_out_) == set(classifier.candidates_) <= set(DECIDERS)
    assert classifier.chosen_ is classifier.candidates_[classifier.decider_]
    for ev in evidence:
        cls, distance = classifier.likeliest(None, ev.log_posteriors, assessed=(ev.distances, ev.distances, ev))
        assert cls == classifier.classes_[int(np.argmax(classifier.chosen_.decision(ev)))]
        assert distance == ev.distances[classifier.classes_.index(cls)]
    forced = StretchClassifier(decider="plain").fit(LearnedStore(STORE).load(), [])
    assert forced.decider_ == "plain" and forced.uses_plain()

