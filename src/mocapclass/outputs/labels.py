"""Segments handed on to the tools that use labels: a CSV table, ELAN's EAF, a CMX 3600 EDL.

The format is the one the file's extension names (:data:`LABEL_FORMATS`):

- ``.csv``: one row a segment of every take: take, class, first and last frame (counting from 0,
  the last inclusive: the header says so), start and end in seconds, the take's frame rate, score;
- ``.eaf`` (ELAN 3.0): one tier per class, one annotation a segment (its class, in milliseconds).
  An ELAN document belongs to one media file, so several takes give one document each, beside the
  named one: ``OUT_<take>.eaf``;
- ``.edl`` (CMX 3600, non-drop frame): one event a segment, the class as the clip name and the take
  in the source-file comment, the events one after the other on the record side. SMPTE timecode
  counts frames at 24, 25, 30, 48, 50 or 60 per second, one rate for the whole list: the highest
  that every take's rate is a multiple of (120 fps alone: 60, two of its frames to one; with a 30
  fps take: 30), else the nearest to the first take's, frames rounded to it; a comment beside each
  event keeps the take's own frames.

The CSV and ELAN files are read back too (:func:`read_labels`, what ``learn --labels`` learns
from): a CSV needs the columns take, class and the two frame columns (the others may be deleted
or left stale: the frames are the truth); an ELAN document gives its take by the
``mocapclass:take`` property, else its media descriptor, else ``take=`` (``--take``), and a tier
per class, an annotation a labelled stretch (its times: frames at the take's own rate).
"""

from __future__ import annotations

import csv
import datetime
import io
import os
import re
import urllib.parse
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from ..errors import MocapFormatError
from ..io.files import read_safe_xml, write_atomic
from ..recognition.results import Recognition
from ..io.takes import parse_take_spec

LABEL_FORMATS = (".csv", ".eaf", ".edl")
CSV_HEADER = ("take", "class", "start_frame_from_0", "end_frame_from_0_inclusive", "start_s", "end_s", "fps", "score",
              "parts")  # parts: the body parts of the segment's class, + between (read by no one: for the user)
TIMECODE_RATES = (60, 50, 48, 30, 25, 24)  # the SMPTE rates of whole frames an EDL can count in


def _rate(fps: float) -> str:
    return f"{fps:.6f}".rstrip("0").rstrip(".")


def check_labels_path(path: str | os.PathLike) -> None:
    """Refuse a labels file whose extension names no format, with a ValueError naming it."""
    if Path(path).suffix.lower() not in LABEL_FORMATS:
        raise ValueError(f"{path}: labels are written as {', '.join(LABEL_FORMATS)} (the extension says which)")


def _segments(result: Recognition):
    return sorted(result.segments, key=lambda s: (s.start_frame, s.class_path))


def labels_csv(results: list[Recognition]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_HEADER)
    for result in results:
        for s in _segments(result):
            writer.writerow([result.source, s.class_path, s.start_frame, s.end_frame, f"{s.start_s:.6f}",
                             f"{s.end_s:.6f}", _rate(result.fps), f"{s.score:.4f}", "+".join(s.parts)])
    return out.getvalue()


