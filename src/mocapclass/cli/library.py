"""Commands over a described capture library: describe, search, similar, discover, evaluate."""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ..parameters import DEFAULT_STORE
from .common import EXIT_BAD_INPUT, EXIT_NOTHING_FOUND, open_store, print_error, reading, scheduler_of, shown

if TYPE_CHECKING:  # annotations only; each command imports what it runs, so --help imports none of it
    pass

def cmd_describe(args) -> int:
    from ..library.search import describe
    store = open_store(args.store)
    if store is None or not store.exists():
        print_error(f"no learned classes in {args.store or './' + DEFAULT_STORE}")
        return EXIT_BAD_INPUT
    def progress(done, total, spec):  # a line that updates itself, on a terminal only
        print(f"\r[{done}/{total}] {spec[-60:]:60s}", end="" if done < total else "\n", file=sys.stderr, flush=True)

    try:
        summary = describe(args.folders, store, out=args.out, jobs=args.jobs, force=args.force,
                           progress=progress if sys.stderr.isatty() else None, catalog=args.catalog,
                           mpeg7=not args.no_mpeg7, batch=args.batch, scheduler=scheduler_of(args), reading=reading(args))
    except (IsADirectoryError, FileNotFoundError, ValueError) as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    for path, problem in store.damaged.items():
        print(f"mocapclass: warning: {problem} (class {path} left out)", file=sys.stderr)
    for spec, error in summary["failed"]:
        print_error(error)
    from ..outputs.records import counted
    print(f"described {counted(summary['described'], 'take')}, {summary['up_to_date']} already up to date, "
          f"{len(summary['failed'])} failed" + (f", {summary['removed']} gone from the catalog" if summary["removed"] else ""))
    return EXIT_BAD_INPUT if summary["failed"] else 0


def cmd_search(args) -> int:
    from ..library.search import find_descriptions, library_classes, search_library, unknown_classes, xpath
    from lxml import etree
    args.paths = args.paths or ["."]  # here, the library a catalog at or above it describes
    if args.xpath:
        try:
            found = xpath(args.xpath, find_descriptions(args.paths))
        except (ValueError, FileNotFoundError) as exc:
            print_error(str(exc))
            return EXIT_BAD_INPUT
        for path, item in found:
            text = item.get("id") or etree.QName(item).localname if hasattr(item, "tag") else str(item)
            print(json.dumps({"description": str(path), "result": text}) if args.json else f"{path}  {text}")
        return 0 if found else EXIT_NOTHING_FOUND
    try:
        found, errors = search_library(args.query, args.paths, args.catalog, args.min_duration, args.max_duration,
                                       args.min_score, args.limit)
    except (ValueError, FileNotFoundError) as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    for message in errors:
        print_error(message)
    if not found and not errors:
        known = library_classes(args.paths, args.catalog)
        unknown = unknown_classes(args.query, known)
        for name, near in unknown:
            hint = f"; did you mean {' or '.join(near)}?" if near else ""
            print(f"mocapclass: no take holds class {name!r}{hint} (the library's classes: "
                  f"{', '.join(known) or 'none'})", file=sys.stderr)
        if not unknown:
            limits = [f"{flag} {value:g}" for flag, value in (("--min-duration", args.min_duration),
                      ("--max-duration", args.max_duration), ("--min-score", args.min_score)) if value is not None]
            together = " overlapping" if "+" in args.query.strip("+") else ""
            print(f"mocapclass: no{together} segments of {args.query} in the library"
                  + (f" with {', '.join(limits)}" if limits else ""), file=sys.stderr)
    for hit in found:
        print(json.dumps({**hit.as_dict(), "take": shown(hit.take), "description": shown(hit.description)}) if args.json else f"{shown(hit.take)}  {hit.class_path}  "
              f"{hit.first_frame}-{hit.last_frame}  {hit.start_s:.2f}-{hit.end_s:.2f} s  {hit.score:.2f}")
    return EXIT_BAD_INPUT if errors else (0 if found else EXIT_NOTHING_FOUND)


def cmd_similar(args) -> int:
    from ..store.catalog import Catalog, find_catalog
    from ..library.similar import similar
    from ..io.takes import parse_take_spec
    from ..outputs.records import counted
    clip_path = parse_take_spec(args.clip)[0]
    catalog = args.catalog or find_catalog(clip_path, ".")
    if catalog is None or not os.path.exists(catalog):
        print_error(f"{args.catalog or 'no catalog'}: not found at or above {clip_path}'s folder or here "
               "(run 'mocapclass describe' on the library, or give --catalog PATH)")
        return EXIT_BAD_INPUT
    try:
        with Catalog(catalog, create=False) as book:
            found = similar(args.clip, book, k=args.k, cls=args.cls, exclude=clip_path if args.others else None,
                            reading=reading(args))
    except ValueError as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    for match in found.matches:
        print(json.dumps({**match.as_dict(), "take": shown(match.take)}) if args.json else f"{shown(match.take)}  {match.first_frame}-"
              f"{match.last_frame}  {match.start_s:.2f}-{match.end_s:.2f} s ({match.duration_s:.2f} s)  "
              f"{match.distance:.3f}")
    sys.stdout.flush()  # the matches before the summary, also where both go to one file
    print(f"the clip's {counted(found.clip_key_poses, 'moving key pose')}: a match spans at least "
          f"{found.least_key_poses} of a take's (or all of a shorter one's); {found.aligned} of "
          f"{counted(found.candidates, 'stretch', 'stretches')} aligned, {found.pruned_share:.0%} pruned by the lower bound",
          file=sys.stderr)
    return 0 if found.matches else EXIT_NOTHING_FOUND


