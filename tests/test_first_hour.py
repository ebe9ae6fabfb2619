"""The rough edges a new user meets in the first hour (issue 44), each through the CLI on real
sample takes, as a user runs it."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest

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


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh install of the project's wheel: its own environment (the dependencies are this one's,
    reached through a .pth file; this checkout is not), with the ``mocapclass`` script pip made."""
    work = tmp_path_factory.mktemp("install")
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", work / "wheel", ROOT],
                           capture_output=True, text=True)
    assert built.returncode == 0, built.stderr[-2000:]
    (wheel,) = (work / "wheel").glob("mocapclass-*.whl")
    env = work / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", env], check=True)
    python = env / "bin" / "python"
    site = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (Path(site) / "dependencies.pth").write_text("\n".join(sorted(ours)) + "\n")  # not their .pth files: not this checkout
    done = subprocess.run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps", wheel],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    where = subprocess.run([python, "-c", "import mocapclass; print(mocapclass.__file__)"], capture_output=True,
                           text=True, check=True).stdout
    assert str(ROOT) not in where  # the installed copy, not the checkout
    return SimpleNamespace(wheel=wheel, bin=env / "bin")


def _run_installed(installed, line: str, cwd) -> subprocess.CompletedProcess:
    environment = {**os.environ, "PATH": f"{installed.bin}{os.pathsep}{os.environ['PATH']}"}
    environment.pop("PYTHONPATH", None)
    return subprocess.run(line, shell=True, cwd=cwd, env=environment, capture_output=True, text=True)


def test_the_demo_runs_in_an_empty_folder_and_the_package_ships_its_takes(installed, tmp_path):
    """``mocapclass demo`` from an empty folder with a fresh install learns and recognizes; the
    wheel holds the sample takes it uses and the default model (``<prefix>/share/mocapclass``)."""
    demo = _run_installed(installed, "mocapclass demo", tmp_path)
    assert demo.returncode == 0, demo.stderr
    assert "jump (score" in demo.stdout and list(tmp_path.iterdir()) == []
    names = set(zipfile.ZipFile(installed.wheel).namelist())
    shared = {n.split("/share/mocapclass/", 1)[1] for n in names if "/share/mocapclass/" in n}
    labels = list(csv.DictReader(open(SAMPLES / "labels.csv", newline="")))
    assert {"samples/labels.csv", "learned/learned_data.xml"} <= shared
    assert {f"samples/{r['file']}" for r in labels if "/" not in r["file"]} <= shared


def test_the_readme_s_first_steps_run_as_written_from_a_fresh_install(installed, tmp_path):
    """Each line of the README's First steps, in an empty folder, exits 0; what they make is there."""
    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- first steps -->", 1)[1].split("<!-- end of first steps -->", 1)[0]
    lines = [line for line in block.strip().strip("`").strip().splitlines() if line.strip()]
    assert len(lines) >= 10 and all(line.startswith("mocapclass ") for line in lines)
    for line in lines:
        out = _run_installed(installed, line, tmp_path)
        assert out.returncode == 0, (line, out.stdout[-1000:], out.stderr[-1000:])
        assert "Traceback" not in out.stderr
    assert {"takes", "learned", "walk.html", "clips", "walk.fbx"} <= {p.name for p in tmp_path.iterdir()}
    assert (tmp_path / "takes" / ".mocapclass" / "catalog.sqlite").exists()


def _write_rows(path, rows, delimiter=","):
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, delimiter=delimiter)
        writer.writerows(rows)


def test_learn_labels_warns_of_fragments_and_names_the_rows(tmp_path):
    """A 10-frame stretch of walk among whole walks is learned, with a warning naming its row."""
    header = ["take", "class", "start_frame_from_0", "end_frame_from_0_inclusive"]
    rows = [header] + [[str(SAMPLES / f), "walk", "0", "120"] for f in WALKS] + [[str(SAMPLES / WALKS[0]), "walk", "20", "29"]]
    labels = tmp_path / "labels.csv"
    _write_rows(labels, rows)
    done = run_cli("learn", "--labels", labels, "--store", tmp_path / "store", "--cyclic-classes", "walk")
    assert done.returncode == 0, done.stderr
    warned = [line for line in done.stderr.splitlines() if "learned as a sample all the same" in line]
    assert len(warned) == 1 and warned[0].startswith(f"mocapclass: warning: {labels}:5: walk over 10 frames")


