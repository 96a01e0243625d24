"""Calibration of vivjax models against towing-tank measurements.

Modules, each importing only those before it (no cycles, no imports inside functions):

- :mod:`~vivjax.calibration.parameters`: the free coefficient entries and their transforms;
- :mod:`~vivjax.calibration.setups`: towing-tank set-ups as models, sensor observations
  (records: :mod:`vivjax.io.records`, CSV import :mod:`vivjax.io.record_csv`);
- :mod:`~vivjax.calibration.modal`: modal analysis of flexible-riser responses;
- :mod:`~vivjax.calibration.losses`: residual vectors of runs and batches of runs;
- :mod:`~vivjax.calibration.config`: the calibration config (schema, rules, loading);
- :mod:`~vivjax.calibration.problem`: records to batches, the loss and its gradient;
- :mod:`~vivjax.calibration.optimise`: the optax fit and its checkpoints;
- :mod:`~vivjax.calibration.covariance`: the Gauss-Newton covariance and identification;
- :mod:`~vivjax.calibration.noise`: residuals against the measurement noise;
- :mod:`~vivjax.calibration.bootstrap`: error bars from refits over resampled runs;
- :mod:`~vivjax.calibration.output`: fitted tables, simulated observations, plots;
- :mod:`~vivjax.calibration.synth`: synthetic records (the synth config);
- :mod:`~vivjax.calibration.prediction`: predictions from fitted tables (the free
  response curve of a spring-mounted cylinder);
- :mod:`~vivjax.calibration.commands`: ``vivjax calibrate`` and ``vivjax synth``.

The public names below are loaded on first use (PEP 562), so importing this package or
one of its modules imports only what that needs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vivjax._lazy import lazy_names

#: public name -> module that defines it
_PUBLIC: dict[str, str] = {
    # config, problem, fit, output
    "CalibrationConfig": "vivjax.calibration.config",
    "CalibrationConfigError": "vivjax.calibration.config",
    "load_calibration_config": "vivjax.calibration.config",
    "parse_calibration_config": "vivjax.calibration.config",
    "validate_calibration_config": "vivjax.calibration.config",
    "CalibrationProblem": "vivjax.calibration.problem",
    "build_problem": "vivjax.calibration.problem",
    "loss_and_grad": "vivjax.calibration.problem",
    "residual_vector": "vivjax.calibration.problem",
    "solve_failures": "vivjax.calibration.problem",
    "total_loss": "vivjax.calibration.problem",
    "FitInterrupted": "vivjax.calibration.optimise",
    "FitResult": "vivjax.calibration.optimise",
    "fit": "vivjax.calibration.optimise",
    "gauss_newton_covariance": "vivjax.calibration.covariance",
    "gauss_newton_uncertainty": "vivjax.calibration.covariance",
    "fit_uncertainty": "vivjax.calibration.covariance",
    "Uncertainty": "vivjax.calibration.covariance",
    "Bootstrap": "vivjax.calibration.bootstrap",
    "bootstrap_uncertainty": "vivjax.calibration.bootstrap",
    "NoiseCheck": "vivjax.calibration.noise",
    "estimate_noise_std": "vivjax.calibration.noise",
    "noise_check": "vivjax.calibration.noise",
    "fitted_tables": "vivjax.calibration.output",
    "plot_fit": "vivjax.calibration.output",
    "plots_folder": "vivjax.calibration.output",
    "simulated_observations": "vivjax.calibration.output",
    "write_fit": "vivjax.calibration.output",
    # losses
    "FLEXIBLE_TERMS": "vivjax.calibration.losses",
    "STATISTICS": "vivjax.calibration.losses",
    "TERMS": "vivjax.calibration.losses",
    "FlexibleRunData": "vivjax.calibration.losses",
    "RunBatch": "vivjax.calibration.losses",
    "RunData": "vivjax.calibration.losses",
    "SolveSettings": "vivjax.calibration.losses",
    "batch_residuals": "vivjax.calibration.losses",
    "flexible_run_residuals": "vivjax.calibration.losses",
    "make_flexible_run_data": "vivjax.calibration.losses",
    "make_run_data": "vivjax.calibration.losses",
    "run_residuals": "vivjax.calibration.losses",
    "simulate_observations": "vivjax.calibration.losses",
    # parameters
    "LIFT_CONSTANT_KEYS": "vivjax.calibration.parameters",
    "LIFT_TABLE_KEYS": "vivjax.calibration.parameters",
    "EXCITATION_CURVE_KEYS": "vivjax.calibration.parameters",
    "Parameters": "vivjax.calibration.parameters",
    "ParameterSpec": "vivjax.calibration.parameters",
    # records
    "ModelInfo": "vivjax.io.records",
    "Record": "vivjax.io.records",
    "RecordError": "vivjax.io.records",
    "Run": "vivjax.io.records",
    "read_record": "vivjax.io.records",
    "validate_record": "vivjax.io.records",
    "write_record": "vivjax.io.records",
    "convert_csv_to_record": "vivjax.io.record_csv",
    "record_from_csv": "vivjax.io.record_csv",
    # set-ups
    "CHANNELS": "vivjax.calibration.setups",
    "FLEXIBLE_CHANNELS": "vivjax.calibration.setups",
    "SetupError": "vivjax.calibration.setups",
    "fit_harmonic": "vivjax.calibration.setups",
    "flexible_riser_model": "vivjax.calibration.setups",
    "hydrodynamic_force": "vivjax.calibration.setups",
    "observe": "vivjax.calibration.setups",
    "observe_flexible": "vivjax.calibration.setups",
    "GaugeOperator": "vivjax.calibration.setups",
    "gauge_operator": "vivjax.calibration.setups",
    "bending_strain": "vivjax.calibration.setups",
    "rigid_cylinder_model": "vivjax.calibration.setups",
    # predictions from tables
    "FreeResponseCurve": "vivjax.calibration.prediction",
    "free_response_curve": "vivjax.calibration.prediction",
    "lock_in_range": "vivjax.calibration.prediction",
    "StrainPrediction": "vivjax.calibration.prediction",
    "flexible_strain_prediction": "vivjax.calibration.prediction",
    # synthetic records
    "synthesize_record": "vivjax.calibration.synth",
    "write_synthetic_record": "vivjax.calibration.synth",
}

__all__ = list(_PUBLIC)


__getattr__, __dir__ = lazy_names(__name__, _PUBLIC)


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from vivjax.calibration.config import (  # noqa: F401
        CalibrationConfig,
        CalibrationConfigError,
        load_calibration_config,
        parse_calibration_config,
    )
    from vivjax.calibration.covariance import (  # noqa: F401
        Uncertainty,
        fit_uncertainty,
        gauss_newton_covariance,
        gauss_newton_uncertainty,
    )
    from vivjax.calibration.optimise import FitInterrupted, FitResult, fit  # noqa: F401
    from vivjax.calibration.output import plot_fit, write_fit  # noqa: F401
    from vivjax.calibration.problem import (  # noqa: F401
        CalibrationProblem,
        build_problem,
        loss_and_grad,
        total_loss,
    )
    from vivjax.calibration.synth import synthesize_record, write_synthetic_record  # noqa: F401
    from vivjax.io.record_csv import convert_csv_to_record, record_from_csv  # noqa: F401
    from vivjax.io.records import Record, RecordError, read_record, write_record  # noqa: F401
