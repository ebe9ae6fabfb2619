"""Comparing key-pose sequences: dynamic time warping and the thesis's importance-weighted similarity.

The recurrences (DTW, the subsequence alignment) and the similarity of every reference key pose with
every take key pose are compiled loops (numba) for large inputs: one pass over the numbers, where
numpy needs a temporary array per operation and a Python step per row; small ones (a short take's)
go to numpy twins that do the same arithmetic in the same order (:mod:`~mocapclass.kernels.compiled`)."""

from __future__ import annotations

import numpy as np

from ..parameters import REPRESENTATION as R
from ..kernels import alignment, compiled
from ..body.layout import GROUPS, part_activity

_GROUP_MATRIX = np.repeat(np.eye(len(GROUPS)), [size for _, size in GROUPS], axis=0)  # (D, groups) 0/1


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


def squared_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared Euclidean distance of every row of a (n, D) to every row of b (m, D): (n, m), from
    |a|^2 + |b|^2 - 2 a.b (one matrix product), at least 0."""
    return np.maximum((a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2 * a @ b.T, 0.0)


def posture_distance(a: np.ndarray, b: np.ndarray) -> float:
    """How far apart two posture sequences (n, D) and (m, D) are, aligned whole: the square root of
    the dynamic-time-warping cost under squared Euclidean frame distance, over n + m."""
    return float(posture_distances(a, [b])[0])


def posture_distances(a: np.ndarray, samples: list[np.ndarray]) -> np.ndarray:
    """:func:`posture_distance` of ``a`` (n, D) to each of ``samples`` [(m_k, D)], all at once: the
    samples side by side as the columns of one cost matrix (one matrix product), ``a`` its rows."""
    if not samples:
        return np.zeros(0)
    lengths = np.array([len(x) for x in samples])
    stops = np.cumsum(lengths)
    cost = squared_distances(a, np.concatenate(samples))
    if compiled.large(cost.size, compiled.DTW_CELLS) or len(samples) * len(a) * int(lengths.max()) >= compiled.PADDED_CELLS:
        totals = alignment.block_dtw(cost, stops - lengths, stops, np.full(len(samples), len(a)))
    else:
        totals = alignment.block_dtw_numpy(cost, np.zeros(len(samples), dtype=np.int64), np.full(len(samples), len(a)),
                                  stops - lengths, lengths)
    return np.sqrt(totals / (len(a) + lengths))


class SampleBank:
    """Sequences (m_k, D) packed for :func:`track_distances`: side by side, transposed; and each
    one's box (the least and greatest of each column) for :func:`track_bounds`."""

    def __init__(self, samples: list[np.ndarray]):
        self.lengths = np.array([len(x) for x in samples], dtype=np.int64)
        self.bounds = np.concatenate([[0], np.cumsum(self.lengths)]).astype(np.int64)
        frames = np.concatenate(samples) if samples else np.zeros((0, 1))
        self.columns = np.ascontiguousarray(frames.T, dtype=float)
        self.norms = (frames * frames).sum(axis=1)
        dims = frames.shape[1]
        self.lows = np.array([x.min(axis=0) if len(x) else np.zeros(dims) for x in samples]).reshape(-1, dims)
        self.highs = np.array([x.max(axis=0) if len(x) else np.zeros(dims) for x in samples]).reshape(-1, dims)
        self.most = np.array([float(self.norms[a:b].max(initial=0.0)) for a, b in zip(self.bounds[:-1], self.bounds[1:])])

    def __len__(self) -> int:
        return len(self.lengths)

    def subset(self, kept: np.ndarray) -> "SampleBank":
        """The bank of the samples at indices ``kept``, in their order."""
        return SampleBank([self.columns[:, self.bounds[k]:self.bounds[k + 1]].T for k in kept])


BOUND_SLACK = 1e-9  # what a lower bound gives away for the rounding of the distances it bounds


