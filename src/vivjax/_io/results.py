"""Reading the result files of ``vivjax run``, ``statics`` and ``modes``: :func:`read_result`.

The layout (docs/results.md) and its HDF5 paths are those of
:mod:`vivjax._io.results_file` (:data:`~vivjax._io.results_file.QUANTITIES`,
:func:`~vivjax._io.results_file.dataset_path`); this module turns a file into a
:class:`RunResult` of NumPy arrays, its root attributes typed, the units of every dataset
read beside them. Time series can be read in part: some quantities (``quantities``), some
outputs (``outputs``, a slice), so a window of a long run need not be loaded whole.

Files written before the root attribute ``config_format`` existed read as TOML.

Imports only h5py, numpy and :mod:`vivjax._io`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from vivjax._io.files import check_complete_result
from vivjax._io.results_file import QUANTITIES, dataset_path
from vivjax._io.schema import ConfigError

__all__ = [
    "ArcLengths",
    "Checkpoint",
    "Quantities",
    "ResultModes",
    "RunResult",
    "read_result",
]


@dataclass(frozen=True)
class ArcLengths:
    """Unstretched arc lengths from the bottom end [m] of the nodes (N + 1), the segment
    midpoints (N) and the joints."""

    nodes: np.ndarray
    segments: np.ndarray
    joints: np.ndarray

    def as_dict(self) -> dict[str, np.ndarray]:
        return {"nodes": self.nodes, "segments": self.segments, "joints": self.joints}


@dataclass(frozen=True)
class Quantities:
    """The quantities of one layout root (the file's time series, or ``/static`` without
    the time axis); None for those not read. Units: position m, velocity m/s, tensions N,
    stresses Pa, curvature 1/m, bending moment N m, reactions N (the force of the support
    on the riser)."""

    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    effective_tension: np.ndarray | None = None
    wall_tension: np.ndarray | None = None
    axial_stress: np.ndarray | None = None
    bending_stress: np.ndarray | None = None
    max_tensile_stress: np.ndarray | None = None
    curvature: np.ndarray | None = None
    bending_moment: np.ndarray | None = None
    reaction_bottom: np.ndarray | None = None
    reaction_top: np.ndarray | None = None

    def as_dict(self) -> dict[str, np.ndarray]:
        """The quantities read, by name (the keys of :data:`QUANTITIES`)."""
        return {
            f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None
        }


@dataclass(frozen=True)
class ResultModes:
    """``/modes``: natural frequencies [Hz], structural damping ratios [1] and shapes
    (K, N + 1, 3), largest displacement 1, by ascending frequency."""

    frequency: np.ndarray
    damping_ratio: np.ndarray
    shape: np.ndarray


@dataclass(frozen=True)
class Checkpoint:
    """``/checkpoint``: the state after the last output (the restart point of
    ``--resume``): positions [m], velocities [m/s], lift-model states [1], soil and in-line
    VIV states where the model has them; its time [s], output count and solver steps."""

    time: float
    outputs: int
    solver_steps: int
    position: np.ndarray
    velocity: np.ndarray
    lift: np.ndarray
    soil: np.ndarray | None = None
    inline: np.ndarray | None = None


@dataclass(frozen=True)
class RunResult:
    """A result file of ``vivjax run`` (time series) or ``statics`` / ``modes`` (none).

    ``time`` [s] and ``dynamic`` are those of the outputs read (``first_output`` on);
    ``static``, ``modes`` and ``checkpoint`` are None where the file holds none. ``config``
    is the config text the run stored and ``config_format`` its format ("toml" or "yaml");
    ``units`` maps the path of every dataset read to its ``units`` attribute."""

    path: Path
    config: str
    config_format: str
    vivjax_version: str
    created: str
    arc_length: ArcLengths
    time: np.ndarray | None = None
    dynamic: Quantities | None = None
    static: Quantities | None = None
    modes: ResultModes | None = None
    checkpoint: Checkpoint | None = None
    first_output: int = 0
    outputs: int = 0
    incomplete: str | None = None
    inputs: dict[str, str] = field(default_factory=dict)
    config_dir: str | None = None
    sweep_case: str | None = None
    units: dict[str, str] = field(default_factory=dict)

    def config_data(self) -> dict:
        """The stored config text parsed in its format (plain data, not validated).

        **Raises:** :class:`~vivjax._io.schema.ConfigError` for text that does not parse."""
        from vivjax._io.schema import parse_text

        data = parse_text(self.config, self.config_format, f"{self.path}: its stored config")
        return data if isinstance(data, dict) else {}

    @property
    def description(self) -> str:
        """The config's ``description`` ("" where it has none or does not parse)."""
        try:
            value = self.config_data().get("description", "") if self.config else ""
        except ConfigError:
            return ""
        return value if isinstance(value, str) else ""


def attr_text(value) -> str:
    """An HDF5 string attribute (or dataset element) as ``str``, bytes decoded."""
    return value.decode() if isinstance(value, bytes) else str(value)


def _attr(attrs, name: str, default=None):
    value = attrs.get(name, default)
    return None if value is None else attr_text(value)


def _read(f, name: str, units: dict, sl=None) -> np.ndarray:
    ds = f[name]
    units[name] = _attr(ds.attrs, "units", "")
    return ds[sl] if sl is not None else ds[...]


def open_hdf5(path: Path, what: str, kind: str = "HDF5 file") -> h5py.File:
    """``path`` opened for reading; :class:`~vivjax._io.schema.ConfigError` naming ``what``
    (the kind of file, for the message) when it does not exist or is not HDF5."""
    if not path.is_file():
        raise ConfigError(f"{what} {str(path)!r} does not exist")
    try:
        return h5py.File(path, "r")
    except OSError as err:
        raise ConfigError(f"{path}: not an {kind} ({err})") from None


