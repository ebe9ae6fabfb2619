"""Measured accuracy: learn from some labelled takes, recognize others, count what comes out.

Uses the same code as the CLI: :func:`~mocapclass.library.pipeline.read_features` for every take,
:class:`~mocapclass.recognition.model.ClassLearner` to learn (as ``mocapclass learn``), and
:class:`~mocapclass.recognition.recognizer.Recognizer` with the shipped background to recognize (as ``mocapclass recognize``); a take's
prediction is its best class, or ``unknown``. Features are computed once per take and reused across
folds, which changes nothing but the time.
"""

from __future__ import annotations

import csv
import fnmatch
import os
from collections.abc import Collection
from dataclasses import dataclass, field

from ..io.reading import AS_THEY_ARE, Reading
from ..errors import MocapFormatError
from ..body.layout import TakeFeatures
from ..store.learned import shipped_background
from ..recognition.model import ClassLearner
from .dispatch import Scheduler, run, shared
from .pipeline import read_features
from ..recognition.recognizer import Recognizer
from ..recognition.deciders import DECIDERS

UNKNOWN = "unknown"


def read_labels(path: str | os.PathLike) -> list[dict]:
    """Rows of a labels CSV with at least ``file`` and ``class``; ``file`` resolved against its folder."""
    path = os.fspath(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            missing = {"file", "class"} - set(reader.fieldnames or [])
            if missing:
                raise MocapFormatError(path, 1, f"needs the columns file and class (missing: {', '.join(sorted(missing))})")
            rows = list(reader)
    except OSError as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc.strerror or exc}") from None
    folder = os.path.dirname(os.path.abspath(path))
    for row in rows:
        row["path"] = os.path.join(folder, row["file"])
    return rows


def parse_filter(text: str) -> tuple[str, list[str]]:
    """``COLUMN=PATTERN[|PATTERN...]`` (shell-style patterns, e.g. ``file=cmu/*|extra/*``)."""
    column, sep, value = text.partition("=")
    if not sep or not column:
        raise ValueError(f"bad filter {text!r}: use COLUMN=VALUE")
    return column, value.split("|")


def _matches(row: dict, condition: tuple[str, list[str]] | None) -> bool:
    if condition is None:
        return True
    column, patterns = condition
    if column not in row:
        raise ValueError(f"no column {column!r} in the labels")
    return any(fnmatch.fnmatchcase(row[column], p) for p in patterns)


@dataclass
class Evaluation:
    """Predictions of every test take, and the counts derived from them."""

    classes: list[str]  # the learned classes
    predictions: list[tuple[dict, str]] = field(default_factory=list)  # (labels row, predicted class)
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (file, why)
    stores: list[dict] = field(default_factory=list)  # per fold: what leave-one-out measured (store_measures)
    folds: int = 0

    def truth(self, row) -> str:
        return row["class"] if row["class"] in self.classes else UNKNOWN

    @property
    def accuracy(self) -> float:
        """Share of test takes whose prediction is right (unknown is right for unlearned classes)."""
        if not self.predictions:
            return float("nan")
        return sum(self.truth(r) == p for r, p in self.predictions) / len(self.predictions)

    @property
    def known_accuracy(self) -> float:
        known = [(r, p) for r, p in self.predictions if r["class"] in self.classes]
        return sum(r["class"] == p for r, p in known) / len(known) if known else float("nan")

    @property
    def unknown_rate(self) -> float:
        """Share of takes of unlearned classes that came out unknown (open set)."""
        others = [p for r, p in self.predictions if r["class"] not in self.classes]
        return sum(p == UNKNOWN for p in others) / len(others) if others else float("nan")

    def confusion(self) -> dict[str, dict[str, int]]:
        labels = self.classes + [UNKNOWN]
        table = {t: {p: 0 for p in labels} for t in labels}
        for row, predicted in self.predictions:
            table[self.truth(row)][predicted] += 1
        return table

    def per_class(self) -> dict[str, dict[str, float]]:
        out = {}
        table = self.confusion()
        for c in self.classes + [UNKNOWN]:
            tp = table[c][c]
            predicted = sum(table[t][c] for t in table)
            actual = sum(table[c].values())
            out[c] = {"precision": tp / predicted if predicted else float("nan"),
                      "recall": tp / actual if actual else float("nan"), "takes": actual}
        return out

    def as_dict(self) -> dict:
        return {"takes": len(self.predictions), "folds": self.folds, "accuracy": self.accuracy,
                "known_accuracy": self.known_accuracy, "unknown_rate": self.unknown_rate,
                "per_class": self.per_class(), "confusion": self.confusion(),
                "errors": [{"file": r["file"], "class": r["class"], "predicted": p}
                           for r, p in self.predictions if self.truth(r) != p],
                "skipped": [{"file": f, "why": w} for f, w in self.skipped]}


