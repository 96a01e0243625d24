"""CSV import of towing-tank records: a metadata TOML plus one CSV file per run.

The layout is documented in ``docs/records.md``: the TOML holds the root attributes and the
tables ``[model]``, ``[environment]`` and ``[runs.<name>]``; each run names its CSV file.
What is read is mirrored into the file tree of :mod:`vivjax._io.records` and checked by its
validator, so every problem names the file and, for a CSV, the line and column.

Imports :mod:`vivjax._io.records` only (its tree mirror and validator included).
"""

from __future__ import annotations

import csv
import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from vivjax._io.records import (
    _MEASURED,
    _PROFILE_UNITS,
    _SCHEMA,
    _SCHEMA_VERSION,
    Record,
    RecordError,
    _array_dataset,
    _check_tree,
    _fmt,
    _Group,
    _record_from_tree,
    _show,
    _suggest,
    write_record,
)

__all__ = ["convert_csv_to_record", "record_from_csv"]

_MAX_CELL_PROBLEMS = 5  # per CSV column, so a bad export does not print a million lines
_CSV_SCALAR_COLUMNS = ("time", *(n for n, spec in _MEASURED.items() if not spec[1]))
_CSV_SENSOR_BASES = tuple(n for n, spec in _MEASURED.items() if spec[1] == "sensor")
_SENSOR_COLUMN = re.compile(rf"^({'|'.join(_CSV_SENSOR_BASES)})_(\d+)$")


def _toml_key(name: str) -> str:
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else '"' + name.replace('"', '\\"') + '"'


def _toml_location(path: str) -> str:
    """Where an HDF5 path lives in the metadata TOML (tables mirror groups)."""
    parts = path.strip("/").split("/") if path != "/" else []
    if not parts:
        return "top level"
    if parts[0] == "runs" and len(parts) >= 2:
        table = f"[runs.{_toml_key(parts[1])}]"
        return table if len(parts) == 2 else f"{table} {'/'.join(parts[2:])}"
    table = f"[{parts[0]}]"
    return table if len(parts) == 1 else f"{table} {'/'.join(parts[1:])}"


def _line_ranges(lines: list[int]) -> str:
    """Increasing line numbers as ranges, the first few written out: "lines 3-9, 12 (8
    rows)"; one problem line however many rows share it."""
    ranges: list[list[int]] = []
    for line in lines:
        if ranges and line == ranges[-1][1] + 1:
            ranges[-1][1] = line
        else:
            ranges.append([line, line])
    parts = [f"{a}" if a == b else f"{a}-{b}" for a, b in ranges[:_MAX_CELL_PROBLEMS]]
    more = ", ..." if len(ranges) > _MAX_CELL_PROBLEMS else ""
    return f"lines {', '.join(parts)}{more} ({len(lines)} rows)"


