"""Takes through the stages: read (:mod:`~mocapclass.io.takes`), measure
(:mod:`~mocapclass.body.features`), then learn or recognize; one take, or many in worker processes.

How files are read (:class:`~mocapclass.io.reading.Reading`) is handed to the worker processes
too (:mod:`~mocapclass.library.dispatch`), so a batch reads every take as the caller asked
whatever the start method of its processes.
"""

from __future__ import annotations

import os
from collections.abc import Collection, Iterator
from dataclasses import replace

import numpy as np

from ..errors import MocapFormatError
from ..parameters import REPRESENTATION as R
from .dispatch import Scheduler, run, shared
from ..body.layout import TakeFeatures
from ..body.features import extract_features
from ..outputs.labels import Label, LabelsError, read_labels
from ..recognition.model import ClassLearner, ClassModel, add_samples
from ..recognition.recognizer import Recognizer
from ..recognition.results import TakeResult
from ..store.learned import split_class_path
from ..io.reading import AS_THEY_ARE, Reading
from ..io.takes import Take, load_take, parse_take_spec, read_take


def read_features(take: str | os.PathLike | Take | TakeFeatures, reading: Reading = AS_THEY_ARE) -> TakeFeatures:
    """The features of a take given as a path (motion file, annotation file, ``FILE:START-END``;
    read as ``reading`` says), a read :class:`~mocapclass.io.takes.Take`, or features already
    (returned as they are)."""
    if isinstance(take, TakeFeatures):
        return take
    if not isinstance(take, Take):
        take = load_take(take, reading)
    return extract_features(take.scene, take.mapping, take.frame_range)


def learn_class(class_path: str, specs: list, *, keyposes: str = "reversal", tau: float | None = None,
                delta: float | None = None, cyclic: bool = False, progress=None,
                reading: Reading = AS_THEY_ARE, onto: ClassModel | None = None) -> tuple[ClassModel, list[TakeFeatures]]:
    """Learn one class from takes (as :func:`read_features` takes them); ``onto``: a model of the
    class the takes are added to as samples (its own key poses and cyclic flag kept).

    Returns the model and the takes' features. ``progress(done, total, spec)`` is called per take.
    """
    learner = ClassLearner(keyposes=keyposes, tau=tau, delta=delta, cyclic=cyclic)  # refuses bad options first
    takes = []
    for done, spec in enumerate(specs, start=1):
        takes.append(read_features(spec, reading))
        if progress:
            progress(done, len(specs), spec)
    if onto is not None:
        return add_samples(onto, takes), takes
    return learner.fit(takes, [class_path] * len(takes)).models_[class_path], takes


def labelled_features(labels: list[Label], *, progress=None, reading: Reading = AS_THEY_ARE) -> list[TakeFeatures]:
    """The features of each labelled stretch (:func:`~mocapclass.outputs.labels.read_labels`), each take
    read once. Raises :class:`~mocapclass.outputs.labels.LabelsError` naming every label whose take is
    missing or unreadable or whose frames are not in it; then nothing is returned.
    ``progress(done, total, take)`` is called per take."""
    by_take: dict[str, list[tuple[int, Label]]] = {}
    for k, label in enumerate(labels):
        by_take.setdefault(parse_take_spec(label.take)[0], []).append((k, label))
    out: dict[int, TakeFeatures] = {}
    errors = []
    for done, (path, rows) in enumerate(by_take.items(), start=1):
        try:
            scene, mapping = read_take(path, reading)
        except FileNotFoundError:
            errors += [f"{row.where}: no take {path}" for _, row in rows]
            continue
        except (MocapFormatError, OSError) as exc:
            errors += [f"{row.where}: {exc}" for _, row in rows]
            continue
        frames = scene.motion.frame_count
        for k, row in rows:
            first, last = row.frames(1.0 / scene.motion.frame_time_s)
            if last >= frames:
                errors.append(f"{row.where}: frames {first}-{last} are not in {path} (frames 0-{frames - 1})")
                continue
            try:
                out[k] = extract_features(scene, mapping, (first, last))
            except MocapFormatError as exc:
                errors.append(f"{row.where}: frames {first}-{last} of {path}: {exc.what}")
        if progress:
            progress(done, len(by_take), path)
    if errors:
        raise LabelsError(errors)
    return [out[k] for k in range(len(labels))]


def learn_labels(labels: list[Label], learner: ClassLearner, *, errors: list[str] = (), progress=None,
                 reading: Reading = AS_THEY_ARE) -> tuple[dict[str, ClassModel], list[TakeFeatures]]:
    """Every class the labels name, learned by ``learner`` from their stretches
    (:func:`labelled_features`): the models by class, and the stretches' features. ``errors``: rows
    found bad already (reading the file); they and any the takes show are raised together as one
    :class:`~mocapclass.outputs.labels.LabelsError`, and nothing is learned."""
    errors = list(errors)
    try:
        takes = labelled_features(labels, progress=progress, reading=reading)
    except LabelsError as exc:
        errors += exc.lines
    if not labels and not errors:
        errors.append("no labelled stretches to learn from")
    if errors:
        raise LabelsError(errors)
    return learner.fit(takes, [label.class_path for label in labels]).models_, takes


