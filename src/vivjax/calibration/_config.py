"""The calibration config: its schema, the rules between its keys, and loading.

A calibration config (TOML or YAML, ``docs/calibration.md``) has one table
``[calibration]``: the record files and runs, the set-up (``model``), the model's
``hydrodynamics`` (checked with the model config's own schema,
``vivjax._io.config.SCHEMA["hydrodynamics"]``), the data window (``data``), the solver
(``simulation``), the free coefficients (``parameters.<key>``), the loss, the optimiser and
the output. :data:`SCHEMA` describes every key for the config engine
(:mod:`vivjax._io.schema`); :func:`validate_calibration_config` reports every problem of a
config at once, one line each naming the key, and :func:`parse_calibration_config` /
:func:`load_calibration_config` return a :class:`CalibrationConfig`.

Relative record paths and table files resolve against the config's folder; a relative
``output.plots`` folder resolves against the folder of the fitted-table file
(:func:`vivjax.calibration._output.plots_folder`).

Imports :mod:`vivjax._io` (schema, config, tables), :mod:`vivjax._solvers.simulate` and, of
the calibration package, the names of parameters, set-ups, mode shapes and loss terms.

The parts live in their own modules and are importable from here too: the schema
(:mod:`vivjax.calibration._config_schema`) and the rules between keys with the validation
(:mod:`vivjax.calibration._config_rules`).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from vivjax._io.schema import ConfigError, parse_text, read_config_file
from vivjax.calibration._config_rules import CalibrationConfigError, validate_calibration_config
from vivjax.calibration._config_rules import _rules as _rules
from vivjax.calibration._config_rules import parameter_spec as parameter_spec
from vivjax.calibration._config_schema import ALL_TERMS as ALL_TERMS
from vivjax.calibration._config_schema import PARAMETER_KEYS as PARAMETER_KEYS
from vivjax.calibration._config_schema import PARAMETER_SCHEMA as PARAMETER_SCHEMA
from vivjax.calibration._config_schema import RUNS_PER_BATCH
from vivjax.calibration._config_schema import SCHEMA as SCHEMA
from vivjax.calibration._parameters import ParameterSpec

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
    runs_per_task: int | None = None
    runs_per_batch: int = RUNS_PER_BATCH

    def fingerprint(self) -> str:
        """A hash of everything that defines the fit path (not iterations or tolerance,
        nor how the runs are grouped on Dask workers, which leaves the fit unchanged)."""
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
            **(
                {"runs_per_batch": self.runs_per_batch}
                if self.runs_per_batch != RUNS_PER_BATCH
                else {}
            ),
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
        runs_per_task=c["distributed"]["runs_per_task"],
        runs_per_batch=sim["runs_per_batch"],
    )
