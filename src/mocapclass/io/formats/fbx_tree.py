"""FBX as a tree of nodes: the binary and ASCII readers and the ASCII writer.

An FBX file, binary or text, is a tree of named nodes, each with a list of typed values and child
nodes (``Objects`` > ``Model`` > ``Properties70`` > ``P`` ...). This module only turns files into
that tree and back; what the nodes mean (skeleton, animation) is :mod:`~mocapclass.io.formats.fbx`.

Binary layout (FBX 7.x): a 27-byte header (``Kaydara FBX Binary  \\0``, 0x1A 0x00, the version as
uint32), then node records: end offset, value count, value bytes (uint32 each before version
7500, uint64 from 7500), name length (uint8), name, the values, the child records, and a record of
zeros ending a child list. Values are typed by a letter: ``Y C I F D L`` (int16, bool, int32,
float32, float64, int64), ``S R`` (string, raw bytes: uint32 length first) and ``f d l i b``
(arrays: uint32 count, encoding (0 raw, 1 zlib) and byte length, then the data). Object names are
``name\\0\\x01Class`` in binary and ``Class::name`` in text; :func:`object_name` reads both.

Every problem raises :class:`~mocapclass.errors.MocapFormatError` with the byte offset (binary) or
the line (text). Nothing is allocated for an array beyond what its bytes can hold (deflate expands
at most 1032 times), and the tree is read without recursion, so deep nesting cannot overflow.
"""

from __future__ import annotations

import os
import re
import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from ...errors import MocapFormatError
from .bvh_hierarchy import decode_text

BINARY_MAGIC = b"Kaydara FBX Binary  \x00"
TEXT_MAGIC = "; FBX "
SUPPORTED_VERSIONS = range(3000, 8000)  # 3.0-6.x are rewritten as 7's object model (fbx6.py)
_ARRAY_TYPES = {"f": np.dtype("<f4"), "d": np.dtype("<f8"), "l": np.dtype("<i8"), "i": np.dtype("<i4"),
                "b": np.dtype("u1")}
_SCALARS = {"Y": struct.Struct("<h"), "C": struct.Struct("<?"), "I": struct.Struct("<i"),
            "F": struct.Struct("<f"), "D": struct.Struct("<d"), "L": struct.Struct("<q"),
            "B": struct.Struct("<B"), "Z": struct.Struct("<B")}  # B, Z: one byte (Maya's audio clips)
_DEFLATE_MAX_RATIO = 1032  # the most a deflate stream can expand


@dataclass
class FbxNode:
    """One node: its name, its values (numbers, strings, bytes, numpy arrays) and children."""

    name: str
    values: list = field(default_factory=list)
    children: list["FbxNode"] = field(default_factory=list)

    def find(self, name: str) -> "FbxNode | None":
        return next((c for c in self.children if c.name == name), None)

    def find_all(self, name: str) -> list["FbxNode"]:
        return [c for c in self.children if c.name == name]


def object_name(value) -> tuple[str, str]:
    """(class, name) of an object's name value, binary (``name\\0\\x01Class``) or text (``Class::name``)."""
    text = value if isinstance(value, str) else ""
    if "\x00\x01" in text:
        name, cls = text.split("\x00\x01", 1)
        return cls, name
    if "::" in text:
        cls, name = text.split("::", 1)
        return cls, name
    return "", text


def read_tree(path: str | os.PathLike) -> tuple[FbxNode, int]:
    """The node tree of an FBX file (binary or ASCII) and its version (e.g. 7400)."""
    path = os.fspath(path)
    with open(path, "rb") as f:
        data = f.read()
    if data.startswith(BINARY_MAGIC):
        return _BinaryReader(path, data).read()
    head = data[:200].lstrip(b"\xef\xbb\xbf").lstrip()
    if head.startswith(TEXT_MAGIC.encode()) or head[:1].isalpha():
        return _read_text(path, data)
    raise MocapFormatError(path, None, "not an FBX file (neither 'Kaydara FBX Binary' nor '; FBX' text)")


# --- binary ---------------------------------------------------------------------------------------


