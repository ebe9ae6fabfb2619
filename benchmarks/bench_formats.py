"""The shipped model on the shared walk and run takes as other pipelines would hold them, beside
the same takes as BVH.

Usage: python benchmarks/bench_formats.py [--data DIR]

Every shared walk/run BVH take is written three ways, then recognized with the shipped default
model through the CLI (``recognize --json``, best class): as a Mixamo-style GLB (resampled to
24 fps, bones named ``mixamorig:``, under an armature turned 90 degrees and scaled 0.01: what
Blender exports; ``tests/test_gltf.py``'s ``blender_style``), as USD (``.usdc``), and as a Plug-in
Gait C3D trial at 100 Hz in a Z-up lab (its joints placed as the set's markers sit on the skin;
``tests/test_c3d.py``). Printed per class and format: takes named right, and the answers that
differ from the BVH's; then the shared takes of motions done standing (Bandai-Namco's gestures,
punches and kicks, CMU's boxing, dancing, wiping, ...: none of walk, run or jump) and the share of
them with no best class, as the shipped model should answer.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from test_c3d import plug_in_gait_markers, write_c3d  # noqa: E402
from test_gltf import blender_style  # noqa: E402
from mocapclass.io.formats import convert, load_scene, write_gltf  # noqa: E402
from mocapclass.io.reading import Reading  # noqa: E402

STANDING = {"bow", "box", "bye", "byebye", "call", "dance", "dance-short", "guide", "kick", "punch", "respond",
            "slash", "swim", "wipe"}


def best_classes(paths: list[Path]) -> list[str | None]:
    result = subprocess.run([sys.executable, "-m", "mocapclass", "recognize", "--json", *map(str, paths)],
                            capture_output=True, text=True)
    answers = [json.loads(line) for line in result.stdout.splitlines()]
    return [(a.get("best") or {}).get("class") for a in answers]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    args = parser.parse_args()
    with open(args.data / "labels.csv", newline="") as f:
        every = [r for r in csv.DictReader(f) if r["file"].endswith(".bvh")]
    rows = [r for r in every if r["class"] in ("walk", "run")]
    standing = [r for r in every if r["class"] in STANDING]
    truth = [r["class"] for r in rows]
    answers = formats(args.data, rows)
    print(f"{'format':12s} " + "  ".join(f"{c} right" for c in ("walk", "run")) + "  differ from BVH")
    for kind, said in answers.items():
        right = {c: sum(s == t == c for s, t in zip(said, truth)) for c in ("walk", "run")}
        totals = {c: truth.count(c) for c in ("walk", "run")}
        differ = sum(s != b for s, b in zip(said, answers["bvh"]))
        print(f"{kind:12s} " + "  ".join(f"{right[c]:>4d}/{totals[c]:<4d}" for c in ("walk", "run")) + f"  {differ}")
    answers = formats(args.data, standing)
    print(f"\n{len(standing)} takes of motions done standing ({', '.join(sorted(STANDING))})")
    for kind, said in answers.items():
        differ = sum(s != b for s, b in zip(said, answers["bvh"]))
        print(f"{kind:12s} no best class {sum(s is None for s in said)}/{len(said)} "
              f"({sum(s is None for s in said) / len(said):.3f}), differ from BVH {differ}")


def formats(data: Path, rows: list[dict]) -> dict[str, list[str | None]]:
    """The shipped model's best class of each take as BVH and written in the other formats."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        made = {"bvh": [], "glb 24 fps": [], "usdc": [], "c3d 100 Hz": []}
        for r in rows:
            source, stem = data / r["file"], Path(r["file"]).stem
            made["bvh"].append(source)
            convert(source, out / f"{stem}.plain.glb")
            write_gltf(load_scene(out / f"{stem}.plain.glb", Reading(fps=24)), out / f"{stem}.24.glb")
            blender_style(out / f"{stem}.24.glb", out / f"{stem}.glb")
            made["glb 24 fps"].append(out / f"{stem}.glb")
            convert(source, out / f"{stem}.usdc")
            made["usdc"].append(out / f"{stem}.usdc")
            _, markers = plug_in_gait_markers(source, skin=True)
            write_c3d({n: np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1) for n, v in markers.items()},
                      out / f"{stem}.c3d")
            made["c3d 100 Hz"].append(out / f"{stem}.c3d")
        return {kind: best_classes(paths) for kind, paths in made.items()}


if __name__ == "__main__":
    main()
