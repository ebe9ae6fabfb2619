"""Takes through the stages: read (:mod:`~mocapclass.io.takes`), measure
(:mod:`~mocapclass.body.features`), then learn or recognize; one take, or many in worker processes.

How files are read (``strict``, ``skeleton``) is passed as keyword arguments, into worker processes
too, so a batch reads every take as the caller asked whatever the start method of its processes.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing
import os
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace

from ..errors import MocapFormatError
from ..body.layout import TakeFeatures
from ..body.features import extract_features
from ..outputs.labels import Label, LabelsError, read_labels
from ..recognition.model import ClassLearner, ClassModel
from ..recognition.recognizer import Recognizer
from ..recognition.results import TakeResult
from ..store.learned import split_class_path
from ..io.takes import Take, load_take, parse_take_spec, read_take


def read_features(take: str | os.PathLike | Take | TakeFeatures, *, strict: bool = False,
                  skeleton: str | os.PathLike | None = None, fps: float | None = None) -> TakeFeatures:
    """The features of a take given as a path (motion file, annotation file, ``FILE:START-END``), a
    read :class:`~mocapclass.io.takes.Take`, or features already (returned as they are)."""
    if isinstance(take, TakeFeatures):
        return take
    if not isinstance(take, Take):
        take = load_take(take, strict=strict, skeleton=skeleton, fps=fps)
    return extract_features(take.scene, take.mapping, take.frame_range)


def learn_class(class_path: str, specs: list, *, keyposes: str = "reversal", tau: float | None = None,
                delta: float | None = None, cyclic: bool = False, progress=None, strict: bool = False,
                skeleton: str | os.PathLike | None = None, fps: float | None = None) -> tuple[ClassModel, list[TakeFeatures]]:
    """Learn one class from takes (as :func:`read_features` takes them).

    Returns the model and the takes' features. ``progress(done, total, spec)`` is called per take.
    """
    learner = ClassLearner(keyposes=keyposes, tau=tau, delta=delta, cyclic=cyclic)  # refuses bad options first
    takes = []
    for done, spec in enumerate(specs, start=1):
        takes.append(read_features(spec, strict=strict, skeleton=skeleton, fps=fps))
        if progress:
            progress(done, len(specs), spec)
    return learner.fit(takes, [class_path] * len(takes)).models_[class_path], takes


def labelled_features(labels: list[Label], *, progress=None, strict: bool = False,
                      skeleton: str | os.PathLike | None = None, fps: float | None = None) -> list[TakeFeatures]:
    """The features of each labelled stretch (:func:`~mocapclass.outputs.labels.read_labels`), each take
    read once. Raises :class:`~mocapclass.outputs.labels.LabelsError` naming every label whose take is
    missing or unreadable or whose frames are not in it; then nothing is returned.
    ``progress(done, total, take)`` is called per take."""
    by_take: dict[str, list[tuple[int, Label]]] = {}
    for k, label in enumerate(labels):
        by_take.setdefault(parse_take_spec(label.take)[0], []).append((k, label))
    out: dict[int, TakeFeatures] = {}
    errors = []
    for done, (path, rows) in enumerate(by_take.items(), start=1):
        try:
            scene, mapping = read_take(path, strict=strict, skeleton=skeleton, fps=fps)
        except FileNotFoundError:
            errors += [f"{row.where}: no take {path}" for _, row in rows]
            continue
        except (MocapFormatError, OSError) as exc:
            errors += [f"{row.where}: {exc}" for _, row in rows]
            continue
        frames = scene.motion.frame_count
        for k, row in rows:
            first, last = row.frames(1.0 / scene.motion.frame_time_s)
            if last >= frames:
                errors.append(f"{row.where}: frames {first}-{last} are not in {path} (frames 0-{frames - 1})")
                continue
            try:
                out[k] = extract_features(scene, mapping, (first, last))
            except MocapFormatError as exc:
                errors.append(f"{row.where}: frames {first}-{last} of {path}: {exc.what}")
        if progress:
            progress(done, len(by_take), path)
    if errors:
        raise LabelsError(errors)
    return [out[k] for k in range(len(labels))]


def learn_labels(labels: list[Label], learner: ClassLearner, *, errors: list[str] = (), progress=None,
                 **reading) -> tuple[dict[str, ClassModel], list[TakeFeatures]]:
    """Every class the labels name, learned by ``learner`` from their stretches
    (:func:`labelled_features`): the models by class, and the stretches' features. ``errors``: rows
    found bad already (reading the file); they and any the takes show are raised together as one
    :class:`~mocapclass.outputs.labels.LabelsError`, and nothing is learned."""
    errors = list(errors)
    try:
        takes = labelled_features(labels, progress=progress, **reading)
    except LabelsError as exc:
        errors += exc.lines
    if not labels and not errors:
        errors.append("no labelled stretches to learn from")
    if errors:
        raise LabelsError(errors)
    return learner.fit(takes, [label.class_path for label in labels]).models_, takes


def learn_label_file(path: str | os.PathLike, learner: ClassLearner, take: str | os.PathLike | None = None, *,
                     progress=None, **reading) -> tuple[dict[str, ClassModel], list[TakeFeatures], list[Label]]:
    """Every class a label file names (the CSV ``recognize --labels`` writes, or an ELAN document;
    ``take``: the take an ELAN document labels), learned by ``learner`` from the frames it gives:
    the models by class, the stretches' features and their labels (class paths written as a store
    keeps them). Every row that cannot be read or learned from is raised together as one
    :class:`~mocapclass.outputs.labels.LabelsError`, in the file's order, and nothing is learned."""
    try:
        labels, errors = read_labels(path, take), []
    except LabelsError as exc:
        labels, errors = exc.labels, list(exc.lines)
    named = []
    for label in labels:
        try:
            named.append(replace(label, class_path="/".join(split_class_path(label.class_path))))
        except ValueError as exc:
            errors.append(f"{label.where}: {exc}")
    models, takes = learn_labels(named, learner, errors=errors, progress=progress, **reading)
    return models, takes, named


