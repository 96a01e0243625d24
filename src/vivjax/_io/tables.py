"""Coefficient table files (HDF5 and long-format CSV) and config values that name tables.

Formats: ``docs/tables.md``. Writes are atomic (:func:`vivjax._io.files.atomic_write`).
"""

from __future__ import annotations

import csv
import math
import numbers
import os
from collections.abc import Mapping
from pathlib import Path

import h5py
import jax
import numpy as np

from vivjax._io.files import atomic_write
from vivjax._physics.builtin_tables import _BUILTIN_TABLES, _check_key, builtin_table
from vivjax._physics.coefficients import (
    AXIS_LONG_NAMES,
    AXIS_NAMES,
    AXIS_UNITS,
    COEFFICIENT_KEYS,
    COEFFICIENT_LONG_NAMES,
    CONFIG_SECTION,
    AbstractCoefficient,
    CoefficientTable,
    ConstantCoefficient,
)

_HDF5_SUFFIXES = (".h5", ".hdf5")
_CSV_SUFFIX = ".csv"
_TABLE_SUFFIXES = _HDF5_SUFFIXES + (_CSV_SUFFIX,)
_FORMAT_VERSION = 1
_SOURCE_PREFIX = "source:"

# --------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------


def save_tables(path: str | os.PathLike, tables: Mapping[str, CoefficientTable]) -> None:
    """Write tables to an HDF5 file, one group per coefficient key, atomically.

    Each group holds one 1-D dataset per axis (a dimension scale, `units` "1" or "deg"),
    a `values` dataset with the axes attached as its dimensions, and the attributes
    `source` and `axes` (axis order). The file is written to a temporary file in the same
    folder and moved into place with `os.replace`, so readers never see half a file.

    **Raises:** `ValueError` for a suffix other than .h5/.hdf5, an unknown coefficient key
    or an entry that is not a `CoefficientTable`.
    """
    path = Path(path)
    if path.suffix.lower() not in _HDF5_SUFFIXES:
        raise ValueError(f"save_tables: {path}: suffix must be one of {_HDF5_SUFFIXES}")
    for key, table in tables.items():
        if key not in COEFFICIENT_KEYS:
            raise ValueError(
                f"save_tables: unknown coefficient key {key!r}; allowed keys: "
                f"{', '.join(COEFFICIENT_KEYS)}"
            )
        if not isinstance(table, CoefficientTable):
            raise ValueError(
                f"save_tables: {key}: expected a CoefficientTable, got {type(table).__name__} "
                "(a constant is a table with one reynolds point)"
            )

    def write(tmp: Path) -> None:
        with h5py.File(tmp, "w-") as f:
            f.attrs["vivjax_table_format"] = _FORMAT_VERSION
            for key, table in tables.items():
                _write_group(f.create_group(key), key, table)

    atomic_write(path, write)


def _write_group(group: h5py.Group, key: str, table: CoefficientTable) -> None:
    group.attrs["source"] = table.source
    group.attrs["axes"] = np.array(table.axes, dtype=h5py.string_dtype())
    scales = []
    for axis, grid in zip(table.axes, table.grids, strict=True):
        ds = group.create_dataset(axis, data=np.asarray(grid, dtype=np.float64))
        ds.attrs["units"] = AXIS_UNITS[axis]
        ds.attrs["long_name"] = AXIS_LONG_NAMES[axis]
        ds.make_scale(axis)
        scales.append(ds)
    values = group.create_dataset("values", data=np.asarray(table.values, dtype=np.float64))
    values.attrs["units"] = "1"
    values.attrs["long_name"] = COEFFICIENT_LONG_NAMES.get(key, key)
    for i, scale in enumerate(scales):
        values.dims[i].attach_scale(scale)


def save_table_csv(path: str | os.PathLike, table: CoefficientTable) -> None:
    """Write one table as long-format CSV (see `docs/tables.md`), atomically.

    A `# source: ...` comment line comes first, then the header (axis names, `values`)
    and one row per grid point in C order (the last axis varies fastest). Numbers are
    written with 17 significant digits, so a round trip is exact.
    """
    path = Path(path)
    grids = [np.asarray(g, dtype=np.float64) for g in table.grids]
    values = np.asarray(table.values, dtype=np.float64)

    def write(tmp: Path) -> None:
        with open(tmp, "x", newline="") as f:
            f.write(f"# {_SOURCE_PREFIX} {' '.join(table.source.splitlines())}\n")
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow([*table.axes, "values"])
            for index in np.ndindex(values.shape):
                point = [grid[i] for grid, i in zip(grids, index, strict=True)]
                writer.writerow([format(x, ".17g") for x in (*point, values[index])])

    atomic_write(path, write)


