"""Comparing key-pose sequences: dynamic time warping and the thesis's importance-weighted similarity."""

from __future__ import annotations

import numpy as np

from .features import GROUPS, part_activity

_GROUP_MATRIX = np.repeat(np.eye(len(GROUPS)), [size for _, size in GROUPS], axis=0)  # (D, groups) 0/1
SIMILARITY_FLOOR = 0.25  # |w| below this counts as this: near-zero learned vectors do not make every v 0


def group_norms(values: np.ndarray) -> np.ndarray:
    """Euclidean norm of every feature group: (..., FEATURE_COUNT) -> (..., groups)."""
    return np.sqrt((values ** 2) @ _GROUP_MATRIX)


def group_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-group distances between every key pose of a (n, D) and of b (m, D): (n, m, groups)."""
    return group_norms(a[:, None, :] - b[None, :, :])


def _dtw_row(above: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """One row of accumulated DTW cost from the row above and this row's costs."""
    entry = np.minimum(above, np.concatenate([[np.inf], above[:-1]]))  # from (i-1, j) or (i-1, j-1)
    prefix = np.cumsum(cost)
    return prefix + np.minimum.accumulate(entry - np.concatenate([[0.0], prefix[:-1]]))


def dtw(cost: np.ndarray) -> tuple[float, np.ndarray]:
    """Dynamic time warping over a cost matrix (n, m): total cost of the best path and the path (k, 2).

    Each row is one vectorised step: with C the row's prefix sums and a_j the best way into column j
    from the row above, D[i, j] = C[j] + min over k <= j of (a_k - C[k-1]), a running minimum.
    """
    n, m = cost.shape
    total = np.empty((n, m))
    total[0] = np.cumsum(cost[0])
    for i in range(1, n):
        total[i] = _dtw_row(total[i - 1], cost[i])
    i, j = n - 1, m - 1
    path = [(i, j)]
    while i > 0 or j > 0:
        options = []
        if i > 0 and j > 0:
            options.append((total[i - 1, j - 1], i - 1, j - 1))
        if i > 0:
            options.append((total[i - 1, j], i - 1, j))
        if j > 0:
            options.append((total[i, j - 1], i, j - 1))
        _, i, j = min(options)
        path.append((i, j))
    return float(total[-1, -1]), np.array(path[::-1])


def dtw_cost(cost: np.ndarray) -> float:
    """Total cost of the best dynamic-time-warping path through a cost matrix (n, m), without the path."""
    total = np.cumsum(cost[0])
    for row in cost[1:]:
        total = _dtw_row(total, row)
    return float(total[-1])


