"""The validator of a record's file tree (:mod:`vivjax._io.record_tree`):
:func:`_check_tree` lists every schema problem as (path, message) pairs, checking the
attributes with the config engine's rules and the datasets' shapes, units and values.

Imports the config engine :mod:`vivjax._io.schema`, the format's rules
(:mod:`vivjax._io.record_rules`) and the tree (:mod:`vivjax._io.record_tree`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from vivjax._io.record_rules import (
    _DOF_REQUIRED,
    _DOFS,
    _ENV_ATTRS,
    _FLEX,
    _GAUGE_DATASETS,
    _MEASURED,
    _MODEL_DATASETS,
    _MODEL_KINDS,
    _PROFILE_UNITS,
    _RIGID,
    _ROOT_ATTRS,
    _RUN_DATASETS,
    _SCHEMA,
    _SCHEMA_VERSION,
    ENVIRONMENT_ATTRS,
    MODEL_ATTRS,
    ROOT_ATTRS,
    RUN_ATTRS,
)
from vivjax._io.record_tree import (
    _Add,
    _Dataset,
    _fmt,
    _Group,
    _join,
    _number,
    _show,
    _suggest,
    _text,
)
from vivjax._io.schema import Key, check_value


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
