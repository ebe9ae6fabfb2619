"""Comparing key-pose sequences: dynamic time warping and the thesis's importance-weighted similarity.

The recurrences (DTW, the subsequence alignment) and the similarity of every reference key pose with
every take key pose are compiled loops (numba) for large inputs: one pass over the numbers, where
numpy needs a temporary array per operation and a Python step per row; small ones (a short take's)
go to numpy twins that do the same arithmetic in the same order (:mod:`~mocapclass.kernels.compiled`)."""

from __future__ import annotations

import numpy as np

from ..kernels import compiled
from ..body.features import GROUPS, part_activity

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


def squared_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared Euclidean distance of every row of a (n, D) to every row of b (m, D): (n, m), from
    |a|^2 + |b|^2 - 2 a.b (one matrix product), at least 0."""
    return np.maximum((a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2 * a @ b.T, 0.0)


@compiled.njit(error_model="numpy", inline="always")
def _dtw_step(cost, total, first_row):
    """One row of accumulated DTW cost, in place: ``total`` holds the row before (unless
    ``first_row``) and becomes this one, for this row's ``cost``."""
    diagonal = 0.0  # the row before's total at j - 1
    for j in range(len(cost)):
        if first_row:
            best = 0.0 if j == 0 else total[j - 1]
        elif j == 0:
            best = total[0]
        else:
            best = min(total[j], diagonal, total[j - 1])
        diagonal = total[j]
        total[j] = cost[j] + best


@compiled.njit(error_model="numpy")
def _block_dtw(cost, starts, stops, rows):
    """DTW cost of blocks of one cost matrix: block k is columns starts[k]..stops[k] of its first
    rows[k] rows; one row of accumulated cost kept."""
    out = np.empty(len(starts))
    total = np.empty(cost.shape[1])
    for k in range(len(starts)):
        first, width = starts[k], stops[k] - starts[k]
        for i in range(rows[k]):
            _dtw_step(cost[i, first:first + width], total[:width], i == 0)
        out[k] = total[width - 1]
    return out


# From these sizes on, the compiled loops run (docs/speed.md): cost-matrix cells of the DTWs (or
# PADDED_CELLS of the twin's blocks padded to the largest: 64 MB),
# reference x take key poses of the similarities, and reference key poses x take key poses of the
# alignments.
DTW_COMPILED_CELLS = 1_000_000
PADDED_CELLS = 8_000_000
SIMILARITY_COMPILED_PAIRS = 200_000
ALIGNMENT_COMPILED_CELLS = 2_000_000


def _dtw_numpy(cost: np.ndarray) -> np.ndarray:
    """The accumulated DTW cost of a stack of cost matrices (B, R, C), as :func:`_dtw_step` makes
    it row by row: the first row and column summed along, every other cell its cost plus the least
    of the three before it, here an anti-diagonal at a time (each cell the same two operations)."""
    count, rows, columns = cost.shape
    total = np.empty_like(cost)
    total[:, 0, :] = np.cumsum(cost[:, 0, :], axis=1)
    total[:, :, 0] = np.cumsum(cost[:, :, 0], axis=1)
    for d in range(2, rows + columns - 1):
        i = np.arange(max(1, d - columns + 1), min(rows - 1, d - 1) + 1)
        j = d - i
        best = np.minimum(np.minimum(total[:, i - 1, j], total[:, i - 1, j - 1]), total[:, i, j - 1])
        total[:, i, j] = cost[:, i, j] + best
    return total


def _block_dtw_numpy(cost, row_starts, rows, column_starts, columns) -> np.ndarray:
    """The DTW cost of blocks of one cost matrix, block k its ``rows[k]`` rows from ``row_starts[k]``
    and ``columns[k]`` columns from ``column_starts[k]`` (what :func:`_block_dtw` and
    :func:`_track_rows` align), all blocks at once."""
    if not len(rows):
        return np.zeros(0)
    at_row = np.minimum(row_starts[:, None] + np.arange(rows.max()), cost.shape[0] - 1)
    at_column = np.minimum(column_starts[:, None] + np.arange(columns.max()), cost.shape[1] - 1)
    total = _dtw_numpy(cost[at_row[:, :, None], at_column[:, None, :]])
    return total[np.arange(len(rows)), rows - 1, columns - 1]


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
    if compiled.large(cost.size, DTW_COMPILED_CELLS) or len(samples) * len(a) * int(lengths.max()) >= PADDED_CELLS:
        totals = _block_dtw(cost, stops - lengths, stops, np.full(len(samples), len(a)))
    else:
        totals = _block_dtw_numpy(cost, np.zeros(len(samples), dtype=np.int64), np.full(len(samples), len(a)),
                                  stops - lengths, lengths)
    return np.sqrt(totals / (len(a) + lengths))


