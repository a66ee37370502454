"""The Dask cluster of the :class:`~gearsym.engine.executor.Executor` (``scheduler=ADDRESS``).

:func:`session` connects once per address (nested uses share the client):
a TCP connection, then a Dask handshake asking the server what it is, then
the client, then a wait for a worker, each bounded by the timeout. Chunks
are submitted a few per worker thread at a time; a cluster left without a
worker for the timeout, a lost connection and a chunk that killed its
workers stop the run with a :class:`~gearsym.errors.WorkerError`.
distributed's own log records are held back meanwhile: each of its errors is
reported here as one line.
"""

from __future__ import annotations

import hashlib
import pickle
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from gearsym.engine.executor import _NOTHING, POLL_SECONDS, _host_port, _Sizer
from gearsym.errors import SchedulerError, WorkerError

_SESSIONS: dict[str, list] = {}
"""The open Dask clients, by address: ``[client, users]``."""
_UNPACKED: dict[str, Any] = {}
"""On a Dask worker: the shared data of the latest runs, unpacked once, by digest."""


def _dask_chunk(task: Callable, blob: bytes | None, key: str | None, chunk: list) -> list[tuple[int, Any, float]]:
    """The Dask task: one chunk of ``(k, item)`` pairs, giving ``(k, result, seconds)`` for each."""
    shared = _NOTHING
    if blob is not None:
        shared = _UNPACKED.get(key, _NOTHING)
        if shared is _NOTHING:
            shared = pickle.loads(blob)
            if len(_UNPACKED) >= 4:
                _UNPACKED.clear()
            _UNPACKED[key] = shared
    out = []
    for k, item in chunk:
        start = time.perf_counter()
        result = task(item) if shared is _NOTHING else task(shared, item)
        out.append((k, result, time.perf_counter() - start))
    return out


@contextmanager
def session(address: str, timeout: float) -> Iterator:
    """A connected client of ``address``, shared by nested uses; distributed's own log lines are held back."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise SchedulerError(f"--scheduler {address} needs dask.distributed: install the dask extra "
                             "(pip install 'gearsym[dask]')") from None
    entry = _SESSIONS.get(address)
    with _quiet():   # after the import, which sets distributed's log levels
        if entry is None:
            entry = [_connect(Client, address, timeout), 0]
            _SESSIONS[address] = entry
        entry[1] += 1
        try:
            yield entry[0]
        finally:
            entry[1] -= 1
            if entry[1] == 0:
                del _SESSIONS[address]
                _discard(entry[0])


@contextmanager
def _quiet() -> Iterator[None]:
    """Hold back distributed's log records (tracebacks of a lost connection): its errors are reported here, once."""
    import logging

    names = ["distributed"] + [name for name, log in logging.Logger.manager.loggerDict.items()
                               if name.startswith("distributed.") and isinstance(log, logging.Logger)]
    levels = {name: logging.getLogger(name).level for name in names}
    for name in names:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