class _Worker:
    """What every worker process holds: the recognizer and how to read takes."""

    recognizer: Recognizer | None = None
    options: dict = {}
    page = None  # called with the take and its recognition, for each take
    limited = False  # to one BLAS thread


def one_blas_thread() -> None:
    """Worker processes each keep to one BLAS thread: N workers on N cores, not N times the cores'
    threads fighting (measured on 2 cores: describe -j 2 1.19x the speed of -j 1 with numpy's
    default threads, 1.80x with one each)."""
    if not _Worker.limited:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
        _Worker.limited = True


def _init_worker(recognizer: Recognizer, options: dict, one_thread: bool = False, page=None) -> None:
    _Worker.recognizer, _Worker.options, _Worker.page = recognizer, options, page
    if one_thread:
        one_blas_thread()


def _recognize_one(spec: str) -> TakeResult:
    try:
        if _Worker.page is None:
            return TakeResult(spec, _Worker.recognizer.recognize(read_features(spec, **_Worker.options)))
        take = load_take(spec, **_Worker.options)
        result = _Worker.recognizer.recognize(read_features(take))
        return TakeResult(spec, result, page=_Worker.page(take, result))
    except MocapFormatError as exc:
        return TakeResult(spec, None, str(exc))
    except Exception as exc:  # one bad take must not stop a batch; report it with the file
        return TakeResult(spec, None, f"{spec}: {type(exc).__name__}: {exc}")


def _recognize_on_worker(spec: str, recognizer: Recognizer, options: dict, page=None) -> TakeResult:
    if not _Worker.limited:
        _reuse_freed_memory()
    _init_worker(recognizer, options, one_thread=True, page=page)
    return _recognize_one(spec)


def _reuse_freed_memory() -> None:
    """Dask's nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``, which also fixes glibc's
    threshold for mapping an allocation on its own at 128 kB: each of recognition's temporary arrays
    was then mapped and unmapped afresh (a Dask worker 57.5-58.2 s for the 217 shared takes, 45.5 s
    without that setting). Freed memory is kept for reuse here instead (up to 32 MB a block)."""
    if "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc
        return
    mallopt(-3, 32 * 2 ** 20)  # M_MMAP_THRESHOLD
    mallopt(-1, 64 * 2 ** 20)  # M_TRIM_THRESHOLD


