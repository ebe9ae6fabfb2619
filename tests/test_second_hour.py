"""The second hour of a new user, through the CLI on real takes: a store that keeps its word when
interrupted, grows from the shipped model, says what each change did and undoes it; answers that
say why; outputs other tools can read; the commands that take folders alike."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, run_cli, sample
from mocapclass.store.learned import FAULT_ENV, LearnedStore

WALKS = [sample("m21_walk.bvh"), sample("snu_wd2_WalkForwardNormal00.bvh")]
RUNS = [sample("snu_wd2_1foot_contact_run.bvh"), sample("xia_angry_13_000.bvh")]
NEW_WALK = [sample("xia_neutral_01_000.bvh"), sample("m21_female-walk.bvh")]


def _files(store: Path) -> dict[str, str]:
    """Every file of a store by name, its bytes' hash (the lock aside: it holds nothing)."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(store.iterdir()) if p.name != ".lock"}


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    """A store of walk and run, learned through the CLI."""
    store = tmp_path_factory.mktemp("second_hour") / "store"
    for name, takes in (("walk", WALKS), ("run", RUNS)):
        result = run_cli("learn", name, "--cyclic", "--store", store, *takes)
        assert result.returncode == 0, result.stderr
    return store


def _copy(template: Path, to: Path) -> Path:
    shutil.copytree(template, to)
    return to


def _classes(store: Path) -> list:
    """A store's classes with their data files and figures, and the fitted file they were measured in."""
    loaded = LearnedStore(store)
    return [(n.path, n.data_file, n.leave_one_out) for n in loaded.flat()] + [loaded.saved_fit().key]


def _is_whole(store: Path) -> bool:
    """The store's figures are of its own models: what its last change measured reads back as the
    fit of the classes it holds (nothing measured again)."""
    loaded = LearnedStore(store)
    recognizer = loaded.recognizer(keep=False)
    return not loaded.damaged and not recognizer.remeasured_ and loaded.saved_fit() is not None


# --- 1. an interrupted learn keeps its word --------------------------------------------------------------


@pytest.mark.parametrize("point, saved", [("measuring", False), ("after-data", True), ("after-cleanup", True)])
def test_learn_interrupted_leaves_the_store_as_it_was_or_wholly_new_and_says_which(template, tmp_path, point, saved):
    """Ctrl-C while the new store is measured (before anything is written), while it is written,
    and after: the store byte for byte as it was, or the new version with its own figures."""
    store = _copy(template, tmp_path / "store")
    before = _files(store)
    process = subprocess.Popen([sys.executable, "-m", "mocapclass", "learn", "walk", "--cyclic", "--store", str(store),
                                *map(str, NEW_WALK)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, FAULT_ENV: f"{point}:pause"})
    for line in process.stderr:  # the learn pauses at the point, saying so
        if f"fault point {point}" in line:
            break
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    if saved:
        assert "interrupted after saving" in err and "holds the new version whole" in err, err
        walk = LearnedStore(store).load()["walk"]
        assert sorted(e.source for e in walk.exemplars) == sorted(map(str, NEW_WALK))
        assert _is_whole(store)
        assert run_cli("check", "--store", store).returncode == 0
        assert run_cli("undo", "--store", store).returncode == 0
        assert _classes(store) == _classes(template)  # the version before, whole (naming the undone one to redo)
    else:
        assert "interrupted: nothing saved" in err and "is as it was" in err, err
        assert _files(store) == before


