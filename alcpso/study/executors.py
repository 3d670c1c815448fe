"""Where a study's runs go: the builtin ``map`` (this process), local worker processes, a
``LocalCluster`` (the machine's cores) or a remote Dask scheduler (many machines).

This is the one module that knows Dask, and it imports it only where a cluster is asked for, so
``import alcpso.study`` stays light.
"""

from __future__ import annotations

import builtins
import contextlib
import math
import os
from typing import Any

from ..base.errors import InputError
from .jobs import error_row

CONNECT_TIMEOUT_S = 10.0      # a scheduler address that does not answer within this is an input error


@contextlib.contextmanager
def processes(workers: int | None = None):
    """A ``map`` over local worker processes for ``robustness`` (None: one per core; 1: the builtin).

    Workers are spawned, not forked: a Jupyter kernel has threads, and forking those is unsafe.
    """
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers <= 1:
        yield map
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield pool.map


def check_scheduler(scheduler: Any, name: str = "scheduler") -> None:
    """A scheduler given as text is "local" or an address; anything else raises InputError naming ``name``."""
    if isinstance(scheduler, str) and scheduler != "local" and "://" not in scheduler:
        raise InputError(_bad_scheduler(scheduler, name))


def _bad_scheduler(scheduler: Any, name: str) -> str:
    return f"{name} must be 'local' or an address such as tcp://host:8786, got {scheduler!r}"


@contextlib.contextmanager
def executor(scheduler: Any, workers: int | None, name: str = "scheduler"):
    """Yield (each, where): ``each(fn, envs, jobs)`` yields the rows as runs finish; ``where`` says on what.

    ``scheduler`` is None (this process), a ``map`` (results or futures in order), a
    ``distributed.Client``, "local" (a ``LocalCluster`` of ``workers``) or an address; a bad one or an
    address that does not answer raises InputError naming ``name``.
    """
    if scheduler is None:
        yield (lambda fn, envs, jobs: builtins.map(fn, envs, jobs)), "this process"
        return
    if callable(scheduler) and not _is_client(scheduler):
        def each(fn, envs, jobs):
            for r in scheduler(fn, envs, jobs):
                yield r.result() if hasattr(r, "result") else r
        yield each, "the given map"
        return
    if _is_client(scheduler):
        yield _dask_each(scheduler), f"the Dask cluster at {scheduler.scheduler.address}"
        return
    if not isinstance(scheduler, str):
        raise InputError(_bad_scheduler(scheduler, name))
    distributed = _import_distributed()
    import logging

    if scheduler == "local":
        n = max(1, int(workers) if workers is not None else _cores())
        # silence_logs CRITICAL: a worker's own ERROR lines (a lost heartbeat while the cluster closes on
        # Ctrl-C) reached the terminal in about one interruption of five; a failed run is a row anyway
        with _workers_ignore_sigint():
            cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                               dashboard_address=":0", silence_logs=logging.CRITICAL)
        with _quiet_when_interrupted(), cluster, distributed.Client(cluster) as client:
            yield _dask_each(client), f"a LocalCluster of {n} worker process{'es' if n > 1 else ''}"
        return
    check_scheduler(scheduler, name)
    _probe(scheduler, name)
    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as e:
        first = (str(e).splitlines() or [""])[0]
        raise InputError(f"{name} {scheduler}: no Dask scheduler answered within {CONNECT_TIMEOUT_S:g} s "
                         f"({type(e).__name__}: {first})") from None
    with client:
        n = len(client.scheduler_info().get("workers", {}))
        yield _dask_each(client), f"the Dask cluster at {scheduler} ({n} worker{'s' if n != 1 else ''} now)"


@contextlib.contextmanager
def _workers_ignore_sigint():
    """Start worker processes with Ctrl-C ignored (they inherit it): the study's own process handles
    it and closes the cluster, instead of every worker printing its KeyboardInterrupt traceback."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _quiet_when_interrupted():
    """On Ctrl-C, silence Dask's loggers while the cluster shuts down (lost heartbeats, closed comms:
    dozens of lines of tracebacks about a shutdown the user asked for)."""
    import logging

    try:
        yield
    except (KeyboardInterrupt, SystemExit):
        for name in ("distributed", "tornado", "asyncio"):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        raise


def _probe(address: str, name: str) -> None:
    """Ask ``address`` who it is, all within CONNECT_TIMEOUT_S; raise InputError unless a Dask scheduler answers.

    ``distributed.Client`` bounds the connect but not the handshake that follows it, so a listener
    that accepts and stays silent (or an HTTP server) held it for minutes; and the garbage an HTTP
    server sends back can read as a frame of any length.
    """
    import asyncio

    import distributed.comm

    async def identity():
        comm = await distributed.comm.connect(address, timeout=CONNECT_TIMEOUT_S)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        answer = asyncio.run(asyncio.wait_for(identity(), CONNECT_TIMEOUT_S))
    except TimeoutError:
        raise InputError(f"{name} {address}: no Dask scheduler answered within {CONNECT_TIMEOUT_S:g} s") from None
    except (OSError, ValueError) as e:
        first = (str(e).splitlines() or [""])[0]
        raise InputError(f"{name} {address}: no Dask scheduler answered within {CONNECT_TIMEOUT_S:g} s "
                         f"({type(e).__name__}: {first})") from None
    except Exception:  # any error: whatever a stranger's bytes decode to (MemoryError too)
        answer = None
    if not (isinstance(answer, dict) and answer.get("type") == "Scheduler"):
        raise InputError(f"{name} {address}: something answered, but not a Dask scheduler")


def _dask_each(client):
    """Submit every run at once; yield the rows as they finish (a lost worker's run: an error row)."""
    from distributed import as_completed

    def each(fn, envs, jobs):
        futures = client.map(fn, envs, jobs, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for f in as_completed(futures):
                try:
                    yield f.result()
                except Exception as e:  # any error: e.g. KilledWorker: the run's row says so
                    yield error_row(jobs[index[f.key]], e, math.nan)
        finally:
            client.cancel(futures)
    return each


def _is_client(obj) -> bool:
    return type(obj).__name__ == "Client" and hasattr(obj, "scheduler_info")


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise InputError('a study on a cluster needs dask.distributed: '
                         'pip install "dask[distributed]"') from None
    return distributed


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                          # not on Linux
        return os.cpu_count() or 1
