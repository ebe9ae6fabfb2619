"""The ``mocapclass`` command: argument parsing and printing only; the work is in the library."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from . import __version__
from .errors import MocapFormatError, RepairWarning
from .parameters import AXIS_PORT, DEFAULT_DELTA, DEFAULT_STORE, DEFAULT_TAU, EXTRACTOR_NAMES, Parameters

if TYPE_CHECKING:  # annotations only; each command imports what it runs, so --help imports none of it
    from .api import Classifier
    from .store.learned import LearnedStore
    from .library.pipeline import Scheduler

EXIT_BAD_INPUT = 2


def _scheduler(args) -> Scheduler | None:
    """The Dask scheduler of --scheduler (with its --tls-* files), or None: local processes."""
    from .library.pipeline import Scheduler
    if not getattr(args, "scheduler", None):
        return None
    return Scheduler(args.scheduler, args.tls_ca_file, args.tls_cert, args.tls_key)


def _reading(args) -> dict:
    """How the command reads motion files (--strict, --skeleton, --fps), as keyword arguments."""
    return {"strict": getattr(args, "strict", False), "skeleton": getattr(args, "skeleton", None),
            "fps": getattr(args, "fps", None)}


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _error(message: str) -> None:
    print(f"mocapclass: error: {message}", file=sys.stderr)


def _warning(message: str) -> None:
    print(f"mocapclass: warning: {message}", file=sys.stderr, flush=True)


def _each_file(files, work) -> int:
    """Run ``work(path)`` on every file; a bad file is reported and the others still run."""
    status = 0
    for path in files:
        try:
            work(path)
        except MocapFormatError as exc:
            _error(str(exc))
            status = EXIT_BAD_INPUT
        except BrokenPipeError:
            raise
        except OSError as exc:
            _error(f"{exc.filename or path}: {exc.strerror or exc}")
            status = max(status, 1)
    return status


def cmd_export(args) -> int:
    from .io.annotation import annotation_path, export_annotation
    from .io.formats import load_scene
    def work(path):
        target = annotation_path(path, args.out)
        if target.exists() and not args.force:
            print(f"{target}: exists, kept (use --force to overwrite)", file=sys.stderr)
            return
        written = export_annotation(load_scene(path, **_reading(args)), target, empty=args.empty)
        print(written)

    return _each_file(args.files, work)


def cmd_convert(args) -> int:
    from .io.formats import convert
    if os.path.exists(args.target) and not args.force:
        _error(f"{args.target}: exists, kept (use --force to overwrite)")
        return 1
    status = _each_file([args.source], lambda path: convert(path, args.target, **_reading(args)))
    if status == 0:
        print(args.target)
    return status


def cmd_info(args) -> int:
    from .io.annotation import take_info
    from .io.takes import read_take
    rows = []

    def work(path):
        info = take_info(*read_take(path, **_reading(args)))
        info["frame_rate_from"] = "--fps" if args.fps else "the file"
        if args.json:
            rows.append(info)
            return
        print(f"{path}: {info['frames']} frames, {info['frame_rate_hz']:.4g} fps"
              f"{' (--fps)' if args.fps else ''}, {info['duration_s']:g} s, "
              f"{info['joints']} joints, up {info['up_axis']}, canonical {info['canonical_mapped']}/"
              f"{info['canonical_total']} (core {info['core_mapped']}/{info['core_total']})")
        if info["missing_core"]:
            print(f"  missing core joints: {', '.join(info['missing_core'])}")
        if info["unmapped_joints"] and args.verbose:
            print(f"  unmapped joints: {', '.join(info['unmapped_joints'])}")

    status = _each_file(args.files, work)
    if args.json:
        json.dump(rows, sys.stdout, indent=2)
        print()
    return status


def cmd_learn(args) -> int:
    from .api import measure_store
    from .body.layout import parse_parts
    from .store.learned import LearnedStore, split_class_path
    from .library.pipeline import learn_class
    if args.labels is not None or args.class_path is None:
        return _learn_labels(args)
    if not args.files:
        _error(f"learn {args.class_path}: no takes given (learn CLASS FILE..., or learn --labels FILE)")
        return EXIT_BAD_INPUT
    if args.take or args.cyclic_classes:
        _error(f"--{'take' if args.take else 'cyclic-classes'} goes with --labels")
        return EXIT_BAD_INPUT
    parts = None
    if args.parts is not None:
        try:
            parts = parse_parts(args.parts)
        except ValueError as exc:
            _error(f"--parts: {exc}")
            return EXIT_BAD_INPUT
    try:
        split_class_path(args.class_path)
    except ValueError as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT
    store = LearnedStore(args.store)
    if not args.no_save and store.exists():
        store.classes()  # an unusable store stops us before any work

    def progress(done, total, spec):
        print(f"  [{done}/{total}] {spec}", file=sys.stderr)

    print(f"learning {args.class_path} from {len(args.files)} takes", file=sys.stderr)
    started = time.perf_counter()
    try:
        model, takes = learn_class(args.class_path, args.files, keyposes=args.keyposes, tau=args.tau,
                                   delta=args.delta, cyclic=args.cyclic, progress=progress,
                                   **_reading(args))
    except MocapFormatError as exc:
        _error(f"{exc}; nothing learned")
        return EXIT_BAD_INPUT
    except ValueError as exc:  # an option out of range, e.g. --tau with --keyposes cluster
        _error(f"{exc}; nothing learned")
        return EXIT_BAD_INPUT
    elapsed = time.perf_counter() - started
    frames = sum(t.source_frame_count for t in takes) / len(takes)
    seconds = sum(t.duration_s for t in takes) / len(takes)
    print(f"{args.class_path}: {len(takes)} takes, mean length {frames:.0f} frames ({seconds:.2f} s), "
          f"{model.length} key poses in the model, learned in {elapsed:.3f} s "
          f"(model {model.learning_time_s:.3f} s)")
    model.parts = parts
    ranked = ", ".join(f"{g} {w:.2f}" for g, w in model.ranked_importances()[:args.top])
    print(f"  most important: {ranked}")
    print(f"  body parts: {_parts_text(model)}")
    if args.no_save:
        print("  not saved (--no-save)")
    else:
        store.save(args.class_path, model)
        print(f"  saved to {store.xml_path}")
        recognizer = measure_store(store)
        if recognizer is not None:
            print(f"  store: {_measured(recognizer.leave_one_out())}, named by {recognizer.decider_}")
    return 0


def _parts_text(model) -> str:
    """'legs (learned from its samples)', 'right_arm (--parts)'."""
    from .recognition.model import class_parts
    return f"{','.join(class_parts(model))} ({'--parts' if model.parts else 'learned from its samples'})"


def _by_line(message: str) -> tuple:
    """Errors of a file in the order of its lines (``FILE:LINE: ...``)."""
    match = re.match(r"(.*?):(\d+):", message)
    return (match[1], int(match[2])) if match else (message, 0)


def _learn_labels(args) -> int:
    """``learn --labels FILE``: every class the file names, learned from its frames, saved together."""
    from .api import measure_store
    from .outputs.labels import LabelsError, read_labels
    from .store.learned import LearnedStore, split_class_path
    from .recognition.model import ClassLearner
    from .library.pipeline import learn_labels
    if args.labels is None:
        _error("learn: give a class and its takes (learn CLASS FILE...), or a label file (learn --labels FILE)")
        return EXIT_BAD_INPUT
    if args.class_path is not None or args.files:
        _error("learn --labels: the label file names the classes and takes; give no CLASS or FILE beside it")
        return EXIT_BAD_INPUT
    if args.parts is not None:
        _error("learn --labels: --parts sets one class's parts; learn that class on its own with it")
        return EXIT_BAD_INPUT
    store = LearnedStore(args.store)
    if not args.no_save and store.exists():
        store.classes()  # an unusable store stops us before any work
    cyclic = True if args.cyclic else {c.strip() for c in (args.cyclic_classes or "").split(",") if c.strip()}
    try:
        try:
            labels, errors = read_labels(args.labels, args.take), []
        except LabelsError as exc:
            labels, errors = exc.labels, list(exc.lines)
        named = []
        for label in labels:
            try:
                named.append(replace(label, class_path="/".join(split_class_path(label.class_path))))
            except ValueError as exc:
                errors.append(f"{label.where}: {exc}")
        labels = named
        classes = sorted({label.class_path for label in labels})
        print(f"learning {len(classes)} class{'es' if len(classes) != 1 else ''} from {len(labels)} labelled "
              f"stretches of {args.labels}", file=sys.stderr)
        learner = ClassLearner(keyposes=args.keyposes, tau=args.tau, delta=args.delta, cyclic=cyclic)
        models, takes = learn_labels(labels, learner, errors=errors, progress=lambda done, total, take: print(
            f"  [{done}/{total}] {take}", file=sys.stderr), **_reading(args))
    except LabelsError as exc:
        for line in sorted(exc.lines, key=_by_line):
            _error(line)
        _error(f"nothing learned ({len(exc.lines)} {'row' if len(exc.lines) == 1 else 'rows'} in error)")
        return EXIT_BAD_INPUT
    except FileNotFoundError as exc:
        _error(f"{exc.filename or args.labels}: no such file; nothing learned")
        return EXIT_BAD_INPUT
    except (MocapFormatError, ValueError) as exc:
        _error(f"{exc}; nothing learned")
        return EXIT_BAD_INPUT
    unknown = sorted(cyclic - set(models)) if isinstance(cyclic, set) else []
    if unknown:
        _warning(f"--cyclic-classes: {', '.join(unknown)} not in {args.labels}")
    for cls in classes:
        count = sum(label.class_path == cls for label in labels)
        seconds = sum(t.duration_s for t, label in zip(takes, labels) if label.class_path == cls)
        print(f"{cls}: {count} stretch{'es' if count != 1 else ''} ({seconds:.2f} s), {models[cls].length} key poses in the model"
              + (", cyclic" if models[cls].cyclic else "") + f", body parts {_parts_text(models[cls])}")
    if args.no_save:
        print("  not saved (--no-save)")
        return 0
    store.save_all({cls: models[cls] for cls in classes})
    print(f"  saved to {store.xml_path}")
    recognizer = measure_store(store)
    if recognizer is not None:
        print(f"  store: {_measured(recognizer.leave_one_out())}, named by {recognizer.decider_}")
    return 0


def _measured(figures: dict[str, tuple[int, int]]) -> str:
    """'leave-one-out 15 of 17 samples named right (0.882)', or why nothing was measured."""
    right, counted = sum(r for r, _ in figures.values()), sum(t for _, t in figures.values())
    if not counted:
        return "leave-one-out not measured (no class has two samples)"
    return f"leave-one-out {right} of {counted} samples named right ({right / counted:.3f})"


def cmd_classes(args) -> int:
    from .store.learned import LearnedStore
    store = LearnedStore(args.store)
    if not store.exists():
        print(f"no classes learned in {store.directory}/", file=sys.stderr)
        if args.json:
            print("[]")
        return 0
    tree = store.classes()

    def as_dict(node):
        right, counted = node.leave_one_out or (None, None)
        return {"class": node.path, "cyclic": node.cyclic, "key_poses": node.length,
                "parts": list(node.parts) if node.parts else None,
                "leave_one_out": None if not counted else {"right": right, "samples": counted,
                                                           "accuracy": right / counted},
                "children": [as_dict(c) for c in node.children]}

    def show(node, depth):
        details = [f"{node.length} key poses" if node.length is not None else "no model of its own"]
        if node.cyclic:
            details.insert(0, "cyclic")
        if node.parts:
            details.append(f"on {','.join(node.parts)}{' (--parts)' if node.parts_by_user else ''}")
        if node.leave_one_out and node.leave_one_out[1]:
            right, counted = node.leave_one_out
            details.append(f"leave-one-out {right}/{counted} samples named right ({right / counted:.2f})")
        elif node.leave_one_out:
            details.append("leave-one-out: fewer than two samples")
        print(f"{'  ' * depth}{node.name}  ({', '.join(details)})")
        for child in node.children:
            show(child, depth + 1)

    if args.json:
        print(json.dumps([as_dict(n) for n in tree]))
    else:
        for node in tree:
            show(node, 0)
        decider = store.decider()
        figures = {n.path: n.leave_one_out for n in store.flat() if n.leave_one_out}
        print(f"{_measured(figures)}; stretches named by {decider}" if decider else
              "leave-one-out not measured (a store written before it was; learn a class to measure it)")
    return 0


def cmd_forget(args) -> int:
    from .api import measure_store
    from .store.learned import LearnedStore
    try:
        removed = LearnedStore(args.store).forget(args.class_path)
    except ValueError as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT
    if not removed:
        _error(f"no class {args.class_path!r} in {args.store}/")
        return 1
    print(f"forgot {', '.join(removed)}")
    measure_store(LearnedStore(args.store))
    return 0


def cmd_check(args) -> int:
    from .store.learned import LearnedStore
    store = LearnedStore(args.store)
    if not store.exists():
        _error(f"no store at {store.xml_path}")
        return EXIT_BAD_INPUT
    classes, unused = store.check()
    for name, problem in classes:
        print(f"ok       {name}" if problem is None else f"damaged  {name}: {problem}")
    for name in unused:
        print(f"unused   {name} (no class refers to it: left by an interrupted write, safe to delete)")
    damaged = sum(problem is not None for _, problem in classes)
    print(f"{store.xml_path}: {len(classes)} classes, {damaged} damaged", file=sys.stderr)
    return EXIT_BAD_INPUT if damaged else 0


def cmd_describe(args) -> int:
    from .library.search import describe
    store = _open_store(args.store)
    if store is None or not store.exists():
        _error(f"no learned classes in {args.store or './' + DEFAULT_STORE}")
        return EXIT_BAD_INPUT
    def progress(done, total, spec):  # a line that updates itself, on a terminal only
        print(f"\r[{done}/{total}] {spec[-60:]:60s}", end="" if done < total else "\n", file=sys.stderr, flush=True)

    try:
        summary = describe(args.folders, store, out=args.out, jobs=args.jobs, force=args.force,
                           progress=progress if sys.stderr.isatty() else None, catalog=args.catalog,
                           mpeg7=not args.no_mpeg7, batch=args.batch, scheduler=_scheduler(args), **_reading(args))
    except (IsADirectoryError, FileNotFoundError, ValueError) as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT
    for path, problem in store.damaged.items():
        print(f"mocapclass: warning: {problem} (class {path} left out)", file=sys.stderr)
    for spec, error in summary["failed"]:
        _error(error)
    print(f"described {summary['described']} takes, {summary['up_to_date']} already up to date, "
          f"{len(summary['failed'])} failed" + (f", {summary['removed']} gone from the catalog" if summary["removed"] else ""))
    return 1 if summary["failed"] else 0


def cmd_search(args) -> int:
    from .library.search import find_descriptions, search_library, xpath
    from lxml import etree
    if args.xpath:
        try:
            found = xpath(args.xpath, find_descriptions(args.paths))
        except (ValueError, FileNotFoundError) as exc:
            _error(str(exc))
            return EXIT_BAD_INPUT
        for path, item in found:
            text = item.get("id") or etree.QName(item).localname if hasattr(item, "tag") else str(item)
            print(json.dumps({"description": str(path), "result": text}) if args.json else f"{path}  {text}")
        return 0 if found else 1
    try:
        found, errors = search_library(args.query, args.paths, args.catalog, args.min_duration, args.max_duration,
                                       args.min_score, args.limit)
    except (ValueError, FileNotFoundError) as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT
    for message in errors:
        _error(message)
    for hit in found:
        print(json.dumps(hit.as_dict()) if args.json else f"{_shown(hit.take)}  {hit.class_path}  "
              f"{hit.first_frame}-{hit.last_frame}  {hit.start_s:.2f}-{hit.end_s:.2f} s  {hit.score:.2f}")
    return EXIT_BAD_INPUT if errors else (0 if found else 1)


def _shown(take: str) -> str:
    """A take's path as lines show it: relative to here when it is below here."""
    relative = os.path.relpath(take)
    return take if relative.startswith("..") else relative


