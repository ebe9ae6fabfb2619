"""Stream recognition: throughput, latency, memory over a long stream, and agreement with offline.

Usage: python benchmarks/bench_stream.py [--data DIR] [--minutes 2] [--memory-minutes 0] [--against REV]

Classes: the ten Bandai-Namco contents of bench_recognize.py (10 classes), or a store's
(``--store learned``: the shipped walk/run/jump). Stream: the real frames
of the CMU 120 fps takes (01_01, 131_01-03) laid end to end for ``--minutes``, pushed 12 frames
(0.1 s) at a time, on one thread (one BLAS thread). Printed:
- throughput: seconds of capture per second of computing (target >= 20x);
- latency: per segment of the stream's final answer, to the newest frame received when its
  ``started`` event came (the first of its class from 1 s before the segment on), in seconds of
  capture (median and 90th percentile): from the segment's first frame, and from its first key pose
  (of the offline recognition's; the earliest frame the motion can be known from, target <= 0.5 s;
  an event before it counts 0);
- agreement with offline recognition of the same frames as one file: the share of offline
  segments the stream gives with the same class and both boundaries within 0.2 s;
- with ``--memory-minutes M``: the process's resident memory every minute of an M-minute stream
  (target: flat);
- with ``--real-takes`` instead: every shared take over 12 s streamed whole, the agreement with
  its own offline recognition (what a user streaming a take and recognizing its file compares);
- with ``--joined-takes tune|report`` instead: bench_joined.py's takes of that half streamed, the
  share of their frames given offline's class;
- with ``--profile N`` instead: the N functions of most cumulative time over a 1-minute stream;
- with ``--against REV``: the throughput of this code and of revision REV's, each in fresh
  processes, interleaved, ``--repeats`` times (medians), and their ratio: the figure that holds
  from one machine to another (the same code ran at 6.3x on one and 14.3x on another).
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_recognize import learn_ten, long_take, older_source  # noqa: E402

from mocapclass import Classifier, read_bvh  # noqa: E402
from mocapclass.library.pipeline import read_features  # noqa: E402
from mocapclass.body.scene import Motion, Scene  # noqa: E402
from mocapclass.library.stream import StreamRecognizer  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run(recognizer, scene, block: int = 12, memory_every: int | None = None, **options):
    stream = StreamRecognizer(recognizer, scene.skeleton, scene.motion.frame_time_s, **options)
    events, memory = [], []
    values = scene.motion.values
    start = time.perf_counter()
    for k in range(0, len(values), block):
        events += stream.push(values[k:k + block])
        if memory_every and (k // block) % memory_every == 0:
            memory.append((k * scene.motion.frame_time_s / 60, rss_mb()))
    events += stream.close()
    return stream, events, time.perf_counter() - start, memory


def agreement(final, offline, fps: float) -> tuple[int, int]:
    """Offline top-level segments the stream gives with the same class and both boundaries within
    0.2 s, and all of them."""
    top = [s for s in offline.segments if "/" not in s.class_path]
    close = sum(1 for b in top if any(a.class_path == b.class_path and abs(a.start_frame - b.start_frame) <= 0.2 * fps
                                      and abs(a.end_frame - b.end_frame) <= 0.2 * fps for a in final))
    return close, len(top)


def frame_agreement(final, offline, frames: int) -> tuple[float, float]:
    """The share of frames the stream gives the class offline gives them (no class counts as
    one), over all frames and over those either names."""
    def labels(segments):
        out = np.full(frames, "", dtype=object)
        for s in segments:
            if "/" not in s.class_path:
                out[s.start_frame:s.end_frame + 1] = s.class_path
        return out

    a, b = labels(final), labels(offline.segments)
    named = (a != "") | (b != "")
    return float(np.mean(a == b)), float(np.mean(a[named] == b[named])) if named.any() else 1.0


def real_takes(recognizer, data: Path, **options) -> None:
    """Each shared BVH take longer than the window streamed whole, 0.1 s at a time, against its
    offline recognition."""
    matched = total = 0
    agreeing = frames = 0.0
    for path in sorted(data.rglob("*.bvh")):
        scene = read_bvh(path)
        if scene.motion.frame_count * scene.motion.frame_time_s <= 12.0:
            continue
        fps = 1 / scene.motion.frame_time_s
        stream, _, _, _ = run(recognizer, scene, block=max(1, int(round(fps / 10))), **options)
        offline = recognizer.recognize(read_features(str(path)))
        close, count = agreement(stream.result().segments, offline, fps)
        every, _ = frame_agreement(stream.result().segments, offline, scene.motion.frame_count)
        matched, total = matched + close, total + count
        agreeing, frames = agreeing + every * scene.motion.frame_count, frames + scene.motion.frame_count
        print(f"  {path.relative_to(data)}: {close} of {count}, frames {every:.3f}")
    print(f"real takes over 12 s: {matched} of {total} offline segments given by the stream, same class and both "
          f"boundaries within 0.2 s ({matched / max(total, 1):.0%}); frames given offline's class "
          f"{agreeing / max(frames, 1):.3f} (target >= 0.97)")


def joined_takes(data: Path, half: str, **options) -> None:
    """bench_joined.py's takes of the half (Bandai walk, run, byebye and guide of unseen styles
    joined, learned from the half's first style) streamed 0.1 s at a time, against their offline
    recognition."""
    from bench_generalize import HALVES, style
    from bench_joined import CLASSES, CYCLIC, join
    from mocapclass.recognition.model import ClassLearner
    from mocapclass.recognition.recognizer import Recognizer
    from mocapclass.store.learned import shipped_background
    from mocapclass import write_bvh
    with open(data / "labels.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["file"].startswith("bandai1/") and r["class"] in CLASSES]
    styles = HALVES[half]
    train = [r for r in rows if style(r) == styles[0]]
    models = ClassLearner(cyclic=CYCLIC).fit([read_features(str(data / r["file"])) for r in train],
                                             [r["class"] for r in train]).models_
    recognizer = Recognizer().fit(models, shipped_background())
    agreeing = frames = 0.0
    with tempfile.TemporaryDirectory() as folder:
        for k, test_style in enumerate(styles[1:]):
            order = CLASSES[k % len(CLASSES):] + CLASSES[:k % len(CLASSES)]
            files = {r["class"]: r["file"] for r in rows if style(r) == test_style and r["file"].endswith("_001.bvh")}
            scene, _ = join([data / files[c] for c in order], 0.2)
            path = Path(folder) / f"joined_{test_style}.bvh"
            write_bvh(scene, path)
            stream, _, _, _ = run(recognizer, read_bvh(path), block=max(1, int(round(1 / scene.motion.frame_time_s / 10))),
                                  **options)
            every, _ = frame_agreement(stream.result().segments, recognizer.recognize(read_features(str(path))),
                                       scene.motion.frame_count)
            agreeing, frames = agreeing + every * scene.motion.frame_count, frames + scene.motion.frame_count
            print(f"  {test_style}: frames {every:.3f}")
    print(f"bench_joined's {half} takes: frames given offline's class {agreeing / max(frames, 1):.3f} (target >= 0.97)")


def throughput_in_process(data: Path, path: Path, src: Path, store: Path | None) -> float:
    """Seconds of capture per second of computing, of the package at ``src``, in a fresh process."""
    env = dict(os.environ, PYTHONPATH=str(src))
    command = [sys.executable, __file__, "--data", str(data), "--throughput-of", str(path)]
    out = subprocess.run(command + (["--store", str(store)] if store else []), env=env, check=True,
                         capture_output=True, text=True).stdout
    return float(out.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--minutes", type=float, default=2.0)
    parser.add_argument("--memory-minutes", type=float, default=0.0)
    parser.add_argument("--window", type=float, help="StreamRecognizer window_s (default its own)")
    parser.add_argument("--hop", type=float, help="StreamRecognizer hop_s")
    parser.add_argument("--settle", type=float, help="StreamRecognizer settle_s")
    parser.add_argument("--store", type=Path, help="recognize with this learned store instead of the 10 classes")
    parser.add_argument("--against", help="also time the stream of this older revision (fresh processes, interleaved)")
    parser.add_argument("--repeats", type=int, default=2, help="runs of each with --against (medians)")
    parser.add_argument("--real-takes", action="store_true",
                        help="instead: stream every shared take longer than the window, against its offline segments")
    parser.add_argument("--joined-takes", choices=("tune", "report"),
                        help="instead: stream bench_joined.py's takes of this half, against their offline segments")
    parser.add_argument("--profile", type=int, metavar="N",
                        help="instead: profile a 1-minute stream, print the N functions of most cumulative time")
    parser.add_argument("--throughput-of", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    options = {k: v for k, v in (("window_s", args.window), ("hop_s", args.hop), ("settle_s", args.settle)) if v}
    threadpool_limits(1)
    if args.joined_takes:
        joined_takes(args.data, args.joined_takes, **options)
        return
    recognizer = learn_ten(args.data) if args.store is None else Classifier.from_store(args.store).recognizer
    if args.throughput_of:  # in a measuring process: warm up on 20 s, then time the whole stream
        scene = read_bvh(args.throughput_of)
        short = Scene(scene.skeleton, Motion(scene.motion.frame_time_s, scene.motion.values[:2400]), scene.source_path)
        run(recognizer, short)
        _, _, seconds, _ = run(recognizer, scene)
        print(scene.motion.frame_count * scene.motion.frame_time_s / seconds)
        return
    if args.real_takes:
        real_takes(recognizer, args.data, **options)
        return
    if args.profile:
        import cProfile
        import pstats

        with tempfile.TemporaryDirectory() as folder:
            scene = read_bvh(long_take(args.data, 1.0, Path(folder)))
        run(recognizer, scene, **options)  # warm: compiled kernels loaded
        profile = cProfile.Profile()
        profile.enable()
        run(recognizer, scene, **options)
        profile.disable()
        pstats.Stats(profile).sort_stats("cumulative").print_stats(args.profile)
        return
    if args.against:
        with tempfile.TemporaryDirectory() as folder:
            path = long_take(args.data, args.minutes, Path(folder))
            sources = {"this code": ROOT / "src", args.against: older_source(args.against, Path(folder))}
            runs: dict[str, list[float]] = {name: [] for name in sources}
            for _ in range(args.repeats):
                for name, src in sources.items():
                    runs[name].append(throughput_in_process(args.data, path, src, args.store))
                    print(f"  {name}: {runs[name][-1]:.1f}x real time", flush=True)
        new, old = (float(np.median(runs[name])) for name in sources)
        print(f"throughput, medians of {args.repeats}: this code {new:.1f}x, {args.against} {old:.1f}x real time: "
              f"{new / old:.2f} times as fast")
    with tempfile.TemporaryDirectory() as folder:
        path = long_take(args.data, args.minutes, Path(folder))
        scene = read_bvh(path)
        offline = recognizer.recognize(read_features(str(path)))
        stream, events, seconds, _ = run(recognizer, scene, **options)
    capture = scene.motion.frame_count * scene.motion.frame_time_s
    fps = 1 / scene.motion.frame_time_s
    print(f"{len(recognizer.models_)} classes; {capture:.0f} s of 120 fps capture in {seconds:.1f} s: "
          f"throughput {capture / seconds:.1f}x real time (target >= 20x)")
    final = stream.result().segments
    started = [e for e in events if e.kind == "started"]
    key_frames = np.rint(offline.key_poses.frames / offline.key_poses.rate_hz * fps).astype(int)
    latencies, from_key_pose = [], []
    for s in final:
        announced = [e.at_frame for e in started if e.cls == s.class_path and e.at_frame >= s.start_frame - fps]
        if announced:
            latencies.append((min(announced) - s.start_frame) / fps)
            inside = key_frames[(key_frames >= s.start_frame) & (key_frames <= s.end_frame)]
            if len(inside):
                from_key_pose.append(max(min(announced) - inside[0], 0) / fps)
    if latencies:
        print(f"latency, first frame to started event: median {np.median(latencies):.2f} s, 90th percentile "
              f"{np.percentile(latencies, 90):.2f} s over {len(latencies)} segments")
        print(f"latency, first key pose to started event: median {np.median(from_key_pose):.2f} s, 90th percentile "
              f"{np.percentile(from_key_pose, 90):.2f} s over {len(from_key_pose)} segments (target <= 0.5 s)")
    kinds = {k: sum(e.kind == k for e in events) for k in ("started", "ended", "withdrawn", "unknown")}
    print("events: " + ", ".join(f"{k} {v}" for k, v in kinds.items()))
    close, count = agreement(final, offline, fps)
    print(f"agreement with offline: {close} of {count} offline segments given by the stream, same class and "
          f"both boundaries within 0.2 s ({close / max(count, 1):.0%}); stream segments {len(final)}")
    every, named = frame_agreement(final, offline, scene.motion.frame_count)
    print(f"frames given offline's class: {every:.3f} of all, {named:.3f} of those either names (target >= 0.97)")
    if args.memory_minutes:
        with tempfile.TemporaryDirectory() as folder:
            scene = read_bvh(long_take(args.data, args.memory_minutes, Path(folder)))
        _, _, seconds, memory = run(recognizer, scene, memory_every=int(60 * fps / 12), **options)
        print(f"memory over a {args.memory_minutes:g}-minute stream ({seconds:.0f} s): "
              + ", ".join(f"{m:.0f} min {mb:.0f} MB" for m, mb in memory))


if __name__ == "__main__":
    main()
