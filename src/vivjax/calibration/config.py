"""The calibration config: its schema, the rules between its keys, and loading.

A calibration config (TOML or YAML, ``docs/calibration.md``) has one table
``[calibration]``: the record files and runs, the set-up (``model``), the model's
``hydrodynamics`` (checked with the model config's own schema,
``vivjax.io.config.SCHEMA["hydrodynamics"]``), the data window (``data``), the solver
(``simulation``), the free coefficients (``parameters.<key>``), the loss, the optimiser and
the output. :data:`SCHEMA` describes every key for the config engine
(:mod:`vivjax.io.schema`); :func:`validate_calibration_config` reports every problem of a
config at once, one line each naming the key, and :func:`parse_calibration_config` /
:func:`load_calibration_config` return a :class:`CalibrationConfig`.

Relative record paths and table files resolve against the config's folder; a relative
``output.plots`` folder resolves against the folder of the fitted-table file
(:func:`vivjax.calibration.output.plots_folder`).

Imports :mod:`vivjax.io` (schema, config, tables), :mod:`vivjax.solvers.simulate` and, of
the calibration package, the names of parameters, set-ups, mode shapes and loss terms.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vivjax.calibration.losses import FLEXIBLE_TERMS, TERMS
from vivjax.calibration.modal import MODE_SHAPES
from vivjax.calibration.parameters import (
    EXCITATION_CURVE_KEYS,
    LIFT_CONSTANT_KEYS,
    LIFT_TABLE_GROUPS,
    LIFT_TABLE_KEYS,
    TRANSFORMS,
    ParameterSpec,
)
from vivjax.calibration.setups import CHANNELS, ORIENTATIONS
from vivjax.io.build import unsupplied_axes
from vivjax.io.config import MAX_SEGMENTS
from vivjax.io.config import SCHEMA as MODEL_SCHEMA
from vivjax.io.schema import (
    ANY_TABLE,
    REQUIRED,
    ConfigError,
    Key,
    key_name,
    parse_text,
    read_config_file,
    show,
    validate,
)
from vivjax.io.schema import positive as _pos
from vivjax.io.tables import resolve_coefficient
from vivjax.physics.coefficients import AXIS_NAMES, COEFFICIENT_KEYS
from vivjax.solvers.simulate import SOLVERS

__all__ = [
    "ALL_TERMS",
    "PARAMETER_KEYS",
    "PARAMETER_SCHEMA",
    "SCHEMA",
    "CalibrationConfig",
    "CalibrationConfigError",
    "load_calibration_config",
    "parse_calibration_config",
    "validate_calibration_config",
]

#: Every loss term a config may name (rigid-cylinder and flexible-riser terms).
ALL_TERMS: tuple[str, ...] = tuple(dict.fromkeys((*TERMS, *FLEXIBLE_TERMS)))
#: Every coefficient a config may fit.
PARAMETER_KEYS: tuple[str, ...] = (
    *COEFFICIENT_KEYS,
    *LIFT_CONSTANT_KEYS,
    *LIFT_TABLE_KEYS,
    *EXCITATION_CURVE_KEYS,
)


class CalibrationConfigError(ConfigError):
    """A calibration or synth config, or the records it names, cannot be used.

    A :class:`vivjax.io.schema.ConfigError`: ``problems`` holds one line per problem and the
    message lists them all, one per line.
    """


#: One ``[calibration.parameters.<key>]`` table. ``initial`` may also be a list (one value
#: per grid point) and ``free`` a list of flags.
PARAMETER_SCHEMA: dict = {
    "reynolds": Key(
        "floats",
        None,
        "",
        "Reynolds grid of a table, strictly increasing (none: one constant)",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    **{
        axis: Key(
            "floats",
            None,
            "",
            f"{axis} grid of a table with that further axis (needs reynolds), increasing",
        )
        for axis in AXIS_NAMES[1:]
    },
    "initial": Key(
        "float", 1.0, "", "starting value (a list: one per grid point, C order, reynolds slowest)"
    ),
    "free": Key("bool", True, "", "fit the value (a list: one flag per grid point)"),
    "bounds": Key("floats", None, "", "[lo, hi] of the 'bounded' transform"),
    "transform": Key(
        "str",
        None,
        "",
        "how the optimised number maps to the value (default 'bounded' with bounds, else 'log')",
        choices=TRANSFORMS,
    ),
}

SCHEMA: dict = {
    "calibration": {
        "records": Key("strs", REQUIRED, "", "record files (HDF5), relative to the config"),
        "runs": Key("strs", [], "", "runs to fit (empty: every run of every record)"),
        "model": {
            "segments": Key(
                "int",
                None,
                "",
                "segments of the set-up (rigid cylinders: 1; flexible risers: default 12)",
                minimum=1,
                maximum=MAX_SEGMENTS,
            ),
            "motion": Key(
                "str",
                "harmonic",
                "",
                "forced_cf runs: a sine fitted to forced_motion_cf, or the samples as a table",
                choices=("harmonic", "table"),
            ),
            "orientation": Key(
                "str",
                "vertical",
                "",
                "flexible risers: vertical (gravity along the riser) or horizontal",
                choices=ORIENTATIONS,
            ),
            "modes": Key("int", 4, "", "flexible risers: modes of the modal analysis", minimum=1),
            "mode_shapes": Key(
                "str",
                "sine",
                "",
                "flexible risers: sin(k pi s / L), or the cross-flow modes of the model",
                choices=MODE_SHAPES,
            ),
            "modal_quantity": Key(
                "str",
                "displacement",
                "",
                "flexible risers: modal amplitudes of displacement (double-integrated) or of "
                "acceleration",
                choices=("displacement", "acceleration"),
            ),
            "modal_cutoff": _pos(
                "cut-off of the double integration (default 0.3 times the "
                "measured dominant frequency)",
                "Hz",
                None,
            ),
        },
        "hydrodynamics": MODEL_SCHEMA["hydrodynamics"],
        "data": {
            "window": Key(
                "floats",
                None,
                "s",
                "[t_start, t_end] of the fitted samples, record time (default: every sample)",
            ),
            "run_windows": ANY_TABLE,
            "max_samples": Key(
                "int", 400, "", "samples of a run at most (every k-th is kept)", minimum=4
            ),
            "warmup": _pos("time simulated before the first fitted sample", "s", 0.0, False),
            "exclude_sensors": Key(
                "strs",
                [],
                "",
                "flexible risers: sensors left out of the loss, by name: a1, a2, ... the "
                "accelerometers, g1, g2, ... the strain gauges, t1, t2, ... the tracking targets "
                "(in record order)",
            ),
            "stop_gradient_warmup": Key(
                "bool",
                True,
                "",
                "the warm-up is a solve of its own whose end state carries no gradient",
            ),
        },
        "simulation": {
            "solver": Key("str", "dopri5", "", "time integrator", choices=tuple(SOLVERS)),
            "rtol": _pos("relative tolerance of the step controller", "", 1.0e-7),
            "atol": _pos("absolute tolerance of the step controller", "", 1.0e-9),
            "max_steps": Key(
                "int",
                None,
                "",
                "step budget of each solve (default: from the "
                "model and the simulated span, as for `vivjax run`)",
                minimum=1,
            ),
            "kinematic": Key(
                "str",
                "auto",
                "",
                "auto: no solve when every degree of freedom "
                "is prescribed and the lift model has no states",
                choices=("auto", "never"),
            ),
        },
        "parameters": {key: PARAMETER_SCHEMA for key in PARAMETER_KEYS},
        "loss": {
            "terms": Key("strs", ["time_series"], "", "loss terms", choices=ALL_TERMS),
            "weights": {
                t: Key("float", None, "", f"weight of {t} (default 1)", minimum=0.0)
                for t in ALL_TERMS
            },
            "channels": Key(
                "strs",
                None,
                "",
                "channels of the time_series term (default: every measured one)",
                choices=CHANNELS,
            ),
            "smoothness": _pos(
                "weight of the roughness of the tables: squared second differences "
                "along every axis (log10 Re, linear in the others)",
                "",
                0.0,
                False,
            ),
        },
        "optimizer": {
            "method": Key(
                "str",
                "adam",
                "",
                "optimiser: adam, lbfgs (optax) or levenberg_marquardt (optimistix)",
                choices=("adam", "lbfgs", "levenberg_marquardt"),
            ),
            "learning_rate": _pos("Adam step size", "", 0.05),
            "iterations": Key("int", 300, "", "iterations at most", minimum=0),
            "tolerance": _pos(
                "stop when the loss changes by less than this fraction (0: never)", "", 0.0, False
            ),
            "checkpoint_every": Key("int", 10, "", "iterations between checkpoints", minimum=1),
            "memory_size": Key("int", 10, "", "L-BFGS memory", minimum=1),
        },
        "uncertainty": {
            "method": Key(
                "str",
                "gauss_newton",
                "",
                "error bars: gauss_newton (s^2 (J^T J)^+ at the optimum) or bootstrap "
                "(refits over runs resampled with replacement)",
                choices=("gauss_newton", "bootstrap"),
            ),
            "samples": Key("int", 100, "", "bootstrap: resamples (refits)", minimum=2),
            "seed": Key("int", 0, "", "bootstrap: seed of the resampling", minimum=0),
        },
        "output": {
            "write_plots": Key("bool", True, "", "write PNG plots of the fit"),
            "plots": Key(
                "path",
                None,
                "",
                "folder of the plots; a relative one is taken "
                "against the folder of the fitted-table file (default: "
                "<output stem>_plots next to it)",
            ),
        },
    }
}


@dataclass(frozen=True)
class CalibrationConfig:
    """A validated calibration config (see ``docs/calibration.md`` for every key).

    ``records`` are resolved against ``base_dir``; ``plots`` is the folder as written
    (relative: against the fitted-table file's folder); ``max_steps`` None: from the model.
    """

    records: tuple[Path, ...]
    runs: tuple[str, ...]
    parameters: tuple[ParameterSpec, ...]
    hydrodynamics: dict
    motion: str = "harmonic"
    window: tuple[float, float] | None = None
    run_windows: dict = field(default_factory=dict)
    max_samples: int | None = 400
    warmup: float = 0.0
    exclude_sensors: tuple[str, ...] = ()
    solver: str = "dopri5"
    rtol: float = 1e-7
    atol: float = 1e-9
    max_steps: int | None = None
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
    write_plots: bool = True
    base_dir: Path = Path(".")
    text: str = ""
    segments: int | None = None
    orientation: str = "vertical"
    modes: int = 4
    mode_shapes: str = "sine"
    modal_quantity: str = "displacement"
    modal_cutoff: float | None = None
    stop_gradient_warmup: bool = True
    uncertainty: str = "gauss_newton"
    bootstrap_samples: int = 100
    bootstrap_seed: int = 0

    def fingerprint(self) -> str:
        """A hash of everything that defines the fit path (not iterations or tolerance)."""
        blob = {
            "records": [str(p) for p in self.records],
            "runs": list(self.runs),
            "parameters": [
                [
                    s.key,
                    None if s.reynolds is None else s.reynolds.tolist(),
                    s.initial.tolist(),
                    s.free.tolist(),
                    s.transform,
                    s.bounds,
                    *([list(s.axis_key)] if s.axes else []),
                ]
                for s in self.parameters
            ],
            "hydrodynamics": self.hydrodynamics,
            "motion": self.motion,
            "window": self.window,
            **({"run_windows": self.run_windows} if self.run_windows else {}),
            **({"exclude_sensors": list(self.exclude_sensors)} if self.exclude_sensors else {}),
            "max_samples": self.max_samples,
            "warmup": self.warmup,
            "solver": [self.solver, self.rtol, self.atol, self.max_steps, self.kinematic],
            "loss": [list(self.terms), self.weights, self.channels, self.smoothness],
            "optimizer": [self.method, self.learning_rate, self.memory_size],
            "flexible": [
                self.segments,
                self.orientation,
                self.modes,
                self.mode_shapes,
                self.modal_quantity,
                self.modal_cutoff,
                self.stop_gradient_warmup,
            ],
        }
        return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()).hexdigest()


# --- validation ----------------------------------------------------------------------------

_PARAMS = ("calibration", "parameters")


def _is_flag(x) -> bool:
    return isinstance(x, bool)


def _shaped(raw, add):
    """The schema fitted to how ``raw`` writes its parameters, and a copy of ``raw`` without
    list-form ``free`` flags (which the engine has no kind for; they are checked here).

    Returns ``(schema, raw copy, {key: free list})``.
    """
    if not isinstance(raw, dict) or not isinstance(raw.get("calibration"), dict):
        return SCHEMA, raw, {}
    cal = dict(raw["calibration"])
    params = cal.get("parameters")
    if not isinstance(params, dict):
        return SCHEMA, raw, {}
    schema_params = dict(SCHEMA["calibration"]["parameters"])
    params = dict(params)
    free_lists = {}
    for key, p in params.items():
        if key not in schema_params or not isinstance(p, dict):
            continue
        p = dict(p)
        if isinstance(p.get("initial"), list):
            schema_params[key] = dict(schema_params[key])
            schema_params[key]["initial"] = Key(
                "floats", 1.0, "", "starting values, one per grid point"
            )
        if isinstance(p.get("free"), list):
            flags = p.pop("free")
            if flags and all(_is_flag(x) for x in flags):
                free_lists[key] = flags
            else:
                add(
                    f"calibration.parameters.{key}.free = {flags!r}: expected true, false or "
                    "a non-empty list of them"
                )
        params[key] = p
    cal["parameters"] = params
    schema = dict(SCHEMA)
    schema["calibration"] = dict(SCHEMA["calibration"]) | {"parameters": schema_params}
    return schema, {**raw, "calibration": cal}, free_lists


_BROKEN = object()  # a section with a problem of its own


def _sections(schema, raw) -> dict:
    """Each ``[calibration]`` key or table validated on its own (:data:`_BROKEN` where it has
    a problem), so the rules of the sound parts run even when another part is broken.
    Parameters are validated one by one: ``{"parameters": {key: data or _BROKEN}}``."""
    cal = raw.get("calibration") if isinstance(raw, dict) else None
    cal = cal if isinstance(cal, dict) else {}
    out = {}
    for name, spec in schema["calibration"].items():
        if name == "parameters":
            params = cal.get(name)
            params = params if isinstance(params, dict) else {}
            out[name] = {
                key: _try(spec[key], p, (*_PARAMS, key)) for key, p in params.items() if key in spec
            }
        elif isinstance(spec, dict):
            out[name] = _try(spec, cal.get(name, {}), ("calibration", name))
        else:
            sub = _try({name: spec}, {name: cal[name]} if name in cal else {}, ("calibration",))
            out[name] = sub if sub is _BROKEN else sub[name]
    return out


def _try(schema, raw, prefix):
    try:
        return validate(schema, raw, prefix=prefix)
    except ConfigError:
        return _BROKEN


def parameter_spec(key: str, p: dict, add) -> ParameterSpec | None:
    """The :class:`ParameterSpec` of a validated ``[calibration.parameters.<key>]`` table;
    each problem is passed to ``add`` (None when there is one)."""
    where = f"calibration.parameters.{key}"
    bounds = p["bounds"]
    if bounds is not None and len(bounds) != 2:
        add(f"{where}.bounds = {bounds!r}: expected [lo, hi]")
        return None
    grid = None if p["reynolds"] is None else np.asarray(p["reynolds"], dtype=np.float64)
    axes = tuple(
        (axis, np.asarray(p[axis], dtype=np.float64))
        for axis in AXIS_NAMES[1:]
        if p.get(axis) is not None
    )
    n = 1 if grid is None else grid.size * int(np.prod([g.size for _, g in axes]))
    initial = np.asarray(p["initial"], dtype=np.float64).reshape(-1)
    if initial.size == 1 and n > 1:
        initial = np.full(n, float(initial[0]))
    free = np.asarray(p["free"], dtype=bool).reshape(-1)
    if free.size == 1:
        free = np.full(initial.size, bool(free[0]))
    transform = p["transform"] or ("bounded" if bounds is not None else "log")
    spec = ParameterSpec(
        key,
        grid,
        initial,
        free,
        transform,
        None if bounds is None else (float(bounds[0]), float(bounds[1])),
        axes,
    )
    problems = spec.check()
    for line in problems:
        add(line)
    return None if problems else spec


def _rules(sec: dict, free_lists: dict, raw, base_dir: Path, add) -> tuple[ParameterSpec, ...]:
    """The rules between keys, on the sections that are valid; returns the parameter specs."""
    cal_raw = raw.get("calibration") if isinstance(raw, dict) else None
    if sec["records"] is not _BROKEN and not sec["records"]:
        add("calibration.records = []: list at least one record file (relative to the config)")
    if isinstance(cal_raw, dict) and cal_raw.get("parameters", {}) == {}:
        add(
            "calibration.parameters: no coefficient to fit; add a table "
            "[calibration.parameters.drag_normal] (keys: initial, reynolds, bounds, free, "
            "transform)"
        )
    specs = []
    for key, p in sec["parameters"].items():
        if p is _BROKEN:
            continue
        if key in free_lists:
            p = {**p, "free": free_lists[key]}
        spec = parameter_spec(key, p, add)
        if spec is not None:
            specs.append(spec)
    hydro = sec["hydrodynamics"]
    if hydro is not _BROKEN:
        lift_name = hydro["lift_model"]["model"]
        for key in sec["parameters"]:
            if key in LIFT_CONSTANT_KEYS and lift_name != "wake_oscillator":
                add(
                    f"calibration.parameters.{key}: needs calibration.hydrodynamics.lift_model"
                    f".model = 'wake_oscillator' (it is {lift_name!r})"
                )
            if (key in LIFT_TABLE_KEYS or key in EXCITATION_CURVE_KEYS) and lift_name != "response":
                add(
                    f"calibration.parameters.{key}: needs calibration.hydrodynamics.lift_model"
                    f".model = 'response' (it is {lift_name!r})"
                )
            group = LIFT_TABLE_GROUPS.get(key)
            if group is not None and group in sec["parameters"]:
                add(
                    f"calibration.parameters.{key}: is written to group {group!r} of the "
                    f"fitted-table file, as is calibration.parameters.{group}; fit one of them"
                )
        curve = [k for k in sec["parameters"] if k in EXCITATION_CURVE_KEYS]
        for other in ("excitation", "lift"):
            if curve and other in sec["parameters"]:
                add(
                    f"calibration.parameters.{', '.join(curve)}: the excitation curve's "
                    "table is written to group 'lift' of the fitted-table file, as is "
                    f"calibration.parameters.{other}; fit one of them"
                )
        lift_key = "calibration.hydrodynamics.lift_model.model"
        for spec in specs:
            if spec.key in COEFFICIENT_KEYS:
                axes = ("reynolds", *(a for a, _ in spec.axes))
                if problem := unsupplied_axes(spec.key, axes, lift_name, lift_key):
                    add(f"calibration.parameters.{spec.key}: {problem}")
        for key in COEFFICIENT_KEYS:
            if isinstance(hydro[key], str):
                try:
                    coef = resolve_coefficient(hydro[key], key, base_dir)
                except ValueError as err:
                    add(f"calibration.{err}")
                    continue
                axes = getattr(coef, "axes", ())
                if key not in sec["parameters"] and (
                    problem := unsupplied_axes(key, axes, lift_name, lift_key)
                ):
                    add(f"calibration.hydrodynamics.{key} = {hydro[key]!r}: {problem}")
    data = sec["data"]
    if data is not _BROKEN and data["window"] is not None:
        w = data["window"]
        if len(w) != 2 or not w[0] < w[1]:
            add(
                f"calibration.data.window = {w!r}: expected [t_start, t_end] with "
                "t_start < t_end (s)"
            )
    if data is not _BROKEN and data["run_windows"] is not None:
        for name, w in data["run_windows"].items():
            ok = (
                isinstance(w, list | tuple)
                and len(w) == 2
                and all(isinstance(x, int | float) and not isinstance(x, bool) for x in w)
                and all(math.isfinite(x) for x in w)
                and w[0] < w[1]
            )
            if not ok:
                add(
                    f"calibration.data.run_windows.{key_name([name])} = {show(w)}: expected "
                    "[t_start, t_end] with t_start < t_end (s)"
                )
    loss = sec["loss"]
    if loss is not _BROKEN:
        if not loss["terms"]:
            add(f"calibration.loss.terms = []: name at least one of {', '.join(ALL_TERMS)}")
        if loss["channels"] == []:
            add(
                "calibration.loss.channels = []: name at least one channel (or leave channels "
                "out for every measured one)"
            )
        for term, weight in loss["weights"].items():
            if weight is not None and term not in loss["terms"]:
                add(
                    f"calibration.loss.weights.{term} = {weight!r}: {term!r} is not in "
                    f"calibration.loss.terms = {loss['terms']!r}"
                )
    return tuple(specs)


def validate_calibration_config(
    raw, base_dir: str | os.PathLike = ".", source: str = "the calibration config"
) -> tuple[dict, tuple[ParameterSpec, ...]]:
    """Check a calibration config given as plain data: ``(data with defaults, parameter
    specs)``; ``data["calibration"]["parameters"]`` holds the parameters given only.

    **Raises:** :class:`CalibrationConfigError` listing every problem: the keys of every
    table, and the rules of each table that is valid on its own.
    """
    problems: list[str] = []
    schema, shaped, free_lists = _shaped(raw, problems.append)
    data = None
    try:
        data = validate(schema, shaped, source=source)
    except ConfigError as err:
        problems += err.problems
    if data is not None:
        cal = data["calibration"]
        given = shaped["calibration"].get("parameters", {})
        cal["parameters"] = {k: v for k, v in cal["parameters"].items() if k in given}
        sec = cal
    else:
        sec = _sections(schema, shaped)
    specs = _rules(sec, free_lists, shaped, Path(base_dir), problems.append)
    if problems:
        raise CalibrationConfigError(problems, source)
    for key, flags in free_lists.items():
        data["calibration"]["parameters"][key]["free"] = flags
    return data, specs


def parse_calibration_config(
    text: str,
    base_dir: str | os.PathLike = ".",
    source: str = "calibration config",
    fmt: str = "toml",
) -> CalibrationConfig:
    """Parse and check calibration config text (``fmt`` "toml" or "yaml").

    **Raises:** :class:`CalibrationConfigError` listing every problem, each naming its key.
    """
    try:
        raw = parse_text(text, fmt, source)
    except ConfigError as err:
        raise CalibrationConfigError(err.problems, source) from None
    return _config(raw, text, Path(base_dir), source)


def load_calibration_config(path: str | os.PathLike) -> CalibrationConfig:
    """Read a calibration config file (TOML or YAML); relative paths resolve against its
    folder. **Raises:** :class:`CalibrationConfigError`."""
    try:
        raw, text, _ = read_config_file(path, "calibration config")
    except ConfigError as err:
        raise CalibrationConfigError(err.problems, str(path)) from None
    return _config(raw, text, Path(path).parent, str(path))


def _config(raw, text: str, base_dir: Path, source: str) -> CalibrationConfig:
    data, specs = validate_calibration_config(raw, base_dir, source)
    c = data["calibration"]
    model, sim, loss, opt = c["model"], c["simulation"], c["loss"], c["optimizer"]
    d = c["data"]
    weights = {k: v for k, v in loss["weights"].items() if v is not None}
    return CalibrationConfig(
        records=tuple(base_dir / r for r in c["records"]),  # an absolute path stays
        runs=tuple(c["runs"]),
        parameters=specs,
        hydrodynamics=c["hydrodynamics"],
        motion=model["motion"],
        window=None if d["window"] is None else (d["window"][0], d["window"][1]),
        run_windows={
            name: (float(w[0]), float(w[1])) for name, w in (d["run_windows"] or {}).items()
        },
        max_samples=d["max_samples"],
        warmup=d["warmup"],
        exclude_sensors=tuple(d["exclude_sensors"]),
        solver=sim["solver"],
        rtol=sim["rtol"],
        atol=sim["atol"],
        max_steps=sim["max_steps"],
        kinematic=sim["kinematic"],
        terms=tuple(loss["terms"]),
        weights={t: float(weights.get(t, 1.0)) for t in loss["terms"]},
        channels=None if loss["channels"] is None else tuple(loss["channels"]),
        smoothness=loss["smoothness"],
        method=opt["method"],
        learning_rate=opt["learning_rate"],
        iterations=opt["iterations"],
        tolerance=opt["tolerance"],
        checkpoint_every=opt["checkpoint_every"],
        memory_size=opt["memory_size"],
        plots=None if c["output"]["plots"] is None else Path(c["output"]["plots"]),
        write_plots=c["output"]["write_plots"],
        base_dir=base_dir,
        text=text,
        segments=model["segments"],
        orientation=model["orientation"],
        modes=model["modes"],
        mode_shapes=model["mode_shapes"],
        modal_quantity=model["modal_quantity"],
        modal_cutoff=model["modal_cutoff"],
        stop_gradient_warmup=d["stop_gradient_warmup"],
        uncertainty=c["uncertainty"]["method"],
        bootstrap_samples=c["uncertainty"]["samples"],
        bootstrap_seed=c["uncertainty"]["seed"],
    )
