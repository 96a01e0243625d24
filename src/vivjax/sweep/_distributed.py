"""Sweep chunks as Dask tasks, on the workers of :mod:`vivjax._workers`.

``--workers N`` starts a local cluster of worker processes, ``--scheduler
tcp://HOST:8786`` connects to a running one (:func:`vivjax._workers.dask_client`). Each chunk
is one task, :func:`chunk_task` (the validated sweep, the chunk index and the plan as plain
data; it returns the chunk's responses as NumPy arrays). The task sets its worker up
first (:func:`vivjax._workers.worker_setup`: float64, the persistent compilation cache of
``VIVJAX_CACHE_DIR``), so the workers of a machine compile each chunk shape once between
them. Tasks are submitted with ``retries=2``; a task whose worker dies is run again on
another (the scheduler's ``allowed-failures``). Results come back with ``as_completed``, in
the order the chunks finish. Workers on other machines need vivjax installed and the table
files the model config names at the same paths.

Stopping: the local workers ignore SIGINT (:func:`vivjax._workers.dask_setup`), so a Ctrl-C
at the terminal reaches only this process, which stops after the chunk in progress
(:class:`vivjax._interrupts.StopRequest`).

Dask is the optional extra ``vivjax[distributed]``. This module imports neither Dask nor
JAX at import time; it may import :mod:`vivjax._workers`, :mod:`vivjax._io` and
:mod:`vivjax.sweep`.
"""

from __future__ import annotations

import contextlib
import uuid
from collections.abc import Callable, Iterable, Iterator

from vivjax._workers import (  # noqa: F401  (the names of this module before vivjax._workers)
    CLOSE_TIMEOUT,
    DASK_MISSING,
    dask_available,
    dask_client,
    dask_setup,
)
from vivjax._workers import close_quietly as _close  # noqa: F401
from vivjax._workers import quiet_shutdown as _quiet_shutdown
from vivjax._workers import worker_setup as _worker_setup


def chunk_task(payload: dict, index: int, plan: dict) -> dict:
    """Run chunk ``index`` of the sweep in ``payload`` (:meth:`Sweep.payload`) with the plan
    ``plan`` (:meth:`Plan.as_dict`) on this worker; the responses as NumPy arrays."""
    _worker_setup()
    from vivjax.sweep._chunks import Plan, run_chunk
    from vivjax.sweep._config import sweep_from_payload

    return run_chunk(sweep_from_payload(payload), index, Plan(**plan))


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