def load_table(path: str | os.PathLike, coefficient_key: str) -> CoefficientTable:
    """Read the table of one coefficient from an HDF5 (.h5, .hdf5) or CSV (.csv) file.

    In HDF5 the table is the group named `coefficient_key`; a CSV file holds one table.

    **Raises:** `FileNotFoundError` if the file is missing; `ValueError` for an unknown
    suffix or key, a missing group, wrong units, a CSV that is not a full tensor grid, or
    a table that fails validation (the message names the file).
    """
    key = _check_key(coefficient_key)
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _TABLE_SUFFIXES:
        raise ValueError(f"{path}: table files must end in one of {_TABLE_SUFFIXES}")
    if not path.is_file():
        raise FileNotFoundError(f"table file {path} does not exist")
    try:
        if suffix == _CSV_SUFFIX:
            return _read_csv(path, key)
        return _read_hdf5(path, key)
    except ValueError as err:
        if str(path) in str(err):
            raise
        raise ValueError(f"{path}: {err}") from err


def _as_str(x: object) -> str:
    return x.decode() if isinstance(x, bytes) else str(x)


def _read_hdf5(path: Path, key: str) -> CoefficientTable:
    with h5py.File(path, "r") as f:
        if key not in f:
            present = ", ".join(sorted(f.keys())) or "none"
            raise ValueError(f"no group {key!r} in {path}; groups present: {present}")
        group = f[key]
        if "values" not in group:
            raise ValueError(f"group {key!r} has no 'values' dataset")
        values_ds = group["values"]
        if "axes" in group.attrs:
            axes = tuple(_as_str(a) for a in np.atleast_1d(group.attrs["axes"]))
        else:
            # Fall back on the dimension scales attached to `values`.
            axes = tuple(
                _as_str(dim[0].name).rsplit("/", 1)[-1] if len(dim) else ""
                for dim in values_ds.dims
            )
        grids = []
        for axis in axes:
            if axis not in group:
                raise ValueError(f"group {key!r}: no dataset for axis {axis!r}")
            ds = group[axis]
            _check_units(key, axis, ds, AXIS_UNITS.get(axis, "1"))
            grids.append(np.asarray(ds[()], dtype=np.float64))
        _check_units(key, "values", values_ds, "1")
        values = np.asarray(values_ds[()], dtype=np.float64)
        source = _as_str(group.attrs.get("source", f"HDF5 file {path} (no source attribute)"))
    return CoefficientTable(axes, grids, values, source, key)


def _check_units(key: str, dataset: str, ds: h5py.Dataset, expected: str) -> None:
    if "units" in ds.attrs and _as_str(ds.attrs["units"]) != expected:
        raise ValueError(
            f"group {key!r}: dataset {dataset!r} has units {_as_str(ds.attrs['units'])!r}, "
            f"expected {expected!r}"
        )


def _read_csv(path: Path, key: str) -> CoefficientTable:
    source_lines = []
    rows = []
    header = None
    with open(path, newline="") as f:
        for lineno, line in enumerate(f, start=1):
            text = line.strip()
            if not text:
                continue
            if text.startswith("#"):
                comment = text[1:].strip()
                if comment.lower().startswith(_SOURCE_PREFIX):
                    source_lines.append(comment[len(_SOURCE_PREFIX) :].strip())
                continue
            cells = [c.strip() for c in next(csv.reader([text]))]
            if header is None:
                header = cells
                continue
            if len(cells) != len(header):
                raise ValueError(
                    f"{path}, line {lineno}: {len(cells)} cells, the header has {len(header)}"
                )
            try:
                rows.append([float(c) for c in cells])
            except ValueError as err:
                raise ValueError(f"{path}, line {lineno}: not a number in {cells}") from err
    if header is None or not rows:
        raise ValueError(f"{path}: needs a header row (axis names, values) and data rows")
    if header.count("values") != 1:
        raise ValueError(f"{path}: the header {header} must name exactly one 'values' column")
    axes = [h for h in header if h != "values"]
    for axis in axes:
        if axis not in AXIS_NAMES:
            raise ValueError(f"{path}: unknown axis {axis!r} in the header; allowed: {AXIS_NAMES}")
    if "reynolds" not in axes:
        raise ValueError(f"{path}: the header {header} must have a 'reynolds' column")
    if len(set(axes)) != len(axes):
        raise ValueError(f"{path}: repeated axis names in the header {header}")
    axes = ["reynolds"] + [a for a in axes if a != "reynolds"]
    data = np.asarray(rows, dtype=np.float64)
    columns = {h: data[:, i] for i, h in enumerate(header)}
    grids = [np.unique(columns[a]) for a in axes]
    shape = tuple(g.shape[0] for g in grids)
    index = tuple(np.searchsorted(g, columns[a]) for g, a in zip(grids, axes, strict=True))
    flat = np.ravel_multi_index(index, shape)
    counts = np.bincount(flat, minlength=math.prod(shape))
    if np.any(counts > 1):
        point = np.unravel_index(int(np.argmax(counts > 1)), shape)
        where = ", ".join(f"{a}={g[i]:g}" for a, g, i in zip(axes, grids, point, strict=True))
        raise ValueError(f"{path}: grid point ({where}) appears more than once")
    if np.any(counts == 0):
        point = np.unravel_index(int(np.argmax(counts == 0)), shape)
        where = ", ".join(f"{a}={g[i]:g}" for a, g, i in zip(axes, grids, point, strict=True))
        raise ValueError(
            f"{path}: not a full tensor grid: {int(np.sum(counts == 0))} grid points are "
            f"missing, e.g. ({where}); every combination of the axis values needs one row"
        )
    values = np.empty(shape)
    values.reshape(-1)[flat] = columns["values"]
    source = " ".join(source_lines) if source_lines else f"CSV file {path} (no source line)"
    return CoefficientTable(tuple(axes), grids, values, source, key)