def evaluate(rows: list[dict], classes: list[str] | None = None, unknown: list[str] | None = None,
             group_by: str | None = None, train_filter: str | None = None, test_filter: str | None = None,
             cyclic: Collection[str] = (), keyposes: str = "reversal", tau: float | None = None,
             delta: float | None = None, jobs: int = 1, progress=None, method=None, reading: Reading = AS_THEY_ARE,
             scheduler: Scheduler | None = None, recognizer: dict | None = None, learn_from: str | None = None,
             per_class: int | None = None) -> Evaluation:
    """Learn ``classes`` and recognize held-out takes, by leave-one-group-out or a fixed split.

    ``group_by``: each group of the column left out in turn (learned from the others);
    ``learn_from``: the other way round, each group of that column learned from alone and every
    other group's takes recognized (one performer learned, the others recognized); ``per_class``:
    each fold learns from the first N takes of each class only (in the rows' order).
    Without ``group_by``, ``learn_from`` and filters every take is left out once (leave-one-out). Takes of the
    ``unknown`` classes are never learned and count as right when they come out unknown. ``jobs``
    worker processes run folds side by side (same results, in the same order). ``method``, if given,
    replaces learning and recognizing: ``method(train_takes, train_labels, test_takes, classes)``
    returns a predicted class (or ``unknown``) per test take, so a baseline runs on the same folds.
    Takes are read as ``reading`` says (:class:`~mocapclass.io.reading.Reading`); with a
    Dask ``scheduler`` the folds run on its workers (the takes' features sent to each once).
    """
    if per_class is not None and not (isinstance(per_class, int) and per_class >= 1):
        raise ValueError(f"per_class: a whole number >= 1, got {per_class!r}")
    classes = classes or sorted({r["class"] for r in rows})
    unknown = unknown or []
    wanted = [r for r in rows if r["class"] in classes or r["class"] in unknown]
    train_condition = parse_filter(train_filter) if train_filter else None
    test_condition = parse_filter(test_filter) if test_filter else None
    train_pool = [r for r in wanted if r["class"] in classes and _matches(r, train_condition)]
    test_pool = [r for r in wanted if _matches(r, test_condition)]
    result = Evaluation(classes=list(classes))

    features: dict[str, TakeFeatures] = {}
    for k, row in enumerate({r["path"]: r for r in train_pool + test_pool}.values(), start=1):
        try:
            features[row["path"]] = read_features(row["path"], reading)
        except MocapFormatError as exc:
            result.skipped.append((row["file"], str(exc)))
        if progress:
            progress(f"features {k}")
    train_pool = [r for r in train_pool if r["path"] in features]
    test_pool = [r for r in test_pool if r["path"] in features]

    for column in (group_by, learn_from):
        if column and any(column not in r for r in wanted):
            raise ValueError(f"no column {column!r} in the labels")
    if group_by:
        folds = [([r for r in train_pool if r[group_by] != g], [r for r in test_pool if r[group_by] == g])
                 for g in sorted({r[group_by] for r in test_pool})]
    elif learn_from:
        folds = [([r for r in train_pool if r[learn_from] == g], [r for r in test_pool if r[learn_from] != g])
                 for g in sorted({r[learn_from] for r in train_pool})]
    elif train_condition or test_condition:
        test_only = [r for r in test_pool if r not in train_pool]  # never test on a training take
        folds = [(train_pool, test_only)]
    else:
        folds = [([t for t in train_pool if t is not r], [r]) for r in test_pool]

    if per_class is not None:
        folds = [(_first_of_each(train, per_class), test) for train, test in folds]
    learner = ClassLearner(keyposes=keyposes, tau=tau, delta=delta, cyclic=set(cyclic))
    work = [(train, test) for train, test in folds if test]
    for train, test in work:
        if not any(r["class"] in classes for r in train):
            result.skipped += [(r["file"], "no training takes in this fold") for r in test]
    work = [(train, test) for train, test in work if any(r["class"] in classes for r in train)]
    state = {"features": features, "learner": learner, "classes": classes, "method": method,
             "options": recognizer or {}}
    outcomes = run(_run_fold, work, state=state, jobs=jobs, scheduler=scheduler)
    for number, (predictions, store) in enumerate(outcomes, start=1):
        result.predictions += predictions
        result.stores += [store] if store else []
        result.folds += 1
        if progress:
            progress(f"fold {number}/{len(work)}")
    return result


def _first_of_each(rows: list[dict], count: int) -> list[dict]:
    """The first ``count`` rows of each class, in their order."""
    seen: dict[str, int] = {}
    out = []
    for row in rows:
        seen[row["class"]] = seen.get(row["class"], 0) + 1
        if seen[row["class"]] <= count:
            out.append(row)
    return out


def _run_fold(fold) -> tuple[list[tuple[dict, str]], dict | None]:
    """Learn on a fold's training takes, recognize its test takes: (row, predicted class) each, and
    what leave-one-out measured on the fold's store (None with a ``method``)."""
    work = shared()
    features, learner, classes, method, options = (work[k] for k in ("features", "learner", "classes", "method",
                                                                      "options"))
    train, test = fold
    learned = [r for r in train if r["class"] in classes]
    if method is not None:
        predicted = method([features[r["path"]] for r in learned], [r["class"] for r in learned],
                           [features[r["path"]] for r in test], classes)
        return list(zip(test, predicted)), None
    models = learner.fit([features[r["path"]] for r in learned], [r["class"] for r in learned]).models_
    recognizer = Recognizer(**options).fit(models, shipped_background())
    out = []
    for row in test:
        recognition = recognizer.recognize(features[row["path"]])
        out.append((row, recognition.best.cls if recognition.best else UNKNOWN))
    return out, store_measures(recognizer)


def store_measures(recognizer: Recognizer) -> dict:
    """The decider a store chose and each candidate's leave-one-out (right, counted) on its samples."""
    return {"decider": recognizer.decider_,
            "leave_one_out": {d: tuple(map(sum, zip(*recognizer.leave_one_out(d).values()))) or (0, 0)
                              for d in DECIDERS if recognizer.leave_one_out(d)}}
