"""A learned store's versions: the one before each change, kept for undo, and the files each
version names; a store started as a copy of another (the shipped model). Functions of a
:class:`~mocapclass.store.learned.LearnedStore`, which offers them as its methods."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from ..errors import MocapFormatError
from ..io.files import folder_lock, read_valid_xml, sync_folder, uninterrupted, write_atomic
from .motion_file import cache_path
from .tree import DATA_FILE, FITTED_FILE, PREVIOUS_FILE, STORE_DTD, Change


def start_from(store, source) -> list[str]:
    """Make ``store`` (new) a copy of the store ``source`` (the shipped model), whose classes it
    starts with: classes added later are found beside them, and where none is, they answer as
    they did (:meth:`~mocapclass.store.learned.LearnedStore.base`). Returns the classes."""
    if store.exists():
        raise FileExistsError(f"{store.xml_path}: a store is there already; kept")
    tree = source._tree()
    classes = [node.path for node in source.flat()]
    store.directory.mkdir(parents=True, exist_ok=True)
    root = tree.getroot()
    for name in sorted(files_of(root, ("fitted", "rocket"))):
        shutil.copyfile(source.directory / name, store.directory / name)
        if name.endswith(".motion") and cache_path(source.directory / name).exists():
            shutil.copyfile(cache_path(source.directory / name), cache_path(store.directory / name))
    root.attrib.pop("previous", None)
    if root.get("fitted"):
        root.set("base", ",".join(node.path for node in source.classes()))
        root.set("base_fitted", root.get("fitted"))
    with folder_lock(store.directory, exclusive=True):
        store._commit(tree)  # last: the store is there once it is whole
    return classes


def referenced(store) -> set[str]:
    """The files this version and the one before it (kept for :meth:`undo`) name."""
    names = set()
    for tree, own in ((store._tree(), ("fitted", "rocket", "previous", "base_fitted")),
                      (previous_tree(store), ("fitted", "rocket", "base_fitted"))):
        if tree is not None:
            names |= files_of(tree.getroot(), own)
    return names


def files_of(root, attributes: tuple[str, ...]) -> set[str]:
    """The files a version's tree names: its classes' data files and those of its ``attributes``."""
    return {m.get("path") for m in root.iter("motion_object")} | {root.get(a) for a in attributes if root.get(a)}


def previous_tree(store):
    name = store.previous()
    if name is None:
        return None
    try:
        return read_valid_xml(store.directory / name, STORE_DTD)
    except MocapFormatError:
        return None  # damaged from outside: nothing to undo to, and nothing of it kept


def cleanup(store) -> None:
    """Delete the files neither this version nor the one before it names (data files and their
    binary copies, fitted files, older versions)."""
    named = referenced(store)
    stale = [f for pattern in ("*.motion", "fitted-*.npz", "rocket-*.npz", "previous-*.xml")
             for f in store.directory.glob(pattern) if f.name not in named
             and (DATA_FILE.match(f.name) or FITTED_FILE.match(f.name) or PREVIOUS_FILE.match(f.name))]
    for path in stale:
        path.unlink(missing_ok=True)
        if path.suffix == ".motion":
            cache_path(path).unlink(missing_ok=True)
    if stale:
        sync_folder(store.directory)


def undo(store) -> Change:
    """Restore the version before the last change (learn, forget, undo): the version undone
    becomes the one before, so a second undo restores it. Raises ValueError where there is none."""
    if not store.exists():
        raise ValueError(f"no store at {store.directory}/")
    with folder_lock(store.directory, exclusive=True):
        current, name = store._bytes(), store.previous()
        tree = previous_tree(store) if name else None
        if tree is None:
            raise ValueError(f"{store.xml_path}: no version before this one is kept (nothing to undo)")
        old = {n.path: n for n in store.flat()}
        new = {n.path: n for n in store.flat(tree)}
        with uninterrupted():
            kept = keep_version(store, current)
            tree.getroot().set("previous", kept.name)
            try:
                store._commit(tree)
            except BaseException:
                kept.unlink(missing_ok=True)
                raise
            cleanup(store)
    changed = {p: 0 for p in new if p in old and old[p].data_file != new[p].data_file}
    return Change([], changed, sorted(set(old) - set(new)), None, added=sorted(set(new) - set(old)))


def keep_version(store, data: bytes) -> Path:
    path = store.directory / f"previous-{hashlib.sha256(data).hexdigest()[:10]}.xml"
    if not path.exists():
        write_atomic(path, data)
    return path
