"""The one place that knows about parallelism: run independent tasks of a sweep, in order.

Sweeps (bifurcation diagrams in fixed-start mode, parameter planes, Lyapunov
maps, reproduction runs) hand their points to an :class:`Executor` and get the
results back in the order of the points, whatever ran them:

* ``workers=1`` (the default): in this process, one after the other;
* ``workers=N``: ``N`` local worker processes;
* ``scheduler="tcp://host:port"``: the workers of a Dask distributed cluster,
  through the real ``dask.distributed`` client (the optional ``dask`` extra:
  ``pip install 'gearsym[dask]'``).

Each point is computed by the same code on the same inputs in each case, so
the results are the same bits. Tasks must be picklable module-level
callables with picklable arguments; a :class:`~gearsym.compile.system.System`
pickles (the worker reopens its library). Data every task needs (a system,
settings) is passed once as ``shared``: it is sent to each worker once, not
with every point, and the task is called as ``task(shared, item)``.

Points are sent in chunks, a few per worker, to keep the per-task overhead
small. Ctrl-C in the parent stops the run: the local workers ignore SIGINT,
and are ended by the parent; pending Dask tasks are cancelled.
"""

from __future__ import annotations

import math
import pickle
import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from numbers import Integral
from typing import Any

from gearsym.errors import SettingsError

MAX_WORKERS = 256
CHUNKS_PER_WORKER = 4
"""Chunks each worker gets when the chunk size is left to the executor."""
CONNECT_TIMEOUT = 30.0
"""Seconds to wait for a Dask scheduler to answer."""

_NOTHING = object()


@dataclass(frozen=True)
class Executor:
    """Where the tasks of a sweep run.

    Attributes
    ----------
    workers : int
        1: in this process, one after the other; more: that many local processes.
    scheduler : str or None
        The address of a Dask distributed scheduler (``tcp://host:port``); its
        workers run the tasks. Give either ``workers`` or ``scheduler``.
    chunk : int or None
        Points per task sent to a worker; default: a few chunks per worker.

    Examples
    --------
    >>> list(Executor(workers=1).map(abs, [-1, 2, -3]))
    [1, 2, 3]
    >>> list(Executor().map(pow, [1, 2, 3], shared=2))
    [2, 4, 8]
    """

    workers: int = 1
    scheduler: str | None = None
    chunk: int | None = None

    def __post_init__(self) -> None:
        problems = []
        if isinstance(self.workers, bool) or not isinstance(self.workers, Integral) or not (
                1 <= self.workers <= MAX_WORKERS):
            problems.append(f"workers must be a whole number in [1, {MAX_WORKERS}], not {self.workers!r}")
        if self.scheduler is not None:
            if not isinstance(self.scheduler, str) or not self.scheduler.strip():
                problems.append(f"scheduler must be the address of a Dask scheduler, not {self.scheduler!r}")
            elif self.workers != 1:
                problems.append("give either workers (local processes) or a scheduler (a Dask cluster), not both")
        if self.chunk is not None and (isinstance(self.chunk, bool) or not isinstance(self.chunk, Integral)
                                       or self.chunk < 1):
            problems.append(f"chunk must be a whole number of points of at least 1, not {self.chunk!r}")
        if problems:
            raise SettingsError(problems)

    @property
    def where(self) -> str:
        """Where the tasks run, in words (for progress lines and sidecars)."""
        if self.scheduler is not None:
            return f"the Dask cluster at {self.scheduler}"
        return "this process" if self.workers == 1 else f"{self.workers} local worker processes"

    def map(self, task: Callable, items: Iterable, *, shared: Any = _NOTHING) -> Iterator:
        """``task(item)`` (or ``task(shared, item)``) for each item, yielded in the order of ``items``.

        Raises
        ------
        SettingsError
            ``scheduler`` is given but the ``dask`` extra is not installed, or
            the scheduler cannot be reached.
        """
        items = list(items)
        if self.scheduler is not None:
            return _dask_map(self.scheduler, task, items, shared, self.chunk)
        if self.workers == 1 or len(items) <= 1:
            return _serial_map(task, items, shared)
        return _process_map(self.workers, task, items, shared, self.chunk)


def _chunks(items: list, size: int) -> list[list]:
    return [items[k:k + size] for k in range(0, len(items), size)]


def _chunk_size(n: int, workers: int, chunk: int | None) -> int:
    return chunk if chunk is not None else max(1, math.ceil(n / (workers * CHUNKS_PER_WORKER)))


def _serial_map(task: Callable, items: list, shared: Any) -> Iterator:
    for item in items:
        yield task(item) if shared is _NOTHING else task(shared, item)


# --- local processes -------------------------------------------------------------------------------

_shared: Any = _NOTHING


def _start_worker(blob: bytes | None) -> None:
    """In each worker: ignore Ctrl-C (the parent handles it), let SIGTERM (the parent ending it) end it quietly,
    and unpack the shared data once."""
    global _shared
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)   # not the command's handler, inherited through fork
    _shared = _NOTHING if blob is None else pickle.loads(blob)


def _run_chunk(task: Callable, chunk: list) -> list:
    return [task(item) if _shared is _NOTHING else task(_shared, item) for item in chunk]


def _process_map(workers: int, task: Callable, items: list, shared: Any, chunk: int | None) -> Iterator:
    size = _chunk_size(len(items), workers, chunk)
    pool = ProcessPoolExecutor(max_workers=min(workers, len(items)), initializer=_start_worker,
                               initargs=(None if shared is _NOTHING else pickle.dumps(shared),))
    finished = False
    try:
        futures = [pool.submit(_run_chunk, task, part) for part in _chunks(items, size)]
        for future in futures:
            yield from future.result()
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:  # interrupted, an error, or the caller stopped reading: end the workers now
            processes = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            for process in processes:
                process.join(timeout=5)


# --- a Dask cluster --------------------------------------------------------------------------------

def _dask_chunk(task: Callable, chunk: list, shared: Any, with_shared: bool) -> list:
    return [task(shared, item) if with_shared else task(item) for item in chunk]


def _client(address: str):
    try:
        from dask.distributed import Client
    except ImportError:
        raise SettingsError(f"--scheduler {address} needs dask.distributed: install the dask extra "
                            "(pip install 'gearsym[dask]')") from None
    try:
        return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SettingsError(f"cannot reach the Dask scheduler at {address} ({type(exc).__name__}: {exc})") from None


def _dask_map(address: str, task: Callable, items: list, shared: Any, chunk: int | None) -> Iterator:
    client = _client(address)
    futures = []
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        size = _chunk_size(len(items), workers, chunk)
        with_shared = shared is not _NOTHING
        data = client.scatter(shared, broadcast=True, hash=False) if with_shared else None
        futures = [client.submit(_dask_chunk, task, part, data, with_shared, pure=False)
                   for part in _chunks(items, size)]
        for future in futures:
            yield from future.result()
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
        client.close()
