"""The rocket decider: MiniRocket's transform checked against aeon's, the ridge classifier against
scikit-learn's, what a store saves of the recognizer's fit read back and never trusted when damaged."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import SAMPLES, sample_labels
from mocapclass.body.tracks import moving_span, plain_track
from mocapclass.store.learned import LearnedStore, shipped_background
from mocapclass.recognition.model import ClassLearner
from mocapclass.library.pipeline import read_features
from mocapclass.recognition import fitting
from mocapclass.recognition.recognizer import Recognizer
from mocapclass.recognition.rocket import ALPHAS, Kernels, Rocket, balanced, dilations, resampled

REFERENCE = Path(__file__).resolve().parent / "reference" / "aeon_minirocket.npz"


def best(recognition) -> str:
    return recognition.best.cls if recognition.best else "unknown"


def plain_tracks(names):
    out = []
    for name in names:
        take = read_features(str(SAMPLES / str(name)))
        out.append(plain_track(take, *moving_span(take.values)))
    return out


def test_transform_gives_aeons_features_with_aeons_kernels():
    """tests/reference/make_rocket_reference.py wrote aeon 1.6's MiniRocket fitted on four sample
    takes' plain tracks and its features; ours, given the same kernels, computes the same (a few
    shares differ by one point where a sum equals its bias to the last bit: aeon sums in another order)."""
    reference = np.load(REFERENCE)
    series = np.stack([resampled(t) for t in plain_tracks(reference["takes"])])
    assert np.allclose(series, reference["series"], atol=1e-5)  # the takes read as they did
    kernels = Kernels(*(reference[k] for k in ("channel_counts", "channels", "dilations", "bias_counts", "biases")))
    ours = kernels.transform(reference["series"])
    assert ours.shape == reference["features"].shape == (4, 9996)
    assert np.mean(ours == reference["features"]) > 0.999
    assert np.abs(ours - reference["features"]).mean() < 1e-4


def test_fitted_kernels_have_aeons_layout():
    series = np.stack([resampled(t) for t in plain_tracks(["xia_neutral_01_000.bvh", "m21_walk.bvh"])])
    kernels = Kernels.fit(series)
    reference = np.load(REFERENCE)
    assert np.array_equal(kernels.dilations, reference["dilations"])
    assert np.array_equal(kernels.bias_counts, reference["bias_counts"])
    assert len(kernels.channel_counts) == len(reference["channel_counts"])
    assert kernels.channel_counts.min() >= 1 and kernels.channel_counts.max() <= 9
    features = kernels.transform(series)
    assert features.shape == (2, 9996) and 0.0 <= features.min() and features.max() <= 1.0
    assert 0.3 < features.mean() < 0.7  # biases at quantiles of the sums: features spread around a half
    values, counts = dilations(64)
    assert np.array_equal(values, reference["dilations"]) and np.array_equal(counts, reference["bias_counts"])


def test_ridge_is_scikit_learns_balanced_ridge_classifier():
    sklearn = pytest.importorskip("sklearn.linear_model")
    rows = [r for r in sample_labels() if r["class"] in ("walk", "run", "jump")]
    tracks, labels = plain_tracks([r["file"] for r in rows]), [r["class"] for r in rows]
    rocket = Rocket().fit(tracks, labels)
    series = np.stack([resampled(t) for t in tracks])
    scaled = rocket.kernels_.transform(series).astype(np.float64) / rocket.scale_
    theirs = sklearn.RidgeClassifierCV(alphas=ALPHAS, class_weight="balanced").fit(scaled, labels)
    assert rocket.alpha_ == theirs.alpha_ and list(theirs.classes_) == rocket.classes_
    ours = np.array([rocket.decision(t) for t in tracks])
    assert np.allclose(ours, theirs.decision_function(scaled), atol=1e-4)
    # leave-one-out: the ridge refitted on the rest names each left-out sample as scikit-learn's does
    right = {c: [0, 0] for c in rocket.classes_}
    for i in range(len(labels)):
        rest = [j for j in range(len(labels)) if j != i]
        if labels.count(labels[i]) < 2:
            continue
        named = sklearn.RidgeClassifierCV(alphas=ALPHAS, class_weight="balanced").fit(
            scaled[rest], np.array(labels)[rest]).predict(scaled[i:i + 1])[0]
        right[labels[i]][0] += int(named == labels[i])
        right[labels[i]][1] += 1
    assert rocket.leave_one_out_ == right


def test_balanced_weights_give_each_class_the_same_total():
    weights = balanced(["a", "a", "a", "b"])
    assert np.allclose(weights, [2 / 3, 2 / 3, 2 / 3, 2.0]) and weights[:3].sum() == pytest.approx(weights[3])


def _segments(recognition):
    return [(s.cls, s.start_s, s.end_s, s.score) for s in recognition.segments]


def test_a_store_keeps_what_the_recognizer_measured_and_ignores_a_damaged_file(tmp_path, monkeypatch):
    """learn saves what the recognizer measured on the models (the rocket classifier in it) beside
    the XML; a recognizer over the store only loads it and answers as one that measured; a damaged
    file is a warning and recognition goes on (measured again); one measured on other models is
    not used."""
    rows = [r for r in sample_labels() if r["class"] in ("walk", "run")]
    store = tmp_path / "store"
    for cls in ("walk", "run"):
        files = [str(SAMPLES / r["file"]) for r in rows if r["class"] == cls]
        done = subprocess.run([sys.executable, "-m", "mocapclass", "learn", cls, *files, "--store", str(store)],
                              capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
    saved = [p for p in store.glob("fitted-*.npz") if p.name in LearnedStore(store).xml_path.read_text()]
    assert len(saved) == 1 and len(list(store.glob("fitted-*.npz"))) == 2  # and the version before's, kept for undo
    assert not list(store.glob("rocket-*.npz"))
    loaded = LearnedStore(store)
    models = loaded.load()
    kept = loaded.saved_fit()
    assert loaded.warnings == [] and kept is not None
    arrays = np.load(saved[0])
    measured = Recognizer(parameters=loaded.parameters()).fit(models, shipped_background())
    assert measured.fitted_.key == str(arrays["fingerprint"]) == kept.key
    assert np.array_equal(measured.rocket_.weights_, arrays["stretches.rocket.weights"])
    take = read_features(str(SAMPLES / "m21_walk.bvh"))
    with monkeypatch.context() as patch:
        patch.setattr(fitting, "measure", lambda *a: pytest.fail("a store's recognizer measured again"))
        recognizer = Recognizer(parameters=loaded.parameters()).fit(models, shipped_background(), kept)
    assert recognizer.rocket_ is not None and recognizer.leave_one_out() == measured.leave_one_out()
    assert recognizer.limits_ == measured.limits_ and recognizer.decider_ == measured.decider_
    fitted_now = Recognizer(parameters=loaded.parameters()).fit(models, shipped_background())
    assert _segments(recognizer.recognize(take)) == _segments(fitted_now.recognize(take))
    again = fitted_now.fitted_.arrays()
    assert set(again) == set(arrays.files)
    for key, value in again.items():  # the same up to the matrix products' last bits (thread counts)
        if value.dtype.kind in "fc":
            assert np.allclose(value, arrays[key], rtol=1e-6, atol=1e-9), key
        else:
            assert np.array_equal(value, arrays[key]), key
    others = dict(models)
    others.pop("run")
    assert Recognizer().fit(others, shipped_background()).fitted_.key != measured.fitted_.key
    saved[0].write_bytes(b"not a zip")
    damaged = LearnedStore(store)
    assert damaged.load() and damaged.saved_fit() is None and any("does not read" in w for w in damaged.warnings)
    done = subprocess.run([sys.executable, "-m", "mocapclass", "recognize", str(SAMPLES / "m21_walk.bvh"),
                           "--store", str(store)], capture_output=True, text=True)
    assert done.returncode == 0 and "does not read" in done.stderr and "walk" in done.stdout
    assert "Traceback" not in done.stderr


def test_a_store_of_format_3_keeps_its_rocket_classifier(tmp_path):
    """A store written before format 4 kept the rocket classifier alone in rocket-HASH.npz: it is
    read, and the recognizer uses it rather than fitting its own."""
    import shutil
    store = tmp_path / "store"
    shutil.copytree(Path(__file__).resolve().parents[1] / "learned", store)
    (saved,) = store.glob("fitted-*.npz")
    with np.load(saved) as arrays:
        kept = {k[len("stretches.rocket."):]: arrays[k] for k in arrays.files if k.startswith("stretches.rocket.")}
    kept["weights"] = kept["weights"] + np.float32(0.5)  # told apart from a classifier fitted now
    np.savez(store / "rocket-0123456789.npz", **kept)
    saved.unlink()
    xml = store / "learned_data.xml"
    xml.write_text(xml.read_text().replace('format="4"', 'format="3"').replace(f'fitted="{saved.name}"',
                                                                              'rocket="rocket-0123456789.npz"'))
    old = LearnedStore(store)
    models = old.load()
    kept_fit = old.saved_fit()
    assert old.warnings == [] and kept_fit.arrays is None and kept_fit.rocket is not None
    recognizer = Recognizer(parameters=old.parameters()).fit(models, shipped_background(), kept_fit)
    assert np.array_equal(recognizer.rocket_.weights_, kept["weights"])


def test_rocket_names_sample_takes_when_chosen():
    """Forced on a store of the samples (two takes a class or more), the rocket decider names
    whole sample takes of other rigs; the distance to the class named still scores the segment."""
    rows = [r for r in sample_labels() if r["class"] in ("walk", "run", "jump")]
    learn = [r for r in rows if not r["file"].startswith("xia_")]
    takes = [read_features(str(SAMPLES / r["file"])) for r in learn]
    models = ClassLearner(cyclic={"walk", "run"}).fit(takes, [r["class"] for r in learn]).models_
    recognizer = Recognizer(decider="rocket").fit(models, shipped_background())
    assert recognizer.decider_ == "rocket" and recognizer.rocket_ is not None
    named = {r["file"]: best(recognizer.recognize(read_features(str(SAMPLES / r["file"]))))
             for r in rows if r["file"].startswith("xia_")}
    truth = {r["file"]: r["class"] for r in rows if r["file"].startswith("xia_")}
    assert sum(named[f] == truth[f] for f in named) >= len(named) - 1, named


def test_a_fit_saved_by_another_version_is_refused_and_remade(tmp_path, monkeypatch):
    """The saved fit's key holds the package version: after an upgrade (the version changed here)
    the shipped store's fit is not used but measured again, answers alike, and kept in the store,
    so the next recognizer loads it."""
    import shutil
    store = LearnedStore(shutil.copytree(Path(__file__).resolve().parents[1] / "learned", tmp_path / "store"))
    take = read_features(str(SAMPLES / "xia_neutral_01_000.bvh"))
    before = store.recognizer()
    assert not before.remeasured_
    old_name = store.xml_path.read_text().split('fitted="')[1].split('"')[0]
    monkeypatch.setattr(fitting, "__version__", "99.0.0")
    other = store.recognizer(min_score=0.6)  # not the fit learn measures: used, not kept
    assert other.remeasured_ and old_name in store.xml_path.read_text()
    upgraded = store.recognizer()
    assert upgraded.remeasured_ and upgraded.fitted_.key != before.fitted_.key
    assert _segments(upgraded.recognize(take)) == _segments(before.recognize(take))
    assert old_name not in store.xml_path.read_text() and not (store.directory / old_name).exists()
    with monkeypatch.context() as patch:
        patch.setattr(fitting, "measure", lambda *a: pytest.fail("the remade fit was not kept"))
        again = store.recognizer()
    assert again.fitted_.key == upgraded.fitted_.key and not again.remeasured_