@dataclass(frozen=True)
class Scheduler:
    """A ``dask.distributed`` scheduler to run on (``pip install 'mocapclass[cluster]'``): its
    address (``tcp://host:8786``, ``tls://...``) and, for TLS, the client's certificate files."""

    address: str
    tls_ca_file: str | None = None
    tls_cert: str | None = None
    tls_key: str | None = None

    def client(self):
        """A connected ``distributed.Client`` (closed by the caller)."""
        try:
            from distributed import Client
            from distributed.security import Security
        except ImportError:
            raise ImportError("a Dask scheduler needs dask.distributed: pip install 'mocapclass[cluster]'") from None
        security = None
        if self.tls_ca_file or self.tls_cert or self.tls_key:
            security = Security(tls_ca_file=self.tls_ca_file, tls_client_cert=self.tls_cert,
                                tls_client_key=self.tls_key, require_encryption=True)
        try:
            return Client(self.address, security=security, set_as_default=False)  # Dask's connect timeout, 30 s
        except (OSError, TimeoutError) as exc:
            raise OSError(f"scheduler {self.address}: cannot connect ({exc})") from None


def on_cluster(scheduler: Scheduler, function, items: list, ordered: bool = True, **shared) -> Iterator:
    """``function(item, **shared)`` for every item on the cluster's workers, results in input order
    (or as they finish, not ``ordered``). ``shared`` values go to every worker once. A worker lost
    mid-run: the scheduler runs its items again elsewhere; each result reaches this process once."""
    from distributed import as_completed

    with scheduler.client() as client:
        sent = {name: client.scatter(value, broadcast=True) for name, value in shared.items()}
        futures = client.map(function, items, pure=False, **sent)
        try:
            for future in (futures if ordered else as_completed(futures, loop=client.loop)):
                yield future.result()
        finally:
            client.cancel(futures)


def _largest_first(specs: list[str]) -> list[str]:
    """Longest work first, so that no worker is left with one long take at the end."""
    def size(spec):
        try:
            return os.path.getsize(parse_take_spec(spec)[0])
        except (OSError, MocapFormatError):
            return 0
    return sorted(specs, key=size, reverse=True)


def recognize_takes(recognizer: Recognizer, specs: list, jobs: int = 1, *, strict: bool = False,
                    skeleton: str | os.PathLike | None = None, fps: float | None = None, start_method: str | None = None,
                    scheduler: Scheduler | None = None, ordered: bool = True, page=None) -> Iterator[TakeResult]:
    """A :class:`TakeResult` for every take, in input order (or, not ``ordered``, the largest
    takes started first and results as they finish); ``jobs`` worker processes (started by
    ``start_method``, default the platform's), or the workers of a Dask ``scheduler`` (which read
    the takes by path: a file system they share). ``page(take, recognition)``, a module-level
    function, is called where each take is recognized (its result in :attr:`TakeResult.page`)."""
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs: a whole number >= 1, got {jobs!r}")
    specs = [os.fspath(s) for s in specs]
    options = {"strict": strict, "skeleton": None if skeleton is None else os.fspath(skeleton), "fps": fps}
    if not ordered:
        specs = _largest_first(specs)
    if scheduler is not None and specs:
        yield from on_cluster(scheduler, _recognize_on_worker, specs, ordered, recognizer=recognizer, options=options,
                              page=page)
        return
    if jobs <= 1 or len(specs) <= 1:
        _init_worker(recognizer, options, page=page)
        for spec in specs:
            yield _recognize_one(spec)
        return
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context(start_method),
                             initializer=_init_worker, initargs=(recognizer, options, True, page)) as pool:
        if ordered:
            yield from pool.map(_recognize_one, specs, chunksize=1)
        else:
            for future in as_completed([pool.submit(_recognize_one, spec) for spec in specs]):
                yield future.result()