def cmd_similar(args) -> int:
    from .store.catalog import Catalog, find_catalog
    from .library.similar import similar
    from .io.takes import parse_take_spec
    clip_path = parse_take_spec(args.clip)[0]
    catalog = args.catalog or find_catalog(clip_path, ".")
    if catalog is None or not os.path.exists(catalog):
        _error(f"{args.catalog or 'no catalog'}: not found at or above {clip_path}'s folder or here "
               "(run 'mocapclass describe' on the library, or give --catalog PATH)")
        return EXIT_BAD_INPUT
    try:
        with Catalog(catalog, create=False) as book:
            found = similar(args.clip, book, k=args.k, cls=args.cls, exclude=clip_path if args.others else None,
                            **_reading(args))
    except ValueError as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT
    for match in found.matches:
        print(json.dumps(match.as_dict()) if args.json else f"{_shown(match.take)}  {match.first_frame}-"
              f"{match.last_frame}  {match.start_s:.2f}-{match.end_s:.2f} s  {match.distance:.3f}")
    sys.stdout.flush()  # the matches before the summary, also where both go to one file
    print(f"{found.aligned} of {found.candidates} stretches aligned, {found.pruned_share:.0%} pruned by the "
          "lower bound", file=sys.stderr)
    return 0 if found.matches else 1


