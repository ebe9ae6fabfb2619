"""Mutations of real files for the fuzz tests: each yields (what was done, the mutated bytes).

Deterministic (a seeded generator), so a failing case can be replayed by its seed and index.
"""

from __future__ import annotations

import re
import struct
import zlib

import numpy as np

_NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
_ODD_NUMBERS = [b"nan", b"NaN", b"inf", b"-inf", b"1e308", b"-1e308", b"1e999", b"99999999999999999999999",
                b"-0", b"0", b"1000000000", b"4294967296", b"-2147483649", b"0x10", b"1,5", b""]


def mutate(data: bytes, rng: np.random.Generator) -> tuple[str, bytes]:
    """One random mutation of ``data``."""
    kind = rng.integers(9)
    n = len(data)
    if kind == 0 and n:  # truncation
        at = int(rng.integers(n))
        return f"truncated at {at}", data[:at]
    if kind == 1 and n:  # flipped bytes
        out = bytearray(data)
        spots = rng.integers(n, size=int(rng.integers(1, 9)))
        for at in spots:
            out[at] ^= int(rng.integers(1, 256))
        return f"flipped bytes at {sorted(spots.tolist())}", bytes(out)
    lines = data.split(b"\n")
    if kind == 2 and len(lines) > 1:  # deleted lines
        start = int(rng.integers(len(lines)))
        count = int(rng.integers(1, 4))
        return f"deleted lines {start}-{start + count - 1}", b"\n".join(lines[:start] + lines[start + count:])
    if kind == 3 and len(lines) > 1:  # duplicated lines
        start = int(rng.integers(len(lines)))
        count = int(rng.integers(1, 4))
        return (f"duplicated lines {start}-{start + count - 1}",
                b"\n".join(lines[:start + count] + lines[start:start + count] + lines[start + count:]))
    numbers = list(_NUMBER.finditer(data[:200_000]))
    if kind in (4, 5) and numbers:  # a number replaced by an odd one (NaN, inf, huge, wrong count)
        m = numbers[int(rng.integers(len(numbers)))]
        odd = _ODD_NUMBERS[int(rng.integers(len(_ODD_NUMBERS)))]
        return f"number at {m.start()} -> {odd!r}", data[:m.start()] + odd + data[m.end():]
    if kind == 6 and n:  # binary junk inserted
        at = int(rng.integers(n))
        junk = rng.integers(0, 256, size=int(rng.integers(1, 64)), dtype=np.uint8).tobytes()
        return f"junk at {at}", data[:at] + junk + data[at:]
    if kind == 7 and n:  # non-UTF-8 bytes in a name-like place
        words = list(re.finditer(rb"[A-Za-z_]{3,}", data[:200_000]))
        if words:
            m = words[int(rng.integers(len(words)))]
            return f"non-UTF-8 in {m.group()[:20]!r}", data[:m.start()] + b"\xff\xfe\xc3" + data[m.end():]
    # a 32-bit field overwritten with an extreme value (offsets, counts, lengths in binary files)
    if n >= 4:
        at = int(rng.integers(n - 3))
        value = [0, 0xFFFFFFFF, 0x7FFFFFFF, n, n + 1, 1 << 30][int(rng.integers(6))]
        out = bytearray(data)
        struct.pack_into("<I", out, at, value)
        return f"uint32 at {at} -> {value}", bytes(out)
    return "unchanged", data


def deep_bvh(levels: int) -> bytes:
    """A BVH whose joints nest ``levels`` deep (each joint one more level)."""
    out = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for k in range(1, levels):
        out += [f"JOINT j{k}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    out += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * levels
    width = 6 + 3 * (levels - 1)
    out += ["MOTION", "Frames: 2", "Frame Time: 0.033333", " ".join(["0"] * width), " ".join(["1"] * width)]
    return ("\n".join(out) + "\n").encode()


def deep_ascii_fbx(levels: int) -> bytes:
    return ("; FBX 7.4.0 project file\n" + "A: {\n" * levels + "}\n" * levels).encode()


def deep_xml(levels: int, root: str) -> bytes:
    return (f"<?xml version='1.0'?>\n<{root}>" + "<a>" * levels + "</a>" * levels + f"</{root}>").encode()


# --- binary FBX from a node tree (for a small real binary corpus) ------------------------------------


def _binary_value(v) -> bytes:
    if isinstance(v, np.ndarray):
        code, dtype = {"f": ("d", "<f8"), "i": ("l", "<i8"), "u": ("l", "<i8"), "b": ("b", "u1")}[v.dtype.kind]
        raw = np.ascontiguousarray(v, dtype=dtype).tobytes()
        packed = zlib.compress(raw)
        return code.encode() + struct.pack("<III", v.size, 1, len(packed)) + packed
    if isinstance(v, bool):
        return b"C" + struct.pack("<?", v)
    if isinstance(v, int):
        return b"L" + struct.pack("<q", v)
    if isinstance(v, float):
        return b"D" + struct.pack("<d", v)
    if isinstance(v, bytes):
        return b"R" + struct.pack("<I", len(v)) + v
    text = str(v)
    if "::" in text and text.split("::", 1)[0] in ("Model", "AnimCurveNode", "AnimCurve", "AnimStack", "AnimLayer"):
        cls, name = text.split("::", 1)
        text = f"{name}\x00\x01{cls}"
    raw = text.encode()
    return b"S" + struct.pack("<I", len(raw)) + raw


def binary_fbx(root, version: int = 7400) -> bytes:
    """A binary FBX file of a node tree (as :mod:`mocapclass.io.formats.fbx_tree` reads it)."""
    head = struct.Struct("<QQQB" if version >= 7500 else "<IIIB")
    out = bytearray(b"Kaydara FBX Binary  \x00\x1a\x00" + struct.pack("<I", version))

    def emit(node):
        start = len(out)
        out.extend(bytes(head.size))
        values = b"".join(_binary_value(v) for v in node.values)
        out.extend(node.name.encode() + values)
        for child in node.children:
            emit(child)
        if node.children:
            out.extend(bytes(head.size))
        head.pack_into(out, start, len(out), len(node.values), len(values), len(node.name.encode()))

    for node in root.children:
        emit(node)
    out.extend(bytes(head.size))
    return bytes(out)
