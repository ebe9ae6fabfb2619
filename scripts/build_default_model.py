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

from mocapclass.store.learned import LearnedStore, shipped_background
from mocapclass.library.pipeline import learn_class

ROOT = Path(__file__).resolve().parent.parent
CLASSES = {"walk": True, "run": True, "jump": False}  # class -> cyclic


def sample_files() -> dict[str, list[str]]:
    with open(ROOT / "data" / "samples" / "labels.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return {label: [f"data/samples/{r['file']}" for r in rows if r["class"] == label] for label in CLASSES}


def _clear(folder: Path) -> None:
    """A store folder emptied of a store (its XML, data files and their copies, fitted files, versions)."""
    for pattern in ("learned_data.xml", "*.motion", "*.motion.npz", "fitted-*.npz", "rocket-*.npz", "previous-*.xml"):
        for old in Path(folder).glob(pattern):
            old.unlink()


def main(store_dir: str, background_dir: Path = ROOT / "src" / "mocapclass" / "store" / "background") -> None:
    os.chdir(ROOT)  # exemplar sources are recorded relative to the repository
    background = sorted(f"data/samples/background/{p.name}" for p in (ROOT / "data" / "samples" / "background").glob("*.bvh"))
    model, _ = learn_class("background", background)
    target = Path(background_dir)
    _clear(target)
    LearnedStore(target).update({"background": model}, measure=False)  # a store of one version: nothing to undo
    shipped_background.cache_clear()  # the store is measured against this background
    print(f"background: {len(background)} takes, {sum(len(e.key_poses) for e in model.exemplars)} key poses")
    store = LearnedStore(store_dir)
    _clear(store.directory)
    models = {}
    for label, files in sample_files().items():
        models[label], _ = learn_class(label, files, cyclic=CLASSES[label])
        print(f"{label}: {len(files)} takes, {models[label].length} key poses")
    recognizer = store.update(models).recognizer  # one change, measured: the shipped store keeps no version before
    print(f"leave-one-out: {recognizer.leave_one_out()}, stretches named by {recognizer.decider_}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "learned")
