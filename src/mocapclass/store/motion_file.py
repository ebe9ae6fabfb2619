"""A class model as a data file: the thesis's motion object, as text, beside a cache of its arrays.

Data file format 4 (text, in the thesis's layout; one ``name : values`` line per feature group)::

    mocapclass-motion-object 4
    class walk
    extractor reversal tau=0.06 smoothing_s=0.1
    cyclic false
    duration_s 4.27
    learning_time_s 0.011
    groups 17 95                 # feature groups and values per key pose; then "name size" lines
    root 7
    ...
    importances 17               # then "group : weight" lines
    offsets 16                   # mean incoming bone length of each feature joint, in leg lengths
    keyposes 15                  # then per key pose "frame i time t" and one line per group
    exemplars 6                  # then per sample "exemplar i keyposes k rate_hz r duration_s d
                                 #   score s rig G source PATH" (G: its skeleton's joint names hashed,
                                 #   - if not known), and per key pose "frame i index f" + groups,
                                 #   then "track n c" and n lines "t : c values" (its motion track),
                                 #   then "plain n c" and n lines "p : c values" (its plain track;
                                 #   format 3, which ends at the track, is still read)
"""


from __future__ import annotations

import hashlib
import io
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import MocapFormatError
from ..body.layout import BONE_PARENT, GROUPS
from ..body.tracks import PLAIN_COUNT, TRACK_COUNT
from ..io.files import write_atomic
from ..body.keyposes import KeyPoses
from ..recognition.model import MODEL_FORMAT, ClassModel, Exemplar

if TYPE_CHECKING:  # imported where used: a store's listing needs no recognizer
    pass

READABLE_FORMATS = (str(MODEL_FORMAT), "3")  # data files of format 3 read, without their plain tracks


def _values_line(name: str, values) -> str:
    """``name : v1 v2 ...`` with each float in its shortest exact form, so a model reads back equal."""
    return f"{name} : " + " ".join(map(repr, np.asarray(values, dtype=float).tolist()))


def _key_pose_lines(values: np.ndarray) -> list[str]:
    lines = []
    for (name, size), start in zip(GROUPS, np.cumsum([0] + [s for _, s in GROUPS])[:-1]):
        lines.append(_values_line(name, values[start:start + size]))
    return lines


def model_text(model: ClassModel) -> str:
    params = " ".join(f"{k}={float(v)!r}" for k, v in model.extractor_params.items())
    lines = [f"mocapclass-motion-object {MODEL_FORMAT}", f"class {model.name}",
             f"extractor {model.extractor} {params}".rstrip(), f"cyclic {str(model.cyclic).lower()}",
             f"duration_s {float(model.duration_s)!r}", f"learning_time_s {float(model.learning_time_s)!r}",
             f"groups {len(GROUPS)} {sum(s for _, s in GROUPS)}"]
    lines += [f"{name} {size}" for name, size in GROUPS]
    lines.append(f"importances {len(GROUPS)}")
    lines += [_values_line(name, [w]) for (name, _), w in zip(GROUPS, model.importances)]
    lines.append(f"offsets {len(model.bone_lengths)}")
    lines += [_values_line(name, [length]) for name, length in model.bone_lengths.items()]
    lines.append(f"keyposes {model.length}")
    for i, (values, t) in enumerate(zip(model.key_poses, model.times_s)):
        lines.append(f"frame {i} time {float(t)!r}")
        lines += _key_pose_lines(values)
    lines.append(f"exemplars {len(model.exemplars)}")
    for e, exemplar in enumerate(model.exemplars):
        kp = exemplar.key_poses
        lines.append(f"exemplar {e} keyposes {len(kp)} rate_hz {float(kp.rate_hz)!r} "
                     f"duration_s {float(kp.duration_s)!r} score {float(exemplar.score)!r} "
                     f"rig {exemplar.rig or '-'} source {exemplar.source}")
        for i, (values, f) in enumerate(zip(kp.values, kp.frames)):
            lines.append(f"frame {i} index {int(f)}")
            lines += _key_pose_lines(values)
        track = np.zeros((0, TRACK_COUNT)) if exemplar.track is None else exemplar.track
        lines.append(f"track {len(track)} {TRACK_COUNT}")
        lines += [_values_line("t", row) for row in track]
        plain = np.zeros((0, PLAIN_COUNT)) if exemplar.plain is None else exemplar.plain
        lines.append(f"plain {len(plain)} {PLAIN_COUNT}")
        lines += [_values_line("p", row) for row in plain]
    return "\n".join(lines) + "\n"


