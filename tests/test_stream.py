"""Recognition while frames arrive: over a loopback TCP socket at real speed, through a file still
being written, from a hostile server; the final segments against offline recognition."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from conftest import SHARED, sample
from mocapclass import Classifier, read_bvh
from mocapclass.io.sources import MAX_ROW_BYTES, FrameRows, parse_address, tcp_frames
from mocapclass.library.stream import StreamRecognizer

CLASSIFIER = Classifier.from_store()  # the shipped walk/run/jump model (or ./learned)


def _rows(scene, axis: bool = False) -> list[bytes]:
    rows = [" ".join(f"{v:.6f}" for v in row) for row in scene.motion.values]
    return [(f"0 Avatar00 {r} ||" if axis else r + "\n").encode() for r in rows]


class _Server:
    """A loopback capture server: sends ``chunks`` to the one client, ``pace_s`` apart, then closes."""

    def __init__(self, chunks, pace_s: float = 0.0, reset: bool = False):
        self.socket = socket.create_server(("127.0.0.1", 0))
        self.port = self.socket.getsockname()[1]
        self.chunks, self.pace_s, self.reset = chunks, pace_s, reset
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        connection, _ = self.socket.accept()
        start = time.perf_counter()
        try:
            for k, chunk in enumerate(self.chunks):
                connection.sendall(chunk)
                wait = start + (k + 1) * self.pace_s - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
        except OSError:
            pass
        if self.reset:  # drop the connection hard (RST), as a crashed capture program does, once read
            time.sleep(1.0)
            connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")
        connection.close()
        self.socket.close()


def _segments(result):
    return [(s.class_path, s.start_frame, s.end_frame) for s in result.segments]


def _close_enough(streamed, offline, fps, tolerance_s=0.2):
    return len(streamed) == len(offline) and all(
        a[0] == b[0] and abs(a[1] - b[1]) <= tolerance_s * fps and abs(a[2] - b[2]) <= tolerance_s * fps
        for a, b in zip(streamed, offline))


def test_a_real_take_replayed_over_tcp_at_real_speed_gives_events_then_the_offline_segments():
    path = sample("m21_walk.bvh")
    scene = read_bvh(path)
    server = _Server(_rows(scene, axis=True), pace_s=scene.motion.frame_time_s)
    stream = CLASSIFIER.stream(scene.skeleton, scene.motion.frame_time_s)
    rows = FrameRows(scene.skeleton.channel_count)
    events, arrived = [], []
    for frames in tcp_frames("127.0.0.1", server.port, rows):
        for event in stream.push(frames):
            events.append(event)
            arrived.append(stream.frames_received)
    events += stream.close()
    assert rows.bad == 0 and stream.frames_received == scene.motion.frame_count
    started = [e for e in events if e.kind == "started"]
    assert started and started[0].cls == "walk"
    assert arrived and arrived[0] < scene.motion.frame_count  # announced while the take was still arriving
    ended = [e for e in events if e.kind == "ended"]
    assert ended and ended[-1].cls == "walk"
    offline = CLASSIFIER.recognize(path)
    assert _segments(stream.result()) == _segments(offline)


def test_listen_prints_json_events_and_the_final_segments(tmp_path):
    path = sample("dataset-1_run_active_001.bvh")
    scene = read_bvh(path)
    server = _Server(_rows(scene), pace_s=scene.motion.frame_time_s / 4)
    out = subprocess.run([sys.executable, "-m", "mocapclass", "listen", "--skeleton", path, "--json",
                          f"tcp://127.0.0.1:{server.port}"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    events, final = lines[:-1], lines[-1]
    assert [e["event"] for e in events if e["event"] in ("started", "ended")][:2] == ["started", "ended"]
    assert all(e["class"] == "run" for e in events if "class" in e)
    offline = CLASSIFIER.recognize(path)
    assert [(s["class"], s["start_frame"], s["end_frame"]) for s in final["segments"]] == _segments(offline)
    assert final["frames"] == scene.motion.frame_count


def test_a_file_still_being_written_is_followed_until_it_stops_growing(tmp_path):
    path = sample("m21_walk.bvh")
    text = open(path, "rb").read()
    cut = text.index(b"Frame Time:")
    cut = text.index(b"\n", cut) + 1
    growing = tmp_path / "growing.bvh"
    growing.write_bytes(text[:cut])
    rows = text[cut:].splitlines(keepends=True)

    def write():
        with open(growing, "ab") as f:
            for k in range(0, len(rows), 10):
                f.write(b"".join(rows[k:k + 10])[:-3] if k + 10 >= len(rows) else b"".join(rows[k:k + 10]))
                f.flush()
                time.sleep(0.05)
            f.write(rows[-1][-3:])  # the last row completed after a pause, as an exporter's last write

    writer = threading.Thread(target=write)
    writer.start()
    out = subprocess.run([sys.executable, "-m", "mocapclass", "recognize", "--follow", str(growing), "--idle", "1.5",
                          "--json"], capture_output=True, text=True, timeout=120)
    writer.join()
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    assert any(e.get("event") == "started" for e in lines[:-1])
    offline = CLASSIFIER.recognize(path)
    assert [(s["class"], s["start_frame"], s["end_frame"]) for s in lines[-1]["segments"]] == _segments(offline)


def test_a_hostile_server_is_counted_warned_once_and_survived():
    path = sample("dataset-1_run_active_001.bvh")
    scene = read_bvh(path)
    good = _rows(scene)
    junk = [b"hello capture\n", b"1 2 3\n", b"\x00\xff\xfe binary \x01\n", b"nan " * scene.skeleton.channel_count + b"\n",
            b"x" * (3 * MAX_ROW_BYTES), b" still the long row\n"]
    server = _Server(good[:30] + junk + good[30:] + [b"1 2 3"])
    out = subprocess.run([sys.executable, "-m", "mocapclass", "listen", "--skeleton", path,
                          f"tcp://127.0.0.1:{server.port}"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    warnings = [line for line in out.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 2, out.stderr  # the first bad row, and the count at the end
    assert "6 rows that were not frames were skipped" in warnings[-1] and f"({len(good)} frames read)" in warnings[-1]
    final = [line for line in out.stdout.splitlines() if line.startswith(f"tcp://127.0.0.1:{server.port}: ")]
    assert final and "run" in final[0]  # the final segments still printed


def test_a_dropped_connection_ends_cleanly_with_the_segments_so_far():
    path = sample("dataset-1_run_active_001.bvh")
    scene = read_bvh(path)
    server = _Server(_rows(scene), pace_s=0.01, reset=True)
    out = subprocess.run([sys.executable, "-m", "mocapclass", "listen", "--skeleton", path,
                          f"tcp://127.0.0.1:{server.port}"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    assert any(line.startswith(f"tcp://127.0.0.1:{server.port}: ") for line in out.stdout.splitlines())  # the final


def test_row_reader_memory_stays_bounded_whatever_arrives():
    rows = FrameRows(3)
    for _ in range(200):  # 12.8 MB with no line end
        assert len(rows.feed(b"7" * 65536)) == 0
        assert len(rows._pending) <= MAX_ROW_BYTES
    assert rows.bad == 1
    frames = rows.feed(b" tail\n1 2 3\n4 5\n6 7 8")
    assert frames.tolist() == [[1, 2, 3]] and rows.bad == 2
    assert rows.finish().tolist() == [[6, 7, 8]]


def test_nothing_listening_is_one_error_line():
    free = socket.create_server(("127.0.0.1", 0))
    port = free.getsockname()[1]
    free.close()
    out = subprocess.run([sys.executable, "-m", "mocapclass", "listen", "--skeleton", sample("m21_walk.bvh"),
                          f"tcp://127.0.0.1:{port}"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith(f"mocapclass: error: tcp://127.0.0.1:{port}: cannot connect")


def test_addresses_and_bad_options():
    assert parse_address("tcp://capture-pc:7001") == ("capture-pc", 7001)
    assert parse_address("10.0.0.5") == ("10.0.0.5", 7001)
    with pytest.raises(ValueError, match="only tcp://"):
        parse_address("udp://x:1")
    with pytest.raises(ValueError, match="port"):
        parse_address("tcp://x:99999")
    scene = read_bvh(sample("m21_walk.bvh"))
    with pytest.raises(ValueError, match="window_s"):
        CLASSIFIER.stream(scene.skeleton, scene.motion.frame_time_s, window_s=1.0)
    stream = CLASSIFIER.stream(scene.skeleton, scene.motion.frame_time_s)
    with pytest.raises(ValueError, match="rows of"):
        stream.push(np.zeros((3, 5)))


def test_memory_is_the_window_whatever_the_length_of_the_stream():
    scene = read_bvh(sample("m21_walk.bvh"))
    stream = StreamRecognizer(CLASSIFIER.recognizer, scene.skeleton, scene.motion.frame_time_s, window_s=4.0,
                              hop_s=1.0, settle_s=1.0)
    values = np.concatenate([scene.motion.values] * 10)  # 27 s of walking, back and forth
    for k in range(0, len(values), 50):
        stream.push(values[k:k + 50])
        assert len(stream._values) <= 2 * stream._window
    stream.close()
    assert stream.frames_received == len(values)
    frames = {}
    for s in stream.result().segments:
        frames[s.class_path] = frames.get(s.class_path, 0) + s.frames
    assert max(frames, key=frames.get) == "walk"  # (the jumps back to the start take some frames for others)


LONG_TAKES = ("cmu/cmu_01_01_forward_jumps_turn_around.bvh", "cmu/m21_wipe.bvh",  # 23 s each
              "extra/snu_wd2_Physics_Jump03.bvh", "bandai1/dataset-1_dance-short_normal_001.bvh")  # 33 s, 63 s


@pytest.mark.skipif(not all((SHARED / t).is_file() for t in LONG_TAKES), reason="needs ../shared/data (long takes)")
def test_takes_longer_than_the_window_stream_to_the_offline_segments():
    """Real takes of 23 to 63 s (four sources, 30 and 120 fps), streamed whole 0.1 s at a time:
    most offline segments come out with the same class and both boundaries within 0.2 s (measured
    with the shipped model: 25 of 28; the three others, a woody2 jump ending 0.23 s apart and a
    dance's two runs, one named walk in its window, missed before a gait needed a step too, when
    stepless runs of the wipe and the dance made it 33 of 36)."""
    matched = total = 0
    for take in LONG_TAKES:
        path = str(SHARED / take)
        scene = read_bvh(path)
        fps = 1 / scene.motion.frame_time_s
        stream = CLASSIFIER.stream(scene.skeleton, scene.motion.frame_time_s)
        step = int(round(fps / 10))
        for k in range(0, scene.motion.frame_count, step):
            stream.push(scene.motion.values[k:k + step])
        stream.close()
        streamed, offline = _segments(stream.result()), _segments(CLASSIFIER.recognize(path))
        matched += sum(1 for b in offline if any(_close_enough([a], [b], fps) for a in streamed))
        total += len(offline)
    assert matched >= 0.85 * total and total - matched <= 3, (matched, total)


REPEATED_JUMPS = ("cmu/m21_jump.bvh", "extra/snu_wd2_Physics_Jump01.bvh")


@pytest.mark.skipif(not all((SHARED / t).is_file() for t in REPEATED_JUMPS), reason="needs ../shared/data (jump takes)")
def test_a_stream_gives_one_motion_as_one_segment():
    """Repeated jumps streamed 0.1 s at a time: windows that cut one jumping in two gave two
    touching jump segments (m21_jump at frame 363, a woody2 take at 456); the second continues
    the first, which is ended again from its start (issue 46: one motion, one segment)."""
    for take in REPEATED_JUMPS:
        scene = read_bvh(SHARED / take)
        stream = CLASSIFIER.stream(scene.skeleton, scene.motion.frame_time_s)
        step = int(round(1 / scene.motion.frame_time_s / 10))
        events = []
        for k in range(0, scene.motion.frame_count, step):
            events += stream.push(scene.motion.values[k:k + step])
        events += stream.close()
        segments = _segments(stream.result())
        assert segments, take
        assert all(b[1] > a[2] + 1 or b[0] != a[0] for a, b in zip(segments, segments[1:])), (take, segments)
        ended = [e for e in events if e.kind == "ended"]  # the last ended event of each segment is it
        for cls, first, last in segments:
            assert any(e.cls == cls and e.start_frame == first and e.frame == last for e in ended), (take, cls, first)


def test_ctrl_c_stops_listen_cleanly_with_the_segments_so_far():
    import signal

    path = sample("dataset-1_walk_normal_001.bvh")  # 6.5 s, sent at real speed: stopped half way
    scene = read_bvh(path)
    server = _Server(_rows(scene), pace_s=scene.motion.frame_time_s)
    listen = subprocess.Popen([sys.executable, "-m", "mocapclass", "listen", "--skeleton", str(path),
                               f"tcp://127.0.0.1:{server.port}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # (as at a terminal: a test run started in the background by a shell ignores SIGINT, and its children would)
    first = listen.stdout.readline()  # the first event: frames are flowing
    assert json.loads(first)["event"] in ("started", "unknown")
    listen.send_signal(signal.SIGINT)
    out, err = listen.communicate(timeout=60)
    assert listen.returncode == 0, err
    assert "Traceback" not in err and "stopped" in err
    final = next(line for line in out.splitlines() if line.startswith(f"tcp://127.0.0.1:{server.port}: "))
    frames = int(final.split(" frames,")[0].rsplit(" ", 1)[1])
    assert 0 < frames < scene.motion.frame_count


def test_a_stream_within_one_window_ends_with_the_offline_answer_even_after_deciding_segments(tmp_path):
    """Segments decided while the frames came (settle 1 s) are named and described again at the end
    when the whole stream fits in the window: the result is the offline recognition, details too.
    The stream: a Bandai-Namco walk, then a run of the same actor's skeleton (9 s at 30 fps)."""
    from mocapclass.io.formats.bvh import write_bvh
    from mocapclass.body.scene import Motion, Scene

    walk, run = read_bvh(sample("dataset-1_walk_normal_001.bvh")), read_bvh(sample("dataset-1_run_active_001.bvh"))
    values = np.concatenate([walk.motion.values, run.motion.values])
    path = tmp_path / "walk_then_run.bvh"
    write_bvh(Scene(walk.skeleton, Motion(walk.motion.frame_time_s, values), str(path)), path)
    values = read_bvh(path).motion.values  # as the file holds them (six decimals)
    stream = StreamRecognizer(CLASSIFIER.recognizer, walk.skeleton, walk.motion.frame_time_s, window_s=10.0,
                              hop_s=0.5, settle_s=1.0)
    events = []
    for k in range(0, len(values), 3):
        events += stream.push(values[k:k + 3])
    assert any(e.kind == "ended" for e in events)  # decided before the end
    stream.close()
    offline = CLASSIFIER.recognize(str(path))
    full = lambda r: [(s.class_path, s.start_frame, s.end_frame, s.score, s.details) for s in r.segments]  # noqa: E731
    assert full(stream.result()) == full(offline)


