"""Recognition on real takes: held-out samples, segments in long takes, limits, nesting, unknown motion."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from conftest import ROOT, SAMPLES, sample_labels
from mocapclass.store.learned import shipped_background
from mocapclass.body.layout import group_slices
from mocapclass.library.pipeline import read_features
from mocapclass.recognition.model import ClassLearner
from mocapclass.parameters import DEFAULT
from mocapclass.recognition.fitting import class_limit
from mocapclass.recognition.recognizer import Recognizer

CYCLIC = ("walk", "run")


@pytest.fixture(scope="module")
def sample_takes():
    rows = sample_labels()
    return [(r["file"], r["class"], read_features(str(SAMPLES / r["file"]))) for r in rows]


def _recognizer(takes, background="shipped", **kwargs):
    models = ClassLearner(cyclic=CYCLIC).fit([t for _, _, t in takes], [c for _, c, _ in takes]).models_
    return Recognizer(**kwargs).fit(models, shipped_background() if background == "shipped" else background)


def test_leave_one_out_over_the_samples(sample_takes):
    """Learn walk/run/jump from the other 17 samples, recognize the one left out. Measured: 16 of 18
    (m21's jump-across comes out run, woody2's second one-foot-contact run walk: it moves as a walk
    does, pelvis highest with the feet together, never both feet off the ground; 17 of 18 before
    the discriminant saw the key pose each side of a stretch, which gained 0.03-0.05 on the held-out
    styles of benchmarks/bench_generalize.py; the target is 18)."""
    right = []
    for k, (name, label, take) in enumerate(sample_takes):
        result = _recognizer(sample_takes[:k] + sample_takes[k + 1:]).recognize(take)
        right.append(result.best is not None and result.best.cls == label)
    assert sum(right) >= 16, [name for (name, _, _), ok in zip(sample_takes, right) if not ok]


def test_segments_are_consistent(sample_takes):
    recognizer = _recognizer(sample_takes)
    for name, _, take in sample_takes[:6]:
        result = recognizer.recognize(take)
        assert result.frames == take.source_frame_count
        covered = np.zeros(result.frames, dtype=bool)
        for s in result.segments:
            assert 0 <= s.start_frame <= s.end_frame < result.frames
            assert s.start_s == pytest.approx(s.start_frame / result.fps)
            assert not covered[s.start_frame:s.end_frame + 1].any()  # top-level segments do not overlap
            covered[s.start_frame:s.end_frame + 1] = True
            assert 0 < s.score <= 1
        assert result.unknown_frames == int((~covered).sum())
        assert set(result.probabilities) == {"walk", "run", "jump"}
        assert sum(result.probabilities.values()) == pytest.approx(1.0)


def test_limits_come_from_the_training_takes_and_the_background(sample_takes):
    """A limit is the lower of how low the class's own samples score (less 0.05) and how high the
    shipped background scores against it, never below 0.3."""
    recognizer = _recognizer(sample_takes)
    alone = _recognizer(sample_takes, background=None)
    assert set(recognizer.background_levels_) == {"walk", "run", "jump"}
    for name, model in recognizer.models_.items():
        lowest = min(e.score for e in model.exemplars)
        assert alone.limits_[name] == pytest.approx(np.clip(lowest - 0.05, 0.3, 0.95))
        level = recognizer.background_levels_[name]
        assert 0 < level < 1
        assert recognizer.limits_[name] == pytest.approx(max(0.3, min(alone.limits_[name], level)))
    assert any(recognizer.limits_[n] < alone.limits_[n] for n in recognizer.models_)  # the background counts
    single = ClassLearner().fit([sample_takes[0][2]], ["walk"]).models_["walk"]
    assert class_limit(single) == DEFAULT.thesis_limit
    assert sample_takes[0][0] == "dataset-1_walk_normal_001.bvh"
    strict = _recognizer(sample_takes[1:], min_score=0.999)  # the take itself is not learned
    result = strict.recognize(read_features(str(SAMPLES / "dataset-1_walk_normal_001.bvh") + ":0-120"))
    assert result.best is None and result.segments == [] and result.unknown_frames == 121


def test_a_stretch_of_a_take_keeps_its_frame_numbers(sample_takes):
    result = _recognizer(sample_takes).recognize(read_features(str(SAMPLES / "m21_walk.bvh") + ":40-140"))
    assert result.frames == 101 and result.first_frame == 40
    assert all(40 <= s.start_frame <= s.end_frame <= 140 for s in result.segments)


def test_nested_classes_stay_inside_their_parent(sample_takes):
    walks = [t for name, label, t in sample_takes if label == "walk"]
    models = ClassLearner(cyclic=True).fit(walks, ["walk"] * len(walks)).models_
    steps = [read_features(str(SAMPLES / name) + ":0-40") for name in ("m21_walk.bvh", "m21_female-walk.bvh")]
    models["walk/start"] = ClassLearner().fit(steps, ["walk/start"] * 2).models_["walk/start"]
    result = Recognizer().fit(models, shipped_background()).recognize(read_features(str(SAMPLES / "xia_neutral_01_000.bvh")))
    walk = [s for s in result.segments if s.class_path == "walk"]
    for inner in (s for s in result.segments if s.class_path == "walk/start"):
        assert any(w.start_frame <= inner.start_frame and inner.end_frame <= w.end_frame for w in walk)


def _shared_rows(shared):
    with open(shared / "labels.csv", newline="") as f:
        return [r for r in csv.DictReader(f) if r["file"].endswith(".bvh") and r["class"] in ("walk", "run", "jump")]


def _learned_without(shared, test):
    rows = [r for r in _shared_rows(shared) if r["file"] != test]
    takes = [read_features(str(shared / r["file"])) for r in rows]
    return Recognizer().fit(ClassLearner(cyclic=CYCLIC).fit(takes, [r["class"] for r in rows]).models_, shipped_background())


def test_walk_found_between_standing_start_and_end(shared):
    """CMU 131_01 stands, walks (with a turn), stops: walk must cover the walking, not the standing."""
    test = "cmu/cmu_131_01_start_walk_stop.bvh"
    take = read_features(str(shared / test))
    result = _learned_without(shared, test).recognize(take)
    speed = np.linalg.norm(take.values[:, group_slices()["root"]][:, :2], axis=1)
    moving = np.flatnonzero(speed > 0.3)
    first, last = take.source_frame(moving[0]), take.source_frame(moving[-1])  # 108 and 800
    walk = np.zeros(result.frames, dtype=bool)
    for s in result.segments:
        if s.class_path == "walk":
            walk[s.start_frame:s.end_frame + 1] = True
    assert walk[first:last + 1].mean() >= 0.6
    assert not walk[:first - 10].any() and not walk[last + 40:].any()
    # the walking, turn included, is walk and nothing else (the turn used to come out as jump); the
    # standing after the stop may still reach the lenient jump limit (docs/accuracy.md)
    assert {s.class_path for s in result.segments if s.start_frame <= last and s.end_frame >= first} == {"walk"}


def test_separate_jumps_in_cmu_01_01(shared):
    test = "cmu/cmu_01_01_forward_jumps_turn_around.bvh"
    result = _learned_without(shared, test).recognize(read_features(str(shared / test)))
    jumps = [s for s in result.segments if s.class_path == "jump"]
    assert len(jumps) >= 3


def test_walk_learned_from_three_walks_of_other_rigs_finds_cmu_walking(shared):
    """Issue 13's new-user case: walk learned from three walks (Xia, m21, woody2), then CMU 131_01 and
    131_02 recognized. Alone, the three alike walks made a limit (0.52) no other walk reached; the
    background brings it down; 131_02 walks at a third of the samples' speed, which the energy check
    refused until a slower stretch was held to moving as far, not as fast. Measured: 51% of 131_01's
    walking frames, 86% of 131_02's (target 80% each; 131_01 not met)."""
    walks = [read_features(str(shared / f)) for f in ("cmu/xia_neutral_01_000.bvh", "cmu/m21_walk.bvh",
                                                      "extra/snu_wd2_WalkForwardNormal00.bvh")]
    recognizer = Recognizer().fit(ClassLearner(cyclic=True).fit(walks, ["walk"] * 3).models_, shipped_background())
    assert recognizer.limits_["walk"] < Recognizer().fit(recognizer.models_).limits_["walk"]
    for test, share in (("cmu/cmu_131_01_start_walk_stop.bvh", 0.5), ("cmu/cmu_131_02_start_walk_stop.bvh", 0.8)):
        take = read_features(str(shared / test))
        result = recognizer.recognize(take)
        speed = np.linalg.norm(take.values[:, group_slices()["root"]][:, :2], axis=1)
        moving = np.flatnonzero(speed > 0.3)
        first, last = take.source_frame(moving[0]), take.source_frame(moving[-1])
        walk = np.zeros(result.frames, dtype=bool)
        for s in result.segments:
            walk[s.start_frame:s.end_frame + 1] = True
        assert walk[first:last + 1].mean() >= share, test
        assert walk[first:last + 1].sum() >= 0.8 * walk.sum(), test  # where it walks (and slows to a stop)


