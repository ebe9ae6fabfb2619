"""A described capture library: describe every take once, then find motions in the descriptions.

The thesis's purpose: once takes are described (MPEG-7, :mod:`~mocapclass.outputs.records`), a studio
finds motions by searching the descriptions instead of re-analysing the takes. :func:`describe`
writes ``TAKE.mpeg7.xml`` beside every take of a folder, skipping takes whose description is
newer than the take and the learned store. :func:`search` reads descriptions back: a query class
matches that class and every class nested in it (``walk`` finds ``walk/step_left``); ``walk+wave``
finds stretches where segments of both overlap; :func:`xpath` passes an XPath to lxml.
"""

from __future__ import annotations

import difflib
import os
import re
from dataclasses import asdict, dataclass
from pathlib import Path

from lxml import etree

from ..store.catalog import Catalog, default_catalog, find_catalog, store_fingerprint
from ..errors import MocapFormatError
from ..io.files import read_valid_xml
from ..store.learned import LearnedStore
from ..outputs.records import MPEG7_DTD, MPEG7_NAMESPACE, MPEG7_SUFFIX, write_mpeg7
from .dispatch import Scheduler
from .pipeline import recognize_takes
from ..io.reading import AS_THEY_ARE, Reading, member_name, split_member
from ..io.takes import collect_takes

NS = {"m": MPEG7_NAMESPACE}


def description_path(take: str) -> Path:
    """Where :func:`describe` puts a take's description: beside it, ``TAKE.mpeg7.xml`` (a take in
    a file that holds several, ``FILE#NAME``: ``FILE#NAME.mpeg7.xml``, a USD prim path's ``/`` as ``_``)."""
    return Path(split_member(take)[0]).with_name(member_name(take) + MPEG7_SUFFIX)


def _take_of(spec: str) -> str:
    """The motion file of a take spec (an annotation file ``take.bvh.xml`` describes ``take.bvh``)."""
    return spec[:-4] if spec.lower().endswith(".xml") else spec


def _source_state(spec: str) -> tuple[str, int, float]:
    """The take a spec reads (its absolute path), its size, and the newest modification time of
    the files read (the take, and its annotation when the spec is one; a take in a file that holds
    several, ``FILE#NAME``, that file's)."""
    take = os.path.abspath(_take_of(spec))
    file = split_member(take)[0]
    sources = [p for p in {split_member(spec)[0], file} if os.path.exists(p)]
    return take, os.path.getsize(file) if os.path.exists(file) else 0, max(os.path.getmtime(p) for p in sources)


