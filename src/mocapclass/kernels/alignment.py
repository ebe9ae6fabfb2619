"""The compiled loops of comparing key poses and tracks (:mod:`~mocapclass.recognition.compare`),
each beside its numpy twin that does the same arithmetic in the same order: dynamic time warping
of blocks of one cost matrix, the stretch-to-samples track distances and their lower bounds, the
importance-weighted similarities, the subsequence alignment and the references' matches."""

from __future__ import annotations

import numpy as np

from . import compiled

TRACK_BLOCK = 1 << 20  # dot products computed at once (8 MB)
SLOTS = 4  # pieces of one sample that overlap a stretch frame: at most 3 (hop half the length, rounded down)
SIMILARITY_CHUNK = 512  # take key poses that stay in cache together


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
def block_dtw(cost, starts, stops, rows):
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


def dtw_numpy(cost: np.ndarray) -> np.ndarray:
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


def block_dtw_numpy(cost, row_starts, rows, column_starts, columns) -> np.ndarray:
    """The DTW cost of blocks of one cost matrix, block k its ``rows[k]`` rows from ``row_starts[k]``
    and ``columns[k]`` columns from ``column_starts[k]`` (what :func:`block_dtw` and
    :func:`track_rows` align), all blocks at once."""
    if not len(rows):
        return np.zeros(0)
    at_row = np.minimum(row_starts[:, None] + np.arange(rows.max()), cost.shape[0] - 1)
    at_column = np.minimum(column_starts[:, None] + np.arange(columns.max()), cost.shape[1] - 1)
    total = dtw_numpy(cost[at_row[:, :, None], at_column[:, None, :]])
    return total[np.arange(len(rows)), rows - 1, columns - 1]






@compiled.njit(error_model="numpy")
def track_rows(dots, first, n, stretch_norms, norms, bounds, whole, pieces, sums):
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


@compiled.njit(error_model="numpy")
def box_distances(stretch, lows, highs):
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


def box_distances_numpy(stretch, lows, highs):
    """:func:`box_distances`, its sums over columns in its order."""
    total = np.zeros((lows.shape[0], stretch.shape[0]))
    for d in range(stretch.shape[1]):
        gap = np.maximum(np.maximum(lows[:, d, None] - stretch[None, :, d], stretch[None, :, d] - highs[:, d, None]), 0.0)
        total = total + gap * gap
    return total


def track_distances_numpy(stretch: np.ndarray, norms: np.ndarray, bank, block: int) -> np.ndarray:
    """:func:`track_distances` as :func:`track_rows` computes it: each row's squared distances, the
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
    totals = block_dtw_numpy(cost, *(np.array(x, dtype=np.int64) for x in (row_starts, rows, column_starts, columns)))
    sums = np.zeros(len(bank))
    for s, total, r, m in zip(owner, totals, rows, columns):
        whole = n <= 2 * m
        part = np.sqrt(total / (n + m)) if whole else np.sqrt(total / (2 * m))
        sums[s] = part if whole else sums[s] + part
    cut = n > 2 * bank.lengths
    sums[cut] /= (n - bank.lengths[cut]) // np.maximum(bank.lengths[cut] // 2, 1) + 1
    return sums




@compiled.njit(error_model="numpy")
def similarities(reference, take_columns, starts, weights, scales):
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


def similarities_numpy(reference, take_columns, starts, weights, scales):
    """:func:`similarities` over all pairs at once, its sums in its order."""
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


def aligned_numpy(sims: np.ndarray, max_advance: int) -> tuple[np.ndarray, np.ndarray]:
    """The recurrence of :func:`alignment` over a stack (R, rows, columns), a row at a time:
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
def alignment(sims, max_advance):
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


@compiled.njit(error_model="numpy")
def match(similarities, rows, bounds, spans, needed, take_times, take_energy, max_advance, max_tempo):
    """The loops of :func:`match_references`: per reference in turn, its alignment ending at each
    take key pose (:func:`alignment`), the tempo and motion checks, and the best so far."""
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
            if not (span <= max_tempo * reference_span and span >= reference_span / max_tempo):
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


def match_numpy(similarities, rows, bounds, spans, needed, take_times, take_energy, max_advance, max_tempo):
    """:func:`match` with numpy: the references of each length aligned together
    (:func:`aligned_numpy`), then the checks, and per take key pose the first best reference."""
    columns = similarities.shape[1]
    lengths = np.diff(bounds)
    values, starts = np.zeros((len(lengths), columns)), np.zeros((len(lengths), columns), dtype=np.int64)
    at = np.arange(columns)
    for length in np.unique(lengths):
        group = np.flatnonzero(lengths == length)
        sims = similarities[rows[bounds[group][:, None] + np.arange(length)]]  # (G, length, columns)
        score, start = aligned_numpy(sims, max_advance)
        value = score / length
        span = take_times[at] - take_times[start]
        reference_span = spans[group][:, None]
        tempo = (span <= max_tempo * reference_span) & (span >= reference_span / max_tempo)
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
