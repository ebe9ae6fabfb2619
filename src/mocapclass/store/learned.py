"""The learned store: ``learned_data.xml`` (the class tree, as in the thesis) and one data file per model.

The data files' format is :mod:`~mocapclass.store.motion_file`'s.

Writes are atomic: a data file gets a new name each time (class + content hash), the XML is
replaced by rename, and only then is the data file it replaced deleted; a failure (or a kill) at
any point leaves the store as it was or as it is after the write, never a mix. Writers serialise on
the folder's ``.lock``; readers take it shared, so they never see a data file vanish mid-read. A
data file damaged from outside makes its class unusable, not the store: :meth:`LearnedStore.load`
skips it and names it in :attr:`LearnedStore.damaged`; :meth:`LearnedStore.check` reports all.

What the recognizer measured on the models at the last learn (limits, discriminants, the stretch
classifier's leave-one-out counts, the ``rocket`` decider's kernels and ridge weights:
:class:`~mocapclass.recognition.fitting.Fitted`) is kept beside them in ``fitted-HASH.npz``,
named by the XML's root (store format 4; format 3 kept the rocket classifier alone in
``rocket-HASH.npz``), written by :meth:`LearnedStore.save_measures` and handed to a recognizer by
:meth:`LearnedStore.saved_fit` (:meth:`LearnedStore.recognizer` does both). It carries its key
(:func:`~mocapclass.recognition.fitting.fit_key`: the data files, the operating point, the package
version and the fit's format): one measured on other models or by another version is refused, a
damaged one is ignored with a warning (:attr:`LearnedStore.warnings`); either way the recognizer
measures again, and :meth:`LearnedStore.recognizer` keeps what it measured where the store can be
written.
"""

from __future__ import annotations

import functools
import hashlib
import io
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from lxml import etree

from ..errors import MocapFormatError
from ..io.files import ensure_dtd, folder_lock, read_valid_xml, uninterrupted, write_atomic
from ..recognition.model import Background, ClassModel, class_parts
from .motion_file import cache_path, load_model, model_text, parse_model, write_cache
from ..parameters import DEFAULT_STORE, Parameters
from ..recognition.rocket import Rocket
from . import versions
from .tree import (FAULT_ENV, FITTED_FILE, PREVIOUS_FILE, READABLE_STORES, STORE_DTD, STORE_FILE,
                   STORE_FORMAT, Change, Plan, StoredClass, fault_point, find_element, flatten, read_classes, set_measures,
                   split_class_path)

if TYPE_CHECKING:  # imported where used: a store's listing needs no recognizer
    from ..recognition.fitting import SavedFit
    from ..recognition.recognizer import Recognizer

__all__ = ["FAULT_ENV", "STORE_DTD", "STORE_FILE", "Change", "LearnedStore", "StoredClass", "default_store",
           "shipped_background", "shipped_store", "split_class_path"]

