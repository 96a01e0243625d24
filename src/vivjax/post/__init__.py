"""Post-processing: result quantities, stresses around the section, fatigue, envelopes.

- :mod:`~vivjax.post._quantities`: tensions, curvature, moments, stresses and reactions from
  states (what a result file holds).
- :mod:`~vivjax.post._stresses`: axial, bending (around the circumference), hoop and radial
  (Lamé), von Mises; SCF and corrosion allowance.
- :mod:`~vivjax.post._fatigue`: rainflow counting, DNV-RP-C203 S-N curves, Miner's sum,
  fatigue life along the riser, load cases; :mod:`~vivjax.post._spectral`: differentiable
  spectral fatigue (narrow-band, Dirlik).
- :mod:`~vivjax.post._envelopes`: min/mean/max along the riser, RMS A/D, range graphs;
  :mod:`~vivjax.post._plots`: figures of a result file.
- :mod:`~vivjax.post._command` and :mod:`~vivjax.post._fatigue_config`: ``vivjax post``,
  from the load cases (:mod:`~vivjax.post._load_cases`: a result file's window and its
  rebuilt model) through the hot spots (:mod:`~vivjax.post._hot_spots`: joints, stresses
  around the section, damage rates) and the envelopes (:mod:`~vivjax.post._case_envelopes`)
  to POST.h5 (:mod:`~vivjax.post._post_file`: its writer and reader) and its figures
  (:mod:`~vivjax.post._figures`).

Imports :mod:`vivjax._model`, :mod:`vivjax._physics`, :mod:`vivjax._solvers` and
:mod:`vivjax._io`; never calibration. The public names below (``__all__``) are loaded on
first use, so importing this package imports none of its modules.
"""

from __future__ import annotations

from vivjax._lazy import lazy_names

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    # what ``vivjax post`` does
    "post_process": "vivjax.post._command",
    "load_fatigue_config": "vivjax.post._fatigue_config",
    "FatigueConfig": "vivjax.post._fatigue_config",
    "LoadCase": "vivjax.post._fatigue_config",
    "plot_result": "vivjax.post._plots",
    # quantities from states
    "static_results": "vivjax.post._quantities",
    "dynamic_results": "vivjax.post._quantities",
    "batched_dynamic_results": "vivjax.post._quantities",
    # stresses around the section
    "PipeSection": "vivjax.post._stresses",
    "pipe_section": "vivjax.post._stresses",
    "axial_stress": "vivjax.post._stresses",
    "circumference_angles": "vivjax.post._stresses",
    "bending_stress": "vivjax.post._stresses",
    "longitudinal_stress": "vivjax.post._stresses",
    "lame_stresses": "vivjax.post._stresses",
    "von_mises_stress": "vivjax.post._stresses",
    "pipe_stresses": "vivjax.post._stresses",
    "JointBending": "vivjax.post._stresses",
    "joint_bending": "vivjax.post._stresses",
    # fatigue: S-N curves, rainflow, Miner
    "SNCurve": "vivjax.post._fatigue",
    "sn_curve": "vivjax.post._fatigue",
    "SN_CURVES": "vivjax.post._fatigue",
    "ENVIRONMENTS": "vivjax.post._fatigue",
    "rainflow_cycles": "vivjax.post._fatigue",
    "miner_damage": "vivjax.post._fatigue",
    "history_damage": "vivjax.post._fatigue",
    "damage_per_year": "vivjax.post._fatigue",
    "fatigue_life": "vivjax.post._fatigue",
    "section_life": "vivjax.post._fatigue",
    "combined_damage_rate": "vivjax.post._fatigue",
    "combined_life": "vivjax.post._fatigue",
    "fatigue_output": "vivjax.post._fatigue",
    # spectral fatigue
    "psd_welch": "vivjax.post._spectral",
    "SpectralMoments": "vivjax.post._spectral",
    "spectral_moments": "vivjax.post._spectral",
    "narrow_band_damage_rate": "vivjax.post._spectral",
    "dirlik_pdf": "vivjax.post._spectral",
    "dirlik_damage_rate": "vivjax.post._spectral",
    "spectral_damage": "vivjax.post._spectral",
    # envelopes
    "time_window": "vivjax.post._envelopes",
    "envelope": "vivjax.post._envelopes",
    "motion_ad": "vivjax.post._envelopes",
    "plot_range_graph": "vivjax.post._envelopes",
}

__all__ = list(_PUBLIC)


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)