class _Reader:
    """A cursor over a data file's lines that names the line of anything unexpected."""

    def __init__(self, path: str, text: str):
        self.path, self.lines, self.at = path, text.splitlines(), 0

    def fail(self, what: str):
        raise MocapFormatError(self.path, min(self.at, len(self.lines)) or None, what)

    def next(self, keyword: str, count: int | None = None) -> list[str]:
        """The next line's tokens after ``keyword`` (exactly ``count`` of them when given)."""
        while self.at < len(self.lines) and not self.lines[self.at].strip():
            self.at += 1
        if self.at >= len(self.lines):
            self.at = len(self.lines)
            self.fail(f"ends early: expected '{keyword}'")
        tokens = self.lines[self.at].split()
        self.at += 1
        if tokens[0] != keyword:
            self.fail(f"expected '{keyword}', found {tokens[0]!r}")
        if count is not None and len(tokens) - 1 != count:
            self.fail(f"'{keyword}' needs {count} values, found {len(tokens) - 1}")
        return tokens[1:]

    def number(self, token: str, kind=float):
        try:
            value = kind(token)
        except ValueError:
            self.fail(f"not a number: {token!r}")
        if kind is float and not math.isfinite(value):
            self.fail(f"not a finite number: {token!r}")
        return value

    def header(self, keyword: str) -> int:
        return self.number(self.next(keyword, 1)[0], int)

    def named_values(self, size: int, name: str | None = None) -> tuple[str, list[float]]:
        """The next ``name : v1 ... vsize`` line (any name unless one is given)."""
        while self.at < len(self.lines) and not self.lines[self.at].strip():
            self.at += 1
        expected = name or "a 'name : values' line"
        tokens = self.lines[self.at].split() if self.at < len(self.lines) else []
        self.at += 1
        if not tokens or (name is not None and tokens[0] != name):
            self.fail(f"expected {expected!r}, found {' '.join(tokens[:1]) or 'the end'!r}")
        if len(tokens) != size + 2 or tokens[1] != ":":
            self.fail(f"'{tokens[0]}' needs ':' and {size} values")
        try:
            values = [float(t) for t in tokens[2:]]
        except ValueError:
            values = []
        if len(values) != size or not all(map(math.isfinite, values)):
            values = [self.number(t) for t in tokens[2:]]  # names the token that is not a finite number
        return tokens[0], values

    def group_values(self, name: str, size: int) -> list[float]:
        return self.named_values(size, name)[1]

    def key_pose(self) -> np.ndarray:
        return np.concatenate([self.group_values(name, size) for name, size in GROUPS])


def read_model(path: str | os.PathLike) -> ClassModel:
    """Read and check a data file against the shapes it declares; raise MocapFormatError if off."""
    path = os.fspath(path)
    try:
        return parse_model(path, Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc}") from None


