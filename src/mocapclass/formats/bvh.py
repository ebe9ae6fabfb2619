"""BVH reader and writer.

The hierarchy is parsed here line by line (it is small, and a line-oriented parser can name the
line of every error); the numeric block goes to ``numpy.loadtxt`` in one call. Only when numpy
rejects the block is it re-read in Python to find and name the offending line.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MocapFormatError
from ..scene import POSITION_CHANNELS, ROTATION_CHANNELS, Motion, Scene, Skeleton

_KNOWN_CHANNELS = {c.lower(): c for c in POSITION_CHANNELS + ROTATION_CHANNELS}


@dataclass
class _Node:
    kind: str  # "ROOT", "JOINT" or "End Site"
    name: str
    line: int
    parent: int  # joint index of the parent, -1 for a root
    index: int = -1  # this joint's index (unused for an End Site)
    offset: tuple[float, float, float] | None = None
    channels: tuple[str, ...] | None = None

    @property
    def label(self) -> str:
        return "End Site" if self.kind == "End Site" else f"joint {self.name!r}"


def decode_text(raw: bytes) -> str:
    """Text of a file's bytes: UTF-8, else Latin-1 (every byte is a character, nothing fails)."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


LARGEST_VALUE = 1e9  # no offset, position or angle in a real capture comes near this


def _floats(path, line_no: int, tokens: list[str], what: str) -> list[float]:
    try:
        values = [float(t) for t in tokens]
    except ValueError:
        bad = next(t for t in tokens if not _is_float(t))
        raise MocapFormatError(path, line_no, f"non-numeric token {bad!r} in {what}") from None
    if not all(abs(v) <= LARGEST_VALUE for v in values):  # also NaN
        bad = next(t for t, v in zip(tokens, values) if not abs(v) <= LARGEST_VALUE)
        raise MocapFormatError(path, line_no, f"{what} value {bad!r} is not a finite number up to {LARGEST_VALUE:g}")
    return values


