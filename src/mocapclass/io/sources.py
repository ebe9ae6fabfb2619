"""Frames as they arrive: BVH frame rows from a capture program's TCP server, or from a BVH file
that is still being written.

Rows are the MOTION section's values, one frame a line, or the string form of Axis Neuron /
Axis Studio's "BVH broadcasting" (each frame led by the avatar's index and name and ended by
``||``). A row that is not a frame (other than one value per channel, not numbers, or longer than
:data:`MAX_ROW_BYTES` without an end) is counted and skipped, and the first one is reported; so
whatever the peer sends, memory stays bounded.
"""

from __future__ import annotations

import os
import re
import socket
import tempfile
import time
from collections.abc import Callable, Iterator

import numpy as np

from ..errors import MocapFormatError
from ..parameters import AXIS_PORT
from .formats import read_bvh
from ..body.scene import Scene

MAX_ROW_BYTES = 1 << 16  # a frame of 1,000 channels written with 12 characters each is 12 kB
READ_BYTES = 1 << 16
_ROW_END = re.compile(rb"\|\||\n")


class FrameRows:
    """Turns received bytes into frames of ``channels`` values: :meth:`feed` returns the complete
    frames in what has arrived; ``bad`` counts what was skipped, ``warn(message)`` is told the
    first time."""

    def __init__(self, channels: int, warn: Callable[[str], None] | None = None, source: str = "stream"):
        self.channels, self.warn, self.source = channels, warn, source
        self.bad = 0
        self.frames = 0
        self._pending = b""
        self._skipping = False  # inside an overlong row: drop up to its end

    def _bad(self, why: str) -> None:
        self.bad += 1
        if self.bad == 1 and self.warn:
            self.warn(f"{self.source}: {why}; skipped (rows that are not frames are counted, reported once)")

    def _row(self, row: bytes) -> np.ndarray | None:
        tokens = row.split()
        if not tokens:
            return None
        if len(tokens) == self.channels + 2 and tokens[0].isdigit() and not _number(tokens[1]):
            tokens = tokens[2:]  # Axis Neuron's lead: avatar index and name
        if len(tokens) != self.channels:
            self._bad(f"a row of {len(tokens)} values, expected {self.channels} (one per channel)")
            return None
        try:
            values = np.array([float(t) for t in tokens])
        except ValueError:
            self._bad(f"a row that is not numbers: {row[:40]!r}")
            return None
        if not np.all(np.isfinite(values)):
            self._bad("a row with a value that is not a finite number")
            return None
        return values

    def feed(self, data: bytes) -> np.ndarray:
        """The frames completed by ``data`` (F, channels)."""
        out = []
        data = self._pending + data
        start = 0
        for match in _ROW_END.finditer(data):
            row, start = data[start:match.start()], match.end()
            if self._skipping:
                self._skipping = False
                continue
            values = self._row(row)
            if values is not None:
                out.append(values)
        rest = data[start:]
        if len(rest) > MAX_ROW_BYTES:
            if not self._skipping:
                self._bad(f"a row longer than {MAX_ROW_BYTES} bytes with no end")
            self._skipping, rest = True, b""
        self._pending = rest
        self.frames += len(out)
        return np.array(out).reshape(-1, self.channels)

    def finish(self) -> np.ndarray:
        """The last row, if the stream ended without its line end."""
        rest, self._pending = self._pending, b""
        if self._skipping or not rest.strip():
            return np.zeros((0, self.channels))
        values = self._row(rest)
        if values is None:
            return np.zeros((0, self.channels))
        self.frames += 1
        return values[None]


def _number(token: bytes) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


