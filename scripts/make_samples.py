"""Rebuild data/samples/ from ../shared/data: copy whole takes, cut labelled clips out of long ones.

Usage: python scripts/make_samples.py [SHARED_DATA_DIR]   (default: ../shared/data)
Writes the takes, labels.csv (file,class,detail,source,license,origin,frames) and ATTRIBUTION.md.
"""

from __future__ import annotations

import csv
import shutil
import sys
from pathlib import Path

from mocapclass.io.formats import load_scene, read_bvh, write_bvh
from mocapclass.body.scene import Motion, Scene

# (origin relative to the shared data folder, class, frame range to cut [start, stop) or None = whole take)
SAMPLES = [
    ("bandai1/dataset-1_walk_normal_001.bvh", "walk", None),
    ("cmu/m21_walk.bvh", "walk", None),
    ("cmu/m21_female-walk.bvh", "walk", None),
    ("cmu/xia_neutral_01_000.bvh", "walk", None),
    ("extra/snu_wd2_WalkForwardNormal00.bvh", "walk", None),
    ("extra/snu_wd2_WalkForwardFast00.bvh", "walk", None),
    ("bandai1/dataset-1_run_active_001.bvh", "run", None),
    ("bandai1/dataset-1_run_masculinity_001.bvh", "run", None),
    ("cmu/xia_angry_13_000.bvh", "run", None),
    ("cmu/xia_old_13_000.bvh", "run", None),
    ("extra/snu_wd2_1foot_contact_run.bvh", "run", None),
    ("extra/snu_wd2_1foot_contact_run2.bvh", "run", None),
    ("cmu/m21_jump-across.bvh", "jump", None),
    ("cmu/xia_neutral_16_000.bvh", "jump", None),
    ("extra/snu_wd2_long_broad_jump.bvh", "jump", None),
    ("extra/snu_wd2_short_broad_jump.bvh", "jump", None),
    # CMU 01_01 holds ten forward jumps between turns; each cut is crouch, flight and landing.
    ("cmu/cmu_01_01_forward_jumps_turn_around.bvh", "jump", (160, 320)),
    ("cmu/cmu_01_01_forward_jumps_turn_around.bvh", "jump", (720, 880)),
]
# binary FBX takes for the FBX reader's tests, copied into fbx/ (not in labels.csv: the default
# model is learned from the BVH samples above)
FBX_SAMPLES = ["fbx/cmu_09_11.fbx"]
# Bandai-Namco takes for the tests of composite motions, copied into gestures/ (not in labels.csv:
# the default model is walk, run and jump): two gestures of one style to learn, and a walk and the
# same gestures of another style to layer (tests/layering.py) into walking while gesturing
GESTURE_SAMPLES = ["bandai1/dataset-1_bye_normal_001.bvh", "bandai1/dataset-1_guide_normal_001.bvh",
                   "bandai1/dataset-1_walk_angry_001.bvh", "bandai1/dataset-1_bye_angry_001.bvh",
                   "bandai1/dataset-1_guide_angry_001.bvh"]
# The background shipped with the package (src/mocapclass/background, built by
# scripts/build_default_model.py): ordinary motion that is none of walk, run or jump, CMU-licensed
# (free for commercial use), so that a store of few or alike classes still has negative evidence.
# Kick is left out because it is an unknown class of the open-set benchmarks; hops and jumping jacks
# because they are classes a store of everyday actions learns (a learned hop lost to the background's:
# the benchmarks' performer row 0.689 -> 0.733 on the report half without them, docs/decisions.md).
BACKGROUND = ["cmu/m21_box-1.bvh", "cmu/m21_box-2.bvh", "cmu/m21_box-3.bvh",
              "cmu/m21_dance.bvh", "cmu/m21_swim.bvh", "cmu/m21_wipe.bvh",
              "fbx/cmu_49_08.fbx", "fbx/cmu_55_01.fbx"]
BACKGROUND_S = 15.0  # each is cut to its first 15 s and thinned to 30 fps or less (features are
BACKGROUND_HZ = 30.0  # computed at 30 Hz anyway), written as BVH, to keep the samples small


