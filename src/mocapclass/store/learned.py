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
import re
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from lxml import etree

from ..errors import MocapFormatError
from ..body.layout import parse_parts
from ..io.files import ensure_dtd, folder_lock, read_valid_xml, sync_folder, write_atomic
from ..recognition.model import Background, ClassModel, class_parts
from .motion_file import cache_path, load_model, model_text
from ..parameters import DEFAULT_STORE, Parameters
from ..recognition.rocket import Rocket

if TYPE_CHECKING:  # imported where used: a store's listing needs no recognizer
    from ..recognition.fitting import SavedFit
    from ..recognition.recognizer import Recognizer

STORE_FILE = "learned_data.xml"
STORE_DTD = "learned_data.dtd"
STORE_FORMAT = "4"
# 3: the rocket classifier alone in its file; 2: before it; 1: before the leave-one-out figures
READABLE_STORES = (STORE_FORMAT, "3", "2", "1")
_CLASS_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_DATA_FILE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*\.motion$")  # a plain name inside the store
_FITTED_FILE = re.compile(r"^(fitted|rocket)-[0-9a-f]+\.npz$")
FAULT_ENV = "MOCAPCLASS_FAULT_AT"  # tests: the step of a save at which the process kills itself


def _fault_point(step: str) -> None:
    """For fault-injection tests: at ``step``, SIGKILL this process (``FAULT_ENV=step``) or pause
    half a second (``FAULT_ENV=step:pause``, to make two writers overlap)."""
    wanted = os.environ.get(FAULT_ENV)
    if wanted == step:
        os.kill(os.getpid(), signal.SIGKILL)
    elif wanted == f"{step}:pause":
        time.sleep(0.5)


def split_class_path(class_path: str) -> list[str]:
    """``walk/step_left`` -> ``["walk", "step_left"]``; names are letters, digits, ``_.-``."""
    parts = class_path.strip("/").split("/")
    bad = [p for p in parts if not _CLASS_NAME.match(p)]
    if bad or not class_path.strip("/"):
        raise ValueError(f"bad class name {class_path!r}: use letters, digits, '_', '-', '.', and '/' to nest")
    return parts


# --- data files -------------------------------------------------------------------------------------


