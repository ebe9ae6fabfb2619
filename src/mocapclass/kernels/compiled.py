"""Compiled loops that cost a process nothing until it needs them.

Importing numba costs a process 0.15 s and loading its first cached kernel 0.2 s more: more than
recognizing a short take. So each compiled loop has a plain numpy twin that does the same
arithmetic in the same order (the same numbers to the last bit; the tests compare them), and
the loop is compiled only where the input is large enough for the twin to be the slower
(:func:`large`, the sizes measured in docs/speed.md). :func:`njit` marks a loop: numba is
imported, and every loop marked in that module compiled (or loaded from numba's cache), on the
first call of any of them."""

from __future__ import annotations

import os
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


_SAID = []


def _compile(module) -> None:
    """Every loop marked in ``module`` compiled, in the order marked (one calls those before it);
    where numba's cache holds none of them yet (the first command after an install), said once."""
    import numba

    if not _SAID and not any(_cached(module, function) for function, _ in module._UNCOMPILED):
        _SAID.append(True)
        print("mocapclass: compiling its numeric loops for this machine, once (this command takes a few seconds "
              "longer; later ones load them)", file=sys.stderr, flush=True)

    for function, options in module._UNCOMPILED:
        setattr(module, function.__name__, numba.njit(cache=True, nogil=True, **options)(function))
    module._UNCOMPILED.clear()


def _cached(module, function) -> bool:
    """Whether numba's cache beside ``module`` holds ``function`` (its index file), or cannot be
    told (a cache elsewhere: a folder this user cannot write)."""
    folder = os.path.join(os.path.dirname(module.__file__), "__pycache__")
    if not os.access(folder if os.path.isdir(folder) else os.path.dirname(folder), os.W_OK):
        return True
    name = f"{module.__name__.rsplit('.', 1)[-1]}.{function.__qualname__}-{function.__code__.co_firstlineno}"
    return os.path.exists(os.path.join(folder, f"{name}.py{sys.version_info[0]}{sys.version_info[1]}.nbi"))


def large(size: int, threshold: int) -> bool:
    """Whether work of ``size`` goes to the compiled loop: from ``threshold`` on, and always where
    numba is loaded already (it costs nothing more there: a test run or a benchmark takes half the
    time). The twins give the same numbers, so which one ran never shows: benchmarks/same_answers.py
    found 0 of 434 answers differing either way (twins below the thresholds in every process, or
    the loops once numba was loaded)."""
    return size >= threshold or "numba" in sys.modules


# Every size from which a compiled loop runs rather than its numpy twin (measured in docs/speed.md):
DTW_CELLS = 1_000_000  # cost-matrix cells of the DTWs (kernels.alignment)
PADDED_CELLS = 8_000_000  # or cells of the twin's blocks padded to the largest (64 MB)
SIMILARITY_PAIRS = 200_000  # reference x take key poses of the similarities
ALIGNMENT_CELLS = 2_000_000  # reference key poses x take key poses of the alignments
BOX_CELLS = 1 << 20  # stretch frames x samples of the box distances (the track distances' bounds)
COVER_WINDOWS = 2_000  # windows (classes x key poses) covering frames (kernels.signals)
PEAK_SAMPLES = 20_000  # signal samples of the peak finder (kernels.signals)
FRAMES_JOINTS = 200_000  # frames x joints of forward kinematics (kernels.kinematics)
SCAN_BYTES = 4 << 20  # bytes of a BVH file's motion numbers (kernels.scan)
THREADED_WORK = 1 << 20  # cells (alignment or similarity) from which work is shared out over the cores


def mapped(function, items, work: int) -> list:
    """``[function(x) for x in items]``, on a thread per core where the work (cells of the
    compiled loops) is large and numba loaded: the loops let go of Python's lock, so two classes'
    windows are matched at once (10-minute take: 0.19 -> 0.11 s). Each item is computed alone, so
    the numbers are the same either way. Not for the stretches' alignments: their numpy and
    matrix products hold the lock or use the cores already (two threads were slower)."""
    items = list(items)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    workers = min(len(items), cores)
    if workers < 2 or work < THREADED_WORK or "numba" not in sys.modules:
        return [function(x) for x in items]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(function, items))
