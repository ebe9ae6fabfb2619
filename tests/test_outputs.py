"""Output formats: the text line, the JSON contract, MPEG-7 valid against the shipped DTD."""

from __future__ import annotations

import dataclasses
import json

import pytest
from lxml import etree

from conftest import SAMPLES, sample_labels
from mocapclass.store.learned import shipped_background
from mocapclass.library.pipeline import read_features
from mocapclass.store.learned import LearnedStore
from mocapclass.outputs.records import MPEG7_DTD, MPEG7_NAMESPACE, json_line, text_lines, write_mpeg7
from mocapclass.recognition.recognizer import Recognizer
from conftest import ROOT

KEYS = {"file", "frames", "fps", "duration_s", "best", "segments", "unknown_frames"}
SEGMENT_KEYS = {"class", "start_frame", "end_frame", "start_s", "end_s", "score", "parts"}


@pytest.fixture(scope="module")
def result():
    recognizer = LearnedStore(ROOT / "learned").recognizer()
    return recognizer.recognize(read_features(str(SAMPLES / "m21_walk.bvh")))


def test_json_contract(result):
    record = json.loads(json_line(result))
    assert set(record) == KEYS
    assert record["frames"] == 162 and record["fps"] == pytest.approx(60, abs=0.01)
    assert record["best"]["class"] == "walk" and 0 < record["best"]["score"] <= 1
    for segment in record["segments"]:
        assert set(segment) == SEGMENT_KEYS
        assert isinstance(segment["start_frame"], int) and segment["end_frame"] <= 161
        assert segment["parts"] == ["legs"]  # what the shipped walk is about: its legs, not its arm swing
    assert record["unknown_frames"] == 162 - sum(s["end_frame"] - s["start_frame"] + 1 for s in record["segments"])
    assert "\n" not in json_line(result)


def test_text_lines(result):
    lines = text_lines(result)
    assert lines[0].startswith(f"{result.source}: walk (score ")
    segment = result.segments[0]
    assert lines[1] == (f"  walk from: {segment.start_frame} to: {segment.end_frame}  "
                        f"({segment.start_s:.2f}-{segment.end_s:.2f} s)  score {segment.score:.2f}, "
                        f"{segment.details['steps']} steps")


def test_mpeg7_validates_and_describes_segments(result, tmp_path):
    path = write_mpeg7(result, tmp_path)
    tree = etree.parse(str(path))
    assert etree.DTD(str(tmp_path / MPEG7_DTD)).validate(tree)
    ns = {"m": MPEG7_NAMESPACE}
    assert tree.getroot().tag == f"{{{MPEG7_NAMESPACE}}}Mpeg7"
    segments = tree.findall(".//m:TemporalDecomposition/m:MotionSegment", ns)
    assert len(segments) == len(result.segments)
    first = segments[0]
    assert first.findtext("m:MotionDescriptor/m:ClassName", namespaces=ns) == "walk"
    assert first.findtext("m:MediaTime/m:MediaTimePoint", namespaces=ns) == "T00:00:00:0F60"
    assert first.find("m:MotionDescriptor/m:Detail[@name='steps']", ns) is not None
    assert float(first.findtext("m:MotionDescriptor/m:MotionSpeed", namespaces=ns)) > 0.5
    # XPath over descriptions, as the thesis intended
    assert tree.xpath("//m:MotionDescriptor[m:Action='walk']", namespaces=ns)


def test_nested_descriptors(tmp_path):
    from mocapclass.recognition.model import ClassLearner
    rows = [r for r in sample_labels() if r["class"] == "walk"]
    walks = [read_features(str(SAMPLES / r["file"])) for r in rows]
    models = ClassLearner(cyclic=True).fit(walks, ["walk"] * len(walks)).models_
    models["walk/fast"] = ClassLearner().fit(walks[-1:], ["walk/fast"]).models_["walk/fast"]
    result = Recognizer().fit(models, shipped_background()).recognize(read_features(str(SAMPLES / "snu_wd2_WalkForwardFast00.bvh")))
    assert any(s.class_path == "walk/fast" for s in result.segments)
    tree = etree.parse(str(write_mpeg7(result, tmp_path)))
    assert etree.DTD(str(tmp_path / MPEG7_DTD)).validate(tree)
    ns = {"m": MPEG7_NAMESPACE}
    inner = tree.xpath("//m:MotionDescriptor[m:ClassName='walk']/m:MotionSegment/m:MotionDescriptor/m:ClassName",
                       namespaces=ns)
    assert [e.text for e in inner] and all(e.text == "walk/fast" for e in inner)


def test_unknown_take_says_why(result):
    """A take without a best class says which class covered most of it, when some segment was found,
    else the closest class's score and limit."""
    covered = dataclasses.replace(result, best=None, coverage={"walk": 0.31, "run": 0.05})
    assert "unknown (most: walk over 31% of the moving frames)" in text_lines(covered)[0]
    nothing = dataclasses.replace(result, best=None, segments=[], coverage={})
    closest = max(result.class_scores, key=result.class_scores.get)
    assert f"unknown (closest {closest} " in text_lines(nothing)[0]
    assert set(result.coverage) <= {"walk", "run", "jump"} and result.coverage["walk"] >= 0.4
