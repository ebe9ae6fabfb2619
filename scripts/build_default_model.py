"""Rebuild the shipped default model, ./learned: walk (cyclic), run (cyclic) and jump from data/samples,
and the shipped background, src/mocapclass/store/background: the takes of data/samples/background.

Usage (from the repository root): python scripts/build_default_model.py [STORE]
The same as ``mocapclass learn walk --cyclic data/samples/<walk takes>`` and so on, per class (the
background as one class, ``background``, whose exemplars recognition uses as negative evidence).
"""

from __future__ import annotations

import csv
import os
import sys
from pathlib import Path

from mocapclass.api import measure_store
from mocapclass.store.learned import LearnedStore, shipped_background
from mocapclass.library.pipeline import learn_class

ROOT = Path(__file__).resolve().parent.parent
CLASSES = {"walk": True, "run": True, "jump": False}  # class -> cyclic


def sample_files() -> dict[str, list[str]]:
    with open(ROOT / "data" / "samples" / "labels.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return {label: [f"data/samples/{r['file']}" for r in rows if r["class"] == label] for label in CLASSES}


def main(store_dir: str, background_dir: Path = ROOT / "src" / "mocapclass" / "store" / "background") -> None:
    os.chdir(ROOT)  # exemplar sources are recorded relative to the repository
    background = sorted(f"data/samples/background/{p.name}" for p in (ROOT / "data" / "samples" / "background").glob("*.bvh"))
    model, _ = learn_class("background", background)
    target = Path(background_dir)
    for old in target.glob("*.motion"):
        old.unlink()
    LearnedStore(target).save("background", model)
    shipped_background.cache_clear()  # the store is measured against this background
    print(f"background: {len(background)} takes, {sum(len(e.key_poses) for e in model.exemplars)} key poses")
    store = LearnedStore(store_dir)
    for label, files in sample_files().items():
        model, _ = learn_class(label, files, cyclic=CLASSES[label])
        store.save(label, model)
        print(f"{label}: {len(files)} takes, {model.length} key poses")
    recognizer = measure_store(store)
    print(f"leave-one-out: {recognizer.leave_one_out()}, stretches named by {recognizer.decider_}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "learned")
