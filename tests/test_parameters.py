"""The operating point: one Parameters object, passed to the recognizer, kept in a store and read
back by the commands that recognize with it."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import SAMPLES, sample_labels
from mocapclass import Classifier
from mocapclass.store.learned import LearnedStore, shipped_background
from mocapclass.parameters import DEFAULT, Parameters
from mocapclass.library.pipeline import read_features
from mocapclass.recognition.recognizer import Recognizer


def test_parameters_read_back_from_text_and_refuse_unknown_names():
    assert Parameters.from_strings(DEFAULT.as_strings()) == (DEFAULT, [])
    changed, ignored = Parameters.from_strings({"merge_ratio": "1.3", "tempo_factors": "0.8 1.25", "min_lead": "3"})
    assert (changed.merge_ratio, changed.tempo_factors, changed.min_lead, ignored) == (1.3, (0.8, 1.25), 3, [])
    kept, ignored = Parameters.from_strings({"min_lead": "2.5", "no_such": "1", "gap_s": "soon"})
    assert kept == DEFAULT and len(ignored) == 3 and any("no_such" in i for i in ignored)
    with pytest.raises(ValueError, match="no recognition parameter"):
        DEFAULT.with_(no_such=1.0)
    assert all(unit and doc for _, _, unit, doc in DEFAULT.items())


def test_the_recognizer_decides_by_its_parameters():
    """A real take: with the defaults the shipped model finds its walk; with a shortest segment of
    1000 s and no stretch judged whole within the limit, nothing is reported."""
    models = LearnedStore(SAMPLES.parent.parent / "learned").load()
    take = read_features(str(SAMPLES / "xia_neutral_01_000.bvh"))
    assert Recognizer().fit(models, shipped_background()).recognize(take).best.cls == "walk"
    strict = Recognizer(parameters=DEFAULT.with_(min_segment_s=1000.0, limit_factor=0.0)).fit(models, shipped_background())
    assert strict.parameters.min_segment_s == 1000.0 and strict.recognize(take).segments == []
    with pytest.raises(TypeError, match="parameters"):
        Recognizer(parameters={"gap_s": 2.0}).fit(models)


def test_a_store_keeps_the_operating_point_it_was_measured_at(tmp_path):
    rows = [r for r in sample_labels() if r["class"] in ("walk", "run")]
    point = DEFAULT.with_(merge_ratio=1.0, tempo_factors=(0.8, 1.25))
    store = Classifier(cyclic=True, parameters=point).fit([SAMPLES / r["file"] for r in rows],
                                                            [r["class"] for r in rows]).save(tmp_path / "store")
    assert LearnedStore(store.directory).parameters() == point
    assert Classifier.from_store(store.directory).recognizer.parameters_ == point
    # learning more through the CLI keeps them; a name this version does not know is a warning
    learned = subprocess.run([sys.executable, "-m", "mocapclass", "learn", "jump", "--store", str(store.directory),
                              str(SAMPLES / "xia_neutral_16_000.bvh")], capture_output=True, text=True)
    assert learned.returncode == 0, learned.stderr
    assert LearnedStore(store.directory).parameters() == point
    xml = store.xml_path.read_text()
    store.xml_path.write_text(re.sub(r'<parameter name="gap_s" value="[^"]*"', '<parameter name="later_gap_s" value="3"', xml))
    done = subprocess.run([sys.executable, "-m", "mocapclass", "recognize", str(SAMPLES / "m21_walk.bvh"),
                           "--store", str(store.directory)], capture_output=True, text=True)
    assert done.returncode == 0 and "unknown recognition parameter 'later_gap_s' ignored" in done.stderr
    assert "walk" in done.stdout


def test_the_shipped_model_was_measured_at_the_default_operating_point():
    """scripts/build_default_model.py measured the shipped store at the defaults, with the shipped
    background: a default or the background changed without rebuilding it would show its figures
    for another operating point, and every recognizer over it would measure again."""
    shipped = LearnedStore(SAMPLES.parent.parent / "learned")
    models = shipped.load()
    saved = shipped.saved_fit()
    assert shipped.parameters() == DEFAULT and shipped.warnings == []
    recognizer = Recognizer().fit(models, shipped_background(), saved)
    assert recognizer.fitted_.key == saved.key and not recognizer.remeasured_