class _BinaryReader:
    def __init__(self, path: str, data: bytes):
        self.path, self.data = path, data
        self.inflated = 0  # bytes decompressed so far

    def error(self, offset: int, what: str) -> MocapFormatError:
        return MocapFormatError(self.path, None, f"byte {offset}: {what}")

    def read(self) -> tuple[FbxNode, int]:
        data = self.data
        if len(data) < 27:
            raise self.error(len(data), "truncated header")
        version = struct.unpack_from("<I", data, 23)[0]
        if version not in SUPPORTED_VERSIONS:
            raise self.error(23, f"unsupported FBX version {version} (3000-7999 are read)")
        wide = version >= 7500
        header = struct.Struct("<QQQB" if wide else "<IIIB")
        root = FbxNode("")
        stack = [(root, len(data))]  # open nodes and the offset their records end at
        pos = 27
        while stack:
            parent, limit = stack[-1]
            if pos == limit and parent is not root:  # a child list without its zero record
                stack.pop()
                continue
            if pos + header.size > limit:
                if parent is root:  # the top-level list may end at the end of the file
                    break
                raise self.error(pos, f"truncated: node record header runs past byte {limit}")
            end, count, size, name_length = header.unpack_from(data, pos)
            if end == 0 and count == 0 and size == 0 and name_length == 0:  # a list ends
                stack.pop()
                pos += header.size
                if parent is not root and pos != limit:
                    raise self.error(pos, f"child list of {parent.name!r} ends at byte {pos}, its record at {limit}")
                if parent is not root:
                    pos = limit
                continue
            start = pos + header.size
            values_end = start + name_length + size
            if end > len(data) and start + name_length <= values_end <= end:
                raise self.error(pos, f"bad node record: it ends at byte {end}, past the file's end at byte "
                                      f"{len(data)}: the file is cut short (or damaged)")
            if not start + name_length <= values_end <= end <= limit:
                raise self.error(pos, f"bad node record: end offset {end}, values {size} bytes "
                                      f"(the enclosing record ends at byte {limit})")
            node = FbxNode(decode_text(data[start:start + name_length]))
            node.values = self.values(start + name_length, count, values_end)
            parent.children.append(node)
            if values_end < end:
                stack.append((node, end))
            pos = values_end if values_end < end else end
        return root, version

    def values(self, pos: int, count: int, end: int) -> list:
        data = self.data
        out = []
        if count > end - pos:  # every value takes at least 2 bytes
            raise self.error(pos, f"{count} values cannot fit in {end - pos} bytes")
        for _ in range(count):
            if pos >= end:
                raise self.error(pos, "values run past their record")
            code = chr(data[pos])
            pos += 1
            if code in _SCALARS:
                s = _SCALARS[code]
                if pos + s.size > end:
                    raise self.error(pos, f"truncated {code} value")
                value = s.unpack_from(data, pos)[0]
                if code == "C":  # a bool in 7.x; in 6.x key lists a bare character (U, s, n, ...)
                    value = bool(value) if data[pos] <= 1 else chr(data[pos])
                out.append(value)
                pos += s.size
            elif code in ("S", "R"):
                if pos + 4 > end:
                    raise self.error(pos, "truncated string length")
                length = struct.unpack_from("<I", data, pos)[0]
                pos += 4
                if pos + length > end:
                    raise self.error(pos, f"string of {length} bytes runs past its record")
                raw = data[pos:pos + length]
                out.append(decode_text(raw) if code == "S" else bytes(raw))
                pos += length
            elif code in _ARRAY_TYPES:
                array, pos = self.array(code, pos, end)
                out.append(array)
            else:
                raise self.error(pos - 1, f"unknown value type {code!r}")
        if pos != end:
            raise self.error(pos, f"values end at byte {pos}, their record says {end}")
        return out

    def array(self, code: str, pos: int, end: int) -> tuple[np.ndarray, int]:
        if pos + 12 > end:
            raise self.error(pos, "truncated array header")
        length, encoding, size = struct.unpack_from("<III", self.data, pos)
        pos += 12
        if pos + size > end:
            raise self.error(pos, f"array data of {size} bytes runs past its record")
        dtype = _ARRAY_TYPES[code]
        expected = length * dtype.itemsize
        raw = self.data[pos:pos + size]
        if encoding == 0:
            if size != expected:
                raise self.error(pos, f"array of {length} {code} values needs {expected} bytes, has {size}")
        elif encoding == 1:
            if expected > _DEFLATE_MAX_RATIO * size + 64:
                raise self.error(pos, f"array of {length} values cannot come from {size} compressed bytes")
            inflater = zlib.decompressobj()
            try:
                raw = inflater.decompress(raw, expected)
            except zlib.error as e:
                raise self.error(pos, f"bad zlib data in an array: {e}") from None
            if len(raw) != expected or inflater.unconsumed_tail or not inflater.eof:
                raise self.error(pos, f"compressed array gives {len(raw)} bytes, its count says {expected}")
        else:
            raise self.error(pos - 8, f"unknown array encoding {encoding}")
        return np.frombuffer(raw, dtype=dtype).astype(dtype.newbyteorder("=")), pos + size


# --- ASCII ----------------------------------------------------------------------------------------

_TOKEN = re.compile(r"""
    (?P<space>[ \t\r]+) | (?P<newline>\n) | (?P<comment>;[^\n]*)
  | (?P<name>[A-Za-z_][\w|-]*)[ \t]*:
  | (?P<string>"[^"\n]*")
  | (?P<count>\*\d+)
  | (?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
  | (?P<word>[A-Za-z_][\w.#]*)
  | (?P<comma>,) | (?P<open>\{) | (?P<close>\})
""", re.VERBOSE)