def cmd_discover(args) -> int:
    from .store.catalog import Catalog, find_catalog
    from .library.discover import cluster, library_stretches, write_discovered
    missing = [f for f in args.folders if not os.path.isdir(f)]
    if missing:
        _error(f"{missing[0]}: not a folder")
        return EXIT_BAD_INPUT
    if (Path(args.out) / "clusters.csv").exists() and not args.force:
        _error(f"{Path(args.out) / 'clusters.csv'}: there already (renamed clusters would be lost); --force replaces "
               "it, or give another --out")
        return EXIT_BAD_INPUT
    catalog = args.catalog or find_catalog(args.folders[0])
    if catalog is None or not os.path.exists(catalog):
        _error(f"{args.catalog or 'no catalog'}: not found at or above {args.folders[0]} (run 'mocapclass describe "
               f"{' '.join(args.folders)}' first, or give --catalog PATH)")
        return EXIT_BAD_INPUT
    started = time.perf_counter()
    with Catalog(catalog, create=False) as book:
        stretches = library_stretches(book, [os.path.abspath(f) for f in args.folders], args.all, args.min_s)
    takes = len({s.take for s in stretches})
    print(f"{len(stretches)} moving stretches of {takes} takes{'' if args.all else ' outside the learned classes'}"
          f" ({args.min_s:g} s or longer)", file=sys.stderr, flush=True)
    try:
        found = cluster(stretches, args.clusters, progress=lambda done, total: print(
            f"  aligned {done}/{total}", file=sys.stderr, flush=True))
    except ValueError as exc:
        _error(f"{exc}; nothing written")
        return EXIT_BAD_INPUT
    print(f"{found.count} clusters ({'given' if found.chosen == 'given' else 'chosen by the eigengap'}), "
          f"{found.alignments} alignments in {time.perf_counter() - started:.1f} s", file=sys.stderr, flush=True)
    written = write_discovered(found, args.out, args.shown, **_reading(args))
    for label in range(found.count):
        members = found.members(label)
        first = found.stretches[members[0]]
        if args.json:
            print(json.dumps({"cluster": found.name(label), "stretches": len(members), "page": str(Path(args.out) /
                              f"{found.name(label)}.html"), "most_typical": {"take": first.take, "first_frame":
                              first.first_frame, "last_frame": first.last_frame}}), flush=True)
        else:
            print(f"{found.name(label)}  {len(members)} stretches  e.g. {_shown(first.take)} "
                  f"{first.first_frame}-{first.last_frame}", flush=True)
    print(f"wrote {len(written)} files into {args.out}/: rename the clusters in {Path(args.out) / 'clusters.csv'}, "
          f"then 'mocapclass learn --labels' it", file=sys.stderr)
    return 0


