"""Composite motions: a class's body parts, layered takes, and walking while gesturing found as both.

Real captures only (data/samples/gestures: Bandai-Namco's bye and guide of one style to learn, a
walk and the same gestures of another style to layer into walking while gesturing)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from conftest import ROOT, SAMPLES, run_cli
from mocapclass.errors import MocapFormatError
from mocapclass.body.layout import lane_of, parse_parts
from layering import arm_joints, layered
from mocapclass.store.learned import LearnedStore, shipped_background
from mocapclass.recognition.model import class_parts
from mocapclass.outputs.records import mpeg7_tree, text_lines
from mocapclass.library.pipeline import learn_class, read_features
from mocapclass.recognition.recognizer import Recognizer
from mocapclass.io.takes import read_take

GESTURES = SAMPLES / "gestures"
ARMS = {"left_arm", "right_arm"}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """The shipped walk, run and jump, with bye and guide learned from one take each (style normal)."""
    folder = tmp_path_factory.mktemp("store")
    shutil.copytree(ROOT / "learned", folder, dirs_exist_ok=True)
    store = LearnedStore(folder)
    for name in ("bye", "guide"):
        model, _ = learn_class(name, [str(GESTURES / f"dataset-1_{name}_normal_001.bvh")])
        store.save(name, model)
    return store


@pytest.fixture(scope="module")
def recognizer(store):
    return Recognizer().fit(store.load(), shipped_background())


@pytest.fixture(scope="module")
def layered_takes(tmp_path_factory):
    """The angry walk's lower body with the angry bye's, and the angry guide's, arms."""
    folder = tmp_path_factory.mktemp("layered")
    out = {}
    for gesture in ("bye", "guide"):
        out[gesture] = folder / f"walk+{gesture}.bvh"
        layered(GESTURES / "dataset-1_walk_angry_001.bvh", GESTURES / f"dataset-1_{gesture}_angry_001.bvh", out[gesture])
    return out


def test_body_parts_are_learned_from_the_samples(store):
    models = store.load()
    parts = {name: class_parts(model) for name, model in models.items()}
    assert parts["walk"] == ("legs",) and parts["run"] == ("legs",)  # the arm swing follows the steps
    assert {"legs", "left_arm", "right_arm"} <= set(parts["jump"])  # a jump's arms lead: whole body
    assert parts["bye"] == ("right_arm",) and parts["guide"] == ("right_arm",)
    assert lane_of(parts["walk"]) == "lower" and lane_of(parts["bye"]) == "upper" and lane_of(parts["jump"]) is None
    assert {n.path: n.parts for n in store.flat()}["bye"] == ("right_arm",)  # kept in the store's XML


def test_parse_parts_names_the_bad_part():
    assert parse_parts("legs, arms") == ("legs", "left_arm", "right_arm")
    with pytest.raises(ValueError, match="not a body part: hands"):
        parse_parts("legs,hands")


def test_layered_take_moves_its_arms_as_one_take_and_the_rest_as_the_other(layered_takes):
    lower, _ = read_take(GESTURES / "dataset-1_walk_angry_001.bvh")
    upper, _ = read_take(GESTURES / "dataset-1_bye_angry_001.bvh")
    both, mapping = read_take(layered_takes["bye"])
    frames = min(lower.motion.frame_count, upper.motion.frame_count)
    assert both.motion.frame_count == frames and both.skeleton.names == lower.skeleton.names
    skeleton, starts = both.skeleton, both.skeleton.channel_starts
    arms = set(arm_joints(skeleton, mapping))
    assert {skeleton.names[j] for j in arms} >= {"Shoulder_L", "Hand_L", "Shoulder_R", "Hand_R"}
    assert not arms & {skeleton.index(n) for n in ("Hips", "Spine", "Chest", "Neck", "Head", "UpperLeg_L", "Foot_R")}
    for j in range(skeleton.joint_count):
        columns = slice(starts[j], starts[j] + len(skeleton.channels[j]))
        source = upper if j in arms else lower
        assert np.allclose(both.motion.values[:, columns], source.motion.values[:frames, columns], atol=1e-5)


def test_layering_needs_one_rig(tmp_path):
    with pytest.raises(MocapFormatError, match="layering needs one rig"):
        layered(GESTURES / "dataset-1_walk_angry_001.bvh", SAMPLES / "m21_walk.bvh", tmp_path / "out.bvh")


def _overlap(a, b) -> int:
    return max(0, min(a.end_frame, b.end_frame) - max(a.start_frame, b.start_frame) + 1)


