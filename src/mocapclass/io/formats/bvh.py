"""BVH reader and writer.

The hierarchy is parsed here line by line (it is small, and a line-oriented parser can name the
line of every error); the numeric block goes to a compiled scanner (:func:`~mocapclass.kernels.scan.scan_numbers`) that
reads plain decimal numbers exactly, or, for anything else it meets, to ``numpy.loadtxt`` in one
call. Only when numpy rejects the block is it re-read in Python to find and name the offending line.

Files that bend the format where the intent is clear are read, and each repair is reported (see
:class:`Repairs`): a ``Frames:`` count other than the rows that follow, rows with more values than
channels, text after the last frame, CR-only line endings, misspelt ``Frames:`` / ``Frame Time:``
labels, ``CHANNELS 0``, a root written ``JOINT``, and ``nan`` values (filled from the neighbouring
frames). With ``strict=True`` every repair is the error it would otherwise be.
"""

from __future__ import annotations

import codecs
import io
import os
import re
from pathlib import Path

import numpy as np

from ...kernels.scan import scan_numbers
from ...errors import MocapFormatError
from .bvh_hierarchy import LARGEST_VALUE, Repairs, decode_text, is_float, parse_hierarchy
from ...body.scene import Motion, Scene, Skeleton

_NOT_SPACE = re.compile(rb"\S")
_MOTION_LINE = re.compile(rb"(?i)(?:^|\n)[ \t]*MOTION[ \t\r]*(?=\n|$)")
_FRAMES_LINE = re.compile(r"(?i)frames?\s*[:=]?\s*(\S+)")
_FRAME_TIME_LINE = re.compile(r"(?i)frames?\s*[-_]?\s*time\s*[:=]?\s*(\S+)")


def _header_end(raw: bytes) -> int:
    """Byte offset just past the frame-time line (the end of the file when there is no MOTION)."""
    found = _MOTION_LINE.search(raw)
    if found is None:
        return len(raw)
    position, seen = found.end(), 0
    while seen < 2 and position < len(raw):
        end = raw.find(b"\n", position)
        end = len(raw) if end < 0 else end
        text = raw[position:end].strip()
        if text:
            seen += 2 if _FRAME_TIME_LINE.fullmatch(decode_text(text)) else 1  # a missing Frames: line
        position = end + 1
    return min(position, len(raw))


def _header_value(path, lines: list[str], index: int, label: str, pattern: re.Pattern,
                  repairs: Repairs) -> tuple[str | None, int]:
    """The value after ``label`` on the next non-blank line; a misspelt label is a repair."""
    while index < len(lines) and not lines[index].strip():
        index += 1
    if index >= len(lines):
        raise MocapFormatError(path, len(lines), f"missing '{label}' line after MOTION")
    text = lines[index].strip()
    if text.startswith(label):
        return text[len(label):].strip(), index
    refusal = f"expected '{label}', found {text[:40]!r}"
    if label == "Frames:" and _FRAME_TIME_LINE.fullmatch(text):
        repairs.fix(index + 1, "no 'Frames:' line; counting the frame rows", refusal)
        return None, index - 1
    spelt = pattern.fullmatch(text)
    if spelt is None:
        raise MocapFormatError(path, index + 1, refusal)
    repairs.fix(index + 1, f"{text[:spelt.start(1)].strip()!r} read as {label!r}", refusal)
    return spelt.group(1), index


def _is_row(text: str) -> bool:
    """A frame row, whole or broken (a row cut short can end in half a number); not a text line."""
    tokens = text.split()
    return bool(tokens) and is_float(tokens[0])


def _split_trailer(block: bytes) -> tuple[bytes, str | None, int]:
    """The block without the text lines after its last frame row: (block, first text line, its line index)."""
    lines = block.split(b"\n")
    last = len(lines) - 1
    while last >= 0 and not (lines[last].strip() and _is_row(decode_text(lines[last]))):
        last -= 1
    trailer = [k for k in range(last + 1, len(lines)) if lines[k].strip()]
    if not trailer:
        return block, None, -1
    return b"\n".join(lines[:last + 1]), decode_text(lines[trailer[0]]).strip(), trailer[0]