def read_header(path: str | os.PathLike, fps: float | None = None) -> Scene:
    """The skeleton and frame rate of a stream from a BVH file: a whole take, or the header alone
    (HIERARCHY, optionally MOTION / Frames / Frame Time); ``fps`` where it gives no frame time."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc.strerror or exc}") from None
    return header_scene(path, raw, fps)


def header_scene(path: str, raw: bytes, fps: float | None = None) -> Scene:
    """:func:`read_header` of a file's bytes (a whole take's frames are not read)."""
    end = header_end(raw)
    raw = raw if end is None else raw[:end]
    if b"MOTION" not in raw:
        if fps is None:
            raise MocapFormatError(path, None, "the header has no MOTION section with a Frame Time: give --fps")
        raw = raw.rstrip() + f"\nMOTION\nFrames: 0\nFrame Time: {1.0 / fps:.9f}\n".encode()
    with tempfile.TemporaryDirectory() as folder:
        copy = os.path.join(folder, os.path.basename(path) or "header.bvh")
        with open(copy, "wb") as f:
            f.write(raw)
        try:
            scene = read_bvh(copy)
        except MocapFormatError as exc:
            raise MocapFormatError(path, exc.line, exc.what) from None
    if fps is not None:
        scene.motion.frame_time_s = 1.0 / fps
    return Scene(scene.skeleton, scene.motion, path)


def parse_address(text: str) -> tuple[str, int]:
    """``tcp://HOST:PORT`` (or ``HOST:PORT``, or ``HOST`` for :data:`AXIS_PORT`) -> (host, port)."""
    address = text[len("tcp://"):] if text.startswith("tcp://") else text
    if "://" in address:
        raise ValueError(f"{text}: only tcp://HOST:PORT streams are read")
    host, _, port = address.rpartition(":") if ":" in address else (address, "", str(AXIS_PORT))
    host = host.strip("[]") or "localhost"
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{text}: the port must be a number from 1 to 65535")
    return host, int(port)


def tcp_frames(host: str, port: int, rows: FrameRows, *, timeout_s: float = 10.0) -> Iterator[np.ndarray]:
    """Frames from a capture program's server, as they arrive, until it closes the connection
    (or drops it: the stream ends there)."""
    try:
        connection = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as exc:
        raise ConnectionError(f"tcp://{host}:{port}: cannot connect: {exc.strerror or exc}") from None
    with connection:
        connection.settimeout(0.5)  # wake now and then, so Ctrl-C is felt
        while True:
            try:
                data = connection.recv(READ_BYTES)
            except socket.timeout:
                continue
            except (ConnectionResetError, ConnectionAbortedError, BrokenPipeError):
                break
            if not data:
                break
            frames = rows.feed(data)
            if len(frames):
                yield frames
    last = rows.finish()
    if len(last):
        yield last


def header_end(raw: bytes) -> int | None:
    """Where a BVH file's frame rows start, once its header (to the ``Frame Time:`` line) is written."""
    match = re.search(rb"Frame\s*Time\s*:[^\n]*\n", raw)
    return match.end() if match else None


def follow_file(path: str | os.PathLike, idle_s: float, *, poll_s: float = 0.1, warn: Callable[[str], None] | None = None,
                fps: float | None = None) -> tuple[Scene, FrameRows, Iterator[np.ndarray]]:
    """A BVH file still being written: its header (waited for up to ``idle_s``; ``fps`` overrides
    its frame time), the row reader (what it skipped), and an iterator of the frames as they are
    appended, ending when the file has not grown for ``idle_s``."""
    path = os.fspath(path)
    waited = 0.0
    while True:
        try:
            with open(path, "rb") as f:
                head = f.read(1 << 20)
        except OSError as exc:
            raise MocapFormatError(path, None, f"cannot read: {exc.strerror or exc}") from None
        end = header_end(head)
        if end is not None:
            break
        if waited >= idle_s:
            raise MocapFormatError(path, None, f"no complete BVH header (to 'Frame Time:') after {idle_s:g} s")
        time.sleep(poll_s)
        waited += poll_s
    header = header_scene(path, head, fps)
    rows = FrameRows(header.skeleton.channel_count, warn, source=path)

    def frames() -> Iterator[np.ndarray]:
        with open(path, "rb") as f:
            f.seek(end)
            quiet = 0.0
            while True:
                data = f.read(READ_BYTES)
                if data:
                    quiet = 0.0
                    got = rows.feed(data)
                    if len(got):
                        yield got
                    continue
                if quiet >= idle_s:
                    break
                time.sleep(poll_s)
                quiet += poll_s
        last = rows.finish()
        if len(last):
            yield last

    return header, rows, frames()