def write_labels(out: Path, rows: list[dict]) -> None:
    with open(out / "labels.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def table(rows: list[dict]) -> list[str]:
    """The attribution table's lines."""
    return ["| file | class | detail | source | licence | taken from | frames |", "|---|---|---|---|---|---|---|"] + [
        f"| {r['file']} | {r['class']} | {r['detail']} | {r['source']} | {r['license']} | `{r['origin']}` | {r['frames']} |"
        for r in rows]


def main(shared: Path, out: Path) -> None:
    with open(shared / "labels.csv", newline="", encoding="utf-8") as f:
        shared_labels = {row["file"]: row for row in csv.DictReader(f)}
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for origin, label, frames in SAMPLES:
        meta = shared_labels[origin]
        source = shared / origin
        if frames is None:
            name = source.name
            shutil.copyfile(source, out / name)
            frame_text = "all"
        else:
            start, stop = frames
            name = f"{source.stem}_frames{start}-{stop - 1}.bvh"
            scene = read_bvh(source)
            clip = Motion(scene.motion.frame_time_s, scene.motion.values[start:stop])
            write_bvh(Scene(scene.skeleton, clip, str(source)), out / name)
            frame_text = f"{start}-{stop - 1} (0-based, inclusive)"
        rows.append({"file": name, "class": label, "detail": meta["detail"], "source": meta["source"],
                     "license": meta["license"], "origin": origin, "frames": frame_text})
    write_labels(out, rows)
    lines = ["# Sample takes: sources and licences", "",
             "Real motion-capture takes copied from the project's shared data (`../shared/data`), or cut",
             "out of a longer take there (the frame range is given). Rebuild with",
             "`python scripts/make_samples.py`. Licences are those of the original databases:", "",
             "- Bandai-Namco-Research-Motiondataset-1: CC BY-NC 4.0 (non-commercial use, attribution),",
             "  https://github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset",
             "- CMU Graphics Lab Motion Capture Database (mocap.cs.cmu.edu): free for research and",
             "  commercial use; the database asks to be acknowledged. `m21_*` are CMU clips retargeted",
             "  by zzzark/Semi-Motion-Style-Transfer (MIT).",
             "- Xia et al. 2015 style dataset (retargeted to the CMU skeleton, from the",
             "  DeepMotionEditing/deep-motion-editing test set): research data, cite Xia et al. 2015.",
             "- SNU Movement Research Lab \"woody2\" takes, via hpgit/HumanFoot (Apache-2.0).", ""]
    lines += table(rows)
    (out / "fbx").mkdir(exist_ok=True)
    lines += ["", "Binary FBX takes in `fbx/` (for the FBX reader's tests; not in labels.csv):", ""]
    for origin in FBX_SAMPLES:
        meta = shared_labels[origin]
        shutil.copyfile(shared / origin, out / "fbx" / Path(origin).name)
        lines.append(f"- `fbx/{Path(origin).name}` ({meta['class']}, {meta['detail']}): {meta['source']}; "
                     f"{meta['license']}; from `{origin}`")
    (out / "gestures").mkdir(exist_ok=True)
    lines += ["", "Bandai-Namco takes in `gestures/` (for the tests of composite motions, layered by",
              "`tests/layering.py`; not in labels.csv):", ""]
    for origin in GESTURE_SAMPLES:
        meta = shared_labels[origin]
        shutil.copyfile(shared / origin, out / "gestures" / Path(origin).name)
        lines.append(f"- `gestures/{Path(origin).name}` ({meta['class']}, {meta['detail']}): {meta['source']}; "
                     f"{meta['license']}; from `{origin}`")
    (out / "ATTRIBUTION.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"{len(rows)} takes written to {out}")
    write_background(shared, shared_labels, out / "background")


def write_background(shared: Path, shared_labels: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for origin in BACKGROUND:
        meta = shared_labels[origin]
        scene = load_scene(shared / origin)
        frame_time = scene.motion.frame_time_s
        stop = min(scene.motion.frame_count, int(round(BACKGROUND_S / frame_time)))
        step = max(1, int(round(1 / BACKGROUND_HZ / frame_time)))
        name = f"{Path(origin).stem}_frames0-{stop - 1}.bvh"
        clip = Motion(frame_time * step, scene.motion.values[:stop:step])
        write_bvh(Scene(scene.skeleton, clip, str(origin)), out / name)
        rows.append({"file": name, "class": meta["class"], "detail": meta["detail"], "source": meta["source"],
                     "license": meta["license"], "origin": origin,
                     "frames": f"0-{stop - 1} (0-based, inclusive), every {step}" if step > 1 else f"0-{stop - 1}"})
    write_labels(out, rows)
    lines = ["# Background takes: sources and licences", "",
             "Ordinary motion that is none of walk, run or jump, the negative evidence recognition",
             "calibrates its limits with (the package's `background` store, built from these by",
             "`python scripts/build_default_model.py`). The first 15 s, at 30 fps or less, of takes of the CMU Graphics Lab",
             "Motion Capture Database (mocap.cs.cmu.edu): free for research and commercial use; the",
             "database asks to be acknowledged. `m21_*` are CMU clips retargeted by",
             "zzzark/Semi-Motion-Style-Transfer (MIT); the FBX ones are from isaac-sim/IsaacGymEnvs",
             "(BSD-3), written here as BVH. Rebuild with `python scripts/make_samples.py`.", ""]
    lines += table(rows)
    (out / "ATTRIBUTION.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"{len(rows)} background takes written to {out}")


if __name__ == "__main__":
    root = Path(__file__).resolve().parent.parent
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else root.parent / "shared" / "data", root / "data" / "samples")