TRACK_BLOCK = 1 << 20  # dot products computed at once (8 MB)
SLOTS = 4  # pieces of one sample that overlap a stretch frame: at most 3 (hop half the length, rounded down)


@compiled.njit(error_model="numpy")
def _track_rows(dots, first, n, stretch_norms, norms, bounds, whole, pieces, sums):
    """:func:`track_distances` over stretch frames first.. (``dots`` their dot products with every
    sample frame): each frame's squared distances, then one DTW row of each alignment it is in;
    the rows so far are kept in ``whole`` and ``pieces`` between calls."""
    row = np.empty(dots.shape[1])
    for r in range(dots.shape[0]):
        i = first + r
        for j in range(len(row)):
            row[j] = max(stretch_norms[i] + norms[j] - 2.0 * dots[r, j], 0.0)
        for s in range(len(bounds) - 1):
            lo, hi = bounds[s], bounds[s + 1]
            m = hi - lo
            if n <= 2 * m:  # aligned whole
                _dtw_step(row[lo:hi], whole[lo:hi], i == 0)
                if i == n - 1:
                    sums[s] = np.sqrt(whole[hi - 1] / (n + m))
                continue
            hop = max(m // 2, 1)
            for p in range(max(0, (i - m) // hop + 1), min(i // hop, (n - m) // hop) + 1):
                start = p * hop  # the pieces with start <= i < start + m
                total = pieces[p % SLOTS, lo:hi]
                _dtw_step(row[lo:hi], total, i == start)
                if i == start + m - 1:
                    sums[s] += np.sqrt(total[m - 1] / (2 * m))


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


BOX_COMPILED_CELLS = 1 << 20  # frames x samples from which the box distances' loop runs compiled
BOUND_SLACK = 1e-9  # what a lower bound gives away for the rounding of the distances it bounds


@compiled.njit(error_model="numpy")
def _box_distances(stretch, lows, highs):
    """Per sample and stretch frame, the squared distance from the frame to the sample's box
    (samples, n): no frame of the sample is nearer."""
    out = np.empty((lows.shape[0], stretch.shape[0]))
    for s in range(lows.shape[0]):
        for i in range(stretch.shape[0]):
            total = 0.0
            for d in range(stretch.shape[1]):
                gap = max(lows[s, d] - stretch[i, d], stretch[i, d] - highs[s, d], 0.0)
                total += gap * gap
            out[s, i] = total
    return out


def _box_distances_numpy(stretch, lows, highs):
    """:func:`_box_distances`, its sums over columns in its order."""
    total = np.zeros((lows.shape[0], stretch.shape[0]))
    for d in range(stretch.shape[1]):
        gap = np.maximum(np.maximum(lows[:, d, None] - stretch[None, :, d], stretch[None, :, d] - highs[:, d, None]), 0.0)
        total = total + gap * gap
    return total


def track_bounds(stretch: np.ndarray, bank: SampleBank) -> np.ndarray:
    """A lower bound of each of :func:`track_distances`, far cheaper: an alignment matches every
    stretch frame to some sample frame, so its cost is at least the sum over the stretch frames of
    their squared distances to the sample's box; taken over the same pieces, less a slack for the
    rounding of the distances bounded (:data:`BOUND_SLACK`)."""
    if not len(bank):
        return np.zeros(0)
    stretch = np.ascontiguousarray(stretch, dtype=float)
    n = len(stretch)
    kernel = _box_distances if compiled.large(n * len(bank), BOX_COMPILED_CELLS) else _box_distances_numpy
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
    whole, pieces, sums = np.empty(total), np.empty((SLOTS, total)), np.zeros(len(bank))
    norms = (stretch * stretch).sum(axis=1)
    block = max(1, TRACK_BLOCK // max(total, 1))  # stretch frames per matrix product
    at_once = n <= 2 * bank.lengths  # aligned whole, else in pieces
    blocks = np.where(at_once, 1, (n - bank.lengths) // np.maximum(bank.lengths // 2, 1) + 1)
    padded = int(blocks.sum()) * (n if at_once.any() else int(bank.lengths.max())) * int(bank.lengths.max())
    if not compiled.large(n * total, DTW_COMPILED_CELLS) and padded < PADDED_CELLS:
        return _track_distances_numpy(stretch, norms, bank, block)
    for first in range(0, n, block):
        _track_rows(stretch[first:first + block] @ bank.columns, first, n, norms, bank.norms, bank.bounds,
                    whole, pieces, sums)
    cut = n > 2 * bank.lengths
    sums[cut] /= (n - bank.lengths[cut]) // np.maximum(bank.lengths[cut] // 2, 1) + 1  # the mean over pieces
    return sums


def _track_distances_numpy(stretch: np.ndarray, norms: np.ndarray, bank: SampleBank, block: int) -> np.ndarray:
    """:func:`track_distances` as :func:`_track_rows` computes it: each row's squared distances, the
    alignments whole or of each piece, a sample's pieces summed in order."""
    n = len(stretch)
    cost = np.concatenate([np.maximum(norms[first:first + block, None] + bank.norms[None, :]
                                      - 2.0 * (stretch[first:first + block] @ bank.columns), 0.0)
                           for first in range(0, n, block)])
    row_starts, rows, column_starts, columns, owner = [], [], [], [], []
    for s, (lo, m) in enumerate(zip(bank.bounds[:-1], bank.lengths)):
        if n <= 2 * m:
            starts = [0]
        else:
            hop = max(m // 2, 1)
            starts = [p * hop for p in range((n - m) // hop + 1)]
        for start in starts:
            row_starts.append(start)
            rows.append(m if n > 2 * m else n)
            column_starts.append(lo)
            columns.append(m)
            owner.append(s)
    totals = _block_dtw_numpy(cost, *(np.array(x, dtype=np.int64) for x in (row_starts, rows, column_starts, columns)))
    sums = np.zeros(len(bank))
    for s, total, r, m in zip(owner, totals, rows, columns):
        whole = n <= 2 * m
        part = np.sqrt(total / (n + m)) if whole else np.sqrt(total / (2 * m))
        sums[s] = part if whole else sums[s] + part
    cut = n > 2 * bank.lengths
    sums[cut] /= (n - bank.lengths[cut]) // np.maximum(bank.lengths[cut] // 2, 1) + 1
    return sums


SIMILARITY_CHUNK = 512


@compiled.njit(error_model="numpy")
def _similarities(reference, take_columns, starts, weights, scales):
    """The loops of :func:`similarity_matrix`: ``take_columns`` is the take transposed (D, N) so that
    each reference key pose meets all take key poses along contiguous rows."""
    count, dims = reference.shape
    columns = take_columns.shape[1]
    groups = len(weights)
    take_norms = np.zeros((groups, columns))
    for g in range(groups):
        for k in range(starts[g], starts[g + 1]):
            for n in range(columns):
                take_norms[g, n] += take_columns[k, n] * take_columns[k, n]
    out = np.zeros((count, columns))
    dot = np.empty(SIMILARITY_CHUNK)
    for first in range(0, columns, SIMILARITY_CHUNK):  # take key poses that stay in cache together
        width = min(columns, first + SIMILARITY_CHUNK) - first
        products = dot[:width]
        for r in range(count):
            row = out[r, first:first + width]
            for g in range(groups):
                norm = 0.0
                products[:] = 0.0
                for k in range(starts[g], starts[g + 1]):
                    value = reference[r, k]
                    norm += value * value
                    column = take_columns[k, first:first + width]
                    for n in range(width):
                        products[n] += value * column[n]
                weight, scale, norms = weights[g], scales[r, g], take_norms[g, first:first + width]
                for n in range(width):
                    distance = np.sqrt(max(norm + norms[n] - 2.0 * products[n], 0.0))
                    row[n] += weight * (1.0 - min(distance / scale, 1.0))
    return out


def _similarities_numpy(reference, take_columns, starts, weights, scales):
    """:func:`_similarities` over all pairs at once, its sums in its order."""
    out = np.zeros((len(reference), take_columns.shape[1]))
    for g in range(len(weights)):
        norm, take_norm, products = 0.0, 0.0, 0.0
        for k in range(starts[g], starts[g + 1]):
            value, column = reference[:, k], take_columns[k]
            take_norm = take_norm + column * column
            norm = norm + value * value
            products = products + value[:, None] * column[None, :]
        distance = np.sqrt(np.maximum(norm[:, None] + take_norm[None, :] - 2.0 * products, 0.0))
        out += weights[g] * (1.0 - np.minimum(distance / scales[:, g, None], 1.0))
    return out


def similarity_matrix(reference: np.ndarray, take: np.ndarray, importances: np.ndarray) -> np.ndarray:
    """The thesis's similarity ``1 - min(|w - v| / |w|, 1)`` per feature group, importance-weighted,
    of every reference key pose w (L, D) with every take key pose v (N, D): (L, N) in [0, 1].

    Per group, squared distances come from |a|^2 + |b|^2 - 2 a.b, so a long take costs L x N x D
    multiply-adds and L x N x groups square roots, in one compiled pass.
    """
    weights = importances / importances.sum()
    starts = np.concatenate([[0], np.cumsum([size for _, size in GROUPS])])
    scales = np.maximum(group_norms(reference), SIMILARITY_FLOOR)
    kernel = _similarities if compiled.large(len(reference) * len(take), SIMILARITY_COMPILED_PAIRS) else _similarities_numpy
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
    if compiled.large(sims.size, ALIGNMENT_COMPILED_CELLS):
        score, start = _alignment(sims, max_advance)
    else:
        score, start = _aligned_numpy(sims, max_advance)
        score = score / sims.shape[1]
    return (score, start) if stacked else (score[0], start[0])


def _aligned_numpy(sims: np.ndarray, max_advance: int) -> tuple[np.ndarray, np.ndarray]:
    """The recurrence of :func:`_alignment` over a stack (R, rows, columns), a row at a time:
    the summed scores (not yet over the rows) and the start columns, (R, columns) each."""
    count, rows, columns = sims.shape
    score = sims[:, 0, :].copy()
    start = np.broadcast_to(np.arange(columns), (count, columns)).copy()
    at = np.arange(columns)
    for i in range(1, rows):
        best, source = score.copy(), np.broadcast_to(at, (count, columns)).copy()
        for advance in range(1, min(max_advance, columns - 1) + 1):
            later = score[:, :-advance] > best[:, advance:]  # a strictly better score further back
            best[:, advance:] = np.where(later, score[:, :-advance], best[:, advance:])
            source[:, advance:] = np.where(later, at[:-advance], source[:, advance:])
        score = best + sims[:, i, :]
        start = np.take_along_axis(start, source, axis=1)
    return score, start


@compiled.njit(error_model="numpy")
def _alignment(sims, max_advance):
    """The recurrence of :func:`subsequence_alignment` over a stack (R, rows, columns): per column,
    from the row before, the best of staying or advancing up to ``max_advance`` (the least advance
    on a tie); right to left, so the row before is still there to read."""
    count, rows, columns = sims.shape
    scores = np.empty((count, columns))
    starts = np.empty((count, columns), dtype=np.int64)
    for r in range(count):
        score, start = scores[r], starts[r]
        for j in range(columns):
            score[j] = sims[r, 0, j]
            start[j] = j
        for i in range(1, rows):
            for j in range(columns - 1, -1, -1):
                best, from_column = score[j], j
                for advance in range(1, min(max_advance, j) + 1):
                    if score[j - advance] > best:
                        best, from_column = score[j - advance], j - advance
                score[j] = best + sims[r, i, j]
                start[j] = start[from_column]
        for j in range(columns):
            score[j] /= rows
    return scores, starts


MAX_TEMPO_RATIO = 3.0  # a matched stretch lasts between 1/3 and 3 times its reference
MIN_ENERGY_RATIO = 0.5  # and every body part (legs, arms, torso) moves at least half as much as in it,
STILL_PART_SPEED = 0.2  # unless the reference hardly moves it (a wave's legs): then it need not move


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
        self.needed = np.where(energy >= STILL_PART_SPEED, MIN_ENERGY_RATIO * energy, 0.0)


@compiled.njit(error_model="numpy")
def _match(similarities, rows, bounds, spans, needed, take_times, take_energy, max_advance):
    """The loops of :func:`match_references`: per reference in turn, its alignment ending at each
    take key pose (:func:`_alignment`), the tempo and motion checks, and the best so far."""
    columns = similarities.shape[1]
    best = np.zeros(columns)
    best_start = np.arange(columns)
    score = np.empty(columns)
    start = np.empty(columns, dtype=np.int64)
    for r in range(len(bounds) - 1):
        first, length = bounds[r], bounds[r + 1] - bounds[r]
        for j in range(columns):
            score[j] = similarities[rows[first], j]
            start[j] = j
        for i in range(1, length):
            row = rows[first + i]
            for j in range(columns - 1, -1, -1):
                value, from_column = score[j], j
                for advance in range(1, min(max_advance, j) + 1):
                    if score[j - advance] > value:
                        value, from_column = score[j - advance], j - advance
                score[j] = value + similarities[row, j]
                start[j] = start[from_column]
        reference_span = spans[r]
        for j in range(columns):
            value = score[j] / length
            span = take_times[j] - take_times[start[j]]
            if not (span <= MAX_TEMPO_RATIO * reference_span and span >= reference_span / MAX_TEMPO_RATIO):
                continue
            stretch = max(span / reference_span, 1.0)  # slower: as far, not as fast
            moving = True
            for p in range(take_energy.shape[1]):
                energy = (take_energy[j + 1, p] - take_energy[start[j], p]) / (j + 1 - start[j])
                if not energy * stretch >= needed[r, p]:
                    moving = False
                    break
            if moving and value > best[j]:
                best[j], best_start[j] = value, start[j]
    return best, best_start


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
    :data:`MAX_TEMPO_RATIO` from its reference's, or in which a body part moves less than
    :data:`MIN_ENERGY_RATIO` of the reference's (if it moves there at :data:`STILL_PART_SPEED` or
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
                 np.ascontiguousarray(take_times, dtype=float), take_energy, 2)
    if compiled.large(len(references.rows) * similarities.shape[1], ALIGNMENT_COMPILED_CELLS):
        return _match(*arguments)
    return _match_numpy(*arguments)


def _match_numpy(similarities, rows, bounds, spans, needed, take_times, take_energy, max_advance):
    """:func:`_match` with numpy: the references of each length aligned together
    (:func:`_aligned_numpy`), then the checks, and per take key pose the first best reference."""
    columns = similarities.shape[1]
    lengths = np.diff(bounds)
    values, starts = np.zeros((len(lengths), columns)), np.zeros((len(lengths), columns), dtype=np.int64)
    at = np.arange(columns)
    for length in np.unique(lengths):
        group = np.flatnonzero(lengths == length)
        sims = similarities[rows[bounds[group][:, None] + np.arange(length)]]  # (G, length, columns)
        score, start = _aligned_numpy(sims, max_advance)
        value = score / length
        span = take_times[at] - take_times[start]
        reference_span = spans[group][:, None]
        tempo = (span <= MAX_TEMPO_RATIO * reference_span) & (span >= reference_span / MAX_TEMPO_RATIO)
        stretch = np.maximum(span / reference_span, 1.0)
        moving = np.ones_like(tempo)
        for p in range(take_energy.shape[1]):
            energy = (take_energy[at + 1, p] - take_energy[start, p]) / (at + 1 - start)
            moving &= energy * stretch >= needed[group, p][:, None]
        values[group] = np.where(tempo & moving, value, 0.0)
        starts[group] = start
    first = np.argmax(values, axis=0)  # the first reference of the highest score
    best = values[first, at] if len(lengths) else np.zeros(columns)
    found = best > 0
    return np.where(found, best, 0.0), np.where(found, starts[first, at] if len(lengths) else at, at)
