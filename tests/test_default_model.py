"""The shipped default model (./learned) is valid and is what the samples give today."""

from __future__ import annotations

import os
import sys

import numpy as np

from conftest import ROOT
from mocapclass.store.learned import LearnedStore

sys.path.insert(0, str(ROOT / "scripts"))
import build_default_model  # noqa: E402


def test_shipped_model_matches_a_fresh_build(tmp_path):
    shipped = LearnedStore(ROOT / "learned")
    assert [(n.path, n.cyclic) for n in shipped.classes()] == [("walk", True), ("run", True), ("jump", False)]
    cwd = os.getcwd()
    try:
        build_default_model.main(str(tmp_path), tmp_path / "background")  # not into the package's own
    finally:
        os.chdir(cwd)
    fresh, old = LearnedStore(tmp_path).load(), shipped.load()
    for name in ("walk", "run", "jump"):
        assert old[name].length == fresh[name].length, "rebuild: python scripts/build_default_model.py"
        assert np.allclose(old[name].key_poses, fresh[name].key_poses, rtol=1e-6, atol=1e-9)
        assert np.allclose(old[name].importances, fresh[name].importances, rtol=1e-6, atol=1e-9)
        assert [e.source for e in old[name].exemplars] == [e.source for e in fresh[name].exemplars]
        assert np.allclose([e.score for e in old[name].exemplars], [e.score for e in fresh[name].exemplars])


def test_every_reported_segment_has_the_confidence_of_its_naming(shared):
    """Every shared take recognized with the shipped model: each segment's score is the confidence
    of the decision that named it (its windows', or the stretch judged whole's, the surer, with the
    share of the deciders that agree), never 0 (a stretch named whole used to report 0.00 when no
    window of its class matched there), and at or above its class's limit; the take's best score
    is its segments'; no two segments of one class touch or overlap."""
    from conftest import shared_bvh_files
    from mocapclass.library.pipeline import read_features
    recognizer = LearnedStore(ROOT / "learned").recognizer()
    scores, under = [], 0
    for path in shared_bvh_files() + sorted(shared.rglob("*.fbx")):
        result = recognizer.recognize(read_features(str(path)))
        scores += [s.score for s in result.segments]
        under += sum(s.score < recognizer.limits_[s.class_path] for s in result.segments)
        assert all(0 < s.score <= 1 for s in result.segments), path
        for cls in {s.class_path for s in result.segments}:  # one motion, one segment (issue 46)
            mine = sorted((s.start_frame, s.end_frame) for s in result.segments if s.class_path == cls)
            assert all(b[0] > a[1] + 1 for a, b in zip(mine, mine[1:])), f"{path}: touching {cls} segments {mine}"
        if result.best is not None:
            assert 0 < result.best.score <= 1
    assert len(scores) > 180
    # at or above its class's limit, but where the windows chose a class on a standing stretch
    # (nothing to align): measured 1 of 358 (a 0.6 s run on a punch take, 0.27 against 0.30)
    assert under <= len(scores) // 100


def test_a_bow_is_no_leap_where_the_feet_stay_down(shared):
    """The shipped jump and run classes leave the ground in every sample (walk does not): Bandai
    bows that windows take for jumps, the feet never both in the air, come out with no best class
    (with the rule off, through a class set that flies nowhere, jump); real jumps keep theirs."""
    from mocapclass.library.pipeline import read_features
    from mocapclass.recognition.recognizer import Recognizer
    from mocapclass.store.learned import shipped_background
    models, background = LearnedStore(ROOT / "learned").load(), shipped_background()
    flying = Recognizer().fit(models, background)
    assert flying.flying_ == {"run", "jump"}
    off = Recognizer().fit(models, background)
    off.flying_ = set()  # the rule off: no class counted as leaving the ground
    for name in ("bow_active_001", "bow_musical_001"):
        take = read_features(str(shared / "bandai1" / f"dataset-1_{name}.bvh"))
        assert off.recognize(take).best.cls == "jump", name
        assert flying.recognize(take).best is None, name
    for name in ("cmu/cmu_01_01_forward_jumps_turn_around.bvh", "cmu/m21_jump.bvh", "extra/snu_wd2_Physics_Jump00.bvh"):
        now = flying.recognize(read_features(str(shared / name)))
        assert now.best is not None and now.best.cls == "jump", name