def reader_with_units(f: h5py.File, units: dict[str, str]):
    """``read(name)``: the dataset ``name`` of ``f`` as an array, its ``units`` recorded in
    ``units``."""

    def read(name: str):
        ds = f[name]
        units[name] = attr_text(ds.attrs.get("units", ""))
        return ds[()]

    return read


def _quantities(f, static: bool, keys, units: dict, sl=None) -> Quantities:
    values = {}
    for key in keys:
        name = dataset_path(key, static)
        if name in f:
            values[key] = _read(f, name, units, sl)
    return Quantities(**values)


def _missing(path: Path, missing: list[str], why: str) -> ConfigError:
    more = f" (nor {', '.join('/' + m for m in missing[1:])})" if missing[1:] else ""
    return ConfigError(f"{path}: no dataset /{missing[0]}{more}; {why}")


def read_result(
    path,
    quantities: Iterable[str] | None = None,
    outputs: slice | Callable[[np.ndarray], slice] | None = None,
    *,
    dynamic: bool = False,
    check: bool = True,
    why: str = "it is not a result file of vivjax run",
) -> RunResult:
    """Read a result file into a :class:`RunResult`.

    ``quantities``: the names of :data:`~vivjax._io.results_file.QUANTITIES` to read of the
    time series (each must be in the file), None: all the file holds, ``()``: none (the
    attributes, time, arc lengths, statics, modes and checkpoint only). ``outputs``: the
    slice of outputs to read (default: all), or a function of all the output times that
    returns it (a time window). ``dynamic``: refuse a file without time
    series (a statics file). ``check``: refuse the partial file of a run
    (:func:`vivjax._io.files.check_complete_result`). ``why`` ends the message of a missing
    dataset.

    **Raises:** :class:`~vivjax._io.schema.ConfigError` (a :class:`vivjax._errors.UserError`)
    naming the file for a file that does not exist, is not HDF5, has no time series with
    ``dynamic`` or lacks a quantity asked for; :class:`vivjax._io.files.IncompleteResultError`
    for the partial file of a run (with ``check``).
    """
    path = Path(path)
    with open_hdf5(path, "result file", "HDF5 result file") as f:
        return _read_open(f, path, quantities, outputs, dynamic, check, why)


def _read_open(f, path, quantities, outputs, dynamic, check, why) -> RunResult:
    if dynamic and "time" not in f:
        raise ConfigError(f"{path}: not a dynamic result file of vivjax run (no /time)")
    if check:
        check_complete_result(path, f.attrs)
    has_time = "time" in f
    if quantities is None:
        keys = [k for k in QUANTITIES if has_time and dataset_path(k) in f]
    else:
        keys = list(quantities)
        unknown = [k for k in keys if k not in QUANTITIES]
        if unknown:
            raise ValueError(f"quantities: {unknown[0]!r} is not one of {', '.join(QUANTITIES)}")
        missing = [dataset_path(k) for k in keys if dataset_path(k) not in f]
        if missing:
            raise _missing(path, missing, why)
    root = "" if "nodes/arc_length" in f else "static/"
    arcs = [f"{root}{g}/arc_length" for g in ("nodes", "segments", "joints")]
    missing = [a for a in arcs if a not in f]
    if missing:
        raise _missing(path, missing, why)
    units: dict[str, str] = {}
    arc = ArcLengths(*(_read(f, a, units) for a in arcs))
    time = None
    first = 0
    sl = None
    if has_time:
        time = _read(f, "time", units)
        sl = outputs(time) if callable(outputs) else outputs
        if sl is not None:
            time = time[sl]
            first = range(f["time"].shape[0])[sl].start if f["time"].shape[0] else 0
    dyn = _quantities(f, False, keys, units, sl) if has_time else None
    static = _quantities(f, True, QUANTITIES, units) if "static" in f else None
    modes = None
    if "modes/frequency" in f:
        modes = ResultModes(
            *(_read(f, f"modes/{k}", units) for k in ("frequency", "damping_ratio", "shape"))
        )
    checkpoint = _checkpoint(f, units) if "checkpoint" in f else None
    a = f.attrs
    inputs = _attr(a, "inputs")
    return RunResult(
        path=path,
        config=_attr(a, "config", ""),
        config_format=_attr(a, "config_format", "toml"),
        vivjax_version=_attr(a, "vivjax_version", ""),
        created=_attr(a, "created", ""),
        arc_length=arc,
        time=time,
        dynamic=dyn,
        static=static,
        modes=modes,
        checkpoint=checkpoint,
        first_output=first,
        outputs=int(f["time"].shape[0]) if has_time else 0,
        incomplete=_attr(a, "incomplete"),
        inputs=json.loads(inputs) if inputs else {},
        config_dir=_attr(a, "config_dir"),
        sweep_case=_attr(a, "sweep_case"),
        units=units,
    )


def _checkpoint(f, units: dict) -> Checkpoint:
    g = f["checkpoint"]
    arrays: dict[str, Any] = {
        k: _read(f, f"checkpoint/{k}", units) if k in g else None
        for k in ("position", "velocity", "lift", "soil", "inline")
    }
    return Checkpoint(
        time=float(g.attrs.get("time", np.nan)),
        outputs=int(g.attrs.get("outputs", 0)),
        solver_steps=int(g.attrs.get("solver_steps", 0)),
        **arrays,
    )