def describe(folders: list[str], store: LearnedStore, out: str | os.PathLike | None = None, jobs: int = 1,
             force: bool = False, progress=None, reading: Reading = AS_THEY_ARE,
             catalog: str | os.PathLike | None = None, mpeg7: bool = True, batch: int = 50,
             scheduler: Scheduler | None = None) -> dict:
    """Describe every take under ``folders``: an MPEG-7 file beside each take (or mirrored under
    ``out`` for a library one cannot write into; none when not ``mpeg7``) and a row in the SQLite
    catalog (``catalog``, default ``<first folder>/.mocapclass/catalog.sqlite``), ``batch`` takes a
    transaction. A take already described since it and the store last changed is skipped; takes
    gone from the folders leave the catalog. A catalog whose takes hold classes ``store`` has not
    learned was described with another store: refused (a ValueError naming those classes) unless
    ``force``, which describes every take again. With a Dask ``scheduler`` its workers recognize the
    takes (read by path) and only this process writes. Returns counts and the takes that failed."""
    missing = [f for f in folders if not os.path.exists(split_member(f)[0])]
    if missing:
        raise FileNotFoundError(f"{missing[0]}: no such file or folder")
    if not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch: a whole number >= 1, got {batch!r}")
    store_time = max((p.stat().st_mtime for p in [store.xml_path, *store.directory.glob("*.motion")]
                      if p.exists()), default=0.0)
    fingerprint = store_fingerprint(store.directory)
    with Catalog(catalog or default_catalog(folders)) as book:
        recorded = book.states()
        if recorded and not force:
            lost = sorted(set(book.class_paths()) - {node.path for node in store.flat()})
            if lost:
                raise ValueError(f"{book.path}: described with another store (its takes hold {', '.join(lost)}, "
                                 f"which {store.directory} has not learned); give that store with --store, or "
                                 f"--force to describe every take again with {store.directory}")
        todo, fresh, seen = {}, 0, set()  # take spec -> (its description file or None, its state)
        for folder in folders:
            for spec in collect_takes([folder], recursive=True):
                take, size, mtime = _source_state(spec)
                seen.add(take)
                target = description_path(_take_of(spec))
                if out is not None:
                    target = Path(out) / os.path.relpath(target, folder if os.path.isdir(folder) else os.path.dirname(folder))
                stale_mpeg7 = mpeg7 and not (target.exists() and target.stat().st_mtime > max(store_time, mtime))
                stale_row = recorded.get(take, (None,) * 3)[:3] != (size, mtime, fingerprint)
                if not force and not stale_mpeg7 and not stale_row:
                    fresh += 1
                    continue
                todo[spec] = (Path(os.path.abspath(target)) if mpeg7 else None, (take, size, mtime))  # the catalog's paths: absolute
        under = [os.path.abspath(f) for f in folders]
        gone = [p for p in recorded if p not in seen and any(p == u or p.startswith(u.rstrip(os.sep) + os.sep)
                                                              for u in under)]
        removed = book.forget(gone) if gone else 0
        recognizer = store.recognizer() if todo else None
        described, failed, pending = 0, [], []
        results = recognize_takes(recognizer, list(todo), jobs, reading=reading,
                                  scheduler=scheduler, ordered=False) if todo else []
        for done, (spec, result, error) in enumerate(results, start=1):
            if error is None:
                target, state = todo[spec]
                written = write_mpeg7(result, target.parent) if target is not None else None
                pending.append((*state, result, None if written is None else str(written)))
                described += 1
            else:
                failed.append((spec, error))
            if len(pending) >= batch:
                book.write(pending, fingerprint)
                pending = []
            if progress:
                progress(done, len(todo), spec)
        if pending:
            book.write(pending, fingerprint)
    failed.sort()
    return {"described": described, "up_to_date": fresh, "failed": failed, "removed": removed}


@dataclass
class Hit:
    """One found stretch: the take, the class, frames (inclusive), seconds, score, its description."""

    take: str
    class_path: str
    first_frame: int
    last_frame: int
    start_s: float
    end_s: float
    score: float
    description: str

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def as_dict(self) -> dict:
        """Seconds and score to 4 decimals, as MPEG-7 descriptions hold them, whether the hit
        comes from a description or the catalog."""
        out = asdict(self)
        out["class"] = out.pop("class_path")
        for key in ("start_s", "end_s", "score"):
            out[key] = round(out[key], 4)
        return out


def find_descriptions(paths: list[str]) -> list[Path]:
    """Description files among ``paths`` and under the folders among them, sorted."""
    out = []
    for path in paths:
        p = Path(path)
        if p.is_dir():
            out += sorted(p.rglob("*" + MPEG7_SUFFIX))
        elif p.exists():
            out.append(p)
        else:
            raise FileNotFoundError(f"{path}: no such file or folder")
    return out


_TIME_POINT = re.compile(r"T(\d+):(\d+):(\d+):(\d+)F(\d+)")
_DURATION = re.compile(r"PT(\d+)S(\d+)N(\d+)F")


def _frames_of(segment) -> tuple[int, int, float]:
    """First frame, last frame and frames per second from a segment's MPEG-7 media time."""
    point = _TIME_POINT.fullmatch(segment.findtext("m:MediaTime/m:MediaTimePoint", "", NS).strip())
    duration = _DURATION.fullmatch(segment.findtext("m:MediaTime/m:MediaDuration", "", NS).strip())
    if not point or not duration:
        raise ValueError("unreadable media time")
    h, mi, s, f, rate = map(int, point.groups())
    first = (h * 3600 + mi * 60 + s) * rate + f
    whole, extra, _ = map(int, duration.groups())
    return first, first + whole * rate + extra - 1, float(rate)


