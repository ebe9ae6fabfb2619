"""A store started from the shipped model and grown by a class: do the shipped classes answer as they did?

Usage: python benchmarks/bench_grown_store.py [--data DIR] [--class bow] [--takes 3] [--jobs 2]

Through the CLI as a user would: ``mocapclass init --store S``, then ``mocapclass learn CLASS
--store S`` from the first ``--takes`` shared takes of the class (Bandai-Namco's, by file name),
then ``mocapclass recognize --json`` over every shared walk, run and jump take with the shipped
model and with S. Prints how many answers differ (whole records; the shipped classes' segments;
the best class), what the added class claimed in them, and how the added class's own shared takes
(those not learned from) are named.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import csv
import io
import json
import tempfile
from pathlib import Path

from mocapclass.cli import main as cli

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ("walk", "run", "jump")


def _run(argv: list[str]) -> list[str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        cli(argv)
    return out.getvalue().splitlines()


def _answers(store: str, takes: list[str], jobs: int) -> list[dict]:
    records = [json.loads(line) for line in _run(["recognize", "--json", "-j", str(jobs), "--store", store, *takes])]
    for record in records:
        record.pop("store", None)
    return records


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(ROOT.parent / "shared" / "data"))
    parser.add_argument("--class", dest="cls", default="bow")
    parser.add_argument("--takes", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    data = Path(args.data)
    with open(data / "labels.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    shipped = [str(data / r["file"]) for r in rows if r["class"] in SHIPPED]
    own = sorted(str(data / r["file"]) for r in rows if r["class"] == args.cls)
    learned, held = own[:args.takes], own[args.takes:]
    with tempfile.TemporaryDirectory() as folder:
        store = str(Path(folder) / "grown")
        _run(["init", "--store", store])
        _run(["learn", args.cls, "--store", store, *learned])
        before = _answers(str(ROOT / "learned"), shipped, args.jobs)
        after = _answers(store, shipped, args.jobs)
        named = _answers(store, held, args.jobs) if held else []
    differ = [(a, b) for a, b in zip(before, after) if a != b]
    theirs = [(a, b) for a, b in zip(before, after)
              if [s for s in a["segments"] if s["class"] in SHIPPED] != [s for s in b["segments"] if s["class"] in SHIPPED]]
    best = [(a, b) for a, b in zip(before, after) if (a["best"] or {}).get("class") != (b["best"] or {}).get("class")]
    print(f"{len(shipped)} shared walk/run/jump takes, the shipped model and the shipped model grown by {args.cls} "
          f"(learned from {len(learned)} takes):")
    print(f"  records that differ: {len(differ)}; the shipped classes' segments differ: {len(theirs)}; "
          f"best class differs: {len(best)}")
    for a, b in differ:
        added = [f"{s['class']} {s['start_s']:.2f}-{s['end_s']:.2f} s" for s in b["segments"] if s not in a["segments"]]
        print(f"    {Path(a['file']).name}: added {', '.join(added) or 'nothing'}")
    if named:
        counts = collections.Counter((r["best"] or {}).get("class") for r in named)
        print(f"  the other {len(named)} shared {args.cls} takes named: "
              + ", ".join(f"{name or 'unknown'} {count}" for name, count in counts.most_common()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