def _is_float(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


def _parse_hierarchy(path, lines: list[str]) -> tuple[Skeleton, int]:
    """Parse HIERARCHY up to MOTION; return the skeleton and the index of the MOTION line."""
    names: list[str] = []
    parents: list[int] = []
    offsets: list[tuple[float, float, float]] = []
    channels: list[tuple[str, ...]] = []
    end_parents: list[int] = []
    end_offsets: list[tuple[float, float, float]] = []
    name_lines: dict[str, int] = {}

    stack: list[_Node] = []  # open nodes
    pending: _Node | None = None  # a ROOT/JOINT/End Site line waiting for its '{'
    seen_hierarchy = False

    def open_pending(line_no: int):
        nonlocal pending
        if pending is None:
            raise MocapFormatError(path, line_no, "'{' without a ROOT, JOINT or End Site before it")
        if pending.kind != "End Site":
            if pending.name in name_lines:
                raise MocapFormatError(
                    path, pending.line,
                    f"duplicate joint name {pending.name!r} (first at line {name_lines[pending.name]})")
            name_lines[pending.name] = pending.line
        stack.append(pending)
        pending = None

    def close_top(line_no: int):
        if not stack:
            raise MocapFormatError(path, line_no, "unbalanced braces: '}' without a matching '{'")
        node = stack.pop()
        if node.offset is None:
            raise MocapFormatError(path, node.line, f"{node.label} has no OFFSET")
        if node.kind == "End Site":
            end_parents.append(node.parent)
            end_offsets.append(node.offset)
        elif node.channels is None:
            raise MocapFormatError(path, node.line, f"joint {node.name!r} has no CHANNELS")

    for i, raw_line in enumerate(lines):
        line_no = i + 1
        tokens = raw_line.split()
        if not tokens:
            continue
        keyword = tokens[0]
        if not seen_hierarchy:
            if keyword != "HIERARCHY":
                raise MocapFormatError(path, line_no, f"expected HIERARCHY, found {keyword!r}")
            seen_hierarchy = True
            continue
        if keyword == "MOTION":
            if pending is not None:
                raise MocapFormatError(path, pending.line, f"{pending.label} has no '{{'")
            if stack:
                raise MocapFormatError(
                    path, stack[-1].line,
                    f"unbalanced braces: {len(stack)} '{{' not closed before MOTION (line {line_no})")
            if not names:
                raise MocapFormatError(path, line_no, "no ROOT joint before MOTION")
            skeleton = Skeleton(names, np.array(parents, dtype=int), np.array(offsets, float).reshape(-1, 3),
                                channels, np.array(end_parents, dtype=int),
                                np.array(end_offsets, float).reshape(-1, 3))
            return skeleton, i
        if keyword in ("ROOT", "JOINT") or (keyword == "End" and len(tokens) > 1 and tokens[1] == "Site"):
            if pending is not None:
                raise MocapFormatError(path, pending.line, f"{pending.label} has no '{{'")
            opens = tokens[-1] == "{"
            if opens:
                tokens = tokens[:-1]
            if keyword == "End":
                if not stack or stack[-1].kind == "End Site":
                    raise MocapFormatError(path, line_no, "End Site outside a joint")
                pending = _Node("End Site", "", line_no, stack[-1].index)
            else:
                name = " ".join(tokens[1:])
                if not name:
                    raise MocapFormatError(path, line_no, f"{keyword} without a name")
                if keyword == "ROOT" and stack:
                    raise MocapFormatError(path, line_no, "ROOT inside another joint")
                if keyword == "JOINT" and not stack:
                    raise MocapFormatError(path, line_no, f"JOINT {name!r} outside ROOT")
                if stack and stack[-1].kind == "End Site":
                    raise MocapFormatError(path, line_no, "JOINT inside an End Site")
                parent = stack[-1].index if stack else -1
                pending = _Node(keyword, name, line_no, parent, len(names))
                if name not in name_lines:
                    # reserve the index now so children can refer to it; offset/channels follow
                    names.append(name)
                    parents.append(parent)
                    offsets.append((0.0, 0.0, 0.0))
                    channels.append(())
            if opens:
                open_pending(line_no)
            continue
        if keyword == "{":
            open_pending(line_no)
            continue
        if keyword == "}":
            close_top(line_no)
            continue
        if keyword in ("Frames:", "Frame") and not stack:
            raise MocapFormatError(path, line_no, f"missing MOTION before {keyword!r}")
        if not stack:
            raise MocapFormatError(path, line_no, f"unexpected {keyword!r} outside a joint")
        node = stack[-1]
        if keyword == "OFFSET":
            if len(tokens) != 4:
                raise MocapFormatError(path, line_no, f"OFFSET needs 3 numbers, found {len(tokens) - 1}")
            node.offset = tuple(_floats(path, line_no, tokens[1:], "OFFSET"))
            if node.kind != "End Site":
                offsets[node.index] = node.offset
        elif keyword == "CHANNELS":
            if node.kind == "End Site":
                raise MocapFormatError(path, line_no, "CHANNELS in an End Site")
            if len(tokens) < 2 or not (tokens[1].isascii() and tokens[1].isdigit()):
                raise MocapFormatError(path, line_no, "CHANNELS needs a count")
            count = int(tokens[1])
            listed = tokens[2:]
            if count != len(listed):
                raise MocapFormatError(path, line_no, f"CHANNELS says {count} but lists {len(listed)}")
            if count == 0:
                raise MocapFormatError(path, line_no, f"joint {node.name!r} has no channels")
            canonical = []
            for c in listed:
                if c.lower() not in _KNOWN_CHANNELS:
                    raise MocapFormatError(path, line_no, f"unknown channel {c!r}")
                canonical.append(_KNOWN_CHANNELS[c.lower()])
            if len(set(canonical)) != len(canonical):
                raise MocapFormatError(path, line_no, "a channel is listed twice")
            node.channels = tuple(canonical)
            channels[node.index] = node.channels
        else:
            raise MocapFormatError(path, line_no, f"unexpected {keyword!r} in the hierarchy")

    if not seen_hierarchy:
        raise MocapFormatError(path, None, "empty file, expected HIERARCHY")
    if stack or pending is not None:
        where = (stack[-1] if stack else pending).line
        raise MocapFormatError(path, where, f"unbalanced braces: {len(stack)} '{{' not closed at end of file")
    raise MocapFormatError(path, len(lines), "missing MOTION section")


def _header_value(path, lines: list[str], index: int, label: str) -> tuple[str, int]:
    while index < len(lines) and not lines[index].strip():
        index += 1
    if index >= len(lines):
        raise MocapFormatError(path, len(lines), f"missing '{label}' line after MOTION")
    text = lines[index].strip()
    if not text.startswith(label):
        raise MocapFormatError(path, index + 1, f"expected '{label}', found {text[:40]!r}")
    return text[len(label):].strip(), index


def _diagnose_block(path, block_lines: list[str], first_line_no: int, width: int) -> MocapFormatError | None:
    """Find the first bad row of the numeric block (the slow path, run only after numpy fails)."""
    row = 0
    for k, text in enumerate(block_lines):
        tokens = text.split()
        if not tokens:
            continue
        row += 1
        for col, token in enumerate(tokens, start=1):
            if not _is_float(token):
                return MocapFormatError(path, first_line_no + k,
                                        f"non-numeric token {token!r} in frame {row}, value {col}")
        if len(tokens) != width:
            return MocapFormatError(path, first_line_no + k,
                                    f"frame {row} has {len(tokens)} values, expected {width}")
    return None


def read_bvh(path: str | os.PathLike) -> Scene:
    """Read a BVH file into a :class:`Scene`; raise :class:`MocapFormatError` for bad input."""
    path = os.fspath(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc.strerror or exc}") from None
    # The header is tiny: split the text before the numeric block into lines.
    frame_time_at = raw.find(b"Frame Time")
    header_end = raw.find(b"\n", frame_time_at) + 1 if frame_time_at >= 0 else len(raw)
    if header_end == 0:
        header_end = len(raw)
    header_lines = decode_text(raw[:header_end]).splitlines()

    skeleton, motion_index = _parse_hierarchy(path, header_lines)
    frames_text, frames_index = _header_value(path, header_lines, motion_index + 1, "Frames:")
    if not (frames_text.isascii() and frames_text.isdigit()):
        raise MocapFormatError(path, frames_index + 1, f"Frames: needs a whole number, found {frames_text!r}")
    frame_count = int(frames_text)
    time_text, time_index = _header_value(path, header_lines, frames_index + 1, "Frame Time:")
    try:
        frame_time_s = float(time_text)
    except ValueError:
        raise MocapFormatError(path, time_index + 1, f"non-numeric Frame Time {time_text!r}") from None
    if not frame_time_s > 0 or not np.isfinite(frame_time_s):
        raise MocapFormatError(path, time_index + 1, f"Frame Time must be > 0, found {time_text}")

    width = skeleton.channel_count
    block = raw[header_end:]
    first_row_line = time_index + 2
    try:
        values = (np.loadtxt(io.BytesIO(block), dtype=np.float64, comments=None, ndmin=2)
                  if block.strip() else np.zeros((0, width)))
    except ValueError as exc:
        block_lines = decode_text(block).splitlines()
        problem = _diagnose_block(path, block_lines, first_row_line, width)
        raise (problem or MocapFormatError(path, first_row_line, f"unreadable numbers: {exc}")) from None
    if values.shape[1] != width:
        raise MocapFormatError(path, first_row_line,
                               f"frame 1 has {values.shape[1]} values, expected {width} (one per channel)")
    if values.shape[0] != frame_count:
        raise MocapFormatError(path, frames_index + 1,
                               f"Frames: {frame_count} in the header but {values.shape[0]} frame rows follow")
    wild = ~(np.abs(values) <= LARGEST_VALUE)  # NaN, inf, absurdly large
    if wild.any():
        row, col = (int(i) for i in np.argwhere(wild)[0])
        rows = [k for k, text in enumerate(decode_text(block).splitlines()) if text.strip()]
        raise MocapFormatError(path, first_row_line + rows[row],
                               f"frame {row + 1}, value {col + 1} is {float(values[row, col])!r}, not a finite number "
                               f"up to {LARGEST_VALUE:g}")
    return Scene(skeleton, Motion(frame_time_s, values), path)


def _format_number(value: float) -> str:
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def write_bvh(scene: Scene, path: str | os.PathLike) -> None:
    """Write a scene as BVH (tabs, LF, 6 decimals), preserving channel layout and rotation orders."""
    skeleton, motion = scene.skeleton, scene.motion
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

    for root in children.get(-1, []):
        emit(root, 0)
    out += ["MOTION", f"Frames: {motion.frame_count}", f"Frame Time: {motion.frame_time_s:.7g}"]
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write("\n".join(out) + "\n")
        if motion.frame_count:
            np.savetxt(f, motion.values, fmt="%.6f", delimiter=" ")
