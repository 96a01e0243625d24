"""Towing-tank records: the HDF5 format of measured tests, its validation, reading and writing.

A *record* holds one test campaign on one model in a towing tank: either a rigid cylinder on
springs (free cross-flow, free cross-flow and in-line, fixed, or driven in forced cross-flow
motion) or a flexible riser instrumented with accelerometers along its length. Each *run* is
one tow at one speed (or one current profile) with the time histories that were measured.
Calibration compares simulated runs with these measurements, so the format fixes the names,
shapes and SI units of everything in it; ``docs/records.md`` is the reference table.

File layout (HDF5, schema ``vivjax.record``, ``schema_version = 1``)::

    /                        attrs schema, schema_version, kind, facility, description
    /model                   attrs diameter, length, mass | mass_per_length, ...
    /model/sensor_arc_length (n_sensors,) m            flexible risers only
    /model/gauge_arc_length  (n_gauges,) m             flexible risers with strain gauges,
    /model/gauge_angle       (n_gauges,) rad           with gauge_radius (n_gauges,) m
                                                       optional (default diameter / 2)
    /model/tracking_arc_length (n_targets,) m          flexible risers, optical tracking
    /environment             attrs water_density, kinematic_viscosity
    /runs/<name>             attr tow_speed, or dataset current_profile (n, 2) "m, m/s";
                             optional attr window [t_start, t_end] s
                             optional attr inclination_deg (rigid cylinders, deg)
    /runs/<name>/time        (nt,) s, then any measured datasets (see ``Run``), each
                             with an optional attr noise_std (its noise level)

Forces are the hydrodynamic force on the model with its own inertia removed: drag along the
tow direction, lift cross-flow. Any measured dataset may be missing; a run uses what is there.

:func:`validate_record` lists every problem in a file, each message starting with its path in
the file; :func:`read_record` raises :class:`RecordError` with all of them;
:func:`write_record` validates first and writes atomically. The validator works on an
in-memory mirror of the file tree (``_Group``/``_Dataset``), so the CSV import
(:mod:`vivjax.io.record_csv`) checks what it read with the same rules.

The attributes of the root, ``/model``, ``/environment`` and each run are schemas of the
config engine (:data:`ROOT_ATTRS`, :data:`MODEL_ATTRS`, :data:`ENVIRONMENT_ATTRS`,
:data:`RUN_ATTRS`: :class:`vivjax.io.schema.Key` objects); the engine's checks decide what
a value may be, and its did-you-mean (:func:`vivjax.io.schema.suggest`) names the closest
known name of an unknown one.

Imports :mod:`vivjax.errors` and the config engine :mod:`vivjax.io.schema`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import uuid
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import h5py
import numpy as np

from vivjax.errors import UserError
from vivjax.io.schema import REQUIRED, Key, check_value, interval, positive, suggest

__all__ = [
    "ModelInfo",
    "Record",
    "RecordError",
    "Run",
    "read_record",
    "validate_record",
    "write_record",
]

_SCHEMA = "vivjax.record"
_SCHEMA_VERSION = 1
_RIGID = "rigid_cylinder"
_FLEX = "flexible_riser"
_KINDS = (_RIGID, _FLEX)
_BOTH = frozenset(_KINDS)
_DOFS = ("fixed", "cf", "cf_il", "forced_cf")
_PROFILE_UNITS = "m, m/s"

#: The root attributes (``schema`` and ``schema_version`` are checked against this
#: reader's format and version).
ROOT_ATTRS: dict[str, Key] = {
    "schema": Key("str", REQUIRED, "", "the format", choices=(_SCHEMA,)),
    "schema_version": Key("int", REQUIRED, "", "the version of the format"),
    "kind": Key("str", REQUIRED, "", "what was tested", choices=_KINDS),
    "facility": Key("str", REQUIRED, "", "where it was tested (may be empty)"),
    "description": Key("str", REQUIRED, "", "what was tested (may be empty)"),
}

#: The attributes of ``/model``; which of them are required is a rule of the kind and dof.
MODEL_ATTRS: dict[str, Key] = {
    "diameter": positive("diameter", "m"),
    "length": positive("length", "m"),
    "mass": positive("the moving mass", "kg", None),
    "mass_per_length": positive("mass per length", "kg/m", None),
    "dof": Key("str", None, "", "rigid cylinders: the degrees of freedom", choices=_DOFS),
    "stiffness_cf": positive("cross-flow spring stiffness", "N/m", None),
    "stiffness_il": positive("in-line spring stiffness", "N/m", None),
    "damping_ratio_cf": positive("cross-flow structural damping ratio", "1", None, False),
    "damping_ratio_il": positive("in-line structural damping ratio", "1", None, False),
    "bending_stiffness": positive("bending stiffness EI", "N m2", None),
    "axial_stiffness": positive("axial stiffness EA", "N", None),
    "top_tension": positive("effective tension at the top end", "N", None),
    "pretension": positive("pretension", "N", None),
    "roughness_kd": positive("relative roughness k/D", "1", None, False),
    "turbulence_intensity": positive("turbulence intensity", "1", None, False),
}

#: The record kinds each ``/model`` attribute belongs to.
_MODEL_KINDS: dict[str, frozenset[str]] = {
    name: frozenset({_RIGID})
    if name in ("dof", "stiffness_cf", "stiffness_il", "damping_ratio_cf", "damping_ratio_il")
    else frozenset({_FLEX})
    if name in ("bending_stiffness", "axial_stiffness", "top_tension", "pretension")
    else _BOTH
    for name in MODEL_ATTRS
}

#: The attributes of ``/environment``, both required.
ENVIRONMENT_ATTRS: dict[str, Key] = {
    "water_density": positive("water density", "kg/m3"),
    "kinematic_viscosity": positive("kinematic viscosity", "m2/s"),
}

#: The attributes of a run group (besides ``provenance_*``): ``tow_speed`` or a dataset
#: ``current_profile``, and the optional window calibration fits.
RUN_ATTRS: dict[str, Key] = {
    "tow_speed": positive("tow speed", "m/s", None, False),
    "window": interval("the span of the run that calibration fits, record time"),
    "inclination_deg": Key(
        "float",
        None,
        "deg",
        "rigid cylinders: angle of the cylinder axis from normal to the flow, in the plane of "
        "the axis and the tow direction (0: normal flow)",
        minimum=0.0,
        maximum=90.0,
        exclusive_maximum=True,
    ),
}

# Spring and damping attributes that a free direction of motion needs.
_DOF_REQUIRED = {
    "fixed": (),
    "forced_cf": (),
    "cf": ("stiffness_cf", "damping_ratio_cf"),
    "cf_il": ("stiffness_cf", "stiffness_il", "damping_ratio_cf", "damping_ratio_il"),
}
_ENV_ATTRS = tuple(ENVIRONMENT_ATTRS)
_ROOT_ATTRS = tuple(ROOT_ATTRS)

# Measured run datasets: name -> (units, per, kinds, long_name); per is "" (one value per
# sample), "sensor" (one column per accelerometer) or "gauge" (one per strain gauge).
_MEASURED: dict[str, tuple[str, str, frozenset[str], str]] = {
    "displacement_cf": ("m", "", frozenset({_RIGID}), "cross-flow displacement"),
    "displacement_il": ("m", "", frozenset({_RIGID}), "in-line displacement"),
    "force_drag": ("N", "", frozenset({_RIGID}), "hydrodynamic drag force"),
    "force_lift": ("N", "", frozenset({_RIGID}), "hydrodynamic lift force"),
    "forced_motion_cf": ("m", "", frozenset({_RIGID}), "imposed cross-flow motion"),
    "acceleration_cf": ("m/s2", "sensor", frozenset({_FLEX}), "cross-flow acceleration"),
    "acceleration_il": ("m/s2", "sensor", frozenset({_FLEX}), "in-line acceleration"),
    "axial_tension": ("N", "", frozenset({_FLEX}), "axial tension"),
    "strain": ("1", "gauge", frozenset({_FLEX}), "bending strain at the gauges"),
    "tracking_cf": ("m", "target", frozenset({_FLEX}), "cross-flow displacement of the targets"),
    "tracking_il": ("m", "target", frozenset({_FLEX}), "in-line displacement of the targets"),
}
# Strain-gauge datasets of /model (flexible risers): name -> (units, rule, long_name).
_GAUGE_DATASETS: dict[str, tuple[str, str, str]] = {
    "gauge_arc_length": ("m", "arc", "strain gauge arc length from the bottom end"),
    "gauge_radius": ("m", "positive", "strain gauge distance from the riser axis"),
    "gauge_angle": ("rad", "finite", "strain gauge angle from in-line towards cross-flow"),
}
_MODEL_DATASETS = ("sensor_arc_length", *_GAUGE_DATASETS, "tracking_arc_length")
_RUN_DATASETS = ("time", "current_profile", *_MEASURED)
_LONG_NAMES = {
    "time": "time",
    "current_profile": "current profile: depth below the surface, speed",
    "sensor_arc_length": "sensor arc length from the bottom end",
    **{name: spec[3] for name, spec in _MEASURED.items()},
    **{name: spec[2] for name, spec in _GAUGE_DATASETS.items()},
    "tracking_arc_length": "optical tracking target arc length from the bottom end",
}


class RecordError(UserError, ValueError):
    """A record (HDF5 file, CSV set or in-memory ``Record``) breaks the schema.

    ``problems`` holds one message per problem; the exception message lists them all, one
    per line, after a header line naming the source.
    """

    def __init__(self, source: object, problems: Iterable[str]) -> None:
        self.source = str(source)
        self.problems = tuple(problems)
        count = len(self.problems)
        header = f"invalid record {self.source} ({count} problem{'s' * (count != 1)}):"
        super().__init__("\n".join((header, *self.problems)))


def _frozen_array(value: Any) -> np.ndarray:
    array = np.array(value, dtype=np.float64)
    array.flags.writeable = False
    return array


def _fields_equal(a: Any, b: Any) -> bool:
    if type(a) is not type(b):
        return NotImplemented
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not (isinstance(x, np.ndarray) and isinstance(y, np.ndarray)):
                return False
            if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                return False
        elif x != y:
            return False
    return True


@dataclass(frozen=True, eq=False)
class ModelInfo:
    """The test model. SI units; ``None`` where the attribute is absent.

    Common: ``diameter`` (m), ``length`` (m), ``mass`` (kg, the moving mass) and/or
    ``mass_per_length`` (kg/m), optional ``roughness_kd`` and ``turbulence_intensity`` (1).
    Rigid cylinder: ``dof`` ("fixed", "cf", "cf_il", "forced_cf"), ``stiffness_cf``,
    ``stiffness_il`` (N/m), ``damping_ratio_cf``, ``damping_ratio_il`` (1).
    Flexible riser: ``bending_stiffness`` (N m2), ``axial_stiffness`` (N), ``top_tension``
    and/or ``pretension`` (N), ``sensor_arc_length`` (n_sensors,) m from the bottom end;
    strain gauges, where the riser has them: ``gauge_arc_length`` (n_gauges,) m from the
    bottom end, ``gauge_angle`` (n_gauges,) rad around the section from in-line (+x, the
    tow direction) towards cross-flow (+y), ``gauge_radius`` (n_gauges,) m from the axis
    (``None``: the outer radius, ``diameter / 2``; see :meth:`gauge_radii`); optical
    tracking targets, where the riser has them: ``tracking_arc_length`` (n_targets,) m.
    Arrays are float64 and read-only; equality compares array values.
    """

    diameter: float
    length: float
    mass: float | None = None
    mass_per_length: float | None = None
    dof: str | None = None
    stiffness_cf: float | None = None
    stiffness_il: float | None = None
    damping_ratio_cf: float | None = None
    damping_ratio_il: float | None = None
    bending_stiffness: float | None = None
    axial_stiffness: float | None = None
    top_tension: float | None = None
    pretension: float | None = None
    sensor_arc_length: np.ndarray | None = None
    roughness_kd: float | None = None
    turbulence_intensity: float | None = None
    gauge_arc_length: np.ndarray | None = None
    gauge_angle: np.ndarray | None = None
    gauge_radius: np.ndarray | None = None
    tracking_arc_length: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name, key in MODEL_ATTRS.items():
            value = getattr(self, name)
            if value is not None and key.kind == "float":
                object.__setattr__(self, name, float(value))
        for name in _MODEL_DATASETS:
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen_array(getattr(self, name)))

    def gauge_radii(self) -> np.ndarray | None:
        """(n_gauges,) m: ``gauge_radius``, or the outer radius ``diameter / 2`` for every
        gauge when it is not given; ``None`` without gauges."""
        if self.gauge_arc_length is None:
            return None
        if self.gauge_radius is not None:
            return np.array(self.gauge_radius)
        return np.full(self.gauge_arc_length.shape, 0.5 * self.diameter)

    __eq__ = _fields_equal


@dataclass(frozen=True, eq=False)
class Run:
    """One tow: its name, the flow, the sample times and what was measured.

    The flow is ``tow_speed`` (m/s) or ``current_profile`` (n, 2): depth below the mean
    water surface (m, increasing) and speed along the tow direction (m/s). ``time`` is
    (nt,) s. Measured arrays, ``None`` when not measured: ``displacement_cf``,
    ``displacement_il`` (nt,) m; ``force_drag``, ``force_lift`` (nt,) N (hydrodynamic, the
    model's inertia removed); ``forced_motion_cf`` (nt,) m; ``acceleration_cf``,
    ``acceleration_il`` (nt, n_sensors) m/s2; ``axial_tension`` (nt,) N; ``strain`` (nt,
    n_gauges) bending strain at the strain gauges (1, tension positive). NaN samples of the
    per-sensor arrays (``acceleration_*``, ``strain``, ``tracking_*``) are missing samples;
    ``tracking_cf``, ``tracking_il`` (nt, n_targets) m the cross-flow (y) and in-line (x)
    displacement of optical tracking targets from their rest position. Arrays are float64
    and read-only; equality compares array values.

    ``window`` ``(t_start, t_end)`` s, optional: the span of the run that calibration fits
    (steady state, whole cycles); ``noise_std`` optional, measured dataset name -> standard
    deviation of its measurement noise in the dataset's units (a float, or a tuple of one
    per sensor for per-sensor datasets). ``inclination_deg`` optional, rigid cylinders: the
    angle of the cylinder axis from normal to the flow (deg, 0 <= theta < 90; None: 0).
    """

    name: str
    time: np.ndarray
    tow_speed: float | None = None
    current_profile: np.ndarray | None = None
    window: tuple[float, float] | None = None
    noise_std: dict | None = None
    displacement_cf: np.ndarray | None = None
    displacement_il: np.ndarray | None = None
    force_drag: np.ndarray | None = None
    force_lift: np.ndarray | None = None
    forced_motion_cf: np.ndarray | None = None
    acceleration_cf: np.ndarray | None = None
    acceleration_il: np.ndarray | None = None
    axial_tension: np.ndarray | None = None
    strain: np.ndarray | None = None
    tracking_cf: np.ndarray | None = None
    tracking_il: np.ndarray | None = None
    inclination_deg: float | None = None

    def __post_init__(self) -> None:
        for name in _RUN_DATASETS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _frozen_array(value))
        if self.tow_speed is not None:
            object.__setattr__(self, "tow_speed", float(self.tow_speed))
        if self.window is not None:
            object.__setattr__(self, "window", tuple(float(x) for x in self.window))
        if self.inclination_deg is not None:
            object.__setattr__(self, "inclination_deg", float(self.inclination_deg))
        if self.noise_std is not None:
            noise = {}
            for name, value in dict(self.noise_std).items():
                array = np.asarray(value, dtype=np.float64)
                noise[name] = float(array) if array.ndim == 0 else tuple(array.tolist())
            object.__setattr__(self, "noise_std", noise or None)

    @property
    def measured(self) -> dict[str, np.ndarray]:
        """The measured arrays that are present, by dataset name (time excluded)."""
        return {name: getattr(self, name) for name in _MEASURED if getattr(self, name) is not None}

    __eq__ = _fields_equal


@dataclass(frozen=True, eq=False)
class Record:
    """One test campaign on one model: what :func:`read_record` returns.

    ``kind`` is "rigid_cylinder" or "flexible_riser"; ``water_density`` kg/m3,
    ``kinematic_viscosity`` m2/s; ``runs`` in file order.
    """

    kind: str
    facility: str
    description: str
    model: ModelInfo
    water_density: float
    kinematic_viscosity: float
    runs: tuple[Run, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "runs", tuple(self.runs))
        object.__setattr__(self, "water_density", float(self.water_density))
        object.__setattr__(self, "kinematic_viscosity", float(self.kinematic_viscosity))
        if not isinstance(self.model, ModelInfo):
            raise TypeError(f"Record.model must be a ModelInfo, got {type(self.model).__name__}")
        for run in self.runs:
            if not isinstance(run, Run):
                raise TypeError(f"Record.runs must hold Run objects, got {type(run).__name__}")

    def run(self, name: str) -> Run:
        """The run called ``name``; ``KeyError`` listing the names if there is none."""
        for run in self.runs:
            if run.name == name:
                return run
        raise KeyError(f"no run {name!r}; runs: {', '.join(r.name for r in self.runs)}")

    __eq__ = _fields_equal


# --- An in-memory mirror of the file tree, so one validator serves HDF5, Record and CSV. ---


@dataclass
class _Dataset:
    shape: tuple[int, ...]
    dtype: np.dtype
    data: np.ndarray | None  # None when the data are not real numbers
    attrs: dict[str, Any]


@dataclass
class _Group:
    attrs: dict[str, Any]
    members: dict[str, _Group | _Dataset | str]  # str: something else, described


_UNREADABLE = object()
_Add = Callable[[str, str], None]


def _text(value: Any) -> str | None:
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    if isinstance(value, bytes):
        try:
            return value.decode("utf-8")
        except UnicodeDecodeError:
            return None
    return value if isinstance(value, str) else None


def _number(value: Any) -> float | None:
    if isinstance(value, np.ndarray) and value.size == 1 and value.dtype.kind in "iuf":
        value = value.reshape(()).item()
    if isinstance(value, bool | np.bool_):
        return None
    if isinstance(value, int | float | np.integer | np.floating):
        return float(value)
    return None


def _show(value: Any) -> str:
    if isinstance(value, np.ndarray | np.generic):
        value = value.tolist()
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _fmt(x: float) -> str:
    return repr(float(x))


def _suggest(name: str, candidates: Iterable[str]) -> str:
    return suggest(name, list(candidates), cutoff=0.7)


def _join(path: str, name: str) -> str:
    return f"/{name}" if path == "/" else f"{path}/{name}"


def _rule_words(key: Key) -> str:
    """The bounds of a number key as a record message says them (``> 0``, ``>= 0``)."""
    if key.minimum is None:
        return "a finite number"
    words = f"{'>' if key.exclusive_minimum else '>='} {key.minimum:g}"
    if key.maximum is not None:
        words += f" and {'<' if key.exclusive_maximum else '<='} {key.maximum:g}"
    return words


def _check_number(path: str, attrs: Mapping, name: str, key: Key, add: _Add) -> float | None:
    """Check a numeric attribute that is present against its :class:`Key`; return it when
    the engine accepts it."""
    value = attrs[name]
    x = _number(value)
    if x is None:
        add(path, f"attribute {name!r} must be a number, got {_show(value)}")
        return None
    if not math.isfinite(x):
        add(path, f"attribute {name!r} is {x}; it must be a finite number")
        return None
    checked, problem = check_value(key, x, [name])
    if problem:
        add(path, f"attribute {name!r} must be {_rule_words(key)}, got {_fmt(x)}")
        return None
    return checked


def _check_text(path: str, attrs: Mapping, name: str, add: _Add, allowed=None) -> str | None:
    if name not in attrs:
        what = "one of " + ", ".join(map(repr, allowed)) if allowed else "a string"
        add(path, f"missing attribute {name!r} ({what})")
        return None
    text = _text(attrs[name])
    if text is None:
        add(path, f"attribute {name!r} must be a string, got {_show(attrs[name])}")
        return None
    if allowed is not None and text not in allowed:
        add(
            path, f"attribute {name!r} is {text!r}; expected one of {', '.join(map(repr, allowed))}"
        )
        return None
    return text


def _member(group: _Group, path: str, name: str, want: type, add: _Add, why: str):
    """The member ``name`` when it is of type ``want``; reports it missing (with ``why``)."""
    obj = group.members.get(name)
    sub = _join(path, name)
    if obj is None:
        if why:
            add(sub, f"missing {'group' if want is _Group else 'dataset'} ({why})")
        return None
    if not isinstance(obj, want):
        found = (
            obj if isinstance(obj, str) else "a group" if isinstance(obj, _Group) else "a dataset"
        )
        add(sub, f"expected a {'group' if want is _Group else 'dataset'}, found {found}")
        return None
    return obj


def _check_units(path: str, ds: _Dataset, expected: str, add: _Add) -> None:
    if "units" not in ds.attrs:
        add(path, f"missing 'units' attribute (expected {expected!r})")
        return
    text = _text(ds.attrs["units"])
    if text is not None and expected == _PROFILE_UNITS:
        text = ", ".join(part.strip() for part in text.split(","))
    if text != expected:
        got = repr(text) if text is not None else _show(ds.attrs["units"])
        add(path, f"units {got}, expected {expected!r}")


def _check_array(
    path: str, ds: _Dataset, units: str, add: _Add, allow_nan: bool = False
) -> np.ndarray | None:
    """Units, real dtype and finiteness (NaN allowed, as missing samples, with
    ``allow_nan``); returns the data when they are real numbers."""
    _check_units(path, ds, units, add)
    if ds.data is None or ds.dtype.kind not in "iuf":
        add(path, f"expected real numbers, got dtype {ds.dtype}")
        return None
    data = np.asarray(ds.data)
    bad = np.isinf(data) if allow_nan else ~np.isfinite(data)
    if bad.any():
        n_nan = int(np.isnan(data).sum())
        n_inf = int(bad.sum()) - n_nan
        parts = [f"{n_nan} NaN"] * bool(n_nan) + [f"{n_inf} inf"] * bool(n_inf)
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        where = first[0] if len(first) == 1 else first
        add(path, f"contains {' and '.join(parts)} value(s), first at index {where}")
    return data


#: the prefix of the attributes that say how a record was made (``vivjax record import``:
#: its steps, their parameters and what they found); kept on the root and on runs, unchecked
PROVENANCE_PREFIX = "provenance_"


def _check_unknown_attrs(
    path: str, attrs: Mapping, known: Iterable[str], add: _Add, provenance: bool = False
) -> None:
    known = list(known)
    for name in attrs:
        if isinstance(name, bytes):  # a damaged file can hold names that are not text
            name = name.decode("utf-8", errors="replace")
        if provenance and name.startswith(PROVENANCE_PREFIX):
            continue
        if name not in known and not name.startswith("_"):  # "_": netCDF/HDF5 internals
            add(path, f"unknown attribute {name!r}{_suggest(name, known)}")


def _check_tree(root: _Group) -> list[tuple[str, str]]:
    """Every schema problem in ``root`` as (path, message) pairs."""
    problems: list[tuple[str, str]] = []

    def add(path: str, text: str) -> None:
        problems.append((path, text))

    attrs = root.attrs
    if "schema" not in attrs:
        add("/", f"missing attribute 'schema' (expected {_SCHEMA!r})")
    elif _text(attrs["schema"]) != _SCHEMA:
        add("/", f"attribute 'schema' is {_show(attrs['schema'])}; expected {_SCHEMA!r}")
    if "schema_version" not in attrs:
        add("/", f"missing attribute 'schema_version' (expected {_SCHEMA_VERSION})")
    else:
        version = _number(attrs["schema_version"])
        if version != _SCHEMA_VERSION:
            add(
                "/",
                f"unsupported schema_version {_show(attrs['schema_version'])}; this reader "
                f"reads schema_version {_SCHEMA_VERSION}",
            )
    kind = _check_text("/", attrs, "kind", add, ROOT_ATTRS["kind"].choices)
    _check_text("/", attrs, "facility", add)
    _check_text("/", attrs, "description", add)
    _check_unknown_attrs("/", attrs, _ROOT_ATTRS, add, provenance=True)
    for name, obj in root.members.items():
        if name not in ("model", "environment", "runs"):
            what = "group" if isinstance(obj, _Group) else "dataset"
            add(f"/{name}", f"unknown {what}{_suggest(name, ('model', 'environment', 'runs'))}")

    model = _member(root, "/", "model", _Group, add, "attributes of the test model")
    dof, length, n_sensors, n_gauges, n_targets = None, None, None, None, None
    if model is not None:
        dof, length, n_sensors, n_gauges, n_targets = _check_model(model, kind, add)

    env = _member(root, "/", "environment", _Group, add, "water_density, kinematic_viscosity")
    if env is not None:
        for name in _ENV_ATTRS:
            if name not in env.attrs:
                add("/environment", f"missing attribute {name!r}")
            else:
                _check_number("/environment", env.attrs, name, ENVIRONMENT_ATTRS[name], add)
        _check_unknown_attrs("/environment", env.attrs, _ENV_ATTRS, add)
        for name in env.members:
            add(f"/environment/{name}", "unknown member (environment has attributes only)")

    runs = _member(root, "/", "runs", _Group, add, "one group per run")
    if runs is not None:
        _check_unknown_attrs("/runs", runs.attrs, (), add)
        if not runs.members:
            add("/runs", "no runs (a record needs at least one run group)")
        for name in runs.members:
            run = _member(runs, "/runs", name, _Group, add, "")
            if run is not None:
                counts = {"sensor": n_sensors, "gauge": n_gauges, "target": n_targets}
                have = {
                    "gauge": model is not None and "gauge_arc_length" in model.members,
                    "target": model is not None and "tracking_arc_length" in model.members,
                }
                _check_run(f"/runs/{name}", run, kind, dof, counts, have, add)
    return problems


def _check_model(model: _Group, kind: str | None, add: _Add):
    path = "/model"
    attrs = model.attrs
    values: dict[str, Any] = {}
    for name in attrs:
        if name.startswith("_"):
            continue
        key = MODEL_ATTRS.get(name)
        if key is None:
            add(path, f"unknown attribute {name!r}{_suggest(name, MODEL_ATTRS)}")
        elif kind is not None and kind not in _MODEL_KINDS[name]:
            add(path, f"attribute {name!r} is not part of a {kind} record")
        elif key.kind == "str":
            values[name] = _check_text(path, attrs, name, add, key.choices)
        else:
            values[name] = _check_number(path, attrs, name, key, add)

    def require(*names: str, why: str = "") -> None:
        if not any(name in attrs for name in names):
            listed = " or ".join(repr(n) for n in names)
            add(path, f"missing attribute {listed}{f' ({why})' if why else ''}")

    require("diameter")
    require("length")
    require("mass", "mass_per_length", why="the moving mass in kg or the mass per length in kg/m")
    dof: str | None = values.get("dof")
    if kind == _RIGID:
        require("dof", why="one of " + ", ".join(map(repr, _DOFS)))
        for name in () if dof is None else _DOF_REQUIRED.get(dof, ()):
            require(name, why=f"dof {dof!r} moves in that direction")
    elif kind == _FLEX:
        require("bending_stiffness")
        require("axial_stiffness")
        require("top_tension", "pretension")
    length = values.get("length")

    n_sensors = None
    for name in model.members:
        if name not in _MODEL_DATASETS:
            add(f"{path}/{name}", f"unknown member{_suggest(name, _MODEL_DATASETS)}")
    if kind == _RIGID:
        for name in _MODEL_DATASETS:
            if name in model.members:
                add(f"{path}/{name}", f"dataset not part of a {_RIGID} record")
        return dof, length, None, None, None
    n_gauges = _check_gauges(model, length, add)
    n_targets = _check_targets(model, length, add)
    sub = f"{path}/sensor_arc_length"
    why = "arc length of each sensor from the bottom end, m" if kind == _FLEX else ""
    ds = _member(model, path, "sensor_arc_length", _Dataset, add, why)
    if ds is not None:
        data = _check_array(sub, ds, "m", add)
        if data is not None:
            if data.ndim != 1 or data.size < 1:
                add(sub, f"expected shape (n_sensors,) with n_sensors >= 1, got {data.shape}")
            else:
                n_sensors = data.size
                if length is not None:
                    outside = np.flatnonzero((data < 0) | (data > length))
                    if outside.size:
                        i = outside[0]
                        add(
                            sub,
                            f"{outside.size} arc length(s) outside [0, length] = "
                            f"[0, {_fmt(length)}] m, first {_fmt(data[i])} at index {i}",
                        )
    return dof, length, n_sensors, n_gauges, n_targets


def _check_targets(model: _Group, length: float | None, add: _Add) -> int | None:
    """``/model/tracking_arc_length`` (n_targets,) m in [0, length], where present."""
    sub = "/model/tracking_arc_length"
    ds = _member(model, "/model", "tracking_arc_length", _Dataset, add, "")
    data = None if ds is None else _check_array(sub, ds, "m", add)
    if data is None:
        return None
    if data.ndim != 1 or data.size < 1:
        add(sub, f"expected shape (n_targets,) with n_targets >= 1, got {data.shape}")
        return None
    if length is not None and np.all(np.isfinite(data)):
        bad = np.flatnonzero((data < 0) | (data > length))
        if bad.size:
            i = int(bad[0])
            add(
                sub,
                f"{bad.size} arc length(s) outside [0, length] = [0, {_fmt(length)}] m, "
                f"first {_fmt(data[i])} at index {i}",
            )
    return data.size


def _check_gauges(model: _Group, length: float | None, add: _Add) -> int | None:
    """The strain-gauge datasets of /model: ``gauge_arc_length`` (in [0, length]) and
    ``gauge_angle`` together, ``gauge_radius`` (> 0) optional, all (n_gauges,). Returns
    n_gauges, or None without gauges (or when it cannot be told)."""
    path = "/model"
    present = [name for name in _GAUGE_DATASETS if name in model.members]
    if not present:
        return None
    for name in ("gauge_arc_length", "gauge_angle"):
        if name not in model.members:
            _, _, why = _GAUGE_DATASETS[name]
            add(f"{path}/{name}", f"missing dataset ({why}; strain gauges need it)")
    n_gauges = None
    for name in present:
        units, rule, _ = _GAUGE_DATASETS[name]
        sub = f"{path}/{name}"
        ds = _member(model, path, name, _Dataset, add, "")
        data = None if ds is None else _check_array(sub, ds, units, add)
        if data is None:
            continue
        if data.ndim != 1 or data.size < 1 or n_gauges not in (None, data.size):
            expected = "(n_gauges,)" + (f" = {(n_gauges,)}" if n_gauges else "")
            add(sub, f"expected shape {expected} with n_gauges >= 1, got {data.shape}")
            continue
        if name == "gauge_arc_length":
            n_gauges = data.size
        if not np.all(np.isfinite(data)):
            continue
        bad = np.zeros(data.shape, dtype=bool)
        what = ""
        if rule == "positive":
            bad, what = data <= 0, "radius (radii) <= 0"
        elif rule == "arc" and length is not None:
            bad = (data < 0) | (data > length)
            what = f"arc length(s) outside [0, length] = [0, {_fmt(length)}] m"
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            add(sub, f"{int(bad.sum())} {what}, first {_fmt(data[i])} at index {i}")
    return n_gauges


def _check_run(path: str, run: _Group, kind, dof, counts, have: dict, add: _Add) -> None:
    attrs = run.attrs
    _check_unknown_attrs(path, attrs, RUN_ATTRS, add, provenance=True)
    if "tow_speed" in attrs:
        _check_number(path, attrs, "tow_speed", RUN_ATTRS["tow_speed"], add)
    if "window" in attrs:
        _check_window(path, attrs["window"], add)
    if "inclination_deg" in attrs:
        if kind is not None and kind != _RIGID:
            add(path, f"attribute 'inclination_deg' is not part of a {kind} record")
        else:
            _check_number(path, attrs, "inclination_deg", RUN_ATTRS["inclination_deg"], add)

    for name, obj in run.members.items():
        if name not in _RUN_DATASETS:
            what = "group" if isinstance(obj, _Group) else "dataset"
            add(f"{path}/{name}", f"unknown {what}{_suggest(name, _RUN_DATASETS)}")

    nt = None
    time = _member(run, path, "time", _Dataset, add, "every run needs its sample times, s")
    if time is not None:
        data = _check_array(f"{path}/time", time, "s", add)
        if data is not None:
            if data.ndim != 1 or data.size < 2:
                add(f"{path}/time", f"expected shape (nt,) with nt >= 2, got {data.shape}")
            else:
                nt = data.size
                _check_increasing(f"{path}/time", data, "time", add)

    has_speed = "tow_speed" in attrs
    has_profile = "current_profile" in run.members
    if not has_speed and not has_profile:
        add(path, "neither attribute 'tow_speed' nor dataset 'current_profile' (give one)")
    elif has_speed and has_profile:
        add(path, "both attribute 'tow_speed' and dataset 'current_profile' (give only one)")
    profile = _member(run, path, "current_profile", _Dataset, add, "")
    if profile is not None:
        sub = f"{path}/current_profile"
        data = _check_array(sub, profile, _PROFILE_UNITS, add)
        if data is not None:
            if data.ndim != 2 or data.shape[1] != 2 or data.shape[0] < 1:
                add(sub, f"expected shape (n, 2) of depth/speed pairs, got {data.shape}")
            else:
                depth = data[:, 0]
                if (depth < 0).any():
                    add(sub, "depths (column 0) must be >= 0 m below the mean water surface")
                _check_increasing(sub, depth, "depth", add)

    for name, (units, per, kinds, _) in _MEASURED.items():
        sub = f"{path}/{name}"
        ds = _member(run, path, name, _Dataset, add, "")
        if ds is None:
            continue
        if kind is not None and kind not in kinds:
            add(sub, f"dataset not part of a {kind} record")
            continue
        if per == "gauge" and not have["gauge"]:
            add(sub, "strain without gauges: /model needs gauge_arc_length and gauge_angle")
            continue
        if per == "target" and not have["target"]:
            add(sub, "tracking without targets: /model needs tracking_arc_length")
            continue
        per_sensor = bool(per)
        n_sensors = counts.get(per)
        count = {"sensor": "n_sensors", "gauge": "n_gauges", "target": "n_targets"}.get(per)
        if name == "forced_motion_cf" and dof is not None and dof != "forced_cf":
            add(sub, f"imposed motion in a record with dof {dof!r} (only 'forced_cf' has one)")
            continue
        _check_array(sub, ds, units, add, allow_nan=per_sensor)
        shape = ds.shape
        if "noise_std" in ds.attrs:
            _check_noise(sub, ds.attrs["noise_std"], per_sensor, n_sensors, units, add)
        if per_sensor:
            ok = len(shape) == 2 and nt in (None, shape[0]) and n_sensors in (None, shape[1])
            if not ok:
                expected = f"(nt, {count})"
                if nt is not None and n_sensors is not None:
                    expected += f" = {(nt, n_sensors)}"
                add(sub, f"expected shape {expected}, got {shape}")
        elif len(shape) != 1 or nt not in (None, shape[0]):
            expected = "(nt,)" + (f" = {(nt,)}" if nt is not None else "")
            add(sub, f"expected shape {expected}, got {shape}")
    if dof == "forced_cf" and kind == _RIGID and "forced_motion_cf" not in run.members:
        add(f"{path}/forced_motion_cf", "missing; dof 'forced_cf' runs need the imposed motion, m")


def _check_window(path: str, value: Any, add: _Add) -> None:
    """A run's ``window``: the engine's interval, [t_start, t_end] with t_start < t_end (s)."""
    plain = value.tolist() if isinstance(value, np.ndarray | np.generic) else value
    _, problem = check_value(RUN_ATTRS["window"], plain, ["window"])
    if problem:
        add(
            path,
            f"attribute 'window' must be [t_start, t_end] in s with t_start < t_end, "
            f"got {_show(value)}",
        )


def _check_noise(path: str, value: Any, per_sensor: bool, n_sensors, units: str, add) -> None:
    """A dataset's ``noise_std``: finite and >= 0, one number (or one per sensor)."""
    try:
        x = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        x = None
    shapes = [(), (1,)] + ([(n_sensors,)] if per_sensor and n_sensors is not None else [])
    if x is None or x.shape not in shapes or not np.all(np.isfinite(x)) or np.any(x < 0):
        what = "one number" + (" or one per sensor" if per_sensor else "")
        add(
            path,
            f"attribute 'noise_std' must be {what}, finite and >= 0 ({units}), got {_show(value)}",
        )


