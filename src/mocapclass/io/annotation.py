"""Annotation files (thesis function 0): a take's node tree in XML, and the joints the user marks.

``<structure>`` lists the scene's nodes; ``<annotation>`` holds copies of the nodes that matter,
each with an ``annotation`` attribute giving its unified (canonical) name. ``export`` fills
``<annotation>`` with the automatic canonical mapping; the user may rename or delete entries, and
reading the file back honours those edits.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from ..body.canonical import CANONICAL_JOINTS, CORE_JOINTS, JointMapping, map_joints, parse_up
from ..errors import MocapFormatError
from .files import ensure_dtd, read_valid_xml, write_atomic
from .reading import split_member
from ..body.scene import Scene, stated_rate

DTD_NAME = "motion_annotation.dtd"
ANNOTATION_SUFFIX = ".xml"


def annotation_path(take_path: str | os.PathLike, out_dir: str | os.PathLike | None = None) -> Path:
    """Where ``export`` writes a take's annotation: ``FILE.xml`` beside the take or in ``out_dir``."""
    take = Path(take_path)
    return Path(out_dir or take.parent) / (take.name + ANNOTATION_SUFFIX)


def _format_vector(values) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def annotation_tree(scene: Scene, xml_path: str | os.PathLike, mapping: JointMapping | None) -> etree._ElementTree:
    """The annotation document for ``scene`` as it will be written at ``xml_path``."""
    skeleton = scene.skeleton
    xml_dir = os.path.dirname(os.path.abspath(xml_path))
    source = os.path.relpath(os.path.abspath(scene.source_path), xml_dir).replace(os.sep, "/")
    root = etree.Element("motion_annotation", source=source,
                         format=os.path.splitext(split_member(scene.source_path)[0])[1].lstrip(".").lower() or "bvh",
                         frames=str(scene.motion.frame_count), frame_time=f"{scene.motion.frame_time_s:.9g}")
    if mapping is not None and mapping.up_axis:
        root.set("up_axis", mapping.up_axis)
    structure = etree.SubElement(root, "structure")
    elements: dict[int, etree._Element] = {}
    for j, name in enumerate(skeleton.names):
        parent = skeleton.parents[j]
        elements[j] = etree.SubElement(elements[parent] if parent >= 0 else structure, "node", name=name,
                                       channels=" ".join(skeleton.channels[j]),
                                       offset=_format_vector(skeleton.offsets[j]))
    for parent, offset in zip(skeleton.end_site_parents, skeleton.end_site_offsets):
        etree.SubElement(elements[int(parent)], "end_site", offset=_format_vector(offset))
    annotation = etree.SubElement(root, "annotation")
    if mapping is not None:
        for canonical, joint in mapping.joints.items():
            etree.SubElement(annotation, "node", name=joint, annotation=canonical)
    return etree.ElementTree(root)


def export_annotation(scene: Scene, xml_path: str | os.PathLike, *, empty: bool = False,
                      mapping: JointMapping | None = None) -> Path:
    """Write the annotation file for ``scene`` and its DTD beside it; return the XML path.

    ``<annotation>`` gets the automatic canonical mapping unless ``empty`` (the thesis's behaviour).
    """
    xml_path = Path(xml_path)
    if not empty and mapping is None:
        mapping = map_joints(scene)
    tree = annotation_tree(scene, xml_path, None if empty else mapping)
    data = etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True,
                          doctype=f'<!DOCTYPE motion_annotation SYSTEM "{DTD_NAME}">')
    ensure_dtd(xml_path.parent, DTD_NAME)
    write_atomic(xml_path, data)
    return xml_path


@dataclass
class Annotation:
    """What an annotation file says: the take it describes and the user's joint mapping."""

    path: str
    source_path: str  # the take, resolved against the annotation file's folder
    joints: dict[str, str]  # unified name -> joint name, in file order
    structure_names: list[str]
    up_axis: str | None = None  # the world's up axis as the file gives it (export writes the one found)
    # a marker file's (format c3d) unified names given to several nodes: the joint is their centre
    centres: dict[str, list[str]] = field(default_factory=dict)


MARKER_FORMATS = ("c3d",)  # files of markers, where a joint may be the centre of several


def read_annotation(path: str | os.PathLike) -> Annotation:
    """Parse and validate an annotation file; raise :class:`MocapFormatError` naming the line. In
    the annotation of a marker file (:data:`MARKER_FORMATS`), one unified name given to several
    nodes makes that joint their centre (:attr:`Annotation.centres`), and a node may be in several
    joints; elsewhere both are refused."""
    path = os.fspath(path)
    tree = read_valid_xml(path, DTD_NAME)
    root = tree.getroot()
    structure_names = [n.get("name") for n in root.find("structure").iter("node")]
    joints: dict[str, str] = {}
    joint_lines: dict[str, int] = {}
    centres: dict[str, list[str]] = {}
    markers = root.get("format", "").lower() in MARKER_FORMATS  # where a joint may be several markers' centre
    for node in root.find("annotation").iter("node"):
        unified, name = node.get("annotation"), node.get("name")
        if not unified:
            continue  # copied but not named yet: not part of the mapping
        if name not in structure_names:
            raise MocapFormatError(path, node.sourceline, f"annotated node {name!r} is not in <structure>")
        if unified in joints and not markers:
            raise MocapFormatError(path, node.sourceline,
                                   f"annotation {unified!r} given twice (also to {joints[unified]!r})")
        if name in joint_lines and not markers:  # a marker may be in several joints' centres
            raise MocapFormatError(path, node.sourceline,
                                   f"node {name!r} annotated twice (first at line {joint_lines[name]})")
        if unified in joints:
            centres.setdefault(unified, [joints[unified]]).append(name)
        else:
            joints[unified] = name
        joint_lines[name] = node.sourceline
    source = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), root.get("source")))
    up = root.get("up_axis")
    if up is not None:
        try:
            up = parse_up(up)
        except ValueError as exc:
            raise MocapFormatError(path, root.sourceline, str(exc)) from None
    return Annotation(path, source, joints, structure_names, up, centres)


def take_info(scene: Scene, mapping: JointMapping) -> dict:
    """What ``mocapclass info`` reports about a take: size, timing, up axis, mapping coverage, repairs."""
    motion = scene.motion
    fps = stated_rate(motion.frame_time_s)  # as the file states it: 30, not 30.00003
    return {
        "file": scene.source_path,
        "frames": motion.frame_count,
        "frame_rate_hz": round(fps, 6),
        "duration_s": round(motion.frame_count / fps, 6),
        "joints": scene.skeleton.joint_count,
        "end_sites": len(scene.skeleton.end_site_parents),
        "up_axis": mapping.up_axis,
        "canonical_mapped": sum(c in mapping.joints for c in CANONICAL_JOINTS),
        "canonical_total": len(CANONICAL_JOINTS),
        "core_mapped": sum(c in mapping.joints for c in CORE_JOINTS),
        "core_total": len(CORE_JOINTS),
        "missing_core": mapping.missing_core,
        "unmapped_joints": mapping.unmapped,
        "mapping": mapping.joints,
        "repairs": list(getattr(scene, "warnings", [])),  # what a tolerant read repaired, one line each
        "takes": list(scene.contents),  # a file's takes where it holds several (FILE#NAME reads one)
    }
