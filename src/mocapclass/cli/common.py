"""What the commands share: how they read files and stores, and how they print errors, warnings and figures."""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING

from ..errors import MocapFormatError
from ..parameters import DEFAULT_STORE, Parameters

if TYPE_CHECKING:  # annotations only; each command imports what it runs, so --help imports none of it
    from ..store.learned import LearnedStore
    from ..library.dispatch import Scheduler

EXIT_NOTHING_FOUND = 1  # done, and nothing matched (search, similar, cut), as grep's 1
EXIT_BAD_INPUT = 2  # any error: a file, a store, a catalog, an argument, an output (README: Exit status)


def scheduler_of(args) -> Scheduler | None:
    """The Dask scheduler of --scheduler (with its --tls-* files), or None: local processes."""
    from ..library.dispatch import Scheduler
    if not getattr(args, "scheduler", None):
        return None
    return Scheduler(args.scheduler, args.tls_ca_file, args.tls_cert, args.tls_key)


def reading(args):
    """How the command reads motion files (--strict, --skeleton, --fps, --up): a Reading."""
    from ..io.reading import Reading
    return Reading(getattr(args, "strict", False), getattr(args, "skeleton", None), getattr(args, "fps", None),
                   getattr(args, "up", None))


def positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def print_error(message: str) -> None:
    print(f"mocapclass: error: {message}", file=sys.stderr)


def print_warning(message: str) -> None:
    print(f"mocapclass: warning: {message}", file=sys.stderr, flush=True)


def each_file(files, work) -> int:
    """Run ``work(path)`` on every file; a bad file is reported and the others still run."""
    status = 0
    for path in files:
        try:
            work(path)
        except MocapFormatError as exc:
            print_error(str(exc))
            status = EXIT_BAD_INPUT
        except BrokenPipeError:
            raise
        except OSError as exc:
            print_error(f"{exc.filename or path}: {exc.strerror or exc}")
            status = EXIT_BAD_INPUT
    return status


def parts_text(model) -> str:
    """'legs (learned from its samples)', 'right_arm (--parts)'."""
    from ..recognition.model import class_parts
    return f"{','.join(class_parts(model))} ({'--parts' if model.parts else 'learned from its samples'})"


def measured(figures: dict[str, tuple[int, int]], left_out: str | None = None) -> str:
    """'leave-one-out (each rig's samples left out at once) 15 of 17 samples named right (0.882)',
    or why nothing was measured; ``left_out``: what it left out at once (a key of
    :data:`~mocapclass.recognition.stretches.LEFT_OUT`; None: not said)."""
    right, counted = sum(r for r, _ in figures.values()), sum(t for _, t in figures.values())
    if not counted:
        return "leave-one-out not measured (no class has two samples)"
    from ..recognition.stretches import LEFT_OUT
    kind = f" ({LEFT_OUT[left_out]})" if left_out in LEFT_OUT else ""
    return f"leave-one-out{kind} {right} of {counted} samples named right ({right / counted:.3f})"


def reliable(figure: dict | None) -> str | None:
    """'scores: Brier 0.082 over 974 samples left out; 0.9-1.0: 451 of 462 right, ...' (a
    :func:`~mocapclass.recognition.fitting.reliability`), or None where nothing was measured."""
    if not figure:
        return None
    bands = ", ".join(f"{b['from']:.1f}-{b['to']:.1f}: {b['right']} of {b['samples']} right"
                      for b in reversed(figure["bands"]) if b["samples"])
    return f"scores: Brier {figure['brier']:.3f} over {figure['samples']} samples left out; {bands}"


def shown(take: str) -> str:
    """A take's path as lines show it: relative to here when it is below here."""
    relative = os.path.relpath(take)
    return take if relative.startswith("..") else relative


def open_store(directory) -> LearnedStore | None:
    """The store to recognize with: --store, else ./learned, else the shipped default model, said on
    stderr when it is used (a forgotten --store must not change an answer silently)."""
    from ..parameters import DEFAULT_STORE
    from ..store.learned import LearnedStore, default_store
    if directory is not None:
        return LearnedStore(directory)
    found = default_store()
    if found is None:
        return None
    store = LearnedStore(found)
    if os.path.abspath(store.directory) != os.path.abspath(DEFAULT_STORE):
        print(f"mocapclass: store: {store.directory} (the walk/run/jump model shipped with mocapclass: no "
              f"./{DEFAULT_STORE} here; give --store DIR for your own)", file=sys.stderr, flush=True)
    return store


def load_models(args) -> tuple[LearnedStore, dict, Parameters, object] | None:
    """The store to recognize with (--store, else ./learned, else the shipped model), its classes,
    its operating point and what its last learn measured (its saved fit); None with the error
    printed when there are none. Damaged classes are left out with a warning."""
    store = open_store(args.store)
    if store is None or not store.exists():
        print_error(f"no learned classes in {args.store or './' + DEFAULT_STORE} (learn some with 'mocapclass learn')")
        return None
    models = store.load()
    parameters = store.parameters()
    saved = store.saved_fit()
    for problem in store.warnings:
        print_warning(problem)
    for path, problem in store.damaged.items():
        print(f"mocapclass: warning: {problem} (class {path} left out; relearn it, see 'mocapclass check')",
              file=sys.stderr)
    if not models:
        print_error(f"{store.xml_path}: holds no usable class with a model")
        return None
    return store, models, parameters, saved


def models_and_takes(args) -> tuple[LearnedStore, dict, Parameters, object, list[str]] | None:
    """The classes to recognize with, the store's operating point and the takes named (folders
    expanded, with their subfolders under -r); None with the error printed."""
    loaded = load_models(args)
    if loaded is None:
        return None
    takes = takes_of(args)
    return None if takes is None else (*loaded, takes)


def takes_of(args, annotations: bool = True) -> list[str] | None:
    """The takes a command's files name, folders expanded (-r: with their subfolders), as every
    take-reading command takes them; None with the error printed."""
    from ..io.takes import TAKE_EXTENSIONS, collect_takes
    recursive, out = getattr(args, "recursive", False), []
    for path in args.files:
        takes = collect_takes([path], recursive, annotations)
        if not takes:
            print_error(f"{path}: a folder holding no take ({', '.join(sorted(TAKE_EXTENSIONS))})"
                        + ("" if recursive else "; -r takes those in its subfolders too"))
            return None
        out += takes
    return out