def _parse_rows(path, block_lines: list[str], first_line_no: int, width: int, repairs: Repairs,
                declared: int | None = None) -> np.ndarray:
    """The numeric block in Python (after numpy refused it): name the first bad row, or repair it.

    Rows of another length right after the ``declared`` frames (QAvimator appends such lines) are
    not frames: they are ignored with a repair.
    """
    rows: list[list[float]] = []
    longer = None
    final = max((k for k, text in enumerate(block_lines) if text.strip()), default=-1)  # the last row's line
    for k, text in enumerate(block_lines):
        tokens = text.split()
        if not tokens:
            continue
        last = k == final
        for col, token in enumerate(tokens, start=1):
            if not is_float(token):
                refusal = f"non-numeric token {token!r} in frame {len(rows) + 1}, value {col}"
                if not (last and rows and col == len(tokens) and col <= width):
                    raise MocapFormatError(path, first_line_no + k, refusal)
                tokens = tokens[:-1]  # half a number: the file was cut off here
        values = [float(t) for t in tokens]
        if len(values) != width and rows and len(rows) == declared:
            extra = sum(1 for t in block_lines[k:] if t.strip())
            repairs.fix(first_line_no + k, f"{extra} lines after the {declared} frames the header declares are not "
                        f"frames ({len(values)} values, not {width}); ignored",
                        f"frame {len(rows) + 1} has {len(values)} values, expected {width}")
            break
        if len(values) > width and longer is None:
            longer = (first_line_no + k, len(rows) + 1, len(values))
        if len(values) < width:
            refusal = f"frame {len(rows) + 1} has {len(values)} values, expected {width}"
            if not (last and rows):
                raise MocapFormatError(path, first_line_no + k, refusal)
            repairs.fix(first_line_no + k, f"the last frame has {len(values)} of {width} values (the file is cut "
                        "short); dropped", refusal)
            break
        rows.append(values[:width])
    if longer is not None:
        line, row, count = longer
        repairs.fix(line, f"frame {row} has {count} values for {width} channels; values past {width} ignored",
                    f"frame {row} has {count} values, expected {width}")
    return np.array(rows, dtype=np.float64).reshape(-1, width)


def _finite(values: np.ndarray) -> bool:
    """Every value a finite number up to :data:`LARGEST_VALUE` (NaN fails the comparisons)."""
    return not values.size or bool(-LARGEST_VALUE <= values.min() and values.max() <= LARGEST_VALUE)


def _fill_nan(path, values: np.ndarray, row_line, repairs: Repairs) -> None:
    """Fill ``nan`` (a tracker's lost joint) from the neighbouring frames of its channel, in place;
    a channel nan in every frame (a recorder's untracked joint) is its rest value, 0."""
    lost = np.isnan(values)
    row, col = (int(i) for i in np.argwhere(lost)[0])
    refusal = f"frame {row + 1}, value {col + 1} is nan, not a finite number up to {LARGEST_VALUE:g}"
    empty = np.flatnonzero(lost.all(axis=0))
    if len(empty):
        more = f" (and {len(empty) - 1} more channels)" if len(empty) > 1 else ""
        repairs.fix(row_line(0), f"value {empty[0] + 1} is nan in every frame{more} (an untracked joint); read as "
                    "0, its rest value", refusal)
        values[:, empty] = 0.0
        lost[:, empty] = False
        if not lost.any():
            return
        row = int(np.argwhere(lost)[0][0])
    columns = np.flatnonzero(lost.any(axis=0))
    repairs.fix(row_line(row), f"{int(lost.sum())} nan values (lost tracking) in {len(columns)} channels, filled "
                "from the neighbouring frames", refusal)
    frames = np.arange(len(values))
    for c in columns:
        known = ~lost[:, c]
        values[~known, c] = np.interp(frames[~known], frames[known], values[known, c])


