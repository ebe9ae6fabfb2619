"""The cross-performer suite: does recognition carry to another performer? One command, every row
beside both yardsticks on the same folds.

Usage: python benchmarks/bench_performers.py [--data DIR] [--half tune|report|all] [--only NAME...] [--jobs N]
                                             [--no-baseline] [--no-recognizer] [--set NAME=VALUE]

HDM05's development actors (``DIR/hdm05_dev``: 188 cuts of 11 everyday actions by the actors bd,
bk and dg, ASF/AMC at 120 Hz): the actions are split in two halves (sorted by name, every other
one: ``CLASS_HALVES``), constants chosen on ``--half tune`` and figures reported on ``--half
report`` (``all``: the eleven). Protocols, each fold's takes recognized whole:

- ``hdm-1actor``: every cut of the half's actions by one actor learned, the other two actors' cuts
  recognized, for each actor in turn;
- ``hdm-1actor-3``: the same from that actor's first 3 cuts an action;
- ``hdm-2actors``: two actors learned, the third recognized (each left out in turn);
- ``style-out``: Bandai-Namco dataset 1's ten contents, each style of the half left out in turn
  (bench_generalize.py's ``loso``, its style halves);
- ``performer``: walk, run and jump learned from one performer on one rig (Xia's actor), every
  other walk, run and jump of the half recognized (bench_generalize.py's ``performer``).

Beside each: the plain 1-NN DTW over whole takes and MiniRocket + ridge over the same channels
(benchmarks/bench_baseline.py); and

- ``hdm-joined``: one cut of every action of the half by one actor joined end to end, learned from
  the two others, for each actor (two such takes an actor): macro frame F1 and the boundary
  error's median, beside a sliding-window 1-NN (benchmarks/bench_joined_hdm.py prints each take).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_generalize import main as run_protocols, protocols as generalize_protocols  # noqa: E402
from bench_joined_hdm import CYCLIC, class_halves, hdm_rows, joined, macro_f1  # noqa: E402


def protocols(rows: list[dict], half: str, background: set[str]):
    """(name, rows, evaluate options) for every protocol of the half."""
    data = Path(rows[0]["path"][:-len(rows[0]["file"])])
    hdm = hdm_rows(data)
    classes = class_halves(sorted({r["class"] for r in hdm}))[half]
    cuts = [r for r in hdm if r["class"] in classes]
    cyclic = [c for c in CYCLIC if c in classes]
    yield "hdm-1actor", cuts, dict(classes=classes, learn_from="actor", cyclic=cyclic)
    yield "hdm-1actor-3", cuts, dict(classes=classes, learn_from="actor", per_class=3, cyclic=cyclic)
    yield "hdm-2actors", cuts, dict(classes=classes, group_by="actor", cyclic=cyclic)
    yield "hdm-joined", lambda args, parameters: _joined_row(args, parameters), {}
    for name, subset, options in generalize_protocols(rows, "all" if half == "all" else half, background):
        if name in ("loso", "performer"):
            yield "style-out" if name == "loso" else name, subset, options


def _joined_row(args, parameters) -> str:
    """The joined row: macro frame F1 and boundary median, the product's and the sliding-window
    1-NN's (bench_joined_hdm.py prints the rest)."""
    found = joined(args.data, args.half, parameters, baseline=not args.no_baseline, say=lambda line: None)
    def figure(part):
        counts, errors = part
        return f"{macro_f1(counts):.3f} (F1; boundary {np.median(errors):.2f} s)"
    base = figure(found["base"]) if found["base"] else "-"
    return f"{'hdm-joined':10s} {found['takes']:>5}  {figure(found['ours']):40s} {base:40s} -"


if __name__ == "__main__":
    run_protocols(protocols, __doc__.splitlines()[0])
