"""DTW against a plain dynamic programme, and the thesis's similarity."""

from __future__ import annotations

import numpy as np

from mocapclass.compare import SIMILARITY_FLOOR, dtw, group_norms, posture_distance, posture_distances, similarity_matrix
from mocapclass.features import FEATURE_COUNT, GROUPS


def _reference_dtw(cost):
    n, m = cost.shape
    total = np.full((n + 1, m + 1), np.inf)
    total[0, 0] = 0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            total[i, j] = cost[i - 1, j - 1] + min(total[i - 1, j - 1], total[i - 1, j], total[i, j - 1])
    return total[n, m]


def test_dtw_matches_the_plain_dynamic_programme():
    rng = np.random.default_rng(0)
    for n, m in ((1, 1), (1, 5), (6, 1), (7, 9), (30, 12)):
        cost = rng.random((n, m))
        total, path = dtw(cost)
        assert np.isclose(total, _reference_dtw(cost))
        assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (n - 1, m - 1)
        assert np.all(np.diff(path, axis=0) >= 0) and np.all(np.diff(path, axis=0).sum(axis=1) >= 1)
        assert np.isclose(cost[path[:, 0], path[:, 1]].sum(), total)


def similarity(learned, new, weights):
    return similarity_matrix(learned[None], new[None], weights)[0, 0]


def test_similarity_is_the_thesis_formula_per_group():
    rng = np.random.default_rng(1)
    learned = rng.normal(size=FEATURE_COUNT)
    weights = np.ones(len(GROUPS))
    assert np.isclose(similarity(learned, learned, weights), 1.0)
    assert np.isclose(similarity(learned, learned + 100, weights), 0.0)
    new = learned.copy()
    new[:GROUPS[0][1]] += 0.1  # only the first group differs
    norms = group_norms(learned)
    expected = 1 - min(0.1 * np.sqrt(GROUPS[0][1]) / max(norms[0], SIMILARITY_FLOOR), 1)
    weights[0] = 3
    assert np.isclose(similarity(learned, new, weights), (3 * expected + len(GROUPS) - 1) / (len(GROUPS) + 2))


def test_a_window_must_move_every_body_part_the_reference_moves():
    """Arms waving hard do not make up for legs standing still against a walking reference."""
    from mocapclass.features import group_slices
    from mocapclass.compare import match_references

    slices = group_slices()
    times = np.arange(6) / 6.0

    def poses(legs, arms):
        values = np.zeros((6, FEATURE_COUNT))
        for name, s in slices.items():
            speed = legs if name.endswith(("shin", "foot", "toe")) else arms if name.endswith(
                ("upper_arm", "forearm", "hand")) else 0.5
            if name not in ("root", "angles"):
                values[:, s.start] = np.arange(6) * 0.5  # poses that differ, so the alignment is unique
                values[:, s.start + 3] = speed
        return values

    walking = poses(legs=1.0, arms=0.5)
    weights = np.ones(len(GROUPS))
    assert match_references([(walking, times)], walking, times, weights)[0][-1] > 0.9
    waving = poses(legs=0.1, arms=3.0)  # more joint speed in all than the reference, but legs still
    assert match_references([(walking, times)], waving, times, weights)[0].max() == 0.0


def test_posture_distances_align_with_every_sample_at_once_as_one_by_one():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.normal(size=(int(rng.integers(1, 25)), 4))
        samples = [rng.normal(size=(int(rng.integers(1, 30)), 4)) for _ in range(int(rng.integers(1, 7)))]
        np.testing.assert_allclose(posture_distances(a, samples), [posture_distance(a, s) for s in samples],
                                   rtol=1e-9, atol=1e-9)
    assert posture_distances(a, []).shape == (0,)


def test_paired_posture_distances_align_every_pair_at_once_as_one_by_one():
    from mocapclass.compare import paired_posture_distances

    rng = np.random.default_rng(4)
    for _ in range(10):
        pairs = [(rng.normal(size=(int(rng.integers(1, 25)), 4)), rng.normal(size=(int(rng.integers(1, 30)), 4)))
                 for _ in range(int(rng.integers(1, 12)))]
        np.testing.assert_allclose(paired_posture_distances(pairs), [posture_distance(a, b) for a, b in pairs],
                                   rtol=1e-9, atol=1e-9)
    assert paired_posture_distances([]).shape == (0,)
