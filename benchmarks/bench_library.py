"""A capture library at scale: describe throughput, search on a large catalog, search by example.

Usage: python benchmarks/bench_library.py [--data DIR] [--takes 100000] [--similar-takes 10000] [--skip-describe]
       [--repeats 2] [--parts 2,3,4]

1. ``describe`` of every shared take (the shipped model, catalog only, no MPEG-7) with 1 and 2
   local worker processes and on a dask.distributed LocalCluster of 1 and 2 workers, ``--repeats``
   runs of each interleaved (the machine is noisy): takes per second of the median run and the
   ratio (target >= 1.7x with 2 workers).
2. ``search`` on a catalog of ``--takes`` takes with ten segments each, made by replicating the real
   catalog's takes (new paths) and each take's segments (shifted in time): class queries and
   overlap queries (``a+b``), the first 100 hits (``search --limit 100``) and all of them
   (targets 50 ms and 200 ms), beside the time to read a class's rows alone.
3. ``similar`` over ``--similar-takes`` takes (the real ones replicated): seconds per query and the
   share of the library its lower bound pruned (target 2 s).
4. Retrieval quality on the real catalog: each labelled take's moving stretch queried, the top 10
   stretches of other takes (among the Bandai-Namco takes of its ten contents, and among every
   walk, run and jump take), mean precision@10 beside that of a random ranking (target 0.85); and
   across rigs: each walk, run and jump take against every labelled take of the other rig
   families, precision at min(10, how many of its class the library holds) (target 0.80).
"""

from __future__ import annotations

import argparse
import csv
import logging
import os
import shutil
import sqlite3
import statistics
import tempfile
import time
from pathlib import Path

from mocapclass.store.catalog import Catalog
from mocapclass.store.learned import LearnedStore
from mocapclass.library.dispatch import Scheduler
from mocapclass.library.search import catalog_search, describe
from mocapclass.library.similar import similar

ROOT = Path(__file__).resolve().parent.parent
CONTENTS = ("walk", "run", "dash", "walk-back", "walk-left", "walk-right", "bow", "bye", "byebye", "guide")


def _describe(takes_folder: Path, catalog: Path, jobs: int = 1, scheduler=None) -> tuple[int, float]:
    if catalog.exists():
        catalog.unlink()
    started = time.perf_counter()
    summary = describe([str(takes_folder)], LearnedStore(ROOT / "learned"), catalog=catalog, mpeg7=False, jobs=jobs,
                       scheduler=scheduler)
    return summary["described"], time.perf_counter() - started


def throughput(data: Path, work: Path, repeats: int) -> Path:
    print(f"1. describe throughput on the shared takes (shipped model, catalog only; {repeats} runs each, "
          "interleaved, median)")
    try:
        import dask
        import distributed
    except ImportError:
        distributed = None
        print("   dask.distributed not installed: cluster runs skipped")
    times: dict[str, list[float]] = {}
    count = 0
    for _ in range(repeats):
        for jobs in (1, 2):
            count, seconds = _describe(data, work / f"local{jobs}.sqlite", jobs=jobs)
            times.setdefault(f"local processes -j {jobs}", []).append(seconds)
        if distributed is None:
            continue
        for workers in (1, 2):  # workers as the README starts them: one thread, no statistical profiler
            with dask.config.set({"distributed.worker.profile.enabled": False}), \
                    distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                             dashboard_address=None, silence_logs=logging.ERROR) as cluster:
                count, seconds = _describe(data, work / f"dask{workers}.sqlite", scheduler=Scheduler(cluster.scheduler_address))
            times.setdefault(f"dask LocalCluster, {workers} worker{'s' * (workers > 1)}", []).append(seconds)
    rate = {}
    for name, runs in times.items():
        rate[name] = count / statistics.median(runs)
        print(f"   {name:30s} {count} takes in {', '.join(f'{t:.1f}' for t in runs)} s, {rate[name]:.1f} takes/s", flush=True)
    names = list(rate)
    print(f"   2 against 1: local {rate[names[1]] / rate[names[0]]:.2f}x"
          + (f", dask {rate[names[3]] / rate[names[2]]:.2f}x" if len(names) == 4 else "") + " (target 1.7x)")
    return work / "local2.sqlite"


