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
(:mod:`vivjax._io.record_csv`) checks what it read with the same rules.

The attributes of the root, ``/model``, ``/environment`` and each run are schemas of the
config engine (:data:`ROOT_ATTRS`, :data:`MODEL_ATTRS`, :data:`ENVIRONMENT_ATTRS`,
:data:`RUN_ATTRS`: :class:`vivjax._io.schema.Key` objects); the engine's checks decide what
a value may be, and its did-you-mean (:func:`vivjax._io.schema.suggest`) names the closest
known name of an unknown one.

The module holds the entry points and the HDF5 side (loading a file into the tree, writing a
tree atomically) and re-exports its parts: the format's rules and attribute schemas
(:mod:`~vivjax._io.record_rules`), the types (:mod:`~vivjax._io.record_types`), the
in-memory tree and its conversions to and from a :class:`Record`
(:mod:`~vivjax._io.record_tree`) and the tree's validator (:mod:`~vivjax._io.record_checks`).

Imports :mod:`vivjax._errors` and the config engine :mod:`vivjax._io.schema` (through its
parts).
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path
from typing import Any, cast

import h5py
import numpy as np

from vivjax._io.record_checks import PROVENANCE_PREFIX as PROVENANCE_PREFIX
from vivjax._io.record_checks import _check_array as _check_array
from vivjax._io.record_checks import _check_gauges as _check_gauges
from vivjax._io.record_checks import _check_increasing as _check_increasing
from vivjax._io.record_checks import _check_model as _check_model
from vivjax._io.record_checks import _check_noise as _check_noise
from vivjax._io.record_checks import _check_number as _check_number
from vivjax._io.record_checks import _check_run as _check_run
from vivjax._io.record_checks import _check_targets as _check_targets
from vivjax._io.record_checks import _check_text as _check_text
from vivjax._io.record_checks import _check_tree as _check_tree
from vivjax._io.record_checks import _check_units as _check_units
from vivjax._io.record_checks import _check_unknown_attrs as _check_unknown_attrs
from vivjax._io.record_checks import _check_window as _check_window
from vivjax._io.record_checks import _format as _format
from vivjax._io.record_checks import _member as _member
from vivjax._io.record_checks import _rule_words as _rule_words
from vivjax._io.record_rules import _BOTH as _BOTH
from vivjax._io.record_rules import _DOF_REQUIRED as _DOF_REQUIRED
from vivjax._io.record_rules import _DOFS as _DOFS
from vivjax._io.record_rules import _ENV_ATTRS as _ENV_ATTRS
from vivjax._io.record_rules import _FLEX as _FLEX
from vivjax._io.record_rules import _GAUGE_DATASETS as _GAUGE_DATASETS
from vivjax._io.record_rules import _KINDS as _KINDS
from vivjax._io.record_rules import _LONG_NAMES as _LONG_NAMES
from vivjax._io.record_rules import _MEASURED as _MEASURED
from vivjax._io.record_rules import _MODEL_DATASETS as _MODEL_DATASETS
from vivjax._io.record_rules import _MODEL_KINDS as _MODEL_KINDS
from vivjax._io.record_rules import _PROFILE_UNITS as _PROFILE_UNITS
from vivjax._io.record_rules import _RIGID as _RIGID
from vivjax._io.record_rules import _ROOT_ATTRS as _ROOT_ATTRS
from vivjax._io.record_rules import _RUN_DATASETS as _RUN_DATASETS
from vivjax._io.record_rules import _SCHEMA as _SCHEMA
from vivjax._io.record_rules import _SCHEMA_VERSION as _SCHEMA_VERSION
from vivjax._io.record_rules import ENVIRONMENT_ATTRS as ENVIRONMENT_ATTRS
from vivjax._io.record_rules import MODEL_ATTRS as MODEL_ATTRS
from vivjax._io.record_rules import ROOT_ATTRS as ROOT_ATTRS
from vivjax._io.record_rules import RUN_ATTRS as RUN_ATTRS
from vivjax._io.record_tree import _UNREADABLE as _UNREADABLE
from vivjax._io.record_tree import _Add as _Add
from vivjax._io.record_tree import _array_dataset as _array_dataset
from vivjax._io.record_tree import _Dataset as _Dataset
from vivjax._io.record_tree import _fmt as _fmt
from vivjax._io.record_tree import _Group as _Group
from vivjax._io.record_tree import _join as _join
from vivjax._io.record_tree import _number as _number
from vivjax._io.record_tree import _record_from_tree as _record_from_tree
from vivjax._io.record_tree import _show as _show
from vivjax._io.record_tree import _suggest as _suggest
from vivjax._io.record_tree import _text as _text
from vivjax._io.record_tree import _tree_from_record as _tree_from_record
from vivjax._io.record_types import ModelInfo as ModelInfo
from vivjax._io.record_types import Record as Record
from vivjax._io.record_types import RecordError as RecordError
from vivjax._io.record_types import Run as Run
from vivjax._io.record_types import _fields_equal as _fields_equal
from vivjax._io.record_types import _frozen_array as _frozen_array

__all__ = [
    "ModelInfo",
    "Record",
    "RecordError",
    "Run",
    "read_record",
    "validate_record",
    "write_record",
]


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
