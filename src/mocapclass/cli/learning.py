"""Commands on a learned store: learn (takes or a label file), classes, forget, check."""

from __future__ import annotations

import json
import sys
import time
from typing import TYPE_CHECKING

from ..errors import MocapFormatError
from ..parameters import DEFAULT_STORE
from .common import EXIT_BAD_INPUT, measured, parts_text, print_error, print_warning, reading, reliable, takes_of

if TYPE_CHECKING:  # annotations only; each command imports what it runs, so --help imports none of it
    pass

def cmd_learn(args) -> int:
    from ..body.layout import parse_parts
    from ..store.learned import LearnedStore, split_class_path
    if args.labels is not None or args.class_path is None:
        return learn_labels_command(args)
    if not args.files:
        print_error(f"learn {args.class_path}: no takes given (learn CLASS FILE..., or learn --labels FILE)")
        return EXIT_BAD_INPUT
    if args.take or args.cyclic_classes:
        print_error(f"--{'take' if args.take else 'cyclic-classes'} goes with --labels")
        return EXIT_BAD_INPUT
    args.files = takes_of(args)
    if args.files is None:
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
    onto = None
    if args.add:
        given = [o for o, v in (("--keyposes", args.keyposes), ("--tau", args.tau), ("--delta", args.delta),
                                ("--cyclic", args.cyclic), ("--parts", args.parts)) if v]
        if given:
            print_error(f"learn --add: {', '.join(given)} cannot be given: the samples are added with the "
                        f"class's own key poses, cyclic flag and parts")
            return EXIT_BAD_INPUT
        onto = (store.load() if store.exists() else {}).get(args.class_path)
        if onto is None:
            known = [node.path for node in store.flat()] if store.exists() else []
            print_error(f"learn --add: no class {args.class_path!r} in {store.directory}/ to add to"
                        + (f" (its classes: {', '.join(known)})" if known else " (it holds no classes)")
                        + "; learn it without --add")
            return EXIT_BAD_INPUT
    return keeping_word(store, lambda: learn_takes(args, store, parts, onto))


def learn_takes(args, store, parts, onto) -> int:
    from ..library.pipeline import learn_class

    def progress(done, total, spec):
        print(f"  [{done}/{total}] {spec}", file=sys.stderr)

    from ..outputs.records import counted
    print(f"{'adding' if onto else 'learning'} {args.class_path} from {counted(len(args.files), 'take')}"
          + (f" to its {counted(len(onto.exemplars), 'sample')}" if onto else ""), file=sys.stderr)
    started = time.perf_counter()
    try:
        model, takes = learn_class(args.class_path, args.files, keyposes=args.keyposes or "reversal", tau=args.tau,
                                   delta=args.delta, cyclic=args.cyclic, progress=progress,
                                   reading=reading(args), onto=onto)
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
    if onto is None:
        model.parts = parts
    from ..recognition.model import class_parts
    on = class_parts(model)
    ranked = ", ".join(f"{g} {w:.2f}" for g, w in (model.ranked_importances(on) or model.ranked_importances())[:args.top])
    print(f"  most important on its parts: {ranked} (a joint's weight: how alike its samples move it, 1 the most)")
    print(f"  body parts: {parts_text(model)}")
    return saved(store, {args.class_path: model}, args.no_save, frozenset([args.class_path] if onto else []))


def keeping_word(store, work) -> int:
    """Run ``work`` (a command that changes ``store``); interrupted, say whether the store is as it
    was or wholly the new version (a change lands whole or not at all: LearnedStore.update)."""
    before = store.version()
    try:
        return work()
    except KeyboardInterrupt:
        if store.version() == before:
            print_error(f"interrupted: nothing saved; {store.directory}/ is as it was")
        else:
            print_error(f"interrupted after saving: {store.xml_path} holds the new version whole, measured "
                        f"('{undo_command(store)}' restores the one before)")
        return 130


