"""The library's SQLite catalog: what describe writes, search reads, and what survives a kill."""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ROOT, SAMPLES, run_cli
from mocapclass.store.catalog import Catalog, default_catalog
from mocapclass.store.learned import LearnedStore
from mocapclass.library.search import describe

DEFAULT = LearnedStore(ROOT / "learned")
TAKES = ("m21_walk.bvh", "m21_female-walk.bvh", "xia_angry_13_000.bvh", "dataset-1_run_active_001.bvh",
         "snu_wd2_long_broad_jump.bvh", "dataset-1_walk_normal_001.bvh")


@pytest.fixture
def library(tmp_path):
    folder = tmp_path / "captures"
    (folder / "sub").mkdir(parents=True)
    for k, name in enumerate(TAKES):
        shutil.copy(SAMPLES / name, folder / ("sub" if k % 2 else "") / name)
    return folder


def _json(result) -> list[dict]:
    return [json.loads(line) for line in result.stdout.splitlines()]


def test_describe_writes_what_recognize_finds(library):
    summary = describe([str(library)], DEFAULT)
    assert summary["described"] == len(TAKES) and not summary["failed"]
    recognized = {os.path.abspath(r["file"]): r for r in _json(run_cli("recognize", "--json", "-r", "--store",
                                                                        ROOT / "learned", library))}
    with sqlite3.connect(default_catalog([library])) as db:
        takes = {path: (frames, best) for path, frames, best in db.execute("SELECT path, frames, best FROM takes")}
        segments = db.execute("SELECT t.path, s.class_path, s.first_frame, s.last_frame FROM segments s "
                              "JOIN takes t ON t.id = s.take ORDER BY t.path, s.first_frame").fetchall()
        key_poses = db.execute("SELECT COUNT(*) FROM key_poses").fetchone()[0]
    assert set(takes) == set(recognized) and key_poses == len(TAKES)
    for path, r in recognized.items():
        assert takes[path] == (r["frames"], r["best"]["class"] if r["best"] else None)
        assert [s[1:] for s in segments if s[0] == path] == \
            [(s["class"], s["start_frame"], s["end_frame"]) for s in r["segments"]]
    with Catalog(default_catalog([library]), create=False) as book:
        poses = book.key_poses(str(library / "m21_walk.bvh"))
    assert poses is not None and len(poses) > 5 and poses.values.shape[1] > 10


def test_search_gives_the_same_lines_from_the_catalog_as_from_the_descriptions(library):
    assert run_cli("describe", "--store", ROOT / "learned", library).returncode == 0
    catalog = default_catalog([library])
    for query, options in (("walk", []), ("run", ["--json"]), ("walk+run", []), ("walk", ["--min-duration", "1.5"]),
                           ("jump", ["--max-duration", "1.5", "--json"]), ("walk", ["--min-score", "0.9"])):
        from_catalog = run_cli("search", query, library, *options)
        os.rename(catalog, catalog.with_suffix(".away"))
        from_descriptions = run_cli("search", query, library, *options)
        os.rename(catalog.with_suffix(".away"), catalog)
        assert from_catalog.returncode == from_descriptions.returncode, (query, options)
        assert from_catalog.stdout == from_descriptions.stdout, (query, options)
    sub = _json(run_cli("search", "walk", library / "sub", "--json", "--catalog", catalog))
    assert sub and all(h["take"].startswith(str(library / "sub") + os.sep) for h in sub)


def test_describe_is_incremental_and_forgets_removed_takes(library, tmp_path):
    catalog = tmp_path / "elsewhere.sqlite"
    first = describe([str(library)], DEFAULT, catalog=catalog, mpeg7=False)
    assert first["described"] == len(TAKES) and not list(library.rglob("*.mpeg7.xml"))
    assert describe([str(library)], DEFAULT, catalog=catalog, mpeg7=False)["described"] == 0
    touched = library / "m21_walk.bvh"
    later = os.path.getmtime(touched) + 10
    os.utime(touched, (later, later))
    assert describe([str(library)], DEFAULT, catalog=catalog, mpeg7=False)["described"] == 1
    (library / "sub" / "m21_female-walk.bvh").unlink()
    again = describe([str(library)], DEFAULT, catalog=catalog, mpeg7=False)
    assert again["removed"] == 1 and again["described"] == 0
    hits = _json(run_cli("search", "walk", library, "--json", "--catalog", catalog))
    assert hits and not any("female" in h["take"] for h in hits)
    assert all(h["description"] == str(catalog) for h in hits)  # no MPEG-7 file was written
    store = tmp_path / "store"
    shutil.copytree(ROOT / "learned", store)
    (store / "learned_data.xml").write_text((store / "learned_data.xml").read_text() + "\n")  # the store changed
    assert describe([str(library)], LearnedStore(store), catalog=catalog, mpeg7=False)["described"] == len(TAKES) - 1