def learn_label_file(path: str | os.PathLike, learner: ClassLearner, take: str | os.PathLike | None = None, *,
                     progress=None, reading: Reading = AS_THEY_ARE, cyclic_before: Collection[str] = ()
                     ) -> tuple[dict[str, ClassModel], list[TakeFeatures], list[Label]]:
    """Every class a label file names (the CSV ``recognize --labels`` writes, or an ELAN document;
    ``take``: the take an ELAN document labels), learned by ``learner`` from the frames it gives:
    the models by class, the stretches' features and their labels (class paths written as a store
    keeps them). A class is cyclic where ``learner`` says so, where the file's ``cyclic`` column
    says so, or where it was before (``cyclic_before``: a store's cyclic classes) and the file does
    not say otherwise. Every row that cannot be read or learned from is raised together as one
    :class:`~mocapclass.outputs.labels.LabelsError`, in the file's order, and nothing is learned."""
    try:
        labels, errors = read_labels(path, take), []
    except LabelsError as exc:
        labels, errors = exc.labels, list(exc.lines)
    named = []
    for label in labels:
        try:
            named.append(replace(label, class_path="/".join(split_class_path(label.class_path))))
        except ValueError as exc:
            errors.append(f"{label.where}: {exc}")
    if learner.cyclic is not True:
        said = {label.class_path: label.cyclic for label in named if label.cyclic is not None}
        asked = set() if learner.cyclic is False else set(learner.cyclic)
        cyclic = asked | {c for c, yes in said.items() if yes} | (set(cyclic_before) - set(said))
        learner = ClassLearner(keyposes=learner.keyposes, tau=learner.tau, delta=learner.delta, cyclic=cyclic)
    models, takes = learn_labels(named, learner, errors=errors, progress=progress, reading=reading)
    return models, takes, named


def fragments(labels: list[Label], takes: list[TakeFeatures], models: dict[str, ClassModel]) -> list[str]:
    """The labelled stretches too short to be a sample of their class, each a ``FILE:LINE`` line: under
    half the median length of the class's stretches in the file, or, for a cyclic class, under a
    cycle (``R.cyclic_unit_s``). They are learned all the same; a person deletes or widens them."""
    by_class: dict[str, list[float]] = {}
    for label, take in zip(labels, takes):
        by_class.setdefault(label.class_path, []).append(take.duration_s)
    out = []
    for label, take in zip(labels, takes):
        median = float(np.median(by_class[label.class_path]))
        least = max(median / 2, R.cyclic_unit_s if models[label.class_path].cyclic else 0.0)
        if take.duration_s < least:
            why = (f"under a cycle ({R.cyclic_unit_s:g} s) of a cyclic class" if least > median / 2 else
                   f"under half the class's median stretch ({median:.2f} s)")
            out.append(f"{label.where}: {label.class_path} over {take.source_frame_count} frames ({take.duration_s:.2f} s) "
                       f"is {why}: learned as a sample all the same (widen the row or delete it)")
    return out


def _recognize_one(spec: str) -> TakeResult:
    work = shared()
    recognizer, reading, page = work["recognizer"], work["reading"], work.get("page")
    try:
        if page is None:
            return TakeResult(spec, recognizer.recognize(read_features(spec, reading)))
        take = load_take(spec, reading)
        result = recognizer.recognize(read_features(take))
        return TakeResult(spec, result, page=page(take, result))
    except MocapFormatError as exc:
        return TakeResult(spec, None, str(exc))
    except Exception as exc:  # one bad take must not stop a batch; report it with the file
        return TakeResult(spec, None, f"{spec}: {type(exc).__name__}: {exc}")


def _largest_first(specs: list[str]) -> list[str]:
    """Longest work first, so that no worker is left with one long take at the end."""
    def size(spec):
        try:
            return os.path.getsize(parse_take_spec(spec)[0])
        except (OSError, MocapFormatError):
            return 0
    return sorted(specs, key=size, reverse=True)


def recognize_takes(recognizer: Recognizer, specs: list, jobs: int = 1, *, reading: Reading = AS_THEY_ARE,
                    start_method: str | None = None, scheduler: Scheduler | None = None, ordered: bool = True,
                    page=None) -> Iterator[TakeResult]:
    """A :class:`~mocapclass.recognition.results.TakeResult` for every take (read as ``reading``
    says), in input order (or, not ``ordered``, the largest takes started first and results as they
    finish); ``jobs`` worker processes (started by ``start_method``, default the platform's), or
    the workers of a Dask ``scheduler`` (which read the takes by path: a file system they share).
    ``page(take, recognition)``, a module-level function, is called where each take is recognized
    (its result in :attr:`TakeResult.page`)."""
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs: a whole number >= 1, got {jobs!r}")
    specs = [os.fspath(s) for s in specs]
    if not ordered:
        specs = _largest_first(specs)
    yield from run(_recognize_one, specs, state={"recognizer": recognizer, "reading": reading, "page": page},
                   jobs=jobs, scheduler=scheduler, ordered=ordered, start_method=start_method)
