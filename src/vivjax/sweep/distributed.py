"""Sweep chunks as Dask tasks: a local cluster of worker processes, or an existing one.

``--workers N`` starts a ``dask.distributed.LocalCluster(n_workers=N, processes=True,
threads_per_worker=1)``: worker processes started by ``spawn`` (JAX is never forked
after it started). ``--scheduler tcp://HOST:8786`` connects a ``Client`` to a running
cluster. Each chunk is one task, :func:`chunk_task` (the sweep's texts, the chunk index and
the plan as plain data; it returns the chunk's responses as NumPy arrays). The task imports
JAX itself, turns on float64 and, when ``VIVJAX_CACHE_DIR`` is set, JAX's persistent
compilation cache in that folder, so the workers of a machine compile each chunk shape
once between them. Tasks are submitted with ``retries=2``; a task whose worker dies is run
again on another (the scheduler's ``allowed-failures``). Results come back with
``as_completed``, in the order the chunks finish. Workers on other machines need vivjax
installed and the table files the model config names at the same paths.

Stopping: the local workers ignore SIGINT (this module is their Dask preload,
:func:`dask_setup`), so a Ctrl-C at the terminal (sent to the whole process group) reaches
only this process, which stops after the chunk in progress
(:class:`vivjax.interrupts.StopRequest`) instead of the workers dying in the middle of
their tasks and being restarted. The client and the cluster are closed with a
timeout of :data:`CLOSE_TIMEOUT` seconds, the logs of Dask's shutdown (cancelled tasks,
closed connections) silenced.

Dask is the optional extra ``vivjax[distributed]``. This module imports neither Dask nor
JAX at import time; it may import :mod:`vivjax.io` and :mod:`vivjax.sweep`.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
import signal
import uuid
from collections.abc import Callable, Iterable, Iterator

DASK_MISSING = 'vivjax: {option} needs Dask: pip install "vivjax[distributed]"'

#: seconds the client and the local cluster get to close
CLOSE_TIMEOUT = 5.0

#: loggers of Dask's shutdown, silenced while it closes
_SHUTDOWN_LOGGERS = ("distributed", "tornado", "asyncio")


def dask_available() -> bool:
    """Whether ``dask.distributed`` can be imported."""
    return (
        importlib.util.find_spec("dask") is not None
        and importlib.util.find_spec("distributed") is not None
    )


def _worker_setup() -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    folder = os.environ.get("VIVJAX_CACHE_DIR")
    if folder:
        jax.config.update("jax_compilation_cache_dir", folder)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


def chunk_task(payload: dict, index: int, plan: dict) -> dict:
    """Run chunk ``index`` of the sweep in ``payload`` (:meth:`Sweep.payload`) with the plan
    ``plan`` (:meth:`Plan.as_dict`) on this worker; the responses as NumPy arrays."""
    _worker_setup()
    from vivjax.sweep.chunks import Plan, run_chunk
    from vivjax.sweep.config import parse_sweep

    sweep = parse_sweep(
        payload["text"],
        payload["fmt"],
        payload["folder"],
        payload["source"],
        base_text=payload["base_text"],
    )
    return run_chunk(sweep, index, Plan(**plan))


@contextlib.contextmanager
def _quiet_shutdown():
    """Dask's shutdown loggers at CRITICAL for the life of the block."""
    loggers = [logging.getLogger(name) for name in _SHUTDOWN_LOGGERS]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _close(thing) -> None:
    """Close a client or a cluster within :data:`CLOSE_TIMEOUT`, quietly; a close that
    fails or times out is left to the process's exit."""
    with _quiet_shutdown(), contextlib.suppress(Exception):
        thing.close(timeout=CLOSE_TIMEOUT)


def dask_setup(worker) -> None:
    """Dask preload of the local workers: SIGINT ignored (the worker's main thread)."""
    with contextlib.suppress(ValueError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None):
    """A ``Client`` of a new LocalCluster of ``workers`` processes, or of ``scheduler``."""
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        client = Client(scheduler)
        try:
            yield client
        finally:
            _close(client)
        return
    cluster = LocalCluster(
        n_workers=int(workers),
        processes=True,
        threads_per_worker=1,
        dashboard_address=None,
        silence_logs=logging.ERROR,
        preload=[__name__],
    )
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            _close(client)
    finally:
        _close(cluster)


def chunk_results(
    client, payload: dict, plan: dict, indices: Iterable[int], task: Callable | None = None
) -> Iterator[tuple[int, dict]]:
    """Submit one task per chunk; yield (index, result) as they complete. Closing the
    generator cancels the tasks not yet done."""
    from dask.distributed import as_completed

    task = chunk_task if task is None else task
    token = uuid.uuid4().hex[:8]
    futures = {}
    for i in indices:
        fut = client.submit(
            task, payload, i, plan, key=f"vivjax-sweep-{token}-chunk-{i}", retries=2, pure=False
        )
        futures[fut.key] = (i, fut)
    try:
        for fut in as_completed([f for _, f in futures.values()]):
            yield futures[fut.key][0], fut.result()
    finally:
        pending = [f for _, f in futures.values() if not f.done()]
        if pending:
            with _quiet_shutdown(), contextlib.suppress(Exception):
                client.cancel(pending)
