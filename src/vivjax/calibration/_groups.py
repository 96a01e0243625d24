"""The runs of a fit in chunks and groups: per-run losses, gradients, residuals, Jacobians.

Adam and Levenberg-Marquardt evaluate the runs of a problem in **chunks**: the runs of each
record (batch) split into ``ceil(n / runs_per_batch)`` contiguous pieces of nearly equal
size (``[calibration.simulation] runs_per_batch``), each piece one ``jax.vmap`` over its
runs, the smaller pieces padded with a copy of their last run so that every chunk of a
record has the same shape (one compilation per record). A chunk gives, per run,

- ``"loss_grad"`` (Adam): the run's loss ``sum_i r_i^2`` and its gradient with respect
  to the optimised vector ``theta`` (reverse mode), shapes (runs,) and (runs, n);
- ``"residuals_jacobian"`` (Levenberg-Marquardt): the run's residuals and their Jacobian
  with respect to ``theta`` (forward mode, ``diffrax.ForwardMode``), flattened run after
  run: (residuals,) and (residuals, n).

A **group** is a contiguous range of whole chunks (:func:`make_groups`): all of them in
this process (:class:`LocalGroups`), one group per Dask task on workers
(:mod:`vivjax.calibration._distributed`). The fit (:mod:`vivjax.calibration._optimise`)
puts the groups' outputs one after the other in group order, which is the order of the
runs, and reduces them in one jitted function of fixed shapes (the sums over the runs of
the losses and of the gradients; the stacked residuals and Jacobian rows). Each chunk is
the same compiled program on the same arrays wherever it runs, so the fit is the same to
the last bit however the chunks are grouped. (XLA compiles a vmap differently for
another number of runs, which can change the rounding of a run's reductions; a fixed
chunking is what makes the result independent of the grouping.)

A group travels as a :func:`payload` (the parameter specs, the base hydrodynamics and the
group's chunks of the batches, as NumPy arrays); :func:`prepare` turns it into the jitted
function and the padded arrays once per worker, :func:`evaluate` runs it at ``theta``.

Imports :mod:`vivjax.calibration._losses`, :mod:`vivjax.calibration._parameters` and
:mod:`vivjax.calibration._problem`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax.calibration._losses import RunBatch, model_residuals
from vivjax.calibration._parameters import Parameters
from vivjax.calibration._problem import CalibrationProblem, parameters_key, with_adjoint

__all__ = [
    "KINDS",
    "LocalGroups",
    "chunk_batches",
    "concatenate",
    "evaluate",
    "kind_batches",
    "make_chunks",
    "make_groups",
    "payload",
    "prepare",
    "run_counts",
]

#: What a group evaluates: per-run losses and gradients (Adam), or residuals and their
#: Jacobian (Levenberg-Marquardt).
KINDS = ("loss_grad", "residuals_jacobian")

#: the adjoint of each kind's solves
_ADJOINT = {"loss_grad": "checkpoint", "residuals_jacobian": "forward"}


def run_counts(problem: CalibrationProblem) -> tuple[int, ...]:
    """The number of runs of each batch (record) of the problem."""
    return tuple(int(b.data.ts.shape[0]) for b in problem.batches)


Chunk = tuple[int, int, int, int]  # (batch, start, stop, padded size)


def make_chunks(counts: tuple[int, ...], runs_per_batch: int) -> tuple[Chunk, ...]:
    """The chunks of batches of ``counts`` runs: each batch of n runs in
    ``k = ceil(n / runs_per_batch)`` contiguous pieces, the larger ones first, sizes
    differing by one at most; ``(batch, start, stop, size)`` with ``size`` the largest
    piece of the batch (the shape every chunk of it is evaluated with)."""
    chunks = []
    for b, n in enumerate(counts):
        k = -(-n // runs_per_batch)
        size = -(-n // k)
        start = 0
        for i in range(k):
            stop = start + n // k + (1 if i < n % k else 0)
            chunks.append((b, start, stop, size))
            start = stop
    return tuple(chunks)


def make_groups(
    chunks: tuple[Chunk, ...], n_groups: int | None = None, runs_per_task: int | None = None
) -> tuple[tuple[Chunk, ...], ...]:
    """Contiguous groups of whole ``chunks``: as many chunks as fit in ``runs_per_task``
    runs (one at least), or else ``n_groups`` groups of as equal a number of runs as whole
    chunks allow (never more groups than chunks)."""
    runs = [stop - start for _, start, stop, _ in chunks]
    groups: list[list[Chunk]] = []
    if runs_per_task is not None:
        count = 0
        for chunk, r in zip(chunks, runs, strict=True):
            if not groups or count + r > runs_per_task:
                groups.append([])
                count = 0
            groups[-1].append(chunk)
            count += r
        return tuple(tuple(g) for g in groups)
    n, m = max(1, min(int(n_groups or 1), len(chunks))), len(chunks)
    cum = np.concatenate([[0], np.cumsum(runs)])
    bounds = [0]
    for j in range(1, n):  # the chunk boundary nearest j/n of the runs, one chunk a group
        target = cum[-1] * j / n
        bounds.append(
            min(range(bounds[-1] + 1, m - (n - j) + 1), key=lambda i: abs(cum[i] - target))
        )
    bounds.append(m)
    return tuple(tuple(chunks[a:b]) for a, b in zip(bounds[:-1], bounds[1:], strict=True))


def _rows(tree, start: int, stop: int):
    return jax.tree.map(lambda x: x[start:stop], tree)


def chunk_batches(batches, chunks) -> tuple[RunBatch, ...]:
    """The runs of each chunk of ``batches`` (one :class:`RunBatch` each, not padded)."""
    return tuple(
        RunBatch(
            models=_rows(batches[b].models, start, stop),
            data=_rows(batches[b].data, start, stop),
            settings=batches[b].settings,
        )
        for b, start, stop, _ in chunks
    )


def kind_batches(problem: CalibrationProblem, kind: str) -> tuple[RunBatch, ...]:
    """The problem's batches with the adjoint of ``kind``'s solves."""
    return with_adjoint(problem.batches, _ADJOINT[kind])


def _numpy(tree):
    return jax.tree.map(lambda x: np.asarray(x) if eqx.is_array(x) else x, tree)


def payload(problem: CalibrationProblem, kind: str, chunks) -> dict:
    """What a worker needs to evaluate the group of ``chunks`` for ``kind``: plain data
    (NumPy arrays)."""
    return {
        "kind": kind,
        "specs": tuple(problem.config.parameters),
        "base": _numpy(problem.base_hydrodynamics),
        "batches": _numpy(chunk_batches(kind_batches(problem, kind), chunks)),
        "sizes": tuple(size for *_, size in chunks),
    }


# The jitted per-run functions, one per kind and parameter set (shared by the groups, so
# groups of the same shapes share the compiled code).
_FUNCTIONS: dict = {}


def _function(specs, kind: str):
    key = (kind, parameters_key(specs))
    if key in _FUNCTIONS:
        return _FUNCTIONS[key]
    params = Parameters(list(specs))

    def residuals(th, base, model, data, settings):
        values = params.values(th)
        hydro = params.hydrodynamics(base, values)
        return model_residuals(hydro, model, data, settings, params.lift_fields(values))

    if kind == "loss_grad":

        @eqx.filter_jit
        def fn(theta, base, batch):
            def one(model, data):
                def loss(th):
                    return jnp.sum(residuals(th, base, model, data, batch.settings) ** 2)

                return jax.value_and_grad(loss)(theta)

            return jax.vmap(one)(batch.models, batch.data)
    else:

        @eqx.filter_jit
        def fn(theta, base, batch):
            def r(th):
                def one(model, data):
                    return residuals(th, base, model, data, batch.settings)

                out = jax.vmap(one)(batch.models, batch.data)
                return out, out

            jac, res = jax.jacfwd(r, has_aux=True)(theta)
            return res, jac

    _FUNCTIONS[key] = fn
    return fn


def _padded(batch: RunBatch, size: int) -> RunBatch:
    """``batch`` with copies of its last run after it: ``size`` runs."""
    extra = size - int(batch.data.ts.shape[0])
    if extra == 0:
        return batch
    return jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], extra, axis=0)]), batch)


def prepare(payload: dict) -> tuple[str, Callable, Any, tuple]:
    """The group of a :func:`payload` ready to evaluate: its function (jitted, shared by
    the groups of the same parameters) and its chunks as padded JAX arrays."""
    base, batches = jax.tree.map(
        lambda x: jnp.asarray(x) if isinstance(x, np.ndarray) else x,
        (payload["base"], payload["batches"]),
    )
    chunks = tuple(
        (_padded(b, size), int(b.data.ts.shape[0]))
        for b, size in zip(batches, payload["sizes"], strict=True)
    )
    return payload["kind"], _function(payload["specs"], payload["kind"]), base, chunks


def evaluate(prepared, theta) -> tuple[np.ndarray, np.ndarray]:
    """The group's outputs at ``theta`` (see the module docstring) as NumPy arrays."""
    kind, fn, base, chunks = prepared
    theta = jnp.asarray(theta)
    firsts, seconds = [], []
    for batch, n in chunks:
        a, b = fn(theta, base, batch)
        a, b = np.asarray(a)[:n], np.asarray(b)[:n]
        if kind == "residuals_jacobian":
            a, b = a.reshape(-1), b.reshape(-1, theta.size)
        firsts.append(a)
        seconds.append(b)
    return np.concatenate(firsts), np.concatenate(seconds)


def concatenate(outputs) -> tuple[np.ndarray, np.ndarray]:
    """The outputs of the groups, one after the other in group order."""
    outputs = list(outputs)
    return (
        np.concatenate([o[0] for o in outputs]),
        np.concatenate([o[1] for o in outputs]),
    )


class LocalGroups:
    """All chunks of the problem evaluated in this process, one group: ``groups(theta)``
    the outputs. The group goes through its :func:`payload` as on a worker (the same
    arrays, so the same compiled programs)."""

    def __init__(self, problem: CalibrationProblem, kind: str) -> None:
        chunks = make_chunks(run_counts(problem), problem.config.runs_per_batch)
        self._prepared = prepare(payload(problem, kind, chunks))

    def __call__(self, theta) -> tuple[np.ndarray, np.ndarray]:
        return evaluate(self._prepared, theta)

    def close(self) -> None:
        pass
