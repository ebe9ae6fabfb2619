"""One-dimensional filters along the first axis, edges extended with the nearest value: the three of
``scipy.ndimage`` the features use (``gaussian_filter1d``, ``uniform_filter1d``,
``minimum_filter1d`` with ``mode="nearest"``), in numpy, so that a command need not import
scipy.ndimage (0.13 s a process). Each adds in the order scipy's C loops do, so the numbers are
the same to the last bit (tests/test_compiled.py compares them with scipy's)."""

from __future__ import annotations

import numpy as np


def _extended(x: np.ndarray, before: int, after: int) -> np.ndarray:
    """``x`` with its first row repeated ``before`` times ahead and its last ``after`` times after."""
    return np.concatenate([np.repeat(x[:1], before, axis=0), x, np.repeat(x[-1:], after, axis=0)])


def gaussian(x: np.ndarray, sigma: float, truncate: float = 4.0) -> np.ndarray:
    """``scipy.ndimage.gaussian_filter1d(x, sigma, axis=0, mode="nearest")``: the kernel reaches
    ``int(truncate * sigma + 0.5)`` rows each side, its taps summed outermost first."""
    x = np.asarray(x, dtype=float)
    radius = int(truncate * float(sigma) + 0.5)
    taps = np.exp(-0.5 / (sigma * sigma) * np.arange(-radius, radius + 1) ** 2)
    taps /= taps.sum()
    n, padded = len(x), _extended(x, radius, radius)
    out = padded[radius:radius + n] * taps[radius]
    for k in range(radius, 0, -1):
        out = out + (padded[radius + k:radius + k + n] + padded[radius - k:radius - k + n]) * taps[radius + k]
    return out


def uniform(x: np.ndarray, size: int) -> np.ndarray:
    """``scipy.ndimage.uniform_filter1d(x, size, axis=0, mode="nearest")``: the mean of rows
    i - size // 2 .. i + (size - 1) // 2 ... as a running sum (the first window's, then each row
    entering less the one leaving)."""
    x = np.asarray(x, dtype=float)
    n, left = len(x), size // 2
    right = size - left - 1
    padded = _extended(x, left + 1, right + 1)
    first = padded[1]
    for k in range(2, size + 1):
        first = first + padded[k]
    steps = padded[left + right + 2:left + right + 1 + n] - padded[1:n]
    return np.cumsum(np.concatenate([first[None], steps]), axis=0) / size


def minimum(x: np.ndarray, size: int) -> np.ndarray:
    """``scipy.ndimage.minimum_filter1d(x, size, mode="nearest")`` of a 1-D ``x``."""
    x = np.asarray(x)
    left = size // 2
    padded = _extended(x, left, size - left - 1)
    return np.lib.stride_tricks.sliding_window_view(padded, size).min(axis=1)