def saved(store, models: dict, no_save: bool, grown: frozenset = frozenset()) -> int:
    """Save ``models`` into the store as one change (unless ``no_save``), measured first, and say
    what changed: classes added, replaced (with how many samples they had) or ``grown`` (samples added)."""
    from ..outputs.records import counted
    from ..store.learned import shipped_store
    if no_save:
        print("  not saved (--no-save)")
        return 0
    new_store = not store.exists()
    shipped = shipped_store()
    print("  measuring the store (each sample left out in turn)", file=sys.stderr)
    change = store.update(models)
    print(f"  saved to {store.xml_path}")
    for path, model in models.items():
        had = change.replaced.get(path)
        if had is None:
            print(f"  {path}: a new class of {counted(len(model.exemplars), 'sample')}")
        elif path in grown:
            print(f"  {path}: {counted(len(model.exemplars) - had, 'sample')} added to its {had}")
        else:
            print(f"  {path}: replaced (it had {had} samples, now {len(model.exemplars)}; "
                  f"'mocapclass learn {path} --add FILE...' adds samples instead)")
    if not new_store:
        print(f"  the version before is kept: '{undo_command(store)}' restores it")
    elif shipped is not None and str(store.directory) == DEFAULT_STORE:
        print(f"  a new store: recognize here now uses ./{DEFAULT_STORE} alone, without the shipped walk, run and "
              f"jump ('mocapclass init' starts a store from them)", file=sys.stderr)
    if change.base_changed:
        print(f"  {', '.join(change.base_changed)}: of the classes the store started with: changed, the store is one "
              f"model now, and its answers on their takes may change ('{undo_command(store)}' restores the one before)")
    recognizer = change.recognizer
    if recognizer is not None:
        print(f"  store: {measured(recognizer.leave_one_out(), recognizer.left_out())}, named by {recognizer.decider_}")
        if reliable(recognizer.reliability()):
            print(f"  {reliable(recognizer.reliability())}")
    return 0


def learn_labels_command(args) -> int:
    """``learn --labels FILE``: every class the file names, learned from its frames, saved together."""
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
    return keeping_word(store, lambda: learn_labels(args, store, before))


def learn_labels(args, store, before) -> int:
    from ..library.pipeline import fragments, learn_label_file
    from ..outputs.labels import LabelsError
    from ..recognition.model import ClassLearner, add_samples
    cyclic = True if args.cyclic else {c.strip() for c in (args.cyclic_classes or "").split(",") if c.strip()}
    print(f"learning the classes of {args.labels}", file=sys.stderr)
    try:
        learner = ClassLearner(keyposes=args.keyposes or "reversal", tau=args.tau, delta=args.delta, cyclic=cyclic)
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
    grown = set()
    if args.add:  # the classes the store has grow by the file's stretches; the others are learned from them
        stored = store.load() if store.exists() else {}
        for cls in classes:
            if cls in stored:
                models[cls] = add_samples(stored[cls], [t for t, label in zip(takes, labels) if label.class_path == cls])
                grown.add(cls)
    for cls in classes:
        count = sum(label.class_path == cls for label in labels)
        seconds = sum(t.duration_s for t, label in zip(takes, labels) if label.class_path == cls)
        print(f"{cls}: {count} stretch{'es' if count != 1 else ''} ({seconds:.2f} s), {models[cls].length} key poses in the model"
              + (", cyclic" if models[cls].cyclic else "") + f", body parts {parts_text(models[cls])}")
    return saved(store, {cls: models[cls] for cls in classes}, args.no_save, frozenset(grown))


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
    why_not = unmeasured(store, left_out)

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
        elif node.leave_one_out or node.path in why_not:
            details.append(f"leave-one-out: {why_not.get(node.path, 'fewer than two samples')}")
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
        base, _ = store.base()
        if base:
            print(f"started from {', '.join(base)}: where no class added to them is found in a take, they answer on "
                  "their own, as they did")
    return 0


