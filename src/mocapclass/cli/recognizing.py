"""Commands that recognize: recognize (files, a growing file), listen, report, cut, demo."""

from __future__ import annotations

import json
import os
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from ..parameters import DEFAULT_STORE
from .common import (EXIT_BAD_INPUT, EXIT_NOTHING_FOUND, each_file, load_models, models_and_takes, print_error, print_warning,
                     reading, scheduler_of, shown, takes_of)

if TYPE_CHECKING:  # annotations only; each command imports what it runs, so --help imports none of it
    from ..api import Classifier

def cmd_recognize(args) -> int:
    from ..api import learn_unknown, unknown_stretches
    from ..outputs.labels import check_labels_path, write_labels
    from ..store.learned import LearnedStore
    from ..outputs.records import error_line, json_line, take_file_name, text_lines, write_mpeg7
    from ..library.pipeline import recognize_takes
    from ..outputs.timeline import write_timeline
    if args.follow:
        return follow(args)
    loaded = models_and_takes(args)
    if loaded is None:
        return EXIT_BAD_INPUT
    store, models, parameters, saved, specs = loaded
    if args.plot and args.plot.lower().endswith(".svg") and len(specs) > 1:
        print_error(f"--plot {args.plot}: one picture for {len(specs)} takes; give a folder instead")
        return EXIT_BAD_INPUT
    if args.labels:
        try:
            check_labels_path(args.labels)
        except ValueError as exc:
            print_error(f"--labels {exc}")
            return EXIT_BAD_INPUT
    labelled = []
    recognizer = store.recognizer(models=models, saved=saved, min_score=args.min_score)
    show_progress = sys.stderr.isatty() and len(specs) > 1
    failed, results, plotted = 0, [], set()
    for done, outcome in enumerate(recognize_takes(recognizer, specs, args.jobs, scheduler=scheduler_of(args),
                                                   reading=reading(args)), start=1):
        spec, result, error = outcome
        if show_progress:
            print(f"\r[{done}/{len(specs)}] {spec[-60:]:60s}", end="", file=sys.stderr, flush=True)
        if error is not None:
            failed += 1
            if show_progress:
                print(file=sys.stderr)
            print_error(error)
            if args.json:
                print(error_line(spec, error), flush=True)
            continue
        if spec.lower().endswith(".xml") and os.path.isabs(result.source) and not os.path.isabs(spec):
            result.source = shown(result.source)  # an annotation names its take in full: shown as the take is
        if args.json:
            print(json_line(result, str(store.directory)), flush=True)
        else:
            if show_progress:
                print("\r" + " " * 70 + "\r", end="", file=sys.stderr)
            print("\n".join(text_lines(result, args.verbose)), flush=True)
        if args.mpeg7:
            write_mpeg7(result, args.mpeg7)
        if args.plot:
            plot = Path(args.plot) if args.plot.lower().endswith(".svg") else \
                Path(args.plot) / take_file_name(result.source, ".svg", plotted)  # TAKE.svg, as report's TAKE.html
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
            print_error(f"--labels {args.labels}: {exc.strerror or exc}")
            return EXIT_BAD_INPUT
    if args.learn_unknown:
        stretches = unknown_stretches(results)
        if not stretches:
            print(f"nothing unknown to learn as {args.learn_unknown}", file=sys.stderr)
        else:
            target = LearnedStore(args.store or DEFAULT_STORE)
            learn_unknown(args.learn_unknown, stretches, target, models, reading=reading(args))
            print(f"learned {args.learn_unknown} from {len(stretches)} unknown stretches into {target.xml_path}",
                  file=sys.stderr)
    return EXIT_BAD_INPUT if failed else 0


def stream_store(args) -> Classifier | None:
    """The classifier for listen / recognize --follow, or None (the error printed)."""
    from ..api import Classifier
    loaded = load_models(args)
    if loaded is None:
        return None
    _, models, parameters, saved = loaded
    return Classifier(min_score=args.min_score, parameters=parameters).add(models, saved)


