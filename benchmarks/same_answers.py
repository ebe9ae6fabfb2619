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


def _untimed(line: str) -> str:
    """An answer line without its rate and seconds (and the store's folder): what was recognized,
    not how it is timed."""
    tag, _, text = line.partition(" ")
    record = json.loads(text)
    for key in ("fps", "duration_s", "store"):  # the store's folder: where each run kept it
        record.pop(key, None)
    for segment in record.get("segments") or []:
        segment.pop("start_s", None)
        segment.pop("end_s", None)
    return f"{tag} {json.dumps(record)}"


def _time_change(a: str, b: str) -> float:
    """The largest change of a duration or a segment's seconds between two answer lines."""
    ra, rb = (json.loads(line.partition(" ")[2]) for line in (a, b))
    changes = [abs(ra.get("duration_s", 0) - rb.get("duration_s", 0))]
    for sa, sb in zip(ra.get("segments") or [], rb.get("segments") or []):
        changes += [abs(sa[k] - sb[k]) for k in ("start_s", "end_s")]
    return max(changes)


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
        changed = [(a, _as_reference(b, a)) for a, b in zip(reference, lines) if a != _as_reference(b, a)]
        differ = [(a, b) for a, b in changed if _untimed(a) != _untimed(b)]
        for a, b in differ:
            print(f"- {a[:300]}\n+ {b[:300]}")
        if len(reference) != len(lines):
            print(f"{len(reference)} reference lines, {len(lines)} now")
        retimed = [t for t in (_time_change(a, b) for a, b in changed if _untimed(a) == _untimed(b)) if t > 0]
        print(f"{len(differ)} of {len(lines)} answers differ" + (
            f"; {len(retimed)} more only in their seconds (reported at the rate the file states since issue 44: "
            f"30 fps for Frame Time 0.0333333; at most {max(retimed):.6f} s)" if retimed else ""))
        sys.exit(1 if differ or len(reference) != len(lines) else 0)


if __name__ == "__main__":
    main()
