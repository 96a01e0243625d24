"""The files a model config names: a name resolved against the config's folder
(:func:`resolve_path`), every input file of a config (:func:`input_files`, whose hashes a
result file stores), and the CSV time tables of end motions and lift records
(:func:`read_time_table`).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from vivjax._io.config import Config, ConfigError
from vivjax._physics.builtin_tables import builtin_table_names
from vivjax._physics.coefficients import COEFFICIENT_KEYS

__all__ = ["MAX_TABLE_BYTES", "input_files", "read_time_table", "resolve_path"]


def resolve_path(spec: str, base_dir: Path) -> Path:
    """A file named in the config: absolute, or relative to the config's folder."""
    path = Path(spec).expanduser()
    return path if path.is_absolute() else base_dir / path


#: the largest motion or lift-record table read (bytes)
MAX_TABLE_BYTES = 64 * 1024 * 1024


def read_time_table(
    path: Path, key: str, columns: tuple = ("x", "y", "z")
) -> tuple[np.ndarray, np.ndarray]:
    """A CSV table with header t,<columns>: t (rows,) and the columns (rows, columns).

    **Raises:** :class:`ConfigError`, one line naming ``key`` and the file: not found, not
    UTF-8 text, another header, a row of another cell count or a cell that is no number
    (with its line), fewer than 4 rows, non-finite values or t not strictly increasing.
    """
    name = f"{key} = {str(path)!r}"
    if not path.is_file():
        raise ConfigError(f"{name}: file not found")
    if path.stat().st_size > MAX_TABLE_BYTES:
        raise ConfigError(f"{name}: larger than {MAX_TABLE_BYTES} bytes")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = None
    if text is None or "\x00" in text:
        raise ConfigError(f"{name}: not a CSV text file (UTF-8)")
    expected = ",".join(("t", *columns))
    rows = [(i + 1, row) for i, row in enumerate(csv.reader(text.splitlines())) if row]
    header = [h.strip() for h in rows[0][1]] if rows else []
    if header != ["t", *columns]:
        raise ConfigError(f"{name}: the header must be {expected}, got {header}")
    values = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise ConfigError(
                f"{name}: line {line} has {len(row)} cells, the header {expected} has {len(header)}"
            )
        try:
            values.append([float(x) for x in row])
        except ValueError:
            raise ConfigError(f"{name}: line {line}: {row!r} is not a row of numbers") from None
    data = np.array(values, dtype=float).reshape(-1, len(header))
    if data.shape[0] < 4:
        raise ConfigError(f"{name}: {data.shape[0]} data rows after the header; needs at least 4")
    if not np.all(np.isfinite(data)):
        raise ConfigError(f"{name}: every value must be a finite number")
    steps = np.flatnonzero(np.diff(data[:, 0]) <= 0)
    if steps.size:
        line = rows[1 + steps[0] + 1][0]
        raise ConfigError(f"{name}: line {line}: t must be strictly increasing")
    return data[:, 0], data[:, 1:]


def input_files(config: Config) -> list[Path]:
    """The files a config names (coefficient table files, motion tables), resolved.

    A result file stores their hashes with the config text, so a resumed run refuses a
    changed input.
    """
    files = []
    for key, spec in config.data["hydrodynamics"].items():
        named = isinstance(spec, str) and key in COEFFICIENT_KEYS
        if named and spec not in builtin_table_names(key):
            path = Path(spec).expanduser()
            files.append(path if path.is_absolute() else config.base_dir / path)
    for zone in config.data["riser"]["zones"]:
        for key in COEFFICIENT_KEYS:
            spec = zone[key]
            if isinstance(spec, str) and spec not in builtin_table_names(key):
                files.append(resolve_path(spec, config.base_dir))
    lift = config.data["hydrodynamics"]["lift_model"]
    if lift["model"] == "response" and Path(lift["excitation"]).suffix.lower() in (
        ".csv",
        ".h5",
        ".hdf5",
    ):
        path = Path(lift["excitation"]).expanduser()
        files.append(path if path.is_absolute() else config.base_dir / path)
    if lift["model"] == "record":
        files.append(resolve_path(lift["record"], config.base_dir))
    inline = config.data["hydrodynamics"]["inline"]
    if inline["model"] == "response" and Path(inline["excitation"]).suffix.lower() in (
        ".csv",
        ".h5",
        ".hdf5",
    ):
        files.append(resolve_path(inline["excitation"], config.base_dir))
    for end in ("bottom", "top"):
        table = config.data["riser"][end]["motion"]["table"]
        if table is not None:
            files.append(config.base_dir / table)
        raos = config.data["riser"][end]["motion"]["raos"]
        if raos is not None:
            files.append(resolve_path(raos, config.base_dir))
    return files
