"""Comparing key-pose sequences: dynamic time warping and the thesis's importance-weighted similarity."""

from __future__ import annotations

import numpy as np

from .features import GROUPS

_GROUP_MATRIX = np.repeat(np.eye(len(GROUPS)), [size for _, size in GROUPS], axis=0)  # (D, groups) 0/1
SIMILARITY_FLOOR = 0.25  # |w| below this counts as this: near-zero learned vectors do not make every v 0


def group_norms(values: np.ndarray) -> np.ndarray:
    """Euclidean norm of every feature group: (..., FEATURE_COUNT) -> (..., groups)."""
    return np.sqrt((values ** 2) @ _GROUP_MATRIX)


def group_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-group distances between every key pose of a (n, D) and of b (m, D): (n, m, groups)."""
    return group_norms(a[:, None, :] - b[None, :, :])


def similarity(learned: np.ndarray, new: np.ndarray, importances: np.ndarray) -> np.ndarray:
    """The thesis's similarity ``1 - min(|w - v| / |w|, 1)`` per group, importance-weighted.

    ``learned`` and ``new`` broadcast against each other (..., D); returns (...) in [0, 1].
    """
    per_group = 1.0 - np.minimum(group_norms(learned - new) / np.maximum(group_norms(learned), SIMILARITY_FLOOR), 1.0)
    return per_group @ importances / importances.sum()


def dtw(cost: np.ndarray) -> tuple[float, np.ndarray]:
    """Dynamic time warping over a cost matrix (n, m): total cost of the best path and the path (k, 2).

    Each row is one vectorised step: with C the row's prefix sums and a_j the best way into column j
    from the row above, D[i, j] = C[j] + min over k <= j of (a_k - C[k-1]), a running minimum.
    """
    n, m = cost.shape
    total = np.empty((n, m))
    total[0] = np.cumsum(cost[0])
    for i in range(1, n):
        above = total[i - 1]
        entry = np.minimum(above, np.concatenate([[np.inf], above[:-1]]))  # from (i-1, j) or (i-1, j-1)
        prefix = np.cumsum(cost[i])
        shifted = np.concatenate([[0.0], prefix[:-1]])
        total[i] = prefix + np.minimum.accumulate(entry - shifted)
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
