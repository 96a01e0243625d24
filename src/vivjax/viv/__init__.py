"""Frequency-domain VIV prediction from the modes and the Ce / Ca tables (``vivjax viv``).

- :mod:`~vivjax.viv._balance`: the power balance of one cross-flow mode and its root
  (pure jax, differentiable in the tables, the damping ratio and the current scale);
- :mod:`~vivjax.viv._damage`: narrow-band (Rayleigh) fatigue damage at a mode's frequency,
  one- and two-slope S-N curves;
- :mod:`~vivjax.viv._response`: every candidate mode, mode competition (dominant mode,
  time sharing), RMS A/D, curvature, stress and damage along the riser;
- :mod:`~vivjax.viv._predict`: :func:`~vivjax.viv._predict.predict_viv`, the inputs from a
  model at its static state;
- :mod:`~vivjax.viv._command`: ``vivjax viv`` (HDF5 output and summary).

Imports :mod:`vivjax._model`, :mod:`vivjax._physics`, :mod:`vivjax._solvers`, :mod:`vivjax._io`
and :mod:`vivjax.post`; never calibration. The public names below (``__all__``) are loaded
on first use, so importing this package imports none of its modules. Equations: docs/viv.md.
"""

from __future__ import annotations

from vivjax._lazy import lazy_names

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    "predict_viv": "vivjax.viv._predict",
    "VIVPrediction": "vivjax.viv._predict",
    "predict_viv_profiles": "vivjax.viv._profiles",
    "VIVProfiles": "vivjax.viv._profiles",
    "rayleigh_damage_rate": "vivjax.viv._damage",
}

__all__ = list(_PUBLIC)


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)
