"""The numpy twins of the compiled loops give the same numbers to the last bit (a short take and a
long one must not be recognized differently), and the filters equal scipy.ndimage's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d, minimum_filter1d, uniform_filter1d

from mocapclass import compare, compiled, filters, keyposes, kinematics, recognize
from mocapclass.formats import bvh


@pytest.fixture(scope="module", autouse=True)
def loops():
    for module in (compare, keyposes, kinematics, recognize, bvh):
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
        assert np.array_equal(compare._block_dtw(cost, stops - lengths, stops, np.full(len(samples), len(a))),
                              compare._block_dtw_numpy(cost, np.zeros(len(samples), dtype=np.int64),
                                                       np.full(len(samples), len(a)), stops - lengths, lengths))
        sims = rng.normal(size=(rng.integers(1, 4), rng.integers(1, 8), rng.integers(1, 30)))
        score, start = compare._alignment(sims, 2)
        twin_score, twin_start = compare._aligned_numpy(sims, 2)
        assert np.array_equal(score, twin_score / sims.shape[1]) and np.array_equal(start, twin_start)
        x = np.round(rng.normal(size=rng.integers(0, 60)), 1)
        if len(x) and rng.random() < 0.3:
            x[rng.integers(len(x))] = np.nan  # a missing value
        assert np.array_equal(keyposes._prominent_peaks(x, 0.3), keyposes._prominent_peaks_numpy(x, 0.3))