def _open_store(directory) -> LearnedStore | None:
    """The store to recognize with: --store, else ./learned, else the shipped default model."""
    from .store.learned import LearnedStore, default_store
    if directory is not None:
        return LearnedStore(directory)
    found = default_store()
    return LearnedStore(found) if found else None


def _load_models(args) -> tuple[dict, Parameters, object] | None:
    """The classes to recognize with (--store, else ./learned, else the shipped model), the
    store's operating point and what its last learn measured (its saved fit); None with the error
    printed when there are none. Damaged classes are left out with a warning."""
    store = _open_store(args.store)
    if store is None or not store.exists():
        _error(f"no learned classes in {args.store or './' + DEFAULT_STORE} (learn some with 'mocapclass learn')")
        return None
    models = store.load()
    parameters = store.parameters()
    saved = store.saved_fit()
    for problem in store.warnings:
        _warning(problem)
    for path, problem in store.damaged.items():
        print(f"mocapclass: warning: {problem} (class {path} left out; relearn it, see 'mocapclass check')",
              file=sys.stderr)
    if not models:
        _error(f"{store.xml_path}: holds no usable class with a model")
        return None
    return models, parameters, saved


def _models_and_takes(args) -> tuple[dict, Parameters, object, list[str]] | None:
    """The classes to recognize with, the store's operating point and the takes named (folders
    expanded with -r); None with the error printed."""
    from .io.takes import collect_takes
    loaded = _load_models(args)
    if loaded is None:
        return None
    try:
        return *loaded, collect_takes(args.files, args.recursive)
    except IsADirectoryError as exc:
        _error(str(exc))
        return None


def cmd_recognize(args) -> int:
    from .api import learn_unknown, unknown_stretches
    from .outputs.labels import check_labels_path, write_labels
    from .store.learned import LearnedStore
    from .outputs.records import error_line, json_line, text_lines, write_mpeg7
    from .api import Classifier
    from .library.pipeline import recognize_takes
    from .outputs.timeline import write_timeline
    if args.follow:
        return _follow(args)
    loaded = _models_and_takes(args)
    if loaded is None:
        return EXIT_BAD_INPUT
    models, parameters, saved, specs = loaded
    if args.plot and args.plot.lower().endswith(".svg") and len(specs) > 1:
        _error(f"--plot {args.plot}: one picture for {len(specs)} takes; give a folder instead")
        return EXIT_BAD_INPUT
    if args.labels:
        try:
            check_labels_path(args.labels)
        except ValueError as exc:
            _error(f"--labels {exc}")
            return EXIT_BAD_INPUT
    labelled = []
    recognizer = Classifier(min_score=args.min_score, parameters=parameters).add(models, saved).recognizer
    show_progress = sys.stderr.isatty() and len(specs) > 1
    failed, results = 0, []
    for done, outcome in enumerate(recognize_takes(recognizer, specs, args.jobs, scheduler=_scheduler(args),
                                                   **_reading(args)), start=1):
        spec, result, error = outcome
        if show_progress:
            print(f"\r[{done}/{len(specs)}] {spec[-60:]:60s}", end="", file=sys.stderr, flush=True)
        if error is not None:
            failed += 1
            if show_progress:
                print(file=sys.stderr)
            _error(error)
            if args.json:
                print(error_line(spec, error), flush=True)
            continue
        if args.json:
            print(json_line(result), flush=True)
        else:
            if show_progress:
                print("\r" + " " * 70 + "\r", end="", file=sys.stderr)
            print("\n".join(text_lines(result, args.verbose)), flush=True)
        if args.mpeg7:
            write_mpeg7(result, args.mpeg7)
        if args.plot:
            plot = Path(args.plot) if args.plot.lower().endswith(".svg") else \
                Path(args.plot) / (Path(result.source).name + ".svg")
            write_timeline(result, plot)
        if args.learn_unknown:
            results.append(outcome)
        if args.labels:
            labelled.append(replace(result, key_poses=None, score_curves={}, key_pose_track=None, probabilities={},
                                    class_scores={}, limits={}, coverage={},
                                    segments=[replace(s, details={}) for s in result.segments]))  # what labels need
    if show_progress:
        print(file=sys.stderr)
    if args.labels and labelled:
        try:
            for path in write_labels(labelled, args.labels):
                print(f"labels: {path}", file=sys.stderr)
        except OSError as exc:
            _error(f"--labels {args.labels}: {exc.strerror or exc}")
            return EXIT_BAD_INPUT
    if args.learn_unknown:
        stretches = unknown_stretches(results)
        if not stretches:
            print(f"nothing unknown to learn as {args.learn_unknown}", file=sys.stderr)
        else:
            target = LearnedStore(args.store or DEFAULT_STORE)
            learn_unknown(args.learn_unknown, stretches, target, models, **_reading(args))
            print(f"learned {args.learn_unknown} from {len(stretches)} unknown stretches into {target.xml_path}",
                  file=sys.stderr)
    return 1 if failed else 0