def test_pieces_of_one_class_a_hold_apart_are_joined_unless_another_lies_between():
    """Segment arithmetic (synthetic frame numbers): two bow pieces 20 frames apart are one where the
    class holds 30 frames and spans 200; not where a guide lies between, nor past the span, nor for
    a class that does not hold."""
    from mocapclass.recognition.results import Segment
    from mocapclass.recognition.segments import joined

    def pieces(*spans):
        return [Segment(c, a, b, a / 30, (b + 1) / 30, 0.8, a, b) for c, a, b in spans]

    held = {"bow": (30, 60, 200), "guide": (30, 60, 200)}
    assert [(s.start_frame, s.end_frame) for s in joined(pieces(("bow", 0, 50), ("bow", 71, 120)), held=held)] == [(0, 120)]
    assert len(joined(pieces(("bow", 0, 50), ("guide", 55, 65), ("bow", 71, 120)), held=held)) == 3
    assert len(joined(pieces(("bow", 0, 150), ("bow", 171, 220)), held=held)) == 2
    assert len(joined(pieces(("bow", 0, 50), ("bow", 71, 120)), held={"bow": (0, 60, 200)})) == 2
    assert len(joined(pieces(("bow", 0, 70), ("bow", 91, 170)), held=held)) == 2  # each a whole bow already
    assert len(joined(pieces(("bow", 0, 50), ("bow", 51, 120)))) == 1  # touching: one, as before


