"""Key poses: the same times at any capture rate, jitter ignored, and each extractor's defining rule."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SAMPLES, sample
from mocapclass import read_bvh
from mocapclass.body.canonical import map_joints
from mocapclass.body.features import extract_features
from mocapclass.library.pipeline import read_features
from mocapclass.body.keyposes import ClusterKeyPoses, ReversalKeyPoses, _pose_columns, make_extractor
from mocapclass.body.scene import Motion, Scene

EXTRACTORS = [ReversalKeyPoses(), ClusterKeyPoses()]


def _features(scene):
    return extract_features(scene, map_joints(scene))


@pytest.mark.parametrize("extractor", EXTRACTORS, ids=lambda e: e.name)
@pytest.mark.parametrize("name", ["xia_neutral_01_000.bvh", "xia_angry_13_000.bvh", "xia_neutral_16_000.bvh"])
def test_30_and_120_fps_give_key_poses_at_the_same_times(extractor, name):
    scene = read_bvh(sample(name))  # 120 fps
    at_30 = Scene(scene.skeleton, Motion(scene.motion.frame_time_s * 4, scene.motion.values[::4]), "30 fps")
    full, dropped = extractor.extract(_features(scene)), extractor.extract(_features(at_30))
    one_frame = 1 / full.rate_hz + 1e-9
    assert len(full) == len(dropped)
    assert np.all(np.abs(full.times_s - dropped.times_s) <= one_frame)


@pytest.mark.parametrize("extractor", EXTRACTORS, ids=lambda e: e.name)
def test_capture_jitter_is_ignored(extractor):
    scene = read_bvh(sample("dataset-1_walk_normal_001.bvh"))
    rng = np.random.default_rng(1)
    noisy = scene.motion.values.copy()
    rotations = [scene.skeleton.channel_starts[j] + k for j, layout in enumerate(scene.skeleton.channels)
                 for k, c in enumerate(layout) if c.endswith("rotation")]
    noisy[:, rotations] += rng.normal(0, 1.0, (len(noisy), len(rotations)))  # 1 degree on every rotation
    clean = extractor.key_frames(_features(scene))
    jittered = extractor.key_frames(_features(Scene(scene.skeleton, Motion(scene.motion.frame_time_s, noisy), "")))
    matched = np.mean([np.min(np.abs(jittered - f)) <= 2 for f in clean])
    assert matched >= 0.9
    assert abs(len(jittered) - len(clean)) <= 0.1 * len(clean)


def test_reversal_key_poses_are_turns_of_a_swing_of_at_least_tau():
    features = read_features(str(sample("dataset-1_walk_normal_001.bvh")))
    counts = [len(ReversalKeyPoses(tau=t).key_frames(features)) for t in (0.02, 0.06, 0.15, 2.0)]
    assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1]
    assert counts[-1] == 2  # no swing of 2 leg lengths in a walk: only the first and last frame
    rate = counts[1] / features.duration_s
    assert 3 < rate < 12  # a few turns per second: each step of each leg and arm


def test_cluster_frames_stay_within_delta_of_their_key_frame():
    features = read_features(str(sample("snu_wd2_WalkForwardNormal00.bvh")))
    extractor = ClusterKeyPoses(delta=0.1)
    keys = extractor.key_frames(features)
    poses = features.values[:, _pose_columns()].reshape(features.frame_count, -1, 3)
    for key, following in zip(keys[:-2], keys[1:-1]):
        rms = np.sqrt(np.mean(np.sum((poses[key:following] - poses[key]) ** 2, axis=2), axis=1))
        assert rms.max() <= 0.1
        assert np.sqrt(np.mean(np.sum((poses[following] - poses[key]) ** 2, axis=1))) > 0.1


def test_make_extractor():
    assert make_extractor("reversal", tau=0.2, delta=None).tau == 0.2
    assert make_extractor("cluster", tau=None, delta=0.3).params == {"delta": 0.3}
    with pytest.raises(ValueError, match="tau: not a parameter of the 'cluster' key poses"):
        make_extractor("cluster", tau=0.2, delta=0.3)  # once silently dropped
    with pytest.raises(ValueError, match="unknown key-pose extractor"):
        make_extractor("kmeans")


def test_prominent_peaks_are_scipy_s_find_peaks_with_a_prominence():
    """Our peak finder (scipy.signal costs a second to import) gives scipy's peaks: on random
    signals with plateaus (values rounded so that neighbours tie), a missing value, and on the
    swing signals of every sample take."""
    from scipy.ndimage import gaussian_filter1d
    from scipy.signal import find_peaks

    from mocapclass.body.keyposes import ReversalKeyPoses, prominent_peaks
    from mocapclass.library.pipeline import read_features

    rng = np.random.default_rng(0)
    for _ in range(500):
        x = np.round(rng.normal(size=rng.integers(0, 60)) * rng.choice([1, 3, 100]), rng.integers(0, 3))
        if rng.random() < 0.2 and len(x):
            x[rng.integers(len(x))] = np.nan
        for tau in (0.0, 0.06, 0.5, 2.0):
            np.testing.assert_array_equal(prominent_peaks(x, tau), find_peaks(x, prominence=tau)[0])
    extractor = ReversalKeyPoses()
    for path in sorted(SAMPLES.glob("*.bvh")):
        values = read_features(str(path)).values
        for signal in gaussian_filter1d(extractor.swing_signals(values), 3.0, axis=0, mode="nearest").T:
            for x in (signal, -signal):
                x = np.ascontiguousarray(x)
                np.testing.assert_array_equal(prominent_peaks(x, 0.06), find_peaks(x, prominence=0.06)[0])


def test_the_command_line_offers_every_extractor():
    from mocapclass.body.keyposes import EXTRACTORS
    from mocapclass.parameters import EXTRACTOR_NAMES
    assert tuple(sorted(EXTRACTORS)) == EXTRACTOR_NAMES