def _stream_store(args) -> Classifier | None:
    """The classifier for listen / recognize --follow, or None (the error printed)."""
    from .api import Classifier
    loaded = _load_models(args)
    if loaded is None:
        return None
    models, parameters, saved = loaded
    return Classifier(min_score=args.min_score, parameters=parameters).add(models, saved)


def _run_stream(stream, frames, args, rows) -> int:
    """Push the frames into the stream, one JSON event a line; at the end (of the frames, or on
    Ctrl-C) the final segments as ``recognize`` prints them."""
    from .outputs.records import json_line, text_lines
    def emit(events):
        for event in events:
            print(json.dumps(event.record()), flush=True)

    try:
        for block in frames:
            emit(stream.push(block))
    except KeyboardInterrupt:
        print("mocapclass: stopped; the segments so far:", file=sys.stderr)
    except ConnectionError as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT
    emit(stream.close())
    if rows.bad:
        _warning(f"{rows.bad} rows that were not frames were skipped ({rows.frames} frames read)")
    if stream.frames_received < 2:
        _error(f"{stream.source}: no frames received")
        return EXIT_BAD_INPUT
    result = stream.result()
    print(json_line(result) if args.json else "\n".join(text_lines(result, getattr(args, "verbose", False))),
          flush=True)
    return 0


def cmd_report(args) -> int:
    from .api import Classifier
    from .library.pipeline import recognize_takes
    from .outputs.report import report_path, take_page, write_reports
    loaded = _models_and_takes(args)
    if loaded is None:
        return EXIT_BAD_INPUT
    models, parameters, saved, specs = loaded
    try:
        out = report_path(specs, args.out)
    except ValueError as exc:
        _error(f"--out {exc}")
        return EXIT_BAD_INPUT
    recognizer = Classifier(min_score=args.min_score, parameters=parameters).add(models, saved).recognizer
    results = recognize_takes(recognizer, specs, args.jobs, scheduler=_scheduler(args), page=take_page, **_reading(args))
    failed = 0
    for _, written, error in write_reports(results, out, len(specs) > 1):
        if error is not None:
            failed += 1
            _error(error)
        else:
            print(written, flush=True)
    return 1 if failed else 0


def cmd_cut(args) -> int:
    from .api import Classifier
    loaded = _load_models(args)
    if loaded is None:
        return EXIT_BAD_INPUT
    models, parameters, saved = loaded
    classifier = Classifier(min_score=args.min_score, parameters=parameters, **_reading(args)).add(models, saved)
    if args.cls is not None and args.cls not in models and not any(n.startswith(args.cls + "/") for n in models):
        _error(f"--class {args.cls}: not a learned class (learned: {', '.join(sorted(models))})")
        return EXIT_BAD_INPUT
    clips = 0

    def work(path):
        nonlocal clips
        written, kept = classifier.cut(path, args.out, cls=args.cls, min_s=args.min_s, force=args.force)
        for target in kept:
            print(f"{target}: exists, kept (use --force to overwrite)", file=sys.stderr)
        for target in written:
            print(target, flush=True)
        clips += len(written) + len(kept)
        if not written and not kept:
            print(f"{path}: no segment{' of ' + args.cls if args.cls else ''} to cut", file=sys.stderr)

    status = _each_file(args.files, work)
    return status or (0 if clips else 1)


def cmd_listen(args) -> int:
    from .io import sources
    try:
        host, port = sources.parse_address(args.address)
    except ValueError as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT
    header = sources.read_header(args.skeleton, args.fps)
    classifier = _stream_store(args)
    if classifier is None:
        return EXIT_BAD_INPUT
    rows = sources.FrameRows(header.skeleton.channel_count, _warning, source=f"tcp://{host}:{port}")
    stream = classifier.stream(header.skeleton, header.motion.frame_time_s, source=f"tcp://{host}:{port}")
    return _run_stream(stream, sources.tcp_frames(host, port, rows), args, rows)


def _follow(args) -> int:
    from .io import sources
    if len(args.files) != 1:
        _error("--follow: one file at a time")
        return EXIT_BAD_INPUT
    classifier = _stream_store(args)
    if classifier is None:
        return EXIT_BAD_INPUT
    header, rows, frames = sources.follow_file(args.files[0], args.idle, warn=_warning, fps=args.fps)
    stream = classifier.stream(header.skeleton, header.motion.frame_time_s, source=args.files[0])
    return _run_stream(stream, frames, args, rows)


def cmd_demo(args) -> int:
    from .api import demo, find_samples
    samples = find_samples(args.samples)
    if samples is None:
        _error("sample takes not found: run from the project folder or give --samples DIR")
        return EXIT_BAD_INPUT
    demo(samples)
    return 0


