"""The library as a pipeline engineer calls it, and the workflows the CLI runs.

>>> import mocapclass
>>> walks = mocapclass.learn(["a.bvh", "b.bvh"], "walk", cyclic={"walk"})
>>> result = walks.recognize("c.bvh")          # a Recognition: .best.cls, .segments, ...

Every option is a keyword argument checked where it enters (a ``ValueError`` or ``TypeError``
naming it); how files are read (``strict``, ``skeleton``, ``fps``: one
:class:`~mocapclass.io.reading.Reading`) goes with the classifier into worker processes.
"""

from __future__ import annotations

import csv
import errno
import os
import shutil
import sys
import tempfile
from collections.abc import Collection, Iterable, Iterator
from pathlib import Path

from .body.layout import TakeFeatures
from .io.formats import WRITERS, frames_of, write_take
from .store.learned import LearnedStore, default_store, shipped_background
from .recognition.model import Background, ClassLearner, ClassModel
from .outputs.records import text_lines
from .library.pipeline import TakeResult, learn_class, learn_label_file, read_features, recognize_takes
from .parameters import DEFAULT, Parameters
from .recognition.fitting import SavedFit
from .recognition.recognizer import Recognizer, check_options
from .recognition.results import Recognition
from .outputs.report import report_path, take_page, write_reports
from .body.scene import Skeleton
from .library.stream import StreamRecognizer
from .io.reading import AS_THEY_ARE, Reading
from .io.takes import Take, collect_takes, load_take, parse_take_spec

SHIPPED = "shipped"  # the background shipped with the package