def test_label_file_messages_say_what_to_fix(tmp_path):
    """Wrong columns name the ones found; a semicolon-separated CSV (a spreadsheet in another locale)
    is read; forget of a misspelt class suggests the near one and lists the store's classes."""
    wrong = tmp_path / "wrong.csv"
    _write_rows(wrong, [["file", "label", "from", "to"], [str(SAMPLES / WALKS[0]), "walk", "0", "100"]])
    done = run_cli("learn", "--labels", wrong, "--store", tmp_path / "store")
    assert done.returncode == 2 and "it has file, label, from, to" in done.stderr
    semicolons = tmp_path / "semicolons.csv"
    _write_rows(semicolons, [["take", "class", "start_frame_from_0", "end_frame_from_0_inclusive"]]
                + [[str(SAMPLES / f), "walk", "0", "120"] for f in WALKS[:2]], delimiter=";")
    store = tmp_path / "store"
    done = run_cli("learn", "--labels", semicolons, "--store", store)
    assert done.returncode == 0, done.stderr
    forget = run_cli("forget", "wlak", "--store", store)
    assert forget.returncode == 2 and "did you mean walk?" in forget.stderr and "(its classes: walk)" in forget.stderr


def test_learn_ranks_the_joints_of_the_class_s_own_parts(tmp_path):
    """A right-hand wave's most important joints are on its right arm, and learn says what the
    weights mean (real Bandai-Namco byes)."""
    byes = sorted((SAMPLES / "gestures").glob("dataset-1_bye_*.bvh"))
    done = run_cli("learn", "bye", *byes, "--no-save")
    assert done.returncode == 0, done.stderr
    line = next(x for x in done.stdout.splitlines() if "most important" in x)
    ranked = line.split(":", 1)[1].split("(")[0]
    assert "body parts: right_arm" in done.stdout
    assert [j.strip().split()[0] for j in ranked.split(",")] and all(
        j.strip().startswith("right_") for j in ranked.split(",")), line
    assert "how alike its samples move it" in line