def labels_eaf(result: Recognition) -> bytes:
    """An ELAN 3.0 document of one take: a tier per class, an annotation per segment."""
    root = etree.Element("ANNOTATION_DOCUMENT", AUTHOR="mocapclass", FORMAT="3.0", VERSION="3.0",
                         DATE=datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat())
    root.set("{http://www.w3.org/2001/XMLSchema-instance}noNamespaceSchemaLocation",
             "http://www.mpi.nl/tools/elan/EAFv3.0.xsd")
    header = etree.SubElement(root, "HEADER", MEDIA_FILE="", TIME_UNITS="milliseconds")
    etree.SubElement(header, "PROPERTY", NAME="mocapclass:take").text = result.source
    etree.SubElement(header, "PROPERTY", NAME="mocapclass:fps").text = _rate(result.fps)
    order = etree.SubElement(root, "TIME_ORDER")
    segments = _segments(result)
    for k, s in enumerate(segments):
        for end, seconds in ((0, s.start_s), (1, s.end_s)):
            etree.SubElement(order, "TIME_SLOT", TIME_SLOT_ID=f"ts{2 * k + end + 1}",
                             TIME_VALUE=str(int(round(seconds * 1000))))
    for cls in sorted({s.class_path for s in segments}):
        tier = etree.SubElement(root, "TIER", TIER_ID=cls, LINGUISTIC_TYPE_REF="segment")
        for k, s in enumerate(segments):
            if s.class_path == cls:
                annotation = etree.SubElement(etree.SubElement(tier, "ANNOTATION"), "ALIGNABLE_ANNOTATION",
                                              ANNOTATION_ID=f"a{k + 1}", TIME_SLOT_REF1=f"ts{2 * k + 1}",
                                              TIME_SLOT_REF2=f"ts{2 * k + 2}")
                etree.SubElement(annotation, "ANNOTATION_VALUE").text = f"{cls} {s.score:.2f}"
    etree.SubElement(root, "LINGUISTIC_TYPE", LINGUISTIC_TYPE_ID="segment", TIME_ALIGNABLE="true",
                     GRAPHIC_REFERENCES="false")
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _multiple(fps: float, rate: int) -> float | None:
    """How many frames at ``fps`` make one at ``rate``, if a whole number (as a file rounds its
    rate: 120.005 fps is two frames of 60), else None."""
    ratio = fps / rate
    return float(round(ratio)) if ratio >= 0.99 and abs(ratio - round(ratio)) < 0.01 else None


def timecode_rate(rates: list[float]) -> int:
    """The one SMPTE rate an EDL of takes at ``rates`` counts in (:data:`TIMECODE_RATES`): the
    highest that every rate is a multiple of, else the nearest to the first take's."""
    for rate in TIMECODE_RATES:
        if all(_multiple(fps, rate) for fps in rates):
            return rate
    return min(TIMECODE_RATES, key=lambda rate: abs(rate - rates[0]))


def timecode_step(fps: float, rate: int) -> float:
    """Frames of a take at ``fps`` to one timecode frame at ``rate``."""
    return _multiple(fps, rate) or fps / rate


def timecode(frame: int, rate: int) -> str:
    """Non-drop-frame SMPTE timecode HH:MM:SS:FF of a frame count at ``rate`` per second."""
    seconds, frames = divmod(int(frame), rate)
    minutes, seconds = divmod(seconds, 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours:02d}:{minutes:02d}:{seconds:02d}:{frames:02d}"


def labels_edl(results: list[Recognition], title: str) -> str:
    """A CMX 3600 list of every take's segments, one event each, the class as the clip name."""
    rate = timecode_rate([result.fps for result in results] or [30.0])
    lines = [f"TITLE: {title}", "FCM: NON-DROP FRAME", ""]
    record, event = 0, 0
    for result in results:
        step = timecode_step(result.fps, rate)
        for s in _segments(result):
            first = int(round(s.start_frame / step))
            stop = max(int(round((s.end_frame + 1) / step)), first + 1)  # the frame after the last
            event += 1
            lines += [f"{event:03d}  AX       V     C        {timecode(first, rate)} {timecode(stop, rate)} "
                      f"{timecode(record, rate)} {timecode(record + stop - first, rate)}",
                      f"* FROM CLIP NAME: {s.class_path}",
                      f"* SOURCE FILE: {result.source}",
                      f"* FRAMES {s.start_frame}-{s.end_frame} AT {_rate(result.fps)} FPS, TIMECODE AT {rate}, "
                      f"SCORE {s.score:.2f}", ""]
            record += stop - first
    return "\n".join(lines)