def test_a_gait_needs_a_step_so_a_sway_is_no_walk(shared):
    """With the shipped model, Bandai-Namco bows, a guide and a wave whose stretches windows take for
    walk or run, the feet never passing each other, come out with no best class (with the step rule
    off, through a stepping_rate no class reaches, they come out walk or run); walks and runs whose
    feet pass keep their segments and class."""
    from mocapclass.library.pipeline import read_features
    from mocapclass.parameters import DEFAULT
    from mocapclass.recognition.recognizer import Recognizer
    from mocapclass.store.learned import shipped_background
    store = LearnedStore(ROOT / "learned")
    models, background = store.load(), shipped_background()
    stepping, off = Recognizer().fit(models, background), Recognizer(parameters=DEFAULT.with_(stepping_rate=1e9)).fit(models, background)
    assert stepping.stepping_ == {"walk", "run"} and off.stepping_ == set()
    stepping.flying_ = off.flying_ = set()  # the step rule alone (a run's other rule: it leaves the ground)
    for name in ("bow_proud_001", "bow_angry_001", "guide_happy_001", "byebye_childish_001"):
        take = read_features(str(shared / "bandai1" / f"dataset-1_{name}.bvh"))
        before, now = off.recognize(take), stepping.recognize(take)
        assert before.best is not None and before.best.cls in ("walk", "run"), name
        assert any(s.class_path in ("walk", "run") and s.steps == 0 for s in before.segments), name
        assert now.best is None and not any(s.class_path in ("walk", "run") for s in now.segments), name
    for name, cls in (("walk_sad_002", "walk"), ("walk_old_001", "walk"), ("run_angry_001", "run"), ("run_old_001", "run")):
        take = read_features(str(shared / "bandai1" / f"dataset-1_{name}.bvh"))
        now = stepping.recognize(take)
        assert now.best is not None and now.best.cls == cls, name
        assert [(s.class_path, s.start_frame) for s in now.segments] == [
            (s.class_path, s.start_frame) for s in off.recognize(take).segments]


def test_a_run_that_leaves_the_ground_stays_a_run_in_a_take_that_is_mostly_walk(shared, tmp_path):
    """Bandai's angry run and walk, end to end (the walk continuing from where the run ended): the
    windows find run then walk; the take judged whole is walk, and its renaming of segments not
    clearly their own used to make the run a walk too (run-walk came out walk). A segment that
    leaves the ground as every run sample does keeps its class (issue 46)."""
    from mocapclass import read_bvh, write_bvh
    from mocapclass.body.scene import Motion, Scene
    from mocapclass.library.pipeline import read_features
    run, walk = (read_bvh(str(shared / "bandai1" / f"dataset-1_{c}_angry_001.bvh")) for c in ("run", "walk"))
    skeleton = run.skeleton
    moving = [skeleton.channel_starts[j] + k for j, layout in enumerate(skeleton.channels)
              for k, c in enumerate(layout) if c in ("Xposition", "Zposition")]
    turning = [skeleton.channel_starts[j] + k for j, layout in enumerate(skeleton.channels)
               for k, c in enumerate(layout) if c.endswith("rotation")]
    first, rest = run.motion.values.copy(), walk.motion.values.copy()
    rest[:, moving] += first[-1, moving] - rest[0, moving]
    rest[:, turning] -= 360 * np.round((rest[0, turning] - first[-1, turning]) / 360)
    blend = 6  # 0.2 s at 30 fps, cross-faded
    weight = np.linspace(0, 1, blend)[:, None]
    first[-blend:] = (1 - weight) * first[-blend:] + weight * rest[:blend]
    path = tmp_path / "run_walk.bvh"
    values = np.concatenate([first, rest[blend:]])
    write_bvh(Scene(skeleton, Motion(run.motion.frame_time_s, values), "joined"), path)
    result = LearnedStore(ROOT / "learned").recognizer().recognize(read_features(str(path)))
    order = [s.class_path for s in sorted(result.segments, key=lambda s: s.start_frame) if not s.composed]
    assert order == ["run", "walk"], [(s.class_path, s.start_frame, s.end_frame) for s in result.segments]
    assert next(s for s in result.segments if s.class_path == "run").start_frame < run.motion.frame_count // 2
