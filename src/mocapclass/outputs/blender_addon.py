"""The Blender add-on as Blender installs it (Preferences > Add-ons > Install): a zip holding one
folder, ``mocapclass_blender/``, its ``__init__.py`` with ``bl_info``, ``register`` and
``unregister``. The add-on's own code (``outputs/blender/mocapclass_blender``) runs inside Blender
and imports nothing of mocapclass: it runs the ``mocapclass`` command."""

from __future__ import annotations

import io
import os
import sys
import zipfile
from importlib import resources
from pathlib import Path

from ..io.files import write_atomic

ADDON = "mocapclass_blender"


def addon_files() -> dict[str, bytes]:
    """The add-on's files by their path in the zip."""
    folder = resources.files("mocapclass").joinpath("outputs", "blender", ADDON)
    return {f"{ADDON}/{entry.name}": entry.read_bytes() for entry in folder.iterdir()
            if entry.name.endswith(".py")}


def installed_file() -> bytes:
    """``installed.py``: the command of this mocapclass (this Python, ``-m mocapclass``), which the
    add-on runs where no ``mocapclass`` is on Blender's PATH and its preferences give none."""
    return (f"# written by 'mocapclass blender-addon': the command of the mocapclass that wrote this add-on\n"
            f"COMMAND = {[sys.executable, '-m', 'mocapclass']!r}\n").encode("utf-8")


def write_addon(target: str | os.PathLike) -> Path:
    """Write the add-on's zip at ``target`` (complete or not at all); returns its path."""
    target = Path(target)
    buffer = io.BytesIO()
    files = {**addon_files(), f"{ADDON}/installed.py": installed_file()}
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in sorted(files.items()):
            archive.writestr(name, data)
    write_atomic(target, buffer.getvalue())
    return target