def _recorded(catalog) -> int:
    try:
        with sqlite3.connect(catalog, timeout=5) as db:
            return db.execute("SELECT COUNT(*) FROM takes").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet
        return 0


@pytest.fixture
def larger_library(tmp_path):
    """The takes twice over (copies under other names): room for a kill to land mid-way on a fast
    machine, where a sample take is described in a few milliseconds (polled every 10 ms)."""
    folder = tmp_path / "captures"
    (folder / "sub").mkdir(parents=True)
    for copy in range(2):
        for k, name in enumerate(TAKES):
            shutil.copy(SAMPLES / name, folder / ("sub" if k % 2 else "") / f"c{copy}_{name}")
    return folder


def test_a_describe_killed_at_any_point_leaves_a_catalog_search_reads(larger_library):
    """Killed (SIGKILL) after its first and after its fourth take (one take a transaction), and at
    a random moment (before it records anything, mid-way, or after it finished): the catalog is
    whole (SQLite's integrity check), search reads it, and a re-run describes exactly the takes the
    killed run did not record."""
    library, count = larger_library, 2 * len(TAKES)
    command = [sys.executable, "-m", "mocapclass", "describe", "--batch", "1", "--store", str(ROOT / "learned"),
               str(library)]
    catalog = default_catalog([library])
    for kill_at in (1, 4, random.uniform(0.3, 8.0)):
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        started = time.monotonic()
        while process.poll() is None and time.monotonic() - started < 120:
            if (isinstance(kill_at, int) and _recorded(catalog) >= kill_at) or \
                    (isinstance(kill_at, float) and time.monotonic() - started >= kill_at):
                break
            time.sleep(0.01)
        process.send_signal(signal.SIGKILL)
        process.wait()
        recorded = 0
        if catalog.exists():
            with sqlite3.connect(catalog) as db:
                assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
            recorded = _recorded(catalog)
            assert run_cli("search", "walk", library).returncode in (0, 1)
        if isinstance(kill_at, int):
            assert 0 < recorded < count, (kill_at, recorded)
        rerun = run_cli("describe", "--store", ROOT / "learned", library)
        assert rerun.returncode == 0, rerun.stderr
        assert f"described {count - recorded} takes" in rerun.stdout, (kill_at, recorded, rerun.stdout)
        assert _recorded(catalog) == count
        for path in list(library.rglob("*.mpeg7.xml")) + [catalog]:
            path.unlink()


def test_an_unusable_catalog_is_a_one_line_error(library, tmp_path):
    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"this is not a database" * 100)
    out = run_cli("search", "walk", library, "--catalog", bad)
    assert out.returncode == 2 and out.stderr.startswith("mocapclass: error: ") and "Traceback" not in out.stderr
    out = run_cli("search", "walk", library, "--catalog", tmp_path / "missing.sqlite")
    assert out.returncode == 2 and "no catalog there" in out.stderr
    old = tmp_path / "old.sqlite"  # a catalog an older version wrote: search says so, describe rebuilds it
    with sqlite3.connect(old) as db:
        db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
        db.execute("INSERT INTO meta VALUES ('schema', '1')")
        db.execute("CREATE TABLE segments (take INTEGER, class_path TEXT)")
    out = run_cli("search", "walk", library, "--catalog", old)
    assert out.returncode == 2 and "run 'mocapclass describe' to rebuild it" in out.stderr
    out = run_cli("describe", "--no-mpeg7", "--store", ROOT / "learned", library, "--catalog", old)
    assert out.returncode == 0 and "rebuilt" in out.stderr
    assert run_cli("search", "walk", library, "--catalog", old).returncode == 0


@pytest.fixture(scope="module")
def described(tmp_path_factory):
    """Every sample take described into a catalog (no MPEG-7 files)."""
    folder = tmp_path_factory.mktemp("samples") / "library"
    shutil.copytree(SAMPLES, folder, ignore=shutil.ignore_patterns("*.md", "*.csv", "background"))
    describe([str(folder)], DEFAULT, mpeg7=False, jobs=2)
    return folder