def test_a_cut_short_fbx_says_so_as_a_cut_short_bvh_does(tmp_path):
    """A real binary FBX take cut in half: the one-line error says the file is cut short."""
    (source,) = (SAMPLES / "fbx").glob("*.fbx")
    half = tmp_path / "half.fbx"
    half.write_bytes(source.read_bytes()[:source.stat().st_size // 2])
    done = run_cli("info", half)
    assert done.returncode == 2 and f"mocapclass: error: {half}: byte " in done.stderr
    assert "the file is cut short" in done.stderr and "Traceback" not in done.stderr


def test_a_forgotten_store_is_said_and_does_not_replace_another_store_s_descriptions(tmp_path):
    """recognize says on stderr where it fell back to the shipped model (no ./learned there) and
    names its store in --json; describe refuses a catalog made with a store of other classes unless
    --force, so a forgotten --store leaves the descriptions as they were."""
    import json
    take = SAMPLES / "m21_walk.bvh"
    shipped = run_cli("recognize", "--json", take, cwd=tmp_path)
    assert shipped.returncode == 0 and "the walk/run/jump model shipped with mocapclass" in shipped.stderr
    record = json.loads(shipped.stdout)
    assert record["store"] and record["best"]["class"] == "walk"
    store = tmp_path / "mystore"
    byes = sorted((SAMPLES / "gestures").glob("dataset-1_bye_*.bvh"))
    assert run_cli("learn", "bye", *byes, "--store", store).returncode == 0
    library = tmp_path / "library"
    library.mkdir()
    shutil.copy(SAMPLES / "gestures" / "dataset-1_bye_angry_001.bvh", library)
    assert run_cli("describe", library, "--store", store).returncode == 0
    project = tmp_path / "project"
    shutil.copytree(store, project / "learned")
    here = run_cli("recognize", "--json", take, cwd=project)  # ./learned, the documented default
    assert "shipped" not in here.stderr and json.loads(here.stdout)["store"] == "learned"
    forgotten = run_cli("describe", library, cwd=tmp_path)
    assert forgotten.returncode == 2 and "described with another store (its takes hold bye" in forgotten.stderr
    assert "bye" in run_cli("search", "bye", library).stdout  # the descriptions are as they were
    forced = run_cli("describe", library, "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr


def test_counts_take_the_number_of_their_noun(tmp_path):
    """One take is "1 take" (learned from a real walk), one step "1 step"."""
    done = run_cli("learn", "walk", "--cyclic", SAMPLES / WALKS[0], "--store", tmp_path / "store")
    assert done.returncode == 0 and "walk: 1 take, mean length" in done.stdout
    assert "learning walk from 1 take\n" in done.stderr
    from mocapclass.outputs.records import counted
    assert [counted(n, "step") for n in (0, 1, 2)] == ["0 steps", "1 step", "2 steps"]


def test_similar_matches_span_a_share_of_the_clip_and_say_their_length(tmp_path):
    """A 6.5 s walk against the samples and gestures: no one-frame matches (before: a bye take's
    frames 22-22, a run's 71-71); each says its length, and the summary how long a match must be."""
    import json
    library = tmp_path / "library"
    library.mkdir()
    for path in [*SAMPLES.glob("*.bvh"), *(SAMPLES / "gestures").glob("*.bvh")]:
        shutil.copy(path, library)
    assert run_cli("describe", "--no-mpeg7", library).returncode == 0
    clip = library / "dataset-1_walk_normal_001.bvh"
    out = run_cli("similar", clip, "--others", "-k", "40", "--json")
    assert out.returncode == 0, out.stderr
    matches = [json.loads(line) for line in out.stdout.splitlines()]
    assert len(matches) == 22 and min(m["end_s"] - m["start_s"] for m in matches) >= 1.0
    assert all(abs(m["duration_s"] - (m["end_s"] - m["start_s"])) < 1e-3 for m in matches)
    assert "a match spans at least 29 of a take's (or all of a shorter one's)" in out.stderr
    text = run_cli("similar", clip, "--others", "-k", "1").stdout
    assert text.split()[2:5] == [f"{matches[0]['start_s']:.2f}-{matches[0]['end_s']:.2f}", "s",
                                 f"({matches[0]['duration_s']:.2f}"]


def test_one_convention_for_rates_json_lines_paths_and_names(tmp_path):
    """A Bandai take (Frame Time 0.0333333): info, recognize --json and the labels CSV give 30 fps and
    6.5 s; info --json is one object a line; --plot DIR writes TAKE.svg as report writes TAKE.html,
    whose header counts "1 segment"; search run inside a described library finds its catalog, and
    its --json paths are its text lines' paths."""
    import json
    take = SAMPLES / "dataset-1_walk_normal_001.bvh"
    assert "Frame Time:\t0.0333333\n" in take.read_text()[:4000]
    info = run_cli("info", "--json", take, SAMPLES / "m21_walk.bvh")
    rows = [json.loads(line) for line in info.stdout.splitlines()]
    assert [(r["frame_rate_hz"], r["duration_s"]) for r in rows] == [(30.0, 6.5), (60.0, 2.7)]
    shipped = ["--store", ROOT / "learned"]
    done = run_cli("recognize", "--json", take, "--labels", tmp_path / "walk.csv", "--plot", tmp_path / "plots", *shipped)
    record = json.loads(done.stdout)
    assert (record["fps"], record["duration_s"], record["segments"][-1]["end_s"]) == (30.0, 6.5, 6.5)
    (row,) = csv.DictReader(open(tmp_path / "walk.csv", newline=""))
    assert (row["fps"], row["end_s"]) == ("30", "6.500000")
    assert [p.name for p in (tmp_path / "plots").iterdir()] == ["dataset-1_walk_normal_001.svg"]
    assert run_cli("report", take, *shipped, cwd=tmp_path).returncode == 0
    assert "1 segment, 0 frames unknown" in (tmp_path / "dataset-1_walk_normal_001.html").read_text()
    library = tmp_path / "library"
    (library / "walks").mkdir(parents=True)
    shutil.copy(take, library / "walks")
    shutil.copy(SAMPLES / "snu_wd2_long_broad_jump.bvh", library)
    assert run_cli("describe", "--no-mpeg7", library, *shipped).returncode == 0
    text = run_cli("search", "walk", cwd=library / "walks")  # the catalog is a folder up
    lines = run_cli("search", "walk", "--json", cwd=library / "walks").stdout.splitlines()
    assert text.returncode == 0 and [json.loads(line)["take"] for line in lines] == [
        line.split()[0] for line in text.stdout.splitlines()] == ["dataset-1_walk_normal_001.bvh"]


def test_the_store_s_figures_say_what_leave_one_out_left_out(tmp_path):
    """Walks of one performer and rig (Bandai's normal and angry walks; no performer or style the
    file names split between two classes): leave-one-out leaves each take alone, and learn and
    classes say that it does not measure another performer; samples of several rigs are left out
    a rig at a time (issue 45: the store says which kind its figures are)."""
    import json
    store = tmp_path / "one"
    takes = [SAMPLES / "dataset-1_walk_normal_001.bvh", SAMPLES / "gestures" / "dataset-1_walk_angry_001.bvh"]
    done = run_cli("learn", "walk", "--cyclic", *takes, "--store", store)
    assert done.returncode == 0, done.stderr
    assert "each sample left out alone" in done.stdout and "does not measure another performer's takes" in done.stdout
    listing = run_cli("classes", "--store", store)
    assert "each sample left out alone" in listing.stdout.splitlines()[-2]
    assert listing.stdout.splitlines()[-1].startswith("scores: Brier ")
    rigs = tmp_path / "rigs"
    assert run_cli("learn", "walk", "--cyclic", *(SAMPLES / w for w in WALKS), "--store", rigs).returncode == 0
    (node,) = json.loads(run_cli("classes", "--store", rigs, "--json").stdout)
    assert node["leave_one_out"]["left_out"] == "rig"
