"""What an everyday command costs as a whole process, beside starting Python and importing numpy.

Usage: python benchmarks/bench_startup.py [--runs N] [--take FILE]

Each command runs as a fresh process of the installed ``mocapclass`` console script (the one
beside this Python), as a shell loop over a capture folder runs it: ``--help``, ``info``,
``classes``, ``recognize`` and ``recognize --json`` of a short sample take with the default model,
and ``learn`` of three short sample takes into a new store. One warm-up round, then ``--runs``
rounds, the commands interleaved with ``python -c "import numpy"`` so that a busy machine slows
both alike. The processes may write Python's bytecode cache (``PYTHONDONTWRITEBYTECODE`` is
dropped from their environment: an installed package has its bytecode compiled, and without it
every process compiles our 34 modules again, 0.075 s). Printed per command: min, median and max wall time, the median's ratio to the numpy
import's median (the issue's targets beside), and the peak resident memory of the process.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "data" / "samples"
LEARN_TAKES = ("m21_walk.bvh", "m21_female-walk.bvh", "snu_wd2_WalkForwardNormal00.bvh")
ENVIRONMENT = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
TARGETS = {"--help": 2.0, "info": 3.0, "classes": 3.0, "recognize": 4.0, "recognize --json": 4.0, "learn": 6.0}


def script() -> list[str]:
    found = Path(sys.executable).parent / "mocapclass"
    return [str(found)] if found.exists() else [sys.executable, "-m", "mocapclass"]


def timed(argv: list[str], cwd: Path) -> tuple[float, float]:
    """Wall seconds and peak resident MB of one process."""
    start = time.perf_counter()
    process = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENVIRONMENT)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    error = process.stderr.read().decode()
    process.stderr.close()
    if process.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({process.returncode}): {error.strip()}")
    return wall, usage.ru_maxrss / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--take", default=str(SAMPLES / "xia_neutral_01_000.bvh"))
    args = parser.parse_args()
    mocapclass = script()
    work = Path(tempfile.mkdtemp(prefix="bench_startup_"))  # no ./learned here: the default model is used
    learn_files = [str(SAMPLES / name) for name in LEARN_TAKES]
    commands = {
        "import numpy": [sys.executable, "-c", "import numpy"],
        "--help": [*mocapclass, "--help"],
        "info": [*mocapclass, "info", args.take],
        "classes": [*mocapclass, "classes"],
        "recognize": [*mocapclass, "recognize", args.take],
        "recognize --json": [*mocapclass, "recognize", args.take, "--json"],
        "learn": None,  # a new store each run
    }
    times: dict[str, list[float]] = {name: [] for name in commands}
    memory: dict[str, float] = {name: 0.0 for name in commands}
    try:
        for round_ in range(args.runs + 1):
            for name, argv in commands.items():
                if argv is None:
                    store = work / f"store{round_}"
                    argv = [*mocapclass, "learn", "walk", *learn_files, "--store", str(store)]
                wall, peak = timed(argv, work)
                if round_:  # the first round warms the file cache and compiled-code caches
                    times[name].append(wall)
                    memory[name] = max(memory[name], peak)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    base = statistics.median(times["import numpy"])
    print(f"{'command':<18} {'min':>7} {'median':>7} {'max':>7} {'ratio':>6} {'target':>6} {'peak MB':>8}")
    for name, values in times.items():
        median = statistics.median(values)
        target = f"{TARGETS[name]:.1f}" if name in TARGETS else "-"
        print(f"{name:<18} {min(values):7.3f} {median:7.3f} {max(values):7.3f} {median / base:6.2f} {target:>6} "
              f"{memory[name]:8.1f}")
    print(f"({args.runs} runs after a warm-up; ratio: median over the numpy import's median, same run)")


if __name__ == "__main__":
    main()
