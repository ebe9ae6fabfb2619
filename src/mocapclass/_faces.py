"""Lazy faces: a package names what it offers, and each name is imported where it is first used
(PEP 562), so that importing a package (or ``mocapclass --help``) does not pay for the modules
behind names it does not use."""

from __future__ import annotations

import importlib


def face(package: str, where: dict[str, str]):
    """``__getattr__``, ``__dir__`` and ``__all__`` for ``package``, whose names live in the modules
    ``where`` gives (name -> module relative to the package, "module:attribute" for a renamed one)."""

    def __getattr__(name: str):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, _, attribute = where[name].partition(":")
        value = getattr(importlib.import_module(f".{module}", package), attribute or name)
        globals_of(package)[name] = value
        return value

    def __dir__():
        return sorted([*globals_of(package), *where])

    return __getattr__, __dir__, sorted(where)


def globals_of(package: str) -> dict:
    return vars(importlib.import_module(package))