def test_a_recognizer_is_an_estimator_its_options_stored_its_fit_returned():
    """``__init__`` only stores its options; ``fit`` returns the recognizer with its fitted state
    ending in ``_``; a clone from ``get_params`` fit on the same models answers the same on a real
    take; nothing fitted is shared through the module (a second fit on other models changes
    nothing of the first)."""
    from mocapclass.store.learned import LearnedStore
    store = LearnedStore(SAMPLES.parent.parent / "learned")
    models = store.load()
    unfit = Recognizer(min_score=None, parameters=store.parameters())
    assert not [k for k in vars(unfit) if k.endswith("_")]
    fitted = unfit.fit(models, shipped_background(), store.saved_fit())
    assert fitted is unfit and fitted.fitted_.limits and set(fitted.models_) == set(models)
    take = read_features(str(SAMPLES / "xia_neutral_01_000.bvh"))
    before = [(s.cls, s.start_frame, s.end_frame, s.score) for s in fitted.recognize(take).segments]
    clone = Recognizer(**fitted.get_params()).fit(models, shipped_background())
    assert [(s.cls, s.start_frame, s.end_frame, s.score) for s in clone.recognize(take).segments] == before
    other = Recognizer().fit({"walk": models["walk"], "run": models["run"]}, shipped_background())
    assert set(other.limits_) == {"walk", "run"} and set(fitted.limits_) == set(models)
    assert [(s.cls, s.start_frame, s.end_frame, s.score) for s in fitted.recognize(take).segments] == before


def test_a_take_that_is_one_motion_is_named_whole(shared):
    """woody2's Physics_Jump01 (another performer and rig: jumps with pauses and steps between) is
    one motion, jumps; learned from Xia's actor's walks, runs and jump, the windows find three
    short jumps covering a fifth of its moving frames, under the 40% a best class needs by
    coverage; the take's moving part judged whole names it jump, as a whole-take classifier does."""
    from mocapclass.library.pipeline import read_features
    from mocapclass.recognition.model import ClassLearner
    from mocapclass.recognition.recognizer import Recognizer
    from mocapclass.store.learned import shipped_background
    import csv
    with open(shared / "labels.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["class"] in ("walk", "run", "jump")
                and r["file"].startswith("cmu/xia_")]
    models = ClassLearner(cyclic={"walk", "run"}).fit(
        [read_features(str(shared / r["file"])) for r in rows], [r["class"] for r in rows]).models_
    recognizer = Recognizer().fit(models, shipped_background())
    result = recognizer.recognize(read_features(str(shared / "extra" / "snu_wd2_Physics_Jump01.bvh")))
    assert result.coverage["jump"] < recognizer.parameters_.best_coverage
    assert result.best is not None and result.best.cls == "jump"


GESTURES = ("bow", "bye", "byebye", "guide")


