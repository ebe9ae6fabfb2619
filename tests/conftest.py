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
