"""The calibration problem: records read and modelled, runs batched, the loss as a function.

:func:`build_problem` reads and validates every record first (all problems of all records
are reported together and nothing starts when there is one), models each run
(:mod:`vivjax.calibration._setups`) and groups the runs of each record into one
:class:`~vivjax.calibration._losses.RunBatch`. The loss is the sum over runs of the squared
normalised residuals (:mod:`vivjax.calibration._losses`) plus an optional smoothness
penalty: :func:`residual_vector`, :func:`theta_residuals` (the penalty as residuals too),
:func:`total_loss`, :func:`loss_and_grad`.

The step budget of each batch's solves is ``calibration.simulation.max_steps`` or, by
default, :func:`vivjax._solvers.simulate.default_max_steps` of each run's model and
simulated span (the largest of the batch). :func:`solve_failures` names the runs whose
solves ran out of it or failed otherwise.

Compiled functions are kept in one cache (:func:`compiled`) shared by problems that differ
only in their data, so jit reuses the compiled code when the shapes match too.

Imports :mod:`vivjax._io.records`, :mod:`vivjax._solvers.simulate` and, of the calibration
package, parameters, setups, modal, losses and config.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from vivjax._io.records import Record, read_record, validate_record
from vivjax._model import Hydrodynamics
from vivjax._precision import require_x64
from vivjax._solvers.simulate import default_max_steps
from vivjax.calibration._config import CalibrationConfig, CalibrationConfigError
from vivjax.calibration._losses import (
    FLEXIBLE_TERMS,
    RunBatch,
    SolveSettings,
    batch_residuals,
    batch_solve_status,
    make_flexible_run_data,
    make_run_data,
    stack,
)
from vivjax.calibration._modal import (
    dominant_mode,
    modal_projector,
    model_mode_shapes,
    sine_mode_shapes,
)
from vivjax.calibration._parameters import Parameters
from vivjax.calibration._setups import (
    SetupError,
    flexible_riser_model,
    gauge_operator,
    interpolation_matrix,
    rigid_cylinder_model,
)

__all__ = [
    "CalibrationProblem",
    "build_problem",
    "compiled",
    "loss_and_grad",
    "parameters_key",
    "residual_vector",
    "run_window",
    "solve_failures",
    "theta_residuals",
    "total_loss",
    "with_adjoint",
]

FLEXIBLE_SEGMENTS = 12  # default segments of a flexible-riser set-up


@dataclass
class CalibrationProblem:
    """Everything a fit needs: parameters, the batches of runs, the base hydrodynamics.

    Per batch: ``run_names``, ``notes`` (what the set-up derived per run) and
    ``batch_records`` (the record file); ``n_residuals`` counts the residual entries that
    carry data (for the covariance).
    """

    config: CalibrationConfig
    parameters: Parameters
    batches: tuple[RunBatch, ...]
    base_hydrodynamics: Hydrodynamics
    records: tuple[Record, ...]
    notes: tuple[tuple[dict, ...], ...]
    n_residuals: int
    run_names: tuple[tuple[str, ...], ...] = ()
    batch_records: tuple[Path, ...] = ()


def _max_steps(config: CalibrationConfig, models, datas) -> int:
    """The configured step budget, or the largest default of the runs' models and spans."""
    if config.max_steps is not None:
        return config.max_steps
    return max(
        default_max_steps(m, float(d.ts[-1] - d.t0)) for m, d in zip(models, datas, strict=True)
    )


def run_window(config: CalibrationConfig, run) -> tuple[tuple[float, float] | None, str]:
    """The window ``[t_start, t_end]`` (record time, s) of ``run`` and where it comes from,
    first found of: ``[calibration.data.run_windows]`` of the run's name, the run's own
    ``window`` attribute in the record, ``[calibration.data] window``; None (every sample)
    when none is given."""
    if run.name in config.run_windows:
        return config.run_windows[run.name], f"calibration.data.run_windows.{run.name}"
    if run.window is not None:
        return run.window, f"the window attribute of run {run.name!r} in the record"
    return config.window, "calibration.data.window"