def _check_increasing(path: str, values: np.ndarray, what: str, add: _Add) -> None:
    steps = np.flatnonzero(np.diff(values) <= 0)
    if steps.size:
        i = steps[0] + 1
        add(
            path,
            f"{what} not strictly increasing at {steps.size} place(s), first at index {i}: "
            f"{_fmt(values[i])} after {_fmt(values[i - 1])}",
        )


def _format(problems: Iterable[tuple[str, str]]) -> list[str]:
    return [f"{path}: {text}" for path, text in problems]


# --- HDF5 <-> tree <-> Record ---------------------------------------------------------------


def _load_group(group: h5py.Group) -> _Group:
    attrs: dict[str, Any] = {}
    for name in group.attrs:
        try:
            attrs[name] = group.attrs[name]
        except Exception:  # an attribute h5py cannot convert: report it, do not crash
            attrs[name] = _UNREADABLE
    members: dict[str, _Group | _Dataset | str] = {}
    for name in group:
        try:
            obj = group[name]
        except Exception:
            members[name] = "a broken link"
            continue
        if isinstance(obj, h5py.Group):
            members[name] = _load_group(obj)
        elif isinstance(obj, h5py.Dataset):
            shape = obj.shape if obj.shape is not None else ()
            data = np.asarray(obj[()]) if obj.dtype.kind in "biuf" else None
            ds_attrs = {
                key: obj.attrs[key]
                for key in ("units", "long_name", "noise_std")
                if key in obj.attrs
            }
            members[name] = _Dataset(tuple(shape), obj.dtype, data, ds_attrs)
        else:
            members[name] = f"a {type(obj).__name__}"
    return _Group(attrs, members)