def replicate(real: Path, target: Path, takes: int, segments_per_take: int = 10) -> None:
    """A catalog of ``takes`` takes: the real ones copied under new paths, each copy's segments (and
    their overlaps) repeated end to end (shifted by the take's length) up to ``segments_per_take``."""
    shutil.copy(real, target)
    db = sqlite3.connect(target, isolation_level=None)
    originals = [t for (t,) in db.execute("SELECT id FROM takes")]
    per_take = {t: db.execute("SELECT class_path, first_frame, last_frame, start_s, end_s, score, steps FROM segments "
                              "WHERE take = ? ORDER BY n", (t,)).fetchall() for t in originals}
    overlaps = {t: db.execute("SELECT a, b, first_frame, last_frame, start_s, end_s, score FROM overlaps WHERE take = ?",
                              (t,)).fetchall() for t in originals}
    info = {t: db.execute("SELECT path, size, mtime, frames, fps, duration_s, store, best, best_score, unknown_frames "
                          "FROM takes WHERE id = ?", (t,)).fetchone() for t in originals}
    for table in ("overlaps", "segments", "key_poses", "takes"):
        db.execute(f"DELETE FROM {table}")
    db.execute("BEGIN")
    ids = [t for t in originals if per_take[t]]
    for n in range(takes):
        source = ids[n % len(ids)]
        path, size, mtime, frames, fps, duration, store, best, best_score, unknown = info[source]
        path = f"/library/{n // 1000:03d}/{n:06d}_{os.path.basename(path)}"
        cursor = db.execute("INSERT INTO takes (path, size, mtime, frames, fps, duration_s, store, best, best_score, "
                            "unknown_frames, description) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, NULL)",
                            (path, size, mtime, frames * segments_per_take, fps, duration * segments_per_take, store,
                             best, best_score, unknown))
        take = cursor.lastrowid
        rows, stretches, repeat = [], [], 0
        while len(rows) < segments_per_take:
            shift, seconds = repeat * frames, repeat * duration
            for cls, first, last, start, end, score, steps in per_take[source]:
                if len(rows) < segments_per_take:
                    rows.append((cls, path, first + shift, len(rows), last + shift, start + seconds, end + seconds,
                                 score, steps, take))
            stretches += [(a, b, take, first + shift, last + shift, start + seconds, end + seconds, score)
                          for a, b, first, last, start, end, score in overlaps[source]]
            repeat += 1
        db.executemany("INSERT INTO segments VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
        db.executemany("INSERT INTO overlaps VALUES (?, ?, ?, ?, ?, ?, ?, ?)", stretches)
    db.execute("COMMIT")
    db.close()


def _timed(call, repeats: int = 5) -> tuple[float, int]:
    times, count = [], 0
    for _ in range(repeats):
        started = time.perf_counter()
        count = len(call())
        times.append(time.perf_counter() - started)
    return statistics.median(times), count


def search_speed(real: Path, work: Path, takes: int) -> None:
    big = work / "big.sqlite"
    started = time.perf_counter()
    replicate(real, big, takes)
    with Catalog(big, create=False) as book:
        total, overlaps = (book._db.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0] for t in ("segments", "overlaps"))
        print(f"\n2. search on a catalog of {book.take_count()} takes, {total} segments, {overlaps} overlapping pairs "
              f"(built in {time.perf_counter() - started:.0f} s)")
        for query, target in (("jump", 50), ("walk", 50), ("walk+run", 200), ("jump+walk", 200)):
            for limit in (100, None):
                seconds, count = _timed(lambda: catalog_search(query, book, limit=limit))
                print(f"   {query:9s} {'all hits' if limit is None else 'first 100':9s}: {count:7d} hits in "
                      f"{seconds * 1000:7.1f} ms (target {target} ms)", flush=True)
        seconds, count = _timed(lambda: book._db.execute("SELECT path, class_path, first_frame, last_frame, start_s, "
                                                         "end_s, score FROM segments WHERE class_path = 'jump'").fetchall())
        print(f"   (reading the {count} jump rows alone, no join and no hits made: {seconds * 1000:.1f} ms)")


