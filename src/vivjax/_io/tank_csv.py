"""A tank's CSV file for ``vivjax record import``: the columns a run's metadata names, as
float arrays (lines above the header, a units row, blank and comment lines skipped; a
missing column, a bad cell or a short line is one problem naming the key or the file, line
and column), and the uniform time grid through the first and last sample.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from vivjax._io.schema import show, suggest

_MAX_CELL_PROBLEMS = 5


def _read_columns(path: Path, csv_opts: dict, wanted: dict[str, str], problems: list[str]):
    """The columns ``wanted`` (column -> key naming it) of a CSV as float arrays, or None.

    Lines above ``header_line`` and ``skip_rows`` rows below the header are skipped, then
    blank lines and lines starting with ``#``. Every problem is a line appended to
    ``problems`` (the key and column, or the file, line and column of a bad cell).
    """
    header, rows = None, []
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f, delimiter=csv_opts["delimiter"])
            skip = csv_opts["skip_rows"]
            try:
                for cells in reader:
                    blank = not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#")
                    if header is None:
                        if reader.line_num >= csv_opts["header_line"] and not blank:
                            header = [c.strip() for c in cells]
                        continue
                    if skip > 0:
                        skip -= 1
                        continue
                    if not blank:
                        rows.append((reader.line_num, cells))
            except csv.Error as error:
                problems.append(f"{path}: line {reader.line_num}: not a readable CSV file: {error}")
                return None
    except FileNotFoundError:
        problems.append(f"{path}: no such file")
        return None
    except IsADirectoryError:
        problems.append(f"{path}: is a folder, not a CSV file")
        return None
    except UnicodeDecodeError as error:
        problems.append(f"{path}: not UTF-8 text: {error}")
        return None
    if header is None:
        problems.append(
            f"{path}: no header row at or after csv.header_line = {csv_opts['header_line']}"
        )
        return None
    index = {}
    bad = False
    listed = ", ".join(header[:12]) + (", ..." if len(header) > 12 else "")
    for column, key in wanted.items():
        hits = [j for j, name in enumerate(header) if name == column]
        if not hits:
            problems.append(
                f"{key} = {show(column)}: no such column in {path} (its columns: "
                f"{listed}){suggest(column, header)}"
            )
            bad = True
        elif len(hits) > 1:
            problems.append(f"{key} = {show(column)}: {len(hits)} columns of {path} have this name")
            bad = True
        else:
            index[column] = hits[0]
    if not rows:
        problems.append(f"{path}: no data rows after the header")
        return None
    if bad:
        return None
    values = {c: np.empty(len(rows)) for c in wanted}
    counts = dict.fromkeys(wanted, 0)
    ncol = len(header)
    short = []
    for r, (line, cells) in enumerate(rows):
        if len(cells) < ncol and len(cells) <= max(index.values()):
            short.append(line)
            continue
        for column, j in index.items():
            text = cells[j].strip()
            try:
                x = float(text)
                ok = math.isfinite(x)
            except ValueError:
                x, ok = math.nan, False
            if not ok:
                counts[column] += 1
                if counts[column] <= _MAX_CELL_PROBLEMS:
                    what = "empty cell" if not text else f"{show(text)} is not a finite number"
                    problems.append(f"{path}: line {line}, column {column!r}: {what}")
            values[column][r] = x
    for column, n in counts.items():
        if n > _MAX_CELL_PROBLEMS:
            problems.append(
                f"{path}: column {column!r}: {n - _MAX_CELL_PROBLEMS} more bad cells not listed"
            )
    if short:
        more = f" and {len(short) - 1} more" if len(short) > 1 else ""
        problems.append(
            f"{path}: line {short[0]}{more}: fewer cells than the header's {ncol} columns"
        )
    if short or any(counts.values()):
        return None
    return values


def _uniform_grid(time: np.ndarray, path: Path, column: str, problems: list[str]):
    """(t0, dt, largest deviation) of the uniform grid through the first and last time
    (a time column rounded to fewer digits than its step is uniform within half a step),
    or None with the problem when the samples are not in order or not uniform."""
    if time.size < 4:
        problems.append(f"{path}: {time.size} samples; a run needs at least 4")
        return None
    steps = np.flatnonzero(np.diff(time) <= 0)
    if steps.size:
        i = steps[0] + 1
        problems.append(
            f"{path}: column {column!r}: time {time[i]!r} at sample {i} is not "
            f"after {time[i - 1]!r} ({steps.size} such place(s))"
        )
        return None
    k = np.arange(time.size, dtype=np.float64)
    t0 = float(time[0])
    dt = float(time[-1] - time[0]) / (time.size - 1)
    deviation = float(np.max(np.abs(time - (t0 + dt * k))))
    if deviation > 0.5 * dt:
        gap = int(np.argmax(np.diff(time)))
        problems.append(
            f"{path}: column {column!r}: not uniformly sampled (a time differs from the uniform "
            f"grid of step {dt:.6g} s by {deviation:.3g} s; the largest step is "
            f"{time[gap + 1] - time[gap]:.6g} s, after t = {time[gap]:.6g} s); the filter and "
            "the resampling need a constant step"
        )
        return None
    return float(t0), float(dt), deviation
