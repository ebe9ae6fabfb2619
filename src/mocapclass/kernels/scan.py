"""The compiled scanner of a BVH file's motion numbers (:mod:`~mocapclass.io.formats.bvh`) beside
its numpy twin: each number as ``float()`` reads it."""

from __future__ import annotations

import re

import numpy as np

from . import compiled


POWERS_OF_TEN = np.array([10.0 ** k for k in range(23)])  # each exact in a double


@compiled.njit(error_model="numpy")
def scan(data, start, lines, powers):
    """Rows of whitespace-separated plain decimals (``-12.345``, ``1e-05``) from byte ``start``, in
    one pass (``lines`` bounds the rows): (values, True), or (empty, False) at anything else (rows
    of other lengths, ``nan``, other text, digits beyond a double's 2^53). Each number is its
    digits as a whole number divided or multiplied by a power of ten, both exact in a double, so
    the one rounding is IEEE's: the value ``float()`` gives."""
    failed = (np.zeros((0, 0)), False)
    n = len(data)
    p, width, rows, in_row = start, -1, 0, 0
    out = np.empty(0)
    while True:
        while p < n and (data[p] == 32 or data[p] == 9 or data[p] == 13):
            p += 1
        if p == n or data[p] == 10:  # a line ends: a row if it held numbers
            if in_row:
                if width < 0:  # the first row's numbers move from the scratch array
                    width = in_row
                    first = out[:width].copy()
                    out = np.empty(lines * width)
                    out[:width] = first
                elif in_row != width:
                    return failed
                rows += 1
                in_row = 0
            if p == n:
                break
            p += 1
            continue
        if width >= 0 and in_row == width:
            return failed
        negative = False
        if data[p] == 45 or data[p] == 43:
            negative = data[p] == 45
            p += 1
        mantissa, scale, begin = 0, 0, p
        while p < n and 48 <= data[p] <= 57:  # the whole part
            mantissa = mantissa * 10 + (data[p] - 48)
            p += 1
        digits = p - begin
        if p < n and data[p] == 46:  # the fraction
            p += 1
            begin = p
            while p < n and 48 <= data[p] <= 57:
                mantissa = mantissa * 10 + (data[p] - 48)
                p += 1
            scale = p - begin
            digits += scale
        if digits == 0 or digits > 18 or mantissa > 9007199254740992:  # exact in an int64, then in a double
            return failed
        if p < n and (data[p] == 101 or data[p] == 69):  # an exponent
            p += 1
            sign = 1
            if p < n and (data[p] == 45 or data[p] == 43):
                sign = -1 if data[p] == 45 else 1
                p += 1
            exponent, any_digit = 0, False
            while p < n and 48 <= data[p] <= 57 and exponent < 1000:
                exponent = exponent * 10 + (data[p] - 48)
                any_digit = True
                p += 1
            if not any_digit:
                return failed
            scale -= sign * exponent
        if p < n and not (data[p] == 32 or data[p] == 9 or data[p] == 13 or data[p] == 10):
            return failed
        if scale >= 0:
            if scale > 22:
                return failed
            value = mantissa / powers[scale]
        else:
            if -scale > 22 or mantissa * powers[-scale] > 9007199254740992.0:
                return failed
            value = mantissa * powers[-scale]
        if width < 0:  # the first row: its numbers go to a scratch array until its width is known
            if in_row == 0:
                out = np.empty(4096)
            if in_row == len(out):
                return failed
        out[rows * max(width, 0) + in_row] = -value if negative else value
        in_row += 1
    if rows == 0:
        return failed
    return out[:rows * width].reshape(rows, width), True




_NOT_PLAIN = re.compile(rb"[^0-9eE.+\- \t\r\n]")


def scan_numpy(raw: bytes, start: int) -> np.ndarray | None:
    """:func:`scan`'s rows by splitting the text (each number as ``float()`` reads it, as there)."""
    if _NOT_PLAIN.search(raw, start):
        return None
    rows = [line.split() for line in raw[start:].split(b"\n")]
    rows = [row for row in rows if row]
    if not rows or any(len(row) != len(rows[0]) for row in rows):
        return None
    try:
        return np.array([float(token) for row in rows for token in row]).reshape(len(rows), len(rows[0]))
    except ValueError:  # "1.2.3", "--1", "1e": not plain decimals
        return None


def scan_numbers(raw: bytes, start: int) -> np.ndarray | None:
    """The rows of numbers from byte ``start`` of ``raw`` (:func:`scan`), or None when they are
    not all plain decimals in rows of one length (``numpy.loadtxt`` then reads them)."""
    if not compiled.large(len(raw) - start, compiled.SCAN_BYTES):
        return scan_numpy(raw, start)
    values, ok = scan(np.frombuffer(raw, dtype=np.uint8), start, raw.count(b"\n", start) + 1, POWERS_OF_TEN)
    return values if ok else None
