"""Gradient-based fitting of coefficient tables to towing-tank records (optax).

A calibration config (TOML, ``docs/calibration.md``) names the records and runs, the free
coefficient entries and their transforms, the loss terms and weights, and the optimiser.
:func:`build_problem` reads and validates every record first (all problems of all records
are reported together and nothing starts when there is one), models each run
(:mod:`vivjax.calibration.setups`) and groups the runs of each record into one
:class:`~vivjax.calibration.losses.RunBatch`. The loss is the sum over runs of the squared
normalised residuals (:mod:`vivjax.calibration.losses`) plus an optional smoothness penalty.

:func:`fit` runs one jitted loss-and-gradient (one ``vmap`` per record) inside one jitted
optimiser step per iteration (Adam or L-BFGS with a zoom line search, both from optax),
shows a progress bar, and writes a checkpoint every few iterations: a resumed fit repeats
the uninterrupted one exactly (same compiled step, same state). At the optimum,
:func:`gauss_newton_covariance` gives ``s^2 (J^T J)^-1`` of the free values, J the
Jacobian of the residuals (forward mode through the solver), ``s^2`` the residual variance.
:func:`write_fit` writes the fitted tables in the :func:`vivjax.tables.save_tables` format
with ``/<key>/covariance`` and ``/fit/loss_history``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tomllib
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import optax
from tqdm.auto import tqdm

from .._precision import require_x64
from ..model import Hydrodynamics
from ..simulate import SOLVERS
from ..tables import COEFFICIENT_KEYS, CoefficientTable
from .losses import (
    FLEXIBLE_TERMS,
    STATISTICS,
    TERMS,
    FlexibleRunData,
    RunBatch,
    SolveSettings,
    batch_residuals,
    make_flexible_run_data,
    make_run_data,
)
from .losses import stack as stack_trees
from .parameters import LIFT_CONSTANT_KEYS, TRANSFORMS, Parameters, ParameterSpec
from .records import Record, read_record, validate_record
from .setups import (
    CHANNELS,
    ORIENTATIONS,
    SetupError,
    flexible_riser_model,
    interpolation_matrix,
    rigid_cylinder_model,
)

#: Every loss term a config may name (rigid-cylinder and flexible-riser terms).
ALL_TERMS: tuple[str, ...] = tuple(dict.fromkeys((*TERMS, *FLEXIBLE_TERMS)))
_FLEXIBLE_SEGMENTS = 12

__all__ = [
    "CalibrationConfig",
    "CalibrationConfigError",
    "CalibrationProblem",
    "FitResult",
    "build_problem",
    "fit",
    "gauss_newton_covariance",
    "load_calibration_config",
    "loss_and_grad",
    "parse_calibration_config",
    "total_loss",
    "write_fit",
]


class CalibrationConfigError(ValueError):
    """A calibration config or its records cannot be used; ``problems`` lists every one."""

    def __init__(self, source: object, problems):
        self.source = str(source)
        self.problems = tuple(problems)
        n = len(self.problems)
        super().__init__("\n".join((f"cannot calibrate with {self.source} ({n} problem"
                                    f"{'s' * (n != 1)}):", *self.problems)))


@dataclass(frozen=True)
class CalibrationConfig:
    """A parsed calibration config (see ``docs/calibration.md`` for every key)."""

    records: tuple[Path, ...]
    runs: tuple[str, ...]
    parameters: tuple[ParameterSpec, ...]
    hydrodynamics: dict
    motion: str = "harmonic"
    window: tuple[float, float] | None = None
    max_samples: int | None = 400
    warmup: float = 0.0
    solver: str = "dopri5"
    rtol: float = 1e-7
    atol: float = 1e-9
    max_steps: int = 4096
    kinematic: str = "auto"
    terms: tuple[str, ...] = ("time_series",)
    weights: dict = field(default_factory=dict)
    channels: tuple[str, ...] | None = None
    smoothness: float = 0.0
    method: str = "adam"
    learning_rate: float = 0.05
    iterations: int = 300
    tolerance: float = 0.0
    checkpoint_every: int = 10
    memory_size: int = 10
    plots: Path | None = None
    base_dir: Path = Path(".")
    text: str = ""
    segments: int | None = None
    orientation: str = "vertical"
    modes: int = 4
    mode_shapes: str = "sine"
    modal_quantity: str = "displacement"
    modal_cutoff: float | None = None
    stop_gradient_warmup: bool = True

    def fingerprint(self) -> str:
        """A hash of everything that defines the fit path (not iterations or tolerance)."""
        blob = {
            "records": [str(p) for p in self.records], "runs": list(self.runs),
            "parameters": [
                [s.key, None if s.reynolds is None else s.reynolds.tolist(), s.initial.tolist(),
                 s.free.tolist(), s.transform, s.bounds] for s in self.parameters
            ],
            "hydrodynamics": self.hydrodynamics, "motion": self.motion,
            "window": self.window, "max_samples": self.max_samples, "warmup": self.warmup,
            "solver": [self.solver, self.rtol, self.atol, self.max_steps, self.kinematic],
            "loss": [list(self.terms), self.weights, self.channels, self.smoothness],
            "optimizer": [self.method, self.learning_rate, self.memory_size],
            "flexible": [self.segments, self.orientation, self.modes, self.mode_shapes,
                         self.modal_quantity, self.modal_cutoff, self.stop_gradient_warmup],
        }
        return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()).hexdigest()


_TOP_KEYS = {"records", "runs", "model", "hydrodynamics", "data", "simulation", "parameters",
             "loss", "optimizer", "output"}
_SECTION_KEYS = {
    "model": {"segments", "motion", "orientation", "modes", "mode_shapes", "modal_quantity",
              "modal_cutoff"},
    "data": {"window", "max_samples", "warmup", "stop_gradient_warmup"},
    "simulation": {"solver", "rtol", "atol", "max_steps", "kinematic"},
    "loss": {"terms", "weights", "channels", "smoothness"},
    "optimizer": {"method", "learning_rate", "iterations", "tolerance", "checkpoint_every",
                  "memory_size"},
    "output": {"plots"},
}
_PARAM_KEYS = {"reynolds", "initial", "bounds", "free", "transform"}


def parse_calibration_config(text: str, base_dir: str | os.PathLike = ".",
                             source: str = "calibration config") -> CalibrationConfig:
    """Parse and check a calibration config; :class:`CalibrationConfigError` lists every
    problem (unknown keys, wrong types, bad parameters) with its key."""
    base_dir = Path(base_dir)
    problems: list[str] = []
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CalibrationConfigError(source, [f"invalid TOML: {err}"]) from None
    if set(raw) != {"calibration"}:
        extra = sorted(set(raw) - {"calibration"})
        problems.append("the config needs one table [calibration]"
                        + (f"; unknown top-level keys {extra}" if extra else ""))
    cal = raw.get("calibration", {})
    for key in sorted(set(cal) - _TOP_KEYS):
        problems.append(f"calibration.{key}: unknown key; allowed: {sorted(_TOP_KEYS)}")
    for section, allowed in _SECTION_KEYS.items():
        for key in sorted(set(cal.get(section, {})) - allowed):
            problems.append(f"calibration.{section}.{key}: unknown key; allowed: {sorted(allowed)}")

    def get(section, key, default, kind, check=None, why=""):
        table = cal if section is None else cal.get(section, {})
        name = f"calibration.{key}" if section is None else f"calibration.{section}.{key}"
        if key not in table:
            return default
        value = table[key]
        ok = {
            "float": isinstance(value, int | float) and not isinstance(value, bool),
            "int": isinstance(value, int) and not isinstance(value, bool),
            "str": isinstance(value, str),
            "strs": isinstance(value, list) and all(isinstance(v, str) for v in value),
            "pair": isinstance(value, list) and len(value) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value),
            "dict": isinstance(value, dict),
            "bool": isinstance(value, bool),
        }[kind]
        if ok and check is not None and not check(value):
            ok = False
        if not ok:
            problems.append(f"{name} = {value!r}: expected {why or kind}")
            return default
        return value

    records = get(None, "records", None, "strs", lambda v: len(v) > 0,
                  "a non-empty list of record file paths")
    if records is None and "records" not in cal:
        problems.append("calibration.records: missing; list the record files (relative to "
                        "this config)")
    record_paths = tuple((base_dir / r) if not Path(r).is_absolute() else Path(r)
                         for r in (records or []))
    runs = tuple(get(None, "runs", [], "strs", why="a list of run names"))
    segments = get("model", "segments", None, "int", lambda v: v >= 1, "an integer >= 1 (1 for "
                   "rigid cylinders, 10 to 20 for flexible risers)")
    orientation = get("model", "orientation", "vertical", "str", lambda v: v in ORIENTATIONS,
                      f"one of {list(ORIENTATIONS)}")
    modes = get("model", "modes", 4, "int", lambda v: v >= 1, "an integer >= 1")
    mode_shapes = get("model", "mode_shapes", "sine", "str", lambda v: v in ("sine", "model"),
                      "'sine' or 'model'")
    modal_quantity = get("model", "modal_quantity", "displacement", "str",
                         lambda v: v in ("displacement", "acceleration"),
                         "'displacement' or 'acceleration'")
    modal_cutoff = get("model", "modal_cutoff", None, "float", lambda v: v > 0, "a number > 0 (Hz)")
    stop_warm = get("data", "stop_gradient_warmup", True, "bool", why="true or false")
    motion = get("model", "motion", "harmonic", "str", lambda v: v in ("harmonic", "table"),
                 "'harmonic' or 'table'")
    hydro = get(None, "hydrodynamics", {}, "dict", why="a table like [hydrodynamics]")
    window = get("data", "window", None, "pair", lambda v: v[0] < v[1], "[t_start, t_end] in s")
    max_samples = get("data", "max_samples", 400, "int", lambda v: v >= 4, "an integer >= 4")
    warmup = float(get("data", "warmup", 0.0, "float", lambda v: v >= 0, "a number >= 0"))
    solver = get("simulation", "solver", "dopri5", "str", lambda v: v in SOLVERS,
                 f"one of {', '.join(SOLVERS)}")
    rtol = float(get("simulation", "rtol", 1e-7, "float", lambda v: v > 0, "a number > 0"))
    atol = float(get("simulation", "atol", 1e-9, "float", lambda v: v > 0, "a number > 0"))
    max_steps = get("simulation", "max_steps", 4096, "int", lambda v: v > 0, "an integer > 0")
    kinematic = get("simulation", "kinematic", "auto", "str", lambda v: v in ("auto", "never"),
                    "'auto' or 'never'")
    terms = tuple(get("loss", "terms", ["time_series"], "strs",
                      lambda v: len(v) > 0 and all(t in ALL_TERMS for t in v),
                      f"a non-empty list of terms from {list(ALL_TERMS)}"))
    weights = get("loss", "weights", {}, "dict", lambda v: all(
        k in ALL_TERMS and isinstance(x, int | float) and x >= 0 for k, x in v.items()),
        f"a table term = weight >= 0 with terms from {list(ALL_TERMS)}")
    channels = get("loss", "channels", None, "strs", lambda v: all(c in CHANNELS for c in v),
                   f"a list of channels from {list(CHANNELS)}")
    smoothness = float(get("loss", "smoothness", 0.0, "float", lambda v: v >= 0, ">= 0"))
    method = get("optimizer", "method", "adam", "str", lambda v: v in ("adam", "lbfgs"),
                 "'adam' or 'lbfgs'")
    lr = float(get("optimizer", "learning_rate", 0.05, "float", lambda v: v > 0, "> 0"))
    iterations = get("optimizer", "iterations", 300, "int", lambda v: v >= 0, ">= 0")
    tolerance = float(get("optimizer", "tolerance", 0.0, "float", lambda v: v >= 0, ">= 0"))
    every = get("optimizer", "checkpoint_every", 10, "int", lambda v: v > 0, "> 0")
    memory = get("optimizer", "memory_size", 10, "int", lambda v: v > 0, "> 0")
    plots = get("output", "plots", None, "str", why="a folder for PNG plots")

    specs = []
    params = get(None, "parameters", {}, "dict", why="tables [calibration.parameters.<key>]")
    if not params:
        problems.append("calibration.parameters: no coefficient to fit; add a table "
                        "[calibration.parameters.drag_normal] (keys: initial, reynolds, bounds)")
    for key, p in params.items():
        where = f"calibration.parameters.{key}"
        if key not in COEFFICIENT_KEYS and key not in LIFT_CONSTANT_KEYS:
            problems.append(f"{where}: unknown coefficient; allowed: "
                            f"{', '.join((*COEFFICIENT_KEYS, *LIFT_CONSTANT_KEYS))}")
            continue
        if not isinstance(p, dict):
            problems.append(f"{where}: expected a table")
            continue
        for extra in sorted(set(p) - _PARAM_KEYS):
            problems.append(f"{where}.{extra}: unknown key; allowed: {sorted(_PARAM_KEYS)}")
        try:
            grid = None if "reynolds" not in p else np.asarray(p["reynolds"], dtype=np.float64)
            n = 1 if grid is None else grid.size
            initial = np.asarray(p.get("initial", 1.0), dtype=np.float64).reshape(-1)
            if initial.size == 1 and n > 1:
                initial = np.full(n, float(initial[0]))
            free = np.asarray(p.get("free", True), dtype=bool).reshape(-1)
            if free.size == 1:
                free = np.full(initial.size, bool(free[0]))
            bounds = p.get("bounds")
            if bounds is not None:
                bounds = (float(bounds[0]), float(bounds[1]))
        except (TypeError, ValueError, IndexError) as err:
            problems.append(f"{where}: {err}")
            continue
        transform = p.get("transform", "bounded" if bounds is not None else "log")
        if transform not in TRANSFORMS:
            problems.append(f"{where}.transform = {transform!r}: allowed are {list(TRANSFORMS)}")
            continue
        spec = ParameterSpec(key, grid, initial, free, transform, bounds)
        problems += spec.check()
        specs.append(spec)
    lift_name = hydro.get("lift_model", {}).get("model") if isinstance(
        hydro.get("lift_model", {}), dict) else None
    for spec in specs:
        if spec.key in LIFT_CONSTANT_KEYS and lift_name != "wake_oscillator":
            problems.append(f"calibration.parameters.{spec.key}: needs "
                            "calibration.hydrodynamics.lift_model = {model = 'wake_oscillator'} "
                            f"(the lift model is {lift_name!r})")
    if problems:
        raise CalibrationConfigError(source, problems)
    return CalibrationConfig(
        records=record_paths, runs=runs, parameters=tuple(specs), hydrodynamics=hydro,
        motion=motion, window=None if window is None else tuple(map(float, window)),
        max_samples=max_samples, warmup=warmup, solver=solver, rtol=rtol, atol=atol,
        max_steps=max_steps, kinematic=kinematic, terms=terms,
        weights={t: float(weights.get(t, 1.0)) for t in terms}, channels=(
            None if channels is None else tuple(channels)), smoothness=smoothness,
        method=method, learning_rate=lr, iterations=iterations, tolerance=tolerance,
        checkpoint_every=every, memory_size=memory,
        plots=None if plots is None else base_dir / plots, base_dir=base_dir, text=text,
        segments=segments, orientation=orientation, modes=modes, mode_shapes=mode_shapes,
        modal_quantity=modal_quantity,
        modal_cutoff=None if modal_cutoff is None else float(modal_cutoff),
        stop_gradient_warmup=bool(stop_warm),
    )


def load_calibration_config(path: str | os.PathLike) -> CalibrationConfig:
    """Read a calibration config file (TOML); relative paths resolve against its folder."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationConfigError(path, [f"config file {path} does not exist"])
    return parse_calibration_config(path.read_text(), path.parent, str(path))


