"""The learned store: exact round trips, replacing one class, nesting, validation, no damage on failure."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from lxml import etree

from conftest import SAMPLES, sample, sample_labels
from mocapclass import MocapFormatError
from mocapclass.store import learned as store_module
from mocapclass.store import motion_file
from mocapclass.library.pipeline import read_features
from mocapclass.store.learned import STORE_DTD, LearnedStore, split_class_path
from mocapclass.store.motion_file import read_model
from mocapclass.recognition.model import ClassLearner
from mocapclass.library.pipeline import learn_class


@pytest.fixture(scope="module")
def models():
    rows = sample_labels()
    takes = [read_features(str(SAMPLES / r["file"])) for r in rows]
    return ClassLearner().fit(takes, [r["class"] for r in rows]).models_


def _assert_equal(a, b):
    assert a.name == b.name and a.cyclic == b.cyclic and a.extractor == b.extractor
    assert a.extractor_params == b.extractor_params and a.bone_lengths == b.bone_lengths
    assert a.duration_s == b.duration_s and a.learning_time_s == b.learning_time_s
    assert np.array_equal(a.key_poses, b.key_poses) and np.array_equal(a.times_s, b.times_s)
    assert np.array_equal(a.importances, b.importances)
    assert len(a.exemplars) == len(b.exemplars)
    for x, y in zip(a.exemplars, b.exemplars):
        assert x.source == y.source and x.score == y.score
        assert np.array_equal(x.key_poses.frames, y.key_poses.frames)
        assert np.array_equal(x.key_poses.values, y.key_poses.values)
        assert x.key_poses.rate_hz == y.key_poses.rate_hz and x.key_poses.duration_s == y.key_poses.duration_s


def _validate(store):
    tree = etree.parse(str(store.xml_path))
    assert tree.docinfo.system_url == STORE_DTD
    assert etree.DTD(str(store.directory / STORE_DTD)).validate(tree)


def test_round_trip_gives_equal_models(tmp_path, models):
    store = LearnedStore(tmp_path / "learned")
    for name, model in models.items():
        store.save(name, model)
    _validate(store)
    loaded = store.load()
    assert set(loaded) == {"walk", "run", "jump"}
    for name, model in models.items():
        _assert_equal(loaded[name], model)


def test_relearning_replaces_only_that_class(tmp_path, models):
    store = LearnedStore(tmp_path)
    for name, model in models.items():
        store.save(name, model)
    before = {p.name: p.read_bytes() for p in tmp_path.glob("*.motion")}
    old_walk = next(n.data_file for n in store.classes() if n.path == "walk")
    store.save("walk", models["run"])  # a different model under the same name
    after = {p.name: p.read_bytes() for p in tmp_path.glob("*.motion")}
    assert before == {k: v for k, v in after.items() if k in before}  # the old walk kept with the version before
    assert LearnedStore(tmp_path).check()[1] == []  # which undo restores: no file unused
    loaded = store.load()
    _assert_equal(loaded["walk"], models["run"])
    _assert_equal(loaded["jump"], models["jump"])
    assert [n.path for n in store.classes()] == ["walk", "run", "jump"]  # order kept
    store.save("jump", models["walk"])  # the next change: the version holding the old walk goes
    assert not (tmp_path / old_walk).exists() and not (tmp_path / (old_walk + ".npz")).exists()


def test_nested_and_cyclic_classes_round_trip(tmp_path, models):
    store = LearnedStore(tmp_path)
    walk = dataclasses.replace(models["walk"], cyclic=True)
    store.save("walk", walk)
    store.save("walk/step_left", models["run"])
    store.save("dance/salsa/basic", models["jump"])  # parents are created without models
    _validate(store)
    tree = store.classes()
    assert [(n.path, n.cyclic, n.length) for n in store.flat()] == [
        ("walk", True, walk.length), ("walk/step_left", False, models["run"].length),
        ("dance", False, None), ("dance/salsa", False, None), ("dance/salsa/basic", False, models["jump"].length)]
    assert tree[0].children[0].name == "step_left"
    assert set(store.load()) == {"walk", "walk/step_left", "dance/salsa/basic"}
    store.save("walk", models["jump"])  # relearning the parent keeps its nested class
    assert "walk/step_left" in store.load()
    assert store.forget("walk") == ["walk", "walk/step_left"]
    assert set(store.load()) == {"dance/salsa/basic"}
    assert len(list(tmp_path.glob("*.motion"))) == 3  # walk's and step_left's kept with the version before
    store.undo()
    assert set(store.load()) == {"walk", "walk/step_left", "dance/salsa/basic"}
    store.forget("walk")
    store.save("dance/salsa/basic", models["jump"])  # the next change: nothing names the forgotten classes' files
    assert len(list(tmp_path.glob("*.motion"))) == 1
    assert store.forget("nope") == []


def test_class_names():
    assert split_class_path("walk/step_left") == ["walk", "step_left"]
    for bad in ("", "a b", "walk//x", "../x", "wälk?"):
        with pytest.raises(ValueError, match="bad class name"):
            split_class_path(bad)


def test_damaged_class_is_named_and_the_others_still_load(tmp_path, models):
    store = LearnedStore(tmp_path)
    store.save("walk", models["walk"])
    data = store.save("run", models["run"])
    text = data.read_text()
    lines = text.splitlines()
    bad_line = next(i for i, line in enumerate(lines) if line.startswith("frame 2 time"))
    lines[bad_line + 3] = lines[bad_line + 3].rsplit(" ", 1)[0] + " nan"
    data.write_text("\n".join(lines) + "\n")
    assert set(store.load()) == {"walk"}
    problem = store.damaged["run"]
    assert problem.path == str(data) and problem.line == bad_line + 4
    data.write_text(text[:len(text) // 2])  # truncated
    assert set(store.load()) == {"walk"} and "run" in store.damaged
    data.unlink()
    assert set(store.load()) == {"walk"} and "missing" in str(store.damaged["run"])
    classes, unused = store.check()
    assert dict(classes)["walk"] is None and "missing" in dict(classes)["run"] and unused == []
    data.write_text(text)
    assert set(store.load()) == {"walk", "run"} and not store.damaged

    xml = store.xml_path.read_text()
    store.xml_path.write_text(xml.replace(f'length="{models["run"].length}"', 'length="3"'))
    store.load()
    assert "key poses but learned_data.xml says 3" in str(store.damaged["run"])
    store.xml_path.write_text(xml.replace("<motion_object", "<motion_thing"))
    with pytest.raises(MocapFormatError, match="does not match learned_data.dtd") as info:
        store.load()
    assert info.value.line is not None
    data.write_text(text.replace("mocapclass-motion-object 4", "mocapclass-motion-object 9"))
    store.xml_path.write_text(xml)
    with pytest.raises(MocapFormatError, match="format 9 is not 4"):
        read_model(data)


def test_a_failed_save_leaves_the_store_as_it_was(tmp_path, models, monkeypatch):
    store = LearnedStore(tmp_path)
    store.save("walk", models["walk"])
    store.load()  # with the data file's binary copy
    files_before = sorted(p.name for p in tmp_path.iterdir())
    xml_before = store.xml_path.read_bytes()

    def fail_on_xml(path, data, real=store_module.write_atomic):
        if str(path).endswith(".xml"):
            raise OSError(28, "No space left on device")
        real(path, data)

    monkeypatch.setattr(store_module, "write_atomic", fail_on_xml)
    with pytest.raises(OSError):
        store.save("walk", models["run"])
    monkeypatch.undo()
    assert store.xml_path.read_bytes() == xml_before
    _assert_equal(store.load()["walk"], models["walk"])
    assert sorted(p.name for p in tmp_path.iterdir()) == files_before


def test_a_class_of_one_take_saves_and_loads(tmp_path):
    model, _ = learn_class("walk", [str(sample("m21_walk.bvh"))], cyclic=True)
    assert np.isnan(model.exemplars[0].score)  # no other sample to score it
    store = LearnedStore(tmp_path)
    store.save("walk", model)
    loaded = store.load()
    assert not store.damaged and np.isnan(loaded["walk"].exemplars[0].score)


def test_a_data_file_reads_back_from_its_binary_copy_only_while_its_text_is_unchanged(tmp_path, models):
    """The binary copy beside a data file gives the model its text gives (every field, the same
    types); a damaged copy is a warning and the text is parsed; a copy of other text is not used."""
    import shutil
    from mocapclass.recognition.model import fingerprint
    store = LearnedStore(tmp_path / "store")
    data = store.save("walk", models["walk"])
    copy = data.with_name(data.name + ".npz")
    assert copy.exists()  # saving writes it
    copy.unlink()
    parsed = LearnedStore(store.directory).load()["walk"]  # parsing makes the copy where it is missing
    assert copy.exists()
    cached = motion_file.load_model(data)
    _assert_equal(cached, parsed)
    for a, b in zip(cached.exemplars, parsed.exemplars):
        assert np.array_equal(a.track, b.track) and np.array_equal(a.plain, b.plain) and a.rig == b.rig
    assert fingerprint(cached) == fingerprint(parsed)  # what the saved fit is found by
    copy.write_bytes(b"not a zip")
    warnings = []
    _assert_equal(motion_file.load_model(data, warnings), parsed)
    assert len(warnings) == 1 and "does not read" in warnings[0]
    other = store.save("run", models["run"])
    motion_file.load_model(other)
    shutil.copy(other.with_name(other.name + ".npz"), copy)  # run's copy beside walk's text
    _assert_equal(motion_file.load_model(data), parsed)
    assert store.forget("run") == ["run"] and other.with_name(other.name + ".npz").exists()  # kept for undo
    store.save("walk", models["run"])  # the next change: nothing names run's files
    assert not other.exists() and not other.with_name(other.name + ".npz").exists()
