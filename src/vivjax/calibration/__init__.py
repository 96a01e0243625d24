"""Calibration of vivjax models against towing-tank measurements.

Modules, each importing only those before it (no cycles, no imports inside functions):

- :mod:`~vivjax.calibration._parameters`: the free coefficient entries and their transforms;
- :mod:`~vivjax.calibration._setups`: towing-tank set-ups as models, sensor observations
  (records: :mod:`vivjax._io.records`, CSV import :mod:`vivjax._io.record_csv`),
  re-exporting its parts: what both set-ups share (:mod:`~vivjax.calibration._setups_shared`),
  the rigid-cylinder set-up and its sensors (:mod:`~vivjax.calibration._setups_rigid`,
  :mod:`~vivjax.calibration._setups_rigid_sensors`), the flexible-riser set-up and its
  sensors (:mod:`~vivjax.calibration._setups_flexible`,
  :mod:`~vivjax.calibration._setups_flexible_sensors`);
- :mod:`~vivjax.calibration._modal`: modal analysis of flexible-riser responses;
- :mod:`~vivjax.calibration._samples`: the measured samples a loss uses (window, thinning,
  padding);
- :mod:`~vivjax.calibration._solves`: the solve settings and the solves of one run;
- :mod:`~vivjax.calibration._rigid_residuals` and
  :mod:`~vivjax.calibration._flexible_residuals`: the residual vectors of rigid-cylinder and
  flexible-riser runs;
- :mod:`~vivjax.calibration._losses`: batches of runs and their residuals (re-exporting the
  residuals, solves and samples);
- :mod:`~vivjax.calibration._config_schema` and :mod:`~vivjax.calibration._config_rules`:
  the calibration config's schema, and the rules between its keys with the validation;
- :mod:`~vivjax.calibration._config`: the calibration config (the
  :class:`CalibrationConfig` type, loading, its fingerprint), re-exporting both;
- :mod:`~vivjax.calibration._problem`: records to batches, the loss and its gradient;
- :mod:`~vivjax.calibration._groups`: the runs of a fit in chunks and groups, per-run
  losses, gradients, residuals and Jacobians;
- :mod:`~vivjax.calibration._distributed`: the groups as Dask tasks;
- :mod:`~vivjax.calibration._optimise`: the optax fit and its checkpoints;
- :mod:`~vivjax.calibration._covariance`: the Gauss-Newton covariance and identification;
- :mod:`~vivjax.calibration._noise`: residuals against the measurement noise;
- :mod:`~vivjax.calibration._bootstrap`: error bars from refits over resampled runs;
- :mod:`~vivjax.calibration._output`: fitted tables, simulated observations, plots;
- :mod:`~vivjax.calibration._synth`: synthetic records (the synth config), re-exporting its
  parts: the schema (:mod:`~vivjax.calibration._synth_schema`), the rules between keys and
  the loader (:mod:`~vivjax.calibration._synth_config`), the noise
  (:mod:`~vivjax.calibration._synth_noise`) and the simulated runs of each record kind
  (:mod:`~vivjax.calibration._synth_runs`);
- :mod:`~vivjax.calibration._prediction`: predictions from fitted tables (the free
  response curve of a spring-mounted cylinder);
- :mod:`~vivjax.calibration._commands`: ``vivjax calibrate`` and ``vivjax synth`` as
  functions (``calibrate_command``, ``calibrate_main``, ``synth_command``,
  ``synth_main``); the command line itself is :mod:`vivjax._cli`.

The public names below are loaded on first use (PEP 562), so importing this package or
one of its modules imports only what that needs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vivjax._lazy import lazy_names

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    # what ``vivjax calibrate`` does
    "calibrate_main": "vivjax.calibration._commands",
    "synth_main": "vivjax.calibration._commands",
    # config, problem, fit, output
    "CalibrationConfig": "vivjax.calibration._config",
    "CalibrationConfigError": "vivjax.calibration._config",
    "load_calibration_config": "vivjax.calibration._config",
    "parse_calibration_config": "vivjax.calibration._config",
    "CalibrationProblem": "vivjax.calibration._problem",
    "build_problem": "vivjax.calibration._problem",
    "loss_and_grad": "vivjax.calibration._problem",
    "residual_vector": "vivjax.calibration._problem",
    "solve_failures": "vivjax.calibration._problem",
    "total_loss": "vivjax.calibration._problem",
    "FitInterrupted": "vivjax.calibration._optimise",
    "FitResult": "vivjax.calibration._optimise",
    "fit": "vivjax.calibration._optimise",
    "gauss_newton_covariance": "vivjax.calibration._covariance",
    "gauss_newton_uncertainty": "vivjax.calibration._covariance",
    "fit_uncertainty": "vivjax.calibration._covariance",
    "Uncertainty": "vivjax.calibration._covariance",
    "Bootstrap": "vivjax.calibration._bootstrap",
    "bootstrap_uncertainty": "vivjax.calibration._bootstrap",
    "NoiseCheck": "vivjax.calibration._noise",
    "estimate_noise_std": "vivjax.calibration._noise",
    "noise_check": "vivjax.calibration._noise",
    "fitted_tables": "vivjax.calibration._output",
    "plot_fit": "vivjax.calibration._output",
    "simulated_observations": "vivjax.calibration._output",
    "write_fit": "vivjax.calibration._output",
    # losses
    "FLEXIBLE_TERMS": "vivjax.calibration._losses",
    "STATISTICS": "vivjax.calibration._losses",
    "TERMS": "vivjax.calibration._losses",
    "FlexibleRunData": "vivjax.calibration._losses",
    "RunBatch": "vivjax.calibration._losses",
    "RunData": "vivjax.calibration._losses",
    "SolveSettings": "vivjax.calibration._losses",
    "batch_residuals": "vivjax.calibration._losses",
    "flexible_run_residuals": "vivjax.calibration._losses",
    "make_flexible_run_data": "vivjax.calibration._losses",
    "make_run_data": "vivjax.calibration._losses",
    "run_residuals": "vivjax.calibration._losses",
    "simulate_observations": "vivjax.calibration._losses",
    # parameters
    "LIFT_CONSTANT_KEYS": "vivjax.calibration._parameters",
    "LIFT_TABLE_KEYS": "vivjax.calibration._parameters",
    "EXCITATION_CURVE_KEYS": "vivjax.calibration._parameters",
    "Parameters": "vivjax.calibration._parameters",
    "ParameterSpec": "vivjax.calibration._parameters",
    # records
    "ModelInfo": "vivjax._io.records",
    "Record": "vivjax._io.records",
    "RecordError": "vivjax._io.records",
    "Run": "vivjax._io.records",
    "read_record": "vivjax._io.records",
    "validate_record": "vivjax._io.records",
    "write_record": "vivjax._io.records",
    "convert_csv_to_record": "vivjax._io.record_csv",
    "record_from_csv": "vivjax._io.record_csv",
    # set-ups
    "CHANNELS": "vivjax.calibration._setups",
    "FLEXIBLE_CHANNELS": "vivjax.calibration._setups",
    "SetupError": "vivjax.calibration._setups",
    "fit_harmonic": "vivjax.calibration._setups",
    "flexible_riser_model": "vivjax.calibration._setups",
    "hydrodynamic_force": "vivjax.calibration._setups",
    "observe": "vivjax.calibration._setups",
    "observe_flexible": "vivjax.calibration._setups",
    "GaugeOperator": "vivjax.calibration._setups",
    "gauge_operator": "vivjax.calibration._setups",
    "bending_strain": "vivjax.calibration._setups",
    "rigid_cylinder_model": "vivjax.calibration._setups",
    # predictions from tables
    "FreeResponseCurve": "vivjax.calibration._prediction",
    "free_response_curve": "vivjax.calibration._prediction",
    "lock_in_range": "vivjax.calibration._prediction",
    "StrainPrediction": "vivjax.calibration._prediction",
    "flexible_strain_prediction": "vivjax.calibration._prediction",
    # synthetic records
    "synthesize_record": "vivjax.calibration._synth",
    "load_synth_config": "vivjax.calibration._synth",
    "write_synthetic_record": "vivjax.calibration._synth",
}

__all__ = list(_PUBLIC)


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from vivjax._io.record_csv import convert_csv_to_record, record_from_csv  # noqa: F401
    from vivjax._io.records import Record, RecordError, read_record, write_record  # noqa: F401
    from vivjax.calibration._config import (  # noqa: F401
        CalibrationConfig,
        CalibrationConfigError,
        load_calibration_config,
        parse_calibration_config,
    )
    from vivjax.calibration._covariance import (  # noqa: F401
        Uncertainty,
        fit_uncertainty,
        gauss_newton_covariance,
        gauss_newton_uncertainty,
    )
    from vivjax.calibration._optimise import FitInterrupted, FitResult, fit  # noqa: F401
    from vivjax.calibration._output import plot_fit, write_fit  # noqa: F401
    from vivjax.calibration._problem import (  # noqa: F401
        CalibrationProblem,
        build_problem,
        loss_and_grad,
        total_loss,
    )
    from vivjax.calibration._synth import synthesize_record, write_synthetic_record  # noqa: F401
