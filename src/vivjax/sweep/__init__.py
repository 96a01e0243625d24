"""Parameter sweeps: many cases of one model, vmapped in chunks, on one machine or on Dask.

A sweep config (``[sweep]``, :mod:`vivjax.sweep.config`) names a base model config and
the numeric keys to vary; each case is the base config with its values applied. The cases
run in chunks of ``chunk_cases``: every chunk is one compiled, vmapped function that
integrates the dynamics and reduces the states to responses (:mod:`vivjax.sweep.responses`)
inside the compiled code (:mod:`vivjax.sweep.chunks`). Chunks run in this process or as tasks
on a Dask cluster (:mod:`vivjax.sweep.distributed`), and are appended to ``sweep.h5`` as
they complete (:mod:`vivjax.sweep.output`), so an interrupted sweep resumes where it
stopped. :mod:`vivjax.sweep.plots` draws the response curves and
:mod:`vivjax.sweep.command` is ``vivjax sweep``.

The subpackage may import :mod:`vivjax.model`, :mod:`vivjax.physics`, :mod:`vivjax.solvers`,
:mod:`vivjax.io` and :mod:`vivjax.post`. Names are loaded on first use, so importing it
does not import JAX.
"""

from __future__ import annotations

import importlib

_PUBLIC = {
    "RESPONSES": "vivjax.sweep.config",
    "SWEEP_SCHEMA": "vivjax.sweep.config",
    "Sweep": "vivjax.sweep.config",
    "load_sweep": "vivjax.sweep.config",
    "parse_sweep": "vivjax.sweep.config",
    "sweep_markdown": "vivjax.sweep.config",
    "Plan": "vivjax.sweep.chunks",
    "make_plan": "vivjax.sweep.chunks",
    "run_chunk": "vivjax.sweep.chunks",
    "run_sweep": "vivjax.sweep.run",
    "SweepInterrupted": "vivjax.sweep.run",
    "case_responses": "vivjax.sweep.responses",
    "sweep_from_args": "vivjax.sweep.command",
    "add_sweep_arguments": "vivjax.sweep.command",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name):
    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'vivjax.sweep' has no attribute {name!r}")