def read_description(path: str | os.PathLike) -> list[Hit]:
    """Every segment (nested ones too) of a description, as hits."""
    path = os.fspath(path)
    tree = read_valid_xml(path, MPEG7_DTD)
    uri = tree.findtext(".//m:MediaLocator/m:MediaUri", "", NS).strip()
    take = os.path.abspath(os.path.join(os.path.dirname(path), uri)) if uri else os.path.abspath(path)
    hits = []
    for segment in tree.iter(f"{{{MPEG7_NAMESPACE}}}MotionSegment"):
        descriptor = segment.find("m:MotionDescriptor", NS)
        details = {d.get("name"): d.text for d in descriptor.findall("m:Detail", NS)}
        try:
            if {"first_frame", "last_frame", "start_s", "end_s"} <= set(details):
                first, last = int(details["first_frame"]), int(details["last_frame"])
                start_s, end_s = float(details["start_s"]), float(details["end_s"])
            else:  # a description without exact frames: from the media time
                first, last, rate = _frames_of(segment)
                start_s, end_s = first / rate, (last + 1) / rate
            score = float(descriptor.findtext("m:Score", "nan", NS))
        except (TypeError, ValueError) as exc:
            raise MocapFormatError(path, segment.sourceline, f"segment {segment.get('id')}: {exc}") from None
        hits.append(Hit(take, descriptor.findtext("m:ClassName", "", NS).strip(), first, last, start_s, end_s,
                        score, path))
    return hits


def class_matches(class_path: str, query: str) -> bool:
    """``walk`` matches ``walk`` and everything nested in it (``walk/step_left``); a nested name
    alone (``step_left``) matches it wherever it is nested."""
    query = query.strip("/")
    if class_path == query or class_path.startswith(query + "/"):
        return True
    return "/" not in query and query in class_path.split("/")[1:]


def _overlaps(a: list[Hit], b: list[Hit], label: str) -> list[Hit]:
    out = []
    for x in a:
        for y in b:
            if x.take == y.take and x.first_frame <= y.last_frame and y.first_frame <= x.last_frame:
                out.append(Hit(x.take, label, max(x.first_frame, y.first_frame), min(x.last_frame, y.last_frame),
                               max(x.start_s, y.start_s), min(x.end_s, y.end_s), min(x.score, y.score),
                               x.description))
    return out


def _listed(hit: Hit) -> tuple:
    """The order hits are listed in: by take, then time (then the rest, so that ties are listed alike
    whether from descriptions or the catalog)."""
    return hit.take, hit.first_frame, hit.class_path, hit.last_frame, hit.score


def search(query: str, hits: list[Hit], min_duration: float | None = None, max_duration: float | None = None,
           min_score: float | None = None) -> list[Hit]:
    """The hits matching ``query`` (``walk``, or ``walk+wave`` for overlapping segments of both),
    filtered by duration in seconds and score, sorted by take then time."""
    parts = [p for p in query.split("+") if p.strip()]
    if not parts:
        raise ValueError("empty query")
    found = [h for h in hits if class_matches(h.class_path, parts[0])]
    label = parts[0]
    for part in parts[1:]:
        label = f"{label}+{part}"
        found = _overlaps(found, [h for h in hits if class_matches(h.class_path, part)], label)
    found = [h for h in found if (min_duration is None or h.duration_s >= min_duration)
             and (max_duration is None or h.duration_s <= max_duration)
             and (min_score is None or h.score >= min_score)]
    return sorted(found, key=_listed)


def catalog_search(query: str, catalog: Catalog, under: list[str] | None = None, min_duration: float | None = None,
                   max_duration: float | None = None, min_score: float | None = None,
                   limit: int | None = None) -> list[Hit]:
    """:func:`search` answered by the catalog's SQL: the same hits, in the same order, without
    reading every segment (queries of more than two overlapping classes overlap the rest here)."""
    parts = [p for p in query.split("+") if p.strip()]
    if not parts:
        raise ValueError("empty query")
    names = catalog.class_paths()
    groups = [[n for n in names if class_matches(n, part)] for part in parts]
    if len(parts) <= 2:
        label = "+".join(parts[:2])
        return [Hit(*row) for row in catalog.find(groups, under, min_duration, max_duration, min_score,
                                                  label=label, limit=limit)]
    found = [Hit(*row) for row in catalog.find(groups[:2], under, label="+".join(parts[:2]))]
    hits = [Hit(*row) for row in catalog.find([sorted({n for g in groups[2:] for n in g})], under)]
    label = "+".join(parts[:2])
    for part in parts[2:]:
        label = f"{label}+{part}"
        found = _overlaps(found, [h for h in hits if class_matches(h.class_path, part)], label)
    found = [h for h in found if (min_duration is None or h.duration_s >= min_duration)
             and (max_duration is None or h.duration_s <= max_duration) and (min_score is None or h.score >= min_score)]
    found = sorted(found, key=_listed)
    return found[:limit] if limit is not None else found