def _sample_options(config: CalibrationConfig, run) -> dict:
    """The keyword arguments of :func:`~vivjax.calibration._losses.make_run_data` and
    :func:`~vivjax.calibration._losses.make_flexible_run_data` that ``[calibration.data]``
    sets for ``run``: its window (and where it comes from), ``max_samples``, ``warmup``."""
    window, window_key = run_window(config, run)
    return dict(
        window=window,
        window_key=window_key,
        max_samples=config.max_samples,
        warmup=config.warmup,
    )


def _solve_settings(
    config: CalibrationConfig, models, datas, kinematic: bool = False
) -> SolveSettings:
    """The solve settings of a batch from ``[calibration.simulation]``: the step budget of
    :func:`_max_steps`; the warm-up solved apart and outside the gradient when
    ``stop_gradient_warmup`` is set and there is a warm-up (free vibration: the warm-up to
    the limit cycle outside the gradient)."""
    return SolveSettings(
        solver=config.solver,
        rtol=config.rtol,
        atol=config.atol,
        max_steps=_max_steps(config, models, datas),
        kinematic=kinematic,
        detach_warmup=config.stop_gradient_warmup and config.warmup > 0,
    )


def build_problem(config: CalibrationConfig) -> CalibrationProblem:
    """Read and validate every record, model the selected runs, batch them per record.

    **Raises:** :class:`~vivjax.calibration._config.CalibrationConfigError` listing every
    problem of every record (from :func:`~vivjax._io.records.validate_record`) and of the run
    selection; nothing is simulated when there is one.
    """
    require_x64()
    problems = []
    for path in config.records:
        if not path.is_file():
            problems.append(f"{path}: record file does not exist")
            continue
        problems += [f"{path}: {p}" for p in validate_record(path)]
    if problems:
        raise CalibrationConfigError(problems, "the records")
    records = tuple(read_record(p) for p in config.records)
    wanted = set(config.runs)
    found = {r.name for rec in records for r in rec.runs}
    for name in sorted(wanted - found):
        problems.append(f"calibration.runs: no run {name!r} in any record")
    for name in sorted(set(config.run_windows) - (wanted or found)):
        problems.append(
            f"calibration.data.run_windows.{name}: no run {name!r} "
            + ("among calibration.runs" if wanted else "in any record")
        )
    for path, rec in zip(config.records, records, strict=True):
        if rec.kind == "rigid_cylinder" and config.segments not in (None, 1):
            problems.append(
                f"calibration.model.segments = {config.segments}: the rigid-cylinder "
                f"set-up of {path} uses one segment"
            )
    if problems:
        raise CalibrationConfigError(problems, "the records")

    parameters = Parameters(list(config.parameters))
    batches, notes, names, paths, n_res = [], [], [], [], 0
    base_hydro = None
    weights = {t: config.weights.get(t, 0.0) for t in config.terms}
    for path, rec in zip(config.records, records, strict=True):
        runs = [r for r in rec.runs if not wanted or r.name in wanted]
        if not runs:
            continue
        try:
            if rec.kind == "flexible_riser":
                batch, run_notes, count = _flexible_batch(config, rec, runs, weights)
            else:
                batch, run_notes, count = _rigid_batch(config, rec, runs, weights)
        except (SetupError, ValueError) as err:
            problems.append(f"{path}: {err}")
            continue
        if base_hydro is None:
            base_hydro = jax.tree.map(lambda x: x[0], batch.models.hydrodynamics)
        n_res += count
        batches.append(batch)
        names.append(tuple(r.name for r in runs))
        notes.append(tuple(run_notes))
        paths.append(path)
    if problems:
        raise CalibrationConfigError(problems, "the records")
    if not batches:
        raise CalibrationConfigError(["calibration.runs: no runs selected"], "the records")
    assert base_hydro is not None  # set with the first batch
    return CalibrationProblem(
        config,
        parameters,
        tuple(batches),
        base_hydro,
        records,
        tuple(notes),
        n_res,
        tuple(names),
        tuple(paths),
    )


