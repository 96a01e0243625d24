"""The groups of runs of a fit as Dask tasks, on the workers of :mod:`vivjax._workers`.

``vivjax calibrate --workers N`` starts a local cluster of worker processes, ``--scheduler
tcp://HOST:8786`` connects to a running one (:func:`vivjax._workers.dask_client`, the same
workers as ``vivjax sweep``'s). The runs are split into contiguous groups
(:func:`vivjax.calibration._groups.make_groups`): ``[calibration.distributed]
runs_per_task`` runs each, or one group per worker. Each group's payload
(:func:`vivjax.calibration._groups.payload`: parameter specs, base hydrodynamics, its
slices of the batches, as NumPy arrays) is scattered to the workers once; every
evaluation of the fit is then one task per group, :func:`group_task`, which gets the
parameters ``theta`` as a NumPy array and returns the group's outputs as NumPy arrays. A
worker builds a group's jitted function and arrays on the group's first task and keeps
them (by the fit's token and the group's index) for the fit's life, so each group
compiles once per worker. The driver gathers the outputs in group order
(:class:`DaskGroups`); the sums and the stacking are the driver's
(:mod:`vivjax.calibration._optimise`), so the fit is the one of this process to the last
bit. Tasks are submitted with ``retries=2``: a task whose worker dies runs again on
another, which builds the group again from its payload.

Workers on other machines need vivjax installed; they need no file of the fit (the
payloads carry the data). The local workers ignore SIGINT, so Ctrl-C stops the fit after
the iteration in progress (:class:`vivjax._interrupts.StopRequest`).

Dask is the optional extra ``vivjax[distributed]``; this module does not import it (the
client is the caller's). Imports :mod:`vivjax._workers` and
:mod:`vivjax.calibration._groups`.
"""

from __future__ import annotations

import contextlib
import uuid
from collections import OrderedDict

import numpy as np

from vivjax._workers import quiet_shutdown, worker_setup
from vivjax.calibration._groups import concatenate, evaluate, prepare

__all__ = ["DaskGroups", "forget", "group_task", "worker_count"]

#: groups kept per worker process: (token, group index) -> the prepared group
_GROUPS: OrderedDict = OrderedDict()
#: prepared groups a worker keeps at most (the oldest is dropped first)
KEEP = 1024


def group_task(
    token: str, index: int, payload: dict, theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The outputs of group ``index`` of the fit ``token`` at ``theta`` (NumPy arrays),
    the group prepared on its first task on this worker and kept."""
    worker_setup()
    key = (token, index)
    prepared = _GROUPS.get(key)
    if prepared is None:
        prepared = prepare(payload)
        _GROUPS[key] = prepared
        while len(_GROUPS) > KEEP:
            _GROUPS.popitem(last=False)
    return evaluate(prepared, theta)


def forget(token: str) -> int:
    """Drop the prepared groups of the fit ``token`` from this worker; how many."""
    keys = [k for k in _GROUPS if k[0] == token]
    for k in keys:
        del _GROUPS[k]
    return len(keys)


def worker_count(client) -> int:
    """The workers of ``client``'s cluster now (at least 1)."""
    return max(1, len(client.nthreads()))


class DaskGroups:
    """The groups of a fit on the workers of ``client``: ``groups(theta)`` evaluates each
    group as a task and returns their outputs one after the other in group order;
    ``close()`` releases the payloads and the workers' prepared groups."""

    def __init__(self, client, payloads: list[dict]) -> None:
        self.client = client
        self.token = uuid.uuid4().hex[:12]
        self.calls = 0
        self.data = client.scatter(payloads, hash=False)
        self._pending: list = []

    def __call__(self, theta) -> tuple[np.ndarray, np.ndarray]:
        theta = np.asarray(theta, dtype=np.float64)
        self.calls += 1
        self._pending = [
            self.client.submit(
                group_task,
                self.token,
                i,
                data,
                theta,
                key=f"vivjax-calibrate-{self.token}-{self.calls}-group-{i}",
                retries=2,
                pure=False,
            )
            for i, data in enumerate(self.data)
        ]
        outputs = self.client.gather(self._pending)
        self._pending = []
        return concatenate(outputs)

    def close(self) -> None:
        with quiet_shutdown(), contextlib.suppress(Exception):
            if self._pending:
                self.client.cancel(self._pending)
            self.client.run(forget, self.token)
            self.client.cancel(self.data)
        self._pending, self.data = [], []
