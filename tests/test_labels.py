"""Labels handed on: recognize --labels writes CSV, ELAN and CMX 3600 EDL files that their tools'
own readers take (ELAN's XML schema, OpenTimelineIO's CMX 3600 adapter), with the segments
recognize --json gives."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from lxml import etree

from conftest import SHARED, run_cli, sample
from mocapclass.labels import timecode, timecode_rate, timecode_step

TAKES = [sample("xia_neutral_01_000.bvh"), sample("cmu_01_01_forward_jumps_turn_around_frames720-879.bvh"),
         sample("snu_wd2_1foot_contact_run.bvh")]
LONG = SHARED / "cmu" / "cmu_01_01_forward_jumps_turn_around.bvh"  # 23 s: several jumps, turns between
EAF_SCHEMA = Path(__file__).parent / "schemas" / "EAFv3.0.xsd"


def _recognized(takes, labels: Path) -> dict[str, dict]:
    result = run_cli("recognize", "--json", "--labels", labels, *takes)
    assert result.returncode == 0, result.stderr
    assert f"labels: {labels}" in result.stderr or labels.suffix == ".eaf"
    return {record["file"]: record for record in map(json.loads, result.stdout.splitlines())}


def _takes():
    return TAKES + ([LONG] if LONG.is_file() else [])


def test_csv_rows_are_the_segments_of_recognize_json(tmp_path):
    labels = tmp_path / "labels.csv"
    records = _recognized(_takes(), labels)
    with open(labels, newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["take", "class", "start_frame_from_0", "end_frame_from_0_inclusive", "start_s", "end_s",
                             "fps", "score"]
    expected = [(file, s["class"], s["start_frame"], s["end_frame"]) for file, r in records.items()
                for s in r["segments"]]
    assert [(r["take"], r["class"], int(r["start_frame_from_0"]), int(r["end_frame_from_0_inclusive"]))
            for r in rows] == expected
    times = [(s["start_s"], s["end_s"], r["fps"]) for r in records.values() for s in r["segments"]]
    for row, (start_s, end_s, fps) in zip(rows, times):
        assert float(row["start_s"]) == pytest.approx(start_s, abs=1e-6)
        assert float(row["end_s"]) == pytest.approx(end_s, abs=1e-6)
        assert float(row["fps"]) == pytest.approx(fps, abs=1e-6)
    assert {r["class"] for r in rows} >= {"walk", "jump", "run"}


def test_eaf_files_are_valid_elan_documents_one_a_take(tmp_path):
    labels = tmp_path / "labels.eaf"
    records = _recognized(_takes(), labels)
    schema = etree.XMLSchema(etree.parse(str(EAF_SCHEMA)))
    written = sorted(tmp_path.glob("labels_*.eaf"))
    assert len(written) == len(records)
    for path in written:
        document = etree.parse(str(path))
        assert schema.validate(document), (path, schema.error_log)
        take = document.find("HEADER/PROPERTY[@NAME='mocapclass:take']").text
        slots = {s.get("TIME_SLOT_ID"): int(s.get("TIME_VALUE")) for s in document.iter("TIME_SLOT")}
        got = sorted((tier.get("TIER_ID"), slots[a.get("TIME_SLOT_REF1")], slots[a.get("TIME_SLOT_REF2")])
                     for tier in document.iter("TIER") for a in tier.iter("ALIGNABLE_ANNOTATION"))
        expected = sorted((s["class"], round(s["start_s"] * 1000), round(s["end_s"] * 1000))
                          for s in records[take]["segments"])
        assert got == expected


def test_edl_is_read_back_by_opentimelineio_with_the_segments(tmp_path):
    otio = pytest.importorskip("opentimelineio")
    labels = tmp_path / "labels.edl"
    records = _recognized(_takes(), labels)
    segments = [(file, r["fps"], s) for file, r in records.items() for s in r["segments"]]
    rate = timecode_rate([r["fps"] for r in records.values()])
    assert rate == 30 and labels.read_text().count("TIMECODE AT 30,") == len(segments)  # 120 and 30 fps takes
    timeline = otio.adapters.read_from_file(str(labels), adapter_name="cmx_3600", rate=rate)
    clips = list(timeline.find_clips())
    assert [c.name for c in clips] == [s["class"] for _, _, s in segments]
    for clip, (file, fps, s) in zip(clips, segments):
        step = timecode_step(fps, rate)
        assert clip.source_range.start_time.to_frames() == round(s["start_frame"] / step)
        assert clip.source_range.end_time_exclusive().to_frames() == max(round((s["end_frame"] + 1) / step),
                                                                          round(s["start_frame"] / step) + 1)
        assert f"SOURCE FILE: {file}" in clip.metadata["cmx_3600"]["comments"]


def test_timecode_counts_whole_frames_at_one_smpte_rate():
    assert timecode_rate([120.0]) == 60 and timecode_rate([120.005]) == 60  # as BVH frame times round
    assert timecode_rate([120.0, 30.0]) == 30 and timecode_rate([100.0]) == 50 and timecode_rate([72.0]) == 24
    assert timecode_rate([29.97]) == 30 and timecode_step(29.97, 30) == 1.0  # counted as 30, non-drop
    assert timecode_rate([90.0]) == 30 and timecode_step(44.0, 48) == pytest.approx(44 / 48)
    assert timecode_step(120.005, 30) == 4.0
    assert timecode(0, 30) == "00:00:00:00" and timecode(30 * 3661 + 29, 30) == "01:01:01:29"


def test_a_labels_file_of_no_known_kind_is_refused_before_anything_is_done(tmp_path):
    result = run_cli("recognize", "--labels", tmp_path / "labels.txt", TAKES[0])
    assert result.returncode == 2 and not result.stdout
    assert result.stderr.count("\n") == 1 and ".csv, .eaf, .edl" in result.stderr
    assert not list(tmp_path.iterdir())
    (tmp_path / "a_file").write_text("")
    result = run_cli("recognize", "--labels", tmp_path / "a_file" / "labels.csv", TAKES[0])
    assert result.returncode == 2 and "a_file" in result.stderr and "Traceback" not in result.stderr
