"""Bad input never crashes, XML is read safely, and the learned store survives kills and races.

Fuzzing: real files (sample takes, an exported annotation, the shipped store) are mutated many
times (tests/fuzzing.py); every case must load or raise MocapFormatError, quickly. The number of
cases is multiplied by MOCAPCLASS_FUZZ_SCALE (default 0.25: 3,250 cases, about 55 s; with
MOCAPCLASS_LONG=1 it is 1: 13,000 cases, about 3 minutes), as are the random kill points.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tracemalloc
import zlib
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run_cli, sample
from fuzzing import binary_fbx, deep_ascii_fbx, deep_bvh, deep_xml, mutate
from mocapclass.io.annotation import export_annotation
from mocapclass.io.takes import read_take
from mocapclass.errors import MocapFormatError
from mocapclass.io.formats import read_bvh, read_c3d, read_fbx, read_gltf, read_usd, write_fbx, write_gltf, write_usd
from test_c3d import plug_in_gait_markers, write_c3d
from mocapclass.io.formats.fbx_write import scene_tree
from mocapclass.store.learned import FAULT_ENV, LearnedStore
from mocapclass.store.motion_file import read_model
from mocapclass.library.pipeline import learn_class
from mocapclass.body.scene import Motion, Scene

SCALE = float(os.environ.get("MOCAPCLASS_FUZZ_SCALE", "1" if os.environ.get("MOCAPCLASS_LONG") == "1" else "0.25"))
CASES = {"bvh": 3000, "fbx_binary": 2500, "fbx_ascii": 1500, "fbx_real": 400, "fbx5_binary": 300,
         "fbx5_ascii": 300, "fbx6_ascii": 300, "annotation": 1500, "model": 600, "store": 600,
         "glb": 600, "gltf": 400, "usda": 400, "c3d": 600}  # 13,000 in all
# (binary USD is not fuzzed: USD's own reader takes 2-20 s to refuse some damaged crate files, over SLOWEST_S)
SLOWEST_S = 5.0  # no case may take longer
COMPAT = ROOT / "tests" / "compat" / "files"  # real FBX 5.0, 5.8 and 6.1 files


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """name -> (original bytes, file name to write cases as, reader)."""
    folder = tmp_path_factory.mktemp("corpus")
    take = read_bvh(sample("snu_wd2_long_broad_jump.bvh"))
    short = Scene(take.skeleton, Motion(take.motion.frame_time_s, take.motion.values[:20]), "short")
    write_fbx(short, folder / "short.fbx")
    write_gltf(short, folder / "short.glb")
    write_gltf(short, folder / "short.gltf")
    write_usd(short, folder / "short.usda")
    joints, markers = plug_in_gait_markers(sample("xia_neutral_01_000.bvh"))
    write_c3d({name: track[:20] for name, track in markers.items()}, folder / "short.c3d")  # a real walk, 20 frames
    shutil.copy(sample("snu_wd2_long_broad_jump.bvh"), folder / "take.bvh")
    export_annotation(read_bvh(folder / "take.bvh"), folder / "take.bvh.xml")
    store = folder / "store"
    shutil.copytree(ROOT / "learned", store)

    def read_store(path):
        shutil.copy(path, store / "learned_data.xml")
        s = LearnedStore(store)
        s.load()
        return s

    return {
        "bvh": (sample("snu_wd2_long_broad_jump.bvh").read_bytes(), "case.bvh", read_bvh),
        "fbx_binary": (binary_fbx(scene_tree(short)), "case.fbx", read_fbx),  # a real take, 20 frames
        "fbx_ascii": ((folder / "short.fbx").read_bytes(), "case.fbx", read_fbx),
        "fbx_real": (sample("fbx/cmu_09_11.fbx").read_bytes(), "case.fbx", read_fbx),  # Blender's binary
        "fbx5_binary": ((COMPAT / "ufbx_max7_skin_5000_binary.fbx").read_bytes(), "case.fbx", read_fbx),
        "fbx5_ascii": ((COMPAT / "ufbx_max2009_cube_anim_5800_ascii.fbx").read_bytes(), "case.fbx", read_fbx),
        "fbx6_ascii": ((COMPAT / "ufbx_maya_transform_animation_6100_ascii.fbx").read_bytes(), "case.fbx", read_fbx),
        "annotation": ((folder / "take.bvh.xml").read_bytes(), "case.bvh.xml", read_take),
        "glb": ((folder / "short.glb").read_bytes(), "case.glb", read_gltf),  # the real take, 20 frames
        "gltf": ((folder / "short.gltf").read_bytes(), "case.gltf", read_gltf),  # its buffer a data URI
        "usda": ((folder / "short.usda").read_bytes(), "case.usda", read_usd),
        "c3d": ((folder / "short.c3d").read_bytes(), "case.c3d", read_c3d),
        "model": (min((ROOT / "learned").glob("*.motion"), key=os.path.getsize).read_bytes(), "case.motion",
                  read_model),
        "store": ((ROOT / "learned" / "learned_data.xml").read_bytes(), "case.xml", read_store),
        "folder": folder,
    }


@pytest.mark.parametrize("name", list(CASES))
def test_fuzzed_files_load_or_raise_the_format_error(corpus, name):
    original, file_name, reader = corpus[name]
    path = corpus["folder"] / file_name
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    unexpected, slowest, outcomes = [], 0.0, {"loaded": 0, "repaired": 0, "refused": 0}
    cases = int(CASES[name] * SCALE)
    for i in range(cases):
        what, data = mutate(original, rng)
        path.write_bytes(data)
        started = time.perf_counter()
        try:
            read = reader(path)
            outcomes["loaded"] += 1
            outcomes["repaired"] += bool(getattr(read, "warnings", None))
        except MocapFormatError:
            outcomes["refused"] += 1
        except Exception as exc:  # noqa: BLE001 - exactly what this test looks for
            unexpected.append(f"case {i} ({what}): {type(exc).__name__}: {exc}")
        slowest = max(slowest, time.perf_counter() - started)
    print(f"\n{name}: {cases} cases, {outcomes}, slowest {slowest:.3f} s")
    assert not unexpected, "\n".join(unexpected[:10])
    assert slowest < SLOWEST_S
    # the mutations really break the files (most bytes of a C3D file are marker coordinates: still a file)
    assert outcomes["refused"] > cases * (0.05 if name == "c3d" else 0.5)


def _extreme_files(folder: Path) -> dict[str, Path]:
    """Hand-made hostile files: huge declared sizes, zero frames, zero-length bones, deep nesting."""
    text = sample("m21_walk.bvh").read_text()
    frames_line = next(line for line in text.splitlines() if line.startswith("Frames:"))
    files = {
        "frames_1e9.bvh": text.replace(frames_line, "Frames: 1000000000"),
        "zero_frames.bvh": text[:text.index(frames_line)] + "Frames: 0\nFrame Time: 0.0166667\n",
        "zero_bones.bvh": "\n".join("OFFSET 0 0 0" if line.strip().startswith("OFFSET") else line
                                    for line in text.splitlines()) + "\n",
        "deep.bvh": deep_bvh(10_000).decode(),
        "deep.fbx": deep_ascii_fbx(10_000).decode(),
        "huge_array.fbx": "; FBX 7.4.0 project file\nObjects:  {\n\tAnimationCurve: 1, \"AnimCurve::\", \"\" {\n"
                          "\t\tKeyTime: *1000000000 {\n\t\t\ta: 0\n\t\t}\n\t}\n}\n",
        "long_span.fbx": (sample("fbx/cmu_09_11.fbx"), b"63505967250", b"63505967250000000"),
        "junk.bvh": bytes(np.random.default_rng(5).integers(0, 256, 5000, dtype=np.uint8)),
        "junk.fbx": b"Kaydara FBX Binary  \x00\x1a\x00" + bytes(np.random.default_rng(6).integers(0, 256, 5000,
                                                                                                   dtype=np.uint8)),
        "empty.bvh": b"",
        "empty.fbx": b"",
    }
    out = {}
    for name, content in files.items():
        if isinstance(content, tuple):  # (source, old, new): a real file with one value replaced
            content = content[0].read_bytes().replace(content[1], content[2])
        path = folder / name
        path.write_bytes(content.encode() if isinstance(content, str) else content)
        out[name] = path
    return out


def _read(reader, path) -> None:
    try:
        reader(path)
    except MocapFormatError:
        pass


def test_hostile_files_are_refused_quickly_without_big_allocations(tmp_path):
    """Each hostile file is read or refused within SLOWEST_S (timed without tracemalloc, which slows
    Python several times over: 10,000 nested joints took 0.34 s alone and 3.4-5.7 s traced on the
    2-core machine, once past the limit), and its peak allocation stays near its size (traced)."""
    for name, path in _extreme_files(tmp_path).items():
        reader = read_fbx if name.endswith(".fbx") else read_bvh
        started = time.perf_counter()
        _read(reader, path)
        elapsed = time.perf_counter() - started
        tracemalloc.start()
        _read(reader, path)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert elapsed < SLOWEST_S, name
        assert peak < 64 * path.stat().st_size + 50e6, f"{name}: {peak / 1e6:.0f} MB"


def test_cli_reports_each_bad_file_in_one_line_and_goes_on(corpus, tmp_path):
    rng = np.random.default_rng(7)
    folder = tmp_path / "takes"
    folder.mkdir()
    for k in range(60):
        for name, ext in (("bvh", ".bvh"), ("fbx_binary", ".fbx")):
            (folder / f"{name}_{k}{ext}").write_bytes(mutate(corpus[name][0], rng)[1])
    for name, path in _extreme_files(tmp_path).items():
        shutil.copy(path, folder / name)
    shutil.copy(sample("m21_walk.bvh"), folder / "zz_good.bvh")
    takes = sorted(folder.iterdir())

    out = run_cli("recognize", "-r", "--json", "--store", ROOT / "learned", folder)
    assert "Traceback" not in out.stderr
    records = [json.loads(line) for line in out.stdout.splitlines()]
    assert len(records) == len(takes)  # one line per take, good or bad
    errors = [r for r in records if "error" in r]
    assert errors and out.returncode == 2
    said = out.stderr.strip().splitlines()
    assert len([line for line in said if line.startswith("mocapclass: error: ")]) == len(errors)
    assert all(line.startswith(("mocapclass: error: ", "mocapclass: warning: ")) for line in said)
    assert records[-1]["file"].endswith("zz_good.bvh") and records[-1]["best"]["class"] == "walk"

    info = run_cli("info", *takes)
    assert "Traceback" not in info.stderr and info.returncode == 2
    read = sum(" frames, " in line for line in info.stdout.splitlines())
    refused = [line for line in info.stderr.strip().splitlines() if line.startswith("mocapclass: error: ")]
    assert read + len(refused) == len(takes)  # one line for each take (and a warning line per repair)


# --- XML safety ---------------------------------------------------------------------------------------

DOCTYPE = '<!DOCTYPE learned_data SYSTEM "learned_data.dtd">'
ATTACKS = {
    "external entity": (DOCTYPE.replace(">", ' [<!ENTITY x SYSTEM "file:///etc/passwd">]>'), 'name="&x;"',
                        "external entity"),
    "entity bomb": (DOCTYPE.replace(">", ' [<!ENTITY a "aaaaaaaaaa">' + "".join(
        f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8)) + "]>"),
        'name="&i;"', "amplification"),
    "internal entity": (DOCTYPE.replace(">", ' [<!ENTITY x "walk">]>'), 'name="&x;"', "its own DTD or entities"),
    "remote DTD": ('<!DOCTYPE learned_data SYSTEM "http://example.com/evil.dtd">', None, "refers to the DTD"),
}


@pytest.mark.parametrize("attack", list(ATTACKS))
def test_store_xml_attacks_are_refused(attack, tmp_path):
    store_dir = tmp_path / "store"
    shutil.copytree(ROOT / "learned", store_dir)
    xml = (store_dir / "learned_data.xml").read_text()
    doctype, name, message = ATTACKS[attack]
    xml = xml.replace(DOCTYPE, doctype)
    if name:
        xml = xml.replace('name="walk"', name, 1)
    (store_dir / "learned_data.xml").write_text(xml)
    with pytest.raises(MocapFormatError, match=message):
        LearnedStore(store_dir).load()
    out = run_cli("recognize", "--store", store_dir, sample("m21_walk.bvh"))
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr


@pytest.mark.parametrize("attack", ["external entity", "entity bomb", "internal entity"])
def test_annotation_xml_attacks_are_refused(attack, tmp_path):
    shutil.copy(sample("m21_walk.bvh"), tmp_path / "take.bvh")
    export_annotation(read_bvh(tmp_path / "take.bvh"), tmp_path / "take.bvh.xml")
    xml = (tmp_path / "take.bvh.xml").read_text()
    doctype, name, message = ATTACKS[attack]
    original = '<!DOCTYPE motion_annotation SYSTEM "motion_annotation.dtd">'
    xml = xml.replace(original, doctype.replace("learned_data", "motion_annotation"))
    xml = xml.replace('annotation="hips"', name.replace("name=", "annotation="), 1)
    (tmp_path / "take.bvh.xml").write_text(xml)
    with pytest.raises(MocapFormatError, match=message):
        read_take(tmp_path / "take.bvh.xml")


@pytest.mark.parametrize("path", ["../../../../etc/passwd", "/etc/passwd", "sub/walk.motion", "walk.txt"])
def test_store_paths_outside_the_store_are_refused(path, tmp_path):
    store_dir = tmp_path / "store"
    shutil.copytree(ROOT / "learned", store_dir)
    xml = (store_dir / "learned_data.xml").read_text()
    walk_file = next(p.name for p in store_dir.glob("walk-*.motion"))
    (store_dir / "learned_data.xml").write_text(xml.replace(walk_file, path))
    with pytest.raises(MocapFormatError, match="not a plain .motion file name in the store folder"):
        LearnedStore(store_dir).load()


# --- the store under kills and races -------------------------------------------------------------------

LEARN_OLD = [sample("m21_walk.bvh")]
LEARN_NEW = [sample("xia_neutral_01_000.bvh")]


def _learn(store: Path, files, env=None, class_path="walk") -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "mocapclass", "learn", class_path, "--cyclic", "--store", str(store),
                             *map(str, files)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, **(env or {})})


def test_learn_killed_at_any_moment_leaves_the_old_or_the_new_store(tmp_path):
    old = learn_class("walk", [str(f) for f in LEARN_OLD], cyclic=True)[0]
    new = learn_class("walk", [str(f) for f in LEARN_NEW], cyclic=True)[0]
    template = tmp_path / "template"
    LearnedStore(template).save("walk", old)
    LearnedStore(template).save("run", learn_class("run", [str(sample("xia_angry_13_000.bvh"))], cyclic=True)[0])
    store = tmp_path / "store"

    def reset():
        shutil.rmtree(store, ignore_errors=True)
        shutil.copytree(template, store)

    reset()
    started = time.perf_counter()
    assert _learn(store, LEARN_NEW).wait() == 0
    full_run = time.perf_counter() - started
    repeats = 3 if SCALE >= 1 else 1  # each step the learn can die at, and random moments
    kills = [("env", step) for step in ("before-data", "after-data", "after-xml", "after-cleanup") for _ in range(repeats)]
    rng = np.random.default_rng(11)
    kills += [("delay", float(d)) for d in rng.uniform(0.3 * full_run, 1.1 * full_run, size=int(round(12 * SCALE)))]
    seen = {"old": 0, "new": 0}
    for kind, point in kills:
        reset()
        if kind == "env":
            process = _learn(store, LEARN_NEW, {FAULT_ENV: point})
        else:
            process = _learn(store, LEARN_NEW)
            time.sleep(point)
            process.send_signal(signal.SIGKILL)
        process.wait()
        loaded = LearnedStore(store)
        models = loaded.load()
        assert not loaded.damaged and set(models) == {"walk", "run"}, (kind, point, loaded.damaged)
        walk = models["walk"].key_poses
        is_old = walk.shape == old.key_poses.shape and np.allclose(walk, old.key_poses)
        is_new = walk.shape == new.key_poses.shape and np.allclose(walk, new.key_poses)
        assert is_old or is_new, (kind, point)
        seen["old" if is_old else "new"] += 1
    print(f"\n{len(kills)} kill points: store held the old class {seen['old']} times, the new {seen['new']}")
    assert len(kills) >= 4 * repeats + int(round(12 * SCALE)) and seen["old"] and seen["new"]


def test_two_learns_at_once_both_land(tmp_path):
    store = tmp_path / "store"
    for attempt in range(2):
        shutil.rmtree(store, ignore_errors=True)
        # each writer pauses inside the lock, so without the lock the second would overwrite the first
        a = _learn(store, LEARN_OLD, {FAULT_ENV: "after-data:pause"}, class_path="walk")
        b = _learn(store, [sample("xia_angry_13_000.bvh")], {FAULT_ENV: "after-data:pause"}, class_path="run")
        assert a.wait() == 0 and b.wait() == 0
        assert set(LearnedStore(store).load()) == {"walk", "run"}


def test_deeply_nested_xml_is_refused(tmp_path):
    (tmp_path / "take.bvh.xml").write_bytes(deep_xml(10_000, "motion_annotation"))
    with pytest.raises(MocapFormatError, match="depth"):
        read_take(tmp_path / "take.bvh.xml")
    (tmp_path / "learned_data.xml").write_bytes(deep_xml(10_000, "learned_data"))
    with pytest.raises(MocapFormatError, match="depth"):
        LearnedStore(tmp_path).load()
