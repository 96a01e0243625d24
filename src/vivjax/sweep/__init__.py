"""Parameter sweeps: many cases of one model, vmapped in chunks, on one machine or on Dask.

A sweep config (``[sweep]``, :mod:`vivjax.sweep._config`; its schema
:mod:`vivjax.sweep._schema`, parameters :mod:`vivjax.sweep._parameters`, the validated sweep
and its cases :mod:`vivjax.sweep._cases`) names a base model config and
the numeric keys to vary; each case is the base config with its values applied. The cases
run in chunks of ``chunk_cases``: every chunk is one compiled, vmapped function that
integrates the dynamics and reduces the states to responses (:mod:`vivjax.sweep._responses`)
inside the compiled code (:mod:`vivjax.sweep._chunks`). Chunks run in this process or as tasks
on a Dask cluster (:mod:`vivjax.sweep._distributed`), and are appended to ``sweep.h5`` as
they complete (:mod:`vivjax.sweep._output`), so an interrupted sweep resumes where it
stopped. :mod:`vivjax.sweep._plots` draws the response curves and
:mod:`vivjax.sweep._command` is ``vivjax sweep``.

The subpackage may import :mod:`vivjax._model`, :mod:`vivjax._physics`, :mod:`vivjax._solvers`,
:mod:`vivjax._io` and :mod:`vivjax.post`. The public names below
(``__all__``) are loaded on first use, so importing it does not import JAX.
"""

from __future__ import annotations

from vivjax._lazy import lazy_names

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    "RESPONSES": "vivjax.sweep._config",
    "Sweep": "vivjax.sweep._config",
    "load_sweep": "vivjax.sweep._config",
    "parse_sweep": "vivjax.sweep._config",
    "run_sweep": "vivjax.sweep._run",
    "SweepOutcome": "vivjax.sweep._run",
    "SweepInterrupted": "vivjax.sweep._run",
    "plot_sweep": "vivjax.sweep._plots",
}

__all__ = list(_PUBLIC)


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)
