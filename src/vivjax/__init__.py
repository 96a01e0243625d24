"""vivjax: a differentiable lumped-mass simulator of long flexible marine risers.

The public API is this namespace and four others: :mod:`vivjax.post` (post-processing),
:mod:`vivjax.viv` (frequency-domain VIV prediction), :mod:`vivjax.sweep` (parameter sweeps)
and :mod:`vivjax.calibration` (fitting tables to records). Each one's ``__all__`` lists its
names (docs/api.md describes them). Every module behind them is private: its name, or
the name of a package above it, begins with ``_`` (as diffrax's modules do), and it may move
or change without notice. ``vivjax.cli`` is the console script's entry point.

Layout of the package (each subpackage's docstring says what it may import):

- :mod:`vivjax._model`: the model as pytrees (section, boundaries, environment, fluid).
- :mod:`vivjax._physics`: the force terms and the flow around the riser (structure,
  hydrodynamics, lift, internal flow, contact, current, waves, prescribed motion, the
  coefficient tables and their interpolation) and the equations of motion.
- :mod:`vivjax._solvers`: time integration (diffrax, Verlet, IMEX, the constant-step loop),
  statics and modes.
- :mod:`vivjax._io`: the config engine, config to model, table files, towing-tank records,
  result files.
- :mod:`vivjax.post`: quantities from states (tensions, stresses), stresses around the
  section, fatigue, envelopes.
- :mod:`vivjax.viv`: frequency-domain VIV prediction (power balance per mode).
- :mod:`vivjax.calibration`: losses, parameters and fits of coefficient tables.
- :mod:`vivjax._pipeline` and :mod:`vivjax.cli`: what the command line does.

Names are loaded on first use (PEP 562), so ``import vivjax`` and ``vivjax --help`` do not
import JAX until a name that needs it is used. The physics needs float64: turn it on with
``jax.config.update("jax_enable_x64", True)`` before building a model.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vivjax._lazy import lazy_names
from vivjax._version import __version__

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    # configs and models
    "Config": "vivjax._io.config",
    "ConfigError": "vivjax._io.config",
    "load_config": "vivjax._io.config",
    "parse_config": "vivjax._io.config",
    "default_config_path": "vivjax._io.config",
    "dict_to_toml": "vivjax._io.config",
    "build_model": "vivjax._io.build",
    "initial_positions": "vivjax._io.build",
    "SimulationSettings": "vivjax._io.build",
    "Model": "vivjax._model",
    "Section": "vivjax._model",
    "InternalFluid": "vivjax._model",
    "Boundary": "vivjax._model",
    "Seabed": "vivjax._model",
    "Environment": "vivjax._model",
    "Hydrodynamics": "vivjax._model",
    "StructuralDamping": "vivjax._model",
    "check_switches": "vivjax._model",
    "with_switches": "vivjax._model",
    # solvers
    "solve_statics": "vivjax._solvers.statics",
    "StaticSolution": "vivjax._solvers.statics",
    "StaticsError": "vivjax._solvers.statics",
    "run_statics": "vivjax._pipeline",
    "StaticsOutcome": "vivjax._pipeline",
    "solve_modes": "vivjax._solvers.modes",
    "Modes": "vivjax._solvers.modes",
    "with_structural_damping": "vivjax._solvers.modes",
    "with_lift_modes": "vivjax._solvers.modes",
    "rayleigh_coefficients": "vivjax._physics.damping",
    "simulate": "vivjax._solvers.simulate",
    "solve_dynamics": "vivjax._solvers.simulate",
    "initial_state": "vivjax._solvers.simulate",
    "Trajectory": "vivjax._solvers.simulate",
    "SimulationError": "vivjax._solvers.simulate",
    "integrate_fixed_step": "vivjax._solvers.fixed_step",
    "VelocityVerlet": "vivjax._solvers.verlet",
    "stable_time_step": "vivjax._solvers.verlet",
    "IMEXNewmark": "vivjax._solvers.imex",
    # equations of motion
    "State": "vivjax._physics.dynamics",
    "mechanical_energy": "vivjax._physics.dynamics",
    # results of states
    "static_results": "vivjax.post._quantities",
    "dynamic_results": "vivjax.post._quantities",
    "batched_dynamic_results": "vivjax.post._quantities",
    "read_result": "vivjax._io.results",
    "RunResult": "vivjax._io.results",
    "read_post": "vivjax.post._post_file",
    "PostResult": "vivjax.post._post_file",
    "read_sweep": "vivjax.sweep._output",
    "SweepResult": "vivjax.sweep._output",
    # coefficient tables
    "AbstractCoefficient": "vivjax._physics.coefficients",
    "ConstantCoefficient": "vivjax._physics.coefficients",
    "CoefficientTable": "vivjax._physics.coefficients",
    "ZonedCoefficient": "vivjax._physics.coefficients",
    "COEFFICIENT_KEYS": "vivjax._physics.coefficients",
    "AXIS_NAMES": "vivjax._physics.coefficients",
    "aspect_ratio_factor": "vivjax._physics.coefficients",
    "builtin_table": "vivjax._physics.builtin_tables",
    "builtin_table_names": "vivjax._physics.builtin_tables",
    "excitation_table": "vivjax._physics.builtin_tables",
    "load_table": "vivjax._io.tables",
    "save_tables": "vivjax._io.tables",
    "save_table_csv": "vivjax._io.tables",
    "resolve_coefficient": "vivjax._io.tables",
    # environment
    "AbstractCurrent": "vivjax._physics.current",
    "NoCurrent": "vivjax._physics.current",
    "DepthProfileCurrent": "vivjax._physics.current",
    "FieldCurrent": "vivjax._physics.current",
    "AbstractWaves": "vivjax._physics.waves",
    "NoWaves": "vivjax._physics.waves",
    "AiryWaves": "vivjax._physics.waves",
    "Stokes2Waves": "vivjax._physics.waves",
    "wavenumber": "vivjax._physics.waves",
    "IrregularWaves": "vivjax._physics.irregular_waves",
    "make_irregular_waves": "vivjax._physics.irregular_waves",
    "jonswap_spectrum": "vivjax._physics.irregular_waves",
    "pierson_moskowitz_spectrum": "vivjax._physics.irregular_waves",
    "AbstractMotion": "vivjax._physics.motion",
    "NoMotion": "vivjax._physics.motion",
    "HarmonicMotion": "vivjax._physics.motion",
    "TableMotion": "vivjax._physics.motion",
    "VesselMotion": "vivjax._physics.vessel",
    "VesselRAOs": "vivjax._physics.vessel",
    "load_raos": "vivjax._physics.vessel",
    # lift models
    "AbstractLiftModel": "vivjax._physics.lift",
    "NoLift": "vivjax._physics.lift",
    "StrouhalLift": "vivjax._physics.lift",
    "WakeOscillatorLift": "vivjax._physics.lift",
    "SynchronisationLift": "vivjax._physics.lift",
    "ResponseLift": "vivjax._physics.lift",
    "ModalResponseLift": "vivjax._physics.lift",
    "RecordLift": "vivjax._physics.lift",
    "initial_phases": "vivjax._physics.lift",
    # post-processing (the whole of it: vivjax.post)
    "post_process": "vivjax.post._command",
    "plot_result": "vivjax.post._plots",
    "SNCurve": "vivjax.post._fatigue",
    "sn_curve": "vivjax.post._fatigue",
    "rainflow_cycles": "vivjax.post._fatigue",
    "miner_damage": "vivjax.post._fatigue",
    "history_damage": "vivjax.post._fatigue",
    "fatigue_life": "vivjax.post._fatigue",
    "combined_life": "vivjax.post._fatigue",
    "spectral_damage": "vivjax.post._spectral",
    "load_fatigue_config": "vivjax.post._fatigue_config",
    "FatigueConfig": "vivjax.post._fatigue_config",
    # frequency-domain VIV prediction
    "predict_viv": "vivjax.viv._predict",
    "VIVPrediction": "vivjax.viv._predict",
    "predict_viv_profiles": "vivjax.viv._profiles",
    "VIVProfiles": "vivjax.viv._profiles",
    # errors
    "VivjaxError": "vivjax._errors",
    "UserError": "vivjax._errors",
    "RunError": "vivjax._errors",
}

__all__ = ["__version__", *_PUBLIC]


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from vivjax._io.build import SimulationSettings, build_model, initial_positions  # noqa: F401
    from vivjax._io.config import (  # noqa: F401
        Config,
        ConfigError,
        default_config_path,
        load_config,
        parse_config,
    )
    from vivjax._io.tables import (  # noqa: F401
        load_table,
        resolve_coefficient,
        save_table_csv,
        save_tables,
    )
    from vivjax._model import Model  # noqa: F401
    from vivjax._physics.coefficients import CoefficientTable, ConstantCoefficient  # noqa: F401
    from vivjax._pipeline import StaticsOutcome, run_statics  # noqa: F401
    from vivjax._solvers.modes import solve_modes  # noqa: F401
    from vivjax._solvers.simulate import simulate  # noqa: F401
    from vivjax._solvers.statics import solve_statics  # noqa: F401
