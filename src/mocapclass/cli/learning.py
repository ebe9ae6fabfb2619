"""Commands on a learned store: learn (takes or a label file), classes, forget, check."""

from __future__ import annotations

import json
import sys
import time
from typing import TYPE_CHECKING

from ..errors import MocapFormatError
from ..parameters import DEFAULT_STORE
from .common import EXIT_BAD_INPUT, measured, parts_text, print_error, print_warning, reading, reliable

if TYPE_CHECKING:  # annotations only; each command imports what it runs, so --help imports none of it
    pass

def cmd_learn(args) -> int:
    from ..body.layout import parse_parts
    from ..store.learned import LearnedStore, split_class_path
    from ..library.pipeline import learn_class
    if args.labels is not None or args.class_path is None:
        return learn_labels_command(args)
    if not args.files:
        print_error(f"learn {args.class_path}: no takes given (learn CLASS FILE..., or learn --labels FILE)")
        return EXIT_BAD_INPUT
    if args.take or args.cyclic_classes:
        print_error(f"--{'take' if args.take else 'cyclic-classes'} goes with --labels")
        return EXIT_BAD_INPUT
    parts = None
    if args.parts is not None:
        try:
            parts = parse_parts(args.parts)
        except ValueError as exc:
            print_error(f"--parts: {exc}")
            return EXIT_BAD_INPUT
    try:
        split_class_path(args.class_path)
    except ValueError as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    store = LearnedStore(args.store)
    if not args.no_save and store.exists():
        store.classes()  # an unusable store stops us before any work

    def progress(done, total, spec):
        print(f"  [{done}/{total}] {spec}", file=sys.stderr)

    from ..outputs.records import counted
    print(f"learning {args.class_path} from {counted(len(args.files), 'take')}", file=sys.stderr)
    started = time.perf_counter()
    try:
        model, takes = learn_class(args.class_path, args.files, keyposes=args.keyposes, tau=args.tau,
                                   delta=args.delta, cyclic=args.cyclic, progress=progress,
                                   reading=reading(args))
    except MocapFormatError as exc:
        print_error(f"{exc}; nothing learned")
        return EXIT_BAD_INPUT
    except ValueError as exc:  # an option out of range, e.g. --tau with --keyposes cluster
        print_error(f"{exc}; nothing learned")
        return EXIT_BAD_INPUT
    elapsed = time.perf_counter() - started
    frames = sum(t.source_frame_count for t in takes) / len(takes)
    seconds = sum(t.duration_s for t in takes) / len(takes)
    print(f"{args.class_path}: {counted(len(takes), 'take')}, mean length {frames:.0f} frames ({seconds:.2f} s), "
          f"{model.length} key poses in the model, learned in {elapsed:.3f} s "
          f"(model {model.learning_time_s:.3f} s)")
    model.parts = parts
    from ..recognition.model import class_parts
    on = class_parts(model)
    ranked = ", ".join(f"{g} {w:.2f}" for g, w in (model.ranked_importances(on) or model.ranked_importances())[:args.top])
    print(f"  most important on its parts: {ranked} (a joint's weight: how alike its samples move it, 1 the most)")
    print(f"  body parts: {parts_text(model)}")
    return saved(store, {args.class_path: model}, args.no_save)


def saved(store, models: dict, no_save: bool) -> int:
    """Save ``models`` into the store together (unless ``no_save``), measure it, and say so."""
    from ..api import measure_store
    if no_save:
        print("  not saved (--no-save)")
        return 0
    store.save_all(models)
    print(f"  saved to {store.xml_path}")
    recognizer = measure_store(store)
    if recognizer is not None:
        print(f"  store: {measured(recognizer.leave_one_out(), recognizer.left_out())}, named by {recognizer.decider_}")
        if reliable(recognizer.reliability()):
            print(f"  {reliable(recognizer.reliability())}")
    return 0


