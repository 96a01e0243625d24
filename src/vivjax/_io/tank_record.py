"""The record a tank import writes: the positions of the sensors, strain gauges and
tracking targets over every run (the columns of the per-position datasets and the /model
arc lengths), the provenance attributes of each dataset, attribute values as HDF5 stores
them, and the :class:`vivjax._io.records.Record` built from the metadata and the runs.
"""

from __future__ import annotations

import math

import h5py
import numpy as np

from vivjax._io.record_import_schema import _PER_POSITION, _Channel
from vivjax._io.records import _FLEX, ModelInfo, Record, Run


def _slot_key(ch: _Channel):
    if ch.dataset == "strain":
        return (ch.position, ch.angle_deg, ch.radius)
    return ch.position


def _channel_attrs(slots, info, per_position: bool) -> dict:
    """The provenance attributes of one dataset: one value per column (per sensor)."""

    def values(get, missing):
        out = [get(ch) if ch is not None else missing for ch in slots]
        return out if per_position else out[0]

    return {
        "provenance_channels": values(lambda c: c.name, ""),
        "provenance_columns": values(lambda c: c.column, ""),
        "provenance_units": values(lambda c: c.units, ""),
        "provenance_scale": values(lambda c: c.scale, math.nan),
        "provenance_offset": values(lambda c: c.offset, math.nan),
        "provenance_to_si": values(lambda c: info[c.name]["to_si"], math.nan),
        "provenance_zero": values(lambda c: c.zero, ""),
        "provenance_zero_removed": values(lambda c: info[c.name]["zero_removed"], math.nan),
        "provenance_drift": values(lambda c: c.drift, ""),
        "provenance_drift_removed": values(lambda c: info[c.name]["drift_removed"], math.nan),
        "provenance_drift_reference_time": values(lambda c: info[c.name]["t_ref"], math.nan),
    }


def _positions(channel_lists: list[list[_Channel]]) -> dict[str, list]:
    """The sorted positions of the sensors, gauges and targets over every run."""
    found: dict[str, set] = {"sensor": set(), "gauge": set(), "target": set()}
    for channels in channel_lists:
        for ch in channels:
            group = _PER_POSITION.get(ch.dataset)
            if group is not None:
                found[group].add(_slot_key(ch))

    def order(key):
        return key if not isinstance(key, tuple) else (key[0], key[1], key[2] or 0.0)

    return {group: sorted(keys, key=order) for group, keys in found.items()}


def _h5_value(value):
    if isinstance(value, list | tuple) and value and all(isinstance(v, str) for v in value):
        return np.array(value, dtype=h5py.string_dtype())
    if isinstance(value, list | tuple):
        return np.asarray(
            value, dtype=np.float64 if any(isinstance(v, float) for v in value) else None
        )
    return value


def _toml_table(path: str) -> str:
    """Where a record path lives in the metadata: ``/model`` -> ``model``."""
    parts = path.strip("/").split("/")
    if parts == [""]:
        return "top level"
    if parts[0] == "runs" and len(parts) >= 2:
        return f"runs {parts[1]!r}" + "".join(f" {p}" for p in parts[2:])
    return ".".join(parts)


def _record(cfg: dict, positions: dict, runs: list[Run]) -> Record:
    model = {k: v for k, v in cfg["model"].items() if v is not None}
    if cfg["kind"] == _FLEX:
        if positions["sensor"]:
            model["sensor_arc_length"] = positions["sensor"]
        if positions["target"]:
            model["tracking_arc_length"] = positions["target"]
        gauges = positions["gauge"]
        if gauges:
            model["gauge_arc_length"] = [g[0] for g in gauges]
            model["gauge_angle"] = [math.radians(g[1]) for g in gauges]
            if any(g[2] is not None for g in gauges):
                half = 0.5 * cfg["model"]["diameter"]
                model["gauge_radius"] = [g[2] if g[2] is not None else half for g in gauges]
    return Record(
        kind=cfg["kind"],
        facility=cfg["facility"],
        description=cfg["description"],
        model=ModelInfo(**model),
        water_density=cfg["environment"]["water_density"],
        kinematic_viscosity=cfg["environment"]["kinematic_viscosity"],
        runs=tuple(runs),
    )
