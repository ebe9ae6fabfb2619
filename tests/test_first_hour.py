"""The rough edges a new user meets in the first hour (issue 44), each through the CLI on real
sample takes, as a user runs it."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
import zipfile

from conftest import ROOT, SAMPLES, run_cli

WALKS = ["m21_walk.bvh", "m21_female-walk.bvh", "snu_wd2_WalkForwardNormal00.bvh"]
RUNS = ["dataset-1_run_active_001.bvh", "snu_wd2_1foot_contact_run.bvh"]


def test_search_says_why_nothing_matches_and_what_the_library_holds(tmp_path):
    """A class no take holds and a wrong case exit 1 as before, now with a line naming the classes
    the library knows (a near name first); known classes that never overlap say so too."""
    library = tmp_path / "library"
    library.mkdir()
    for name in ("m21_walk.bvh", "snu_wd2_long_broad_jump.bvh"):
        shutil.copy(SAMPLES / name, library)
    assert run_cli("describe", library).returncode == 0
    dash = run_cli("search", "dash", library)
    assert dash.returncode == 1 and dash.stdout == ""
    assert "no take holds class 'dash'" in dash.stderr and "jump, walk" in dash.stderr
    wrong_case = run_cli("search", "Walk", library)
    assert wrong_case.returncode == 1 and "did you mean walk?" in wrong_case.stderr
    typo = run_cli("search", "walk+jmp", library)
    assert typo.returncode == 1 and "'jmp'; did you mean jump?" in typo.stderr and "'walk'" not in typo.stderr
    apart = run_cli("search", "walk+jump", library)
    assert apart.returncode == 1 and "no overlapping segments of walk+jump" in apart.stderr
    found = run_cli("search", "walk", library)
    assert found.returncode == 0 and "walk" in found.stdout and found.stderr == ""


def test_learn_labels_keeps_a_class_cyclic_and_reads_a_cyclic_column(tmp_path):
    """Walk and run learned cyclic, written as labels and learned back from them (as a person edits
    and relearns), stay cyclic; a cyclic column marks a new class; learn says which and why."""
    store = tmp_path / "store"
    assert run_cli("learn", "walk", "--cyclic", *(SAMPLES / f for f in WALKS), "--store", store).returncode == 0
    assert run_cli("learn", "run", "--cyclic", *(SAMPLES / f for f in RUNS), "--store", store).returncode == 0
    labels = tmp_path / "labels.csv"
    done = run_cli("recognize", *(SAMPLES / f for f in WALKS + RUNS), "--store", store, "--labels", labels)
    assert done.returncode == 0
    relearned = run_cli("learn", "--labels", labels, "--store", store)
    assert relearned.returncode == 0, relearned.stderr
    assert "cyclic: run (as the store had it), walk (as the store had it)" in relearned.stderr
    listed = run_cli("classes", "--store", store, "--json")
    assert {c["class"]: c["cyclic"] for c in __import__("json").loads(listed.stdout)} == {"walk": True, "run": True}
    with open(labels, newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        row["class"] = "stroll" if row["class"] == "walk" else "jog"
        row["cyclic"] = "yes" if row["class"] == "stroll" else "no"
    marked = tmp_path / "marked.csv"
    with open(marked, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    fresh = tmp_path / "fresh"
    learned = run_cli("learn", "--labels", marked, "--store", fresh)
    assert learned.returncode == 0, learned.stderr
    assert "cyclic: stroll (the file's cyclic column)" in learned.stderr
    rows[0]["cyclic"] = "sometimes"
    with open(marked, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    bad = run_cli("learn", "--labels", marked, "--store", fresh)
    assert bad.returncode == 2 and f"{marked}:2: cyclic 'sometimes' is not yes or no" in bad.stderr


def test_the_demo_runs_in_an_empty_folder_and_the_package_ships_its_takes(tmp_path):
    """``mocapclass demo`` from an empty folder learns and recognizes; a wheel of the project holds
    the sample takes it uses and the default model (installed under ``<prefix>/share/mocapclass``)."""
    empty = tmp_path / "empty"
    empty.mkdir()
    demo = run_cli("demo", cwd=empty)
    assert demo.returncode == 0, demo.stderr
    assert "jump (score" in demo.stdout and list(empty.iterdir()) == []
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", tmp_path / "wheel", ROOT],
                           capture_output=True, text=True)
    assert built.returncode == 0, built.stderr[-2000:]
    (wheel,) = (tmp_path / "wheel").glob("mocapclass-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shared = {n.split("/share/mocapclass/", 1)[1] for n in names if "/share/mocapclass/" in n}
    labels = list(csv.DictReader(open(SAMPLES / "labels.csv", newline="")))
    assert {"samples/labels.csv", "learned/learned_data.xml"} <= shared
    assert {f"samples/{r['file']}" for r in labels if "/" not in r["file"]} <= shared