def learn_labels_command(args) -> int:
    """``learn --labels FILE``: every class the file names, learned from its frames, saved together."""
    from ..library.pipeline import fragments, learn_label_file
    from ..outputs.labels import LabelsError
    from ..recognition.model import ClassLearner
    from ..store.learned import LearnedStore
    if args.labels is None:
        print_error("learn: give a class and its takes (learn CLASS FILE...), or a label file (learn --labels FILE)")
        return EXIT_BAD_INPUT
    if args.class_path is not None or args.files:
        print_error("learn --labels: the label file names the classes and takes; give no CLASS or FILE beside it")
        return EXIT_BAD_INPUT
    if args.parts is not None:
        print_error("learn --labels: --parts sets one class's parts; learn that class on its own with it")
        return EXIT_BAD_INPUT
    store = LearnedStore(args.store)
    before = set()
    if store.exists():
        before = {node.path for node in store.flat() if node.cyclic}  # an unusable store stops us before any work
    cyclic = True if args.cyclic else {c.strip() for c in (args.cyclic_classes or "").split(",") if c.strip()}
    print(f"learning the classes of {args.labels}", file=sys.stderr)
    try:
        learner = ClassLearner(keyposes=args.keyposes, tau=args.tau, delta=args.delta, cyclic=cyclic)
        models, takes, labels = learn_label_file(args.labels, learner, args.take, progress=lambda done, total, take: print(
            f"  [{done}/{total}] {take}", file=sys.stderr), reading=reading(args), cyclic_before=before)
    except LabelsError as exc:
        if len(exc.lines) == 1:
            print_error(f"{exc.lines[0]}; nothing learned")
            return EXIT_BAD_INPUT
        for line in exc.lines:  # every row in error, each naming its line, then what came of it
            print_error(line)
        print_error(f"nothing learned ({len(exc.lines)} rows in error)")
        return EXIT_BAD_INPUT
    except FileNotFoundError as exc:
        print_error(f"{exc.filename or args.labels}: no such file; nothing learned")
        return EXIT_BAD_INPUT
    except (MocapFormatError, ValueError) as exc:
        print_error(f"{exc}; nothing learned")
        return EXIT_BAD_INPUT
    for line in fragments(labels, takes, models):
        print_warning(line)
    unknown = sorted(cyclic - set(models)) if isinstance(cyclic, set) else []
    if unknown:
        print_warning(f"--cyclic-classes: {', '.join(unknown)} not in {args.labels}")
    classes = sorted({label.class_path for label in labels})
    said = {label.class_path: label.cyclic for label in labels if label.cyclic is not None}

    def why(cls):  # where a class's cyclic flag came from
        if args.cyclic or cls in cyclic:
            return "--cyclic" if args.cyclic else "--cyclic-classes"
        return "the file's cyclic column" if said.get(cls) else "as the store had it"

    looped = [cls for cls in classes if models[cls].cyclic]
    print(f"cyclic: {', '.join(f'{c} ({why(c)})' for c in looped)}" if looped else
          "cyclic: none (--cyclic-classes A,B or a cyclic column marks classes that repeat, as walk and run)",
          file=sys.stderr)
    for cls in classes:
        count = sum(label.class_path == cls for label in labels)
        seconds = sum(t.duration_s for t, label in zip(takes, labels) if label.class_path == cls)
        print(f"{cls}: {count} stretch{'es' if count != 1 else ''} ({seconds:.2f} s), {models[cls].length} key poses in the model"
              + (", cyclic" if models[cls].cyclic else "") + f", body parts {parts_text(models[cls])}")
    return saved(store, {cls: models[cls] for cls in classes}, args.no_save)


def no_store(directory) -> str:
    return (f"no store at {directory}/ (a class learned with 'mocapclass learn CLASS FILE... --store {directory}' "
            "makes one)")


def cmd_classes(args) -> int:
    from .common import open_store
    store = open_store(args.store)  # the store recognize would use, said where it is the shipped one
    if store is None or not store.exists():
        print_error(no_store(args.store or DEFAULT_STORE))
        return EXIT_BAD_INPUT
    from ..recognition.fitting import reliability
    tree = store.classes()
    left_out = store.left_out()
    validation = store.validation()

    def as_dict(node):
        right, counted = node.leave_one_out or (None, None)
        return {"class": node.path, "cyclic": node.cyclic, "key_poses": node.length,
                "parts": list(node.parts) if node.parts else None,
                "leave_one_out": None if not counted else {"right": right, "samples": counted,
                                                           "accuracy": right / counted, "left_out": left_out},
                "reliability": reliability(validation, node.path) if "/" not in node.path else None,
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

    scores = reliability(validation)
    if args.json:
        print(json.dumps([as_dict(n) for n in tree]))
    else:
        for node in tree:
            show(node, 0)
        decider = store.decider()
        figures = {n.path: n.leave_one_out for n in store.flat() if n.leave_one_out}
        print(f"{measured(figures, store.left_out())}; stretches named by {decider}" if decider else
              "leave-one-out not measured (a store written before it was; learn a class to measure it)")
        if reliable(scores):
            print(reliable(scores))
    return 0


def cmd_forget(args) -> int:
    from ..api import measure_store
    from ..store.learned import LearnedStore
    store = LearnedStore(args.store)
    if not store.exists():
        print_error(no_store(args.store))
        return EXIT_BAD_INPUT
    try:
        removed = store.forget(args.class_path)
    except ValueError as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    if not removed:
        import difflib
        known = [node.path for node in store.flat()]
        near = difflib.get_close_matches(args.class_path, known, n=3, cutoff=0.6)
        print_error(f"no class {args.class_path!r} in {args.store}/" + (f"; did you mean {' or '.join(near)}?" if near else "")
                    + (f" (its classes: {', '.join(known)})" if known else " (it holds no classes)"))
        return EXIT_BAD_INPUT
    print(f"forgot {', '.join(removed)}")
    measure_store(store)
    return 0


def cmd_check(args) -> int:
    from ..store.learned import LearnedStore
    store = LearnedStore(args.store)
    if not store.exists():
        print_error(no_store(args.store))
        return EXIT_BAD_INPUT
    classes, unused = store.check()
    for name, problem in classes:
        print(f"ok       {name}" if problem is None else f"damaged  {name}: {problem}")
    for name in unused:
        print(f"unused   {name} (no class refers to it: left by an interrupted write, safe to delete)")
    damaged = sum(problem is not None for _, problem in classes)
    print(f"{store.xml_path}: {len(classes)} classes, {damaged} damaged", file=sys.stderr)
    return EXIT_BAD_INPUT if damaged else 0