def _rigid_batch(config: CalibrationConfig, record: Record, runs, weights):
    """The batch of a rigid-cylinder record, its notes and its count of data residuals."""
    models, run_notes = rigid_cylinder_model(
        record, runs, config.hydrodynamics, motion=config.motion, base_dir=config.base_dir
    )

    def data(run, nt=None):
        return make_run_data(
            run, **_sample_options(config, run), nt=nt, weights=weights, channels=config.channels
        )

    nt = max(int(data(r).ts.shape[0]) for r in runs)
    datas = [data(r, nt) for r in runs]
    count = 0
    for d in datas:
        w = np.asarray(d.weights)
        count += int(np.sum(np.asarray(d.mask)) * np.sum(np.asarray(d.present))) * (w[0] > 0)
        count += int(np.sum(w[1:] > 0))
    fixed_all = all(bool(np.all(np.asarray(m.boundary.fixed))) for m in models)
    no_states = models[0].lift_model.n_states == 0
    kinematic = config.kinematic == "auto" and fixed_all and no_states
    settings = _solve_settings(config, models, datas, kinematic)
    return (RunBatch(models=stack(models), data=stack(datas), settings=settings), run_notes, count)


def sensor_names(n_sensors: int, n_gauges: int, n_targets: int = 0) -> tuple[list[str], ...]:
    """Names of a flexible record's sensors: ``a1 .. an`` the accelerometers in the order
    of ``sensor_arc_length``, ``g1 .. gm`` the strain gauges in the order of
    ``gauge_arc_length``, ``t1 .. tk`` the tracking targets in the order of
    ``tracking_arc_length``."""
    return tuple(
        [f"{p}{i + 1}" for i in range(n)]
        for p, n in (("a", n_sensors), ("g", n_gauges), ("t", n_targets))
    )


