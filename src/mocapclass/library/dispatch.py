"""One dispatcher for work over many items: in this process, in worker processes, or on the workers
of a Dask cluster. Whatever the workers share (a recognizer, how takes are read, a fold's
features) is handed to :func:`run` once as ``state`` and read by the work with :func:`shared`;
every worker keeps to one BLAS thread, so N workers use N cores."""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field


class _State:
    """What this process was handed (:func:`shared`), and whether it keeps to one BLAS thread."""

    shared: dict = {}
    limited = False


def one_blas_thread() -> None:
    """Worker processes each keep to one BLAS thread: N workers on N cores, not N times the cores'
    threads fighting (measured on 2 cores: describe -j 2 1.19x the speed of -j 1 with numpy's
    default threads, 1.80x with one each)."""
    if not _State.limited:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
        _State.limited = True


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


@dataclass(frozen=True)
class _Shared:
    """The state a cluster's workers receive once (scattered), as one object."""

    values: dict = field(default_factory=dict)


def shared() -> dict:
    """What :func:`run` handed this worker (or this process) as ``state``."""
    return _State.shared


def _start(state: dict, one_thread: bool) -> None:
    _State.shared = state
    if one_thread:
        one_blas_thread()


def _on_cluster_worker(item, work: Callable, state: _Shared):
    if not _State.limited:
        _reuse_freed_memory()
    _start(state.values, one_thread=True)
    return work(item)


def run(function: Callable, items: Iterable, *, state: dict | None = None, jobs: int = 1,
        scheduler: Scheduler | None = None, ordered: bool = True, start_method: str | None = None) -> Iterator:
    """``function(item)`` for every item, in input order (or, not ``ordered``, as they finish):
    here where ``jobs`` is 1 or there is one item, else in ``jobs`` worker processes (started by
    ``start_method``, the platform's by default), or on the workers of a Dask ``scheduler``.
    ``function`` is a module-level function; what it reads with :func:`shared` is ``state``."""
    items, state = list(items), dict(state or {})
    if scheduler is not None and items:
        yield from on_cluster(scheduler, _on_cluster_worker, items, ordered, work=function, state=_Shared(state))
        return
    if jobs <= 1 or len(items) <= 1:
        _start(state, one_thread=False)
        for item in items:
            yield function(item)
        return
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context(start_method),
                             initializer=_start, initargs=(state, True)) as pool:
        if ordered:
            yield from pool.map(function, items, chunksize=1)
        else:
            for future in as_completed([pool.submit(function, item) for item in items]):
                yield future.result()
