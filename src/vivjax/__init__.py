"""vivjax: a differentiable lumped-mass simulator of long flexible marine risers.

The public API is this namespace and four others: :mod:`vivjax.post` (post-processing),
:mod:`vivjax.viv` (frequency-domain VIV prediction), :mod:`vivjax.sweep` (parameter sweeps)
and :mod:`vivjax.calibration` (fitting tables to records). Each one's ``__all__`` lists its
names (docs/api.md describes them); the modules behind them may move. A name of a module
that is in no ``__all__`` is internal.

Layout of the package (each subpackage's docstring says what it may import):

- :mod:`vivjax.model`: the model as pytrees (section, boundaries, environment, fluid).
- :mod:`vivjax.physics`: the force terms and the flow around the riser (structure,
  hydrodynamics, lift, internal flow, contact, current, waves, prescribed motion, the
  coefficient tables and their interpolation) and the equations of motion.
- :mod:`vivjax.solvers`: time integration (diffrax, Verlet, IMEX, the constant-step loop),
  statics and modes.
- :mod:`vivjax.io`: the config engine, config to model, table files, towing-tank records,
  result files.
- :mod:`vivjax.post`: quantities from states (tensions, stresses), stresses around the
  section, fatigue, envelopes.
- :mod:`vivjax.viv`: frequency-domain VIV prediction (power balance per mode).
- :mod:`vivjax.calibration`: losses, parameters and fits of coefficient tables.
- :mod:`vivjax.pipeline` and :mod:`vivjax.cli`: what the command line does.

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
    "Config": "vivjax.io.config",
    "ConfigError": "vivjax.io.config",
    "load_config": "vivjax.io.config",
    "parse_config": "vivjax.io.config",
    "default_config_path": "vivjax.io.config",
    "dict_to_toml": "vivjax.io.config",
    "build_model": "vivjax.io.build",
    "initial_positions": "vivjax.io.build",
    "SimulationSettings": "vivjax.io.build",
    "Model": "vivjax.model",
    "Section": "vivjax.model",
    "InternalFluid": "vivjax.model",
    "Boundary": "vivjax.model",
    "Seabed": "vivjax.model",
    "Environment": "vivjax.model",
    "Hydrodynamics": "vivjax.model",
    "StructuralDamping": "vivjax.model",
    "check_switches": "vivjax.model",
    "with_switches": "vivjax.model",
    # solvers
    "solve_statics": "vivjax.solvers.statics",
    "StaticSolution": "vivjax.solvers.statics",
    "StaticsError": "vivjax.solvers.statics",
    "run_statics": "vivjax.pipeline",
    "StaticsOutcome": "vivjax.pipeline",
    "solve_modes": "vivjax.solvers.modes",
    "Modes": "vivjax.solvers.modes",
    "with_structural_damping": "vivjax.solvers.modes",
    "with_lift_modes": "vivjax.solvers.modes",
    "rayleigh_coefficients": "vivjax.physics.damping",
    "simulate": "vivjax.solvers.simulate",
    "solve_dynamics": "vivjax.solvers.simulate",
    "initial_state": "vivjax.solvers.simulate",
    "Trajectory": "vivjax.solvers.simulate",
    "SimulationError": "vivjax.solvers.simulate",
    "integrate_fixed_step": "vivjax.solvers.fixed_step",
    "VelocityVerlet": "vivjax.solvers.verlet",
    "stable_time_step": "vivjax.solvers.verlet",
    "IMEXNewmark": "vivjax.solvers.imex",
    # equations of motion
    "State": "vivjax.physics.dynamics",
    "mechanical_energy": "vivjax.physics.dynamics",
    # results of states
    "static_results": "vivjax.post.quantities",
    "dynamic_results": "vivjax.post.quantities",
    "batched_dynamic_results": "vivjax.post.quantities",
    "read_result": "vivjax.io.results",
    "RunResult": "vivjax.io.results",
    "read_post": "vivjax.post.post_file",
    "PostResult": "vivjax.post.post_file",
    "read_sweep": "vivjax.sweep.output",
    "SweepResult": "vivjax.sweep.output",
    # coefficient tables
    "AbstractCoefficient": "vivjax.physics.coefficients",
    "ConstantCoefficient": "vivjax.physics.coefficients",
    "CoefficientTable": "vivjax.physics.coefficients",
    "ZonedCoefficient": "vivjax.physics.coefficients",
    "COEFFICIENT_KEYS": "vivjax.physics.coefficients",
    "AXIS_NAMES": "vivjax.physics.coefficients",
    "aspect_ratio_factor": "vivjax.physics.coefficients",
    "builtin_table": "vivjax.physics.builtin_tables",
    "builtin_table_names": "vivjax.physics.builtin_tables",
    "load_table": "vivjax.io.tables",
    "save_tables": "vivjax.io.tables",
    "save_table_csv": "vivjax.io.tables",
    "resolve_coefficient": "vivjax.io.tables",
    # environment
    "AbstractCurrent": "vivjax.physics.current",
    "NoCurrent": "vivjax.physics.current",
    "DepthProfileCurrent": "vivjax.physics.current",
    "FieldCurrent": "vivjax.physics.current",
    "AbstractWaves": "vivjax.physics.waves",
    "NoWaves": "vivjax.physics.waves",
    "AiryWaves": "vivjax.physics.waves",
    "Stokes2Waves": "vivjax.physics.waves",
    "wavenumber": "vivjax.physics.waves",
    "IrregularWaves": "vivjax.physics.irregular_waves",
    "make_irregular_waves": "vivjax.physics.irregular_waves",
    "jonswap_spectrum": "vivjax.physics.irregular_waves",
    "pierson_moskowitz_spectrum": "vivjax.physics.irregular_waves",
    "AbstractMotion": "vivjax.physics.motion",
    "NoMotion": "vivjax.physics.motion",
    "HarmonicMotion": "vivjax.physics.motion",
    "TableMotion": "vivjax.physics.motion",
    "VesselMotion": "vivjax.physics.vessel",
    "VesselRAOs": "vivjax.physics.vessel",
    "load_raos": "vivjax.physics.vessel",
    # lift models
    "AbstractLiftModel": "vivjax.physics.lift",
    "NoLift": "vivjax.physics.lift",
    "StrouhalLift": "vivjax.physics.lift",
    "WakeOscillatorLift": "vivjax.physics.lift",
    "SynchronisationLift": "vivjax.physics.lift",
    "ResponseLift": "vivjax.physics.lift",
    "ModalResponseLift": "vivjax.physics.lift",
    "RecordLift": "vivjax.physics.lift",
    "initial_phases": "vivjax.physics.lift",
    # post-processing (the whole of it: vivjax.post)
    "post_process": "vivjax.post.command",
    "plot_result": "vivjax.post.plots",
    "SNCurve": "vivjax.post.fatigue",
    "sn_curve": "vivjax.post.fatigue",
    "rainflow_cycles": "vivjax.post.fatigue",
    "miner_damage": "vivjax.post.fatigue",
    "history_damage": "vivjax.post.fatigue",
    "fatigue_life": "vivjax.post.fatigue",
    "combined_life": "vivjax.post.fatigue",
    "spectral_damage": "vivjax.post.spectral",
    "load_fatigue_config": "vivjax.post.fatigue_config",
    "FatigueConfig": "vivjax.post.fatigue_config",
    # frequency-domain VIV prediction
    "predict_viv": "vivjax.viv.predict",
    "VIVPrediction": "vivjax.viv.predict",
    "predict_viv_profiles": "vivjax.viv.profiles",
    "VIVProfiles": "vivjax.viv.profiles",
    # errors
    "VivjaxError": "vivjax.errors",
    "UserError": "vivjax.errors",
    "RunError": "vivjax.errors",
}

__all__ = ["__version__", *_PUBLIC]


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from vivjax.io.build import SimulationSettings, build_model, initial_positions  # noqa: F401
    from vivjax.io.config import (  # noqa: F401
        Config,
        ConfigError,
        default_config_path,
        load_config,
        parse_config,
    )
    from vivjax.io.tables import (  # noqa: F401
        load_table,
        resolve_coefficient,
        save_table_csv,
        save_tables,
    )
    from vivjax.model import Model  # noqa: F401
    from vivjax.physics.coefficients import CoefficientTable, ConstantCoefficient  # noqa: F401
    from vivjax.pipeline import StaticsOutcome, run_statics  # noqa: F401
    from vivjax.solvers.modes import solve_modes  # noqa: F401
    from vivjax.solvers.simulate import simulate  # noqa: F401
    from vivjax.solvers.statics import solve_statics  # noqa: F401
