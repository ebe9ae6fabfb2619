"""File handling every stage shares: atomic writes, locks, and safe, validated XML reading."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import tempfile
from importlib import resources
from pathlib import Path

from lxml import etree

try:
    import fcntl
except ImportError:  # not POSIX: writers are not serialised
    fcntl = None

from ..errors import MocapFormatError

# No entity expansion, no network, no DTD loading from the file itself: validation uses our own DTDs.
_PARSER_OPTIONS = dict(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                       remove_comments=True)


_UMASK = os.umask(0)
os.umask(_UMASK)
FILE_MODE = 0o666 & ~_UMASK  # the mode open() gives a new file under this process's umask


def packaged_text(name: str) -> str:
    """A file shipped inside the package (e.g. a DTD)."""
    return resources.files("mocapclass").joinpath(name).read_text(encoding="utf-8")


def write_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write via a temporary file and rename, so a failure never leaves a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, FILE_MODE)  # mkstemp makes 0600; give the file the mode open() would
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    sync_folder(path.parent)


@contextlib.contextmanager
def uninterrupted():
    """Hold Ctrl-C (SIGINT) and SIGTERM back for the ``with`` block, then deliver them: a write of
    several files that must land together ends as a whole or, interrupted before it, not at all.
    Outside the main thread (where signals cannot be handled) it holds nothing back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    originals = {number: signal.signal(number, lambda n, frame: held.append(n))
                 for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in originals.items():
            signal.signal(number, handler)
        for number in dict.fromkeys(held):
            signal.raise_signal(number)


def sync_folder(folder: str | os.PathLike) -> None:
    """Flush a folder's entries (renames, deletions) to disk, where the system allows it."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike, exclusive: bool):
    """Hold ``folder/.lock`` (exclusive for writers, shared for readers) for the ``with`` block.

    Writers of one store serialise on it; readers wait for a write in progress. A folder nobody can
    write to (a shipped, read-only store) cannot change, so readers go on without the lock there.
    """
    path = Path(folder) / ".lock"
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, FILE_MODE)
    except OSError:
        if exclusive:
            raise
        yield
        return
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        yield
    finally:
        os.close(fd)  # releases the lock


def ensure_dtd(folder: str | os.PathLike, name: str) -> None:
    """Put the packaged DTD ``name`` into ``folder`` unless an identical copy is there."""
    target = Path(folder) / name
    data = packaged_text(name).encode("utf-8")
    if not target.exists() or target.read_bytes() != data:
        write_atomic(target, data)


def read_safe_xml(path: str | os.PathLike, dtd_name: str | None = None) -> etree._ElementTree:
    """Parse an XML file safely (no entities, no network, no DTD of its own); errors name file and line."""
    path = os.fspath(path)
    try:
        tree = etree.parse(path, etree.XMLParser(**_PARSER_OPTIONS))
    except etree.XMLSyntaxError as exc:
        raise MocapFormatError(path, exc.lineno or None, f"not well-formed XML: {exc.msg}") from None
    except OSError as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc}") from None
    internal = tree.docinfo.internalDTD
    if internal is not None and (list(internal.entities()) or list(internal.elements())):
        raise MocapFormatError(path, 1, "declares its own DTD or entities; refused"
                                        + (f" (only {dtd_name} is used)" if dtd_name else ""))
    return tree


def read_valid_xml(path: str | os.PathLike, dtd_name: str) -> etree._ElementTree:
    """Parse an XML file safely and validate it against a packaged DTD; errors name file and line."""
    path = os.fspath(path)
    tree = read_safe_xml(path, dtd_name)
    docinfo = tree.docinfo
    if docinfo.system_url is not None and docinfo.system_url != dtd_name:
        raise MocapFormatError(path, 1, f"refers to the DTD {docinfo.system_url[:80]!r}; refused "
                                        f"(only {dtd_name} is used)")
    with resources.files("mocapclass").joinpath(dtd_name).open("rb") as f:
        dtd = etree.DTD(f)
    if not dtd.validate(tree):
        errors = dtd.error_log.filter_from_errors()
        error = errors[0] if errors else None
        message = error.message if error else "invalid"
        raise MocapFormatError(path, error.line if error else None,
                               f"does not match {dtd_name}: {message[:160]}{'...' if len(message) > 160 else ''}")
    return tree