def posture_distance(a: np.ndarray, b: np.ndarray) -> float:
    """How far apart two posture sequences (n, D) and (m, D) are, aligned whole: the square root of
    the dynamic-time-warping cost under squared Euclidean frame distance, over n + m."""
    if len(a) > len(b):  # the same cost; one vectorised step per row of the shorter
        a, b = b, a
    squared = np.maximum((a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2 * a @ b.T, 0.0)
    return float(np.sqrt(dtw_cost(squared) / (len(a) + len(b))))


def _block_dtw(squared: np.ndarray, lengths: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """DTW cost of blocks of columns side by side (``lengths`` columns each) of one cost matrix, block
    k over its first ``rows[k]`` rows: one vectorised step per row for all blocks (a running minimum
    that does not cross from one block into the next, by a per-block offset larger than any cost)."""
    ends = np.cumsum(lengths)
    first = np.zeros(int(ends[-1]), dtype=bool)
    first[ends - lengths] = True
    which = np.repeat(np.arange(len(lengths)), lengths)
    offset = which * 4.0 * (squared.sum() + 1.0)

    def local_cumsum(row):
        total = np.cumsum(row)
        return total - np.concatenate([[0.0], total[ends - 1][:-1]])[which] if len(lengths) > 1 else total

    total = local_cumsum(squared[0])
    result = np.where(rows == 1, total[ends - 1], 0.0)
    for r in range(1, int(rows.max())):
        row = squared[r]
        shifted = np.concatenate([[np.inf], total[:-1]])
        shifted[first] = np.inf
        entry = np.minimum(total, shifted)
        prefix = local_cumsum(row)
        total = prefix + np.minimum.accumulate(entry - (prefix - row) - offset) + offset
        result = np.where(rows == r + 1, total[ends - 1], result)
    return result


def posture_distances(a: np.ndarray, samples: list[np.ndarray]) -> np.ndarray:
    """:func:`posture_distance` of ``a`` (n, D) to each of ``samples`` [(m_k, D)], all at once: the
    samples side by side as the columns of one cost matrix, ``a`` as its rows (:func:`_block_dtw`)."""
    if not samples:
        return np.zeros(0)
    b = np.concatenate(samples)
    lengths = np.array([len(x) for x in samples])
    squared = np.maximum((a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2 * a @ b.T, 0.0)
    return np.sqrt(_block_dtw(squared, lengths, np.full(len(samples), len(a))) / (len(a) + lengths))


def paired_posture_distances(pairs: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """:func:`posture_distance` of every pair (a_k, b_k), all at once: the b_k side by side as the
    columns, row r of block k the cost against row r of its own a_k (:func:`_block_dtw`)."""
    if not pairs:
        return np.zeros(0)
    pairs = [(a, b) if len(a) <= len(b) else (b, a) for a, b in pairs]  # the same cost, fewer rows
    rows = np.array([len(a) for a, _ in pairs])
    lengths = np.array([len(b) for _, b in pairs])
    ends = np.cumsum(lengths)
    squared = np.zeros((int(rows.max()), int(ends[-1])))
    for k, (a, b) in enumerate(pairs):
        squared[:len(a), ends[k] - lengths[k]:ends[k]] = np.maximum(
            (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2 * a @ b.T, 0.0)
    return np.sqrt(_block_dtw(squared, lengths, rows) / (rows + lengths))


def similarity_matrix(reference: np.ndarray, take: np.ndarray, importances: np.ndarray) -> np.ndarray:
    """The thesis's similarity ``1 - min(|w - v| / |w|, 1)`` per feature group, importance-weighted,
    of every reference key pose w (L, D) with every take key pose v (N, D): (L, N) in [0, 1].

    Per group, squared distances come from |a|^2 + |b|^2 - 2 a.b, one small matrix product per group,
    so a long take costs L x N x groups numbers, never L x N x D.
    """
    weights = importances / importances.sum()
    total = np.zeros((reference.shape[0], take.shape[0]))
    start = 0
    for g, (_, size) in enumerate(GROUPS):
        a, b = reference[:, start:start + size], take[:, start:start + size]
        start += size
        squared = (a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :] - 2.0 * (a @ b.T)
        distance = np.sqrt(np.maximum(squared, 0.0))
        scale = np.maximum(np.sqrt((a * a).sum(axis=1)), SIMILARITY_FLOOR)[:, None]
        total += weights[g] * (1.0 - np.minimum(distance / scale, 1.0))
    return total


def subsequence_alignment(similarities: np.ndarray, max_advance: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Best alignment of a whole reference (rows) to some stretch of a take (columns) ending at each column.

    Each reference key pose is matched to one take key pose, in order; between consecutive reference
    key poses the take may stay or advance by up to ``max_advance`` key poses, so a performance may be
    from ``1/max_advance`` to any times faster than the reference (key poses follow motion events, not
    the clock, so tempo is mostly absorbed already). Returns, per take column j, the mean similarity of
    the best alignment ending at j and the column where it starts. ``similarities`` may also be a
    stack (R, rows, columns) of references of one length, aligned all at once.
    """
    stacked = similarities.ndim == 3
    sims = similarities if stacked else similarities[None]
    count, rows, columns = sims.shape
    score = sims[:, 0].copy()
    start = np.broadcast_to(np.arange(columns), (count, columns)).copy()
    candidates = np.full((max_advance + 1, count, columns), -np.inf)
    starts = np.zeros((max_advance + 1, count, columns), dtype=int)
    pick = np.arange(count)[:, None], np.arange(columns)[None, :]
    for i in range(1, rows):
        for advance in range(max_advance + 1):
            candidates[advance, :, advance:] = score[:, :columns - advance]
            starts[advance, :, advance:] = start[:, :columns - advance]
        best = np.argmax(candidates, axis=0)
        score = candidates[best, pick[0], pick[1]] + sims[:, i]
        start = starts[best, pick[0], pick[1]]
    score /= rows
    return (score, start) if stacked else (score[0], start[0])


MAX_TEMPO_RATIO = 3.0  # a matched stretch lasts between 1/3 and 3 times its reference
MIN_ENERGY_RATIO = 0.5  # and every body part (legs, arms, torso) moves at least half as much as in it,
STILL_PART_SPEED = 0.2  # unless the reference hardly moves it (a wave's legs): then it need not move


def match_references(references: list[tuple[np.ndarray, np.ndarray]], take: np.ndarray, take_times: np.ndarray,
                     importances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Best score, over references (key poses, times), of a whole reference ending at each take key pose.

    Returns (score, start) per take key pose; a stretch whose duration is off by more than
    :data:`MAX_TEMPO_RATIO` from its reference's, or in which a body part moves less than
    :data:`MIN_ENERGY_RATIO` of the reference's (if it moves there at :data:`STILL_PART_SPEED` or
    more), does not count (score 0). Gentle motion varies most between performers: the arms of
    Bandai-Namco's sad wave move at 0.03 leg lengths per second, its normal one's at 0.15. A
    stretch slower than its reference is held to moving as far, not as fast: CMU 131_02 walks at
    a third of the samples' speed (0.4 leg lengths per second), and its walking failed the check.
    """
    best = np.zeros(len(take))
    best_start = np.arange(len(take))
    if not references or not len(take):
        return best, best_start
    take_energy = np.concatenate([np.zeros((1, 3)), np.cumsum(part_activity(take), axis=0)])
    ends = np.arange(len(take))
    # one similarity matrix for all references together, and one alignment per reference length
    similarities = similarity_matrix(np.concatenate([values for values, _ in references]), take, importances)
    offsets = np.concatenate([[0], np.cumsum([len(values) for values, _ in references])])
    by_length: dict[int, list[int]] = {}
    for r, (values, _) in enumerate(references):
        by_length.setdefault(len(values), []).append(r)
    for length, members in by_length.items():
        stack = np.stack([similarities[offsets[r]:offsets[r] + length] for r in members])
        scores, starts = subsequence_alignment(stack)
        for r, score, start in zip(members, scores, starts):
            values, times = references[r]
            reference_span = max(times[-1] - times[0], 1e-6)
            span = take_times - take_times[start]
            tempo_ok = (span <= MAX_TEMPO_RATIO * reference_span) & (span >= reference_span / MAX_TEMPO_RATIO)
            window_energy = (take_energy[ends + 1] - take_energy[start]) / (ends + 1 - start)[:, None]
            window_energy *= np.maximum(span / reference_span, 1.0)[:, None]  # slower: as far, not as fast
            reference_energy = part_activity(values).mean(axis=0)
            needed = np.where(reference_energy >= STILL_PART_SPEED, MIN_ENERGY_RATIO * reference_energy, 0.0)
            moving_ok = np.all(window_energy >= needed, axis=1)
            score = np.where(tempo_ok & moving_ok, score, 0.0)
            better = score > best
            best[better], best_start[better] = score[better], start[better]
    return best, best_start