def replicate_key_poses(real: Path, target: Path, takes: int) -> None:
    shutil.copy(real, target)
    db = sqlite3.connect(target, isolation_level=None)
    originals = db.execute("SELECT t.id, t.path FROM takes t JOIN key_poses k ON k.take = t.id").fetchall()
    db.execute("BEGIN")
    for n in range(takes - len(originals)):
        source, path = originals[n % len(originals)]
        cursor = db.execute("INSERT INTO takes (path, size, mtime, frames, fps, duration_s, store, best, best_score, "
                            "unknown_frames, description) SELECT ?, size, mtime, frames, fps, duration_s, store, best, "
                            "best_score, unknown_frames, NULL FROM takes WHERE id = ?",
                            (f"/library/copy{n:06d}_{os.path.basename(path)}", source))
        db.execute("INSERT INTO key_poses SELECT ?, rate_hz, duration_s, first_frame, frame_time_s, count, frames, vals, track, "
                   "low, high FROM key_poses WHERE take = ?", (cursor.lastrowid, source))
    db.execute("COMMIT")
    db.close()


def similar_speed(real: Path, work: Path, data: Path, takes: int) -> None:
    big = work / "similar.sqlite"
    replicate_key_poses(real, big, takes)
    clips = [data / "cmu" / "m21_walk.bvh", data / "bandai1" / "dataset-1_bye_normal_001.bvh",
             data / "cmu" / "xia_angry_13_000.bvh", data / "extra" / "snu_wd2_long_broad_jump.bvh"]
    with Catalog(big, create=False) as book:
        print(f"\n3. similar over {book.take_count()} takes (the real ones replicated)")
        similar(clips[0], book, k=10)  # once untimed: the first key poses import scipy.signal
        for clip in clips:
            if not clip.exists():
                continue
            started = time.perf_counter()
            found = similar(clip, book, k=10)
            seconds = time.perf_counter() - started
            print(f"   {clip.name:36s} {seconds:6.2f} s, {found.aligned} of {found.candidates} aligned, "
                  f"{found.pruned_share:.1%} pruned (target 2 s)", flush=True)


def tune_half(group: list[dict]) -> set[str]:
    """Every other take of each class, in file order: the half the representation was chosen on."""
    order: dict[str, list[str]] = {}
    for r in sorted(group, key=lambda r: r["file"]):
        order.setdefault(r["class"], []).append(r["path"])
    return {p for paths in order.values() for p in paths[0::2]}


