"""The hierarchy of a BVH file, parsed line by line (it is small, and a line-oriented parser can
name the line of every error), and the :class:`Repairs` of files that bend the format (see
:mod:`~mocapclass.io.formats.bvh`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import MocapFormatError
from ...body.scene import POSITION_CHANNELS, ROTATION_CHANNELS, Skeleton

_KNOWN_CHANNELS = {c.lower(): c for c in POSITION_CHANNELS + ROTATION_CHANNELS}


@dataclass
class Repairs:
    """What a tolerant read repaired, as ``file:line: what`` lines; strict, each repair raises."""

    path: str
    strict: bool
    done: list[str] = field(default_factory=list)

    def fix(self, line: int | None, what: str, refusal: str) -> None:
        """Note the repair ``what`` at ``line``, or (strict) raise ``refusal`` there."""
        if self.strict:
            raise MocapFormatError(self.path, line, refusal)
        self.done.append(f"{self.path}:{line}: {what}" if line else f"{self.path}: {what}")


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
        bad = next(t for t in tokens if not is_float(t))
        raise MocapFormatError(path, line_no, f"non-numeric token {bad!r} in {what}") from None
    if not all(abs(v) <= LARGEST_VALUE for v in values):  # also NaN
        bad = next(t for t, v in zip(tokens, values) if not abs(v) <= LARGEST_VALUE)
        raise MocapFormatError(path, line_no, f"{what} value {bad!r} is not a finite number up to {LARGEST_VALUE:g}")
    return values


def is_float(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


_KEYWORDS = ("HIERARCHY", "ROOT", "JOINT", "OFFSET", "CHANNELS", "MOTION")


def _keyword_spelling(tokens: list[str]) -> tuple[list[str], str | None]:
    """A line's tokens with its keyword in BVH's spelling, and the other spelling found, if any."""
    low = tokens[0].lower()
    if low == "endsite" or (low == "end" and len(tokens) > 1 and tokens[1].lower() == "site"):
        cut = 1 if low == "endsite" else 2
        written = " ".join(tokens[:cut])
        return ["End", "Site", *tokens[cut:]], (None if written == "End Site" else written)
    if tokens[0] != tokens[0].upper() and tokens[0].upper() in _KEYWORDS:
        return [tokens[0].upper(), *tokens[1:]], tokens[0]
    return tokens, None


def parse_hierarchy(path, lines: list[str], repairs: Repairs) -> tuple[Skeleton, int]:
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

    respelt: set[str] = set()
    for i, raw_line in enumerate(lines):
        line_no = i + 1
        tokens = raw_line.split()
        if not tokens:
            continue
        tokens, written = _keyword_spelling(tokens)
        if written is not None and written not in respelt:  # 'End site', 'EndSite', 'hierarchy': once per file
            respelt.add(written)
            canonical = " ".join(tokens[:2]) if tokens[0] == "End" else tokens[0]
            repairs.fix(line_no, f"{written!r} read as {canonical!r} (on every line that has it)",
                        f"unexpected {written!r} (BVH writes {canonical!r})")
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
                    if names:
                        raise MocapFormatError(path, line_no, f"JOINT {name!r} outside ROOT")
                    repairs.fix(line_no, f"the root is written JOINT {name!r}; read as ROOT",
                                f"JOINT {name!r} outside ROOT")
                    keyword = "ROOT"
                if stack and stack[-1].kind == "End Site":
                    raise MocapFormatError(path, line_no, "JOINT inside an End Site")
                if name in name_lines:  # a hand-edited T-pose names its leaf joints alike: renamed
                    number = 1
                    while f"{name}.{number}" in name_lines:
                        number += 1
                    refusal = f"duplicate joint name {name!r} (first at line {name_lines[name]})"
                    repairs.fix(line_no, f"{refusal}; read as {name}.{number}", refusal)
                    name = f"{name}.{number}"
                parent = stack[-1].index if stack else -1
                pending = _Node(keyword, name, line_no, parent, len(names))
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
                repairs.fix(line_no, f"joint {node.name!r} has CHANNELS 0; read as fixed at its offset",
                            f"joint {node.name!r} has no channels")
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