# --------------------------------------------------------------------------------------
# Config specs
# --------------------------------------------------------------------------------------


def resolve_coefficient(
    spec: float | str | os.PathLike | AbstractCoefficient,
    key: str,
    base_dir: str | os.PathLike | None = None,
) -> AbstractCoefficient:
    """Turn a config value into a coefficient.

    **Arguments:**

    - `spec`: a number (a `ConstantCoefficient`), the name of a built-in table for `key`,
      a path to a .h5/.hdf5/.csv table file, or an `AbstractCoefficient` (returned as is).
    - `key`: the coefficient key, e.g. `"drag_normal"` (or `"hydrodynamics.drag_normal"`).
    - `base_dir`: folder that relative paths are resolved against (usually the config
      file's folder); None means the working directory.

    **Raises:** `ValueError` naming the config key (`hydrodynamics.<key>`), the value and
    what is allowed: a number that is not finite, negative, or zero for `strouhal`; an
    unknown built-in name (the known ones are listed); a missing or unreadable file.
    """
    key = _check_key(key)
    field = f"{CONFIG_SECTION}.{key}"
    if isinstance(spec, AbstractCoefficient):
        return spec
    allowed = _allowed_specs(key)
    if isinstance(spec, bool):
        raise ValueError(f"{field} = {spec!r}: a boolean is not allowed; {allowed}")
    if isinstance(spec, numbers.Real) or (
        isinstance(spec, np.ndarray | jax.Array)
        and spec.ndim == 0
        and np.issubdtype(spec.dtype, np.number)
    ):
        value = float(spec)
        minimum = "positive" if key == "strouhal" else "non-negative"
        if not math.isfinite(value) or value < 0 or (key == "strouhal" and value == 0):
            raise ValueError(f"{field} = {spec!r}: a constant must be finite and {minimum}")
        return ConstantCoefficient(value)
    if isinstance(spec, str | os.PathLike):
        text = os.fspath(spec)
        if isinstance(spec, str) and text in _BUILTIN_TABLES[key]:
            return builtin_table(key, text)
        path = Path(text).expanduser()
        if path.suffix.lower() not in _TABLE_SUFFIXES:
            raise ValueError(
                f"{field} = {spec!r}: neither a built-in table name nor a table file "
                f"(suffix {', '.join(_TABLE_SUFFIXES)}); {allowed}"
            )
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        if not path.is_file():
            relative = (
                f" (relative paths are resolved against {base_dir})"
                if base_dir is not None and not Path(text).is_absolute()
                else ""
            )
            raise ValueError(f"{field} = {spec!r}: table file {path} does not exist{relative}")
        try:
            return load_table(path, key)
        except (ValueError, OSError) as err:
            raise ValueError(f"{field} = {spec!r}: {err}") from err
    raise ValueError(f"{field} = {spec!r}: a {type(spec).__name__} is not allowed; {allowed}")


def _allowed_specs(key: str) -> str:
    names = _BUILTIN_TABLES[key]
    builtins = (
        "a built-in table name (" + ", ".join(repr(n) for n in names) + "), "
        if names
        else f"(no built-in tables exist for {key}) "
    )
    return (
        f"allowed: a number (constant coefficient), {builtins}or a path to a table file "
        f"({', '.join(_TABLE_SUFFIXES)})"
    )