def parse_model(path: str, text: str) -> ClassModel:
    r = _Reader(path, text)
    version = r.next("mocapclass-motion-object", 1)[0]
    if version not in READABLE_FORMATS:
        r.fail(f"data file format {version} is not {MODEL_FORMAT}: relearn the class")
    name = " ".join(r.next("class"))
    extractor, *param_tokens = r.next("extractor")
    params = {}
    for token in param_tokens:
        key, _, value = token.partition("=")
        params[key] = r.number(value)
    cyclic = r.next("cyclic", 1)[0] == "true"
    duration_s = r.number(r.next("duration_s", 1)[0])
    learning_time_s = r.number(r.next("learning_time_s", 1)[0])
    group_count, value_count = (r.number(t, int) for t in r.next("groups", 2))
    layout = [(t[0], r.number(t[1], int)) for t in (r.lines[r.at + k].split() for k in range(group_count))
              if len(t) == 2] if r.at + group_count <= len(r.lines) else []
    if tuple(layout) != GROUPS or value_count != sum(s for _, s in GROUPS):
        r.fail("feature layout differs from this version's: relearn the class")
    r.at += group_count
    if r.header("importances") != len(GROUPS):
        r.fail(f"importances must list {len(GROUPS)} groups")
    importances = np.array([r.group_values(g, 1)[0] for g, _ in GROUPS])
    bone_lengths = dict((name, values[0]) for name, values in
                        (r.named_values(1) for _ in range(r.header("offsets"))))
    if set(bone_lengths) != set(BONE_PARENT):
        r.fail("offsets must list every feature joint")
    length = r.header("keyposes")
    key_poses, times = [], []
    for i in range(length):
        tokens = r.next("frame", 3)
        if tokens[0] != str(i) or tokens[1] != "time":
            r.fail(f"expected 'frame {i} time T'")
        times.append(r.number(tokens[2]))
        key_poses.append(r.key_pose())
    exemplars = []
    for e in range(r.header("exemplars")):
        tokens = r.next("exemplar")
        rig = ""
        if version != "3":  # format 4 names the sample's rig before its source
            if len(tokens) < 13 or tokens[9] != "rig":
                r.fail(f"expected 'exemplar {e} keyposes K rate_hz R duration_s D score S rig G source PATH'")
            rig = "" if tokens[10] == "-" else tokens[10]
            tokens = tokens[:9] + tokens[11:]
        if len(tokens) < 11 or tokens[0] != str(e) or tokens[1:10:2] != ["keyposes", "rate_hz", "duration_s",
                                                                         "score", "source"]:
            r.fail(f"expected 'exemplar {e} keyposes K rate_hz R duration_s D score S source PATH'")
        count, rate, duration = r.number(tokens[2], int), r.number(tokens[4]), r.number(tokens[6])
        score = float("nan") if tokens[8] == "nan" else r.number(tokens[8])  # nan: a class of one sample
        source = r.lines[r.at - 1].split(" source ", 1)[1]
        frames, values = [], []
        for i in range(count):
            head = r.next("frame", 3)
            if head[0] != str(i) or head[1] != "index":
                r.fail(f"expected 'frame {i} index F'")
            frames.append(r.number(head[2], int))
            values.append(r.key_pose())
        rows, columns = (r.number(t, int) for t in r.next("track", 2))
        if columns != TRACK_COUNT:
            r.fail(f"a track needs {TRACK_COUNT} values per frame, not {columns}: relearn the class")
        track = np.array([r.group_values("t", TRACK_COUNT) for _ in range(rows)]).reshape(rows, TRACK_COUNT)
        plain = None
        if version != "3":  # format 3 (before the plain track): the plain decider is not available
            plain_rows, columns = (r.number(t, int) for t in r.next("plain", 2))
            if columns != PLAIN_COUNT:
                r.fail(f"a plain track needs {PLAIN_COUNT} values per frame, not {columns}: relearn the class")
            plain = np.array([r.group_values("p", PLAIN_COUNT) for _ in range(plain_rows)]).reshape(plain_rows, PLAIN_COUNT)
            plain = plain if plain_rows else None
        exemplars.append(Exemplar(source, KeyPoses(np.array(frames, dtype=int),
                                                   np.array(values).reshape(count, -1), rate, duration), score,
                                  track if rows else None, plain, rig))
    return ClassModel(name=name, key_poses=np.array(key_poses).reshape(length, -1), times_s=np.array(times),
                      importances=importances, bone_lengths=bone_lengths, duration_s=duration_s,
                      extractor=extractor, extractor_params=params, cyclic=cyclic, exemplars=exemplars,
                      learning_time_s=learning_time_s)


# --- the binary cache of a data file ----------------------------------------------------------------
# Parsing a data file's text costs a command more than recognizing a short take (0.13 s for the
# shipped model and background), so each is read back from a binary copy beside it, DATAFILE.npz,
# holding the SHA-256 of the text it was made from: it is used only while the text is that text
# (a data file changed or damaged from outside is parsed again), and made or remade whenever the
# text is parsed (where the folder can be written). The text stays the source of truth.
CACHE_FORMAT = "1"


