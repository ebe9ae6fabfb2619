"""Annotation files: export validates against the DTD, reads back, and honours the user's edits."""

from __future__ import annotations

import os
import shutil

import pytest
from lxml import etree

from conftest import run_cli, sample
from mocapclass import MocapFormatError, read_bvh
from mocapclass.io.annotation import DTD_NAME, annotation_path, export_annotation, read_annotation
from mocapclass.io.takes import read_take
from mocapclass.body.canonical import CORE_JOINTS, map_joints

BANDAI = sample("dataset-1_walk_normal_001.bvh")


def _validate(xml_path):
    """Validate with lxml against the DTD written beside the file, as the file's DOCTYPE says."""
    tree = etree.parse(str(xml_path))
    assert tree.docinfo.system_url == DTD_NAME
    dtd = etree.DTD(str(xml_path.parent / DTD_NAME))
    assert dtd.validate(tree), dtd.error_log
    return tree


def test_export_writes_valid_xml_with_structure_and_mapping(tmp_path):
    xml_path = export_annotation(read_bvh(BANDAI), tmp_path / "take.xml")
    tree = _validate(xml_path)
    structure = tree.find("structure")
    assert len(structure.findall(".//node")) == 22
    assert len(structure.findall(".//end_site")) == 5
    hips = structure.find(".//node[@name='Hips']")
    assert hips.get("channels").split()[3:] == ["Zrotation", "Xrotation", "Yrotation"]
    assert hips.get("offset") == "0 93.9241 -3"
    annotated = {n.get("annotation"): n.get("name") for n in tree.find("annotation")}
    assert set(CORE_JOINTS) <= set(annotated)
    assert annotated["left_thigh"] == "UpperLeg_L"
    root = tree.getroot()
    assert root.get("up_axis") == "+Y" and root.get("frames") == "195"
    # the take's path is recorded relative to the annotation file
    assert os.path.normpath(tmp_path / root.get("source")) == os.path.normpath(BANDAI)


def test_empty_keeps_the_thesis_behaviour(tmp_path):
    xml_path = export_annotation(read_bvh(BANDAI), tmp_path / "take.xml", empty=True)
    tree = _validate(xml_path)
    assert len(tree.find("annotation")) == 0
    assert read_annotation(xml_path).joints == {}


def test_read_back_gives_the_mapping(tmp_path):
    scene = read_bvh(BANDAI)
    xml_path = export_annotation(scene, tmp_path / "take.xml")
    loaded, mapping = read_take(xml_path)
    assert mapping.joints == map_joints(scene).joints
    assert loaded.skeleton.names == scene.skeleton.names
    assert set(mapping.methods.values()) == {"annotation"}


def test_user_edits_are_honoured(tmp_path):
    xml_path = export_annotation(read_bvh(BANDAI), tmp_path / "take.xml")
    tree = etree.parse(str(xml_path))
    annotation = tree.find("annotation")
    for node in list(annotation):
        if node.get("annotation") == "left_toe":
            annotation.remove(node)  # the user does not care about toes
        elif node.get("annotation") == "spine":
            node.set("annotation", "lower_back")  # a name of the user's own
    extra = etree.SubElement(annotation, "node", name="joint_Root", annotation="ground")
    extra.tail = "\n"
    tree.write(str(xml_path), xml_declaration=True, encoding="UTF-8")
    _, mapping = read_take(xml_path)
    assert "left_toe" not in mapping.joints and "Toes_L" in mapping.unmapped
    assert mapping.joints["lower_back"] == "Spine" and "spine" not in mapping.joints
    assert mapping.joints["ground"] == "joint_Root"


def test_annotation_moves_with_its_take(tmp_path):
    """The recorded path is relative, so a folder with take + annotation can move."""
    folder = tmp_path / "a"
    folder.mkdir()
    shutil.copy(BANDAI, folder / BANDAI.name)
    export_annotation(read_bvh(folder / BANDAI.name), annotation_path(folder / BANDAI.name))
    moved = shutil.move(str(folder), str(tmp_path / "b"))
    scene, mapping = read_take(annotation_path(os.path.join(moved, BANDAI.name)))
    assert scene.source_path == os.path.join(moved, BANDAI.name)
    assert mapping.missing_core == []


@pytest.mark.parametrize("old, new, what, at", [
    ('<node name="UpperLeg_L" annotation="left_thigh"/>', '<node name="NoSuchJoint" annotation="left_thigh"/>',
     "annotated node 'NoSuchJoint' is not in <structure>", "NoSuchJoint"),
    ('<node name="UpperLeg_R" annotation="right_thigh"/>', '<node name="UpperLeg_R" annotation="left_thigh"/>',
     "annotation 'left_thigh' given twice", 'name="UpperLeg_R" annotation'),
    # libxml2 checks an element's content at the element, here <annotation>
    ('<node name="Hips" annotation="hips"/>', '<node name="Hips" annotation="hips"/><end_site offset="0 0 0"/>',
     "does not match motion_annotation.dtd", "<annotation>"),
    ('<annotation>', '<annotation><oops>', "not well-formed XML", None),
])
def test_bad_annotation_names_file_and_line(tmp_path, old, new, what, at):
    xml_path = export_annotation(read_bvh(BANDAI), tmp_path / "take.xml")
    text = xml_path.read_text()
    assert old in text
    xml_path.write_text(text.replace(old, new, 1))
    with pytest.raises(MocapFormatError) as info:
        read_take(xml_path)
    assert what in info.value.what
    assert info.value.path == str(xml_path)
    assert info.value.line is not None
    if at is not None:  # for broken XML libxml2 reports where it noticed, which may be later
        lines = xml_path.read_text().splitlines()
        assert info.value.line == next(i + 1 for i, line in enumerate(lines) if at in line)
    result = run_cli("info", xml_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.startswith(f"mocapclass: error: {xml_path}:")


def test_entities_are_not_expanded(tmp_path):
    xml_path = export_annotation(read_bvh(BANDAI), tmp_path / "take.xml")
    secret = tmp_path / "secret.txt"
    secret.write_text("top secret")
    text = xml_path.read_text().replace(
        f'<!DOCTYPE motion_annotation SYSTEM "{DTD_NAME}">',
        f'<!DOCTYPE motion_annotation [<!ENTITY x SYSTEM "file://{secret}">]>')
    text = text.replace('annotation="hips"', 'annotation="&x;"')
    xml_path.write_text(text)
    try:
        annotation = read_annotation(xml_path)
    except MocapFormatError:
        return  # refusing the file is fine too
    assert "top secret" not in "".join(annotation.joints)
