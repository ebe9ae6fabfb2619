"""Naming a stretch whole: distances, the floor's limit and the background competitor, on real takes."""

import numpy as np
import pytest

from conftest import SAMPLES, sample_labels
from mocapclass.recognition.compare import posture_distance
from mocapclass.body.tracks import mirrored_track, motion_track, moving_span
from mocapclass.library.pipeline import read_features
from mocapclass.recognition.model import ClassLearner
from mocapclass.parameters import DEFAULT
from mocapclass.store.learned import shipped_background
from mocapclass.recognition.stretches import StretchClassifier, track_distance


def _track(path):
    take = read_features(str(path))
    return motion_track(take, *moving_span(take.values))


def test_track_distance_is_a_whole_alignment_and_cuts_long_stretches():
    walk = _track(SAMPLES / "m21_walk.bvh")
    assert track_distance(walk, walk) == pytest.approx(0.0, abs=1e-6)  # rounding of |a|^2 + |b|^2 - 2ab
    other = _track(SAMPLES / "xia_neutral_01_000.bvh")
    assert posture_distance(walk, other) == pytest.approx(posture_distance(other, walk))
    short = other[:len(other) // 3]
    pieces = [posture_distance(other[s:s + len(short)], short) for s in range(0, len(other) - len(short) + 1,
                                                                              len(short) // 2)]
    assert track_distance(other, short) == pytest.approx(np.mean(pieces))


@pytest.fixture(scope="module")
def models():
    rows = [r for r in sample_labels() if r["file"] != "xia_neutral_01_000.bvh"]
    takes = [read_features(str(SAMPLES / r["file"])) for r in rows]
    return ClassLearner(cyclic=("walk", "run")).fit(takes, [r["class"] for r in rows]).models_


@pytest.fixture(scope="module")
def classifier(models):
    return StretchClassifier().fit(models, shipped_background().tracks)


def test_a_held_out_walk_is_named_walk(classifier):
    known, likeliest, distance = classifier.decide(_track(SAMPLES / "xia_neutral_01_000.bvh"))
    assert known == likeliest == "walk" and distance <= classifier.limit_


def test_the_background_competes(classifier, models):
    """A background take is nearer to its own pieces than to any class: unknown, though it is within
    the floor's limit of the class it is nearest."""
    track = _track(SAMPLES / "background" / "m21_wipe_frames0-899.bvh")
    known, likeliest, distance = classifier.decide(track)
    assert known is None and likeliest in classifier.classes_
    assert StretchClassifier().fit(models, []).decide(track)[0] == likeliest


def test_moving_stretches_no_window_found_are_judged_whole(models):
    """The half of a held-out walk that no segment covers becomes a walk segment; a background take
    of other motion gives none."""
    from mocapclass.recognition.naming import name_gaps
    from mocapclass.recognition.recognizer import Recognizer
    from mocapclass.recognition.segments import segment
    from mocapclass.recognition.windows import key_poses
    recognizer = Recognizer().fit(models, shipped_background())
    take = read_features(str(SAMPLES / "xia_neutral_01_000.bvh"))
    timeline = next(iter(key_poses(recognizer, take).values()))
    first, last = moving_span(take.values)
    middle = (first + last) // 2
    found = segment(take, "walk", first, middle, {})
    gaps = name_gaps(recognizer, take, timeline, [found], {})
    assert [g.class_path for g in gaps] == ["walk"]
    assert gaps[0].first_feature == middle + 1 and gaps[0].last_feature >= last - 3
    assert name_gaps(recognizer, take, timeline, [segment(take, "walk", first, last, {})], {}) == []
    wipe = read_features(str(SAMPLES / "background" / "m21_wipe_frames0-899.bvh"))
    assert wipe.duration_s > DEFAULT.gap_s
    assert name_gaps(recognizer, wipe, next(iter(key_poses(recognizer, wipe).values())), [], {}) == []


def test_a_class_that_travels_to_one_side_is_not_mirrored(shared):
    """Bandai-Namco's walk-left goes forward and to the left: mirrored it would be walk-right, so its
    samples count only as they are; a straight walk's count mirrored too."""
    names = {"walk-left": ["dataset-1_walk-left_normal_001.bvh", "dataset-1_walk-left_happy_001.bvh"],
             "walk": ["dataset-1_walk_normal_001.bvh", "dataset-1_walk_happy_001.bvh"]}
    takes, labels = [], []
    for label, files in names.items():
        takes += [read_features(str(shared / "bandai1" / f)) for f in files]
        labels += [label] * len(files)
    models = ClassLearner(cyclic=("walk", "walk-left")).fit(takes, labels).models_
    fitted = StretchClassifier(DEFAULT.with_(tempo_factors=())).fit(models, [])
    counts = {n: sum(1 for m, _ in fitted.samples_ if m == n) for n in names}
    assert counts == {"walk-left": 2, "walk": 4}
    assert sum(1 for m, _ in StretchClassifier(DEFAULT.with_(tempo_factors=()), mirror=False).fit(models, []).samples_ if m == "walk") == 2
    assert sum(1 for m, _ in StretchClassifier(DEFAULT.with_(tempo_factors=(0.7, 1.4))).fit(models, []).samples_ if m == "walk") == 12


def test_leave_one_out_never_counts_a_samples_own_mirror():
    """Synthetic tracks: a sideways class first (not mirrored), then a class of two samples that are
    each their own mirror: each one's nearest other sample is the other one, never itself."""
    from types import SimpleNamespace
    from mocapclass.body.layout import FEATURE_COUNT
    from mocapclass.body.tracks import TRACK_COUNT
    from mocapclass.recognition.stretches import TRACK_VELOCITY

    def model(*tracks):
        still_poses = SimpleNamespace(values=np.zeros((3, FEATURE_COUNT)), times_s=np.arange(3.0))
        return SimpleNamespace(exemplars=[SimpleNamespace(track=t, key_poses=still_poses, plain=None, rig="", source=f"take{id(t)}.bvh") for t in tracks])

    side = np.zeros((8, TRACK_COUNT))
    side[:, TRACK_VELOCITY] = [0.1, 0.5]
    sides = (side, side + 0.01)
    still = np.zeros((8, TRACK_COUNT))
    lifted = np.full((8, TRACK_COUNT), 0.05)
    lifted[:, 1:36:3] = 0.0  # no leftward coordinate, no leftward speed: its mirror is itself
    lifted[:, TRACK_VELOCITY.start + 1] = 0.0
    np.testing.assert_array_equal(mirrored_track(lifted), lifted)
    fitted = StretchClassifier(DEFAULT.with_(tempo_factors=())).fit({"side": model(*sides), "sym": model(still, lifted)}, [])
    assert sum(1 for n, _ in fitted.samples_ if n == "side") == 2
    apart, across = posture_distance(*sides), posture_distance(still, lifted)
    assert fitted.scale_ == pytest.approx(float(np.median([apart, apart, across, across])))


def test_a_class_that_turns_one_way_is_not_mirrored():
    """Synthetic: two classes with the same tracks, one whose key poses turn left at 0.6 rad/s (a
    walk turning left mirrored is a walk turning right), one that turns both ways in turn."""
    from types import SimpleNamespace
    from mocapclass.body.layout import FEATURE_COUNT, ROOT_FEATURES, group_slices
    from mocapclass.body.tracks import TRACK_COUNT
    from mocapclass.recognition.stretches import TRACK_VELOCITY

    yaw = group_slices()["root"].start + ROOT_FEATURES.index("yaw_rate")

    def model(rates):
        poses = np.zeros((len(rates), FEATURE_COUNT))
        poses[:, yaw] = rates
        tracks = [np.full((8, TRACK_COUNT), 0.05 * k) for k in (1, 2)]
        for track in tracks:
            track[:, TRACK_VELOCITY] = [0.3, 0.0]  # forward, not to one side
        return SimpleNamespace(exemplars=[SimpleNamespace(track=t, key_poses=SimpleNamespace(values=poses, times_s=np.arange(float(len(poses)))), plain=None, rig="", source=f"take{id(t)}.bvh")
                                          for t in tracks])

    fitted = StretchClassifier(DEFAULT.with_(tempo_factors=())).fit({"turn-left": model([0.6, 0.5, 0.7]), "sway": model([0.6, -0.6, 0.1])}, [])
    counts = {n: sum(1 for m, _ in fitted.samples_ if m == n) for n in ("turn-left", "sway")}
    assert counts == {"turn-left": 2, "sway": 4}


def test_a_sample_done_faster_has_fewer_frames_and_faster_travel():
    from mocapclass.body.tracks import TRACK_COUNT
    from mocapclass.recognition.stretches import TRACK_VELOCITY, retimed_track

    track = np.zeros((21, TRACK_COUNT))
    track[:, 0] = np.linspace(0.0, 1.0, 21)  # a joint moving steadily
    track[:, TRACK_VELOCITY] = [0.4, -0.1]
    faster = retimed_track(track, 2.0)
    assert len(faster) == 10 or len(faster) == 11
    np.testing.assert_allclose(faster[:, 0], np.linspace(0.0, 1.0, len(faster)))  # the same path
    np.testing.assert_allclose(faster[:, TRACK_VELOCITY], [[0.8, -0.2]] * len(faster))
    assert len(retimed_track(track, 0.5)) == 42


def test_leave_one_out_never_counts_a_samples_own_tempo():
    """Synthetic: a class of two different still tracks, each also counted slower and faster (a
    still track retimed is itself): each one's nearest other sample is the other one."""
    from types import SimpleNamespace
    from mocapclass.body.layout import FEATURE_COUNT
    from mocapclass.body.tracks import TRACK_COUNT

    poses = SimpleNamespace(values=np.zeros((3, FEATURE_COUNT)), times_s=np.arange(3.0))
    tracks = [np.zeros((8, TRACK_COUNT)), np.full((8, TRACK_COUNT), 0.05)]
    for t in tracks:
        t[:, 1:36:3] = 0.0  # symmetric and not travelling: mirror and tempos are the track itself
        t[:, 36:39] = 0.0
    model = SimpleNamespace(exemplars=[SimpleNamespace(track=t, key_poses=poses, plain=None, rig="", source=f"take{id(t)}.bvh") for t in tracks])
    fitted = StretchClassifier(DEFAULT.with_(tempo_factors=(0.7, 1.4))).fit({"still": model}, [])
    assert len(fitted.samples_) == 2 * 2 * 3
    assert fitted.scale_ == pytest.approx(posture_distance(*tracks)) and fitted.scale_ > 0


def test_mirrored_features_give_the_mirrored_track():
    """A take's features mirrored (left for right) have the mirror of its motion track, and
    mirrored twice are the take again (a real sample take)."""
    from mocapclass.body.tracks import mirrored_features
    take = read_features(str(SAMPLES / "xia_neutral_01_000.bvh"))
    mirrored = mirrored_features(take)
    first, last = moving_span(take.values)
    np.testing.assert_allclose(motion_track(mirrored, first, last), mirrored_track(motion_track(take, first, last)),
                               atol=1e-12)
    again = mirrored_features(mirrored)
    np.testing.assert_array_equal(again.values, take.values)
    np.testing.assert_array_equal(again.posture, take.posture)


def test_one_handed_classes_are_not_mirrored(shared):
    """Bandai-Namco's bye and guide are done with the right hand: their samples count only as they
    are; walks and bows (both sides alike) also count mirrored."""
    from mocapclass.recognition.stretches import _one_sided
    styles = ("normal", "happy", "sad")
    names = ("bye", "guide", "walk", "bow", "byebye")
    takes = [read_features(str(shared / "bandai1" / f"dataset-1_{n}_{s}_001.bvh")) for n in names for s in styles]
    models = ClassLearner(cyclic=("walk",)).fit(takes, [n for n in names for _ in styles]).models_
    assert {n for n in names if _one_sided(models[n])} == {"bye", "guide"}


@pytest.mark.parametrize("gesture, least", [("bye", 9), ("guide", 7)])
def test_left_is_not_right(shared, gesture, least):
    """A right-hand gesture class learned from real takes of three styles, its left-hand mirror
    from three other styles' takes mirrored: five more styles' takes come out right-hand as they
    are and left-hand mirrored (measured 9 of 10 for bye, one unknown; 8 of 10 for guide, 7 since
    the per-frame class is calibrated on the store's samples, issue 46: the windows' scores, which it
    weighs, hardly tell a hand from its mirror; with mirrored sample copies of both classes bye 8 of
    10, two right-hand takes named left)."""
    from mocapclass.body.tracks import mirrored_features
    from mocapclass.recognition.recognizer import Recognizer

    def take(style):
        return read_features(str(shared / "bandai1" / f"dataset-1_{gesture}_{style}_001.bvh"))

    right = [take(s) for s in ("normal", "happy", "sad")]
    left = [mirrored_features(take(s)) for s in ("angry", "old", "proud")]
    models = ClassLearner().fit(right + left, [f"{gesture}-right"] * 3 + [f"{gesture}-left"] * 3).models_
    recognizer = Recognizer().fit(models, shipped_background())
    named = 0
    for style in ("tired", "childish", "feminine", "giant", "active"):
        as_is, mirrored = recognizer.recognize(take(style)).best, recognizer.recognize(mirrored_features(take(style))).best
        named += (as_is is not None and as_is.cls == f"{gesture}-right") + (mirrored is not None and mirrored.cls == f"{gesture}-left")
    assert named >= least


def test_a_store_of_several_rigs_leaves_each_rig_out_at_once():
    """The shipped model's samples come from several skeletons: leave-one-out leaves out every
    sample of the left-out one's rig (what carries across rigs), so no sample is named by one of its
    own rig; samples of one rig are left out one at a time."""
    from mocapclass.body.features import rig_of
    from mocapclass.io.formats import load_scene
    from mocapclass.store.learned import LearnedStore
    from mocapclass.recognition.stretches import sample_groups
    models = LearnedStore(SAMPLES.parent.parent / "learned").load()
    groups = sample_groups(models)
    for name, model in models.items():
        for exemplar, group in zip(model.exemplars, groups[name]):
            assert group == exemplar.rig == rig_of(load_scene(str(SAMPLES.parent.parent / exemplar.source)).skeleton)
    assert len({g for gs in groups.values() for g in gs}) >= 4
    fitted = StretchClassifier().fit(models, [])
    per_take, per_rig = np.array(fitted._left_out_distances), np.array(fitted._group_out_distances)
    assert np.all(per_rig >= per_take) and np.any(per_rig > per_take)
    one_rig = {n: m for n, m in ClassLearner(cyclic=("walk",)).fit(
        [read_features(str(SAMPLES / f)) for f in ("dataset-1_walk_normal_001.bvh", "dataset-1_run_active_001.bvh",
                                                   "dataset-1_run_masculinity_001.bvh")],
        ["walk", "run", "run"]).models_.items()}
    assert sample_groups(one_rig) == {"walk": ["walk#0"], "run": ["run#0", "run#1"]}


def _turning(shared, style: str, rate: float):
    """A real Bandai-Namco walk of ``style`` made to turn ``rate`` rad/s more (the same steps, the
    heading turning: a walk in a wide circle)."""
    from dataclasses import replace

    from mocapclass.body.layout import column
    take = read_features(str(shared / "bandai1" / f"dataset-1_walk_{style}_001.bvh"))
    values = take.values.copy()
    values[:, column("root", "yaw_rate")] += rate
    return replace(take, values=values, source=f"{take.source} (turning {rate:+})")


def test_a_walk_turning_left_is_not_one_turning_right(shared):
    """Walks turning 0.2 rad/s left and right learned from three styles come out turning the way
    they do in five more styles, each way (measured 10 of 10)."""
    from mocapclass.recognition.recognizer import Recognizer

    styles = ("normal", "happy", "sad")
    takes = [_turning(shared, s, 0.2) for s in styles] + [_turning(shared, s, -0.2) for s in styles]
    models = ClassLearner(cyclic=True).fit(takes, ["turn-left"] * 3 + ["turn-right"] * 3).models_
    recognizer = Recognizer().fit(models, shipped_background())
    named = 0
    for style in ("tired", "childish", "feminine", "giant", "active"):
        for rate, cls in ((0.2, "turn-left"), (-0.2, "turn-right")):
            best = recognizer.recognize(_turning(shared, style, rate)).best
            named += best is not None and best.cls == cls
    assert named >= 9


def test_a_class_turning_slowly_but_far_is_not_mirrored(shared):
    """A walk in a wide circle turns 0.2 rad/s, under the turning-rate rule, but its heading turns
    more than a radian over the take: its class is one-sided (mirrored copies of it would be the
    circle the other way round); the same walks straight are mirrored."""
    from mocapclass.parameters import DEFAULT
    from mocapclass.recognition.stretches import _one_sided

    styles = ("normal", "happy", "sad")
    circle = ClassLearner(cyclic=True).fit([_turning(shared, s, 0.2) for s in styles], ["circle"] * 3).models_["circle"]
    straight = ClassLearner(cyclic=True).fit([_turning(shared, s, 0.0) for s in styles], ["walk"] * 3).models_["walk"]
    assert 0.2 < DEFAULT.turning_rate and _one_sided(circle) and not _one_sided(straight)
    assert not _one_sided(circle, DEFAULT.with_(turning_angle=100.0))  # the rule that tells it
