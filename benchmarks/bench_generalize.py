"""Does recognition carry over to captures unlike the training takes? Issue 13's protocols, each
run with the recognizer and with the plain baseline (benchmarks/bench_baseline.py) on the same folds.

Usage: python benchmarks/bench_generalize.py [--data DIR] [--half tune|report|all] [--only NAME...] [--jobs N]

Bandai-Namco dataset 1 styles are split in two halves (``STYLES`` order, as
bench_training_size.py): constants are chosen on ``--half tune`` (the first seven styles) and
figures reported on ``--half report`` (the other eight); ``all`` uses every style. SNU woody2 takes
are used only in the report half (kept out of all tuning, for the cross-rig figures).

Every figure is printed beside two yardsticks on the same folds: the plain 1-NN DTW floor and
MiniRocket + ridge over the same channels (benchmarks/bench_baseline.py; a closed set: it never
says unknown). Protocols:
- ``1style`` / ``3style``: the ten Bandai contents learned from the half's first 1 or 3 styles,
  the half's other styles recognized;
- ``loso``: leave one style of the half out;
- ``open``: walk, run and jump learned from ONE family (CMU-family: CMU, m21, Xia and the CMU FBX
  takes), every other walk/run/jump take recognized, and the takes of every other class expected
  to come out unknown (the shipped background's takes excluded, and the variants of locomotion in
  ``VARIANTS``, which are neither); the figure is min(known accuracy, unknown rate);
- ``cross`` / ``reverse``: walk/run/jump learned from the CMU-family (+ woody2 in the report half),
  Bandai walk and run recognized; and Bandai walk and run learned, the others' walks and runs
  recognized;
- ``performer``: walk, run and jump learned from ONE performer on one rig (Xia et al.'s actor: 5
  walks of three styles, 3 runs, 1 jump), every other BVH or FBX walk, run and jump of the half
  recognized (CMU, m21, Bandai, and woody2 in the report half): other performers, rigs and styles.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from bench_baseline import minirocket, nearest_neighbour
from mocapclass.library.evaluation import evaluate, read_labels
from mocapclass.parameters import Parameters
from mocapclass.recognition.deciders import DECIDERS

ROOT = Path(__file__).resolve().parent.parent
CYCLIC = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right")
CONTENTS = list(CYCLIC) + ["bow", "bye", "byebye", "guide"]
STYLES = ("normal", "happy", "sad", "angry", "old", "proud", "tired", "childish", "feminine", "masculinity",
          "giant", "active", "chimpira", "musical", "not-confident")
HALVES = {"tune": STYLES[:7], "report": STYLES[7:], "all": STYLES}
LOCOMOTION = ("walk", "run", "jump")
# Neither right nor wrong as walk, run, jump or unknown, so left out of the open set: a dash is a
# fast run, a side or back step a walk, a two-foot hop a small jump.
VARIANTS = ("dash", "walk-back", "walk-left", "walk-right", "hop")


def family(row) -> str:
    name = row["file"]
    if name.startswith("bandai1/"):
        return "bandai"
    if name.startswith("extra/"):
        return "woody2"
    return "cmu"


def style(row) -> str:
    return row["detail"].replace("style ", "")


def of_half(rows: list[dict], half: str) -> list[dict]:
    """The rows a half uses: Bandai takes of its styles, the others (woody2 only outside the tune half)."""
    in_half = [r for r in rows if family(r) != "bandai" or style(r) in HALVES[half]]
    return [r for r in in_half if family(r) != "woody2"] if half == "tune" else in_half


def styles_pattern(names) -> str:
    """An evaluate filter pattern for these Bandai styles."""
    return "|".join(f"style {s}" for s in names)


def protocols(rows: list[dict], half: str, background: set[str]):
    """(name, rows, evaluate options) for every protocol of the half."""
    styles, in_half, pattern = HALVES[half], of_half(rows, half), styles_pattern
    bandai = [r for r in in_half if family(r) == "bandai" and r["class"] in CONTENTS]
    yield "1style", bandai, dict(classes=CONTENTS, train_filter=f"detail={pattern(styles[:1])}",
                                 test_filter=f"detail={pattern(styles[1:])}", cyclic=CYCLIC)
    yield "3style", bandai, dict(classes=CONTENTS, train_filter=f"detail={pattern(styles[:3])}",
                                 test_filter=f"detail={pattern(styles[3:])}", cyclic=CYCLIC)
    yield "loso", bandai, dict(classes=CONTENTS, group_by="detail", cyclic=CYCLIC)
    others = sorted({r["class"] for r in in_half} - set(LOCOMOTION) - set(VARIANTS))
    open_rows = [dict(r, family=family(r)) for r in in_half if r["file"] not in background
                 and r["class"] not in VARIANTS and (family(r) != "cmu" or r["class"] in LOCOMOTION)]
    yield "open", open_rows, dict(classes=list(LOCOMOTION), unknown=others, train_filter="family=cmu",
                                  test_filter="family=bandai|woody2", cyclic=("walk", "run"))
    loco = [dict(r, family=family(r)) for r in in_half if r["class"] in LOCOMOTION and r["file"].endswith(".bvh")]
    yield "cross", loco, dict(classes=list(LOCOMOTION), train_filter="family=cmu|woody2",
                              test_filter="family=bandai", cyclic=("walk", "run"))
    walk_run = [r for r in loco if r["class"] in ("walk", "run")]
    yield "reverse", walk_run, dict(classes=["walk", "run"], train_filter="family=bandai",
                                    test_filter="family=cmu|woody2", cyclic=("walk", "run"))
    performer = [dict(r, performer="xia" if Path(r["file"]).name.startswith("xia_") else "other")
                 for r in in_half if r["class"] in LOCOMOTION]
    yield "performer", performer, dict(classes=list(LOCOMOTION), train_filter="performer=xia",
                                       test_filter="performer=other", cyclic=("walk", "run"))


def figure(name: str, result) -> str:
    if name == "open":
        return f"{min(result.known_accuracy, result.unknown_rate):.3f} (known {result.known_accuracy:.3f}, unknown {result.unknown_rate:.3f})"
    return f"{result.accuracy:.3f}"


def stores_line(result) -> str:
    """What leave-one-out measured on the folds' stores: the deciders chosen, each candidate's share
    of samples named right (summed over folds), and in how many folds the chosen one named at least
    as many as every candidate."""
    if not result.stores:
        return ""
    chosen = sorted({s["decider"] for s in result.stores})
    totals = {}
    for store in result.stores:
        for decider, (right, counted) in store["leave_one_out"].items():
            totals[decider] = [a + b for a, b in zip(totals.get(decider, [0, 0]), (right, counted))]
    best = sum(store["leave_one_out"][store["decider"]][0] >= max(r for r, _ in store["leave_one_out"].values())
               for store in result.stores)
    shares = ", ".join(f"{d} {r / c:.3f}" if c else f"{d} -" for d, (r, c) in totals.items())
    return f"  stores: {'/'.join(chosen)} chosen; leave-one-out {shares}; chosen >= every candidate in {best}/{len(result.stores)}"


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """``--set NAME=VALUE``: a recognition parameter other than its default (:func:`parameters_set` reads it)."""
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a recognition parameter other than its default (mocapclass.parameters), repeatable")


def parameters_set(parser: argparse.ArgumentParser, args) -> Parameters:
    """The operating point ``--set`` gives; one that does not read is the parser's error."""
    parameters, ignored = Parameters.from_strings(dict(item.partition("=")[::2] for item in args.set))
    if ignored:
        parser.error("; ".join(ignored))
    return parameters