def test_learn_interrupted_right_after_it_says_saved(template, tmp_path, shared):
    """The issue's case: thirty Bandai-Namco walks, Ctrl-C as soon as 'saved to' is printed."""
    store = _copy(template, tmp_path / "store")
    takes = sorted((shared / "bandai1").glob("dataset-1_walk_*_001.bvh")) + sorted(
        (shared / "bandai1").glob("dataset-1_walk-back_*_001.bvh"))
    process = subprocess.Popen([sys.executable, "-m", "mocapclass", "learn", "walk", "--cyclic", "--store", str(store),
                                *map(str, takes)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = ""
    while "saved to" not in line and process.poll() is None:
        line = process.stdout.readline()
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode in (0, 130), err
    if process.returncode == 130:
        assert "interrupted after saving" in err
    assert len(LearnedStore(store).load()["walk"].exemplars) == len(takes)
    assert _is_whole(store)
    listing = run_cli("classes", "--store", store).stdout
    assert "its 30 samples are all of one rig" in listing, listing  # not the old walk's figures


# --- 2. a store that grows, each change said and undoable -------------------------------------------------


def test_a_store_started_from_the_shipped_model_grows_a_class_and_undoes_it(tmp_path):
    store = tmp_path / "mine"
    started = run_cli("init", "--store", store)
    assert started.returncode == 0 and "started from the shipped model (walk, run, jump)" in started.stdout
    assert run_cli("init", "--store", store).returncode == 2  # never over a store
    shipped = {n.path: n.data_file for n in LearnedStore(ROOT / "learned").flat()}
    assert {n.path: n.data_file for n in LearnedStore(store).flat()} == shipped
    take = sample("xia_old_13_000.bvh")
    answer = run_cli("recognize", "--json", "--store", ROOT / "learned", take).stdout
    assert run_cli("recognize", "--json", "--store", store, take).stdout.replace(str(store), "S") == \
        answer.replace(str(ROOT / "learned"), "S")  # the same model: the same answer

    hop = [sample("m21_jump-across.bvh"), sample("xia_neutral_16_000.bvh")]
    learned = run_cli("learn", "hop", "--store", store, *hop)
    assert learned.returncode == 0, learned.stderr
    assert "  hop: a new class of 2 samples" in learned.stdout
    assert "'mocapclass undo --store " in learned.stdout
    assert [n.path for n in LearnedStore(store).flat()] == ["walk", "run", "jump", "hop"]

    replaced = run_cli("learn", "hop", "--store", store, hop[0])
    assert "  hop: replaced (it had 2 samples, now 1; " in replaced.stdout and "--add" in replaced.stdout
    added = run_cli("learn", "hop", "--add", "--store", store, hop[1])
    assert added.returncode == 0 and "  hop: 1 sample added to its 1" in added.stdout, added.stdout + added.stderr
    grown = LearnedStore(store).load()["hop"]
    assert [e.source for e in grown.exemplars] == [str(hop[0]), str(hop[1])]
    at_once = LearnedStore(tmp_path / "at_once")
    assert run_cli("learn", "hop", "--store", at_once.directory, *hop).returncode == 0
    assert (grown.key_poses.shape == at_once.load()["hop"].key_poses.shape and
            abs(grown.key_poses - at_once.load()["hop"].key_poses).max() < 1e-9)  # as learning both at once

    undone = run_cli("undo", "--store", store)
    assert undone.returncode == 0 and "hop as it was" in undone.stdout
    assert len(LearnedStore(store).load()["hop"].exemplars) == 1
    assert _is_whole(store)
    assert run_cli("undo", "--store", store).returncode == 0  # undo again: the change undone comes back
    assert len(LearnedStore(store).load()["hop"].exemplars) == 2
    forgot = run_cli("forget", "hop", "--store", store)
    assert forgot.stdout == "forgot hop\n" and "restores it" in forgot.stderr
    assert run_cli("undo", "--store", store).returncode == 0 and "hop" in LearnedStore(store).load()
    assert run_cli("check", "--store", store).stdout.count("unused") == 0


def test_add_refuses_what_it_cannot_keep(tmp_path, template):
    store = _copy(template, tmp_path / "store")
    before = _files(store)
    for args, says in ((["bow", "--add"], "no class 'bow' in"), (["walk", "--add", "--cyclic"], "--cyclic cannot be given"),
                       (["walk", "--add", "--keyposes", "cluster"], "--keyposes cannot be given")):
        result = run_cli("learn", *args, "--store", store, NEW_WALK[0])
        assert result.returncode == 2 and says in result.stderr and result.stderr.count("\n") == 1, result.stderr
    assert _files(store) == before
    nothing = run_cli("undo", "--store", tmp_path / "fresh")
    assert nothing.returncode == 2 and "no store at" in nothing.stderr


def test_labels_of_one_corrected_take_say_they_replace_and_add_grows(tmp_path, template):
    store = _copy(template, tmp_path / "store")
    labels = tmp_path / "corrected.csv"  # a take's segments as recognize writes them, to correct in a spreadsheet
    assert run_cli("recognize", NEW_WALK[0], "--store", store, "--labels", labels).returncode == 0
    assert [line.split(",")[1] for line in labels.read_text().splitlines()[1:]] == ["walk"]
    replaced = run_cli("learn", "--labels", labels, "--store", store)
    assert replaced.returncode == 0, replaced.stderr
    assert "  walk: replaced (it had 2 samples, now 1; " in replaced.stdout
    assert run_cli("undo", "--store", store).returncode == 0
    added = run_cli("learn", "--labels", labels, "--add", "--store", store)
    assert added.returncode == 0 and "  walk: 1 sample added to its 2" in added.stdout, added.stdout + added.stderr
    assert len(LearnedStore(store).load()["walk"].exemplars) == 3


def test_a_new_store_in_the_working_folder_says_it_hides_the_shipped_model(tmp_path):
    result = run_cli("learn", "hop", sample("m21_jump-across.bvh"), cwd=tmp_path)
    assert result.returncode == 0
    assert "recognize here now uses ./learned alone" in result.stderr and "mocapclass init" in result.stderr


def test_classes_say_why_a_class_is_not_measured(tmp_path, template, shared):
    store = _copy(template, tmp_path / "store")
    bows = sorted((shared / "bandai1").glob("dataset-1_bow_*_001.bvh"))[:3]
    assert run_cli("learn", "bow", "--store", store, *bows).returncode == 0
    listing = run_cli("classes", "--store", store).stdout
    bow = next(line for line in listing.splitlines() if line.startswith("bow"))
    assert "its 3 samples are all of one rig, and this store leaves each rig's samples out at once" in bow, listing


def test_a_class_added_to_the_shipped_model_leaves_its_answers_where_it_is_not_found(tmp_path, shared):
    """Grown by byebye (three Bandai-Namco takes), the shipped model answers its own classes' shared
    takes as it did (the whole set: python benchmarks/bench_grown_store.py), and names a byebye."""
    store = tmp_path / "grown"
    assert run_cli("init", "--store", store).returncode == 0
    byebyes = sorted((shared / "bandai1").glob("dataset-1_byebye_*_001.bvh"))
    assert run_cli("learn", "byebye", "--store", store, *byebyes[:3]).returncode == 0
    assert "started from walk, run, jump" in run_cli("classes", "--store", store).stdout
    takes = [shared / "bandai1" / "dataset-1_walk_normal_001.bvh", shared / "bandai1" / "dataset-1_run_normal_001.bvh",
             shared / "cmu" / "cmu_01_01_forward_jumps_turn_around.bvh", sample("snu_wd2_long_broad_jump.bvh")]
    shipped = json_answers(ROOT / "learned", takes)
    assert json_answers(store, takes) == shipped
    verbose = run_cli("recognize", "-v", "--store", store, takes[0]).stdout
    assert "by the classes the store started with, on their own" in verbose
    named = json_answers(store, byebyes[3:5])
    assert [r["best"]["class"] for r in named] == ["byebye", "byebye"], named
    import re  # the shipped classes' fit of another version (here: another fit's file): measured again, kept
    xml = (store / "learned_data.xml").read_text()
    whole, base = re.search(r' fitted="([^"]+)"', xml).group(1), re.search(r'base_fitted="([^"]+)"', xml).group(1)
    (store / "learned_data.xml").write_text(xml.replace(f'base_fitted="{base}"', f'base_fitted="{whole}"'))
    assert json_answers(store, takes[:2]) == shipped[:2]
    again = re.search(r'base_fitted="([^"]+)"', (store / "learned_data.xml").read_text()).group(1)
    assert again != whole  # the fit measured again was kept in a file of its own
    assert not LearnedStore(store).recognizer(keep=False).base_.remeasured_
    changed = run_cli("learn", "walk", "--add", "--store", store, NEW_WALK[0])  # a class it started with
    assert "of the classes the store started with: changed, the store is one model now" in changed.stdout


def json_answers(store, takes) -> list[dict]:
    out = run_cli("recognize", "--json", "--store", store, *takes)
    assert out.returncode == 0, out.stderr
    return [{k: v for k, v in json.loads(line).items() if k != "store"} for line in out.stdout.splitlines()]


# --- 4. files other tools can read ---------------------------------------------------------------------


def test_every_written_take_gets_the_mode_a_new_file_gets(tmp_path):
    """convert (each format) and cut write through a temporary file: the result has the mode
    open() gives a new file under the umask (0644 under 022), not mkstemp's 0600."""
    umask = os.umask(0o022)
    try:
        for ext in (".glb", ".gltf", ".fbx", ".usda", ".bvh"):
            target = tmp_path / f"walk{ext}"
            assert run_cli("convert", WALKS[0], target).returncode == 0
            assert stat.S_IMODE(target.stat().st_mode) == 0o644, ext
        assert run_cli("cut", WALKS[0], "--out", tmp_path / "clips", "--store", ROOT / "learned").returncode == 0
        clips = list((tmp_path / "clips").iterdir())
        assert clips and all(stat.S_IMODE(c.stat().st_mode) == 0o644 for c in clips)
    finally:
        os.umask(umask)


# --- 5. the commands alike ------------------------------------------------------------------------------


def test_every_take_reading_command_takes_folders_alike(tmp_path):
    folder = tmp_path / "takes"
    (folder / "more").mkdir(parents=True)
    for take in WALKS:
        shutil.copy(take, folder / take.name)
    shutil.copy(RUNS[0], folder / "more" / RUNS[0].name)
    info = run_cli("info", folder, "--json")
    assert info.returncode == 0 and len(info.stdout.splitlines()) == 2, info.stderr
    assert len(run_cli("info", "-r", folder, "--json").stdout.splitlines()) == 3
    empty = run_cli("info", tmp_path / "takes" / "more" / "..", tmp_path)
    assert empty.returncode == 2 and "a folder holding no take" in empty.stderr and "-r takes those" in empty.stderr
    assert run_cli("export", folder).returncode == 0  # annotations beside the takes
    assert len(list(folder.glob("*.bvh.xml"))) == 2
    shown = run_cli("recognize", "takes", "--store", ROOT / "learned", cwd=tmp_path).stdout
    assert shown.startswith(f"takes/{WALKS[0].name}: walk") or shown.startswith(f"takes/{WALKS[1].name}: walk"), shown
    assert str(tmp_path) not in shown  # an annotated take shown as given, not its full path
    report = run_cli("report", folder, "--out", tmp_path / "pages", "--store", ROOT / "learned")
    assert report.returncode == 0 and len(list((tmp_path / "pages").glob("*.html"))) == 3  # two takes and the index
    cut = run_cli("cut", folder, "--out", tmp_path / "clips", "--store", ROOT / "learned")
    assert cut.returncode == 0 and {p.name.rsplit("_walk_", 1)[0] for p in (tmp_path / "clips").iterdir()} == \
        {t.stem for t in WALKS}  # a clip of an annotated take is named by the take
    learned = run_cli("learn", "walk", folder, "--store", tmp_path / "store")
    assert learned.returncode == 0 and "walk: a new class of 2 samples" in learned.stdout


def test_cut_reads_takes_with_up():
    """--up reaches cut as it reaches recognize: a walk told it lies on its side is cut into no walk."""
    right = run_cli("cut", WALKS[0], "--out", "/nonexistent/never", "--store", ROOT / "learned", "--class", "jump")
    assert right.returncode == 1  # no jump in a walk: nothing written, nothing to fail on
    import tempfile
    with tempfile.TemporaryDirectory() as out:
        upright = run_cli("cut", WALKS[0], "--out", out, "--store", ROOT / "learned", "--class", "walk")
        lying = run_cli("cut", WALKS[0], "--out", Path(out) / "lying", "--store", ROOT / "learned", "--class", "walk",
                        "--up", "+X")
    assert upright.returncode == 0 and lying.returncode == 1, (upright.stderr, lying.stderr)


def test_a_glb_cut_inside_its_json_chunk_says_truncated(tmp_path):
    glb = tmp_path / "walk.glb"
    assert run_cli("convert", WALKS[0], glb).returncode == 0
    (tmp_path / "cut.glb").write_bytes(glb.read_bytes()[:1000])
    out = run_cli("info", tmp_path / "cut.glb")
    assert out.returncode == 2 and "truncated" in out.stderr and "cut inside its JSON chunk" in out.stderr, out.stderr
    assert "Expecting" not in out.stderr


def test_the_first_command_after_install_says_it_compiles(tmp_path, monkeypatch, capsys):
    """Where numba's cache holds none of a module's loops (a fresh install), compiling them is said
    once; where it holds them, nothing is said."""
    import types
    from mocapclass.kernels import compiled
    module = types.ModuleType("mocapclass.kernels.fresh")
    module.__file__ = str(tmp_path / "fresh.py")
    module._UNCOMPILED = []
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setattr(compiled, "_SAID", [])

    def double(x):
        return 2 * x
    double.__module__ = module.__name__
    wrapped = compiled.njit()(double)
    assert wrapped(21) == 42
    assert "compiling its numeric loops for this machine, once" in capsys.readouterr().err
    import mocapclass.kernels.alignment as alignment
    assert any(compiled._cached(alignment, f) for f, _ in alignment._UNCOMPILED) or not alignment._UNCOMPILED


def test_the_blender_add_on_knows_the_mocapclass_that_wrote_it(tmp_path):
    import zipfile
    assert run_cli("blender-addon", tmp_path / "addon.zip").returncode == 0
    with zipfile.ZipFile(tmp_path / "addon.zip") as archive:
        installed = archive.read("mocapclass_blender/installed.py").decode()
        code = archive.read("mocapclass_blender/__init__.py").decode()
    assert repr([sys.executable, "-m", "mocapclass"]) in installed
    assert "pip install mocapclass" not in code and "INSTALLED" in code


# --- 3. answers that say why ------------------------------------------------------------------------------


def test_verbose_names_the_rule_that_decided_every_class(shared):
    """A bow and a guide (standing, arms moving): no best class, and for each class of the
    shipped model the rule or the figure that kept it out; a walk: the rule that named it."""
    rules = ("no window reached its limit", "the discriminant named", "no step", "no flight", "shorter than",
             "judged whole are nearer", "stay on the ground longer", "stands still")
    for name in ("dataset-1_bow_active_001.bvh", "dataset-1_guide_active_001.bvh"):
        out = run_cli("recognize", "-v", "--store", ROOT / "learned", shared / "bandai1" / name).stdout
        assert ": unknown (" in out.splitlines()[0], out
        why = [line for line in out.splitlines() if line.startswith("  not ")]
        assert sorted(line.split(":")[0] for line in why) == ["  not jump", "  not run", "  not walk"], out
        assert all(any(rule in line for rule in rules) for line in why), why
        assert "  best: none: " in out
    walk = run_cli("recognize", "-v", "--store", ROOT / "learned", WALKS[0]).stdout
    assert "  best: walk: " in walk
    assert "    (named whole by the fused decider, " in walk and "of the deciders name it so)" in walk  # each segment
    joined = run_cli("recognize", "-v", "--store", ROOT / "learned", shared / "cmu" / "cmu_131_02_start_walk_stop.bvh").stdout
    assert "but the take's moving part judged whole is one run" in joined  # a segment renamed to the whole's class


def test_the_readme_is_one_a_newcomer_reads_and_its_links_hold():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 400
    import re
    links = re.findall(r"\]\(([^)#]+)", text)
    assert links and all((ROOT / link).exists() for link in links), [l for l in links if not (ROOT / l).exists()]
    for page in (ROOT / "docs").glob("*.md"):
        for link in re.findall(r"\]\(([^)#:]+)", page.read_text(encoding="utf-8")):
            assert (page.parent / link).exists(), (page.name, link)
