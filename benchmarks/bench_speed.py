"""Speed beside the MiniRocket + ridge yardstick on the same takes: the styles protocol's shape.

Usage: python benchmarks/bench_speed.py [--data DIR] [--train-styles N] [--repeat R]

Bandai-Namco dataset 1's ten contents (bench_generalize.py's CONTENTS) learned from the first N
styles' takes (default 8: 80 takes) in one command, ``mocapclass learn --labels``, and the other
styles' takes (70) recognized in one command, ``mocapclass recognize --json``. The yardstick does
the same in two commands of its own (each a fresh Python, as the CLI's are): read the takes with the
same reader, the plain track of each take's moving part (the floor's channels), MiniRocket's
features and a ridge classifier (:mod:`mocapclass.recognition.rocket`) fitted and saved; then read
the test takes and name each whole. Printed: each command's wall time (best of R), the ratios of the
product's to the yardstick's, and each one's share of test takes named right (the product's best
class; unknown counts wrong), so speed is seen beside what it buys.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_generalize import CONTENTS, CYCLIC, STYLES, style  # noqa: E402

YARDSTICK = """
import pickle, sys
import numpy as np
from mocapclass.library.pipeline import read_features
from mocapclass.body.tracks import moving_span, plain_track
from mocapclass.recognition.rocket import Rocket

def track(path):
    take = read_features(path)
    first, last = moving_span(take.values)
    return plain_track(take, first, last)

phase, model, listing = sys.argv[1:4]
rows = [line.rstrip("\\n").split("\\t") for line in open(listing, encoding="utf-8")]
if phase == "learn":
    rocket = Rocket().fit([track(path) for path, _ in rows], [cls for _, cls in rows])
    with open(model, "wb") as f:
        pickle.dump(rocket, f)
else:
    with open(model, "rb") as f:
        rocket = pickle.load(f)
    for path, _ in rows:
        print(path, rocket.classes_[int(np.argmax(rocket.decision(track(path))))])
"""


def timed(command: list[str], repeat: int) -> tuple[float, str]:
    """Best wall time of ``repeat`` runs of ``command`` and the last run's stdout (a failure stops the benchmark)."""
    best, out = float("inf"), ""
    for _ in range(repeat):
        start = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True)
        best = min(best, time.perf_counter() - start)
        if done.returncode not in (0, 1):
            sys.exit(f"{' '.join(command[:3])}... failed ({done.returncode}): {done.stderr.strip()[-500:]}")
        out = done.stdout
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--train-styles", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    if not (args.data / "labels.csv").exists():
        sys.exit(f"no labels.csv in {args.data}: the shared capture set is needed")
    with open(args.data / "labels.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["file"].startswith("bandai1/") and r["class"] in CONTENTS]
    train_styles = set(STYLES[:args.train_styles])
    train = [r for r in rows if style(r) in train_styles]
    test = [r for r in rows if style(r) not in train_styles]
    mocapclass = str(Path(sys.executable).with_name("mocapclass"))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        labels = tmp / "train.csv"
        with open(labels, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(["take", "class", "start_frame_from_0", "end_frame_from_0_inclusive"])
            for r in train:  # the whole take: its last frame is read from the file by the learner
                writer.writerow([str(args.data / r["file"]), r["class"], 0, _frames(args.data / r["file"]) - 1])
        for name, chosen in (("train", train), ("test", test)):
            with open(tmp / f"{name}.tsv", "w", encoding="utf-8") as f:
                f.writelines(f"{args.data / r['file']}\t{r['class']}\n" for r in chosen)
        script = tmp / "yardstick.py"
        script.write_text(YARDSTICK, encoding="utf-8")
        store = tmp / "store"
        learn, _ = timed([mocapclass, "learn", "--labels", str(labels), "--store", str(store),
                          "--cyclic-classes", ",".join(CYCLIC)], args.repeat)
        recognize, out = timed([mocapclass, "recognize", "--store", str(store), "--json"]
                               + [str(args.data / r["file"]) for r in test], args.repeat)
        answers = {}
        for line in out.splitlines():
            if line.startswith("{"):
                record = json.loads(line)
                answers[record["file"]] = (record.get("best") or {}).get("class")
        ours = sum(answers.get(str(args.data / r["file"])) == r["class"] for r in test) / len(test)
        model = tmp / "rocket.pickle"
        rocket_learn, _ = timed([sys.executable, str(script), "learn", str(model), str(tmp / "train.tsv")], args.repeat)
        rocket_recognize, out = timed([sys.executable, str(script), "recognize", str(model), str(tmp / "test.tsv")],
                                      args.repeat)
        named = dict(line.rsplit(" ", 1) for line in out.splitlines() if line.strip())
        theirs = sum(named.get(str(args.data / r["file"])) == r["class"] for r in test) / len(test)
    print(f"{len(CONTENTS)} classes learned from {len(train)} takes ({args.train_styles} styles), "
          f"{len(test)} takes recognized")
    print(f"{'':22s} {'learn':>8s} {'recognize':>10s} {'right':>7s}")
    print(f"{'mocapclass':22s} {learn:7.1f}s {recognize:9.1f}s {ours:7.3f}")
    print(f"{'MiniRocket + ridge':22s} {rocket_learn:7.1f}s {rocket_recognize:9.1f}s {theirs:7.3f}")
    print(f"{'ratio (target <= 2)':22s} {learn / rocket_learn:7.2f}x {recognize / rocket_recognize:9.2f}x")


def _frames(path: Path) -> int:
    """A BVH file's frame count, from its ``Frames:`` line."""
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.strip().lower().startswith("frames:"):
                return int(line.split(":")[1])
    raise SystemExit(f"{path}: no Frames: line")


if __name__ == "__main__":
    main()
