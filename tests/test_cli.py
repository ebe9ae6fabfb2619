"""End to end: the `mocapclass` command on real takes, as a user runs it."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from lxml import etree

from conftest import ROOT, SAMPLES, run_cli, sample
from mocapclass.io.annotation import DTD_NAME


def _check_export(out_dir, take, nodes, min_annotated=15):
    xml_path = out_dir / (take.name + ".xml")
    tree = etree.parse(str(xml_path))
    assert etree.DTD(str(out_dir / DTD_NAME)).validate(tree)
    assert len(tree.find("structure").findall(".//node")) == nodes
    assert len(tree.find("annotation").findall("node")) >= min_annotated


def test_export_into_out_dir(tmp_path):
    takes = [sample("dataset-1_walk_normal_001.bvh"), sample("m21_walk.bvh"), sample("xia_angry_13_000.bvh"),
             sample("snu_wd2_WalkForwardNormal00.bvh")]
    result = run_cli("export", "--out", tmp_path, *takes)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == [str(tmp_path / (t.name + ".xml")) for t in takes]
    for take, nodes in zip(takes, (22, 21, 31, 20)):
        _check_export(tmp_path, take, nodes)


@pytest.mark.parametrize("relative, nodes", [
    ("bandai1/dataset-1_walk_normal_001.bvh", 22), ("cmu/cmu_131_01_start_walk_stop.bvh", 31),
    ("cmu/m21_walk.bvh", 21), ("cmu/xia_neutral_01_000.bvh", 31), ("extra/snu_wd2_Physics_Jump00.bvh", 20),
])
def test_export_acceptance_on_shared_takes(shared, tmp_path, relative, nodes):
    result = run_cli("export", "--out", tmp_path, shared / relative)
    assert result.returncode == 0, result.stderr
    _check_export(tmp_path, shared / relative, nodes)


def test_export_beside_the_take_and_keeps_edits_unless_forced(tmp_path):
    take = tmp_path / "walk.bvh"
    take.write_bytes(sample("m21_walk.bvh").read_bytes())
    assert run_cli("export", take).returncode == 0
    xml_path = tmp_path / "walk.bvh.xml"
    assert xml_path.exists() and (tmp_path / DTD_NAME).exists()
    edited = xml_path.read_text().replace('annotation="hips"', 'annotation="pelvis"')
    xml_path.write_text(edited)
    again = run_cli("export", take)
    assert again.returncode == 0 and "exists, kept" in again.stderr
    assert xml_path.read_text() == edited
    assert run_cli("export", "--force", "--empty", take).returncode == 0
    assert "<annotation/>" in xml_path.read_text()


def test_info_text_and_json():
    take = sample("dataset-1_walk_normal_001.bvh")
    text = run_cli("info", take)
    assert text.returncode == 0
    assert text.stdout.strip() == (f"{take}: 195 frames, 30 fps, 6.5 s, 22 joints, up +Y, "
                                   f"canonical 21/21 (core 15/15)")
    rows = [json.loads(line) for line in run_cli("info", "--json", take, sample("xia_angry_13_000.bvh")).stdout.splitlines()]
    assert [r["joints"] for r in rows] == [22, 31]
    assert rows[1]["frame_rate_hz"] == pytest.approx(120, abs=0.01)
    assert rows[1]["frames"] == 140 and rows[1]["up_axis"] == "+Y"
    assert "LThumb" in rows[1]["unmapped_joints"] and rows[1]["mapping"]["left_hand"] == "LeftHand"


def test_one_bad_file_does_not_stop_the_others(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    good = sample("m21_walk.bvh")
    result = run_cli("export", "--out", tmp_path, bad, good)
    assert result.returncode == 2
    assert result.stderr.startswith(f"mocapclass: error: {bad}:2: unbalanced braces")
    assert (tmp_path / "m21_walk.bvh.xml").exists() and not (tmp_path / "bad.bvh.xml").exists()


def test_samples_are_attributed():
    labels = (SAMPLES / "labels.csv").read_text().splitlines()
    takes = {p.name for p in SAMPLES.glob("*.bvh")}
    listed = {line.split(",")[0] for line in labels[1:]}
    assert listed == takes
    attribution = (SAMPLES / "ATTRIBUTION.md").read_text()
    assert all(name in attribution for name in takes)
    classes = [line.split(",")[1] for line in labels[1:]]
    assert all(classes.count(c) >= 5 for c in ("walk", "run", "jump"))


def _sample_files(label):
    return [SAMPLES / line.split(",")[0] for line in (SAMPLES / "labels.csv").read_text().splitlines()[1:]
            if line.split(",")[1] == label]


def test_learn_classes_forget(tmp_path):
    store = tmp_path / "store"
    walks = _sample_files("walk")
    result = run_cli("learn", "walk", "--cyclic", "--store", store, *walks)
    assert result.returncode == 0, result.stderr
    summary = result.stdout.splitlines()
    assert summary[0].startswith("walk: 6 takes, mean length ")
    assert " key poses in the model, learned in " in summary[0]
    assert summary[1].startswith("  most important on its parts: ") and "foot" in summary[1]
    assert "[6/6]" in result.stderr  # progress
    jumps = [f"{f}:0-60" for f in _sample_files("jump")[:3]]
    assert run_cli("learn", "jump/takeoff", "--store", store, *jumps).returncode == 0
    assert run_cli("learn", "run", "--store", store, "--keyposes", "cluster", *_sample_files("run")).returncode == 0
    listing = run_cli("classes", "--store", store).stdout.splitlines()
    assert listing[0].startswith("walk  (cyclic, ")
    assert listing[1] == "jump  (no model of its own)" and listing[2].startswith("  takeoff  (")
    tree = json.loads(run_cli("classes", "--store", store, "--json").stdout)
    assert [c["class"] for c in tree] == ["walk", "jump", "run"]
    assert tree[1]["children"][0]["class"] == "jump/takeoff"
    assert run_cli("forget", "jump", "--store", store).stdout.strip() == "forgot jump, jump/takeoff"
    assert [c["class"] for c in json.loads(run_cli("classes", "--store", store, "--json").stdout)] == ["walk", "run"]
    gone = run_cli("forget", "jump", "--store", store)
    assert gone.returncode == 2 and "no class 'jump'" in gone.stderr


def test_learn_no_save_and_bad_input_leave_the_store_alone(tmp_path):
    store = tmp_path / "store"
    result = run_cli("learn", "run", "--no-save", "--store", store, *_sample_files("run"))
    assert result.returncode == 0 and "not saved" in result.stdout and not store.exists()
    assert run_cli("learn", "run", "--store", store, *_sample_files("run")).returncode == 0
    before = {p.name: p.read_bytes() for p in store.iterdir()}
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n")
    failed = run_cli("learn", "run", "--store", store, _sample_files("run")[0], bad)
    assert failed.returncode == 2 and "Traceback" not in failed.stderr
    assert f"mocapclass: error: {bad}:2: joint 'Hips' has no CHANNELS; nothing learned" in failed.stderr
    assert run_cli("learn", "bad name", "--store", store, bad).returncode == 2
    assert {p.name: p.read_bytes() for p in store.iterdir()} == before
    (store / "learned_data.xml").write_text("<learned_data")
    broken = run_cli("classes", "--store", store)
    assert broken.returncode == 2 and broken.stderr.startswith(f"mocapclass: error: {store / 'learned_data.xml'}:")
    refused = run_cli("learn", "walk", "--store", store, *_sample_files("walk"))
    assert refused.returncode == 2 and "Traceback" not in refused.stderr


def test_recognize_text_json_and_exit_codes(tmp_path):
    take = sample("m21_walk.bvh")
    text = run_cli("recognize", "--store", ROOT / "learned", take)
    assert text.returncode == 0, text.stderr
    assert text.stdout.splitlines()[1].startswith("  walk from: 0 to: ")
    lines = run_cli("recognize", "--json", "--store", ROOT / "learned", take, sample("xia_angry_13_000.bvh"),
                    tmp_path / "missing.bvh")
    assert lines.returncode == 2  # one take failed, the others were processed
    records = [json.loads(line) for line in lines.stdout.splitlines()]
    assert [r["file"] for r in records] == [str(take), str(sample("xia_angry_13_000.bvh")), str(tmp_path / "missing.bvh")]
    assert records[0]["best"]["class"] == "walk" and "error" in records[2]
    assert "mocapclass: error:" in lines.stderr and "Traceback" not in lines.stderr
    assert run_cli("recognize", "--store", tmp_path / "none", take).returncode == 2
    folder = run_cli("recognize", "--json", "--store", ROOT / "learned", SAMPLES)  # a folder: the takes in it
    assert folder.returncode == 0 and len(folder.stdout.splitlines()) == len(list(SAMPLES.glob("*.bvh")))
    assert run_cli("recognize", "--store", ROOT / "learned", tmp_path).returncode == 2  # one holding no take


def test_recognize_defaults_to_the_shipped_model(tmp_path):
    result = run_cli("recognize", "--json", sample("snu_wd2_WalkForwardFast00.bvh"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["best"]["class"] == "walk"


def test_recognize_folder_with_jobs_in_input_order_and_mpeg7(tmp_path):
    folder = tmp_path / "takes"
    (folder / "sub").mkdir(parents=True)
    for name in ("m21_walk.bvh", "xia_angry_13_000.bvh"):
        (folder / name).write_bytes(sample(name).read_bytes())
    (folder / "sub" / "jump.bvh").write_bytes(sample("snu_wd2_long_broad_jump.bvh").read_bytes())
    assert run_cli("export", folder / "m21_walk.bvh").returncode == 0  # its annotation is used
    out = run_cli("recognize", "-r", "--jobs", "2", "--json", "--store", ROOT / "learned",
                  "--mpeg7", tmp_path / "mpeg7", folder)
    assert out.returncode == 0, out.stderr
    files = [json.loads(line)["file"] for line in out.stdout.splitlines()]
    assert files == [str(folder / "m21_walk.bvh"), str(folder / "xia_angry_13_000.bvh"),  # the take, not its .xml
                     str(folder / "sub" / "jump.bvh")]
    written = sorted(p.name for p in (tmp_path / "mpeg7").glob("*.xml"))
    assert len(written) == 3
    from mocapclass.outputs.records import MPEG7_DTD
    dtd = etree.DTD(str(tmp_path / "mpeg7" / MPEG7_DTD))
    assert all(dtd.validate(etree.parse(str(p))) for p in (tmp_path / "mpeg7").glob("*.mpeg7.xml"))


def test_learn_unknown_adds_a_class(tmp_path):
    store = tmp_path / "store"
    assert run_cli("learn", "walk", "--cyclic", "--store", store, *_sample_files("walk")).returncode == 0
    jump = sample("snu_wd2_short_broad_jump.bvh")
    result = run_cli("recognize", "--store", store, "--learn-unknown", "jump", jump)
    assert result.returncode == 0, result.stderr
    assert "learned jump from" in result.stderr
    classes = [c["class"] for c in json.loads(run_cli("classes", "--store", store, "--json").stdout)]
    assert classes == ["walk", "jump"]


def test_demo():
    result = run_cli("demo", cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("recognizing ") == 3
    assert "walk from: " in result.stdout and "run from: " in result.stdout


def test_json_for_every_shared_take(shared, tmp_path):
    result = run_cli("recognize", "-r", "--json", "--jobs", "2", "--store", ROOT / "learned", shared)
    records = [json.loads(line) for line in result.stdout.splitlines()]
    takes = [t for ext in ("bvh", "fbx", "amc") for t in shared.rglob(f"*.{ext}")]
    assert len(records) == len(takes)
    for record in records:
        assert set(record) == {"file", "frames", "fps", "duration_s", "best", "segments", "unknown_frames", "store"}, record
        assert record["frames"] > 0 and record["unknown_frames"] <= record["frames"]
        for segment in record["segments"]:
            assert set(segment) == {"class", "start_frame", "end_frame", "start_s", "end_s", "score", "parts"}
            assert 0 <= segment["start_frame"] <= segment["end_frame"] < record["frames"]
    assert result.returncode == 0, result.stderr


def test_thresholds_must_be_positive():
    result = run_cli("learn", "walk", "--no-save", "--tau", "-1", sample("m21_walk.bvh"))
    assert result.returncode == 2 and "must be > 0" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize("command", [
    ["learn", "walk", str(sample("m21_walk.bvh")), "--store", "/dev/null/store"],
    ["recognize", str(sample("m21_walk.bvh")), "--mpeg7", "/dev/null/out"],
    ["recognize", str(sample("m21_walk.bvh")), "--plot", "/dev/null/out/take.svg"],
    ["convert", str(sample("m21_walk.bvh")), "/dev/null/out.fbx"],
])
def test_an_output_that_cannot_be_written_is_one_error_line(command):
    result = run_cli(*command)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1].startswith("mocapclass: error: /dev/null/")


def test_output_into_a_closed_pipe_ends_quietly():
    """`mocapclass info ... | head -1`: the reader stops, the command ends without an error line."""
    process = subprocess.Popen([sys.executable, "-m", "mocapclass", "info", *map(str, sorted(SAMPLES.glob("*.bvh")))],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.readline()
    process.stdout.close()  # as head does after its line
    error = process.stderr.read().decode()
    assert process.wait() in (0, 141) and "error" not in error and "Traceback" not in error, error


def _as_format_1(store: Path) -> None:
    """Rewrite a store as one written before leave-one-out was kept: store format 1, no figures,
    data files of format 3 (no plain tracks, no rigs)."""
    xml = store / "learned_data.xml"
    text = re.sub(r' (decider|loo_right|loo_samples|fitted)="[^"]*"', "", xml.read_text()).replace('format="4"', 'format="1"')
    xml.write_text(text)
    for fitted in store.glob("fitted-*.npz"):
        fitted.unlink()
    for data in store.glob("*.motion"):
        lines, out, skip = data.read_text().splitlines(), [], 0
        for line in lines:
            if skip:
                skip -= 1
                continue
            if line.startswith("plain "):
                skip = int(line.split()[1])
                continue
            out.append(re.sub(r" rig \S+ source ", " source ", line) if line.startswith("exemplar ") else line)
        out[0] = "mocapclass-motion-object 3"
        data.write_text("\n".join(out) + "\n")


def test_classes_show_leave_one_out_and_an_older_store_still_reads(tmp_path):
    """The shipped store's figures are what leave-one-out measures on its models; a store written
    before (format 1, data files of format 3) recognizes as it did and gains them when a class is
    learned into it."""
    from mocapclass.store.learned import LearnedStore
    store = tmp_path / "store"
    shutil.copytree(ROOT / "learned", store)
    measured = LearnedStore(store).recognizer().leave_one_out()
    tree = json.loads(run_cli("classes", "--store", store, "--json").stdout)
    for node in tree:
        right, counted = measured[node["class"]]
        assert node["leave_one_out"] == {"right": right, "samples": counted, "accuracy": right / counted,
                                         "left_out": "rig"}  # the shipped samples come from six rigs
    listing = run_cli("classes", "--store", store).stdout.splitlines()
    assert listing[0].startswith("walk  (cyclic, ") and f"leave-one-out {measured['walk'][0]}/6 samples" in listing[0]
    assert listing[-2].startswith("leave-one-out (each rig's samples left out at once) ")
    assert listing[-2].endswith("stretches named by fused")
    # how far the scores were the chance of being right on the same samples left out
    counted = sum(t for _, t in measured.values())
    assert listing[-1].startswith("scores: Brier ") and f" over {counted} samples left out; " in listing[-1]
    figures = [node["reliability"] for node in tree if node["reliability"]]
    assert sum(f["samples"] for f in figures) == counted  # each sample counted under the class it was named
    assert sum(f["right"] for f in figures) == sum(r for r, _ in measured.values())
    for figure in figures:
        assert sum(b["samples"] for b in figure["bands"]) == figure["samples"] and 0 <= figure["brier"] <= 1
    take = SAMPLES / "xia_neutral_01_000.bvh"
    answer = run_cli("recognize", take, "--store", store, "--json").stdout

    _as_format_1(store)
    assert 'format="1"' in (store / "learned_data.xml").read_text()
    assert all(m.exemplars[0].plain is None and m.exemplars[0].rig == "" for m in LearnedStore(store).load().values())
    listing = run_cli("classes", "--store", store)
    assert listing.returncode == 0 and "not measured" in listing.stdout.splitlines()[-1]
    assert json.loads(run_cli("classes", "--store", store, "--json").stdout)[0]["leave_one_out"] is None
    assert run_cli("recognize", take, "--store", store, "--json").stdout == answer
    learned = run_cli("learn", "hop", "--store", store, *_sample_files("jump")[:2])
    assert learned.returncode == 0, learned.stderr
    assert "store: leave-one-out (each sample left out alone: " in learned.stdout  # its samples' rigs not kept
    assert 'format="5"' in (store / "learned_data.xml").read_text()
    assert json.loads(run_cli("classes", "--store", store, "--json").stdout)[0]["leave_one_out"]["samples"] == 6
