"""Post-processing: result quantities, stresses around the section, fatigue, envelopes.

- :mod:`~vivjax.post.quantities`: tensions, curvature, moments, stresses and reactions from
  states (what a result file holds).
- :mod:`~vivjax.post.stresses`: axial, bending (around the circumference), hoop and radial
  (Lamé), von Mises; SCF and corrosion allowance.
- :mod:`~vivjax.post.fatigue`: rainflow counting, DNV-RP-C203 S-N curves, Miner's sum,
  fatigue life along the riser, load cases; :mod:`~vivjax.post.spectral`: differentiable
  spectral fatigue (narrow-band, Dirlik).
- :mod:`~vivjax.post.envelopes`: min/mean/max along the riser, RMS A/D, range graphs;
  :mod:`~vivjax.post.plots`: figures of a result file.
- :mod:`~vivjax.post.command` and :mod:`~vivjax.post.fatigue_config`: ``vivjax post``,
  from the load cases (:mod:`~vivjax.post.load_cases`: a result file's window and its
  rebuilt model) through the hot spots (:mod:`~vivjax.post.hot_spots`: joints, stresses
  around the section, damage rates) and the envelopes (:mod:`~vivjax.post.case_envelopes`)
  to POST.h5 (:mod:`~vivjax.post.post_file`: its writer and reader) and its figures
  (:mod:`~vivjax.post.figures`).

Imports :mod:`vivjax.model`, :mod:`vivjax.physics`, :mod:`vivjax.solvers` and
:mod:`vivjax.io`; never calibration. The public names below (``__all__``) are loaded on
first use, so importing this package imports none of its modules.
"""

from __future__ import annotations

from vivjax._lazy import lazy_names

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    # what ``vivjax post`` does
    "post_process": "vivjax.post.command",
    "load_fatigue_config": "vivjax.post.fatigue_config",
    "FatigueConfig": "vivjax.post.fatigue_config",
    "LoadCase": "vivjax.post.fatigue_config",
    "plot_result": "vivjax.post.plots",
    # quantities from states
    "static_results": "vivjax.post.quantities",
    "dynamic_results": "vivjax.post.quantities",
    "batched_dynamic_results": "vivjax.post.quantities",
    # stresses around the section
    "PipeSection": "vivjax.post.stresses",
    "pipe_section": "vivjax.post.stresses",
    "axial_stress": "vivjax.post.stresses",
    "circumference_angles": "vivjax.post.stresses",
    "bending_stress": "vivjax.post.stresses",
    "longitudinal_stress": "vivjax.post.stresses",
    "lame_stresses": "vivjax.post.stresses",
    "von_mises_stress": "vivjax.post.stresses",
    "pipe_stresses": "vivjax.post.stresses",
    "JointBending": "vivjax.post.stresses",
    "joint_bending": "vivjax.post.stresses",
    # fatigue: S-N curves, rainflow, Miner
    "SNCurve": "vivjax.post.fatigue",
    "sn_curve": "vivjax.post.fatigue",
    "SN_CURVES": "vivjax.post.fatigue",
    "ENVIRONMENTS": "vivjax.post.fatigue",
    "rainflow_cycles": "vivjax.post.fatigue",
    "miner_damage": "vivjax.post.fatigue",
    "history_damage": "vivjax.post.fatigue",
    "damage_per_year": "vivjax.post.fatigue",
    "fatigue_life": "vivjax.post.fatigue",
    "section_life": "vivjax.post.fatigue",
    "combined_damage_rate": "vivjax.post.fatigue",
    "combined_life": "vivjax.post.fatigue",
    "fatigue_output": "vivjax.post.fatigue",
    # spectral fatigue
    "psd_welch": "vivjax.post.spectral",
    "SpectralMoments": "vivjax.post.spectral",
    "spectral_moments": "vivjax.post.spectral",
    "narrow_band_damage_rate": "vivjax.post.spectral",
    "dirlik_pdf": "vivjax.post.spectral",
    "dirlik_damage_rate": "vivjax.post.spectral",
    "spectral_damage": "vivjax.post.spectral",
    # envelopes
    "time_window": "vivjax.post.envelopes",
    "envelope": "vivjax.post.envelopes",
    "motion_ad": "vivjax.post.envelopes",
    "plot_range_graph": "vivjax.post.envelopes",
}

__all__ = list(_PUBLIC)


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)