def _read_run_csv(csv_path: Path, n_sensors: int | None):
    """Parse one run CSV: (datasets, problems, names of datasets already reported)."""
    problems: list[str] = []
    flagged: set[str] = set()

    def add(text: str, line: int | None = None, column: str | None = None) -> None:
        where = [str(csv_path)]
        if line is not None:
            where.append(f"line {line}")
        if column is not None:
            where.append(f"column {column!r}")
        location = ", ".join(where[1:])
        problems.append(f"{where[0]}: {location}: {text}" if location else f"{where[0]}: {text}")

    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    try:
        with open(csv_path, newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f)
            try:
                for cells in reader:
                    if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
                        continue
                    if header is None:
                        header, header_line = [c.strip() for c in cells], reader.line_num
                    else:
                        rows.append((reader.line_num, cells))
            except csv.Error as error:
                add(f"not a readable CSV file: {error}", line=reader.line_num)
                return {}, problems, {"*"}
    except FileNotFoundError:
        add("no such file")
        return {}, problems, {"*"}
    except UnicodeDecodeError as error:
        add(f"not UTF-8 text: {error}")
        return {}, problems, {"*"}
    if header is None:
        add("no header row (the first line names the columns: time, ...)")
        return {}, problems, {"*"}

    targets: list[tuple[str, int | None] | None] = []
    seen: dict[str, int] = {}
    valid_names = [*_CSV_SCALAR_COLUMNS, *(f"{b}_0" for b in _CSV_SENSOR_BASES)]
    for j, name in enumerate(header):
        target: tuple[str, int | None] | None = None
        match = _SENSOR_COLUMN.match(name)
        if not name:
            add("empty column name", line=header_line, column=f"#{j + 1}")
        elif name in seen:
            add(f"duplicate column (also column {seen[name] + 1})", line=header_line, column=name)
            flagged.add(match.group(1) if match else name)
        elif match:
            target = (match.group(1), int(match.group(2)))
        elif name in _CSV_SCALAR_COLUMNS:
            target = (name, None)
        elif name in _CSV_SENSOR_BASES:
            add(
                f"per-sensor data take one column per sensor: {name}_0, {name}_1, ...",
                line=header_line,
                column=name,
            )
            flagged.add(name)
        else:
            add(f"unknown column{_suggest(name, valid_names)}", line=header_line, column=name)
        seen.setdefault(name, j)
        targets.append(target)

    present = {t[0] for t in targets if t is not None}
    if "time" not in present:
        add("no 'time' column in the header", line=header_line)
        flagged.add("time")
    sensor_columns: dict[str, dict[int, int]] = {}
    for j, target in enumerate(targets):
        if target is not None and target[1] is not None:
            sensor_columns.setdefault(target[0], {})[target[1]] = j
    for base, columns in sensor_columns.items():
        count = n_sensors if n_sensors is not None else max(columns) + 1
        missing = [f"{base}_{i}" for i in range(count) if i not in columns]
        extra = sorted(i for i in columns if i >= count)
        source = (
            f"{count} sensors in [model] sensor_arc_length"
            if n_sensors
            else "numbered from 0 without gaps"
        )
        if missing:
            add(
                f"missing column(s) {', '.join(missing)} (one per sensor, {source})",
                line=header_line,
            )
        for i in extra:
            add(
                f"sensor index {i} out of range 0..{count - 1} ({source})",
                line=header_line,
                column=f"{base}_{i}",
            )
        if missing or extra:
            flagged.add(base)

    if not rows:
        add("no data rows after the header")
        return {}, problems, {"*"}
    ncol = len(header)
    values = np.full((len(rows), ncol), np.nan)
    keep = np.ones(len(rows), dtype=bool)
    cell_problems = np.zeros(ncol, dtype=int)

    def cell_problem(j: int, line: int, text: str) -> None:
        cell_problems[j] += 1
        if cell_problems[j] <= _MAX_CELL_PROBLEMS:
            add(text, line=line, column=header[j])
        target = targets[j]
        assert target is not None, "cells are checked in the columns of a dataset only"
        flagged.add(target[0])

    short_rows: dict[int, list[int]] = {}  # cell count: lines
    for r, (line, cells) in enumerate(rows):
        if len(cells) != ncol:
            short_rows.setdefault(len(cells), []).append(line)
            keep[r] = False
            continue
        for j, cell in enumerate(cells):
            if targets[j] is None:
                continue
            text = cell.strip()
            if not text:
                cell_problem(j, line, "empty cell")
                continue
            try:
                x = float(text)
            except ValueError:
                cell_problem(j, line, f"{text!r} is not a number")
                continue
            if not math.isfinite(x):
                cell_problem(j, line, f"{text!r} is not a finite number")
            values[r, j] = x
    for count, bad in short_rows.items():
        where = f"line {bad[0]}" if len(bad) == 1 else _line_ranges(bad)
        problems.append(f"{csv_path}: {where}: {count} cells, the header has {ncol} columns")
    if not keep.any():  # every row refused above: nothing more to say about the columns
        return {}, problems, {"*"}
    for col in np.flatnonzero(cell_problems > _MAX_CELL_PROBLEMS):
        add(
            f"{cell_problems[col] - _MAX_CELL_PROBLEMS} more bad cells not listed",
            column=header[col],
        )

    lines = [line for line, _ in rows]
    values = values[keep]
    lines = [line for line, k in zip(lines, keep, strict=True) if k]
    if "time" in present:
        j = targets.index(("time", None))
        time = values[:, j]
        steps = np.flatnonzero(np.diff(time) <= 0)
        for i in steps[:_MAX_CELL_PROBLEMS] + 1:
            add(
                f"{_fmt(time[i])} is not after the previous time {_fmt(time[i - 1])} "
                f"(line {lines[i - 1]})",
                line=lines[i],
                column="time",
            )
        if steps.size > _MAX_CELL_PROBLEMS:
            add(
                f"time decreases or repeats at {steps.size - _MAX_CELL_PROBLEMS} more rows",
                column="time",
            )
        if steps.size:
            flagged.add("time")

    datasets: dict[str, np.ndarray] = {}
    for j, target in enumerate(targets):
        if target is not None and target[1] is None:
            datasets[target[0]] = values[:, j]
    for base, columns in sensor_columns.items():
        if base not in flagged:
            datasets[base] = values[:, [columns[i] for i in sorted(columns)]]
    return datasets, problems, flagged


def _toml_array(value: Any, toml_path: Path, where: str, what: str, problems: list[str]):
    try:
        return np.array(value, dtype=np.float64)
    except (ValueError, TypeError):
        problems.append(f"{toml_path}: {where}: expected {what}, got {_show(value)}")
        return None