SEPARATE_JUMPS = ("cmu/cmu_01_01_forward_jumps_turn_around.bvh", "cmu/m21_jump.bvh")


@pytest.mark.skipif(not all((SHARED / t).is_file() for t in SEPARATE_JUMPS), reason="needs ../shared/data (jump takes)")
def test_a_later_segment_of_the_class_announced_is_announced_when_it_starts():
    """Jumps with turns or holds between, streamed 0.1 s at a time with the shipped model: each
    segment's class is announced as started within 1 s of capture of its first frame. A jump that
    came while the one before it was still to be decided was announced only once that one was
    (measured 2.26 and 2.16 s on 01_01, 2.38 s on m21_jump; now at most 0.76 s)."""
    for take in SEPARATE_JUMPS:
        scene = read_bvh(SHARED / take)
        fps = 1 / scene.motion.frame_time_s
        stream = CLASSIFIER.stream(scene.skeleton, scene.motion.frame_time_s)
        step = int(round(fps / 10))
        events = []
        for k in range(0, scene.motion.frame_count, step):
            events += stream.push(scene.motion.values[k:k + step])
        events += stream.close()
        segments = stream.result().segments
        assert len(segments) >= 2, take
        for s in segments:
            announced = [e.at_frame for e in events if e.kind == "started" and e.cls == s.class_path
                         and e.at_frame >= s.start_frame - fps]
            assert announced and min(announced) - s.start_frame <= fps, (take, s.class_path, s.start_frame)