def main(make_protocols=None, description: str | None = None) -> None:
    """Run the protocols of ``make_protocols(rows, half, background)`` (this file's by default)
    with the recognizer and the floor, one line each."""
    parser = argparse.ArgumentParser(description=description or __doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--half", choices=tuple(HALVES), default="tune")
    parser.add_argument("--only", nargs="*")
    parser.add_argument("--no-baseline", action="store_true")
    parser.add_argument("--no-recognizer", action="store_true", help="the floor alone")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--verbose", action="store_true", help="also what leave-one-out measured on each protocol's stores")
    parser.add_argument("--decider", choices=list(DECIDERS),
                        help="name stretches this way on every store (default: chosen per store by leave-one-out)")
    add_set_option(parser)
    args = parser.parse_args()
    parameters = parameters_set(parser, args)
    with open(ROOT / "data" / "samples" / "background" / "labels.csv", newline="", encoding="utf-8") as f:
        background = {r["origin"] for r in csv.DictReader(f)}  # the shipped background's takes
    rows = read_labels(args.data / "labels.csv")
    print(f"{'protocol':10s} {'takes':>5s}  {'mocapclass':40s} {'baseline':40s} minirocket")
    for name, subset, options in (make_protocols or protocols)(rows, args.half, background):
        if args.only and name not in args.only:
            continue
        if callable(subset):  # a row that is not whole takes through evaluate: it prints its own figures
            print(subset(args, parameters), flush=True)
            continue
        ours = None if args.no_recognizer else evaluate(
            subset, jobs=args.jobs, recognizer={"decider": args.decider, "parameters": parameters}, **options)
        plain = {k: v for k, v in options.items() if k != "cyclic"}
        base, rocket = ("-", "-") if args.no_baseline else (
            figure(name, evaluate(subset, jobs=args.jobs, method=method, **plain)) for method in (nearest_neighbour, minirocket))
        takes = len(ours.predictions) if ours else "-"
        print(f"{name:10s} {takes:>5}  {figure(name, ours) if ours else '-':40s} {base:40s} {rocket}", flush=True)
        if ours and args.verbose:
            print(stores_line(ours), flush=True)


if __name__ == "__main__":
    main()