@dataclass
class CalibrationProblem:
    """Everything a fit needs: parameters, the batches of runs, the base hydrodynamics."""

    config: CalibrationConfig
    parameters: Parameters
    batches: tuple[RunBatch, ...]
    base_hydrodynamics: Hydrodynamics
    records: tuple[Record, ...]
    notes: tuple[tuple[dict, ...], ...]
    n_residuals: int  # residual entries that carry data (for the covariance)
    run_names: tuple[tuple[str, ...], ...] = ()  # per batch


def build_problem(config: CalibrationConfig) -> CalibrationProblem:
    """Read and validate every record, model the selected runs, batch them per record.

    **Raises:** :class:`CalibrationConfigError` listing every problem of every record (from
    :func:`~vivjax.calibration.validate_record`) and of the run selection; nothing is
    simulated when there is one.
    """
    require_x64()
    problems = []
    for path in config.records:
        if not path.is_file():
            problems.append(f"{path}: record file does not exist")
            continue
        problems += [f"{path}: {p}" for p in validate_record(path)]
    if problems:
        raise CalibrationConfigError("the records", problems)
    records = tuple(read_record(p) for p in config.records)
    wanted = set(config.runs)
    found = {r.name for rec in records for r in rec.runs}
    for name in sorted(wanted - found):
        problems.append(f"calibration.runs: no run {name!r} in any record")
    for path, rec in zip(config.records, records, strict=True):
        if rec.kind == "rigid_cylinder" and config.segments not in (None, 1):
            problems.append(f"calibration.model.segments = {config.segments}: the rigid-cylinder "
                            f"set-up of {path} uses one segment")
    if problems:
        raise CalibrationConfigError("the records", problems)

    parameters = Parameters(list(config.parameters))
    batches, notes, names, n_res = [], [], [], 0
    base_hydro = None
    weights = {t: config.weights.get(t, 0.0) for t in config.terms}
    for path, rec in zip(config.records, records, strict=True):
        runs = [r for r in rec.runs if not wanted or r.name in wanted]
        if not runs:
            continue
        if rec.kind == "flexible_riser":
            try:
                batch, run_notes, count = _flexible_batch(config, rec, runs, weights)
            except (SetupError, ValueError) as err:
                problems.append(f"{path}: {err}")
                continue
            if base_hydro is None:
                base_hydro = jax.tree.map(lambda x: x[0], batch.models.hydrodynamics)
            n_res += count
            batches.append(batch)
            names.append(tuple(r.name for r in runs))
            notes.append(tuple(run_notes))
            continue
        try:
            models, run_notes = rigid_cylinder_model(
                rec, runs, config.hydrodynamics, motion=config.motion, base_dir=config.base_dir)
        except (SetupError, ValueError) as err:
            problems.append(f"{path}: {err}")
            continue
        datas = [make_run_data(r, window=config.window, max_samples=config.max_samples,
                               warmup=config.warmup, weights=weights, channels=config.channels)
                 for r in runs]
        nt = max(int(d.ts.shape[0]) for d in datas)
        datas = [make_run_data(r, window=config.window, max_samples=config.max_samples,
                               warmup=config.warmup, nt=nt, weights=weights,
                               channels=config.channels) for r in runs]
        for d in datas:
            w = np.asarray(d.weights)
            n_res += int(np.sum(np.asarray(d.mask)) * np.sum(np.asarray(d.present))) * (w[0] > 0)
            n_res += int(np.sum(w[1:] > 0))
        fixed_all = all(bool(np.all(np.asarray(m.boundary.fixed))) for m in models)
        no_states = models[0].lift_model.n_states == 0
        settings = SolveSettings(
            solver=config.solver, rtol=config.rtol, atol=config.atol,
            max_steps=config.max_steps,
            kinematic=config.kinematic == "auto" and fixed_all and no_states,
            # free vibration: the warm-up to the limit cycle outside the gradient
            detach_warmup=config.stop_gradient_warmup and config.warmup > 0,
        )
        if base_hydro is None:
            base_hydro = models[0].hydrodynamics
        batches.append(RunBatch(models=stack_trees(models), data=stack_trees(datas),
                                settings=settings))
        names.append(tuple(r.name for r in runs))
        notes.append(tuple(run_notes))
    if problems:
        raise CalibrationConfigError("the records", problems)
    if not batches:
        raise CalibrationConfigError("the records", ["no runs selected"])
    return CalibrationProblem(config, parameters, tuple(batches), base_hydro, records,
                              tuple(notes), n_res, tuple(names))


