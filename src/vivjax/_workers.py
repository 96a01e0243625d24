"""Dask workers of the jobs that run on them (``vivjax sweep``, ``vivjax calibrate``).

``--workers N`` starts a ``dask.distributed.LocalCluster(n_workers=N, processes=True,
threads_per_worker=1)``: worker processes started by ``spawn`` (JAX is never forked after
it started). ``--scheduler tcp://HOST:8786`` connects a ``Client`` to a running cluster
(:func:`dask_client`). The options are refused, one line each, before any work
(:func:`option_lines`): ``--workers`` from 1 to the machine's CPU count, ``--scheduler``
an address ``tcp://HOST:PORT`` or ``HOST:PORT``, and either of them when Dask (the
optional extra ``vivjax[distributed]``) is not installed.

A task calls :func:`worker_setup` first: float64 on and, when ``VIVJAX_CACHE_DIR`` is set,
JAX's persistent compilation cache in that folder, so the workers of a machine compile each
shape once between them. The local workers ignore SIGINT (this module is their Dask
preload, :func:`dask_setup`), so a Ctrl-C at the terminal (sent to the whole process
group) reaches only the driver, which stops after its step in progress instead of the
workers dying in the middle of their tasks. The client and the cluster are closed within
:data:`CLOSE_TIMEOUT` seconds, the logs of Dask's shutdown (cancelled tasks, closed
connections) silenced.

Imports nothing from vivjax, and neither Dask nor JAX at import time.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
import re
import signal
from collections.abc import Iterator
from typing import Any

__all__ = [
    "CLOSE_TIMEOUT",
    "DASK_MISSING",
    "add_worker_arguments",
    "close_quietly",
    "dask_available",
    "dask_client",
    "dask_setup",
    "option_lines",
    "option_problems",
    "quiet_shutdown",
    "worker_setup",
]

DASK_NEEDED = '{option} needs Dask: pip install "vivjax[distributed]"'
DASK_MISSING = "vivjax: " + DASK_NEEDED

#: seconds the client and the local cluster get to close
CLOSE_TIMEOUT = 5.0

#: loggers of Dask's shutdown, silenced while it closes
_SHUTDOWN_LOGGERS = ("distributed", "tornado", "asyncio")

#: a Dask scheduler address: tcp://HOST:PORT, tls://HOST:PORT or HOST:PORT
_ADDRESS = re.compile(r"^(?:(?:tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$")


def dask_available() -> bool:
    """Whether ``dask.distributed`` can be imported."""
    return (
        importlib.util.find_spec("dask") is not None
        and importlib.util.find_spec("distributed") is not None
    )


def add_worker_arguments(parser, what: str) -> None:
    """The mutually exclusive ``--workers N`` and ``--scheduler ADDRESS`` of a verb that
    does ``what`` on Dask (``"run the chunks"``, ...)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help=f"{what} on a local Dask cluster of N worker processes",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:8786",
        help=f"{what} on the Dask cluster of this scheduler",
    )


def option_problems(workers: int | None, scheduler: str | None) -> list[str]:
    """The lines refusing ``--workers`` (1 to the CPU count) or ``--scheduler`` (an
    address ``tcp://HOST:PORT`` or ``HOST:PORT``, port 1 to 65535)."""
    problems = []
    if workers is not None:
        cores = os.cpu_count() or 1
        if workers < 1:
            problems.append(f"--workers = {workers}: must be at least 1")
        elif workers > cores:
            problems.append(
                f"--workers = {workers}: more worker processes than the {cores} CPU cores of "
                f"this machine; at most {cores}"
            )
    if scheduler is not None:
        match = _ADDRESS.match(scheduler.strip())
        if match is None or not 1 <= int(match.group(2)) <= 65535:
            problems.append(
                f"--scheduler = {scheduler!r}: not a scheduler address; expected "
                "tcp://HOST:PORT or HOST:PORT (for example tcp://10.0.0.5:8786)"
            )
    return problems


def option_lines(workers: int | None, scheduler: str | None, available=None) -> list[str]:
    """The lines (without the ``vivjax:`` prefix) refusing ``--workers`` or
    ``--scheduler``: the one saying Dask is missing (``available()`` False; default
    :func:`dask_available`), else those of :func:`option_problems`."""
    available = dask_available if available is None else available
    for option, value in (("--workers", workers), ("--scheduler", scheduler)):
        if value is not None and not available():
            return [DASK_NEEDED.format(option=option)]
    return option_problems(workers, scheduler)


def worker_setup() -> None:
    """What a task does first on its worker: float64, and the compilation cache of
    ``VIVJAX_CACHE_DIR`` when it is set."""
    import jax

    jax.config.update("jax_enable_x64", True)
    folder = os.environ.get("VIVJAX_CACHE_DIR")
    if folder:
        jax.config.update("jax_compilation_cache_dir", folder)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


@contextlib.contextmanager
def quiet_shutdown() -> Iterator[None]:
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


def close_quietly(thing) -> None:
    """Close a client or a cluster within :data:`CLOSE_TIMEOUT`, quietly; a close that
    fails or times out is left to the process's exit."""
    with quiet_shutdown(), contextlib.suppress(Exception):
        thing.close(timeout=CLOSE_TIMEOUT)


def dask_setup(worker) -> None:
    """Dask preload of the local workers: SIGINT ignored (the worker's main thread)."""
    with contextlib.suppress(ValueError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A ``Client`` of a new LocalCluster of ``workers`` processes, or of ``scheduler``."""
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        client = Client(scheduler)
        try:
            yield client
        finally:
            close_quietly(client)
        return
    if workers is None:
        raise TypeError("dask_client: give the number of workers or a scheduler address")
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
            close_quietly(client)
    finally:
        close_quietly(cluster)
