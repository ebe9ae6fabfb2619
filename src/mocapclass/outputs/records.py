"""Recognition results as text (one line per segment, the thesis's style), JSON lines, and MPEG-7."""

from __future__ import annotations

import json
import os
from pathlib import Path

from lxml import etree

from ..body.layout import PART_ALIASES
from ..io.files import ensure_dtd, write_atomic
from ..io.reading import member_name
from ..recognition.results import Recognition

MPEG7_NAMESPACE = "urn:mpeg:mpeg7:schema:2001"
XSI_NAMESPACE = "http://www.w3.org/2001/XMLSchema-instance"
MPEG7_DTD = "mpeg7_motion.dtd"
MPEG7_SUFFIX = ".mpeg7.xml"  # a take's description: <take name>.mpeg7.xml


def take_file_name(take: str, suffix: str, names: set[str]) -> str:
    """The file a take's page or picture gets in a folder: ``TAKE`` + ``suffix`` (``walk.bvh`` ->
    ``walk.html``, ``walk.svg``), numbered where another take of that name took it; added to ``names``."""
    name = member_name(take, stem=True) + suffix
    while name in names:  # takes of one name in several folders
        name = f"{Path(name).stem}_{len(names)}{suffix}"
    names.add(name)
    return name


def counted(count: int, word: str, plural: str | None = None) -> str:
    """``1 step``, ``2 steps``: a count and its noun in the number it takes."""
    return f"{count} {word if count == 1 else plural or word + 's'}"


def text_lines(result: Recognition, verbose: bool = False) -> list[str]:
    """``take: walk (score 0.83) ...`` then ``  walk from: 8 to: 56  (0.27-1.87 s)  score 0.83``."""
    if result.best:
        head = f"{result.source}: {result.best.cls} (score {result.best.score:.2f})"
    elif result.coverage:  # segments were found, but none covers enough of the take to name it
        top = max(result.coverage, key=result.coverage.get)
        head = f"{result.source}: unknown (most: {top} over {result.coverage[top]:.0%} of the moving frames)"
    else:
        closest = max(result.class_scores, key=result.class_scores.get)
        head = (f"{result.source}: unknown (closest {closest} {result.class_scores[closest]:.2f}, "
                f"limit {result.limits[closest]:.2f})")
    lines = [f"{head}, {result.frames} frames, {result.duration_s:.2f} s, {counted(result.unknown_frames, 'frame')} unknown"]
    layered = composed(result)
    for s in result.segments:
        indent = "  " * (1 + s.class_path.count("/"))
        steps = f", {counted(s.details['steps'], 'step')}" if "steps" in s.details else ""
        parts = f", on {'+'.join(s.parts)}" if layered and s.parts and "/" not in s.class_path else ""
        lines.append(f"{indent}{s.class_path} from: {s.start_frame} to: {s.end_frame}  "
                     f"({s.start_s:.2f}-{s.end_s:.2f} s)  score {s.score:.2f}{steps}{parts}")
        if verbose:
            lines.append(f"{indent}  ({s.why or 'found by its windows: the score is their best over it'})")
    if verbose:
        lines.append("  per class: " + ", ".join(
            f"{n} best {result.class_scores[n]:.2f} limit {result.limits[n]:.2f} p {result.probabilities[n]:.2f}"
            for n in result.class_scores))
        lines += [f"  best: {result.best_reason}"] if result.best_reason else []
        lines += [f"  not {name}: {reason}" for name, reason in result.reasons.items()]
    return lines


def composed(result: Recognition) -> bool:
    """Whether two top-level segments of different classes overlap (walking while waving): then the
    text names each segment's body parts."""
    top = sorted((s for s in result.segments if "/" not in s.class_path), key=lambda s: s.start_frame)
    return any(b.start_frame <= a.end_frame and a.class_path != b.class_path for i, a in enumerate(top) for b in top[i + 1:])


def json_record(result: Recognition) -> dict:
    """The JSON object of one take (keys fixed by the CLI contract)."""
    return {
        "file": result.source,
        "frames": result.frames,
        "fps": round(result.fps, 6),
        "duration_s": round(result.duration_s, 6),
        "best": {"class": result.best.cls, "score": round(result.best.score, 6)} if result.best else None,
        "segments": [{"class": s.class_path, "start_frame": s.start_frame, "end_frame": s.end_frame,
                      "start_s": round(s.start_s, 6), "end_s": round(s.end_s, 6), "score": round(s.score, 6),
                      "parts": list(s.parts)}
                     for s in result.segments],
        "unknown_frames": result.unknown_frames,
    }


def json_line(result: Recognition, store: str | None = None) -> str:
    """:func:`json_record` as one line; ``store``: the learned store it was recognized with, as the
    record's last key."""
    record = json_record(result)
    if store is not None:
        record["store"] = store
    return json.dumps(record, separators=(", ", ": "))


def error_line(path: str, message: str) -> str:
    return json.dumps({"file": path, "error": message})


