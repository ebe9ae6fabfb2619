"""Describing a capture folder, searching the descriptions, and the timeline picture."""

from __future__ import annotations

import csv
import json
import os
import shutil

import numpy as np
import pytest
from lxml import etree

from conftest import ROOT, SAMPLES, run_cli, sample, sample_labels
from mocapclass.library.pipeline import read_features
from mocapclass.store.learned import LearnedStore
from mocapclass.recognition.model import ClassLearner
from mocapclass.library.pipeline import learn_class
from mocapclass.library.search import class_matches, describe, find_descriptions, read_description, search
from mocapclass.outputs.timeline import SVG, timeline_svg

DEFAULT = LearnedStore(ROOT / "learned")


@pytest.fixture
def library(tmp_path):
    folder = tmp_path / "captures"
    shutil.copytree(SAMPLES, folder, ignore=shutil.ignore_patterns("*.md", "*.csv"))
    return folder


def test_second_describe_of_an_unchanged_folder_recognizes_nothing(library):
    takes = len(list(library.rglob("*.bvh"))) + len(list(library.rglob("*.fbx")))
    first = describe([str(library)], DEFAULT)
    assert first["described"] == takes and first["up_to_date"] == 0 and not first["failed"]
    assert len(find_descriptions([str(library)])) == takes
    again = describe([str(library)], DEFAULT)
    assert again["described"] == 0 and again["up_to_date"] == takes
    touched = library / "m21_walk.bvh"
    later = os.path.getmtime(library / "m21_walk.bvh.mpeg7.xml") + 10
    os.utime(touched, (later, later))  # the take changed after its description
    assert describe([str(library)], DEFAULT)["described"] == 1


def test_search_cli_lines_json_filters_and_exit_status(library):
    out = run_cli("describe", "--store", ROOT / "learned", library)
    takes = len(list(library.rglob("*.bvh"))) + len(list(library.rglob("*.fbx")))  # 27 samples
    assert out.returncode == 0 and f"described {takes} takes" in out.stdout and takes >= 20, out.stdout + out.stderr
    found = run_cli("search", "walk", library)
    assert found.returncode == 0
    lines = found.stdout.splitlines()
    assert lines and all(len(line.split()) == 6 and line.split()[1] == "walk" and line.split()[4] == "s"
                         for line in lines)
    assert lines == sorted(lines, key=lambda line: (line.split()[0], int(line.split()[2].split("-")[0])))
    walk_takes = {r["file"] for r in sample_labels() if r["class"] == "walk"}
    assert walk_takes <= {os.path.basename(line.split()[0]) for line in lines}  # every walk sample is found
    records = [json.loads(line) for line in run_cli("search", "walk", "--json", library).stdout.splitlines()]
    assert len(records) == len(lines) and all(r["class"] == "walk" and r["end_s"] > r["start_s"] for r in records)
    middle = float(np.median([r["end_s"] - r["start_s"] for r in records]))
    for option, keep in (("--min-duration", lambda d: d >= middle), ("--max-duration", lambda d: d <= middle)):
        kept = [json.loads(line) for line in run_cli("search", "walk", "--json", option, str(middle),
                                                     library).stdout.splitlines()]
        assert kept and len(kept) < len(records) and all(keep(r["end_s"] - r["start_s"]) for r in kept)
    assert run_cli("search", "walk", "--min-score", "1.01", library).returncode == 1
    none = run_cli("search", "swim", library)
    assert none.returncode == 1 and none.stdout == ""
    empty = run_cli("search", "+", library)
    assert empty.returncode == 2 and "empty query" in empty.stderr and "Traceback" not in empty.stderr
    xpath = run_cli("search", "-", library, "--xpath", "//m:MotionSegment[m:MotionDescriptor/m:ClassName='jump']")
    assert xpath.returncode == 0 and "segment" in xpath.stdout


def test_a_nested_class_is_found_by_its_parents_name(tmp_path):
    walks = [str(sample(r["file"])) for r in sample_labels() if r["class"] == "walk"]
    store = LearnedStore(tmp_path / "store")
    store.save("walk", learn_class("walk", walks, cyclic=True)[0])
    store.save("walk/step_left", learn_class("walk/step_left", walks[:3], cyclic=True)[0])
    folder = tmp_path / "captures"
    folder.mkdir()
    for name in ("m21_walk.bvh", "xia_neutral_01_000.bvh"):
        shutil.copy(sample(name), folder / name)
    describe([str(folder)], store)
    hits = [h for path in find_descriptions([str(folder)]) for h in read_description(path)]
    found = search("walk", hits)
    assert {h.class_path for h in found} == {"walk", "walk/step_left"}
    assert {h.class_path for h in search("step_left", hits)} == {"walk/step_left"}
    assert {h.class_path for h in search("walk/step_left", hits)} == {"walk/step_left"}
    both = search("walk+step_left", hits)  # nested segments overlap their parent's
    assert both and all(h.class_path == "walk+step_left" for h in both)