def record_from_csv(metadata_toml_path: str | os.PathLike) -> Record:
    """Read a record from a metadata TOML and one CSV file per run (``docs/records.md``).

    The TOML holds the root attributes (``kind``, ``facility``, ``description``) and the
    tables ``[model]``, ``[environment]`` and ``[runs.<name>]``; each run names its CSV
    file (``file``, relative to the TOML) and its ``tow_speed`` or ``current_profile``.
    Values are SI as in the HDF5 schema. Raises ``FileNotFoundError`` when the TOML is
    missing and :class:`RecordError` listing every problem, each naming the file and, for
    a CSV, the line and column.
    """
    toml_path = Path(metadata_toml_path)
    try:
        with open(toml_path, "rb") as f:
            meta = tomllib.load(f)
    except tomllib.TOMLDecodeError as error:
        raise RecordError(toml_path, [f"{toml_path}: invalid TOML: {error}"]) from None
    except UnicodeDecodeError as error:
        raise RecordError(toml_path, [f"{toml_path}: not UTF-8 text: {error}"]) from None

    problems: list[str] = []
    suppressed: set[str] = set()  # HDF5 paths whose problems were already reported
    csv_runs: dict[str, tuple[Path, set[str]]] = {}
    root = _Group({"schema": _SCHEMA, "schema_version": _SCHEMA_VERSION}, {})
    for key, value in meta.items():
        if key in ("model", "environment", "runs") and not isinstance(value, dict):
            problems.append(f"{toml_path}: {key!r} must be a table ([{key}])")
            suppressed.add(f"/{key}")
        elif isinstance(value, dict):
            root.members[key] = _Group(dict(value), {})
        else:
            root.attrs[key] = value

    model = root.members.get("model")
    n_sensors = None
    if isinstance(model, _Group) and "sensor_arc_length" in model.attrs:
        raw = model.attrs.pop("sensor_arc_length")
        array = _toml_array(
            raw, toml_path, "[model] sensor_arc_length", "a list of arc lengths in m", problems
        )
        if array is None:
            suppressed.add("/model/sensor_arc_length")
        else:
            model.members["sensor_arc_length"] = _array_dataset(array, "m", "sensor_arc_length")
            if array.ndim == 1 and array.size >= 1:
                n_sensors = array.size

    runs = root.members.get("runs")
    if isinstance(runs, _Group):
        tables, runs.attrs = runs.attrs, {}
        for name, table in tables.items():
            where = f"[runs.{_toml_key(name)}]"
            if not isinstance(table, dict):
                problems.append(f"{toml_path}: runs.{_toml_key(name)} must be a table {where}")
                continue
            if "/" in name or name in (".", ".."):
                problems.append(f"{toml_path}: {where}: a run name must not contain '/'")
                continue
            attrs = dict(table)
            run = _Group(attrs, {})
            runs.members[name] = run
            if "current_profile" in attrs:
                array = _toml_array(
                    attrs.pop("current_profile"),
                    toml_path,
                    f"{where} current_profile",
                    "[[depth, speed], ...]",
                    problems,
                )
                if array is not None:
                    run.members["current_profile"] = _array_dataset(
                        array, _PROFILE_UNITS, "current_profile"
                    )
                else:
                    suppressed.add(f"/runs/{name}/current_profile")
                    suppressed.add(f"/runs/{name}")
            file = attrs.pop("file", None)
            if not isinstance(file, str):
                got = "missing" if file is None else f"got {_show(file)}"
                problems.append(
                    f"{toml_path}: {where}: key 'file' must name the run's CSV file, "
                    f"relative to this TOML ({got})"
                )
                csv_runs[name] = (toml_path, {"*"})
                continue
            csv_path = Path(file) if Path(file).is_absolute() else toml_path.parent / file
            datasets, csv_problems, flagged = _read_run_csv(csv_path, n_sensors)
            problems += csv_problems
            csv_runs[name] = (csv_path, flagged)
            for key, data in datasets.items():
                units = "s" if key == "time" else _MEASURED[key][0]
                run.members[key] = _array_dataset(data, units, key)

    for path, text in _check_tree(root):
        if path in suppressed:
            continue
        parts = path.strip("/").split("/")
        if len(parts) == 3 and parts[0] == "runs" and parts[1] in csv_runs:
            csv_path, flagged = csv_runs[parts[1]]
            name = parts[2]
            if name != "current_profile":
                if "*" in flagged or name in flagged:
                    continue
                column = f"{name}_<i>" if name in _CSV_SENSOR_BASES else name
                problems.append(f"{csv_path}: column {column!r}: {text}")
                continue
        problems.append(f"{toml_path}: {_toml_location(path)}: {text}")
    if problems:
        raise RecordError(toml_path, problems)
    return _record_from_tree(root)


def convert_csv_to_record(
    metadata_toml_path: str | os.PathLike, out_h5_path: str | os.PathLike
) -> Record:
    """Read the CSV layout with :func:`record_from_csv`, write it with :func:`write_record`.

    Returns the record written. Raises as those two functions do; nothing is written when
    the CSV files have problems.
    """
    record = record_from_csv(metadata_toml_path)
    write_record(out_h5_path, record)
    return record