class Classifier:
    """Learns motion classes from labelled takes and finds them, with frame ranges, in new takes.

    Takes are paths (motion files, annotation files, ``FILE:START-END``; ``str`` or
    ``os.PathLike``), read :class:`~mocapclass.io.takes.Take` objects, or their features.
    """

    def __init__(self, *, keyposes: str = "reversal", tau: float | None = None, delta: float | None = None,
                 cyclic: bool | Collection[str] = False, min_score: float | None = None,
                 best_coverage: float | None = None, background: Background | str | None = SHIPPED,
                 strict: bool = False, skeleton: str | os.PathLike | None = None, fps: float | None = None,
                 up: str | None = None, parameters: Parameters = DEFAULT):
        self._learner = ClassLearner(keyposes=keyposes, tau=tau, delta=delta, cyclic=cyclic)
        check_options(min_score, best_coverage)
        if not (background is None or background == SHIPPED or isinstance(background, Background)):
            raise TypeError(f"background: {SHIPPED!r}, a Background or None, got {background!r}")
        if not isinstance(parameters, Parameters):
            raise TypeError(f"parameters: a Parameters, got {type(parameters).__name__}")
        self.min_score = min_score
        self.parameters = parameters if best_coverage is None else parameters.with_(best_coverage=float(best_coverage))
        self.background = background
        self.up = Reading(strict, skeleton, fps, up).up  # refuses a bad option here
        self.strict = strict
        self.skeleton = skeleton
        self.fps = fps
        self.models_: dict[str, ClassModel] = {}
        self._saved: SavedFit | None = None  # what a store's last learn measured on models_
        self._recognizer: Recognizer | None = None

    @property
    def reading(self) -> Reading:
        """How this classifier reads files (:class:`~mocapclass.io.reading.Reading`)."""
        return Reading(self.strict, self.skeleton, self.fps, self.up)

    # --- learning ------------------------------------------------------------------------------

    def read(self, take: str | os.PathLike | Take | TakeFeatures) -> TakeFeatures:
        """A take's features, read as this classifier reads files."""
        return read_features(take, self.reading)

    def fit(self, takes: Iterable, labels: str | Iterable[str]) -> "Classifier":
        """Learn one class per label from the takes (``labels`` one per take, or one for all); the
        classes learned before stay unless learned again."""
        takes = list(takes) if not isinstance(takes, (str, os.PathLike)) else [takes]
        labels = [labels] * len(takes) if isinstance(labels, str) else list(labels)
        if not all(isinstance(label, str) and label for label in labels):
            raise TypeError("labels: class names (non-empty strings)")
        models = self._learner.fit([self.read(t) for t in takes], labels).models_
        return self.add(models)

    def fit_labels(self, path: str | os.PathLike, take: str | os.PathLike | None = None) -> "Classifier":
        """Learn every class a label file names from the frames it gives: the CSV ``recognize
        --labels`` writes (edited), or an ELAN document (a tier per class; ``take``: the take it
        labels, over the one it names). Raises :class:`~mocapclass.outputs.labels.LabelsError` naming
        every row that cannot be learned from; nothing is learned then."""
        models, _, _ = learn_label_file(path, self._learner, take, reading=self.reading,
                                        cyclic_before={n for n, m in self.models_.items() if m.cyclic})
        return self.add(models)

    def add(self, models: dict[str, ClassModel], saved: SavedFit | None = None) -> "Classifier":
        """Use already learned classes too (a store's :meth:`~mocapclass.store.learned.LearnedStore.load`,
        and what its last learn measured on them: its
        :meth:`~mocapclass.store.learned.LearnedStore.saved_fit`, used where it still fits)."""
        self.models_ = {**self.models_, **models}
        self._saved = saved
        self._recognizer = None
        return self

    @classmethod
    def from_store(cls, store: str | os.PathLike | LearnedStore | None = None, **options) -> "Classifier":
        """The classes of a learned store (default: ``./learned``, else the shipped walk/run/jump
        model), recognized at the store's operating point; ``options`` as for the constructor."""
        if store is None:
            store = default_store()
            if store is None:
                raise FileNotFoundError("no learned store: ./learned is missing and no default model is installed")
        store = store if isinstance(store, LearnedStore) else LearnedStore(store)
        if not store.exists():
            raise FileNotFoundError(f"{store.xml_path}: no learned store there")
        models = store.load()
        return cls(**{"parameters": store.parameters(), **options}).add(models, store.saved_fit())

    def save(self, store: str | os.PathLike | LearnedStore) -> LearnedStore:
        """Save every learned class into a store (created if missing); returns the store."""
        store = store if isinstance(store, LearnedStore) else LearnedStore(store)
        store.update(self.models_, parameters=self.parameters)
        return store

    # --- recognizing ---------------------------------------------------------------------------

    @property
    def recognizer(self) -> Recognizer:
        """The recognizer over the learned classes (built once, after learning)."""
        if not self.models_:
            raise ValueError("nothing learned yet: call fit() or from_store() first")
        if self._recognizer is None:
            background = shipped_background() if self.background == SHIPPED else self.background
            self._recognizer = Recognizer(min_score=self.min_score, parameters=self.parameters).fit(
                self.models_, background, self._saved)
        return self._recognizer

    def recognize(self, take: str | os.PathLike | Take | TakeFeatures) -> Recognition:
        """The learned classes found in one take, with frame ranges."""
        return self.recognizer.recognize(self.read(take))

    def cut(self, take: str | os.PathLike, out: str | os.PathLike, *, cls: str | None = None, min_s: float = 0.0,
            force: bool = False) -> tuple[list[Path], list[Path]]:
        """Each segment recognized in ``take`` (of class ``cls`` or a class nested in it, at least
        ``min_s`` seconds long) written as a take of its own into the folder ``out``:
        ``TAKE_CLASS_START-END.EXT``, its first and last frame of the take, BVH or FBX as the take
        is (BVH for ASF/AMC). A file already there is kept unless ``force``. Returns the files
        written and those kept."""
        if not (isinstance(min_s, (int, float)) and min_s >= 0):
            raise ValueError(f"min_s: seconds >= 0, got {min_s!r}")
        loaded = load_take(take, self.reading)
        result = self.recognizer.recognize(read_features(loaded))
        path = Path(loaded.scene.source_path if loaded.path.lower().endswith(".xml") else loaded.path)  # an annotation: its take
        ext = path.suffix.lower() if path.suffix.lower() in WRITERS else ".bvh"
        out = Path(out)
        written, kept = [], []
        for segment in result.segments:
            if cls is not None and segment.class_path != cls and not segment.class_path.startswith(cls + "/"):
                continue
            if segment.end_s - segment.start_s < min_s:
                continue
            target = out / (f"{path.stem}_{segment.class_path.replace('/', '-')}_"
                            f"{segment.start_frame}-{segment.end_frame}{ext}")
            if target.exists() and not force:
                kept.append(target)
                continue
            out.mkdir(parents=True, exist_ok=True)
            write_take(frames_of(loaded.scene, segment.start_frame, segment.end_frame), target)
            written.append(target)
        return written, kept

    def stream(self, skeleton: Skeleton, frame_time_s: float, **options) -> StreamRecognizer:
        """A :class:`~mocapclass.library.stream.StreamRecognizer` over the learned classes for frames of
        ``skeleton`` arriving every ``frame_time_s``: ``push(frames)`` returns events, ``close()``
        ends it, ``result()`` gives its segments (``options``: ``window_s``, ``hop_s``,
        ``settle_s``, ``source``)."""
        return StreamRecognizer(self.recognizer, skeleton, frame_time_s, **options)

    def report(self, takes: Iterable, out: str | os.PathLike | None = None, *, jobs: int = 1,
               recursive: bool = False) -> list[tuple[str, Path | None, str | None]]:
        """Write the report of takes (``mocapclass report``): a page each, into the folder ``out``
        with an index for several (default ``./report``), else as ``out`` (default ``TAKE.html``).
        Returns (take, page or None, error or None) per take, the index last as ("", its path, None)."""
        specs = collect_takes([takes] if isinstance(takes, (str, os.PathLike)) else list(takes), recursive)
        results = recognize_takes(self.recognizer, specs, jobs, reading=self.reading, page=take_page)
        return list(write_reports(results, report_path(specs, out), len(specs) > 1))

    def recognize_many(self, takes: Iterable, *, jobs: int = 1, recursive: bool = False) -> Iterator[TakeResult]:
        """A :class:`~mocapclass.recognition.results.TakeResult` per take (folders expanded with ``recursive``),
        in order, ``jobs`` worker processes; a take that cannot be read is reported, not raised."""
        specs = collect_takes([takes] if isinstance(takes, (str, os.PathLike)) else list(takes), recursive)
        return recognize_takes(self.recognizer, specs, jobs, reading=self.reading)


