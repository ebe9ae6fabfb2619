"""Every file of the compatibility corpus (tests/compat) behaves as its manifest row says."""

from __future__ import annotations

import csv
import warnings
from pathlib import Path

import pytest

from mocapclass.io.takes import read_take
from mocapclass.body.canonical import SIDES, name_side
from mocapclass.errors import MocapFormatError
from mocapclass.body.features import extract_features

CORPUS = Path(__file__).parent / "compat"
ROWS = list(csv.DictReader(open(CORPUS / "MANIFEST.csv", encoding="utf-8")))


def test_manifest_lists_every_file_once():
    listed = [r["file"] for r in ROWS]
    assert len(listed) == len(set(listed))
    assert sorted(listed) == sorted(p.name for p in (CORPUS / "files").iterdir())
    for r in ROWS:
        assert r["source"] and len(r["commit"]) == 40 and r["path"] and r["licence"], r["file"]


@pytest.mark.parametrize("row", ROWS, ids=[r["file"] for r in ROWS])
def test_file_behaves_as_listed(row):
    path = CORPUS / "files" / row["file"]
    expect, _, kind = row["expect"].partition(";")
    verdict, _, text = expect.partition(":")
    if verdict == "error":
        with pytest.raises(MocapFormatError) as caught:
            read_take(path)
        message = str(caught.value)
        assert text in message and "\n" not in message and message.startswith(str(path))
        return
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        scene, mapping = read_take(path)
    repairs = getattr(scene, "warnings", [])
    if verdict == "ok":
        assert repairs == []
    else:
        assert verdict == "warn" and any(text in w for w in repairs), repairs
    assert scene.motion.frame_count >= 1
    if kind == "partial":  # a body part only (a Second Life pose for the arms): the missing limbs are named
        assert mapping.missing_core
        with pytest.raises(MocapFormatError, match="joints not found: "):
            extract_features(scene, mapping)
    elif kind != "nonhuman":
        assert mapping.missing_core == []
        for canonical, joint in mapping.joints.items():  # a side the name states is the side mapped
            side = name_side(joint)
            assert side is None or not canonical.startswith(SIDES) or canonical.startswith(side), (canonical, joint)
        assert len(extract_features(scene, mapping).values) >= 1  # a one-frame pose too: held still
