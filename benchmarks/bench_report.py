"""The report of a long take: the time to write its page beyond recognizing it, and its size.

Usage: python benchmarks/bench_report.py [--data DIR] [--minutes 10] [--store learned] [--repeats 3]

A take of real CMU frames at 120 fps laid end to end (bench_recognize.py's) for ``--minutes``,
recognized with the shipped walk/run/jump model (or ``--store``), then its page made from the read
take and the recognition (``report.take_page``) ``--repeats`` times: printed, the median seconds
of making the page and writing it (target <= 1 s for 10 minutes), the recognition's seconds beside
it, and the file's size (target <= 15 MB).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_recognize import long_take  # noqa: E402

from mocapclass import Classifier  # noqa: E402
from mocapclass.io.files import write_atomic  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.outputs.report import take_page  # noqa: E402
from mocapclass.io.takes import load_take  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--store", type=Path, default=ROOT / "learned")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    recognizer = Classifier.from_store(args.store).recognizer
    with tempfile.TemporaryDirectory() as folder:
        path = long_take(args.data, args.minutes, Path(folder))
        take = load_take(str(path))
        start = time.perf_counter()
        result = recognizer.recognize(read_features(take))
        recognizing = time.perf_counter() - start
        seconds = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            page = take_page(take, result)
            write_atomic(Path(folder) / "page.html", page.encode("utf-8"))
            seconds.append(time.perf_counter() - start)
        size = (Path(folder) / "page.html").stat().st_size
    frames = result.frames
    print(f"{args.minutes:g} min ({frames} frames at 120 fps, {len(result.segments)} segments): recognized in "
          f"{recognizing:.2f} s; the page made and written in {np.median(seconds):.2f} s (median of {args.repeats}; "
          f"target <= 1 s), {size / 1e6:.1f} MB (target <= 15 MB)")


if __name__ == "__main__":
    main()
