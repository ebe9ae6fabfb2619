"""Compiled loops over one-dimensional signals and windows, each beside its numpy twin: the
prominent peaks of a signal (:mod:`~mocapclass.body.keyposes`) and the frames that windows of key
poses cover (:mod:`~mocapclass.recognition.windows`)."""

from __future__ import annotations

import numpy as np

from . import compiled


@compiled.njit()
def prominent_peaks_loop(x, tau):
    """:func:`prominent_peaks` in one compiled pass."""
    n = len(x)
    out = np.empty(n, dtype=np.int64)
    count, i = 0, 1
    while i < n - 1:
        if x[i - 1] < x[i]:
            ahead = i + 1
            while ahead < n - 1 and x[ahead] == x[i]:
                ahead += 1
            if x[ahead] < x[i]:
                peak = (i + ahead - 1) // 2
                left, j = x[peak], peak
                while j >= 0 and x[j] <= x[peak]:
                    left = min(left, x[j])
                    j -= 1
                right, j = x[peak], peak
                while j <= n - 1 and x[j] <= x[peak]:
                    right = min(right, x[j])
                    j += 1
                if x[peak] - max(left, right) >= tau:
                    out[count] = peak
                    count += 1
                i = ahead
        i += 1
    return out[:count]




def prominent_peaks_numpy(x: np.ndarray, tau: float) -> np.ndarray:
    """:func:`prominent_peaks_loop` with numpy: the runs of equal samples that rise from the one before
    and fall to the one after (not touching the ends), their middles, and each one's prominence."""
    n = len(x)
    if n < 3:
        return np.zeros(0, dtype=np.int64)
    starts = np.flatnonzero(np.concatenate([[True], x[1:] != x[:-1]]))  # runs of equal samples
    ends = np.concatenate([starts[1:], [n]]) - 1
    inner = (starts >= 1) & (ends <= n - 2)
    starts, ends = starts[inner], ends[inner]
    rising = x[starts - 1] < x[starts]
    falling = x[np.minimum(ends + 1, n - 1)] < x[starts]
    peaks = ((starts + ends) // 2)[rising & falling]
    out = []
    for peak in peaks:
        height = x[peak]
        higher = np.flatnonzero(~(x[:peak] <= height))  # a higher sample or a missing one ends the search
        left = x[(higher[-1] + 1 if len(higher) else 0):peak + 1].min()
        higher = np.flatnonzero(~(x[peak:] <= height))
        right = x[peak:(peak + higher[0] if len(higher) else n)].min()
        if height - max(left, right) >= tau:
            out.append(peak)
    return np.array(out, dtype=np.int64)




def cover_numpy(value, start, halfway, limits, frames):
    """:func:`cover_loops`, a window at a time."""
    known = np.zeros(frames, dtype=bool)
    matched = np.zeros((value.shape[0], frames))
    for m, k in zip(*np.nonzero(value > 0)):
        first, stop = halfway[start[m, k]], halfway[k + 1]
        np.maximum(matched[m, first:stop], value[m, k], out=matched[m, first:stop])
        if value[m, k] >= limits[m]:
            known[first:stop] = True
    return known, matched


def cover(value, start, halfway, limits, frames):
    return (cover_loops if compiled.large(value.size, compiled.COVER_WINDOWS) else cover_numpy)(
        value, start, halfway, limits, frames)


@compiled.njit()
def cover_loops(value, start, halfway, limits, frames):
    """The loops of :meth:`Recognizer.is_learned`: window k of class m claims frames
    halfway[start[m, k]]..halfway[k + 1] - 1 with its score ``value[m, k]``; a frame is known where
    such a window reaches its class's limit."""
    known = np.zeros(frames, dtype=np.bool_)
    matched = np.zeros((value.shape[0], frames))
    for m in range(value.shape[0]):
        for k in range(value.shape[1]):
            if value[m, k] <= 0:
                continue
            reached = value[m, k] >= limits[m]
            for f in range(halfway[start[m, k]], halfway[k + 1]):
                matched[m, f] = max(matched[m, f], value[m, k])
                if reached:
                    known[f] = True
    return known, matched
