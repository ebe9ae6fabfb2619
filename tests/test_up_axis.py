"""The world's up axis where the motion cannot tell it (issue 45, item 6): given by the user for
every take (``--up``, ``Reading(up=)``, ``Classifier(up=)``) or for one take by its annotation
file's ``up_axis``, over the one found from the motion (the head above the feet over the take,
which a crawl or a lying body breaks)."""

from __future__ import annotations

import json

import pytest

from conftest import SAMPLES, run_cli
from mocapclass.errors import MocapFormatError
from mocapclass.io.reading import Reading
from mocapclass.io.takes import read_take

TAKE = SAMPLES / "dataset-1_walk_normal_001.bvh"  # a Bandai walk: +Y up, found from the motion


def test_the_up_the_motion_shows_unless_told_otherwise():
    assert read_take(TAKE)[1].up_axis == "+Y"
    assert read_take(TAKE, Reading(up="z"))[1].up_axis == "+Z"
    assert read_take(TAKE, Reading(up="-x"))[1].up_axis == "-X"
    with pytest.raises(ValueError, match=r"up axis: one of \+X, -X, \+Y, -Y, \+Z, -Z, got 'W'"):
        Reading(up="W")


def test_an_annotation_s_up_axis_is_the_take_s(tmp_path):
    """export writes the up it found; an edited up_axis is what the take is read with (it was
    written but not read before), --up over it; a value that is no axis names the file and line."""
    xml = tmp_path / "walk.bvh.xml"
    (tmp_path / "walk.bvh").write_bytes(TAKE.read_bytes())
    assert run_cli("export", tmp_path / "walk.bvh", "--out", tmp_path).returncode == 0
    text = xml.read_text()
    assert 'up_axis="+Y"' in text
    assert read_take(xml)[1].up_axis == "+Y"
    xml.write_text(text.replace('up_axis="+Y"', 'up_axis="-Z"'))
    assert read_take(xml)[1].up_axis == "-Z"
    info = json.loads(run_cli("info", xml, "--json").stdout)
    assert info["up_axis"] == "-Z"
    assert json.loads(run_cli("info", xml, "--json", "--up", "+X").stdout)["up_axis"] == "+X"
    xml.write_text(text.replace('up_axis="+Y"', 'up_axis="sideways"'))
    with pytest.raises(MocapFormatError, match="up axis: one of"):
        read_take(xml)
    done = run_cli("info", xml)
    assert done.returncode == 2 and "walk.bvh.xml" in done.stderr and "Traceback" not in done.stderr


def test_up_decides_what_a_take_is(tmp_path):
    """A real walk read with its own up is a walk; told a wrong up (the body on its side), its
    features are of a body lying down and it is no walk: the option reaches recognition. A bad
    --up is the option's one-line error (exit 2)."""
    right = json.loads(run_cli("recognize", TAKE, "--json", "--up", "+Y").stdout)
    assert right == json.loads(run_cli("recognize", TAKE, "--json").stdout)
    assert right["best"]["class"] == "walk"
    wrong = json.loads(run_cli("recognize", TAKE, "--json", "--up", "+X").stdout)
    assert (wrong["best"] or {}).get("class") != "walk"
    bad = run_cli("recognize", TAKE, "--up", "W")
    assert bad.returncode == 2 and "--up" in bad.stderr and "Traceback" not in bad.stderr