class LearnedStore:
    """A folder holding ``learned_data.xml``, its DTD and the models' data files."""

    def __init__(self, directory: str | os.PathLike = DEFAULT_STORE):
        self.directory = Path(directory)
        self.damaged: dict[str, MocapFormatError] = {}  # by class path, from the last load()
        self.warnings: list[str] = []  # from the last load(): what was ignored (a damaged fitted file)

    @property
    def xml_path(self) -> Path:
        return self.directory / STORE_FILE

    def exists(self) -> bool:
        return self.xml_path.exists()

    def _tree(self) -> etree._ElementTree:
        if not self.exists():
            return etree.ElementTree(etree.Element("learned_data", format=STORE_FORMAT))
        tree = read_valid_xml(self.xml_path, STORE_DTD)
        if tree.getroot().get("format") not in READABLE_STORES:
            raise MocapFormatError(self.xml_path, tree.getroot().sourceline,
                                   f"store format {tree.getroot().get('format')} is not {STORE_FORMAT}")
        return tree

    def classes(self, tree: etree._ElementTree | None = None) -> list[StoredClass]:
        """The class tree (validated against the DTD; ``tree``: one read or planned already)."""
        return read_classes(self._tree() if tree is None else tree, self.xml_path)

    def decider(self) -> str | None:
        """How the store's stretches are named, as leave-one-out chose it at the last learn (None:
        not measured, a store of format 1)."""
        return self._tree().getroot().get("decider") if self.exists() else None

    def left_out(self) -> str | None:
        """What the store's leave-one-out left out at once (``rig``, ``performer``, ``take``; None:
        not said, a store measured before it was)."""
        return self._tree().getroot().get("left_out") if self.exists() else None

    def save_measures(self, decider: str, figures: dict[str, tuple[int, int]],
                      fitted: dict[str, np.ndarray] | None = None, parameters: Parameters | None = None,
                      left_out: str | None = None) -> None:
        """Keep what leave-one-out over the store's samples measured: the decider chosen and, per
        class path, (samples named right, counted), and what it left out at once (``left_out``:
        ``rig``, ``performer``, ``take``; None keeps the store's); other classes' figures are removed. And what
        the recognizer measured on the models (``fitted``: its
        :meth:`~mocapclass.recognition.fitting.Fitted.arrays`; None removes the old), and the operating
        point it was all measured with (``parameters``; None keeps the store's). The same version of
        the store, measured again: the version before it stays what :meth:`undo` restores."""
        with folder_lock(self.directory, exclusive=True):
            tree = self._tree()
            created = self._set_measures(tree, decider, figures, fitted, parameters, left_out)
            try:
                self._commit(tree)
            except BaseException:
                for path in created:
                    path.unlink(missing_ok=True)
                raise
            self._cleanup()

    def _set_measures(self, tree, decider: str | None, figures: dict[str, tuple[int, int]],
                      fitted: dict[str, np.ndarray] | None, parameters: Parameters | None,
                      left_out: str | None) -> list[Path]:
        """Put the measures into ``tree`` (:func:`~mocapclass.store.tree.set_measures`), the fitted
        arrays in their file; returns that file where it is new."""
        name, created = None, []
        if fitted is not None:
            name, new = self._write_fitted(fitted)
            created += [self.directory / name] if new else []
        set_measures(tree, decider, figures, name, parameters, left_out)
        return created

    def _write_fitted(self, fitted: dict[str, np.ndarray]) -> tuple[str, bool]:
        """Write what a recognizer measured as ``fitted-HASH.npz``: its name, and whether it is new."""
        data = io.BytesIO()
        np.savez(data, **fitted)
        name = f"fitted-{hashlib.sha256(data.getvalue()).hexdigest()[:10]}.npz"
        new = not (self.directory / name).exists()
        write_atomic(self.directory / name, data.getvalue())
        return name, new

    def parameters(self) -> Parameters:
        """The operating point the store was measured with (the defaults where it names none: a
        store written before format 3); a parameter this version does not know, or one that does
        not read, is left to its default with a warning in :attr:`warnings`."""
        if not self.exists():
            return Parameters()
        point = self._tree().getroot().find("parameters")
        values = {} if point is None else {p.get("name"): p.get("value") for p in point.findall("parameter")}
        parameters, ignored = Parameters.from_strings(values)
        self.warnings += [f"{self.xml_path}: {problem}" for problem in ignored]
        return parameters

    def validation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The chosen decider's leave-one-out as the last learn scored it, (scores, right, class
        named) per sample (:func:`~mocapclass.recognition.fitting.reliability` makes a figure of it);
        None where nothing was measured (no class with two samples, or a store saved before it was)."""
        saved = self.saved_fit()
        if saved is None or saved.arrays is None or "validation.scores" not in saved.arrays:
            return None
        return tuple(saved.arrays[f"validation.{key}"] for key in ("scores", "right", "named"))

    def saved_fit(self) -> SavedFit | None:
        """What the recognizer measured at the last learn (a store of format 3: its rocket
        classifier alone), for :meth:`~mocapclass.recognition.recognizer.Recognizer.fit`, with the
        fit of the classes the store started with where it was grown from another (:meth:`base`);
        None where nothing was saved. A file that does not read is a warning (:attr:`warnings`),
        and None."""
        from dataclasses import replace

        if not self.exists():
            return None
        with folder_lock(self.directory, exclusive=False):
            root = self._tree().getroot()
            attribute = "fitted" if root.get("fitted") is not None else "rocket"
            saved = self._fit_file(root.get(attribute), attribute)
            classes, name = self.base()
            base = self._fit_file(name, "fitted") if classes else None
            return saved if saved is None or base is None else replace(saved, base=base, base_classes=classes)

    def base(self) -> tuple[tuple[str, ...], str | None]:
        """The classes a store grown from another started with (``mocapclass init``: the shipped
        model's) and the file of their fit, which answer a take on their own wherever no class
        added to them is found; ((), None) for a store that is one model."""
        root = self._tree().getroot() if self.exists() else None
        if root is None or not root.get("base") or not root.get("base_fitted"):
            return (), None
        return tuple(root.get("base").split(",")), root.get("base_fitted")

    def _fit_file(self, name: str | None, attribute: str) -> SavedFit | None:
        from ..recognition.fitting import SavedFit

        if name is None:
            return None
        path = self.directory / name
        try:
            if not FITTED_FILE.match(name) or not name.startswith(attribute):
                raise ValueError(f"not a {attribute}-HASH.npz file name in the store folder")
            with np.load(path, allow_pickle=False) as arrays:
                if attribute == "rocket":
                    return SavedFit(rocket=Rocket.from_arrays(arrays))
                return SavedFit(arrays={key: arrays[key] for key in arrays.files})
        except Exception as exc:  # a damaged zip raises its own errors: never trusted, measured again
            self.warnings.append(f"{path}: what the last learn measured does not read ({exc}); ignored "
                                 "(relearn a class or run 'mocapclass learn' again to measure it)")
            return None

    def recognizer(self, background: Background | None = None, *, models: dict[str, ClassModel] | None = None,
                   saved: SavedFit | None = None, keep: bool = True, **options) -> Recognizer:
        """A :class:`~mocapclass.recognition.recognizer.Recognizer` fit on the store's classes
        (``models``: as :meth:`load` gave them, read here by default) at its operating point
        (``options``: the recognizer's, ``parameters`` by default the store's), with the shipped
        background unless ``background``, from what the last learn saved (``saved``, read here by
        default) where that is still this version's fit. Where it was not, and the fit is the one
        ``learn`` measures (the store's own options and background), the fit measured again is kept
        in the store (``keep``, where the store can be written), so the next command loads it."""
        from ..recognition.recognizer import Recognizer

        models = self.load() if models is None else models
        if not models:
            raise ValueError(f"{self.xml_path}: no usable classes in the store")
        saved = self.saved_fit() if saved is None else saved
        parameters = self.parameters()
        recognizer = Recognizer(**{"parameters": parameters, **options}).fit(
            models, shipped_background() if background is None else background, saved)
        own = background is None and recognizer.get_params() == Recognizer(parameters=parameters).get_params()
        writable = keep and own and not self.damaged and os.access(self.directory, os.W_OK)
        try:
            if writable and recognizer.remeasured_:
                self.save_measures(recognizer.decider_, recognizer.leave_one_out(), recognizer.fitted_.arrays(),
                                   left_out=recognizer.left_out())
            if writable and recognizer.base_ is not None and recognizer.base_.remeasured_:
                self._save_base_fit(recognizer.base_.fitted_.arrays())
        except OSError:
            pass  # a store another process holds or one on a read-only disk: measured again next time
        return recognizer

    def _save_base_fit(self, fitted: dict[str, np.ndarray]) -> None:
        """Keep the fit of the classes the store started with, measured again (another version's)."""
        with folder_lock(self.directory, exclusive=True):
            tree = self._tree()
            tree.getroot().set("base_fitted", self._write_fitted(fitted)[0])
            self._commit(tree)
            self._cleanup()

    def flat(self, tree: etree._ElementTree | None = None) -> list[StoredClass]:
        return flatten(self.classes(tree))

    def load(self) -> dict[str, ClassModel]:
        """Every class whose model reads, by path. An unusable ``learned_data.xml`` raises
        :class:`MocapFormatError`; a damaged data file leaves its class out, named in :attr:`damaged`."""
        with folder_lock(self.directory, exclusive=False):
            return self._load(self._tree() if self.exists() else None)

    def _load(self, tree, given: dict[str, ClassModel] | None = None) -> dict[str, ClassModel]:
        """The models of ``tree``'s classes in its order, ``given`` ones (by path) as they are."""
        models, self.damaged, self.warnings = {}, {}, []
        if tree is None:
            return models
        for node in self.flat(tree):
            if node.data_file is None:
                continue
            if given is not None and node.path in given:
                models[node.path] = given[node.path]
                continue
            try:
                models[node.path] = self._model(node)
            except MocapFormatError as exc:
                self.damaged[node.path] = exc
        return models

    def _model(self, node: StoredClass) -> ClassModel:
        path = self.directory / node.data_file
        if not path.exists():
            raise MocapFormatError(path, None, f"the data file of class {node.path} is missing")
        model = load_model(path, self.warnings)
        if model.length != node.length:
            raise MocapFormatError(path, None, f"has {model.length} key poses but {STORE_FILE} says {node.length}")
        model.cyclic, model.parts = node.cyclic, node.parts if node.parts_by_user else None
        return model

    def check(self) -> tuple[list[tuple[str, str | None]], list[str]]:
        """Every class with its problem (None when it is fine), and the data files nothing refers to
        (left by a write that was killed; harmless): neither this version nor the one before it,
        which :meth:`undo` restores. Raises :class:`MocapFormatError` when ``learned_data.xml``
        itself is unusable."""
        self.load()
        classes = [(node.path, str(self.damaged[node.path]) if node.path in self.damaged else None)
                   for node in self.flat()]
        referenced = self._referenced()
        unused = [f.name for f in sorted(self.directory.glob("*.motion")) if f.name not in referenced]
        return classes, unused

    def previous(self) -> str | None:
        """The file holding the store's version before the last change (None: there is none)."""
        if not self.exists():
            return None
        name = self._tree().getroot().get("previous")
        return name if name and PREVIOUS_FILE.match(name) and (self.directory / name).exists() else None

    def start_from(self, source: str | os.PathLike) -> list[str]:
        """Make this (new) store a copy of the store ``source`` (the shipped model), whose classes
        it starts with (:func:`~mocapclass.store.versions.start_from`). Returns the classes."""
        return versions.start_from(self, LearnedStore(source))

    def undo(self) -> Change:
        """Restore the version before the last change (:func:`~mocapclass.store.versions.undo`)."""
        return versions.undo(self)

    def _referenced(self) -> set[str]:
        return versions.referenced(self)

    def _previous_tree(self):
        return versions.previous_tree(self)

    def _cleanup(self) -> None:
        versions.cleanup(self)

    def _keep_version(self, data: bytes) -> Path:
        return versions.keep_version(self, data)

    def _commit(self, tree) -> None:
        ensure_dtd(self.directory, STORE_DTD)
        etree.indent(tree, space="  ")
        write_atomic(self.xml_path, etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True,
                                                   doctype=f'<!DOCTYPE learned_data SYSTEM "{STORE_DTD}">'))

    def version(self) -> str | None:
        """A hash of ``learned_data.xml`` as it is now (None: no store): every change gives another."""
        data = self._bytes()
        return None if data is None else hashlib.sha256(data).hexdigest()

    def _bytes(self) -> bytes | None:
        try:
            return self.xml_path.read_bytes()
        except FileNotFoundError:
            return None

    def save(self, class_path: str, model: ClassModel) -> Path:
        """Add the class, or replace its model; other classes, nested ones included, stay as they
        were. Not measured: what the last learn measured is removed (it was of other models);
        :meth:`update` saves and measures as one change."""
        return self.save_all({class_path: model})[0]

    def save_all(self, models: dict[str, ClassModel]) -> list[Path]:
        """:meth:`save` of several classes as one change of the store: all of them or, should
        anything fail, none; their data files, in the order given."""
        return self.update(models, measure=False).written

    def forget(self, class_path: str, *, measure: bool = False) -> list[str]:
        """Remove a class and the classes nested in it; return their paths (empty if it was not
        there). ``measure``: as :meth:`update` does."""
        parts = split_class_path(class_path)
        if not self.exists() or find_element(self._tree(), parts, create=False) is None:
            return []
        return self.update(forget=class_path, measure=measure).removed

    def update(self, models: dict[str, ClassModel] | None = None, forget: str | None = None, *,
               measure: bool = True, parameters: Parameters | None = None) -> Change:
        """One change of the store, all of it or none: the classes of ``models`` added or their
        models replaced (the classes nested in them kept), the class ``forget`` removed with those
        nested in it, and (``measure``) the recognizer measured on the classes as they will be
        (leave-one-out, the decider, the figures ``classes`` shows; at ``parameters``, by default
        the store's) before anything is written, so the store never holds models beside figures of
        others. An error or an interrupt before the write leaves the store byte for byte as it was;
        Ctrl-C or SIGTERM during the write waits for it to end (then it is raised), so the store
        is wholly the old one or wholly the new one. The version before is kept (a
        ``previous-HASH.xml`` and the files it names) until the next change: :meth:`undo` restores it."""
        items = [(split_class_path(c), m) for c, m in (models or {}).items()]
        removing = split_class_path(forget) if forget is not None else None
        self.directory.mkdir(parents=True, exist_ok=True)
        with folder_lock(self.directory, exclusive=False):
            before = self._bytes()
            plan = self._plan(items, removing)
        recognizer = self._measure(plan, parameters) if measure else None
        with folder_lock(self.directory, exclusive=True):
            if self._bytes() != before:  # another writer landed meanwhile: planned again on its store
                plan = self._plan(items, removing)
                recognizer = self._measure(plan, parameters) if measure else None
            with uninterrupted():
                self._apply(plan, recognizer, parameters)
        return Change([self.directory / name for name in plan.written], plan.replaced, plan.removed, recognizer,
                      base_changed=plan.base_changed)

    def _plan(self, items: list[tuple[list[str], ClassModel]], removing: list[str] | None) -> Plan:
        """The store as it will be: its tree, the data files to write, its models in its order."""
        before = self._bytes()
        tree = self._tree()
        old_models = self._load(tree if before is not None else None)
        tree = etree.ElementTree(etree.fromstring(etree.tostring(tree.getroot())))  # a copy to change
        removed = []
        if removing is not None:
            element = find_element(tree, removing, create=False)
            if element is not None:
                prefix = "/".join(removing)
                removed = [n.path for n in self.flat(tree) if n.path == prefix or n.path.startswith(prefix + "/")]
                element.getparent().remove(element)
        base = set(tree.getroot().get("base", "").split(",")) - {""}
        touched = base & ({parts[0] for parts, _ in items} | ({removing[0]} if removing else set()))
        if touched:  # a class the store started with changes: the store is one model from now on
            for attribute in ("base", "base_fitted"):
                tree.getroot().attrib.pop(attribute, None)
        texts, written, given, replaced = {}, [], {}, {}
        for parts, model in items:
            text = model_text(model)
            name = f"{'__'.join(parts)}-{hashlib.sha256(text.encode('utf-8')).hexdigest()[:10]}.motion"
            texts[name] = text.encode("utf-8")
            written.append(name)
            path = "/".join(parts)
            saved = parse_model(name, text)  # as it will read back: what is measured is what is stored
            saved.parts = model.parts or None
            given[path] = saved
            element = find_element(tree, parts, create=True)
            element.set("cyclic", "true" if model.cyclic else "false")
            element.set("parts", ",".join(class_parts(model)))
            element.set("parts_by", "user" if model.parts else "samples")
            old = element.find("motion_object")
            if old is not None:
                replaced[path] = len(old_models[path].exemplars) if path in old_models else 0
                element.remove(old)
            element.insert(0, etree.Element("motion_object", name=parts[-1], length=str(model.length), path=name))
        warnings = list(self.warnings)
        models = self._load(tree, given)
        self.warnings = warnings + [w for w in self.warnings if w not in warnings]
        return Plan(tree, texts, written, models, replaced, removed, before, list(given), sorted(touched))

    def _measure(self, plan: Plan, parameters: Parameters | None) -> Recognizer | None:
        from ..recognition.recognizer import Recognizer

        fault_point("measuring")
        if not plan.models:
            return None
        parameters = self.parameters() if parameters is None else parameters
        return Recognizer(parameters=parameters).fit(plan.models, shipped_background())

    def _apply(self, plan: Plan, recognizer: Recognizer | None, parameters: Parameters | None) -> None:
        root, created = plan.tree.getroot(), []
        try:
            fault_point("before-data")
            for (name, text), path in zip(plan.texts.items(), plan.written_paths):
                if not (self.directory / name).exists():
                    created += [self.directory / name, cache_path(self.directory / name)]
                write_atomic(self.directory / name, text)
                write_cache(self.directory / name, plan.models[path], text)  # reading it then writes nothing
            fault_point("after-data")
            if plan.before is not None:
                if not (self.directory / f"previous-{hashlib.sha256(plan.before).hexdigest()[:10]}.xml").exists():
                    created.append(self._keep_version(plan.before))
                root.set("previous", self._keep_version(plan.before).name)
            else:
                root.attrib.pop("previous", None)
            if recognizer is None:
                created += self._set_measures(plan.tree, None, {}, None, None, None)
            else:
                created += self._set_measures(plan.tree, recognizer.decider_, recognizer.leave_one_out(),
                                              recognizer.fitted_.arrays(), parameters or recognizer.parameters_,
                                              recognizer.left_out())
            self._commit(plan.tree)
        except BaseException:
            for path in created:
                path.unlink(missing_ok=True)  # nothing refers to it
            raise
        fault_point("after-xml")
        self._cleanup()
        fault_point("after-cleanup")


def default_store() -> Path | None:
    """Where ``recognize`` finds classes without ``--store``: ``./learned``, else the shipped default
    model (:func:`shipped_store`)."""
    return Path(DEFAULT_STORE) if (Path(DEFAULT_STORE) / STORE_FILE).exists() else shipped_store()


def shipped_store() -> Path | None:
    """The default model shipped with the package: installed under
    ``<prefix>/share/mocapclass/learned``, or beside the source checkout (None: neither)."""
    candidates = [Path(sys.prefix) / "share" / "mocapclass" / DEFAULT_STORE, Path(__file__).resolve().parents[3] / DEFAULT_STORE]
    return next((c for c in candidates if (c / STORE_FILE).exists()), None)


BACKGROUND_STORE = Path(__file__).resolve().parent / "background"


@functools.lru_cache(maxsize=None)
def shipped_background() -> Background:
    """The background shipped with the package: ordinary motion of many kinds that is none of the
    usual classes (see data/samples/background/ATTRIBUTION.md), read once per process. Recognizers
    built by the CLI and :class:`mocapclass.Classifier` use it unless given another."""
    if not (BACKGROUND_STORE / STORE_FILE).exists():
        return Background()
    return Background.of([e for m in LearnedStore(BACKGROUND_STORE).load().values() for e in m.exemplars])