def test_a_gesture_held_still_in_its_middle_is_one_segment(shared):
    """Bandai's bows and guides hold still at the bottom or top, where no window claims the frames:
    learned from three styles, 12 of 24 bows and guides of the other eight came out as two or three
    pieces of their class. A piece shorter than the class's shortest sample and another no further
    away than its samples hold still (and no longer together than its longest) are one segment:
    2 of 24 measured (issue 46)."""
    with open(shared / "labels.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["file"].startswith("bandai1/") and r["class"] in GESTURES
                and r["file"].endswith("_001.bvh")]
    learned = ("style angry", "style normal", "style happy")
    train = [r for r in rows if r["detail"] in learned]
    models = ClassLearner().fit([read_features(str(shared / r["file"])) for r in train],
                                [r["class"] for r in train]).models_
    recognizer = Recognizer().fit(models, shipped_background())
    hold, least, most = recognizer.held_s_["bow"]
    assert hold > 1.0 and least < most  # a bow's samples hold still a second or more
    several = 0
    tests = [r for r in rows if r["detail"] not in learned and r["class"] in ("bow", "guide")]
    for r in tests:
        result = recognizer.recognize(read_features(str(shared / r["file"])))
        several += sum(s.class_path == r["class"] for s in result.segments) > 1
    assert len(tests) == 24 and several <= 3, several


def test_the_calibration_is_a_logistic_regression_that_separates_what_it_can():
    """Math on synthetic inputs: three classes apart along two of four inputs are told apart, by
    weights that apply to the raw inputs (the standardising folded in)."""
    from mocapclass.recognition.calibration import logistic
    rng = np.random.default_rng(0)
    centres = np.array([[0, 0, 5, 0], [4, 0, 5, 0], [0, 4, 5, 0]], dtype=float)
    labels = np.repeat(np.arange(3), [50, 100, 150])  # unequal counts: each class weighs the same
    inputs = centres[labels] + rng.normal(scale=0.5, size=(len(labels), 4)) * [1, 1, 10, 1]
    weights, offsets = logistic(inputs, labels, 3)
    assert weights.shape == (4, 3) and offsets.shape == (3,)
    assert np.mean(np.argmax(inputs @ weights + offsets, axis=1) == labels) > 0.97


def test_a_store_calibrates_its_classes_where_each_has_three_samples(sample_takes):
    """The samples' walk, run and jump (several takes each) are calibrated: weights over the
    discriminant's posteriors and the scaled window scores of the three classes; a store with a class
    of two takes is not (one left out leaves a single reference, unlike the store's two)."""
    labels, takes = [c for _, c, _ in sample_takes], [t for _, _, t in sample_takes]
    assert min(labels.count(c) for c in set(labels)) >= 3
    models = ClassLearner(cyclic=("walk", "run")).fit(takes, labels).models_
    fitted = Recognizer().fit(models, shipped_background()).fitted_
    assert fitted.calibration is not None and fitted.calibration[0].shape == (6, 3)
    two = [k for k, label in enumerate(labels) if label == "jump"][:2]
    keep = [k for k, label in enumerate(labels) if label != "jump"] + two
    models = ClassLearner(cyclic=("walk", "run")).fit([takes[k] for k in keep], [labels[k] for k in keep]).models_
    assert Recognizer().fit(models, shipped_background()).fitted_.calibration is None


def test_a_walk_between_two_runs_is_found(shared):
    """Xia's strutting walk, old run, sexy walk (1.9 s) and depressed run laid end to end as one
    capture (bench_segments' report sequence), walk, run and jump learned from the other shared
    takes: the discriminant's 2 s windows around the short walk all reach into a run (it came out
    run); weighed with the windows' scores as the store's own samples say, it is walk (issue 46)."""
    import sys
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_joined import join
    from mocapclass import write_bvh
    parts = [("cmu/xia_strutting_01_000.bvh", "walk"), ("cmu/xia_old_13_000.bvh", "run"),
             ("cmu/xia_sexy_01_001.bvh", "walk"), ("cmu/xia_depressed_13_000.bvh", "run")]
    with open(shared / "labels.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["class"] in ("walk", "run", "jump") and r["file"].endswith(".bvh")
                and r["file"] not in {p for p, _ in parts}]
    models = ClassLearner(cyclic=("walk", "run")).fit([read_features(str(shared / r["file"])) for r in rows],
                                                      [r["class"] for r in rows]).models_
    scene, starts = join([shared / p for p, _ in parts], 0.2)
    import tempfile
    with tempfile.TemporaryDirectory() as folder:
        path = f"{folder}/joined.bvh"
        write_bvh(scene, path)
        result = Recognizer().fit(models, shipped_background()).recognize(read_features(path))
    walk = np.zeros(scene.motion.frame_count, dtype=bool)
    for s in result.segments:
        if s.class_path == "walk":
            walk[s.start_frame:s.end_frame + 1] = True
    assert walk[starts[2]:starts[3]].mean() >= 0.8 and not walk[starts[1] + 30:starts[2] - 30].any()
