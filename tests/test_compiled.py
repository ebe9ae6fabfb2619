"""The numpy twins of the compiled loops give the same numbers to the last bit (a short take and a
long one must not be recognized differently), and the filters equal scipy.ndimage's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d, minimum_filter1d, uniform_filter1d

from mocapclass.body import kinematics
from mocapclass.kernels import alignment, compiled, filters, scan, signals
from mocapclass.kernels import kinematics as kinematics_kernels
from mocapclass.recognition import compare


@pytest.fixture(scope="module", autouse=True)
def loops():
    for module in (alignment, signals, kinematics_kernels, scan):
        if getattr(module, "_UNCOMPILED", None):
            compiled._compile(module)


def test_filters_equal_scipy_ndimage():
    rng = np.random.default_rng(1)
    for n in (1, 2, 5, 240):
        for sigma in (0.3, 1.2, 12.0):
            x = rng.normal(size=(n, 4, 3))
            assert np.array_equal(filters.gaussian(x, sigma), gaussian_filter1d(x, sigma, axis=0, mode="nearest"))
        for size in (1, 2, 4, 9, 31):
            x, y = rng.normal(size=(n, 6)), rng.normal(size=n)
            assert np.array_equal(filters.uniform(x, size), uniform_filter1d(x, size, axis=0, mode="nearest"))
            assert np.array_equal(filters.minimum(y, size), minimum_filter1d(y, size, mode="nearest"))


def test_dtw_alignment_and_peaks_twins_are_bitwise_equal():
    rng = np.random.default_rng(0)
    for _ in range(100):
        a = rng.normal(size=(rng.integers(1, 30), 5))
        samples = [rng.normal(size=(rng.integers(1, 40), 5)) for _ in range(rng.integers(1, 6))]
        lengths = np.array([len(x) for x in samples])
        stops = np.cumsum(lengths)
        cost = compare.squared_distances(a, np.concatenate(samples))
        assert np.array_equal(alignment.block_dtw(cost, stops - lengths, stops, np.full(len(samples), len(a))),
                              alignment.block_dtw_numpy(cost, np.zeros(len(samples), dtype=np.int64),
                                                       np.full(len(samples), len(a)), stops - lengths, lengths))
        sims = rng.normal(size=(rng.integers(1, 4), rng.integers(1, 8), rng.integers(1, 30)))
        score, start = alignment.alignment(sims, 2)
        twin_score, twin_start = alignment.aligned_numpy(sims, 2)
        assert np.array_equal(score, twin_score / sims.shape[1]) and np.array_equal(start, twin_start)
        x = np.round(rng.normal(size=rng.integers(0, 60)), 1)
        if len(x) and rng.random() < 0.3:
            x[rng.integers(len(x))] = np.nan  # a missing value
        assert np.array_equal(signals.prominent_peaks_loop(x, 0.3), signals.prominent_peaks_numpy(x, 0.3))


def test_track_bounds_are_below_the_distances_they_bound_and_their_loop_equals_its_twin():
    """On random tracks and on real sample takes' stretches against the shipped store's samples,
    aligned whole and in pieces; and the classifier's ``reaches`` answers as aligning every sample would."""
    from conftest import SAMPLES
    from mocapclass.body.tracks import motion_track
    from mocapclass.store.learned import LearnedStore
    from mocapclass.library.pipeline import read_features

    rng = np.random.default_rng(3)
    for _ in range(50):
        bank = compare.SampleBank([rng.normal(size=(rng.integers(1, 30), 4)) for _ in range(rng.integers(1, 5))])
        stretch = rng.normal(size=(rng.integers(1, 90), 4))
        assert np.array_equal(alignment.box_distances(stretch, bank.lows, bank.highs),
                              alignment.box_distances_numpy(stretch, bank.lows, bank.highs))
        assert np.all(compare.track_bounds(stretch, bank) <= compare.track_distances(stretch, bank))
    store = LearnedStore(SAMPLES.parent.parent / "learned")
    stretches = store.recognizer().fitted_.stretches
    checked = 0
    for path in sorted(SAMPLES.glob("*.bvh"))[:6]:
        take = read_features(str(path))
        for first, last in ((0, take.frame_count - 1), (take.frame_count // 3, take.frame_count // 2)):
            track = motion_track(take, first, last)
            bounds, exact = compare.track_bounds(track, stretches._bank), compare.track_distances(track, stretches._bank)
            assert np.all(bounds <= exact) and bounds.max() > 0
            nearest = stretches.distances(track).min()
            for limit in (0.9 * nearest, nearest, 1.1 * nearest, float(np.median(bounds))):
                reached = stretches.reaches(track, limit)
                assert reached or nearest > limit  # never a no where aligning all says yes
                if abs(nearest - limit) > 1e-3 * limit + 1e-4:
                    assert reached == bool(nearest <= limit)
                    checked += 1
    assert checked >= 24


def test_a_short_take_s_recognition_gives_the_same_numbers_both_ways(monkeypatch):
    """Every similarity, alignment and track distance of recognizing real sample takes, computed
    by the twins (below the thresholds, as in a fresh process) and by the compiled loops."""
    from conftest import SAMPLES
    from mocapclass.store.learned import LearnedStore
    from mocapclass.library.pipeline import read_features

    twins = {name: getattr(alignment, name) for name in ("similarities_numpy", "match_numpy", "track_distances_numpy")}
    seen = {name: [] for name in twins}
    for name, twin in twins.items():
        monkeypatch.setattr(alignment, name, lambda *a, twin=twin, name=name: seen[name].append(a) or twin(*a))
    monkeypatch.setattr(compiled, "large", lambda size, threshold: size >= threshold)
    store = LearnedStore(SAMPLES.parent.parent / "learned")
    recognizer = store.recognizer()
    for path in sorted(SAMPLES.glob("*.bvh"))[:4]:
        recognizer.recognize(read_features(str(path)))
    assert all(seen.values())
    for args in seen["similarities_numpy"]:
        assert np.array_equal(alignment.similarities(*args), twins["similarities_numpy"](*args))
    for args in seen["match_numpy"]:
        assert all(np.array_equal(x, y) for x, y in zip(alignment.match(*args), twins["match_numpy"](*args)))
    for stretch, norms, bank, block in seen["track_distances_numpy"]:
        n, total = len(stretch), bank.columns.shape[1]
        whole, pieces, sums = np.empty(total), np.empty((alignment.SLOTS, total)), np.zeros(len(bank))
        for first in range(0, n, block):
            alignment.track_rows(stretch[first:first + block] @ bank.columns, first, n, norms, bank.norms,
                                bank.bounds, whole, pieces, sums)
        cut = n > 2 * bank.lengths
        sums[cut] /= (n - bank.lengths[cut]) // np.maximum(bank.lengths[cut] // 2, 1) + 1
        assert np.array_equal(sums, twins["track_distances_numpy"](stretch, norms, bank, block))


def test_forward_kinematics_and_the_bvh_scanner_give_the_same_numbers_both_ways(monkeypatch):
    from conftest import SAMPLES
    from mocapclass.io.formats import load_scene

    for path in sorted(SAMPLES.glob("*.bvh"))[:6]:
        scene = load_scene(path)
        monkeypatch.setattr(compiled, "large", lambda size, threshold: True)
        fast = kinematics.forward_kinematics(scene.skeleton, scene.motion)
        monkeypatch.setattr(compiled, "large", lambda size, threshold: False)
        assert np.array_equal(fast, kinematics.forward_kinematics(scene.skeleton, scene.motion))
        raw = path.read_bytes()
        start = raw.index(b"\n", raw.index(b"Frame Time")) + 1
        values, ok = scan.scan(np.frombuffer(raw, dtype=np.uint8), start, raw.count(b"\n", start) + 1,
                               scan.POWERS_OF_TEN)
        assert ok and np.array_equal(values, scan.scan_numpy(raw, start))


def test_window_scores_shared_over_threads_equal_those_in_one(monkeypatch):
    """The classes' windows matched on a thread per core (long takes) give the same numbers as one
    after another, on a real sample take with the shipped store."""
    from conftest import SAMPLES
    from mocapclass.store.learned import LearnedStore
    from mocapclass.library.pipeline import read_features
    from mocapclass.recognition.windows import window_scores

    store = LearnedStore(SAMPLES.parent.parent / "learned")
    recognizer = store.recognizer()
    take = read_features(str(sorted(SAMPLES.glob("*.bvh"))[0]))
    runs = []
    for threshold in (0, 1 << 62):
        monkeypatch.setattr(compiled, "THREADED_WORK", threshold)
        runs.append(window_scores(recognizer, take)[0])
    assert len(runs[0]) >= 3 and runs[0].keys() == runs[1].keys()
    for name in runs[0]:
        assert all(np.array_equal(x, y) for x, y in zip(runs[0][name], runs[1][name]))
