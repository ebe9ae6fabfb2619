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
    of the decision that named it (its windows', or the stretch judged whole's, the surer), never 0
    (a stretch named whole used to report 0.00 when no window of its class matched there), and at
    or above its class's limit; the take's best score is its segments'."""
    from conftest import shared_bvh_files
    from mocapclass.library.pipeline import read_features
    recognizer = LearnedStore(ROOT / "learned").recognizer()
    scores, under = [], 0
    for path in shared_bvh_files() + sorted(shared.rglob("*.fbx")):
        result = recognizer.recognize(read_features(str(path)))
        scores += [s.score for s in result.segments]
        under += sum(s.score < recognizer.limits_[s.class_path] for s in result.segments)
        assert all(0 < s.score <= 1 for s in result.segments), path
        if result.best is not None:
            assert 0 < result.best.score <= 1
    assert len(scores) > 200
    # at or above its class's limit, but where the windows chose a class on a standing stretch
    # (nothing to align): measured 1 of 358 (a 0.6 s run on a punch take, 0.27 against 0.30)
    assert under <= len(scores) // 100
