"""The learned store's class tree as ``learned_data.xml`` holds it: its names and formats, each
class as read (:class:`StoredClass`), and what one change of the store plans and did."""

from __future__ import annotations

import os
import re
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from lxml import etree

from ..body.layout import parse_parts
from ..errors import MocapFormatError
from ..parameters import Parameters
from ..recognition.model import ClassModel

if TYPE_CHECKING:
    from ..recognition.recognizer import Recognizer

STORE_FILE = "learned_data.xml"
STORE_DTD = "learned_data.dtd"
STORE_FORMAT = "5"
# 4: no version kept before the last change; 3: the rocket classifier alone in its file; 2: before it; 1: before the leave-one-out figures
READABLE_STORES = (STORE_FORMAT, "4", "3", "2", "1")
CLASS_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
DATA_FILE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*\.motion$")  # a plain name inside the store
FITTED_FILE = re.compile(r"^(fitted|rocket)-[0-9a-f]+\.npz$")
PREVIOUS_FILE = re.compile(r"^previous-[0-9a-f]+\.xml$")  # the version before the last change
FAULT_ENV = "MOCAPCLASS_FAULT_AT"  # tests: the step of a save at which the process kills itself


def fault_point(step: str) -> None:
    """For fault-injection tests: at ``step``, SIGKILL this process (``FAULT_ENV=step``) or pause
    half a second, saying so on stderr (``FAULT_ENV=step:pause``: two writers overlap, an
    interrupt comes at that step)."""
    wanted = os.environ.get(FAULT_ENV)
    if wanted == step:
        os.kill(os.getpid(), signal.SIGKILL)
    elif wanted == f"{step}:pause":
        print(f"mocapclass: fault point {step}: pausing", file=sys.stderr, flush=True)
        time.sleep(0.5)


def split_class_path(class_path: str) -> list[str]:
    """``walk/step_left`` -> ``["walk", "step_left"]``; names are letters, digits, ``_.-``."""
    parts = class_path.strip("/").split("/")
    bad = [p for p in parts if not CLASS_NAME.match(p)]
    if bad or not class_path.strip("/"):
        raise ValueError(f"bad class name {class_path!r}: use letters, digits, '_', '-', '.', and '/' to nest")
    return parts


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



def read_classes(tree: etree._ElementTree, xml_path: Path) -> list[StoredClass]:
    """The classes of a store's tree (``xml_path``: the file it was read from, for errors)."""

    def walk(element, prefix: str) -> StoredClass:
        path = f"{prefix}{element.get('name')}"
        model = element.find("motion_object")
        length = model.get("length") if model is not None else None
        if length is not None and not (length.isascii() and length.isdigit()):
            raise MocapFormatError(xml_path, model.sourceline, f"class {path}: length {length!r} "
                                                                    "is not a whole number")
        data_file = model.get("path") if model is not None else None
        if data_file is not None and not DATA_FILE.match(data_file):
            raise MocapFormatError(xml_path, model.sourceline, f"class {path}: data file {data_file!r} "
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
                raise MocapFormatError(xml_path, element.sourceline, f"class {path}: {exc}") from None
        return StoredClass(path, element.get("cyclic") == "true", int(length) if length else None,
                           model.get("path") if model is not None else None,
                           [walk(child, path + "/") for child in element.findall("motion_class")], measured, parts,
                           element.get("parts_by") == "user")


    return [walk(element, "") for element in tree.getroot().findall("motion_class")]


def flatten(classes: list[StoredClass]) -> list[StoredClass]:
    """Every class of the tree, parents before the classes nested in them."""
    out, todo = [], list(reversed(classes))
    while todo:
        node = todo.pop()
        out.append(node)
        todo.extend(reversed(node.children))
    return out


def find_element(tree, parts: list[str], create: bool):
    """The class element at ``parts`` (created, with its parents, where ``create``), else None."""
    parent = tree.getroot()
    for part in parts:
        found = next((c for c in parent.findall("motion_class") if c.get("name") == part), None)
        if found is None:
            if not create:
                return None
            found = etree.SubElement(parent, "motion_class", name=part)
        parent = found
    return parent



def set_measures(tree, decider: str | None, figures: dict[str, tuple[int, int]], fitted: str | None,
                 parameters: Parameters | None, left_out: str | None) -> None:
    """Put what leave-one-out measured into ``tree``: the decider chosen (None: nothing measured,
    the old measures removed), each class's (samples named right, counted) (others' removed),
    what it left out at once (None keeps the tree's), the fitted file's name and the operating
    point (None keeps the tree's)."""
    root = tree.getroot()
    root.set("format", STORE_FORMAT)
    if decider is None:
        for attribute in ("decider", "left_out"):
            root.attrib.pop(attribute, None)
    else:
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
    for attribute in ("fitted", "rocket"):
        root.attrib.pop(attribute, None)
    if fitted is not None:
        root.set("fitted", fitted)
    for element in root.iter("motion_class"):
        for attribute in ("loo_right", "loo_samples"):
            element.attrib.pop(attribute, None)
    for path, (right, counted) in figures.items():
        element = find_element(tree, split_class_path(path), create=False)
        if element is not None:
            element.set("loo_right", str(int(right)))
            element.set("loo_samples", str(int(counted)))


@dataclass
class Plan:
    tree: etree._ElementTree
    texts: dict[str, bytes]  # data file name -> its text
    written: list[str]  # the data files of the classes given, in their order
    models: dict[str, ClassModel]  # the store's models as they will be, in its order
    replaced: dict[str, int]  # class path -> samples its model had
    removed: list[str]
    before: bytes | None  # learned_data.xml as it was
    written_paths: list[str] = field(default_factory=list)  # the class paths of ``texts``, in its order
    base_changed: list[str] = field(default_factory=list)  # classes the store started with that change


@dataclass
class Change:
    """What one change of a store did."""

    written: list[Path]  # the data files of the classes given, in their order
    replaced: dict[str, int]  # classes whose model was replaced -> samples the model had
    removed: list[str]  # classes removed
    recognizer: Recognizer | None = None  # measured on the store as saved (None: not measured, or no class)
    added: list[str] = field(default_factory=list)  # classes an undo brought back
    base_changed: list[str] = field(default_factory=list)  # classes the store started with, changed: one model now
