"""The calibration config's rules between keys and its validation: a record to fit, a
coefficient to fit whose table is sound (:func:`parameter_spec`), the lift model each
fitted lift coefficient needs, the axes of the tables against the lift model, the loss
terms, channels and weights; :func:`validate_calibration_config` reports every problem of
a config at once, one line each naming the key (:class:`CalibrationConfigError`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from vivjax._io.build import unsupplied_axes
from vivjax._io.schema import INVALID, ConfigError, Table, check, freeze, sound
from vivjax._io.tables import resolve_coefficient
from vivjax._physics.coefficients import AXIS_NAMES, COEFFICIENT_KEYS
from vivjax.calibration._config_schema import ALL_TERMS, SCHEMA
from vivjax.calibration._parameters import (
    EXCITATION_CURVE_KEYS,
    LIFT_CONSTANT_KEYS,
    LIFT_TABLE_GROUPS,
    LIFT_TABLE_KEYS,
    ParameterSpec,
)

__all__ = ["CalibrationConfigError", "parameter_spec", "validate_calibration_config"]


class CalibrationConfigError(ConfigError):
    """A calibration or synth config, or the records it names, cannot be used.

    A :class:`vivjax._io.schema.ConfigError`: ``problems`` holds one line per problem and the
    message lists them all, one per line.
    """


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


def _rules(sec: dict, raw, base_dir: Path, add) -> tuple[ParameterSpec, ...]:
    """The rules between keys, on the tables and keys that are sound (:func:`sound`);
    returns the parameter specs."""
    cal_raw = raw.get("calibration") if isinstance(raw, dict) else None
    if sound(sec["records"]) and not sec["records"]:
        add("calibration.records = []: list at least one record file (relative to the config)")
    if isinstance(cal_raw, dict) and cal_raw.get("parameters", {}) == {}:
        add(
            "calibration.parameters: no coefficient to fit; add a table "
            "[calibration.parameters.drag_normal] (keys: initial, reynolds, bounds, free, "
            "transform)"
        )
    specs = []
    for key, p in sec["parameters"].items():
        if not sound(p):
            continue
        spec = parameter_spec(key, p, add)
        if spec is not None:
            specs.append(spec)
    hydro = sec["hydrodynamics"]
    if sound(hydro):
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
    loss = sec["loss"]
    if sound(loss):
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
) -> tuple[Table, tuple[ParameterSpec, ...]]:
    """Check a calibration config given as plain data: ``(data with defaults, parameter
    specs)``; ``data["calibration"]["parameters"]`` holds the parameters given only. The
    data is read-only (:func:`vivjax._io.schema.freeze`; :func:`~vivjax._io.schema.to_dict`
    gives a plain copy).

    **Raises:** :class:`CalibrationConfigError` listing every problem: the keys of every
    table, and the rules of each table that is valid on its own.
    """
    data, problems = check(SCHEMA, raw)
    cal = data.get("calibration") if isinstance(data, dict) else INVALID
    if not isinstance(cal, dict):
        raise CalibrationConfigError(problems, source)
    given = (raw.get("calibration") or {}).get("parameters")
    if isinstance(cal["parameters"], dict) and isinstance(given, dict):
        cal["parameters"] = {k: v for k, v in cal["parameters"].items() if k in given}
    else:
        cal["parameters"] = {}
    specs = _rules(cal, raw, Path(base_dir), problems.append)
    if problems:
        raise CalibrationConfigError(problems, source)
    return freeze(SCHEMA, data, "CalibrationConfigData"), specs