@pytest.mark.parametrize("gesture", ["bye", "guide"])
def test_walking_while_gesturing_is_found_as_walk_and_a_gesture_on_the_arm(recognizer, layered_takes, gesture):
    result = recognizer.recognize(read_features(str(layered_takes[gesture])))
    walks = [s for s in result.segments if s.class_path == "walk"]
    gestures = [s for s in result.segments if s.class_path in ("bye", "guide")]
    assert result.best.cls == "walk" and walks and gestures, [(s.class_path, s.start_frame, s.end_frame) for s in result.segments]
    assert all(s.parts == ("legs",) for s in walks) and all(s.parts == ("right_arm",) for s in gestures)
    # the gesture lies over the walk, and over most of the frames where the gesture take's arm moves
    assert sum(_overlap(g, w) for g in gestures for w in walks) >= 0.5 * result.frames
    lines = text_lines(result)
    assert any(line.strip().startswith(("bye from:", "guide from:")) and line.endswith("on right_arm") for line in lines)
    tree = mpeg7_tree(result, layered_takes[gesture].name)
    used = {(d.findtext("{*}ClassName"), p.get("name")): p.get("used")
            for d in tree.iter("{*}MotionDescriptor") for p in d.iter("{*}BodyPart")}
    assert used[("walk", "legs")] == "true" and used[("walk", "arms")] == "false"
    assert used[(gestures[0].class_path, "arms")] == "true" and used[(gestures[0].class_path, "legs")] == "false"


def test_a_walk_alone_is_one_class(recognizer):
    """The walk the layered takes were made from, its own arms swinging: no gesture over it."""
    result = recognizer.recognize(read_features(str(GESTURES / "dataset-1_walk_angry_001.bvh")))
    assert {s.class_path for s in result.segments} == {"walk"}


def test_learning_walk_from_takes_whose_arms_do_other_things_keeps_the_arms_out_of_it(tmp_path):
    """Two of five walks gesture with the right arm (a bye, a guide): walk is still about the legs."""
    layered(SAMPLES / "dataset-1_walk_normal_001.bvh", GESTURES / "dataset-1_bye_normal_001.bvh", tmp_path / "a.bvh")
    layered(GESTURES / "dataset-1_walk_angry_001.bvh", GESTURES / "dataset-1_guide_angry_001.bvh", tmp_path / "b.bvh")
    files = [tmp_path / "a.bvh", tmp_path / "b.bvh", SAMPLES / "m21_walk.bvh", SAMPLES / "xia_neutral_01_000.bvh",
             SAMPLES / "snu_wd2_WalkForwardNormal00.bvh"]
    model, _ = learn_class("walk", [str(f) for f in files], cyclic=True)
    assert class_parts(model) == ("legs",)


def test_cli_parts_json_search_and_a_store_that_refuses_bad_parts(store, layered_takes, tmp_path):
    folder = tmp_path / "store"
    shutil.copytree(store.directory, folder)
    before = (folder / "learned_data.xml").read_bytes()
    bad = run_cli("learn", "wave", GESTURES / "dataset-1_bye_normal_001.bvh", "--parts", "legs,hands", "--store", folder)
    assert bad.returncode == 2 and "--parts: not a body part: hands" in bad.stderr and "Traceback" not in bad.stderr
    assert (folder / "learned_data.xml").read_bytes() == before
    learned = run_cli("learn", "wave", GESTURES / "dataset-1_bye_normal_001.bvh", "--parts", "arms", "--store", folder)
    assert learned.returncode == 0 and "body parts: left_arm,right_arm (--parts)" in learned.stdout, learned.stderr
    listed = {c["class"]: c["parts"] for c in json.loads(run_cli("classes", "--json", "--store", folder).stdout)}
    assert listed["wave"] == ["left_arm", "right_arm"] and listed["walk"] == ["legs"]
    assert "wave  (" in run_cli("classes", "--store", folder).stdout
    assert LearnedStore(folder).load()["wave"].parts == ("left_arm", "right_arm")

    record = json.loads(run_cli("recognize", "--json", "--store", store.directory, layered_takes["bye"]).stdout)
    assert {(s["class"], tuple(s["parts"])) for s in record["segments"]} >= {("walk", ("legs",))}
    assert any(s["parts"] == ["right_arm"] for s in record["segments"])

    library = tmp_path / "library"
    library.mkdir()
    for path in layered_takes.values():
        shutil.copy(path, library)
    shutil.copy(GESTURES / "dataset-1_walk_angry_001.bvh", library)
    assert run_cli("describe", "--store", store.directory, library).returncode == 0
    found = run_cli("search", "walk+bye", library).stdout + run_cli("search", "walk+guide", library).stdout
    assert "walk+bye.bvh" in found or "walk+guide.bvh" in found, found
    assert "dataset-1_walk_angry_001.bvh" not in found


def test_a_stored_recognizer_composes_as_the_one_it_was_measured_on(store, layered_takes):
    """The lanes' classifiers are saved with what learn measured, and loaded back alike."""
    from mocapclass.api import measure_store
    measure_store(store)
    take = read_features(str(layered_takes["guide"]))
    saved = store.saved_fit()
    loaded = Recognizer().fit(store.load(), shipped_background(), saved)
    assert loaded.fitted_.key == saved.key and not loaded.remeasured_ and loaded.fitted_.lanes
    fitted = Recognizer().fit(store.load(), shipped_background())
    spans = [[(s.class_path, s.start_frame, s.end_frame, s.parts) for s in r.recognize(take).segments] for r in (loaded, fitted)]
    assert spans[0] == spans[1] and any(p == ("right_arm",) for *_, p in spans[0])
