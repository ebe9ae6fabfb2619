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
from mocapclass.outputs.labels import timecode, timecode_rate, timecode_step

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
                             "fps", "score", "parts"]
    expected = [(file, s["class"], s["start_frame"], s["end_frame"], "+".join(s["parts"])) for file, r in records.items()
                for s in r["segments"]]
    assert [(r["take"], r["class"], int(r["start_frame_from_0"]), int(r["end_frame_from_0_inclusive"]), r["parts"])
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


# --- learn --labels: the label files read back ---------------------------------------------------

SAMPLES = sample("m21_walk.bvh").parent


def _store_files(store: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(store.iterdir()) if p.is_file()}


def test_recognize_labels_edited_then_learned_is_a_round_trip_on_real_takes(tmp_path):
    """recognize --labels (shipped model) -> rename jump to hop, delete a row, mark a stretch by
    hand -> learn --labels into a new store -> a jump take none of the rows came from is a hop."""
    held_out = sample("snu_wd2_short_broad_jump.bvh")
    takes = [p for p in sorted(SAMPLES.glob("*.bvh")) if p != held_out]
    labels = tmp_path / "labels.csv"
    assert run_cli("recognize", "--labels", labels, *takes).returncode == 0
    with open(labels, newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["class"] for r in rows} == {"walk", "run", "jump"}
    for r in rows:
        r["class"] = "hop" if r["class"] == "jump" else r["class"]
        for stale in ("start_s", "end_s", "fps", "score"):
            del r[stale]  # a spreadsheet user may drop the columns learn does not read
    dropped = next(r for r in rows if r["class"] == "walk")
    rows.remove(dropped)
    rows.append({"take": str(sample("m21_walk.bvh")), "class": "walk", "start_frame_from_0": "20",
                 "end_frame_from_0_inclusive": "140"})
    with open(labels, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    store = tmp_path / "store"
    result = run_cli("learn", "--labels", labels, "--store", store, "--cyclic-classes", "walk,run")
    assert result.returncode == 0, result.stderr
    counts = {c: sum(r["class"] == c for r in rows) for c in ("hop", "run", "walk")}
    for cls, count in counts.items():
        assert f"{cls}: {count} stretch" in result.stdout
    listed = json.loads(run_cli("classes", "--json", "--store", store).stdout)
    assert {c["class"]: c["cyclic"] for c in listed} == {"hop": False, "run": True, "walk": True}
    result = run_cli("recognize", "--json", "--store", store, held_out)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["best"]["class"] == "hop"


def test_an_elan_document_is_learned_from_its_tiers_with_the_take_it_names_or_take(tmp_path):
    take = sample("m21_jump-across.bvh")
    document = tmp_path / "jump.eaf"
    assert run_cli("recognize", "--labels", document, take).returncode == 0
    store = tmp_path / "store"
    result = run_cli("learn", "--labels", document, "--store", store)
    assert result.returncode == 0, result.stderr
    learned = {c["class"] for c in json.loads(run_cli("classes", "--json", "--store", store).stdout)}
    tiers = {t.get("TIER_ID") for t in etree.parse(str(document)).iter("TIER")}
    assert learned == tiers and "jump" in learned
    moved = tmp_path / "elsewhere.bvh"  # the document names a take that is no longer there
    moved.write_bytes(take.read_bytes())
    text = document.read_text().replace(str(take), str(tmp_path / "gone.bvh"))
    document.write_text(text)
    result = run_cli("learn", "--labels", document, "--store", tmp_path / "other")
    assert result.returncode == 2 and "gone.bvh" in result.stderr and "nothing learned" in result.stderr
    assert not (tmp_path / "other").exists()
    result = run_cli("learn", "--labels", document, "--take", moved, "--store", tmp_path / "other")
    assert result.returncode == 0, result.stderr


def test_bad_label_rows_are_each_named_and_nothing_is_learned(tmp_path):
    store = tmp_path / "store"
    assert run_cli("learn", "walk", sample("m21_walk.bvh"), "--store", store).returncode == 0
    before = _store_files(store)
    labels = tmp_path / "bad.csv"
    walk = sample("m21_walk.bvh")
    labels.write_text("take,class,start_frame_from_0,end_frame_from_0_inclusive\n"
                      f"{walk},walk,0,100\n"            # line 2: fine
                      f"{tmp_path / 'missing.bvh'},walk,0,100\n"  # 3: no such take
                      f"{walk},walk,10,99999\n"         # 4: past the take's last frame
                      f"{walk},walk,ten,20\n"           # 5: not a number
                      f"{walk},,1,10\n"                 # 6: no class
                      f"{walk},a b,1,10\n"              # 7: not a class name
                      f"{walk},run,30,20\n")            # 8: ends before it starts
    result = run_cli("learn", "--labels", labels, "--store", store)
    assert result.returncode == 2 and not result.stdout and "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("mocapclass: error: ")]
    assert [int(line.split(f"{labels}:")[1].split(":")[0]) for line in errors[:-1]] == [3, 4, 5, 6, 7, 8]
    assert "missing.bvh" in errors[0] and "0-161" in errors[1] and "nothing learned (6 rows" in errors[-1]
    assert _store_files(store) == before
    for argv, why in ((["learn", "--labels", labels, "walk", walk], "no CLASS or FILE"),
                      (["learn", "--labels", labels, "--take", walk], "--take is for an ELAN"),
                      (["learn", "--labels", tmp_path / "none.csv"], "no such file"),
                      (["learn", "--labels", tmp_path / "x.txt"], ".csv or .eaf"),
                      (["learn"], "give a class and its takes"),
                      (["learn", "walk"], "no takes given")):
        result = run_cli(*argv, "--store", store)
        assert result.returncode == 2 and why in result.stderr and "Traceback" not in result.stderr, result.stderr
    (tmp_path / "header.csv").write_text("file,label\nx.bvh,walk\n")
    result = run_cli("learn", "--labels", tmp_path / "header.csv", "--store", store)
    assert result.returncode == 2 and "header.csv:1: no column" in result.stderr
    assert _store_files(store) == before


def test_the_python_api_learns_a_label_file_as_the_command_does(tmp_path):
    import mocapclass

    labels = tmp_path / "labels.csv"
    takes = [sample("m21_walk.bvh"), sample("xia_neutral_01_000.bvh"), sample("snu_wd2_long_broad_jump.bvh"),
             sample("cmu_01_01_forward_jumps_turn_around_frames160-319.bvh")]
    assert run_cli("recognize", "--labels", labels, *takes).returncode == 0
    classifier = mocapclass.Classifier(cyclic={"walk"}).fit_labels(labels)
    assert set(classifier.models_) == {"walk", "jump"} and classifier.models_["walk"].cyclic
    assert classifier.recognize(sample("m21_female-walk.bvh")).best.cls == "walk"
    with open(labels, "a") as f:
        f.write(f"{takes[0]},walk,0,5000\n")
    with pytest.raises(mocapclass.LabelsError, match=r"labels.csv:\d+: frames 0-5000 are not in"):
        mocapclass.Classifier().fit_labels(labels)