def cmd_discover(args) -> int:
    from ..store.catalog import Catalog, find_catalog
    from ..library.discover import cluster, library_stretches, write_discovered
    from ..outputs.records import counted
    missing = [f for f in args.folders if not os.path.isdir(f)]
    if missing:
        print_error(f"{missing[0]}: not a folder")
        return EXIT_BAD_INPUT
    if (Path(args.out) / "clusters.csv").exists() and not args.force:
        print_error(f"{Path(args.out) / 'clusters.csv'}: there already (renamed clusters would be lost); --force replaces "
               "it, or give another --out")
        return EXIT_BAD_INPUT
    catalog = args.catalog or find_catalog(args.folders[0])
    if catalog is None or not os.path.exists(catalog):
        print_error(f"{args.catalog or 'no catalog'}: not found at or above {args.folders[0]} (run 'mocapclass describe "
               f"{' '.join(args.folders)}' first, or give --catalog PATH)")
        return EXIT_BAD_INPUT
    started = time.perf_counter()
    with Catalog(catalog, create=False) as book:
        stretches = library_stretches(book, [os.path.abspath(f) for f in args.folders], args.all, args.min_s)
    takes = len({s.take for s in stretches})
    print(f"{counted(len(stretches), 'moving stretch', 'moving stretches')} of {counted(takes, 'take')}{'' if args.all else ' outside the learned classes'}"
          f" ({args.min_s:g} s or longer)", file=sys.stderr, flush=True)
    try:
        found = cluster(stretches, args.clusters, progress=lambda done, total: print(
            f"  aligned {done}/{total}", file=sys.stderr, flush=True))
    except ValueError as exc:
        print_error(f"{exc}; nothing written")
        return EXIT_BAD_INPUT
    print(f"{found.count} clusters ({'given' if found.chosen == 'given' else 'chosen by the eigengap'}), "
          f"{found.alignments} alignments in {time.perf_counter() - started:.1f} s", file=sys.stderr, flush=True)
    written = write_discovered(found, args.out, args.shown, reading=reading(args))
    for label in range(found.count):
        members = found.members(label)
        first = found.stretches[members[0]]
        if args.json:
            print(json.dumps({"cluster": found.name(label), "stretches": len(members), "page": str(Path(args.out) /
                              f"{found.name(label)}.html"), "most_typical": {"take": first.take, "first_frame":
                              first.first_frame, "last_frame": first.last_frame}}), flush=True)
        else:
            print(f"{found.name(label)}  {counted(len(members), 'stretch', 'stretches')}  e.g. {shown(first.take)} "
                  f"{first.first_frame}-{first.last_frame}", flush=True)
    print(f"wrote {len(written)} files into {args.out}/: rename the clusters in {Path(args.out) / 'clusters.csv'}, "
          f"then 'mocapclass learn --labels' it", file=sys.stderr)
    return 0


def names(text: str | None) -> list[str]:
    return [n for n in (text or "").split(",") if n]


def cmd_evaluate(args) -> int:
    from ..library.evaluation import UNKNOWN, evaluate, read_labels
    rows = read_labels(args.labels)

    def progress(what):
        if sys.stderr.isatty():
            print(f"\r{what:30s}", end="", file=sys.stderr, flush=True)

    try:
        result = evaluate(rows, classes=names(args.classes) or None, unknown=names(args.unknown),
                          group_by=args.group_by, train_filter=args.train_filter, test_filter=args.test_filter,
                          learn_from=args.learn_from_each, per_class=args.per_class,
                          cyclic=set(names(args.cyclic)), keyposes=args.keyposes, tau=args.tau,
                          delta=args.delta, jobs=args.jobs, progress=progress, scheduler=scheduler_of(args),
                          reading=reading(args))
    except ValueError as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    if sys.stderr.isatty():
        print(file=sys.stderr)
    for file, why in result.skipped:
        print(f"skipped {file}: {why}", file=sys.stderr)
    if args.json:
        print(json.dumps(result.as_dict()))
        return 0
    print(f"{len(result.predictions)} test takes in {result.folds} folds; accuracy {result.accuracy:.3f}"
          + (f"; known classes {result.known_accuracy:.3f}, unknown classes reported unknown "
             f"{result.unknown_rate:.3f}" if names(args.unknown) else ""))
    labels = result.classes + [UNKNOWN]
    width = max(len(c) for c in labels) + 2
    print(f"\n{'class':{width}s}{'precision':>10s}{'recall':>8s}{'takes':>7s}")
    for c, m in result.per_class().items():
        if m["takes"] or c != UNKNOWN:
            print(f"{c:{width}s}{m['precision']:10.3f}{m['recall']:8.3f}{m['takes']:7d}")
    print(f"\nconfusion (rows: true class, columns: predicted)\n{'':{width}s}"
          + "".join(f"{c[:8]:>9s}" for c in labels))
    for t, counts in result.confusion().items():
        if sum(counts.values()):
            print(f"{t:{width}s}" + "".join(f"{counts[p]:9d}" for p in labels))
    return 0