def cache_path(path: Path) -> Path:
    return path.with_name(path.name + ".npz")


def _cache_arrays(model: ClassModel, digest: str) -> dict[str, np.ndarray]:
    out = {"format": np.array(CACHE_FORMAT), "digest": np.array(digest), "name": np.array(model.name),
           "key_poses": model.key_poses, "times_s": model.times_s, "importances": model.importances,
           "bone_names": np.array(list(model.bone_lengths), dtype=str),
           "bone_lengths": np.array(list(model.bone_lengths.values()), dtype=float),
           "numbers": np.array([model.duration_s, model.learning_time_s]), "extractor": np.array(model.extractor),
           "param_names": np.array(list(model.extractor_params), dtype=str),
           "param_values": np.array(list(model.extractor_params.values()), dtype=float),
           "cyclic": np.array(model.cyclic), "exemplars": np.array(len(model.exemplars))}
    for k, e in enumerate(model.exemplars):
        out[f"e{k}.frames"], out[f"e{k}.values"] = e.key_poses.frames, e.key_poses.values
        out[f"e{k}.numbers"] = np.array([e.key_poses.rate_hz, e.key_poses.duration_s, e.score])
        out[f"e{k}.text"] = np.array([e.source, e.rig])
        for kind, track in (("track", e.track), ("plain", e.plain)):
            if track is not None:
                out[f"e{k}.{kind}"] = track
    return out


def _cached_model(arrays) -> ClassModel:
    numbers = arrays["numbers"]
    exemplars = []
    for k in range(int(arrays["exemplars"])):
        rate, duration, score = (float(x) for x in arrays[f"e{k}.numbers"])
        source, rig = (str(x) for x in arrays[f"e{k}.text"])
        exemplars.append(Exemplar(source, KeyPoses(arrays[f"e{k}.frames"].astype(int), arrays[f"e{k}.values"],
                                                   rate, duration), score,
                                  arrays[f"e{k}.track"] if f"e{k}.track" in arrays.files else None,
                                  arrays[f"e{k}.plain"] if f"e{k}.plain" in arrays.files else None, rig))
    return ClassModel(name=str(arrays["name"]), key_poses=arrays["key_poses"], times_s=arrays["times_s"],
                      importances=arrays["importances"],
                      bone_lengths={str(n): float(v) for n, v in zip(arrays["bone_names"], arrays["bone_lengths"])},
                      duration_s=float(numbers[0]), extractor=str(arrays["extractor"]),
                      extractor_params={str(n): float(v) for n, v in zip(arrays["param_names"], arrays["param_values"])},
                      cyclic=bool(arrays["cyclic"]), exemplars=exemplars, learning_time_s=float(numbers[1]))


def load_model(path: str | os.PathLike, warnings: list[str] | None = None) -> ClassModel:
    """:func:`read_model`, from the data file's binary cache where it was made from this text; a
    cache that does not read is a warning (appended to ``warnings``) and the text is parsed."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc}") from None
    digest = hashlib.sha256(data).hexdigest()
    cache = cache_path(path)
    if cache.exists():
        try:
            with np.load(cache, allow_pickle=False) as arrays:
                if str(arrays["format"]) == CACHE_FORMAT and str(arrays["digest"]) == digest:
                    return _cached_model(arrays)
        except Exception as exc:  # a damaged zip raises its own errors: never trusted, parsed again
            if warnings is not None:
                warnings.append(f"{cache}: the binary copy of {path.name} does not read ({exc}); ignored")
    try:
        model = parse_model(os.fspath(path), data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise MocapFormatError(path, None, f"cannot read: {exc}") from None
    try:
        write_cache(path, model, data)
    except OSError:  # a folder this user cannot write (an installed store): parsed each time
        pass
    return model


def write_cache(path: Path, model: ClassModel, data: bytes) -> Path:
    """Write the binary copy of the data file ``path`` holding ``data`` (the text of ``model``)."""
    buffer = io.BytesIO()
    np.savez(buffer, **_cache_arrays(model, hashlib.sha256(data).hexdigest()))
    write_atomic(cache_path(path), buffer.getvalue())
    return cache_path(path)


# --- the store --------------------------------------------------------------------------------------


