"""Recognition speed against 10 learned classes, on long 120 fps takes, beside an older revision's.

Usage: python benchmarks/bench_recognize.py [--data DIR] [--minutes 1 2 10] [--against REV] [--repeats N]

Classes: the ten Bandai-Namco contents with all 15 styles (walk, run, dash, walk-back, walk-left,
walk-right, bow, bye, byebye, guide), each learned from 5 styles. Long takes: the real frames of the
CMU 120 fps takes (01_01, 131_01-03) laid end to end until the length is reached, written as BVH.
Each measurement is a fresh process that learns the classes, recognizes one short take (so
compiled code is loaded, as in any process that has recognized once), then times
``read_features`` + ``Recognizer.recognize`` (parse, joints, features, key poses, comparison) of the
long take. The same is run with the code of ``--against`` (default 8dfde6e, the code before the
speed work of issue 23; its ``src`` is taken from git), interleaved, ``--repeats`` times each;
medians are printed, with the time per minute of capture, the ratio of this code's time to the
older one's (target for 10 minutes: at most 0.25) and between the 2- and 1-minute takes
(linear: 2.0; target at most 2.1), and the reading and recognizing over parsing the file alone
(``read_bvh``, timed after in the same process; target for 10 minutes: at most 2).
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

if __name__ == "__main__" and "--time-one" in sys.argv:  # a measuring process: the code under test first
    sys.path.insert(0, sys.argv[sys.argv.index("--time-one") + 2])

from mocapclass.store.learned import shipped_background  # noqa: E402
from mocapclass import read_bvh, write_bvh  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.recognition.model import ClassLearner  # noqa: E402
from mocapclass.recognition.recognizer import Recognizer  # noqa: E402
from mocapclass.body.scene import Motion, Scene  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CLASSES = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right", "bow", "bye", "byebye", "guide")
CYCLIC = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right")
LONG_SOURCES = ("cmu_01_01_forward_jumps_turn_around.bvh", "cmu_131_01_start_walk_stop.bvh",
                "cmu_131_02_start_walk_stop.bvh", "cmu_131_03_start_hop_stop.bvh")


def learn_ten(data: Path) -> Recognizer:
    with open(data / "labels.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["file"].startswith("bandai1/") and r["class"] in CLASSES
                and r["file"].endswith("_001.bvh")]
    chosen = []
    for label in CLASSES:
        chosen += [r for r in rows if r["class"] == label][:5]
    takes = [read_features(str(data / r["file"])) for r in chosen]
    models = ClassLearner(cyclic=CYCLIC).fit(takes, [r["class"] for r in chosen]).models_
    return Recognizer().fit(models, shipped_background())


def long_take(data: Path, minutes: float, folder: Path) -> Path:
    scenes = [read_bvh(data / "cmu" / name) for name in LONG_SOURCES]
    skeleton, frame_time = scenes[0].skeleton, scenes[0].motion.frame_time_s
    needed = int(round(minutes * 60 / frame_time))
    blocks, total = [], 0
    while total < needed:
        for scene in scenes:
            blocks.append(scene.motion.values)
            total += scene.motion.frame_count
    values = np.concatenate(blocks)[:needed]
    path = folder / f"long_{minutes:g}min.bvh"
    write_bvh(Scene(skeleton, Motion(frame_time, values), str(path)), path)
    return path


def time_one(data: Path, path: Path) -> None:
    """In a measuring process: learn, warm up on a short take, time the long one; print the seconds,
    the segments and (where this code can) the seconds of parsing the file alone, timed after."""
    recognizer = learn_ten(data)
    recognizer.recognize(read_features(str(data / "cmu" / LONG_SOURCES[1])))
    start = time.perf_counter()
    result = recognizer.recognize(read_features(str(path)))
    seconds = time.perf_counter() - start
    start = time.perf_counter()
    read_bvh(str(path))
    print(f"{seconds:.4f} {len(result.segments)} {time.perf_counter() - start:.4f}")


def older_source(revision: str, folder: Path) -> Path:
    """The package's source at an older revision, extracted into ``folder``: its ``src``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision, "src"], check=True,
                             capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder / "old", filter="data")
    return folder / "old" / "src"


def measure(data: Path, path: Path, src: Path) -> tuple[float, int, float]:
    """Seconds to read and recognize the take, its segments, seconds to parse it alone."""
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, __file__, "--data", str(data), "--time-one", str(path), str(src)],
                         env=env, check=True, capture_output=True, text=True).stdout.split()
    return float(out[0]), int(out[1]), float(out[2])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--minutes", type=float, nargs="+", default=[1, 2, 10])
    parser.add_argument("--against", default="8dfde6e", help="the older revision to time beside this code")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--time-one", nargs=2, type=Path, metavar=("TAKE", "SRC"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.time_one:
        time_one(args.data, args.time_one[0])
        return
    times: dict[str, dict[float, float]] = {"this code": {}, args.against: {}}
    with tempfile.TemporaryDirectory() as folder:
        sources = {"this code": ROOT / "src", args.against: older_source(args.against, Path(folder))}
        for minutes in args.minutes:
            path = long_take(args.data, minutes, Path(folder))
            runs: dict[str, list[float]] = {name: [] for name in sources}
            parses: list[float] = []
            for _ in range(args.repeats):
                for name, src in sources.items():
                    seconds, segments, parse = measure(args.data, path, src)
                    runs[name].append(seconds)
                    if name == "this code":
                        parses.append(parse)
                    print(f"  {minutes:g} min, {name}: {seconds:.2f} s, {segments} segments; parse alone "
                          f"{parse:.2f} s", flush=True)
            for name in sources:
                times[name][minutes] = float(np.median(runs[name]))
            new, old = times["this code"][minutes], times[args.against][minutes]
            parse = float(np.median(parses))
            print(f"{minutes:g} min ({int(round(minutes * 60 * 120))} frames at 120 fps): {new:.2f} s "
                  f"({new / minutes:.2f} s per minute); {args.against}: {old:.2f} s; ratio {new / old:.2f}; "
                  f"{new / parse:.2f}x parsing it alone ({parse:.2f} s; target <= 2)")
    for name, by_length in times.items():
        if 1 in by_length and 2 in by_length:
            print(f"{name}: 2 min / 1 min = {by_length[2] / by_length[1]:.2f} (target <= 2.1)")
    if 10 in times["this code"]:
        print(f"10 min: {times['this code'][10]:.2f} s against {times[args.against][10]:.2f} s: "
              f"{times['this code'][10] / times[args.against][10]:.2f} of it (target <= 0.25)")


if __name__ == "__main__":
    main()