def _load_and_check(path: Path) -> tuple[_Group | None, list[str]]:
    if not path.exists():
        return None, [f"/: no such file: {path}"]
    try:
        is_hdf5 = path.is_file() and h5py.is_hdf5(path)
    except OSError:
        is_hdf5 = False
    if not is_hdf5:
        return None, [f"/: not an HDF5 file: {path}"]
    try:
        with h5py.File(path, "r") as f:
            root = _load_group(f)
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as error:
        # h5py raises these for a damaged file (a corrupted header, datatype or heap)
        what = str(error).splitlines()[0] if str(error) else type(error).__name__
        return None, [f"/: cannot read the HDF5 file {path} (damaged?): {what}"]
    return root, _format(_check_tree(root))


def _record_from_tree(root: _Group) -> Record:
    """Build a Record from a tree that passed :func:`_check_tree`.

    The check has established the layout (groups, datasets of real numbers, the required
    attributes as text and numbers), so the casts below only tell the type checker so.
    """
    model = cast(_Group, root.members["model"])
    values: dict[str, Any] = {}
    for name, key in MODEL_ATTRS.items():
        if name in model.attrs:
            raw = model.attrs[name]
            values[name] = _text(raw) if key.kind == "str" else _number(raw)
    for name in _MODEL_DATASETS:
        if name in model.members:
            values[name] = cast(_Dataset, model.members[name]).data
    env = cast(_Group, root.members["environment"])
    runs = []
    for name, member in cast(_Group, root.members["runs"]).members.items():
        group = cast(_Group, member)
        datasets = cast(dict[str, _Dataset], group.members)
        arrays: dict[str, Any] = {key: ds.data for key, ds in datasets.items()}
        speed = _number(group.attrs["tow_speed"]) if "tow_speed" in group.attrs else None
        window = group.attrs.get("window")
        incline = group.attrs.get("inclination_deg")
        flat = {
            key: np.asarray(ds.attrs["noise_std"], dtype=np.float64).reshape(-1)
            for key, ds in datasets.items()
            if "noise_std" in ds.attrs
        }
        noise = {k: float(v[0]) if v.size == 1 else v for k, v in flat.items()}
        runs.append(
            Run(
                name=name,
                tow_speed=speed,
                window=window,
                noise_std=noise or None,
                inclination_deg=None if incline is None else _number(incline),
                **arrays,
            )
        )
    return Record(
        kind=cast(str, _text(root.attrs["kind"])),
        facility=cast(str, _text(root.attrs["facility"])),
        description=cast(str, _text(root.attrs["description"])),
        model=ModelInfo(**values),
        water_density=cast(float, _number(env.attrs["water_density"])),
        kinematic_viscosity=cast(float, _number(env.attrs["kinematic_viscosity"])),
        runs=tuple(runs),
    )