def sensor_switches(
    config: CalibrationConfig, record: Record, n_sensors: int, n_gauges: int, n_targets: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(sensor_on (n_sensors,), gauge_on (n_gauges,), target_on (n_targets,))``: 0 for
    a sensor that ``calibration.data.exclude_sensors`` leaves out, 1 otherwise. Raises
    ``ValueError`` (one line) for a name the record does not have."""
    acc, gauge, target = sensor_names(n_sensors, n_gauges, n_targets)
    unknown = [name for name in config.exclude_sensors if name not in acc + gauge + target]
    if unknown:
        have = f"a1 .. a{n_sensors}" + (f", g1 .. g{n_gauges}" if n_gauges else "")
        have += f", t1 .. t{n_targets}" if n_targets else ""
        raise ValueError(
            f"calibration.data.exclude_sensors = {list(config.exclude_sensors)!r}: "
            f"{unknown[0]!r} is not a sensor of the record ({have})"
        )
    sensor_on = np.array([name not in config.exclude_sensors for name in acc], dtype=float)
    gauge_on = np.array([name not in config.exclude_sensors for name in gauge], dtype=float)
    target_on = np.array([name not in config.exclude_sensors for name in target], dtype=float)
    if not sensor_on.any():
        raise ValueError(
            f"calibration.data.exclude_sensors = {list(config.exclude_sensors)!r}: "
            "leaves no accelerometer; keep at least one"
        )
    return sensor_on, gauge_on, target_on


def _flexible_batch(config: CalibrationConfig, record: Record, runs, weights):
    """The batch of a flexible-riser record: models, sensor interpolation, mode shapes."""
    if not any(t in FLEXIBLE_TERMS for t in config.terms):
        raise ValueError(
            f"calibration.loss.terms = {list(config.terms)}: none applies to a "
            f"flexible riser; use some of {list(FLEXIBLE_TERMS)}"
        )
    segments = config.segments or FLEXIBLE_SEGMENTS
    models, run_notes = flexible_riser_model(
        record,
        runs,
        config.hydrodynamics,
        segments=segments,
        orientation=config.orientation,
        base_dir=config.base_dir,
    )
    sensors = np.asarray(record.model.sensor_arc_length)
    sensor_weights = interpolation_matrix(np.asarray(models[0].arc_length), sensors)
    info = record.model
    gauges, n_gauges = None, 0
    if info.gauge_arc_length is not None:
        gauges = gauge_operator(
            models[0], info.gauge_arc_length, info.gauge_angle, info.gauge_radii()
        )
        n_gauges = info.gauge_arc_length.size
    target_weights, n_targets = None, 0
    if info.tracking_arc_length is not None:
        target_weights = interpolation_matrix(
            np.asarray(models[0].arc_length), info.tracking_arc_length
        )
        n_targets = info.tracking_arc_length.size
    sensor_on, gauge_on, target_on = sensor_switches(
        config, record, sensors.size, n_gauges, n_targets
    )
    if config.mode_shapes == "sine":
        shapes = sine_mode_shapes(sensors, record.model.length, config.modes)
    else:
        shapes, freqs = model_mode_shapes(models[0], sensors, config.modes)
        for note in run_notes:
            note["mode_frequency"] = freqs
    projector = np.zeros((config.modes, sensors.size))
    projector[:, sensor_on > 0] = modal_projector(shapes[:, sensor_on > 0])

    def data(run, nt=None):
        def make(f_low):
            return make_flexible_run_data(
                run,
                sensor_weights,
                projector,
                **_sample_options(config, run),
                nt=nt,
                weights=weights,
                f_low=f_low,
                gauges=gauges,
                sensor_on=sensor_on,
                gauge_on=gauge_on,
                target_weights=target_weights,
                target_on=target_on,
            )

        cutoff = 0.0
        if config.modal_quantity == "displacement":
            cutoff = config.modal_cutoff if config.modal_cutoff is not None else -1.0
        d = make(max(cutoff, 0.0))
        if cutoff < 0:  # default cut-off: 0.3 times the measured dominant frequency
            d = make(0.3 * float(d.freq_grid[len(d.freq_grid) // 2]))
        return d

    nt = max(int(data(r).ts.shape[0]) for r in runs)
    datas = [data(r, nt) for r in runs]
    sizes = (
        sensors.size,
        1,
        config.modes,
        int(datas[0].psd.shape[0]),
        1,
        max(n_gauges, 1),
        max(n_targets, 1),
        max(n_targets, 1),
    )
    count = sum(int(np.dot(np.asarray(d.weights) > 0, sizes)) for d in datas)
    for note, d in zip(run_notes, datas, strict=True):
        note["modal_amplitude"] = np.asarray(d.modal)
        note["dominant_mode"] = dominant_mode(d.modal)
    settings = _solve_settings(config, models, datas)
    return (RunBatch(models=stack(models), data=stack(datas), settings=settings), run_notes, count)


def with_adjoint(batches, adjoint: str) -> tuple[RunBatch, ...]:
    """The batches with their solves differentiated by ``adjoint`` ("checkpoint" for
    gradients, "forward" for Jacobians)."""
    return tuple(
        dataclasses.replace(b, settings=dataclasses.replace(b.settings, adjoint=adjoint))
        for b in batches
    )


def residual_vector(
    parameters: Parameters, values: dict, base_hydrodynamics, batches
) -> Float[Array, " residuals"]:
    """All residuals of all runs as one flat vector (the loss is its sum of squares)."""
    hydro = parameters.hydrodynamics(base_hydrodynamics, values)
    lift = parameters.lift_fields(values)
    return jnp.concatenate([batch_residuals(hydro, b, lift).reshape(-1) for b in batches])


def theta_residuals(
    theta, problem_arrays, parameters: Parameters, smoothness: float
) -> Float[Array, " residuals"]:
    """The residuals whose sum of squares is :func:`total_loss` at ``theta``: those of all
    runs, then ``sqrt(smoothness)`` times the tables' changes of slope."""
    base_hydro, batches = problem_arrays
    values = parameters.values(theta)
    r = residual_vector(parameters, values, base_hydro, batches)
    if smoothness > 0:
        rough = parameters.smoothness_residuals(values)
        r = jnp.concatenate([r, jnp.sqrt(smoothness) * rough.astype(r.dtype)])
    return r


def total_loss(
    theta, problem_arrays, parameters: Parameters, smoothness: float
) -> Float[Array, ""]:
    """Loss at the unconstrained parameters ``theta``: sum of squared residuals over all
    runs plus ``smoothness`` times the table roughness. ``problem_arrays`` is
    ``(base_hydrodynamics, batches)``."""
    base_hydro, batches = problem_arrays
    values = parameters.values(theta)
    r = residual_vector(parameters, values, base_hydro, batches)
    loss = jnp.sum(r**2)
    if smoothness > 0:
        loss = loss + smoothness * parameters.smoothness(values)
    return loss


# Compiled functions shared by problems that differ only in their data (same parameters,
# loss and optimiser): jit then reuses the compiled code when the shapes match too.
_COMPILED: dict = {}


def parameters_key(specs) -> tuple:
    """A hashable key of the parameter specs (:class:`ParameterSpec` s): equal keys, the
    same parameters."""
    return tuple(
        (
            s.key,
            None if s.reynolds is None else tuple(s.reynolds),
            tuple(s.initial),
            tuple(s.free),
            s.transform,
            s.bounds,
            s.axis_key,
        )
        for s in specs
    )


def compiled(problem: CalibrationProblem, what: str, make: Callable[[], object]) -> Any:
    """The function ``make()`` built once per ``what`` and per parameter set, loss and
    optimiser of ``problem`` (a jitted function reused by every such problem)."""
    c = problem.config
    specs = parameters_key(c.parameters)
    key = (what, specs, c.smoothness, c.method, c.learning_rate, c.memory_size)
    if key not in _COMPILED:
        _COMPILED[key] = make()
    return _COMPILED[key]


def loss_and_grad(
    problem: CalibrationProblem,
) -> Callable[[Any], tuple[Float[Array, ""], Float[Array, " theta"]]]:
    """A jitted ``theta -> (loss, gradient)`` of the problem (compiled once, reused)."""
    arrays = (problem.base_hydrodynamics, problem.batches)
    params, smooth = problem.parameters, problem.config.smoothness

    def make():
        @eqx.filter_jit
        def fn(theta, arrays):
            return jax.value_and_grad(total_loss)(theta, arrays, params, smooth)

        return fn

    fn = compiled(problem, "loss_and_grad", make)
    return lambda theta: fn(jnp.asarray(theta), arrays)


def solve_failures(problem: CalibrationProblem, values: dict) -> list[str]:
    """One line per run whose solve ran out of its step budget or failed otherwise at the
    coefficient ``values`` (per key, flat), naming the run, its record and what to change."""
    params = problem.parameters
    hydro = params.hydrodynamics(
        problem.base_hydrodynamics, {k: jnp.asarray(v) for k, v in values.items()}
    )
    lift = params.lift_fields({k: jnp.asarray(v) for k, v in values.items()})
    status = eqx.filter_jit(batch_solve_status)
    lines = []
    for batch, names, path in zip(
        problem.batches, problem.run_names, problem.batch_records, strict=True
    ):
        if batch.settings.kinematic:
            continue
        out_of_steps, failed = (np.asarray(a) for a in status(hydro, batch, lift))
        budget = batch.settings.max_steps
        for name, out, bad in zip(names, out_of_steps, failed, strict=True):
            if out:
                lines.append(
                    f"run {name!r} of {path}: the solver ran out of its step budget "
                    f"({budget} steps); raise calibration.simulation.max_steps (now "
                    f"{problem.config.max_steps or f'the default {budget}'})"
                )
            elif bad:
                lines.append(
                    f"run {name!r} of {path}: the solver stopped (step size or a non-finite "
                    "state); add bounds to the parameters, lower the learning rate or "
                    "change calibration.simulation.solver"
                )
    return lines
