"""Parameter sweeps: many cases of one model, vmapped in chunks, on one machine or on Dask.

A sweep config (``[sweep]``, :mod:`vivjax.sweep.config`; its schema
:mod:`vivjax.sweep.schema`, parameters :mod:`vivjax.sweep.parameters`, the validated sweep
and its cases :mod:`vivjax.sweep.cases`) names a base model config and
the numeric keys to vary; each case is the base config with its values applied. The cases
run in chunks of ``chunk_cases``: every chunk is one compiled, vmapped function that
integrates the dynamics and reduces the states to responses (:mod:`vivjax.sweep.responses`)
inside the compiled code (:mod:`vivjax.sweep.chunks`). Chunks run in this process or as tasks
on a Dask cluster (:mod:`vivjax.sweep.distributed`), and are appended to ``sweep.h5`` as
they complete (:mod:`vivjax.sweep.output`), so an interrupted sweep resumes where it
stopped. :mod:`vivjax.sweep.plots` draws the response curves and
:mod:`vivjax.sweep.command` is ``vivjax sweep``.

The subpackage may import :mod:`vivjax.model`, :mod:`vivjax.physics`, :mod:`vivjax.solvers`,
:mod:`vivjax.io` and :mod:`vivjax.post`. The public names below
(``__all__``) are loaded on first use, so importing it does not import JAX.
"""

from __future__ import annotations

from vivjax._lazy import lazy_names

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    "RESPONSES": "vivjax.sweep.config",
    "Sweep": "vivjax.sweep.config",
    "load_sweep": "vivjax.sweep.config",
    "parse_sweep": "vivjax.sweep.config",
    "run_sweep": "vivjax.sweep.run",
    "SweepOutcome": "vivjax.sweep.run",
    "SweepInterrupted": "vivjax.sweep.run",
    "plot_sweep": "vivjax.sweep.plots",
}

__all__ = list(_PUBLIC)


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)