def _array_dataset(data: Any, units: str, name: str) -> _Dataset:
    array = np.asarray(data)
    attrs = {"units": units, "long_name": _LONG_NAMES.get(name, name)}
    return _Dataset(array.shape, array.dtype, array, attrs)


def _tree_from_record(record: Record) -> tuple[_Group, list[str]]:
    problems: list[str] = []
    root_attrs = {"schema": _SCHEMA, "schema_version": np.int64(_SCHEMA_VERSION)}
    for name in ("kind", "facility", "description"):
        if getattr(record, name) is not None:
            root_attrs[name] = getattr(record, name)
    model_attrs = {}
    model_members: dict[str, Any] = {}
    for name in MODEL_ATTRS:
        value = getattr(record.model, name)
        if value is not None:
            model_attrs[name] = value
    for name in _MODEL_DATASETS:
        if getattr(record.model, name) is not None:
            units = _GAUGE_DATASETS[name][0] if name in _GAUGE_DATASETS else "m"  # arc: m
            model_members[name] = _array_dataset(getattr(record.model, name), units, name)
    env_attrs = {
        "water_density": record.water_density,
        "kinematic_viscosity": record.kinematic_viscosity,
    }
    runs: dict[str, Any] = {}
    for run in record.runs:
        if not run.name or "/" in run.name or run.name in (".", ".."):
            problems.append(f"/runs/{run.name}: invalid run name {run.name!r} (no '/', not empty)")
            continue
        if run.name in runs:
            problems.append(f"/runs/{run.name}: two runs share the name {run.name!r}")
            continue
        datasets = {"time": _array_dataset(run.time, "s", "time")}
        if run.current_profile is not None:
            datasets["current_profile"] = _array_dataset(
                run.current_profile, _PROFILE_UNITS, "current_profile"
            )
        for name, data in run.measured.items():
            datasets[name] = _array_dataset(data, _MEASURED[name][0], name)
        for name, value in (run.noise_std or {}).items():
            if name not in datasets or name not in _MEASURED:
                problems.append(
                    f"/runs/{run.name}: noise_std of {name!r}, which the run does not measure"
                )
                continue
            datasets[name].attrs["noise_std"] = np.asarray(value, dtype=np.float64)
        attrs: dict[str, Any] = {} if run.tow_speed is None else {"tow_speed": run.tow_speed}
        if run.window is not None:
            attrs["window"] = np.asarray(run.window, dtype=np.float64)
        if run.inclination_deg is not None:
            attrs["inclination_deg"] = run.inclination_deg
        members: dict[str, _Group | _Dataset | str] = dict(datasets)
        runs[run.name] = _Group(attrs, members)
    root = _Group(
        root_attrs,
        {
            "model": _Group(model_attrs, model_members),
            "environment": _Group(env_attrs, {}),
            "runs": _Group({}, runs),
        },
    )
    return root, problems