def retrieval(real: Path, data: Path) -> None:
    with open(data / "labels.csv", newline="") as f:
        rows = [dict(r, path=os.path.abspath(data / r["file"])) for r in csv.DictReader(f)]
    bandai = [r for r in rows if r["file"].startswith("bandai1/") and r["class"] in CONTENTS]
    locomotion = [r for r in rows if r["class"] in ("walk", "run", "jump")]
    print("\n4. retrieval on the shared takes: top 10 stretches of other takes, mean precision@10 (all queries; "
          "the half of each class's takes, in file order, the columns were chosen on / the other half)")
    with Catalog(real, create=False) as book:
        for title, group in (("Bandai-Namco, ten contents", bandai), ("walk, run and jump, every rig", locomotion)):
            label = {r["path"]: r["class"] for r in group}
            among = set(label)
            tune = tune_half(group)
            precisions, chance = {}, []
            started = time.perf_counter()
            for r in group:
                found = similar(r["path"], book, k=10, exclude=r["path"], among=among)
                if found.matches:
                    precisions[r["path"]] = sum(label[m.take] == r["class"] for m in found.matches) / len(found.matches)
                same = sum(c == r["class"] for p, c in label.items() if p != r["path"])
                chance.append(same / (len(label) - 1))
            halves = [statistics.mean(v for p, v in precisions.items() if (p in tune) == side) for side in (True, False)]
            print(f"   {title:32s} {statistics.mean(precisions.values()):.3f} over {len(precisions)} queries "
                  f"(tune half {halves[0]:.3f}, report half {halves[1]:.3f}; random ranking "
                  f"{statistics.mean(chance):.3f}; {time.perf_counter() - started:.0f} s; target 0.85)", flush=True)
        cross_rig(book, rows, locomotion)
        label = {r["path"]: r["class"] for r in rows}
        take = os.path.abspath(data / "cmu" / "cmu_131_01_start_walk_stop.bvh")
        for frames, what in (("528-811", "its walk, as recognized"), ("200-500", "turning on the spot before it")):
            found = similar(f"{take}:{frames}", book, k=5, exclude=take)
            print(f"   CMU 131_01 frames {frames} ({what}): the 5 nearest of other takes are "
                  + ", ".join(f"{label.get(m.take, '?')} ({os.path.basename(m.take)})" for m in found.matches), flush=True)


def rig_family(row: dict) -> str:
    """Bandai-Namco's rig, SNU's (extra/), or CMU's (CMU, its 21-joint retargets, Xia retargeted to it)."""
    name = row["file"]
    return "bandai" if name.startswith("bandai1/") else "snu" if name.startswith("extra/") else "cmu"


def cross_rig(book: Catalog, rows: list[dict], queries: list[dict]) -> None:
    """Each walk, run and jump take queried against every labelled take of the other rig families:
    precision at min(10, the library's takes of its class)."""
    label = {r["path"]: r["class"] for r in rows}
    family = {r["path"]: rig_family(r) for r in rows}
    tune = tune_half(queries)
    precisions, chance = {}, []
    started = time.perf_counter()
    for r in queries:
        among = {p for p in label if family[p] != family[r["path"]]}
        relevant = sum(label[p] == r["class"] for p in among)
        if not relevant:
            continue
        k = min(10, relevant)
        found = similar(r["path"], book, k=k, exclude=r["path"], among=among)
        if found.matches:
            precisions[r["path"]] = sum(label[m.take] == r["class"] for m in found.matches) / k
        chance.append(relevant / len(among))
    halves = [statistics.mean(v for p, v in precisions.items() if (p in tune) == side) for side in (True, False)]
    print(f"   {'walk, run, jump across rigs':32s} {statistics.mean(precisions.values()):.3f} over {len(precisions)} "
          f"queries (tune half {halves[0]:.3f}, report half {halves[1]:.3f}; random ranking "
          f"{statistics.mean(chance):.3f}; {time.perf_counter() - started:.0f} s; target 0.80): the library every "
          "labelled take of the other rig families (Bandai-Namco, CMU's, SNU's)", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--takes", type=int, default=100_000)
    parser.add_argument("--similar-takes", type=int, default=10_000)
    parser.add_argument("--skip-describe", action="store_true", help="one describe with -j 2 instead of part 1")
    parser.add_argument("--repeats", type=int, default=2, help="runs of each describe in part 1 (default 2)")
    parser.add_argument("--parts", default="2,3,4", help="which of parts 2-4 to run after describing (default all)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        if args.skip_describe:
            _describe(args.data, work / "local2.sqlite", jobs=2)
            real = work / "local2.sqlite"
        else:
            real = throughput(args.data, work, args.repeats)
        parts = set(args.parts.split(","))
        if "2" in parts:
            search_speed(real, work, args.takes)
        if "3" in parts:
            similar_speed(real, work, args.data, args.similar_takes)
        if "4" in parts:
            retrieval(real, args.data)


if __name__ == "__main__":
    main()