def test_class_matching():
    assert class_matches("walk", "walk") and class_matches("walk/step_left", "walk")
    assert class_matches("walk/step_left", "step_left") and not class_matches("walking", "walk")
    assert not class_matches("run", "walk") and not class_matches("walk", "walk/step_left")


@pytest.mark.long
def test_search_walk_over_the_shared_descriptions(shared, tmp_path):
    with open(shared / "labels.csv", newline="") as f:
        labels = list(csv.DictReader(f))
    test = "cmu/cmu_131_01_start_walk_stop.bvh"
    rows = [r for r in labels if r["class"] in ("walk", "run", "jump") and r["file"].endswith(".bvh")
            and r["file"] != test]
    store = LearnedStore(tmp_path / "store")
    for name, model in ClassLearner(cyclic=("walk", "run")).fit(
            [read_features(str(shared / r["file"])) for r in rows], [r["class"] for r in rows]).models_.items():
        store.save(name, model)
    summary = describe([str(shared)], store, out=tmp_path / "descriptions", jobs=2)
    assert summary["described"] >= 200 and not summary["failed"]
    hits = [h for p in find_descriptions([str(tmp_path / "descriptions")]) for h in read_description(p)]
    walks = search("walk", hits)
    in_131 = [h for h in walks if h.take == str(shared / test)]
    assert in_131 and sum(h.last_frame - h.first_frame + 1 for h in in_131) >= 300  # walking: frames 108-800
    assert all(108 - 60 <= h.first_frame and h.last_frame <= 800 + 60 for h in in_131)
    run_only = {str(shared / r["file"]) for r in labels if r["class"] in ("run", "dash")}
    # no walking in a run, but for the first steps of a run from standing (Bandai run normal: 0.8 s)
    assert not [h for h in walks if h.take in run_only and h.end_s - h.start_s >= 1.0]


def _svg_of(result):
    svg = etree.fromstring(etree.tostring(timeline_svg(result)))  # serialises to valid XML and back
    assert svg.tag == f"{{{SVG}}}svg"
    lanes = {g.get("data-class"): g for g in svg.iter(f"{{{SVG}}}g") if g.get("class") == "lane"}
    return svg, lanes


def test_timeline_svg_shows_segments_scores_limits_and_unknown():
    result = DEFAULT.recognizer().recognize(read_features(str(sample("m21_walk.bvh"))))
    svg, lanes = _svg_of(result)
    assert set(lanes) == {"walk", "run", "jump", "unknown"}
    rects = [r for r in lanes["walk"].iter(f"{{{SVG}}}rect") if r.get("class") == "segment"]
    walks = [s for s in result.segments if s.class_path == "walk"]
    assert len(rects) == len(walks) >= 1
    for rect, segment in zip(rects, walks):
        assert float(rect.get("data-start-s")) == pytest.approx(segment.start_s, abs=1e-3)
        assert "walk" in rect.findtext(f"{{{SVG}}}title")
    curves = [p for p in svg.iter(f"{{{SVG}}}polyline") if p.get("class") == "score"]
    limits = [line for line in svg.iter(f"{{{SVG}}}line") if line.get("class") == "limit"]
    assert {c.get("data-class") for c in curves} == {"walk", "run", "jump"} and len(limits) == 3
    assert [t.text for t in svg.iter(f"{{{SVG}}}text") if t.get("class") == "tick"][:2] == ["0", "0.5"]


def test_plot_of_the_cmu_jumps_shows_the_jump_segments(shared, tmp_path):
    take = shared / "cmu" / "cmu_01_01_forward_jumps_turn_around.bvh"
    out = run_cli("recognize", take, "--store", ROOT / "learned", "--plot", tmp_path / "jumps.svg", "--json")
    assert out.returncode == 0, out.stderr
    record = json.loads(out.stdout)
    svg = etree.parse(str(tmp_path / "jumps.svg")).getroot()
    lanes = {g.get("data-class"): g for g in svg.iter(f"{{{SVG}}}g") if g.get("class") == "lane"}
    jumps = [r for r in lanes["jump"].iter(f"{{{SVG}}}rect") if r.get("class") == "segment"]
    expected = [s for s in record["segments"] if s["class"] == "jump"]
    assert len(jumps) == len(expected) >= 3
    assert np.allclose([float(r.get("data-start-s")) for r in jumps], [s["start_s"] for s in expected], atol=1e-3)


def test_plot_of_several_takes_needs_a_folder(tmp_path):
    two = [sample("m21_walk.bvh"), sample("xia_angry_13_000.bvh")]
    refused = run_cli("recognize", *two, "--plot", tmp_path / "x.svg")
    assert refused.returncode == 2 and "give a folder" in refused.stderr
    assert run_cli("recognize", *two, "--plot", tmp_path / "plots").returncode == 0
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["m21_walk.svg", "xia_angry_13_000.svg"]