def _write_group(h5: h5py.Group, group: _Group) -> None:
    for name, value in group.attrs.items():
        h5.attrs[name] = value
    for name, obj in group.members.items():
        if isinstance(obj, _Group):
            # Track creation order so runs come back in the order they were written.
            _write_group(h5.create_group(name, track_order=True), obj)
        else:
            obj = cast(_Dataset, obj)  # the trees written hold groups and datasets only
            ds = h5.create_dataset(name, data=obj.data)
            for key, value in obj.attrs.items():
                ds.attrs[key] = value
    # Time as a dimension scale of each run, so xarray (h5netcdf) sees a shared time axis.
    # Per-sensor arrays stay unlabeled: h5netcdf refuses a mix of labeled and unlabeled axes,
    # and a sensor scale would have to live in the run group (netCDF scopes dimensions by
    # group), which the schema does not allow.
    if "time" in group.members and isinstance(group.members["time"], _Dataset):
        time = h5["time"]
        time.make_scale("time")
        for name, spec in _MEASURED.items():
            if name in h5 and not spec[1]:
                h5[name].dims[0].attach_scale(time)


# --- Public API ---------------------------------------------------------------------------


def validate_record(path: str | os.PathLike) -> list[str]:
    """Every schema problem in the HDF5 record at ``path``; ``[]`` when it is valid.

    Each message starts with the path in the file it concerns ("/" for the file itself),
    e.g. ``/runs/u1.2/displacement_cf: expected shape (nt,) = (2000,), got (1999,)``.
    Never raises for a bad file: a missing or non-HDF5 file is reported as a problem.
    """
    return _load_and_check(Path(path))[1]


