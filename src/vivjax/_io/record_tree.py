"""An in-memory mirror of a record's HDF5 file tree (``_Group``/``_Dataset``), so one
validator (:mod:`vivjax._io.record_checks`) serves HDF5 files, :class:`Record` objects and
CSV sets: the tree's types, the helpers that read and show its attribute values, and the
conversions between a tree and a :class:`Record`.

Imports the config engine :mod:`vivjax._io.schema`, the format's rules
(:mod:`vivjax._io.record_rules`) and its types (:mod:`vivjax._io.record_types`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from vivjax._io.record_rules import (
    _GAUGE_DATASETS,
    _LONG_NAMES,
    _MEASURED,
    _MODEL_DATASETS,
    _PROFILE_UNITS,
    _SCHEMA,
    _SCHEMA_VERSION,
    MODEL_ATTRS,
)
from vivjax._io.record_types import ModelInfo, Record, Run
from vivjax._io.schema import suggest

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