def run_stream(stream, frames, args, rows) -> int:
    """Push the frames into the stream, one JSON event a line; at the end (of the frames, or on
    Ctrl-C) the final segments as ``recognize`` prints them."""
    from ..outputs.records import json_line, text_lines
    def emit(events):
        for event in events:
            print(json.dumps(event.record()), flush=True)

    try:
        for block in frames:
            emit(stream.push(block))
    except KeyboardInterrupt:
        print("mocapclass: stopped; the segments so far:", file=sys.stderr)
    except ConnectionError as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    emit(stream.close())
    if rows.bad:
        print_warning(f"{rows.bad} rows that were not frames were skipped ({rows.frames} frames read)")
    if stream.frames_received < 2:
        print_error(f"{stream.source}: no frames received")
        return EXIT_BAD_INPUT
    result = stream.result()
    print(json_line(result) if args.json else "\n".join(text_lines(result, getattr(args, "verbose", False))),
          flush=True)
    return 0


def cmd_report(args) -> int:
    from ..library.pipeline import recognize_takes
    from ..outputs.report import report_path, take_page, write_reports
    loaded = models_and_takes(args)
    if loaded is None:
        return EXIT_BAD_INPUT
    store, models, parameters, saved, specs = loaded
    try:
        out = report_path(specs, args.out)
    except ValueError as exc:
        print_error(f"--out {exc}")
        return EXIT_BAD_INPUT
    recognizer = store.recognizer(models=models, saved=saved, min_score=args.min_score)
    results = recognize_takes(recognizer, specs, args.jobs, scheduler=scheduler_of(args), page=take_page, reading=reading(args))
    failed = 0
    for _, written, error in write_reports(results, out, len(specs) > 1):
        if error is not None:
            failed += 1
            print_error(error)
        else:
            print(written, flush=True)
    return EXIT_BAD_INPUT if failed else 0


def cmd_cut(args) -> int:
    from ..api import Classifier
    loaded = load_models(args)
    if loaded is None:
        return EXIT_BAD_INPUT
    _, models, parameters, saved = loaded
    how = reading(args)
    classifier = Classifier(min_score=args.min_score, parameters=parameters, strict=how.strict, skeleton=how.skeleton,
                            fps=how.fps, up=how.up).add(models, saved)
    if args.cls is not None and args.cls not in models and not any(n.startswith(args.cls + "/") for n in models):
        print_error(f"--class {args.cls}: not a learned class (learned: {', '.join(sorted(models))})")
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

    takes = takes_of(args)
    if takes is None:
        return EXIT_BAD_INPUT
    status = each_file(takes, work)
    return status or (0 if clips else EXIT_NOTHING_FOUND)


def cmd_listen(args) -> int:
    from ..io import sources
    try:
        host, port = sources.parse_address(args.address)
    except ValueError as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    header = sources.read_header(args.skeleton, args.fps)
    classifier = stream_store(args)
    if classifier is None:
        return EXIT_BAD_INPUT
    rows = sources.FrameRows(header.skeleton.channel_count, print_warning, source=f"tcp://{host}:{port}")
    stream = classifier.stream(header.skeleton, header.motion.frame_time_s, source=f"tcp://{host}:{port}")
    return run_stream(stream, sources.tcp_frames(host, port, rows), args, rows)


def follow(args) -> int:
    from ..io import sources
    if len(args.files) != 1:
        print_error("--follow: one file at a time")
        return EXIT_BAD_INPUT
    classifier = stream_store(args)
    if classifier is None:
        return EXIT_BAD_INPUT
    header, rows, frames = sources.follow_file(args.files[0], args.idle, warn=print_warning, fps=args.fps)
    stream = classifier.stream(header.skeleton, header.motion.frame_time_s, source=args.files[0])
    return run_stream(stream, frames, args, rows)


def cmd_demo(args) -> int:
    from ..api import demo, find_samples
    samples = find_samples(args.samples)
    if samples is None:
        print_error("sample takes not found: run from the project folder or give --samples DIR")
        return EXIT_BAD_INPUT
    if args.copy_samples:
        from ..api import copy_samples
        try:
            copied = copy_samples(samples, args.copy_samples)
        except FileExistsError as exc:
            print_error(f"{exc.filename}: exists, kept (copy the samples into another folder)")
            return EXIT_BAD_INPUT
        print(f"copied {len(copied) - 2} sample takes, labels.csv and ATTRIBUTION.md into {args.copy_samples}")
        return 0
    demo(samples)
    return 0