def read_record(path: str | os.PathLike) -> Record:
    """Read and validate the HDF5 record at ``path``.

    Returns the :class:`Record`, arrays as float64. Raises ``FileNotFoundError`` when there
    is no such file and :class:`RecordError` listing every problem when it breaks the schema.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no record file {path}")
    root, problems = _load_and_check(path)
    if problems or root is None:  # no tree comes without a problem saying why
        raise RecordError(path, problems)
    return _record_from_tree(root)


def write_record(path: str | os.PathLike, record: Record) -> None:
    """Write ``record`` to ``path`` in the schema, with units on every dataset.

    The record is validated first (:class:`RecordError` lists every problem, nothing is
    written). The file is written to a temporary name in the same folder and moved into
    place with ``os.replace``, so readers never see a half-written file and an existing
    file is kept when writing fails. ``read_record(path) == record`` afterwards.
    """
    path = Path(path)
    root, problems = _tree_from_record(record)
    _write_tree(path, root, problems)


def _write_tree(path: Path, root: _Group, problems: list[str] | None = None) -> None:
    """Validate the tree ``root`` and write it atomically to ``path`` (``write_record``;
    the CSV import adds its provenance attributes to the tree first)."""
    problems = list(problems or []) + _format(_check_tree(root))
    if problems:
        raise RecordError(f"{path} (not written)", problems)
    temporary = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp")
    try:
        with h5py.File(temporary, "x") as f:
            _write_group(f, root)
        with open(temporary, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
