"""Shared paths and fixtures. Tests on ../shared/data skip, with a reason, when it is absent."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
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


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    """Run the installed CLI as a user would, capturing its output."""
    return subprocess.run([sys.executable, "-m", "mocapclass", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)