def test_similar_finds_walks_for_a_walk_and_prunes_without_losing_any(described, monkeypatch):
    """The four stretches most like a walk, from other takes, are walks; aligning every candidate
    (no pruning) gives the same ranking the lower bound let through."""
    import mocapclass.library.similar as module
    from conftest import sample_labels

    labels = {r["file"]: r["class"] for r in sample_labels()}
    catalog = default_catalog([described])
    clip = described / "m21_walk.bvh"
    found = module.similar(clip, catalog, k=4, exclude=clip)
    assert [labels[os.path.basename(m.take)] for m in found.matches] == ["walk"] * 4
    assert all(a.distance <= b.distance for a, b in zip(found.matches, found.matches[1:]))
    monkeypatch.setattr(module, "CHUNK", 2)  # small chunks: the bound can stop early
    pruned = module.similar(clip, catalog, k=4, exclude=clip)
    monkeypatch.setattr(module, "_box_bound", lambda query, low, high: np.zeros(len(low)))  # no bound: align all
    everything = module.similar(clip, catalog, k=4, exclude=clip)
    assert everything.aligned == everything.candidates and pruned.aligned < pruned.candidates
    assert [m.as_dict() for m in pruned.matches] == [m.as_dict() for m in everything.matches]


def test_similar_cli_class_filter_and_lines(described):
    out = run_cli("similar", described / "xia_angry_13_000.bvh", "-k", "3", "--class", "run", "--others")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 3 and "stretches aligned" in out.stderr
    for line in lines:
        take, frames, seconds, unit, length, length_unit, distance = line.split()
        first, last = map(int, frames.split("-"))
        assert last >= first and unit == "s" and float(distance) >= 0 and "xia_angry_13_000" not in take
        start, end = map(float, seconds.split("-"))
        assert length == f"({end - start:.2f}" and length_unit == "s)"
    records = [json.loads(line) for line in run_cli("similar", described / "xia_angry_13_000.bvh", "-k", "3", "--class",
                                                    "run", "--json").stdout.splitlines()]
    with sqlite3.connect(default_catalog([described])) as db:
        runs = db.execute("SELECT t.path, s.first_frame, s.last_frame FROM segments s JOIN takes t ON t.id = s.take "
                          "WHERE s.class_path = 'run'").fetchall()
    for r in records:  # every stretch lies inside a run segment
        assert any(r["take"] == path and first <= r["first_frame"] <= r["last_frame"] <= last for path, first, last in runs)
    missing = run_cli("similar", described / "m21_walk.bvh", "--catalog", described / "none.sqlite")
    assert missing.returncode == 2 and "Traceback" not in missing.stderr


def test_overlap_queries_of_nested_classes_agree_with_the_descriptions(tmp_path):
    """Segments of a nested class overlap their parent's: the catalog's recorded overlaps answer
    ``a+b`` with the hits the descriptions give (also a class overlapping itself, and a page)."""
    from mocapclass import read_features
    from mocapclass.recognition.model import ClassLearner
    walks = [read_features(str(SAMPLES / name)) for name in ("m21_walk.bvh", "m21_female-walk.bvh",
                                                             "dataset-1_walk_normal_001.bvh")]
    store = LearnedStore(tmp_path / "store")
    store.save("walk", ClassLearner(cyclic=True).fit(walks, ["walk"] * 3).models_["walk"])
    store.save("walk/fast", ClassLearner().fit(walks[-1:], ["walk/fast"]).models_["walk/fast"])
    library = tmp_path / "captures"
    library.mkdir()
    for name in ("snu_wd2_WalkForwardFast00.bvh", "m21_walk.bvh", "xia_angry_13_000.bvh"):
        shutil.copy(SAMPLES / name, library / name)
    assert run_cli("describe", "--store", store.directory, library).returncode == 0
    catalog = default_catalog([library])
    with sqlite3.connect(catalog) as db:
        assert db.execute("SELECT COUNT(*) FROM overlaps WHERE a = 'walk' AND b = 'walk/fast'").fetchone()[0] > 0
    answers = []
    for query, options in (("walk+fast", []), ("fast+walk", ["--json"]), ("walk+walk", []), ("fast", []),
                           ("walk+fast", ["--min-duration", "1.0", "--limit", "2"])):
        from_catalog = run_cli("search", query, library, *options)
        os.rename(catalog, catalog.with_suffix(".away"))
        from_descriptions = run_cli("search", query, library, *options)
        os.rename(catalog.with_suffix(".away"), catalog)
        assert from_catalog.returncode == from_descriptions.returncode == 0, (query, options)
        assert from_catalog.stdout == from_descriptions.stdout, (query, options)
        answers.append(from_catalog.stdout.splitlines())
    assert len(answers[-1]) == 2 and len(answers[0]) > len(answers[3])  # each fast segment with its walk, and itself
    out = run_cli("search", "walk", library, "--limit", "0")
    assert out.returncode == 2 and "limit" in out.stderr and "Traceback" not in out.stderr
