"""Same answers before and after a change: every shared take recognized through the CLI, as JSON.

Usage: python benchmarks/same_answers.py OUT.jsonl [--data DIR] [--compare REFERENCE.jsonl] [--jobs N]

Runs ``mocapclass recognize --json`` over every take of ``--data`` twice: with the shipped default
model, and with a store of the ten Bandai-Namco dataset 1 contents learned (``mocapclass learn``)
from the normal style. Writes the lines to OUT; with ``--compare``, prints each line that differs
from the reference run and exits 1 if any does.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import sys
import tempfile
from pathlib import Path

from mocapclass.cli import main as cli

ROOT = Path(__file__).resolve().parent.parent
CONTENTS = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right", "bow", "bye", "byebye", "guide")


def _run(argv: list[str]) -> list[str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        cli(argv)
    return out.getvalue().splitlines()


def answers(data: Path, jobs: int) -> list[str]:
    with open(data / "labels.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    takes = [str(data / r["file"]) for r in rows]
    lines = [f"default {line}" for line in _run(["recognize", "--json", "-j", str(jobs), "--store",
                                                 str(ROOT / "learned"), *takes])]
    with tempfile.TemporaryDirectory() as store:
        for name in CONTENTS:
            files = [str(data / r["file"]) for r in rows if r["file"].startswith("bandai1/") and r["class"] == name
                     and r["detail"] == "style normal"]
            cyclic = ["--cyclic"] if name not in ("bow", "bye", "byebye", "guide") else []
            _run(["learn", name, *files, "--store", store, *cyclic])
        lines += [f"bandai {line}" for line in _run(["recognize", "--json", "-j", str(jobs), "--store", store, *takes])]
    return lines


def _as_reference(line: str, reference: str) -> str:
    """``line`` without the keys the reference has none of (the segments' ``parts``, written before
    classes had body parts; the record's ``store``, before recognize named it): the answers
    compared, not the new keys."""
    new_parts = '"parts": ' in line and '"parts": ' not in reference
    new_store = '"store": ' in line and '"store": ' not in reference
    if not (new_parts or new_store):
        return line
    tag, _, text = line.partition(" ")
    record = json.loads(text)
    if new_store:
        record.pop("store", None)
    for segment in (record.get("segments") or []) if new_parts else []:
        segment.pop("parts", None)
    return f"{tag} {json.dumps(record, separators=(', ', ': '))}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--compare", type=Path)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    lines = answers(args.data, args.jobs)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"{len(lines)} answers written to {args.out}")
    if args.compare:
        reference = args.compare.read_text().splitlines()
        differ = [(a, b) for a, b in zip(reference, lines) if a != _as_reference(b, a)]
        for a, b in differ:
            print(f"- {a[:300]}\n+ {b[:300]}")
        if len(reference) != len(lines):
            print(f"{len(reference)} reference lines, {len(lines)} now")
        print(f"{len(differ)} of {len(lines)} answers differ")
        sys.exit(1 if differ or len(reference) != len(lines) else 0)


if __name__ == "__main__":
    main()