def track_bounds(stretch: np.ndarray, bank: SampleBank) -> np.ndarray:
    """A lower bound of each of :func:`track_distances`, far cheaper: an alignment matches every
    stretch frame to some sample frame, so its cost is at least the sum over the stretch frames of
    their squared distances to the sample's box; taken over the same pieces, less a slack for the
    rounding of the distances bounded (:data:`BOUND_SLACK`)."""
    if not len(bank):
        return np.zeros(0)
    stretch = np.ascontiguousarray(stretch, dtype=float)
    n = len(stretch)
    kernel = alignment.box_distances if compiled.large(n * len(bank), compiled.BOX_CELLS) else alignment.box_distances_numpy
    rows = kernel(stretch, bank.lows, bank.highs)
    slack = BOUND_SLACK * ((stretch * stretch).sum(axis=1)[None, :] + bank.most[:, None])
    totals = np.concatenate([np.zeros((len(bank), 1)), np.cumsum(np.maximum(rows - slack, 0.0), axis=1)], axis=1)
    out = np.empty(len(bank))
    for s, m in enumerate(bank.lengths):
        if n <= 2 * m:
            out[s] = np.sqrt(totals[s, n] / (n + m))
        else:
            starts = np.arange((n - m) // max(m // 2, 1) + 1) * max(m // 2, 1)
            pieces = np.maximum(totals[s, starts + m] - totals[s, starts] - BOUND_SLACK * totals[s, n], 0.0)
            out[s] = np.sqrt(pieces / (2 * m)).mean()  # differences of a running sum: less its rounding
    return out * (1.0 - BOUND_SLACK)


def track_distances(stretch: np.ndarray, bank: SampleBank) -> np.ndarray:
    """How far a stretch (n, D) is from each sample of ``bank``: :func:`posture_distance` aligned
    whole when the stretch is at most twice the sample's length; else the mean over pieces of the
    stretch of the sample's length (starting every half length) of each piece's distance to it."""
    if not len(bank):
        return np.zeros(0)
    stretch = np.ascontiguousarray(stretch, dtype=float)
    n, total = len(stretch), bank.columns.shape[1]
    whole, pieces, sums = np.empty(total), np.empty((alignment.SLOTS, total)), np.zeros(len(bank))
    norms = (stretch * stretch).sum(axis=1)
    block = max(1, alignment.TRACK_BLOCK // max(total, 1))  # stretch frames per matrix product
    at_once = n <= 2 * bank.lengths  # aligned whole, else in pieces
    blocks = np.where(at_once, 1, (n - bank.lengths) // np.maximum(bank.lengths // 2, 1) + 1)
    padded = int(blocks.sum()) * (n if at_once.any() else int(bank.lengths.max())) * int(bank.lengths.max())
    if not compiled.large(n * total, compiled.DTW_CELLS) and padded < compiled.PADDED_CELLS:
        return alignment.track_distances_numpy(stretch, norms, bank, block)
    for first in range(0, n, block):
        alignment.track_rows(stretch[first:first + block] @ bank.columns, first, n, norms, bank.norms, bank.bounds,
                    whole, pieces, sums)
    cut = n > 2 * bank.lengths
    sums[cut] /= (n - bank.lengths[cut]) // np.maximum(bank.lengths[cut] // 2, 1) + 1  # the mean over pieces
    return sums


def similarity_matrix(reference: np.ndarray, take: np.ndarray, importances: np.ndarray) -> np.ndarray:
    """The thesis's similarity ``1 - min(|w - v| / |w|, 1)`` per feature group, importance-weighted,
    of every reference key pose w (L, D) with every take key pose v (N, D): (L, N) in [0, 1].

    Per group, squared distances come from |a|^2 + |b|^2 - 2 a.b, so a long take costs L x N x D
    multiply-adds and L x N x groups square roots, in one compiled pass.
    """
    weights = importances / importances.sum()
    starts = np.concatenate([[0], np.cumsum([size for _, size in GROUPS])])
    scales = np.maximum(group_norms(reference), R.similarity_floor)
    kernel = alignment.similarities if compiled.large(len(reference) * len(take), compiled.SIMILARITY_PAIRS) else alignment.similarities_numpy
    out = kernel(np.ascontiguousarray(reference, dtype=float), np.ascontiguousarray(take.T, dtype=float),
                        starts, np.asarray(weights, dtype=float), scales)
    return np.minimum(out, 1.0, out=out)  # the weights' sum may round above 1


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
    sims = np.ascontiguousarray(similarities if stacked else similarities[None], dtype=float)
    if compiled.large(sims.size, compiled.ALIGNMENT_CELLS):
        score, start = alignment.alignment(sims, max_advance)
    else:
        score, start = alignment.aligned_numpy(sims, max_advance)
        score = score / sims.shape[1]
    return (score, start) if stacked else (score[0], start[0])




class ReferenceSet:
    """A class's references (key poses, times) prepared once for :func:`match_references`: their
    distinct key poses (the 1 s references of a cyclic class overlap, so many repeat), the rows of
    each, and each one's span and needed motion."""

    def __init__(self, references: list[tuple[np.ndarray, np.ndarray]]):
        self.count = len(references)
        if not references:
            return
        distinct, row_of = np.unique(np.concatenate([values for values, _ in references]), axis=0,
                                     return_inverse=True)
        self.distinct, self.rows = distinct, row_of.reshape(-1).astype(np.int64)
        self.bounds = np.concatenate([[0], np.cumsum([len(values) for values, _ in references])]).astype(np.int64)
        self.spans = np.array([max(times[-1] - times[0], 1e-6) for _, times in references])
        energy = np.stack([part_activity(values).mean(axis=0) for values, _ in references])
        self.needed = np.where(energy >= R.still_part_speed, R.min_energy_ratio * energy, 0.0)


class RememberedColumns:
    """Similarity columns of take key poses kept for the next call (a stream's windows overlap):
    the column of key ``k`` (>= 0; a feature frame, say) in slot ``k % size``, so that keys less than
    ``size`` apart never share one."""

    def __init__(self, size: int):
        self.size = size
        self._keys = np.full(size, -1, dtype=np.int64)
        self._columns: np.ndarray | None = None

    def similarities(self, distinct: np.ndarray, take: np.ndarray, importances: np.ndarray,
                     keys: np.ndarray) -> np.ndarray:
        """:func:`similarity_matrix` of ``distinct`` with ``take``, the columns of keys seen before
        taken from here and the others kept (keys < 0: neither)."""
        if self._columns is None:
            self._columns = np.empty((len(distinct), self.size))
        keys = np.asarray(keys, dtype=np.int64)
        slots = keys % self.size
        known = (keys >= 0) & (self._keys[slots] == keys)
        out = np.empty((len(distinct), len(take)))
        out[:, known] = self._columns[:, slots[known]]
        missing = ~known
        if missing.any():
            out[:, missing] = similarity_matrix(distinct, take[missing], importances)
            kept = missing & (keys >= 0)
            self._columns[:, slots[kept]] = out[:, kept]
            self._keys[slots[kept]] = keys[kept]
        return out


def match_references(references: ReferenceSet | list[tuple[np.ndarray, np.ndarray]], take: np.ndarray,
                     take_times: np.ndarray, importances: np.ndarray, *, remembered: RememberedColumns | None = None,
                     keys: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Best score, over references (key poses, times; or a :class:`ReferenceSet` of them), of a
    whole reference ending at each take key pose.

    Returns (score, start) per take key pose; a stretch whose duration is off by more than
    ``R.max_tempo_ratio`` from its reference's, or in which a body part moves less than
    ``R.min_energy_ratio`` of the reference's (if it moves there at ``R.still_part_speed`` or
    more), does not count (score 0). Gentle motion varies most between performers: the arms of
    Bandai-Namco's sad wave move at 0.03 leg lengths per second, its normal one's at 0.15. A
    stretch slower than its reference is held to moving as far, not as fast: CMU 131_02 walks at
    a third of the samples' speed (0.4 leg lengths per second), and its walking failed the check.
    On a tie the earlier reference (in the order given) wins. ``remembered`` and ``keys`` (one per
    take key pose, -1 for none): the similarities of a take key pose with the references are kept
    under its key, and taken from there when it comes again (a stream's key poses recur in the next
    window, with the same values where the features are final).
    """
    if not isinstance(references, ReferenceSet):
        references = ReferenceSet(references)
    if not references.count or not len(take):
        return np.zeros(len(take)), np.arange(len(take))
    take_energy = np.concatenate([np.zeros((1, 3)), np.cumsum(part_activity(take), axis=0)])
    if remembered is None:
        similarities = similarity_matrix(references.distinct, take, importances)
    else:
        similarities = remembered.similarities(references.distinct, take, importances, keys)
    arguments = (similarities, references.rows, references.bounds, references.spans, references.needed,
                 np.ascontiguousarray(take_times, dtype=float), take_energy, R.max_advance, R.max_tempo_ratio)
    if compiled.large(len(references.rows) * similarities.shape[1], compiled.ALIGNMENT_CELLS):
        return alignment.match(*arguments)
    return alignment.match_numpy(*arguments)