def write_labels(results: list[Recognition], path: str | os.PathLike) -> list[Path]:
    """Write the takes' segments in the format ``path``'s extension names; return the files written
    (each whole or not at all)."""
    check_labels_path(path)
    path = Path(path)
    kind = path.suffix.lower()
    if kind == ".csv":
        write_atomic(path, labels_csv(results).encode())
        return [path]
    if kind == ".edl":
        write_atomic(path, labels_edl(results, path.stem).encode())
        return [path]
    written = []
    for result in results:
        target = path if len(results) == 1 else path.with_name(f"{path.stem}_{Path(result.source).stem}{path.suffix}")
        while target in written:  # takes of one name in several folders
            target = target.with_name(f"{target.stem}_{len(written)}{path.suffix}")
        write_atomic(target, labels_eaf(result))
        written.append(target)
    return written


@dataclass(frozen=True)
class Label:
    """One labelled stretch of a label file: its take (the path as the file gives it, resolved),
    class, and frames (first, last inclusive, counting from 0), or for an ELAN annotation its
    seconds (the frames follow from the take's rate); ``where`` names the row for errors."""

    take: str
    class_path: str
    where: str
    first: int | None = None
    last: int | None = None
    start_s: float | None = None
    end_s: float | None = None
    cyclic: bool | None = None  # what the file says of its class (a CSV's optional cyclic column), None: nothing

    def frames(self, fps: float) -> tuple[int, int]:
        """First and last frame (inclusive) at the take's rate ``fps``."""
        if self.first is not None:
            return self.first, self.last
        first = int(round(self.start_s * fps))
        return first, max(int(round(self.end_s * fps)) - 1, first)  # the end is the frame after the last


def _by_line(message: str) -> tuple:
    """A ``FILE:LINE: ...`` message's place: (file, line), (message, 0) where it names no line."""
    match = re.match(r"(.*?):(\d+):", message)
    return (match[1], int(match[2])) if match else (message, 0)


class LabelsError(ValueError):
    """Label rows that cannot be learned from: ``lines``, one a row, each naming it, in the order
    of the file's lines; ``labels``, the rows read well beside them (so that every error of a file
    is found in one go)."""

    def __init__(self, lines: list[str], labels: list[Label] | None = None):
        lines = sorted(lines, key=_by_line)
        super().__init__("\n".join(lines))
        self.lines, self.labels = lines, labels or []


def _resolved(take: str, labels_path: Path) -> str:
    """A take path as a label file names it (its frames, when it is ``FILE:START-END``, dropped:
    a label's frames are the file's): as it stands (from the current folder) where it exists,
    else from the label file's folder."""
    take = parse_take_spec(take)[0]
    if os.path.isabs(take) or os.path.exists(take):
        return take
    beside = labels_path.parent / take
    return str(beside) if beside.exists() else take


def read_labels(path: str | os.PathLike, take: str | os.PathLike | None = None) -> list[Label]:
    """The labelled stretches of a CSV (as ``recognize --labels`` writes it) or an ELAN document;
    ``take``: the take an ELAN document labels (over what the document names). Raises
    :class:`LabelsError` naming every row that cannot be read, OSError for a missing file."""
    path = Path(path)
    kind = path.suffix.lower()
    if kind == ".csv":
        if take is not None:
            raise LabelsError([f"{path}: a CSV names each row's take (--take is for an ELAN document)"])
        return _read_csv(path)
    if kind == ".eaf":
        return _read_eaf(path, None if take is None else os.fspath(take))
    raise LabelsError([f"{path}: labels are read from .csv or .eaf (the extension says which)"])


