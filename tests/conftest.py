"""Shared paths and fixtures. Tests on ../shared/data skip, with a reason, when it is absent."""

from __future__ import annotations

import contextlib
import csv
import io
import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "data" / "samples"
SHARED = Path(os.environ.get("MOCAPCLASS_SHARED_DATA", ROOT.parent / "shared" / "data"))
LONG = os.environ.get("MOCAPCLASS_LONG") == "1"  # the long runs (marked ``long``) run too


def pytest_configure(config):
    config.addinivalue_line("markers", "long: a run of half a minute or more; runs with MOCAPCLASS_LONG=1")


def pytest_collection_modifyitems(config, items):
    if LONG:
        return
    skip = pytest.mark.skip(reason="a long run: set MOCAPCLASS_LONG=1 to run it")
    for item in items:
        if "long" in item.keywords:
            item.add_marker(skip)


def sample(name: str) -> Path:
    return SAMPLES / name


def sample_labels() -> list[dict]:
    with open(SAMPLES / "labels.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture
def shared() -> Path:
    if not (SHARED / "labels.csv").exists():
        pytest.skip(f"shared capture set not found at {SHARED} (set MOCAPCLASS_SHARED_DATA)")
    return SHARED


def shared_bvh_files() -> list[Path]:
    return sorted(SHARED.rglob("*.bvh")) if SHARED.exists() else []


def run_process(*args, cwd=None, env=None) -> subprocess.CompletedProcess:
    """Run the installed CLI in a process of its own, as a user would, capturing its output (for
    what only a process shows: the console script, exit statuses, signals, what it imports)."""
    return subprocess.run([sys.executable, "-m", "mocapclass", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=None if env is None else {**os.environ, **env})


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    """Run the CLI's ``main`` in this process (the command as it parses, runs and prints; what it
    prints and its exit status, as :func:`run_process` gives them, in a tenth of the time)."""
    from mocapclass.cli import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            warnings.simplefilter("default")  # as in a process of its own: each warning once, but
            for quiet in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
                warnings.simplefilter("ignore", quiet)  # those Python leaves out unless asked
            try:
                status = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's usage errors and --help
                status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
            for w in caught:  # the warnings Python itself would print (the CLI prints its repairs)
                err.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line))
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["mocapclass", *map(str, args)], status, out.getvalue(), err.getvalue())