def learn(takes: Iterable, labels: str | Iterable[str], **options) -> Classifier:
    """A :class:`Classifier` learned from takes: ``learn(["a.bvh", "b.bvh"], "walk")``."""
    return Classifier(**options).fit(takes, labels)


# --- workflows -------------------------------------------------------------------------------------


def measure_store(store: LearnedStore, parameters: Parameters | None = None) -> Recognizer | None:
    """Measure, by leaving each of the store's samples out in turn, how well each way of naming a
    stretch names it; keep the decider chosen and each class's figures in the store (what
    ``mocapclass classes`` shows), with the operating point they were measured at (``parameters``,
    by default the store's own). Returns the recognizer over the store's classes (None: no classes)."""
    return store.update(parameters=parameters).recognizer


def unknown_stretches(results: Iterable[TakeResult], min_s: float = 1.0) -> list[str]:
    """``FILE:START-END`` of every stretch of at least ``min_s`` that no class claimed."""
    out = []
    for result in results:
        if result.recognition is not None:
            path = parse_take_spec(result.spec)[0]
            out += [f"{path}:{a}-{b}" for a, b in result.recognition.unknown_stretches(min_s)]
    return out


def learn_unknown(name: str, stretches: list[str], target: LearnedStore, models: dict[str, ClassModel],
                  reading: Reading = AS_THEY_ARE) -> ClassModel:
    """Learn the stretches nothing matched as the new class ``name`` into ``target``; a new store
    starts with the classes that were used (``models``), so it recognizes them and the new one."""
    if not stretches:
        raise ValueError(f"nothing unknown to learn as {name}")
    model, _ = learn_class(name, stretches, reading=reading)
    target.update({**({} if target.exists() else models), name: model})
    return model


DEMO_CLASSES = ("walk", "run", "jump")
DEMO_HELD_OUT = ("xia_neutral_01_000.bvh", "dataset-1_run_active_001.bvh", "snu_wd2_long_broad_jump.bvh")


def find_samples(samples: str | os.PathLike | None = None) -> Path | None:
    """The bundled sample takes: ``samples``, else ./data/samples, else those installed with the
    package (``<prefix>/share/mocapclass/samples``), else beside the source checkout."""
    candidates = [Path(samples)] if samples else [Path("data/samples"), Path(sys.prefix) / "share" / "mocapclass" / "samples",
                                                  Path(__file__).resolve().parents[2] / "data" / "samples"]
    return next((p for p in candidates if (p / "labels.csv").exists()), None)


def copy_samples(samples: Path, folder: str | os.PathLike) -> list[Path]:
    """Copy the sample takes ``labels.csv`` lists at the top of ``samples`` (with it and their
    ATTRIBUTION.md) into ``folder``: the files written. Nothing is overwritten (FileExistsError,
    before anything is copied)."""
    with open(samples / "labels.csv", newline="", encoding="utf-8") as f:
        takes = [r["file"] for r in csv.DictReader(f) if "/" not in r["file"]]
    names = ["labels.csv", "ATTRIBUTION.md", *takes]
    target = Path(folder)
    existing = [target / n for n in names if (target / n).exists()]
    if existing:
        raise FileExistsError(errno.EEXIST, "exists", str(existing[0]))
    target.mkdir(parents=True, exist_ok=True)
    return [Path(shutil.copy2(samples / n, target / n)) for n in names]


def demo(samples: Path, say=print) -> None:
    """Learn walk, run and jump from the sample takes and recognize three held out, telling ``say``
    each step as a line."""
    with open(samples / "labels.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["class"] in DEMO_CLASSES]
    held_out = [r["file"] for r in rows if r["file"] in DEMO_HELD_OUT]
    with tempfile.TemporaryDirectory() as folder:
        store = LearnedStore(folder)
        for label in DEMO_CLASSES:
            files = [str(samples / r["file"]) for r in rows if r["class"] == label and r["file"] not in held_out]
            model, _ = learn_class(label, files, cyclic=label in ("walk", "run"))
            store.save(label, model)
            say(f"learned {label} from {len(files)} sample takes ({model.length} key poses)")
        measure_store(store)
        classifier = Classifier.from_store(store)
        for name in held_out:
            label = next(r["class"] for r in rows if r["file"] == name)
            say(f"\nrecognizing {name} (a {label} take not used for learning):")
            result = next(classifier.recognize_many([str(samples / name)]))
            say("\n".join(text_lines(result.recognition)) if result.recognition else f"  error: {result.error}")