def _read_text(path: str, data: bytes) -> tuple[FbxNode, int]:
    text = decode_text(data)
    version = 7400
    header = re.match(r"\s*; FBX (\d+)\.(\d+)\.(\d+)", text)
    if header:
        version = int(header.group(1)) * 1000 + int(header.group(2)) * 100 + int(header.group(3))
        if version not in SUPPORTED_VERSIONS:
            raise MocapFormatError(path, 1, f"unsupported FBX version {version} (3000-7999 are read)")
    root = FbxNode("")
    stack = [root]
    node = None  # the node whose values are being read
    line, pos, n = 1, 0, len(text)
    while pos < n:
        m = _TOKEN.match(text, pos)
        if m is None:
            raise MocapFormatError(path, line, f"unexpected text {text[pos:pos + 20]!r}")
        kind, token = m.lastgroup, m.group()
        pos = m.end()
        if kind in ("space", "comment"):
            continue
        if kind == "newline":
            line += 1
            continue
        if kind == "name":
            node = FbxNode(m.group("name"))
            stack[-1].children.append(node)
        elif kind == "open":
            if node is None:
                raise MocapFormatError(path, line, "'{' without a node name before it")
            stack.append(node)
            node = None
        elif kind == "close":
            if len(stack) == 1:
                raise MocapFormatError(path, line, "'}' without a matching '{'")
            stack.pop()
            node = None
        elif node is None:
            raise MocapFormatError(path, line, f"value {token[:20]!r} outside a node")
        elif kind == "comma":
            continue
        elif kind == "count":
            array, pos, line = _text_array(path, text, pos, line, int(token[1:]))
            node.values.append(array)
        elif kind == "string":
            node.values.append(token[1:-1].replace("&quot;", '"'))
        elif kind == "number":
            node.values.append(int(token) if re.fullmatch(r"[-+]?\d+", token) else float(token))
        else:  # a bare word: T, Y, W, ...
            node.values.append(token)
    if len(stack) > 1:
        raise MocapFormatError(path, line, f"{len(stack) - 1} '{{' not closed at end of file")
    return root, version


_ARRAY_BODY = re.compile(r"\s*\{\s*a\s*:")


def _text_array(path: str, text: str, pos: int, line: int, count: int) -> tuple[np.ndarray, int, int]:
    """``*N { a: v,v,... }`` from just after ``*N``: the array, the position after ``}``, the line."""
    m = _ARRAY_BODY.match(text, pos)
    if m is None:
        raise MocapFormatError(path, line, "expected '{ a:' after an array count")
    close = text.find("}", m.end())
    if close < 0:
        raise MocapFormatError(path, line, "array without a closing '}'")
    body = text[m.end():close]
    items = [t for t in body.replace("\n", ",").split(",") if t.strip()]
    is_int = not any(c in body for c in ".eEn")
    try:
        array = np.array(items, dtype=np.int64 if is_int else np.float64)
    except (ValueError, OverflowError):
        raise MocapFormatError(path, line, "non-numeric value in an array") from None
    if len(array) != count:
        raise MocapFormatError(path, line, f"array says {count} values but holds {len(array)}")
    return array, close + 1, line + text.count("\n", pos, close)


def write_text(root: FbxNode, path: str | os.PathLike, version: int = 7400) -> None:
    """Write a node tree as an ASCII FBX file (object names in the text form ``Class::name``)."""
    out = [f"; FBX {version // 1000}.{version // 100 % 10}.{version % 100 // 10} project file\n"]
    stack = [(iter(root.children), 0)]
    while stack:
        children, depth = stack[-1]
        node = next(children, None)
        if node is None:
            stack.pop()
            if stack:
                out.append("\t" * (depth - 1) + "}\n")
            continue
        values = ", ".join(_text_value(v, depth) for v in node.values)
        out.append("\t" * depth + f"{node.name}: {values}")
        if node.children:
            out.append(" {\n")
            stack.append((iter(node.children), depth + 1))
        else:
            out.append("\n")
    with open(path, "w", encoding="utf-8") as f:
        f.write("".join(out))


def _text_value(value, depth: int) -> str:
    if isinstance(value, np.ndarray):
        items = ",".join(repr(float(x)) if value.dtype.kind == "f" else str(int(x)) for x in value.ravel())
        return f"*{value.size} {{\n{chr(9) * (depth + 1)}a: {items}\n{chr(9) * depth}}}"
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, bytes):
        return '"' + value.hex() + '"'
    text = str(value)
    if "\x00\x01" in text:
        cls, name = object_name(text)
        text = f"{cls}::{name}"
    return '"' + text.replace('"', "&quot;") + '"'