def _flexible_batch(config: CalibrationConfig, record: Record, runs, weights):
    """The batch of a flexible-riser record: models, sensor interpolation, mode shapes."""
    from .modal import dominant_mode, modal_projector, model_mode_shapes, sine_mode_shapes

    if not any(t in FLEXIBLE_TERMS for t in config.terms):
        raise ValueError(f"calibration.loss.terms = {list(config.terms)}: none applies to a "
                         f"flexible riser; use some of {list(FLEXIBLE_TERMS)}")
    segments = config.segments or _FLEXIBLE_SEGMENTS
    models, run_notes = flexible_riser_model(record, runs, config.hydrodynamics,
                                             segments=segments, orientation=config.orientation,
                                             base_dir=config.base_dir)
    sensors = np.asarray(record.model.sensor_arc_length)
    sensor_weights = interpolation_matrix(np.asarray(models[0].arc_length), sensors)
    if config.mode_shapes == "sine":
        shapes = sine_mode_shapes(sensors, record.model.length, config.modes)
    else:
        shapes, freqs = model_mode_shapes(models[0], sensors, config.modes)
        for note in run_notes:
            note["mode_frequency"] = freqs
    projector = modal_projector(shapes)

    def data(run, nt=None):
        cutoff = 0.0
        if config.modal_quantity == "displacement":
            cutoff = config.modal_cutoff if config.modal_cutoff is not None else -1.0
        d = make_flexible_run_data(run, sensor_weights, projector, window=config.window,
                                   max_samples=config.max_samples, warmup=config.warmup,
                                   nt=nt, weights=weights, f_low=max(cutoff, 0.0))
        if cutoff < 0:  # default cut-off: 0.3 times the measured dominant frequency
            d = make_flexible_run_data(run, sensor_weights, projector, window=config.window,
                                       max_samples=config.max_samples, warmup=config.warmup,
                                       nt=nt, weights=weights,
                                       f_low=0.3 * float(d.freq_grid[len(d.freq_grid) // 2]))
        return d

    nt = max(int(data(r).ts.shape[0]) for r in runs)
    datas = [data(r, nt) for r in runs]
    sizes = (sensors.size, 1, config.modes, int(datas[0].psd.shape[0]), 1)
    count = sum(int(np.dot(np.asarray(d.weights) > 0, sizes)) for d in datas)
    for note, d in zip(run_notes, datas, strict=True):
        note["modal_amplitude"] = np.asarray(d.modal)
        note["dominant_mode"] = dominant_mode(d.modal)
    settings = SolveSettings(
        solver=config.solver, rtol=config.rtol, atol=config.atol, max_steps=config.max_steps,
        kinematic=False, detach_warmup=config.stop_gradient_warmup and config.warmup > 0)
    return (RunBatch(models=stack_trees(models), data=stack_trees(datas), settings=settings),
            run_notes, count)


def _with_adjoint(batches, adjoint: str):
    return tuple(dataclasses.replace(b, settings=dataclasses.replace(b.settings, adjoint=adjoint))
                 for b in batches)


def residual_vector(parameters: Parameters, values: dict, base_hydrodynamics, batches):
    """All residuals of all runs as one flat vector (the loss is its sum of squares)."""
    hydro = parameters.hydrodynamics(base_hydrodynamics, values)
    lift = parameters.lift_constants(values)
    return jnp.concatenate([batch_residuals(hydro, b, lift).reshape(-1) for b in batches])


def total_loss(theta, problem_arrays, parameters: Parameters, smoothness: float):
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


def loss_and_grad(problem: CalibrationProblem):
    """A jitted ``theta -> (loss, gradient)`` of the problem (compiled once, reused)."""
    arrays = (problem.base_hydrodynamics, problem.batches)
    params, smooth = problem.parameters, problem.config.smoothness
    key = _shared_key(problem, "loss_and_grad")
    if key not in _SHARED:
        @eqx.filter_jit
        def fn(theta, arrays):
            return jax.value_and_grad(total_loss)(theta, arrays, params, smooth)
        _SHARED[key] = fn
    fn = _SHARED[key]
    return lambda theta: fn(jnp.asarray(theta), arrays)


@dataclass
class FitResult:
    """The outcome of :func:`fit`: ``theta`` and ``values`` (per key, flat) at the end,
    ``loss_history`` (iterations + 1,) from the initial loss on, ``iterations`` done,
    ``converged`` (tolerance met), ``covariance`` per key (n, n) or None, ``message``."""

    theta: np.ndarray
    values: dict
    loss_history: np.ndarray
    iterations: int
    converged: bool
    message: str
    covariance: dict | None = None
    residual_variance: float | None = None


def _optimizer(config: CalibrationConfig):
    if config.method == "adam":
        return optax.adam(config.learning_rate)
    return optax.lbfgs(memory_size=config.memory_size)


def _save_checkpoint(path: Path, fingerprint, theta, opt_state, history, iteration):
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["fingerprint"] = fingerprint
        f.attrs["iteration"] = iteration
        f["theta"] = np.asarray(theta)
        f["loss_history"] = np.asarray(history)
        g = f.create_group("optimizer_state")
        for i, leaf in enumerate(jax.tree.leaves(opt_state)):
            g[f"leaf_{i:04d}"] = np.asarray(leaf)
    os.replace(tmp, path)


def _load_checkpoint(path: Path, fingerprint, opt_state_template):
    with h5py.File(path, "r") as f:
        if f.attrs["fingerprint"] != fingerprint:
            raise CalibrationConfigError(path, [
                f"{path}: checkpoint of a different fit (records, parameters, loss or "
                "optimiser changed); delete it or run without resume"])
        theta = np.asarray(f["theta"])
        history = list(np.asarray(f["loss_history"]))
        g = f["optimizer_state"]
        leaves, treedef = jax.tree.flatten(opt_state_template)
        new = [jnp.asarray(g[f"leaf_{i:04d}"][()], dtype=jnp.asarray(leaf).dtype)
               for i, leaf in enumerate(leaves)]
        return theta, jax.tree.unflatten(treedef, new), history, int(f.attrs["iteration"])


# Compiled functions shared by problems that differ only in their data (same parameters,
# loss and optimiser): jit then reuses the compiled code when the shapes match too.
_SHARED: dict = {}


def _shared_key(problem: CalibrationProblem, what: str):
    c = problem.config
    specs = tuple((s.key, None if s.reynolds is None else tuple(s.reynolds),
                   tuple(s.initial), tuple(s.free), s.transform, s.bounds)
                  for s in c.parameters)
    return (what, specs, c.smoothness, c.method, c.learning_rate, c.memory_size)


def _compiled(problem: CalibrationProblem):
    """The optimiser and its jitted step and loss, built once and reused."""
    key = _shared_key(problem, "step")
    if key in _SHARED:
        return _SHARED[key]
    config = problem.config
    params, smooth = problem.parameters, config.smoothness
    opt = _optimizer(config)

    def loss_fn(th, arrays):
        return total_loss(th, arrays, params, smooth)

    if config.method == "adam":
        @eqx.filter_jit
        def step(th, state, arrays):
            value, grad = jax.value_and_grad(loss_fn)(th, arrays)
            with jax.numpy_dtype_promotion("standard"):  # optax mixes int and float
                updates, state = opt.update(grad, state, th)
            return optax.apply_updates(th, updates), state, value
    else:
        @eqx.filter_jit
        def step(th, state, arrays):
            def f(x):
                return loss_fn(x, arrays)
            with jax.numpy_dtype_promotion("standard"):  # optax mixes int and float
                value, grad = optax.value_and_grad_from_state(f)(th, state=state)
                updates, state = opt.update(grad, state, th, value=value, grad=grad,
                                            value_fn=f)
            return optax.apply_updates(th, updates), state, value

    @eqx.filter_jit
    def evaluate(th, arrays):
        return loss_fn(th, arrays)

    _SHARED[key] = (opt, step, evaluate)
    return _SHARED[key]


def fit(problem: CalibrationProblem, *, checkpoint: str | os.PathLike | None = None,
        resume: bool = False, progress: bool | None = None,
        iterations: int | None = None) -> FitResult:
    """Minimise the problem's loss with the configured optax optimiser.

    **Arguments:** `checkpoint`: HDF5 file written every ``checkpoint_every`` iterations and
    at the end (None: no checkpoints); `resume`: continue from `checkpoint` when it exists
    (the fingerprint of the config must match); `progress`: show a tqdm bar (None: when
    the output is a terminal); `iterations`: override the config's count.

    Stops after the iterations or when the relative change of the loss falls below
    ``tolerance``. Returns a :class:`FitResult` (no covariance; see
    :func:`gauss_newton_covariance`).
    """
    config = problem.config
    n_iter = config.iterations if iterations is None else iterations
    params = problem.parameters
    arrays = (problem.base_hydrodynamics, problem.batches)
    opt, step, evaluate = _compiled(problem)
    theta = jnp.asarray(params.initial_theta())
    with jax.numpy_dtype_promotion("standard"):
        opt_state = opt.init(theta)

    history: list[float] = []
    done = 0
    ckpt = None if checkpoint is None else Path(checkpoint)
    fingerprint = config.fingerprint()
    if resume and ckpt is not None and ckpt.exists():
        theta_np, opt_state, history, done = _load_checkpoint(ckpt, fingerprint, opt_state)
        theta = jnp.asarray(theta_np)
    converged, message = False, f"stopped after {n_iter} iterations"
    bar = tqdm(total=n_iter, initial=min(done, n_iter), desc="calibrate", unit="it",
               disable=None if progress is None else not progress)
    while done < n_iter:
        new_theta, new_state, value = step(theta, opt_state, arrays)
        value = float(value)
        if not math.isfinite(value):
            message = (f"the loss is not finite at iteration {done} (a run's simulation "
                       "failed: raise calibration.simulation.max_steps, lower the learning "
                       "rate or add bounds)")
            break
        history.append(value)
        if not bool(jnp.all(jnp.isfinite(new_theta))):
            message = (f"the optimiser step at iteration {done} is not finite (NaN "
                       f"gradient); the parameters of iteration {done} are kept")
            break
        theta, opt_state = new_theta, new_state
        done += 1
        bar.update(1)
        bar.set_postfix(loss=f"{value:.3e}")
        if ckpt is not None and done % config.checkpoint_every == 0:
            _save_checkpoint(ckpt, fingerprint, theta, opt_state, history, done)
        if (config.tolerance > 0 and len(history) >= 2
                and abs(history[-2] - history[-1]) <= config.tolerance * abs(history[-2])):
            converged, message = True, f"converged after {done} iterations"
            break
    bar.close()
    final = float(evaluate(theta, arrays))
    if ckpt is not None:
        _save_checkpoint(ckpt, fingerprint, theta, opt_state, history, done)
    values = {k: np.asarray(v) for k, v in params.values(theta).items()}
    return FitResult(theta=np.asarray(theta), values=values,
                     loss_history=np.asarray(history + [final]), iterations=done,
                     converged=converged, message=message)


def gauss_newton_covariance(problem: CalibrationProblem, values: dict):
    """Gauss-Newton covariance of the free values at ``values``: ``s^2 (J^T J)^+``.

    J is the Jacobian of the residual vector with respect to the free coefficient values
    (forward mode through the solver, ``diffrax.ForwardMode``); ``s^2 = sum r^2 / (n - p)``
    with n the residuals that carry data and p the free values (n - p at least 1). Returns
    ``(covariance per key (size, size) with zero rows for fixed entries, s^2)``.
    """
    params = problem.parameters
    batches = _with_adjoint(problem.batches, "forward")
    base = {k: jnp.asarray(v) for k, v in values.items()}

    key = _shared_key(problem, "jacobian")
    if key not in _SHARED:
        @eqx.filter_jit
        def jac(free, base, hydro, batches):
            def r(f):
                return residual_vector(params, params.place_free(f, base), hydro, batches)
            return r(free), jax.jacfwd(r)(free)
        _SHARED[key] = jac
    res, J = _SHARED[key](params.free_values(base), base, problem.base_hydrodynamics, batches)
    res, J = np.asarray(res), np.asarray(J)
    p = J.shape[1]
    s2 = float(np.sum(res**2) / max(problem.n_residuals - p, 1))
    cov_free = s2 * np.linalg.pinv(J.T @ J)
    out, start = {}, 0
    for spec, size in zip(params.specs, params.sizes, strict=True):
        idx = np.flatnonzero(spec.free)
        full = np.zeros((spec.size, spec.size))
        full[np.ix_(idx, idx)] = cov_free[start : start + size, start : start + size]
        out[spec.key] = full
        start += size
    return out, s2


def fitted_tables(problem: CalibrationProblem, values: dict) -> dict[str, CoefficientTable]:
    """The fitted coefficients as tables (a constant becomes a one-point reynolds table at
    the geometric mean Re of the runs, constant everywhere)."""
    reynolds = [n["reynolds"] for notes in problem.notes for n in notes]
    re_mid = float(np.exp(np.mean(np.log(np.maximum(reynolds, 1.0)))))
    source = (f"vivjax calibrate: fitted to {', '.join(p.name for p in problem.config.records)} "
              f"(terms {', '.join(problem.config.terms)})")
    out = {}
    for spec in problem.parameters.coefficient_specs:
        grid = spec.reynolds if spec.reynolds is not None else np.array([re_mid])
        out[spec.key] = CoefficientTable(("reynolds",), (grid,), np.asarray(values[spec.key]),
                                         source, spec.key)
    return out


def write_fit(path: str | os.PathLike, problem: CalibrationProblem, result: FitResult) -> None:
    """Write the fitted tables (``save_tables`` format, loadable by ``[hydrodynamics]``),
    ``/<key>/covariance`` (n, n) per coefficient, and ``/fit`` with ``loss_history`` and
    the attributes ``iterations``, ``converged``, ``message``, ``method``,
    ``residual_variance``, ``config`` (the config text). Written atomically."""
    from ..tables import save_tables

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:8]}.tmp.h5")
    try:
        save_tables(tmp, fitted_tables(problem, result.values))
        with h5py.File(tmp, "a") as f:
            for spec in problem.parameters.coefficient_specs:
                key = spec.key
                if result.covariance is not None:
                    ds = f[key].create_dataset("covariance", data=result.covariance[key])
                    ds.attrs["units"] = "1"
                    ds.attrs["long_name"] = f"Gauss-Newton covariance of the {key} values"
            g = f.create_group("fit")
            lift_keys = [k for k in problem.parameters.keys if k in LIFT_CONSTANT_KEYS]
            if lift_keys:
                lm = g.create_group("lift_model")
                for key in lift_keys:
                    ds = lm.create_dataset(key, data=np.asarray(result.values[key]).reshape(()))
                    ds.attrs["units"] = "1"
                    ds.attrs["long_name"] = ("fitted wake-oscillator constant "
                                             f"{LIFT_CONSTANT_KEYS[key]}")
                    if result.covariance is not None:
                        ds.attrs["variance"] = float(result.covariance[key][0, 0])
            ds = g.create_dataset("loss_history", data=result.loss_history)
            ds.attrs["units"] = "1"
            ds.attrs["long_name"] = "loss at each iteration (the last: at the fitted values)"
            g.attrs["iterations"] = result.iterations
            g.attrs["converged"] = result.converged
            g.attrs["message"] = result.message
            g.attrs["method"] = problem.config.method
            g.attrs["terms"] = ", ".join(problem.config.terms)
            if result.residual_variance is not None:
                g.attrs["residual_variance"] = result.residual_variance
            g.attrs["config"] = problem.config.text
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def simulated_observations(problem: CalibrationProblem, values: dict):
    """Per batch: ``(names, ts (runs, nt), mask, simulated (runs, channels, nt),
    measured)`` at ``values`` (NumPy), for plots and reports."""
    from .losses import simulate_observations

    hydro = problem.parameters.hydrodynamics(
        problem.base_hydrodynamics, {k: jnp.asarray(v) for k, v in values.items()})
    out = []
    for b, names in zip(problem.batches, problem.run_names, strict=True):
        if isinstance(b.data, FlexibleRunData):
            continue  # flexible risers: see flexible_summary
        def one(model, data, b=b):
            model = eqx.tree_at(lambda m: m.hydrodynamics, model, hydro)
            return simulate_observations(model, data, b.settings)
        sim = eqx.filter_jit(jax.vmap(one))(b.models, b.data)
        out.append((names, np.asarray(b.data.ts), np.asarray(b.data.mask), np.asarray(sim),
                    np.asarray(b.data.measured) * np.asarray(b.data.present)[..., None]))
    return out


def plot_fit(folder: str | os.PathLike, problem: CalibrationProblem, result: FitResult):
    """PNG plots: per run, the measured and fitted time series of each measured channel,
    and the loss history. Returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.semilogy(result.loss_history)
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss")
    fig.tight_layout()
    fig.savefig(folder / "loss_history.png", dpi=100)
    plt.close(fig)
    written.append(folder / "loss_history.png")
    units = {"displacement_cf": "m", "displacement_il": "m", "force_drag": "N", "force_lift": "N"}
    for names, ts, mask, sim, meas in simulated_observations(problem, result.values):
        for i, name in enumerate(names):
            used = [c for c in range(len(CHANNELS)) if np.any(meas[i, c])]
            if not used:
                continue
            fig, axes = plt.subplots(len(used), 1, figsize=(7, 2.2 * len(used)), squeeze=False)
            keep = mask[i] > 0
            for ax, c in zip(axes[:, 0], used, strict=True):
                ax.plot(ts[i][keep], meas[i, c][keep], ".", ms=2, label="measured")
                ax.plot(ts[i][keep], sim[i, c][keep], "-", label="fitted")
                ax.set_ylabel(f"{CHANNELS[c]} ({units[CHANNELS[c]]})")
            axes[0, 0].set_title(f"run {name}")
            axes[0, 0].legend(loc="upper right")
            axes[-1, 0].set_xlabel("time (s)")
            fig.tight_layout()
            safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in name)
            fig.savefig(folder / f"run_{safe}.png", dpi=100)
            plt.close(fig)
            written.append(folder / f"run_{safe}.png")
    return written


__all__ += ["STATISTICS", "fitted_tables", "plot_fit", "residual_vector",
            "simulated_observations"]
