"""Compiled loops that cost a process nothing until it needs them.

Importing numba costs a process 0.15 s and loading its first cached kernel 0.2 s more: more than
recognizing a short take. So each compiled loop has a plain numpy twin that does the same
arithmetic in the same order (the same numbers to the last bit; the tests compare them), and
the loop is compiled only where the input is large enough for the twin to be the slower
(:func:`large`, the sizes measured in docs/speed.md). :func:`njit` marks a loop: numba is
imported, and every loop marked in that module compiled (or loaded from numba's cache), on the
first call of any of them."""

from __future__ import annotations

import sys


def njit(**options):
    """``numba.njit(cache=True, nogil=True, **options)``, applied on the first call."""

    def mark(function):
        module = sys.modules[function.__module__]
        pending = module.__dict__.setdefault("_UNCOMPILED", [])
        pending.append((function, options))

        def first_call(*args):
            _compile(module)
            return getattr(module, function.__name__)(*args)

        first_call.__name__, first_call.__doc__, first_call.python = function.__name__, function.__doc__, function
        return first_call

    return mark


def _compile(module) -> None:
    """Every loop marked in ``module`` compiled, in the order marked (one calls those before it)."""
    import numba

    for function, options in module._UNCOMPILED:
        setattr(module, function.__name__, numba.njit(cache=True, nogil=True, **options)(function))
    module._UNCOMPILED.clear()


def large(size: int, threshold: int) -> bool:
    """Whether work of ``size`` goes to the compiled loop: from ``threshold`` on, and always where
    numba is loaded already (it costs nothing more there: a test run or a benchmark takes half the
    time). The twins give the same numbers, so which one ran never shows: benchmarks/same_answers.py
    found 0 of 434 answers differing either way (twins below the thresholds in every process, or
    the loops once numba was loaded)."""
    return size >= threshold or "numba" in sys.modules