def _names(text: str | None) -> list[str]:
    return [n for n in (text or "").split(",") if n]


def cmd_evaluate(args) -> int:
    from .library.evaluation import UNKNOWN, evaluate, read_labels
    rows = read_labels(args.labels)

    def progress(what):
        if sys.stderr.isatty():
            print(f"\r{what:30s}", end="", file=sys.stderr, flush=True)

    try:
        result = evaluate(rows, classes=_names(args.classes) or None, unknown=_names(args.unknown),
                          group_by=args.group_by, train_filter=args.train_filter, test_filter=args.test_filter,
                          cyclic=set(_names(args.cyclic)), keyposes=args.keyposes, tau=args.tau,
                          delta=args.delta, jobs=args.jobs, progress=progress, scheduler=_scheduler(args),
                          **_reading(args))
    except ValueError as exc:
        _error(str(exc))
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
             f"{result.unknown_rate:.3f}" if _names(args.unknown) else ""))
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


def _store_option(p):
    p.add_argument("--store", metavar="DIR", default=DEFAULT_STORE,
                   help=f"the learned store folder (default: ./{DEFAULT_STORE})")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mocapclass", description="Learn classes of human motion from motion-capture takes and find them in new takes.")
    parser.add_argument("--version", action="version", version=f"mocapclass {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("export", help="write each take's annotation XML (node tree + joint mapping) and its DTD")
    p.add_argument("files", nargs="+", metavar="FILE", help="motion files (.bvh, .fbx, .amc)")
    p.add_argument("--out", metavar="DIR", help="write into DIR instead of beside each take")
    p.add_argument("--empty", action="store_true", help="leave <annotation> empty (the thesis's behaviour)")
    p.add_argument("--force", action="store_true", help="overwrite existing annotation files")
    p.set_defaults(run=cmd_export)

    p = sub.add_parser("info", help="frames, rate, duration, joints, up axis and joint-mapping coverage")
    p.add_argument("files", nargs="+", metavar="FILE", help="motion files (.bvh, .fbx, .amc) or annotation files (.xml)")
    p.add_argument("--json", action="store_true", help="print one JSON list for scripts")
    p.add_argument("-v", "--verbose", action="store_true", help="also list the joints left unmapped")
    p.set_defaults(run=cmd_info)

    p = sub.add_parser("convert", help="write a take in another format: BVH <-> FBX, AMC -> BVH or FBX (FBX written as ASCII)")
    p.add_argument("source", metavar="IN", help="a .bvh, .fbx or .amc take")
    p.add_argument("target", metavar="OUT", help="the .bvh or .fbx file to write")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(run=cmd_convert)

    p = sub.add_parser("learn", help="learn a motion class from takes, or every class a label file names, "
                       "and save it in the store",
                       usage="mocapclass learn CLASS FILE... [options]\n       mocapclass learn --labels "
                             "FILE.csv|FILE.eaf [--take FILE] [options]")
    p.add_argument("class_path", nargs="?", metavar="CLASS", help="class name; walk/step_left nests step_left in walk")
    p.add_argument("files", nargs="*", metavar="FILE",
                   help="motion files, annotation files (.xml), or FILE:START-END frame ranges (inclusive)")
    p.add_argument("--labels", metavar="FILE.csv|FILE.eaf",
                   help="learn every class this label file names from the frames it gives: the CSV recognize "
                        "--labels writes (edited), or an ELAN document (a tier per class)")
    p.add_argument("--take", metavar="FILE", help="with an ELAN --labels: the take it labels, over the one it names")
    _store_option(p)
    p.add_argument("--cyclic", action="store_true", help="mark the class cyclic (walk, run); with --labels, every class")
    p.add_argument("--cyclic-classes", metavar="A,B", help="with --labels: the classes to mark cyclic")
    p.add_argument("--parts", metavar="P,Q", help="the body parts the class is about, over the ones learned from "
                   "its samples: legs, torso, left_arm, right_arm, arms (both); a class on the legs and one on "
                   "the arms are found together (walking while waving)")
    p.add_argument("--no-save", action="store_true", help="learn and report without writing the store")
    p.add_argument("--keyposes", choices=EXTRACTOR_NAMES, default="reversal",
                   help="key-pose extractor (default: reversal)")
    p.add_argument("--tau", type=_positive, help=f"reversal: smallest swing in leg lengths (default {DEFAULT_TAU})")
    p.add_argument("--delta", type=_positive,
                   help=f"cluster: pose distance in leg lengths (default {DEFAULT_DELTA})")
    p.add_argument("--top", type=int, default=6, metavar="N", help="how many important joints to print")
    p.set_defaults(run=cmd_learn)

    p = sub.add_parser("recognize", help="find the learned classes in takes, with frame ranges")
    p.add_argument("files", nargs="+", metavar="FILE", help="takes, annotation files, FILE:START-END, folders (-r)")
    p.add_argument("--store", metavar="DIR",
                   help=f"the learned store (default: ./{DEFAULT_STORE}, else the shipped walk/run/jump model)")
    p.add_argument("-r", "--recursive", action="store_true", help="recognize every take in the given folders")
    p.add_argument("--json", action="store_true", help="one JSON object per take per line on stdout")
    p.add_argument("--mpeg7", metavar="DIR", help="also write an MPEG-7 description per take into DIR")
    p.add_argument("--min-score", type=float, metavar="S", help="one limit for every class instead of learned ones")
    p.add_argument("--learn-unknown", metavar="NAME", help="learn what nothing matched as the new class NAME")
    p.add_argument("--plot", metavar="OUT.svg|DIR", help="draw each take's timeline as SVG (a folder for several takes)")
    p.add_argument("--labels", metavar="OUT.csv|OUT.eaf|OUT.edl",
                   help="also write every take's segments for other tools: a CSV table, ELAN (one file a take), "
                        "a CMX 3600 EDL")
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.add_argument("-v", "--verbose", action="store_true", help="also print each class's best score and limit")
    p.add_argument("--follow", action="store_true",
                   help="FILE is still being written: recognize as it grows, one JSON event a line, until it "
                        "has not grown for --idle seconds")
    p.add_argument("--idle", type=_positive, default=5.0, metavar="S", help="with --follow: seconds without growth "
                   "that end it (default 5)")
    p.set_defaults(run=cmd_recognize)

    p = sub.add_parser("report", help="a page per take that plays its skeleton beside its segments (HTML, "
                       "self-contained), and an index of several")
    p.add_argument("files", nargs="+", metavar="FILE", help="takes, annotation files, FILE:START-END, folders (-r)")
    p.add_argument("--out", metavar="report.html|DIR",
                   help="the page of one take (default TAKE.html), or the folder of several (default ./report: "
                        "index.html and a page a take)")
    p.add_argument("--store", metavar="DIR",
                   help=f"the learned store (default: ./{DEFAULT_STORE}, else the shipped walk/run/jump model)")
    p.add_argument("-r", "--recursive", action="store_true", help="every take in the given folders")
    p.add_argument("--min-score", type=float, metavar="S", help="one limit for every class instead of learned ones")
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.set_defaults(run=cmd_report)

    p = sub.add_parser("cut", help="write each recognized segment of takes as a take of its own")
    p.add_argument("files", nargs="+", metavar="FILE", help="takes (or FILE:START-END, annotation files)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="where the clips go: TAKE_CLASS_START-END.bvh|.fbx, as the take (first and last frame)")
    p.add_argument("--class", dest="cls", metavar="C", help="only segments of this class (and classes nested in it)")
    p.add_argument("--min-s", type=float, default=0.0, metavar="S", help="only segments at least S seconds long")
    p.add_argument("--store", metavar="DIR",
                   help=f"the learned store (default: ./{DEFAULT_STORE}, else the shipped walk/run/jump model)")
    p.add_argument("--min-score", type=float, metavar="S", help="one limit for every class instead of learned ones")
    p.add_argument("--force", action="store_true", help="overwrite clips already there")
    p.set_defaults(run=cmd_cut)

    p = sub.add_parser("listen", help="recognize a live capture: BVH frame rows from a TCP server (Axis Neuron / "
                       "Axis Studio BVH broadcasting, or one frame a line), one JSON event a line")
    p.add_argument("address", nargs="?", default=f"tcp://localhost:{AXIS_PORT}",
                   help=f"tcp://HOST:PORT of the capture program's server (default tcp://localhost:{AXIS_PORT})")
    p.add_argument("--skeleton", required=True, metavar="HEADER.bvh",
                   help="a BVH file whose HIERARCHY is the streamed skeleton (a take, or the header alone)")
    p.add_argument("--fps", type=_positive, metavar="F", help="the frame rate, when the header has no Frame Time")
    p.add_argument("--store", metavar="DIR",
                   help=f"the learned store (default: ./{DEFAULT_STORE}, else the shipped walk/run/jump model)")
    p.add_argument("--min-score", type=float, metavar="S", help="one limit for every class instead of learned ones")
    p.add_argument("--json", action="store_true", help="the final segments as recognize --json prints them")
    p.set_defaults(run=cmd_listen)

    p = sub.add_parser("describe", help="write an MPEG-7 description beside every take under folders and a "
                                        "row in the library's SQLite catalog (skips takes already described "
                                        "since they or the store changed)")
    p.add_argument("folders", nargs="+", metavar="DIR", help="capture folders (searched with their subfolders)")
    p.add_argument("--store", metavar="DIR", help="the learned store (default: as for recognize)")
    p.add_argument("--out", metavar="DIR", help="write the descriptions under DIR (mirroring the folders) "
                                                "instead of beside the takes")
    p.add_argument("--force", action="store_true", help="describe every take again")
    p.add_argument("--catalog", metavar="PATH", help="the SQLite catalog to write (default: "
                                                     "<first folder>/.mocapclass/catalog.sqlite)")
    p.add_argument("--no-mpeg7", action="store_true", help="write no MPEG-7 files, only the catalog")
    p.add_argument("--batch", type=int, default=50, metavar="N",
                   help="takes recorded in the catalog per transaction (default 50): a killed run loses at most these")
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.set_defaults(run=cmd_describe)

    p = sub.add_parser("search", help="find motions in the descriptions: one line per segment found; "
                                      "exit 1 when nothing matches")
    p.add_argument("query", metavar="QUERY", help="a class (walk finds walk/step_left too), or walk+wave "
                                                  "for stretches where both overlap")
    p.add_argument("paths", nargs="+", metavar="DIR", help="folders (searched with subfolders) or description files")
    p.add_argument("--min-duration", type=float, metavar="S", help="segments of at least S seconds")
    p.add_argument("--max-duration", type=float, metavar="S", help="segments of at most S seconds")
    p.add_argument("--min-score", type=float, metavar="S", help="segments scoring at least S")
    p.add_argument("--limit", type=int, metavar="N", help="the first N hits only (a page of a large library)")
    p.add_argument("--xpath", metavar="EXPR", help="instead of QUERY's classes, this XPath (m: is the MPEG-7 "
                                                   "namespace) on every description")
    p.add_argument("--json", action="store_true", help="one JSON object per hit per line")
    p.add_argument("--catalog", metavar="PATH", help="search this catalog (default: <first folder>/.mocapclass/"
                                                     "catalog.sqlite when there is one, else the MPEG-7 files)")
    p.set_defaults(run=cmd_search)

    p = sub.add_parser("similar", help="the stretches of a described library most like a clip, nearest first: "
                                       "take, frames, seconds, distance")
    p.add_argument("clip", metavar="CLIP", help="a take or take.bvh:START-END")
    p.add_argument("--catalog", metavar="PATH", help="the library's catalog (default: the nearest "
                                                     ".mocapclass/catalog.sqlite at or above the clip's folder, or here)")
    p.add_argument("-k", type=int, default=10, help="how many stretches (default 10)")
    p.add_argument("--class", dest="cls", metavar="C", help="only inside segments of class C")
    p.add_argument("--others", action="store_true", help="leave out the clip's own take")
    p.add_argument("--json", action="store_true", help="one JSON object per stretch per line")
    p.set_defaults(run=cmd_similar)

    p = sub.add_parser("discover", help="group a described library's moving stretches into clusters of like "
                                        "motion: a page and a labels CSV for each, to name and learn")
    p.add_argument("folders", nargs="+", metavar="DIR", help="described folders (mocapclass describe DIR first)")
    p.add_argument("--catalog", metavar="PATH", help="the library's catalog (default: the nearest "
                                                     ".mocapclass/catalog.sqlite at or above the first folder)")
    p.add_argument("--clusters", type=int, metavar="K", help="how many clusters (default: chosen by the eigengap)")
    p.add_argument("--min-s", type=_positive, default=1.0, metavar="S", help="leave out stretches shorter (default 1)")
    p.add_argument("--all", action="store_true", help="every take's moving part, also what learned classes claim")
    p.add_argument("--out", metavar="DIR", default="discovered", help="where the pages and clusters.csv go "
                                                                      "(default ./discovered)")
    p.add_argument("--shown", type=int, default=4, metavar="N", help="members a cluster's page plays (default 4)")
    p.add_argument("--force", action="store_true", help="replace an earlier run's clusters.csv and pages in --out")
    p.add_argument("--json", action="store_true", help="one JSON object per cluster per line on stdout")
    p.set_defaults(run=cmd_discover)

    p = sub.add_parser("demo", help="learn walk/run/jump from the samples and recognize held-out sample takes")
    p.add_argument("--samples", metavar="DIR", help="the sample folder (default: ./data/samples)")
    p.set_defaults(run=cmd_demo)

    p = sub.add_parser("evaluate", help="measure accuracy: learn from labelled takes, recognize held-out ones")
    p.add_argument("labels", metavar="LABELS.csv", help="file,class columns (more allowed); files relative to it")
    p.add_argument("--classes", metavar="A,B,...", help="the classes to learn and test (default: all)")
    p.add_argument("--unknown", metavar="A,B,...", help="classes never learned: their takes should come out unknown")
    p.add_argument("--group-by", metavar="COLUMN", help="leave one group out (e.g. detail = style)")
    p.add_argument("--train-filter", metavar="COLUMN=VALUE", help="train on these takes (shell patterns, | for or)")
    p.add_argument("--test-filter", metavar="COLUMN=VALUE", help="test on these takes")
    p.add_argument("--cyclic", metavar="A,B,...", help="classes to learn as cyclic (walk, run, ...)")
    p.add_argument("--keyposes", choices=EXTRACTOR_NAMES, default="reversal")
    p.add_argument("--tau", type=_positive)
    p.add_argument("--delta", type=_positive)
    p.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="worker processes for the folds")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.set_defaults(run=cmd_evaluate)

    p = sub.add_parser("classes", help="list the learned classes, nested as in the store")
    _store_option(p)
    p.add_argument("--json", action="store_true", help="print the tree as JSON")
    p.set_defaults(run=cmd_classes)

    p = sub.add_parser("check", help="verify a store: every class's data file, and files nothing refers to")
    _store_option(p)
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("forget", help="remove a class (and the classes nested in it) from the store")
    p.add_argument("class_path", metavar="CLASS")
    _store_option(p)
    p.set_defaults(run=cmd_forget)

    for name in ("recognize", "describe", "evaluate", "report"):
        group = sub.choices[name].add_argument_group("cluster (pip install 'mocapclass[cluster]')")
        group.add_argument("--scheduler", metavar="ADDRESS",
                           help="run on the workers of this dask.distributed scheduler (tcp://HOST:8786, tls://...) "
                                "instead of local processes; they read the takes by path")
        group.add_argument("--tls-ca-file", metavar="PEM", help="the CA certificate of a TLS cluster")
        group.add_argument("--tls-cert", metavar="PEM", help="this client's certificate for a TLS cluster")
        group.add_argument("--tls-key", metavar="PEM", help="this client's private key for a TLS cluster")
    for name in ("export", "info", "convert", "learn", "recognize", "describe", "evaluate", "similar", "cut",
                 "report", "discover"):
        sub.choices[name].add_argument(
            "--strict", action="store_true",
            help="refuse motion files that bend their format instead of reading them with a warning")
        sub.choices[name].add_argument(
            "--skeleton", metavar="FILE.asf",
            help="the Acclaim skeleton of .amc takes (default: SUBJECT.asf beside SUBJECT_TRIAL.amc, else the "
                 "only .asf in the take's folder)")
        sub.choices[name].add_argument(
            "--fps", type=_positive, metavar="N",
            help="the takes' frame rate, where the file holds none or a wrong one (AMC holds none: read at 120)")
    return parser


def _show_repair(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, RepairWarning):
        print(f"mocapclass: warning: {message}", file=sys.stderr, flush=True)
    else:
        _python_showwarning(message, category, filename, lineno, file, line)


_python_showwarning = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if rest and getattr(args, "run", None) is cmd_learn and not any(r.startswith("-") for r in rest):
        args.files += rest  # learn CLASS --cyclic FILE...: argparse stops at an optional CLASS's files
    elif rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    warnings.showwarning = _show_repair
    warnings.simplefilter("default", RepairWarning)  # each repair of each file once
    try:
        return args.run(args)
    except MocapFormatError as exc:  # e.g. an unusable learned store
        _error(str(exc))
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # output piped into e.g. `head`, which stopped reading (before OSError: a subclass)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except ImportError as exc:  # an optional extra not installed (--scheduler without mocapclass[cluster])
        _error(str(exc))
        return EXIT_BAD_INPUT
    except OSError as exc:  # e.g. an output folder that cannot be written
        _error(f"{str(exc.filename) + ': ' if exc.filename else ''}{exc.strerror or exc}")
        return 1
    except KeyboardInterrupt:
        _error("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