def _media_time(start_frame: int, frames: int, fps: float):
    """MPEG-7 media time: a start point and a duration, counted in frames of the take's rate."""
    rate = max(1, int(round(fps)))
    seconds, frame = divmod(start_frame, rate) if abs(fps - rate) < 1e-3 else (int(start_frame / fps), 0)
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    point = f"T{hours:02d}:{minutes:02d}:{secs:02d}:{frame}F{rate}"
    whole, extra = divmod(frames, rate)
    return point, f"PT{whole}S{extra}N{rate}F"


def mpeg7_tree(result: Recognition, take_path_text: str) -> etree._ElementTree:
    """An MPEG-7 description of the take: per segment a media time and a nested motion descriptor."""
    nsmap = {None: MPEG7_NAMESPACE, "xsi": XSI_NAMESPACE}
    root = etree.Element("Mpeg7", nsmap=nsmap)
    description = etree.SubElement(root, "Description")
    description.set(f"{{{XSI_NAMESPACE}}}type", "ContentEntityType")
    content = etree.SubElement(description, "MultimediaContent")
    content.set(f"{{{XSI_NAMESPACE}}}type", "MultimediaType")
    media = etree.SubElement(content, "Multimedia", id="take")
    locator = etree.SubElement(media, "MediaLocator")
    etree.SubElement(locator, "MediaUri").text = take_path_text
    point, duration = _media_time(0, result.frames, result.fps)
    time = etree.SubElement(media, "MediaTime")
    etree.SubElement(time, "MediaTimePoint").text = point
    etree.SubElement(time, "MediaDuration").text = duration
    decomposition = etree.SubElement(media, "TemporalDecomposition")
    for number, segment in enumerate(s for s in result.segments if "/" not in s.class_path):
        _segment_element(decomposition, result, segment, f"segment{number + 1}")
    return etree.ElementTree(root)


def _segment_element(parent, result: Recognition, segment, ident: str):
    element = etree.SubElement(parent, "MotionSegment", id=ident)
    point, duration = _media_time(segment.start_frame, segment.frames, result.fps)
    time = etree.SubElement(element, "MediaTime")
    etree.SubElement(time, "MediaTimePoint").text = point
    etree.SubElement(time, "MediaDuration").text = duration
    descriptor = etree.SubElement(element, "MotionDescriptor", id=f"{ident}-motion")
    etree.SubElement(descriptor, "Action").text = segment.class_path.rsplit("/", 1)[-1]
    etree.SubElement(descriptor, "ClassName").text = segment.class_path
    etree.SubElement(descriptor, "Score").text = f"{segment.score:.4f}"
    # exact frames and seconds (the media time above rounds the rate to whole frames per second)
    for name, text in (("first_frame", str(int(segment.start_frame))), ("last_frame", str(int(segment.end_frame))),
                       ("start_s", f"{segment.start_s:.4f}"), ("end_s", f"{segment.end_s:.4f}")):
        etree.SubElement(descriptor, "Detail", name=name).text = text
    for name, value in segment.details.items():
        if name.endswith("_speed_leg_lengths_per_s") or name.startswith("speed"):
            continue
        etree.SubElement(descriptor, "Detail", name=name).text = f"{value:g}"
    parts = etree.SubElement(descriptor, "BodyPartDecomposition")
    for part in ("legs", "arms", "torso"):
        used = bool(set(segment.parts) & set(PART_ALIASES.get(part, (part,))))  # arms: either arm
        etree.SubElement(parts, "BodyPart", name=part, speed=f"{segment.details[f'{part}_speed_leg_lengths_per_s']:.4f}",
                         unit="leg lengths per second", used="true" if used else "false")
    etree.SubElement(descriptor, "MotionSpeed", unit="leg lengths per second").text = \
        f"{segment.details['speed_leg_lengths_per_s']:.4f}"
    # nested classes found inside this segment: general to specific, as in the thesis
    for number, inner in enumerate(s for s in result.segments if s.class_path.startswith(segment.class_path + "/")
                                   and s.class_path.count("/") == segment.class_path.count("/") + 1
                                   and segment.start_frame <= s.start_frame <= segment.end_frame):
        _segment_element(descriptor, result, inner, f"{ident}.{number + 1}")


def write_mpeg7(result: Recognition, out_dir: str | os.PathLike) -> Path:
    """Write ``<take name>.mpeg7.xml`` and its DTD into ``out_dir``; return the file's path."""
    out_dir = Path(out_dir)
    target = out_dir / (member_name(result.source) + MPEG7_SUFFIX)
    source = os.path.relpath(os.path.abspath(result.source), os.path.abspath(out_dir)).replace(os.sep, "/")
    tree = mpeg7_tree(result, source)
    ensure_dtd(out_dir, MPEG7_DTD)
    write_atomic(target, etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True,
                                        doctype=f'<!DOCTYPE Mpeg7 SYSTEM "{MPEG7_DTD}">'))
    return target
