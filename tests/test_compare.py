"""DTW against a plain dynamic programme, and the thesis's similarity."""

from __future__ import annotations

import numpy as np

from mocapclass.parameters import REPRESENTATION
from mocapclass.recognition.compare import dtw, group_norms, posture_distance, posture_distances, similarity_matrix
from mocapclass.body.layout import FEATURE_COUNT, GROUPS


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
    expected = 1 - min(0.1 * np.sqrt(GROUPS[0][1]) / max(norms[0], REPRESENTATION.similarity_floor), 1)
    weights[0] = 3
    assert np.isclose(similarity(learned, new, weights), (3 * expected + len(GROUPS) - 1) / (len(GROUPS) + 2))


def test_a_window_must_move_every_body_part_the_reference_moves():
    """Arms waving hard do not make up for legs standing still against a walking reference."""
    from mocapclass.body.layout import group_slices
    from mocapclass.recognition.compare import match_references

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


def test_posture_distances_are_the_plain_dynamic_programme_over_squared_distances():
    rng = np.random.default_rng(3)
    for _ in range(10):
        a = rng.normal(size=(int(rng.integers(1, 20)), 5))
        samples = [rng.normal(size=(int(rng.integers(1, 25)), 5)) for _ in range(int(rng.integers(1, 8)))]
        plain = [np.sqrt(_reference_dtw(((a[:, None] - b[None]) ** 2).sum(-1)) / (len(a) + len(b))) for b in samples]
        np.testing.assert_allclose(posture_distances(a, samples), plain, rtol=1e-9, atol=1e-12)
        assert np.isclose(posture_distance(a, samples[0]), posture_distance(samples[0], a))
    assert posture_distances(a, []).shape == (0,)


def test_track_distances_align_whole_or_average_the_pieces_of_a_long_stretch():
    from mocapclass.recognition.compare import SampleBank, track_distances

    rng = np.random.default_rng(4)
    for _ in range(20):
        samples = [rng.normal(size=(int(rng.integers(1, 12)), 4)) for _ in range(int(rng.integers(1, 6)))]
        stretch = rng.normal(size=(int(rng.integers(1, 60)), 4))
        expected = []
        for sample in samples:
            m = len(sample)
            if len(stretch) <= 2 * m:
                expected.append(posture_distance(stretch, sample))
            else:
                starts = range(0, len(stretch) - m + 1, max(m // 2, 1))
                expected.append(np.mean([posture_distance(sample, stretch[s:s + m]) for s in starts]))
        np.testing.assert_allclose(track_distances(stretch, SampleBank(samples)), expected, rtol=1e-9, atol=1e-12)


def test_similarity_matrix_is_the_formula_for_every_pair():
    rng = np.random.default_rng(5)
    reference, take = rng.normal(size=(7, FEATURE_COUNT)) * 0.3, rng.normal(size=(11, FEATURE_COUNT)) * 0.3
    weights = rng.uniform(0.1, 2, len(GROUPS))
    bounds = np.concatenate([[0], np.cumsum([size for _, size in GROUPS])])
    expected = np.zeros((7, 11))
    for r in range(7):
        for n in range(11):
            for g in range(len(GROUPS)):
                w, v = reference[r, bounds[g]:bounds[g + 1]], take[n, bounds[g]:bounds[g + 1]]
                expected[r, n] += weights[g] / weights.sum() * (
                    1 - min(np.linalg.norm(w - v) / max(np.linalg.norm(w), REPRESENTATION.similarity_floor), 1))
    np.testing.assert_allclose(similarity_matrix(reference, take, weights), expected, rtol=1e-9, atol=1e-12)


def test_subsequence_alignment_is_the_best_path_found_by_brute_force():
    from itertools import product

    from mocapclass.recognition.compare import subsequence_alignment

    rng = np.random.default_rng(6)
    for rows, columns in ((1, 4), (3, 6), (4, 9)):
        sims = rng.random((rows, columns))
        score, start = subsequence_alignment(sims)
        for end in range(columns):
            best, best_start = -np.inf, None
            for steps in product(range(3), repeat=rows - 1):  # advance 0, 1 or 2 between rows
                first = end - sum(steps)
                if first < 0:
                    continue
                at = np.concatenate([[first], first + np.cumsum(steps)]).astype(int)
                value = sims[np.arange(rows), at].mean()
                if value > best + 1e-12:
                    best, best_start = value, first
            assert np.isclose(score[end], best) and start[end] == best_start


def test_remembered_columns_give_the_same_similarities_over_overlapping_windows():
    """A stream's windows share key poses: their columns come back from the ring, the others are
    computed; a key pose without a key (-1) is neither taken nor kept; a key a ring's size later
    takes the slot over."""
    from mocapclass.recognition.compare import RememberedColumns

    rng = np.random.default_rng(3)
    reference, poses = rng.normal(size=(7, FEATURE_COUNT)), rng.normal(size=(40, FEATURE_COUNT))
    importances = rng.uniform(0.5, 1.5, size=len(GROUPS))
    ring = RememberedColumns(32)
    for first, last in ((0, 12), (5, 20), (15, 30), (28, 40)):
        keys = np.arange(first, last)
        keys[-2:] = -1  # the newest are not final
        got = ring.similarities(reference, poses[first:last], importances, keys)
        np.testing.assert_array_equal(got, similarity_matrix(reference, poses[first:last], importances))
    assert 38 not in ring._keys and 39 not in ring._keys and 36 in ring._keys and 4 not in ring._keys
    moved = poses[20:30] + 1.0  # kept columns are taken as they were, not computed again
    again = ring.similarities(reference, moved, importances, np.arange(20, 30))
    np.testing.assert_array_equal(again, similarity_matrix(reference, poses[20:30], importances))