@dataclass
class StoredClass:
    """A class in the store's tree: its path (``walk/step_left``), model data file, and children."""

    path: str
    cyclic: bool
    length: int | None  # key poses of its model, None for a class that only holds others
    data_file: str | None
    children: list["StoredClass"] = field(default_factory=list)
    leave_one_out: tuple[int, int] | None = None  # (samples named right, counted) when each is left out
    parts: tuple[str, ...] | None = None  # the body parts it is about, as saved (None: a store before them)
    parts_by_user: bool = False  # set by learn --parts; else learned from the samples (and again when read)

    @property
    def name(self) -> str:
        return self.path.rsplit("/", 1)[-1]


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

    def classes(self) -> list[StoredClass]:
        """The class tree (validated against the DTD)."""

        def walk(element, prefix: str) -> StoredClass:
            path = f"{prefix}{element.get('name')}"
            model = element.find("motion_object")
            length = model.get("length") if model is not None else None
            if length is not None and not (length.isascii() and length.isdigit()):
                raise MocapFormatError(self.xml_path, model.sourceline, f"class {path}: length {length!r} "
                                                                        "is not a whole number")
            data_file = model.get("path") if model is not None else None
            if data_file is not None and not _DATA_FILE.match(data_file):
                raise MocapFormatError(self.xml_path, model.sourceline, f"class {path}: data file {data_file!r} "
                                       "is not a plain .motion file name in the store folder; refused")
            figures = [element.get(a) for a in ("loo_right", "loo_samples")]
            measured = None
            if all(f is not None and f.isascii() and f.isdigit() for f in figures):
                measured = (int(figures[0]), int(figures[1]))
            parts = None
            if element.get("parts"):
                try:
                    parts = parse_parts(element.get("parts"))
                except ValueError as exc:
                    raise MocapFormatError(self.xml_path, element.sourceline, f"class {path}: {exc}") from None
            return StoredClass(path, element.get("cyclic") == "true", int(length) if length else None,
                               model.get("path") if model is not None else None,
                               [walk(child, path + "/") for child in element.findall("motion_class")], measured, parts,
                               element.get("parts_by") == "user")

        return [walk(element, "") for element in self._tree().getroot().findall("motion_class")]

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
        point it was all measured with (``parameters``; None keeps the store's)."""
        with folder_lock(self.directory, exclusive=True):
            tree = self._tree()
            root = tree.getroot()
            root.set("format", STORE_FORMAT)
            root.set("decider", decider)
            if left_out is not None:
                root.set("left_out", left_out)
            if parameters is not None:
                for old_point in root.findall("parameters"):
                    root.remove(old_point)
                point, values = etree.Element("parameters"), parameters.as_strings()
                for name, _, unit, _ in parameters.items():
                    etree.SubElement(point, "parameter", name=name, value=values[name], unit=unit)
                root.insert(0, point)
            old = [root.attrib.pop(a) for a in ("fitted", "rocket") if a in root.attrib]
            if fitted is not None:
                data = io.BytesIO()
                np.savez(data, **fitted)
                name = f"fitted-{hashlib.sha256(data.getvalue()).hexdigest()[:10]}.npz"
                write_atomic(self.directory / name, data.getvalue())
                root.set("fitted", name)
            for element in root.iter("motion_class"):
                for attribute in ("loo_right", "loo_samples"):
                    element.attrib.pop(attribute, None)
            for path, (right, counted) in figures.items():
                element = self._element(tree, split_class_path(path), create=False)
                if element is not None:
                    element.set("loo_right", str(int(right)))
                    element.set("loo_samples", str(int(counted)))
            self._commit(tree)
            stale = [n for n in old if n != root.get("fitted") and _FITTED_FILE.match(n) and (self.directory / n).exists()]
            for name in stale:
                os.unlink(self.directory / name)
            if stale:
                sync_folder(self.directory)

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
        classifier alone), for :meth:`~mocapclass.recognition.recognizer.Recognizer.fit`; None where
        nothing was saved. A file that does not read is a warning (:attr:`warnings`), and None."""
        from ..recognition.fitting import SavedFit

        if not self.exists():
            return None
        with folder_lock(self.directory, exclusive=False):
            root = self._tree().getroot()
            attribute = "fitted" if root.get("fitted") is not None else "rocket"
            name = root.get(attribute)
            if name is None:
                return None
            path = self.directory / name
            try:
                if not _FITTED_FILE.match(name) or not name.startswith(attribute):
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
        if keep and own and recognizer.remeasured_ and not self.damaged and os.access(self.directory, os.W_OK):
            try:
                self.save_measures(recognizer.decider_, recognizer.leave_one_out(), recognizer.fitted_.arrays(),
                                   left_out=recognizer.left_out())
            except OSError:
                pass  # a store another process holds or one on a read-only disk: measured again next time
        return recognizer

    def flat(self) -> list[StoredClass]:
        out, todo = [], list(reversed(self.classes()))
        while todo:
            node = todo.pop()
            out.append(node)
            todo.extend(reversed(node.children))
        return out

    def load(self) -> dict[str, ClassModel]:
        """Every class whose model reads, by path. An unusable ``learned_data.xml`` raises
        :class:`MocapFormatError`; a damaged data file leaves its class out, named in :attr:`damaged`."""
        models, self.damaged, self.warnings = {}, {}, []
        with folder_lock(self.directory, exclusive=False):
            for node in self.flat():
                if node.data_file is None:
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
        (left by an interrupted write; harmless). Raises :class:`MocapFormatError` when
        ``learned_data.xml`` itself is unusable."""
        self.load()
        classes = [(node.path, str(self.damaged[node.path]) if node.path in self.damaged else None)
                   for node in self.flat()]
        referenced = {node.data_file for node in self.flat()}
        unused = [f.name for f in sorted(self.directory.glob("*.motion")) if f.name not in referenced]
        return classes, unused

    def _element(self, tree, parts: list[str], create: bool):
        parent = tree.getroot()
        for part in parts:
            found = next((c for c in parent.findall("motion_class") if c.get("name") == part), None)
            if found is None:
                if not create:
                    return None
                found = etree.SubElement(parent, "motion_class", name=part)
            parent = found
        return parent

    def _commit(self, tree) -> None:
        ensure_dtd(self.directory, STORE_DTD)
        etree.indent(tree, space="  ")
        write_atomic(self.xml_path, etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True,
                                                   doctype=f'<!DOCTYPE learned_data SYSTEM "{STORE_DTD}">'))

    def save(self, class_path: str, model: ClassModel) -> Path:
        """Add the class, or replace its model; other classes, nested ones included, stay as they were."""
        return self.save_all({class_path: model})[0]

    def save_all(self, models: dict[str, ClassModel]) -> list[Path]:
        """:meth:`save` of several classes as one change of the store: all of them or, should
        anything fail, none (``learn --labels``); their data files, in the order given."""
        items = [(split_class_path(c), m) for c, m in models.items()]
        self.directory.mkdir(parents=True, exist_ok=True)
        with folder_lock(self.directory, exclusive=True):
            return self._save(items)

    def _save(self, items: list[tuple[list[str], ClassModel]]) -> list[Path]:
        tree = self._tree()
        written, created = [], []
        try:
            _fault_point("before-data")
            for parts, model in items:
                text = model_text(model).encode("utf-8")
                data_path = self.directory / f"{'__'.join(parts)}-{hashlib.sha256(text).hexdigest()[:10]}.motion"
                if not data_path.exists():
                    created.append(data_path)
                write_atomic(data_path, text)
                written.append(data_path)
            _fault_point("after-data")
            replaced = []
            for (parts, model), data_path in zip(items, written):
                element = self._element(tree, parts, create=True)
                element.set("cyclic", "true" if model.cyclic else "false")
                element.set("parts", ",".join(class_parts(model)))
                element.set("parts_by", "user" if model.parts else "samples")
                old = element.find("motion_object")
                if old is not None:
                    replaced.append(old.get("path"))
                    element.remove(old)
                element.insert(0, etree.Element("motion_object", name=parts[-1], length=str(model.length),
                                                path=data_path.name))
            self._commit(tree)
        except BaseException:
            for data_path in created:
                data_path.unlink(missing_ok=True)  # nothing refers to it
            raise
        _fault_point("after-xml")
        kept = {p.name for p in written}
        stale = [name for name in replaced if name and name not in kept and (self.directory / name).exists()]
        for name in stale:
            os.unlink(self.directory / name)
            cache_path(self.directory / name).unlink(missing_ok=True)
        if stale:
            sync_folder(self.directory)
        _fault_point("after-cleanup")
        return written

    def forget(self, class_path: str) -> list[str]:
        """Remove a class and the classes nested in it; return their paths (empty if it was not there)."""
        parts = split_class_path(class_path)
        if not self.exists():
            return []
        with folder_lock(self.directory, exclusive=True):
            return self._forget(parts)

    def _forget(self, parts: list[str]) -> list[str]:
        tree = self._tree()
        element = self._element(tree, parts, create=False)
        if element is None:
            return []
        files = [m.get("path") for m in element.iter("motion_object")]
        prefix = "/".join(parts)
        names = [n.path for n in self.flat() if n.path == prefix or n.path.startswith(prefix + "/")]
        element.getparent().remove(element)
        self._commit(tree)
        for name in files:
            if (self.directory / name).exists():
                os.unlink(self.directory / name)
            cache_path(self.directory / name).unlink(missing_ok=True)
        return names


def default_store() -> Path | None:
    """Where ``recognize`` finds classes without ``--store``: ``./learned``, else the shipped default
    model (installed under ``<prefix>/share/mocapclass/learned``, or beside the source checkout)."""
    candidates = [Path(DEFAULT_STORE), Path(sys.prefix) / "share" / "mocapclass" / DEFAULT_STORE,
                  Path(__file__).resolve().parents[3] / DEFAULT_STORE]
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