def _library_catalog(paths: list[str], catalog: str | os.PathLike | None) -> Path | None:
    """The catalog a search over ``paths`` reads (``catalog``, default the nearest catalog at or
    above the first path, as ``similar`` and ``discover`` find theirs) where there is one and no
    description file is named; else None."""
    chosen = catalog or find_catalog(paths[0])
    if chosen is not None and not any(p.endswith(MPEG7_SUFFIX) for p in paths) and os.path.exists(chosen):
        return Path(chosen)
    return None


def search_library(query: str, paths: list[str | os.PathLike], catalog: str | os.PathLike | None = None,
                   min_duration: float | None = None, max_duration: float | None = None,
                   min_score: float | None = None, limit: int | None = None) -> tuple[list[Hit], list[str]]:
    """:func:`search` over a described library: its catalog (``catalog``, default the nearest at or
    above the first path) when there is one, restricted to the takes under ``paths``; else the
    MPEG-7 descriptions under ``paths`` (FileNotFoundError where there are none: not described).
    Returns the first ``limit`` hits (all by default) and the one-line errors of descriptions that
    could not be read (the others are still searched)."""
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        raise ValueError(f"limit: a whole number of hits, at least 1 (got {limit!r})")
    paths = [os.fspath(p) for p in paths]
    missing = [p for p in paths if not os.path.exists(split_member(p)[0])]
    if missing:
        raise FileNotFoundError(f"{missing[0]}: no such file or folder")
    chosen = _library_catalog(paths, catalog)
    if chosen is not None:
        with Catalog(chosen, create=False) as book:
            return catalog_search(query, book, paths, min_duration, max_duration, min_score, limit), []
    if catalog is not None:
        raise FileNotFoundError(f"{catalog}: no catalog there (run 'mocapclass describe --catalog {catalog}')")
    hits, errors = [], []
    descriptions = find_descriptions(paths)
    if not descriptions:
        raise FileNotFoundError(f"{paths[0]}: no catalog at or above it and no descriptions in it (describe the "
                                "library first: 'mocapclass describe DIR')")
    for path in descriptions:
        try:
            hits += read_description(path)
        except MocapFormatError as exc:
            errors.append(str(exc))
    return search(query, hits, min_duration, max_duration, min_score)[:limit], errors


def library_classes(paths: list[str | os.PathLike], catalog: str | os.PathLike | None = None) -> list[str]:
    """The class paths a described library's segments name: its catalog's (``catalog``, default the
    nearest at or above the first path), else its descriptions' under ``paths``."""
    paths = [os.fspath(p) for p in paths]
    chosen = _library_catalog(paths, catalog)
    if chosen is not None:
        with Catalog(chosen, create=False) as book:
            return sorted(set(book.class_paths()))
    names = set()
    for path in find_descriptions(paths):
        try:
            names |= {hit.class_path for hit in read_description(path)}
        except MocapFormatError:
            continue
    return sorted(names)


def unknown_classes(query: str, known: list[str]) -> list[tuple[str, list[str]]]:
    """Each class of ``query`` that no class path of ``known`` matches (:func:`class_matches`), with
    the known names nearest it: those differing only in case first, then the close spellings."""
    lower = {n.lower(): n for n in sorted({part for path in known for part in path.split("/")} | set(known))}
    out = []
    for part in (p.strip() for p in query.split("+") if p.strip()):
        if any(class_matches(path, part) for path in known):
            continue
        near = [lower[m] for m in difflib.get_close_matches(part.lower(), list(lower), n=3, cutoff=0.6)]
        out.append((part, near))
    return out


def xpath(expression: str, descriptions: list[Path]) -> list[tuple[Path, object]]:
    """A raw XPath over each description (prefix ``m:`` for the MPEG-7 namespace): (file, result)."""
    try:
        compiled = etree.XPath(expression, namespaces=NS)
    except etree.XPathSyntaxError as exc:
        raise ValueError(f"bad XPath {expression!r}: {exc}") from None
    out = []
    for path in descriptions:
        result = compiled(read_valid_xml(path, MPEG7_DTD))
        for item in result if isinstance(result, list) else [result]:
            if item is not None and item != [] and item is not False:
                out.append((path, item))
    return out