def _read_csv(path: Path) -> list[Label]:
    with open(path, newline="", encoding="utf-8-sig") as f:  # a spreadsheet may lead with a byte-order mark
        text = f.read()
    first = text.split("\n", 1)[0]
    # a spreadsheet set to another locale separates with ";" (or a tab): the header line says which
    delimiter = max(",;\t", key=first.count) if any(d in first for d in ",;\t") else ","
    rows = list(csv.reader(io.StringIO(text), delimiter=delimiter))
    if not rows:
        raise LabelsError([f"{path}: empty (expected the header {','.join(CSV_HEADER[:4])},...)"])
    header = [h.strip().lower() for h in rows[0]]
    needed = CSV_HEADER[:4]
    missing = [h for h in needed if h not in header]
    if missing:
        found = ", ".join(h for h in header if h) or "none"
        raise LabelsError([f"{path}:1: no column {', '.join(missing)} (the header needs {', '.join(needed)}; "
                           f"it has {found})"])
    at = {h: header.index(h) for h in needed}
    cyclic_at = header.index("cyclic") if "cyclic" in header else None
    out, errors = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue  # a blank line a spreadsheet left
        where = f"{path}:{line}"
        cells = {h: (row[i].strip() if i < len(row) else "") for h, i in at.items()}
        take, cls = cells["take"], cells["class"]
        if not take or not cls:
            errors.append(f"{where}: {'no take' if not take else 'no class'}")
            continue
        try:
            first, last = int(cells["start_frame_from_0"]), int(cells["end_frame_from_0_inclusive"])
        except ValueError:
            errors.append(f"{where}: frames {cells['start_frame_from_0']!r}-{cells['end_frame_from_0_inclusive']!r} "
                          "are not whole numbers")
            continue
        if first < 0 or last < first:
            errors.append(f"{where}: frames {first}-{last} (first from 0, last not before it)")
            continue
        said = row[cyclic_at].strip().lower() if cyclic_at is not None and cyclic_at < len(row) else ""
        if said not in _CYCLIC:
            errors.append(f"{where}: cyclic {said!r} is not yes or no (true, false, 1, 0, or empty)")
            continue
        out.append(Label(_resolved(take, path), cls, where, first, last, cyclic=_CYCLIC[said]))
    if errors:
        raise LabelsError(errors, out)
    return out


_CYCLIC = {"": None, "yes": True, "true": True, "1": True, "y": True, "no": False, "false": False, "0": False, "n": False}


def _read_eaf(path: Path, take: str | None) -> list[Label]:
    try:
        root = read_safe_xml(path).getroot()
    except MocapFormatError as exc:
        raise LabelsError([str(exc)]) from None
    if root.tag != "ANNOTATION_DOCUMENT":
        raise LabelsError([f"{path}: not an ELAN document (its root is <{root.tag}>)"])
    if take is None:
        named = root.findtext("HEADER/PROPERTY[@NAME='mocapclass:take']")
        media = root.find("HEADER/MEDIA_DESCRIPTOR")
        if named:
            take = named
        elif media is not None and (media.get("RELATIVE_MEDIA_URL") or media.get("MEDIA_URL")):
            url = media.get("RELATIVE_MEDIA_URL") or media.get("MEDIA_URL")
            parsed = urllib.parse.urlparse(url)
            take = urllib.parse.unquote(parsed.path if parsed.scheme in ("file", "") else url)
            if parsed.scheme == "" and url.startswith("./"):
                take = url[2:]
        else:
            raise LabelsError([f"{path}: names no take (no mocapclass:take property, no media file): "
                               "give it with --take FILE"])
    take = _resolved(take, path)
    slots = {}
    for slot in root.iter("TIME_SLOT"):
        value = slot.get("TIME_VALUE")
        slots[slot.get("TIME_SLOT_ID")] = None if value is None else float(value) / 1000.0
    out, errors = [], []
    for tier in root.iter("TIER"):
        cls = (tier.get("TIER_ID") or "").strip()
        for annotation in tier.iter("ALIGNABLE_ANNOTATION"):
            where = f"{path}:{annotation.sourceline}: annotation {annotation.get('ANNOTATION_ID')} of tier {cls}"
            ends = [slots.get(annotation.get(k)) for k in ("TIME_SLOT_REF1", "TIME_SLOT_REF2")]
            if any(e is None for e in ends):
                errors.append(f"{where}, a time slot without a time")
                continue
            if ends[1] <= ends[0]:
                errors.append(f"{where}, ends at {ends[1]:.3f} s, not after its start {ends[0]:.3f} s")
                continue
            out.append(Label(take, cls, where, start_s=ends[0], end_s=ends[1]))
    if errors:
        raise LabelsError(errors, out)
    if not out:
        raise LabelsError([f"{path}: no time-aligned annotation in any tier"])
    return out