def unmeasured(store, left_out: str | None) -> dict[str, str]:
    """Why leave-one-out named none of a class's samples, by class: one sample, or all of its samples
    in the one group (rig, performer) the store leaves out at once."""
    from ..outputs.records import counted
    from ..recognition.stretches import sample_groups
    models = store.load()
    if not models:
        return {}
    groups = sample_groups(models) if left_out in ("rig", "performer") else {}
    out = {}
    for node in store.flat():
        if node.path not in models or (node.leave_one_out and node.leave_one_out[1]):
            continue
        samples = len(models[node.path].exemplars)
        if samples < 2:
            out[node.path] = f"not measured, {counted(samples, 'sample')} (a second one measures it)"
        elif len(set(groups.get(node.path, []))) == 1:
            out[node.path] = (f"not measured: its {samples} samples are all of one {left_out}, and this store leaves "
                              f"each {left_out}'s samples out at once (a sample of another {left_out} measures it)")
    return out


def cmd_forget(args) -> int:
    from ..store.learned import LearnedStore
    store = LearnedStore(args.store)
    if not store.exists():
        print_error(no_store(args.store))
        return EXIT_BAD_INPUT
    try:
        known = [node.path for node in store.flat()]
        from ..store.learned import split_class_path
        split_class_path(args.class_path)
    except ValueError as exc:
        print_error(str(exc))
        return EXIT_BAD_INPUT
    if args.class_path.strip("/") not in known:
        import difflib
        near = difflib.get_close_matches(args.class_path, known, n=3, cutoff=0.6)
        print_error(f"no class {args.class_path!r} in {args.store}/" + (f"; did you mean {' or '.join(near)}?" if near else "")
                    + (f" (its classes: {', '.join(known)})" if known else " (it holds no classes)"))
        return EXIT_BAD_INPUT

    def work():
        removed = store.forget(args.class_path, measure=True)
        print(f"forgot {', '.join(removed)}")
        print(f"mocapclass: '{undo_command(store)}' restores {'them' if len(removed) > 1 else 'it'}", file=sys.stderr)
        return 0
    return keeping_word(store, work)


def undo_command(store) -> str:
    return "mocapclass undo" + ("" if str(store.directory) == DEFAULT_STORE else f" --store {store.directory}")


def cmd_undo(args) -> int:
    from ..store.learned import LearnedStore
    store = LearnedStore(args.store)
    if not store.exists():
        print_error(no_store(args.store))
        return EXIT_BAD_INPUT

    def work():
        try:
            change = store.undo()
        except ValueError as exc:
            print_error(str(exc))
            return EXIT_BAD_INPUT
        said = ([f"{path} back" for path in change.added] + [f"{path} as it was" for path in change.replaced]
                + [f"{path} removed" for path in change.removed])
        print(f"{store.xml_path}: the version before restored ({', '.join(said) or 'the same classes'}); "
              f"'{undo_command(store)}' again restores the one undone")
        return 0
    return keeping_word(store, work)


def cmd_init(args) -> int:
    """``init``: a store started from the shipped walk/run/jump model, to grow with ``learn``."""
    from ..store.learned import LearnedStore, shipped_store
    source = shipped_store()
    if source is None:
        print_error("the shipped walk/run/jump model is not installed (pip install the package again)")
        return EXIT_BAD_INPUT
    try:
        classes = LearnedStore(args.store).start_from(source)
    except FileExistsError as exc:
        print_error(f"{exc} (give another --store)")
        return EXIT_BAD_INPUT
    print(f"{LearnedStore(args.store).xml_path}: started from the shipped model ({', '.join(classes)}); "
          f"'mocapclass learn CLASS FILE...{'' if args.store == DEFAULT_STORE else ' --store ' + args.store}' adds a "
          f"class, and where none added is found in a take, {', '.join(classes)} answer as they did")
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