def _connect(Client: type, address: str, timeout: float):  # noqa: N803 - the class
    import socket

    from gearsym.errors import printable

    host, port = _host_port(address)
    cannot = f"cannot reach the Dask scheduler at {address}"
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except socket.gaierror as exc:
        raise SchedulerError(f"{cannot}: unknown host {host} ({exc.strerror or exc})") from None
    except TimeoutError:
        raise SchedulerError(f"{cannot}: no answer within {timeout:g} s (GEARSYM_DASK_TIMEOUT)") from None
    except OSError as exc:
        raise SchedulerError(f"{cannot} ({exc.strerror or exc})") from None
    url = address if "://" in address else f"tcp://{address}"
    try:
        kind = _identity(url, timeout)
    except Exception as exc:  # noqa: BLE001 - whatever the other end did, one line
        raise SchedulerError(f"{cannot}: no Dask scheduler answered within {timeout:g} s "
                             f"({type(exc).__name__}; GEARSYM_DASK_TIMEOUT)") from None
    if kind != "Scheduler":
        raise SchedulerError(f"{cannot}: a Dask {printable(kind)[:40]} answers there, not a scheduler")
    client = Client.__new__(Client)   # kept even if __init__ fails, to be closed here and not in its __del__
    try:
        client.__init__(url, timeout=timeout, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 - whatever distributed raises, one line
        _discard(client)
        raise SchedulerError(f"{cannot}: no Dask scheduler answered within {timeout:g} s "
                             f"({type(exc).__name__}; GEARSYM_DASK_TIMEOUT)") from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except Exception as exc:  # noqa: BLE001
        _discard(client)
        if isinstance(exc, TimeoutError):
            raise WorkerError(f"the Dask scheduler at {address} has no worker (waited {timeout:g} s; "
                              "GEARSYM_DASK_TIMEOUT)") from None
        raise SchedulerError(f"{cannot}: lost the connection ({type(exc).__name__})") from None
    return client


def _identity(url: str, timeout: float) -> str:
    """The type of the Dask server at ``url`` ("Scheduler"), asked in a handshake bounded by ``timeout``."""
    import asyncio

    from distributed.comm import connect

    async def ask() -> Any:
        comm = await connect(url, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    reply = asyncio.run(asyncio.wait_for(ask(), timeout))
    return str(reply.get("type")) if isinstance(reply, dict) else "server of another kind"


def _discard(client) -> None:
    """Close a client quickly, whatever state it is in, so that its ``__del__`` has nothing left to do."""
    try:
        client.close(timeout=2)
    except Exception:  # noqa: BLE001 - a client that cannot close cleanly is abandoned
        pass
    try:
        client.status = "closed"
        client._loop_runner.stop()
    except Exception:  # noqa: BLE001
        pass


def _slots(client, address: str, timeout: float) -> int:
    """The threads of the cluster's workers now."""
    lost = f"lost the connection to the Dask scheduler at {address}"
    if client.status != "running":
        raise WorkerError(lost)
    try:
        return sum(client.nthreads(callback_timeout=timeout).values())
    except Exception as exc:  # noqa: BLE001 - a dead connection, in whatever form
        raise WorkerError(f"{lost} ({type(exc).__name__})") from None


def run(address: str, timeout: float, task: Callable, items: list, shared: Any, sizer: _Sizer,
        where: Callable[[int], str]) -> Iterator[tuple[int, Any]]:
    """``(k, result)`` for each item, as its chunk finishes on the cluster at ``address``."""
    blob = None if shared is _NOTHING else pickle.dumps(shared)
    key = None if blob is None else hashlib.sha256(blob).hexdigest()
    with session(address, timeout) as client:
        from distributed import KilledWorker
        from distributed import wait as dask_wait
        from distributed.client import FuturesCancelledError

        queue, flight = deque(range(len(items))), {}
        slots, alone = _slots(client, address, timeout), None
        try:
            while queue or flight:
                while queue and len(flight) < 2 * max(1, slots):
                    chunk = [queue.popleft() for _ in range(min(sizer.size(len(queue), slots), len(queue)))]
                    future = client.submit(_dask_chunk, task, blob, key, [(k, items[k]) for k in chunk], pure=False)
                    flight[future] = chunk
                try:
                    with client.as_current():
                        done = dask_wait(list(flight), timeout=POLL_SECONDS, return_when="FIRST_COMPLETED").done
                except TimeoutError:
                    done = set()
                except FuturesCancelledError:   # the futures of a client that lost its scheduler
                    done = {f for f in flight if f.done()}
                for future in done:
                    chunk = flight.pop(future)
                    if future.status == "error":
                        error = future.exception()
                        if isinstance(error, KilledWorker):
                            # every task on a dying worker is suspected: the one named may have run beside the
                            # point that kills its workers
                            raise WorkerError(f"Dask workers died computing {where(chunk[0])}"
                                              + (f" or one of the {len(chunk) - 1} after it" if len(chunk) > 1 else "")
                                              + " (or a point run beside it on the same worker); the scheduler "
                                              "gave up on it (KilledWorker)")
                        raise error   # the task's own error
                    lost = f"lost the connection to the Dask scheduler at {address}"
                    if future.status != "finished":
                        raise WorkerError(f"{lost} (the chunks sent were {future.status})")
                    try:
                        results = future.result()
                    except Exception as exc:  # noqa: BLE001 - the connection died in the gather
                        raise WorkerError(f"{lost} ({type(exc).__name__})") from None
                    for k, result, seconds in results:
                        sizer.observe(seconds)
                        yield k, result
                if not done:
                    slots = _slots(client, address, timeout)
                    alone = None if slots else alone or time.monotonic()
                    if alone is not None and time.monotonic() - alone > timeout:
                        raise WorkerError(f"the Dask cluster at {address} has had no worker for {timeout:g} s "
                                          "(GEARSYM_DASK_TIMEOUT)")
        finally:
            if flight:
                try:
                    client.cancel(list(flight))
                except Exception:  # noqa: BLE001 - the cluster is gone: nothing to cancel
                    pass
