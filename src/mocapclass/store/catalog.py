"""A capture library's catalog: one SQLite file holding every described take, its segments and its
key poses, so that searching a library of 100,000 takes is a query, not 100,000 XML files parsed.

Written by :func:`~mocapclass.library.search.describe` (only the process that runs it writes; workers
return results), one transaction a batch: a ``describe`` killed at any point leaves the catalog as
it was after the last whole batch, and a re-run redoes the rest. A take is up to date while its
size, modification time and the store's fingerprint (:func:`store_fingerprint`) are those recorded.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sqlite3
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from ..errors import MocapFormatError
from ..body.keyposes import KeyPoses
from ..recognition.results import Recognition

CATALOG_DIR = ".mocapclass"
CATALOG_FILE = "catalog.sqlite"
SCHEMA_VERSION = "2"
SCHEMA = """
CREATE TABLE IF NOT EXISTS takes (
    id INTEGER PRIMARY KEY,
    path TEXT NOT NULL UNIQUE,          -- absolute path of the take (as described: spec)
    size INTEGER NOT NULL,
    mtime REAL NOT NULL,
    frames INTEGER NOT NULL,
    fps REAL NOT NULL,
    duration_s REAL NOT NULL,
    store TEXT NOT NULL,                -- the learned store's fingerprint when it was described
    best TEXT,                          -- best class, NULL for unknown
    best_score REAL,
    unknown_frames INTEGER NOT NULL,
    description TEXT                    -- its MPEG-7 file, NULL when none was written
);
CREATE TABLE IF NOT EXISTS segments (  -- stored by class, then in the order search lists them
    class_path TEXT NOT NULL,
    path TEXT NOT NULL,                 -- the take's path, again: a class query reads no other table
    first_frame INTEGER NOT NULL,       -- source frames, inclusive
    n INTEGER NOT NULL,                 -- its place among the take's segments
    last_frame INTEGER NOT NULL,
    start_s REAL NOT NULL,
    end_s REAL NOT NULL,
    score REAL NOT NULL,
    steps INTEGER,
    take INTEGER NOT NULL REFERENCES takes(id) ON DELETE CASCADE,
    PRIMARY KEY (class_path, path, first_frame, n)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS segments_by_take ON segments (take, class_path, first_frame);
CREATE TABLE IF NOT EXISTS overlaps (  -- each two overlapping segments of a take, both ways round
    a TEXT NOT NULL,                    -- class paths
    b TEXT NOT NULL,
    take INTEGER NOT NULL REFERENCES takes(id) ON DELETE CASCADE,
    first_frame INTEGER NOT NULL,       -- the stretch both cover
    last_frame INTEGER NOT NULL,
    start_s REAL NOT NULL,
    end_s REAL NOT NULL,
    score REAL NOT NULL                 -- the lower of the two
);
CREATE INDEX IF NOT EXISTS overlaps_by_classes ON overlaps (a, b);
CREATE INDEX IF NOT EXISTS overlaps_by_take ON overlaps (take);
CREATE TABLE IF NOT EXISTS classes (class_path TEXT PRIMARY KEY);  -- every class path a segment has had
CREATE TABLE IF NOT EXISTS key_poses (
    take INTEGER PRIMARY KEY REFERENCES takes(id) ON DELETE CASCADE,
    rate_hz REAL NOT NULL,
    duration_s REAL NOT NULL,
    first_frame INTEGER NOT NULL,       -- the take's source frame where its features start
    frame_time_s REAL NOT NULL,         -- of the take's source frames
    count INTEGER NOT NULL,
    frames BLOB NOT NULL,               -- int32 (count,): feature frames
    vals BLOB NOT NULL,                 -- float16 (count, features)
    track BLOB NOT NULL,                -- float16 (count, track columns): what search by example compares
    low BLOB NOT NULL,                  -- float32 (track columns,): the box bounding its track
    high BLOB NOT NULL
);
"""


def default_catalog(folders: list[str | os.PathLike]) -> Path:
    """``<first folder>/.mocapclass/catalog.sqlite`` (beside a file given instead of a folder)."""
    first = Path(folders[0])
    return (first if first.is_dir() else first.parent) / CATALOG_DIR / CATALOG_FILE


def find_catalog(*places: str | os.PathLike) -> Path | None:
    """The nearest catalog at or above each place in turn (a folder, or a file's folder): the
    library a clip belongs to, or the one the user stands in."""
    for place in places:
        folder = Path(place).resolve()
        folder = folder if folder.is_dir() else folder.parent
        for candidate in [folder, *folder.parents]:
            if (candidate / CATALOG_DIR / CATALOG_FILE).exists():
                return candidate / CATALOG_DIR / CATALOG_FILE
    return None


def store_fingerprint(directory: str | os.PathLike) -> str:
    """A hash of the learned store's index and data files: changes when any class is relearned."""
    digest = hashlib.sha256()
    folder = Path(directory)
    for path in sorted([folder / "learned_data.xml", *folder.glob("*.motion")]):
        if path.exists():
            digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def _overlapping(segments) -> list[tuple[str, str, tuple]]:
    """(class a, class b, (first frame, last frame, start s, end s, score)) of each two segments that
    overlap, both ways round."""
    ordered = sorted(segments, key=lambda s: s.start_frame)
    out = []
    for i, x in enumerate(ordered):
        for y in ordered[i + 1:]:
            if y.start_frame > x.end_frame:
                break
            stretch = (max(x.start_frame, y.start_frame), min(x.end_frame, y.end_frame),
                       max(x.start_s, y.start_s), min(x.end_s, y.end_s), min(x.score, y.score))
            out += [(x.class_path, y.class_path, stretch), (y.class_path, x.class_path, stretch)]
    return out


class Catalog:
    """The SQLite catalog of a capture library (opened, or created with its tables)."""

    def __init__(self, path: str | os.PathLike, create: bool = True):
        self.path = Path(path)
        if not create and not self.path.exists():
            raise FileNotFoundError(f"{self.path}: no catalog there (run 'mocapclass describe')")
        if create:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(self.path, isolation_level=None)  # transactions are explicit
            self._db.execute("PRAGMA foreign_keys = ON")
            self._db.execute("PRAGMA cache_size = -65536")  # 64 MB of pages: a large library's indexes stay read
            self._db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            version = self._db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
            if version is not None and version[0] != SCHEMA_VERSION:
                if not create:
                    raise MocapFormatError(str(self.path), None, f"catalog schema {version[0]}, this version reads "
                                                                 f"{SCHEMA_VERSION}: run 'mocapclass describe' to rebuild it")
                warnings.warn(f"{self.path}: catalog schema {version[0]} of an older version: rebuilt, every take "
                              "is described again")
                self._drop_tables()
                version = None
            self._db.executescript(SCHEMA)
            if version is None:
                self._db.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)", (SCHEMA_VERSION,))
        except sqlite3.DatabaseError as exc:
            raise MocapFormatError(str(self.path), None, f"not a usable catalog: {exc}") from None

    def _drop_tables(self) -> None:
        self._db.execute("PRAGMA foreign_keys = OFF")
        with self._transaction():
            tables = [r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type = 'table' "
                                                     "AND name != 'meta' AND name NOT LIKE 'sqlite_%'")]
            for table in tables:
                self._db.execute(f'DROP TABLE "{table}"')
        self._db.execute("PRAGMA foreign_keys = ON")

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> "Catalog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- what is there -------------------------------------------------------------------------

    def states(self) -> dict[str, tuple[int, float, str, str | None]]:
        """Per take path: (size, mtime, store fingerprint, description) as recorded."""
        return {row[0]: row[1:] for row in self._db.execute("SELECT path, size, mtime, store, description FROM takes")}

    def take_count(self) -> int:
        return self._db.execute("SELECT COUNT(*) FROM takes").fetchone()[0]

    # --- writing -------------------------------------------------------------------------------

    def write(self, entries: Iterable[tuple[str, int, float, Recognition, str | None]], store: str) -> int:
        """Record (take path, size, modification time, its recognition, its MPEG-7 file or None)
        entries, replacing what was recorded of those takes, in one transaction; returns how many."""
        count = 0
        with self._transaction():
            for path, size, mtime, result, description in entries:
                self._db.execute("DELETE FROM takes WHERE path = ?", (path,))
                best, best_score = (result.best.cls, result.best.score) if result.best else (None, None)
                cursor = self._db.execute(
                    "INSERT INTO takes (path, size, mtime, frames, fps, duration_s, store, best, best_score, "
                    "unknown_frames, description) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (path, size, mtime, result.frames, result.fps, result.duration_s, store, best,
                     best_score, result.unknown_frames, description))
                take = cursor.lastrowid
                self._db.executemany("INSERT OR IGNORE INTO classes VALUES (?)",
                                     [(s.class_path,) for s in result.segments])
                self._db.executemany(
                    "INSERT INTO segments VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    [(s.class_path, path, s.start_frame, n, s.end_frame, s.start_s, s.end_s, s.score, s.steps, take)
                     for n, s in enumerate(result.segments)])
                self._db.executemany("INSERT INTO overlaps VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                                     [(a, b, take, *stretch) for a, b, stretch in _overlapping(result.segments)])
                kp, track = result.key_poses, result.key_pose_track
                if kp is not None and len(kp) and track is not None:
                    track = track.astype(np.float16)
                    box = track.astype(np.float32)
                    self._db.execute("INSERT INTO key_poses VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                                     (take, kp.rate_hz, kp.duration_s, result.first_frame, 1.0 / result.fps, len(kp),
                                      kp.frames.astype(np.int32).tobytes(), kp.values.astype(np.float16).tobytes(),
                                      track.tobytes(), box.min(axis=0).tobytes(), box.max(axis=0).tobytes()))
                count += 1
        return count

    def forget(self, paths: Iterable[str]) -> int:
        """Remove takes (e.g. deleted from the library) in one transaction; returns how many."""
        paths = list(paths)
        with self._transaction():
            self._db.executemany("DELETE FROM takes WHERE path = ?", [(p,) for p in paths])
        return len(paths)

    @contextlib.contextmanager
    def _transaction(self):
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    # --- reading -------------------------------------------------------------------------------

    def class_paths(self) -> list[str]:
        """Every class path the catalog's segments have had."""
        return [row[0] for row in self._db.execute("SELECT class_path FROM classes")]

    def find(self, groups: list[list[str]], under: list[str] | None = None, min_duration: float | None = None,
             max_duration: float | None = None, min_score: float | None = None, label: str | None = None,
             limit: int | None = None) -> list[tuple]:
        """Stretches where segments of one class of each group overlap (one group: the segments of
        its classes; two: where a segment of the first and one of the second overlap), of takes under
        ``under``, filtered by duration and score, by take, first frame and class: (take, class or
        ``label``, first frame, last frame, start s, end s, score, description or the catalog) each,
        at most ``limit``."""
        if not 1 <= len(groups) <= 2:
            raise ValueError("groups: one or two lists of class paths")
        filters = self._filters(under, min_duration, max_duration, min_score)
        if len(groups) == 1:  # a class's segments are stored in the order listed: read in order, no sort
            sql, args = self._rows("segments", "x.class_path", None, groups[0], filters)
            sql += " ORDER BY x.path, x.first_frame, x.class_path"
        else:  # overlapping pairs were found when recorded; a segment in both groups overlaps itself
            if label is None:
                raise ValueError("label: the class name an overlap's hits are given")
            sql, args = self._rows("overlaps", "x.a", label, groups[0], filters, ("x.b", groups[1]))
            both = sorted(set(groups[0]) & set(groups[1]))
            if both:
                more, more_args = self._rows("segments", "x.class_path", label, both, filters)
                sql, args = f"{sql} UNION ALL {more}", args + more_args
            sql += " ORDER BY 1, 3, 4, 7"  # take, first frame, last frame, score
        if limit is not None:
            sql += " LIMIT ?"
            args.append(limit)
        return self._db.execute(sql, args).fetchall()

    def _rows(self, table: str, column: str, label: str | None, group: list[str], filters: tuple[str, list],
              also: tuple[str, list[str]] | None = None) -> tuple[str, list]:
        """The SELECT of ``table``'s rows (segments or overlaps) whose ``column`` is in ``group`` (and
        ``also``'s column in its group), as hits, and its arguments."""
        path = "x.path" if table == "segments" else "t.path"
        sql = (f"SELECT {path}, {'x.class_path' if label is None else '?'}, x.first_frame, x.last_frame, x.start_s, "
               f"x.end_s, x.score, COALESCE(t.description, ?) FROM {table} x JOIN takes t ON t.id = x.take WHERE ")
        args: list = ([] if label is None else [label]) + [str(self.path)]
        conditions = []
        for name, members in [(column, group)] + ([also] if also else []):
            conditions.append(f"{name} IN ({','.join('?' * len(members))})" if members else "0")
            args += list(members)
        where, values = filters
        return sql + " AND ".join(conditions + [w.format(path=path) for w in where]), args + values

    @staticmethod
    def _filters(under, min_duration, max_duration, min_score) -> tuple[list[str], list]:
        where, args = [], []
        if under is not None:
            terms = []
            for place in map(os.path.abspath, under):
                prefix = place.rstrip(os.sep) + os.sep
                terms.append("({path} = ? OR substr({path}, 1, ?) = ?)")
                args += [place, len(prefix), prefix]
            where.append("(" + " OR ".join(terms) + ")")
        for condition, value in (("x.end_s - x.start_s >= ?", min_duration), ("x.end_s - x.start_s <= ?", max_duration),
                                 ("x.score >= ?", min_score)):
            if value is not None:
                where.append(condition)
                args.append(value)
        return where, args

    def boxes(self) -> list[tuple[int, str, np.ndarray, np.ndarray]]:
        """(take id, path, low, high) of every take with key poses: the box bounding its track."""
        return [(take, path, np.frombuffer(low, np.float32), np.frombuffer(high, np.float32)) for take, path, low, high
                in self._db.execute("SELECT t.id, t.path, k.low, k.high FROM key_poses k JOIN takes t ON t.id = k.take")]

    def class_spans(self, matches) -> list[tuple[int, str, int, int]]:
        """(take id, path, first frame, last frame) of every segment whose class ``matches(class_path)``."""
        rows = self._db.execute("SELECT t.id, t.path, s.class_path, s.first_frame, s.last_frame FROM segments s "
                                "JOIN takes t ON t.id = s.take ORDER BY t.id, s.first_frame")
        return [(take, path, first, last) for take, path, name, first, last in rows if matches(name)]

    def timed_key_poses(self, takes: list[int]) -> dict[int, tuple[np.ndarray, float, np.ndarray]]:
        """Per take id: its key poses' source frames, the take's frame time and its track at them
        (:func:`~mocapclass.body.tracks.key_pose_track`)."""
        out = {}
        for start in range(0, len(takes), 500):  # SQLite's limit on bound parameters
            chunk = takes[start:start + 500]
            rows = self._db.execute(
                f"SELECT take, rate_hz, first_frame, frame_time_s, count, frames, track FROM key_poses "
                f"WHERE take IN ({','.join('?' * len(chunk))})", chunk)
            for take, rate, first_frame, frame_time, count, frames, values in rows:
                seconds = np.frombuffer(frames, np.int32) / rate
                source = first_frame + np.rint(seconds / frame_time).astype(int)
                out[take] = (source, frame_time, np.frombuffer(values, np.float16).reshape(count, -1).astype(float))
        return out

    def key_pose_takes(self, under: list[str] | None = None) -> Iterator[tuple[str, float, np.ndarray, KeyPoses, np.ndarray]]:
        """Every take with key poses (under the folders ``under``, by path), in path order: (path,
        frame rate, the key poses' source frames, the key poses, the track at them)."""
        where, args = self._filters(under, None, None, None)
        sql = ("SELECT t.path, t.fps, k.rate_hz, k.duration_s, k.first_frame, k.frame_time_s, k.count, k.frames, "
               "k.vals, k.track FROM key_poses k JOIN takes t ON t.id = k.take")
        if where:
            sql += " WHERE " + " AND ".join(w.format(path="t.path") for w in where)
        for path, fps, rate, duration, first_frame, frame_time, count, frames, values, track in self._db.execute(
                sql + " ORDER BY t.path", args):
            feature_frames = np.frombuffer(frames, np.int32).astype(int)
            source = first_frame + np.rint(feature_frames / rate / frame_time).astype(int)
            poses = KeyPoses(feature_frames, np.frombuffer(values, np.float16).reshape(count, -1).astype(float),
                             rate, duration)
            yield path, fps, source, poses, np.frombuffer(track, np.float16).reshape(count, -1).astype(float)

    def segment_frames(self, under: list[str] | None = None) -> dict[str, list[tuple[int, int]]]:
        """Per take path (under ``under``), its top-level segments' source frames (first, last)."""
        where, args = self._filters(under, None, None, None)
        sql = "SELECT x.path, x.first_frame, x.last_frame FROM segments x WHERE instr(x.class_path, '/') = 0"
        if where:
            sql += " AND " + " AND ".join(w.format(path="x.path") for w in where)
        out: dict[str, list[tuple[int, int]]] = {}
        for path, first, last in self._db.execute(sql, args):
            out.setdefault(path, []).append((first, last))
        return out

    def key_poses(self, path: str) -> KeyPoses | None:
        row = self._db.execute("SELECT k.rate_hz, k.duration_s, k.count, k.frames, k.vals FROM key_poses k "
                               "JOIN takes t ON t.id = k.take WHERE t.path = ?", (path,)).fetchone()
        if row is None:
            return None
        rate, duration, count, frames, values = row
        return KeyPoses(np.frombuffer(frames, np.int32).astype(int),
                        np.frombuffer(values, np.float16).reshape(count, -1).astype(float), rate, duration)
