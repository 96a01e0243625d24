"""Checking and reading a synth config (:mod:`vivjax.calibration._synth`): the rules between
the keys of a ``[synth]`` table beyond its schema (:mod:`vivjax.calibration._synth_schema`):
the keys each kind and dof needs or refuses, the sensors within the riser, the strain gauges,
the channels each kind measures, each run's flow (a tow speed or exactly one current profile
with the keys it needs), name, forced motion and number of samples, and the inline
coefficient tables; :func:`validate_synth_table`, :func:`load_synth_config`, and the current
profile of a record run from its checked table (:func:`current_profile`).

Every problem is one message naming its key; all of them together raise
:class:`~vivjax.calibration._config.CalibrationConfigError`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import cast

import numpy as np

from vivjax._io.schema import ANY_TABLE, ConfigError, read_config_file, validate
from vivjax._io.tables import resolve_coefficient
from vivjax._physics.coefficients import COEFFICIENT_KEYS
from vivjax.calibration._config import CalibrationConfigError
from vivjax.calibration._setups import CHANNELS, FLEXIBLE_CHANNELS
from vivjax.calibration._synth_schema import (
    _DOF_NEEDS,
    _FLEXIBLE_ONLY,
    _RIGID_ONLY,
    DEFAULT_CHANNELS,
    TABLE_SCHEMA,
)


def _rules(base_dir: Path):
    def rules(s: dict, add) -> None:
        model, kind = s["model"], s["kind"]
        rigid = kind == "rigid_cylinder"
        for key in _FLEXIBLE_ONLY if rigid else _RIGID_ONLY:
            if model[key] is not None:
                other = "flexible_riser" if rigid else "rigid_cylinder"
                add(f"synth.model.{key} = {model[key]!r}: only for synth.kind = {other!r}")
        if model["mass"] is None and model["mass_per_length"] is None:
            add("synth.model.mass: give mass (kg) or mass_per_length (kg/m)")
        dof = model["dof"]
        if rigid:
            if dof is None:
                add(
                    "synth.model.dof: missing required key for a rigid cylinder (one of "
                    f"{', '.join(map(repr, DEFAULT_CHANNELS))})"
                )
            for key in _DOF_NEEDS.get(dof, ()):
                if model[key] is None:
                    add(
                        f"synth.model.{key}: missing; dof = {dof!r} needs "
                        f"{', '.join(_DOF_NEEDS[dof])}"
                    )
        else:
            for key in ("bending_stiffness", "axial_stiffness", "sensor_arc_length"):
                if model[key] is None:
                    add(f"synth.model.{key}: missing required key for a flexible riser")
            if model["top_tension"] is None and model["pretension"] is None:
                add("synth.model.top_tension: give top_tension or pretension (N)")
            sensors = model["sensor_arc_length"]
            if sensors is not None and max(sensors) > model["length"]:
                add(
                    f"synth.model.sensor_arc_length = {sensors!r}: every sensor lies within "
                    f"synth.model.length = {model['length']!r}"
                )
            gauges = [model[k] for k in ("gauge_arc_length", "gauge_angle", "gauge_radius")]
            given = [g for g in gauges[:2] if g is not None]
            sizes = {len(g) for g in gauges if g is not None}
            if (given and len(given) < 2) or (gauges[2] is not None and not given):
                add(
                    "synth.model.gauge_arc_length: strain gauges need gauge_arc_length and "
                    "gauge_angle (gauge_radius optional)"
                )
            elif len(sizes) > 1:
                add(
                    "synth.model.gauge_angle: gauge_arc_length, gauge_angle and gauge_radius "
                    f"must have one entry per gauge, got lengths {sorted(sizes)}"
                )
        allowed = CHANNELS if rigid else FLEXIBLE_CHANNELS
        tracking = {"tracking_cf", "tracking_il"} & set(s["channels"] or ())
        if not rigid and tracking and model["tracking_arc_length"] is None:
            add(
                f"synth.channels = {s['channels']!r}: {sorted(tracking)[0]!r} needs tracking "
                "targets (synth.model.tracking_arc_length)"
            )
        if not rigid and "strain" in (s["channels"] or ()) and model["gauge_arc_length"] is None:
            add(
                f"synth.channels = {s['channels']!r}: 'strain' needs strain gauges "
                "(synth.model.gauge_arc_length and gauge_angle)"
            )
        for ch in s["channels"] or ():
            if ch not in allowed:
                add(
                    f"synth.channels = {s['channels']!r}: {ch!r} is not measured on a "
                    f"{kind}; allowed values are {', '.join(map(repr, allowed))}"
                )
        if not s["runs"]:
            add("synth.runs: add at least one [[synth.runs]] with name and tow_speed")
        seen = set()
        for i, run in enumerate(s["runs"]):
            where = f"synth.runs.{i}"
            _current_checks(run, where, add)
            if run["name"] in seen:
                add(f"{where}.name = {run['name']!r}: another run has this name")
            seen.add(run["name"])
            if not rigid and run["inclination_deg"] is not None:
                add(
                    f"{where}.inclination_deg = {run['inclination_deg']!r}: only for "
                    "synth.kind = 'rigid_cylinder'"
                )
            forced = dof == "forced_cf"
            for key in ("amplitude", "period"):
                if forced and run[key] is None:
                    add(f"{where}.{key}: missing; dof 'forced_cf' needs amplitude and period")
                elif not forced and run[key] is not None:
                    add(f"{where}.{key} = {run[key]!r}: only for dof = 'forced_cf'")
            duration = run["duration"] or s["duration"]
            samples = int(round(duration / s["sample_interval"])) + 1
            if samples < 4:
                add(
                    f"{where}: duration {duration:g} s gives {samples} samples at "
                    f"synth.sample_interval = {s['sample_interval']:g} s; at least 4"
                )
        for key in COEFFICIENT_KEYS:
            value = s["hydrodynamics"][key]
            if isinstance(value, dict):
                re, values = value["reynolds"], value["values"]
                if len(re) != len(values):
                    add(
                        f"synth.hydrodynamics.{key}.values: {len(values)} values for "
                        f"{len(re)} reynolds points"
                    )
                if any(b <= a for a, b in zip(re, re[1:], strict=False)):
                    add(f"synth.hydrodynamics.{key}.reynolds = {re!r}: must be strictly increasing")
            elif isinstance(value, str):
                try:
                    resolve_coefficient(value, key, base_dir)
                except ValueError as err:
                    add(f"synth.{err}")

    return rules


_CURRENT_NEEDS = {
    "uniform": ("surface_speed",),
    "linear": ("surface_speed", "zero_depth"),
    "table": ("depths", "speeds"),
}


def _current_checks(run: dict, where: str, add) -> None:
    """Exactly one of tow_speed and current.profile; the keys the profile needs."""
    cur = run["current"]
    profile = cur["profile"]
    if (run["tow_speed"] is None) == (profile is None):
        given = "both tow_speed and" if profile is not None else "neither tow_speed nor"
        add(
            f"{where}: {given} current.profile given; give exactly one (a tow speed in m/s "
            "or a current profile)"
        )
    present = [k for k in ("surface_speed", "zero_depth", "depths", "speeds") if cur[k] is not None]
    if profile is None:
        for k in present:
            add(f"{where}.current.{k} = {cur[k]!r}: needs current.profile")
        return
    needs = _CURRENT_NEEDS[profile]
    for k in needs:
        if cur[k] is None:
            add(f"{where}.current.{k}: required when profile = {profile!r}")
    for k in present:
        if k not in needs:
            add(f"{where}.current.{k} = {cur[k]!r}: not used by profile = {profile!r}")
    if profile == "table" and cur["depths"] is not None and cur["speeds"] is not None:
        d = np.asarray(cur["depths"])
        if len(cur["speeds"]) != d.size:
            add(
                f"{where}.current.speeds: {len(cur['speeds'])} speeds for {d.size} depths "
                "(one per depth)"
            )
        if np.any(np.diff(d) <= 0):
            add(f"{where}.current.depths = {cur['depths']!r}: must be strictly increasing")


def current_profile(current: dict) -> np.ndarray | None:
    """The (n, 2) ``current_profile`` of a record run (depth m, speed m/s) from a checked
    ``[synth.runs.current]`` table; None when it gives no profile."""
    profile = current["profile"]
    if profile is None:
        return None
    if profile == "uniform":
        return np.array([[0.0, current["surface_speed"]]])
    if profile == "linear":
        return np.array([[0.0, current["surface_speed"]], [current["zero_depth"], 0.0]])
    return np.column_stack([current["depths"], current["speeds"]]).astype(np.float64)


def validate_synth_table(
    synth, base_dir: str | os.PathLike = ".", source: str = "the synth config"
) -> dict:
    """Check a ``[synth]`` table given as plain data; defaults filled in.

    **Raises:** :class:`~vivjax.calibration._config.CalibrationConfigError` listing every
    problem, each naming its key (``synth.model.diameter``, ...).
    """
    try:
        return validate(
            TABLE_SCHEMA, synth, _rules(Path(base_dir)), prefix=("synth",), source=source
        )
    except ConfigError as err:
        raise CalibrationConfigError(err.problems, source) from None


def load_synth_config(path: str | os.PathLike) -> tuple[dict, Path]:
    """Read and check a synth config file (TOML or YAML): ``(the [synth] table as written,
    its folder)``. **Raises:** :class:`~vivjax.calibration._config.CalibrationConfigError`
    listing every problem."""
    path = Path(path)
    try:
        raw, _, _ = read_config_file(path, "synth config")
    except ConfigError as err:
        raise CalibrationConfigError(err.problems, str(path)) from None
    problems = []
    try:
        validate({"synth": ANY_TABLE}, raw, source=str(path))
    except ConfigError as err:
        problems += err.problems
    table = raw.get("synth") if isinstance(raw, dict) else None
    if isinstance(raw, dict) and table is None:
        problems.append("synth: missing table [synth] (kind, model, hydrodynamics, runs)")
    if isinstance(table, dict):
        try:
            validate_synth_table(table, path.parent, str(path))
        except CalibrationConfigError as err:
            problems += err.problems
    if problems:
        raise CalibrationConfigError(problems, str(path))
    return cast(dict, table), path.parent  # without problems, [synth] is a table