def read_bvh(path: str | os.PathLike, strict: bool = False) -> Scene:
    """Read a BVH file into a :class:`Scene`; raise :class:`MocapFormatError` for bad input.

    Repairs of files that bend the format are listed in ``Scene.warnings``; ``strict`` refuses them.
    """
    path = os.fspath(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc.strerror or exc}") from None
    repairs = Repairs(path, strict)
    if raw.startswith(codecs.BOM_UTF8):  # Windows tools mark UTF-8 so; the mark is not text
        raw = raw[len(codecs.BOM_UTF8):]
    elif raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        try:  # (two such bytes before other text are left to the header check)
            text = raw.decode("utf-16")
        except UnicodeDecodeError:
            text = None
        if text is not None:
            repairs.fix(None, "UTF-16 text; read as UTF-8", "UTF-16 text (BVH is ASCII)")
            raw = text.encode("utf-8")
    head = raw[:65536].rstrip(b"\r")  # old Mac files end every line in CR; the header tells
    if b"\r" in head and head.count(b"\r") != head.count(b"\r\n"):
        repairs.fix(None, "lines end in CR alone (old Mac); read as line ends",
                    "lines end in CR alone (old Mac line endings); expected LF or CRLF")
        raw = raw.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    header_end = _header_end(raw)
    header_lines = decode_text(raw[:header_end]).splitlines()

    skeleton, motion_index = parse_hierarchy(path, header_lines, repairs)
    frames_text, frames_index = _header_value(path, header_lines, motion_index + 1, "Frames:", _FRAMES_LINE,
                                              repairs)
    if frames_text is not None and not (frames_text.isascii() and frames_text.isdigit()):
        raise MocapFormatError(path, frames_index + 1, f"Frames: needs a whole number, found {frames_text!r}")
    frame_count = None if frames_text is None else int(frames_text)
    time_text, time_index = _header_value(path, header_lines, frames_index + 1, "Frame Time:", _FRAME_TIME_LINE,
                                          repairs)
    try:
        frame_time_s = float(time_text)
    except ValueError:
        raise MocapFormatError(path, time_index + 1, f"non-numeric Frame Time {time_text!r}") from None
    if not frame_time_s > 0 or not np.isfinite(frame_time_s):
        raise MocapFormatError(path, time_index + 1, f"Frame Time must be > 0, found {time_text}")

    width = skeleton.channel_count
    first_row_line = time_index + 2
    taken = header_lines[time_index + 1:]  # rows the header scan took in, if any
    block = ("\n".join(taken).encode("utf-8") + b"\n" + raw[header_end:]) if any(t.strip() for t in taken) else None
    try:
        if block is None and _NOT_SPACE.search(raw, header_end) is None:
            values = np.zeros((0, width))
        else:  # numpy reads the rows straight from the file's bytes (a BytesIO of raw shares its buffer)
            values = scan_numbers(raw, header_end) if block is None else None
            if values is None:
                numbers = io.BytesIO(raw if block is None else block)
                numbers.seek(header_end if block is None else 0)
                values = np.loadtxt(numbers, dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        values = None
    if block is None and values is None or values is not None and not _finite(values):
        block = raw[header_end:]  # the slow paths below name lines in it
    if values is None:  # text after the last frame (an exporter's signature), or rows of other lengths
        block, trailer, at = _split_trailer(block)
        if trailer is not None:
            token = trailer.split()[0]
            rows_before = sum(1 for line in block.split(b"\n") if line.strip())
            repairs.fix(first_row_line + at, f"text after the last frame ignored: {trailer[:40]!r}",
                        f"non-numeric token {token!r} in frame {rows_before + 1}, value 1")
            try:
                values = np.loadtxt(io.BytesIO(block), dtype=np.float64, comments=None, ndmin=2)
            except ValueError:
                values = None
        if values is None:
            values = _parse_rows(path, decode_text(block).splitlines(), first_row_line, width, repairs, frame_count)
    fixed = [n for n, c in zip(skeleton.names, skeleton.channels) if not c]
    if values.shape[1] > width and fixed:  # the extra values may be the CHANNELS 0 joint's: ambiguous
        raise MocapFormatError(path, first_row_line, f"frame 1 has {values.shape[1]} values, expected {width} "
                               f"(joint {fixed[0]!r} has CHANNELS 0)")
    if values.shape[1] > width:
        repairs.fix(first_row_line, f"every frame has {values.shape[1]} values for {width} channels; values past "
                    f"{width} ignored", f"frame 1 has {values.shape[1]} values, expected {width} (one per channel)")
        values = values[:, :width]
    if values.shape[1] != width:
        raise MocapFormatError(path, first_row_line,
                               f"frame 1 has {values.shape[1]} values, expected {width} (one per channel)")
    if frame_count is not None and values.shape[0] != frame_count:
        repairs.fix(frames_index + 1, f"header says {frame_count} frames, {values.shape[0]} follow; reading "
                    f"{values.shape[0]}",
                    f"Frames: {frame_count} in the header but {values.shape[0]} frame rows follow")

    def row_line(row: int) -> int:
        rows = [k for k, text in enumerate(decode_text(block).splitlines()) if text.strip()]
        return first_row_line + rows[row]

    if _finite(values):
        return Scene(skeleton, Motion(frame_time_s, values), path, repairs.done)
    wild = ~(np.abs(values) <= LARGEST_VALUE) & ~np.isnan(values)  # inf, absurdly large
    if wild.any():
        row, col = (int(i) for i in np.argwhere(wild)[0])
        raise MocapFormatError(path, row_line(row),
                               f"frame {row + 1}, value {col + 1} is {float(values[row, col])!r}, not a finite number "
                               f"up to {LARGEST_VALUE:g}")
    if np.isnan(values).any():
        _fill_nan(path, values, row_line, repairs)
    return Scene(skeleton, Motion(frame_time_s, values), path, repairs.done)


def _format_number(value: float) -> str:
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def write_bvh(scene: Scene, path: str | os.PathLike) -> None:
    """Write a scene as BVH (tabs, LF, 6 decimals), preserving channel layout and rotation orders.

    A fixed joint (no channels, e.g. an ASF bone without dofs) is written with three rotation
    channels at 0: BVH readers expect channels on every joint."""
    skeleton, motion = scene.skeleton, scene.motion
    if any(not c for c in skeleton.channels):
        fixed = ("Zrotation", "Xrotation", "Yrotation")
        columns, channels = [], []
        for j, layout in enumerate(skeleton.channels):
            start = skeleton.channel_starts[j]
            columns.append(motion.values[:, start:start + len(layout)] if layout
                           else np.zeros((motion.frame_count, 3)))
            channels.append(layout or fixed)
        skeleton = Skeleton(skeleton.names, skeleton.parents, skeleton.offsets, channels,
                            skeleton.end_site_parents, skeleton.end_site_offsets)
        motion = Motion(motion.frame_time_s, np.hstack(columns) if columns else motion.values)
    out: list[str] = ["HIERARCHY"]
    children: dict[int, list[int]] = {}
    for j, p in enumerate(skeleton.parents):
        children.setdefault(int(p), []).append(j)
    ends: dict[int, list[int]] = {}
    for e, p in enumerate(skeleton.end_site_parents):
        ends.setdefault(int(p), []).append(e)

    def vec(v) -> str:
        return " ".join(_format_number(x) for x in v)

    def emit(j: int, depth: int):
        emitted.append(j)
        pad = "\t" * depth
        kind = "ROOT" if skeleton.parents[j] < 0 else "JOINT"
        out.append(f"{pad}{kind} {skeleton.names[j]}")
        out.append(pad + "{")
        out.append(f"{pad}\tOFFSET {vec(skeleton.offsets[j])}")
        out.append(f"{pad}\tCHANNELS {len(skeleton.channels[j])} {' '.join(skeleton.channels[j])}")
        for c in children.get(j, []):
            emit(c, depth + 1)
        for e in ends.get(j, []):
            out.extend([f"{pad}\tEnd Site", pad + "\t{", f"{pad}\t\tOFFSET {vec(skeleton.end_site_offsets[e])}",
                    pad + "\t}"])
        out.append(pad + "}")

    emitted: list[int] = []
    for root in children.get(-1, []):
        emit(root, 0)
    # BVH rows follow the joints in the order written (depth first): reorder columns if ours differ
    columns = np.concatenate([np.arange(skeleton.channel_starts[j], skeleton.channel_starts[j] + len(skeleton.channels[j]))
                              for j in emitted]).astype(int) if emitted else np.zeros(0, int)
    out += ["MOTION", f"Frames: {motion.frame_count}", f"Frame Time: {motion.frame_time_s:.7g}"]
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write("\n".join(out) + "\n")
        if motion.frame_count:
            in_order = np.array_equal(columns, np.arange(skeleton.channel_count))
            np.savetxt(f, motion.values if in_order else motion.values[:, columns], fmt="%.6f", delimiter=" ")
