"""Wave scatter diagrams: sea states (Hs, Tp) with their probabilities of occurrence.

A scatter diagram is a CSV text file (UTF-8; lines starting with ``#`` are comments) with
the header ``significant_height,peak_period,probability`` (m, s, 1) and one row per cell
of the diagram; an optional fourth column ``name`` labels the cell. The probabilities lie
in [0, 1] and add up to 1 (within :data:`PROBABILITY_TOLERANCE`); a cell of probability 0
is allowed (it adds no damage). Every problem is one line naming the file, the row (the
data rows counted from 1, with the file's line) and what is allowed, raised as
:class:`~vivjax._io.schema.ConfigError`.

``vivjax sweep`` runs one case per cell (``sweep.scatter``) and ``vivjax post`` weights each
cell's fatigue damage by its probability (``fatigue.scatter``); docs/fatigue.md.

Imports only :mod:`vivjax._io.schema`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from vivjax._io.schema import ConfigError

__all__ = [
    "SCATTER_COLUMNS",
    "SCATTER_KEYS",
    "ScatterDiagram",
    "read_scatter",
    "scatter_case_name",
]

#: the columns of a scatter file, in order (``name`` optional)
SCATTER_COLUMNS = ("significant_height", "peak_period", "probability")
#: the model-config keys each cell sets
SCATTER_KEYS = ("environment.waves.significant_height", "environment.waves.peak_period")
#: tolerance on the sum of the probabilities
PROBABILITY_TOLERANCE = 1.0e-6


@dataclass(frozen=True)
class ScatterDiagram:
    """The cells of a scatter diagram, in the file's order."""

    path: Path
    significant_height: tuple[float, ...]
    peak_period: tuple[float, ...]
    probability: tuple[float, ...]
    names: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.probability)


def scatter_case_name(hs: float, tp: float) -> str:
    """The default label of a cell."""
    return f"Hs {hs:g} m, Tp {tp:g} s"


_ALLOWED = {
    "significant_height": "a number > 0 (m)",
    "peak_period": "a number > 0 (s)",
    "probability": "a number from 0 to 1",
}


def _number(text: str, column: str):
    try:
        x = float(text)
    except ValueError:
        return None
    if not math.isfinite(x):
        return None
    if column == "probability":
        return x if 0.0 <= x <= 1.0 else None
    return x if x > 0.0 else None


def read_scatter(path: str | Path) -> ScatterDiagram:
    """Read and check a scatter diagram file (module docstring).

    **Raises:** :class:`~vivjax._io.schema.ConfigError`, one line per problem.
    """
    path = Path(path)
    where = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"scatter diagram {where!r} does not exist", where) from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{where}: cannot read the scatter diagram ({err})", where) from None
    lines = [
        (n, line.strip())
        for n, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.strip().startswith("#")
    ]
    header_text = ", ".join(SCATTER_COLUMNS)
    if not lines:
        raise ConfigError(f"{where}: empty; expected the header {header_text} and rows", where)
    n0, head = lines[0]
    header = [h.strip() for h in head.split(",")]
    if header[:3] != list(SCATTER_COLUMNS) or header[3:] not in ([], ["name"]):
        raise ConfigError(
            f"{where}: line {n0}: header {head!r}; expected {header_text} (and optionally name)",
            where,
        )
    problems: list[str] = []
    cells: list[tuple[float, float, float, str]] = []
    for row, (n, line) in enumerate(lines[1:], start=1):
        fields = [x.strip() for x in line.split(",")]
        if len(fields) != len(header):
            problems.append(
                f"{where}: row {row} (line {n}): {len(fields)} values; expected "
                f"{len(header)} ({', '.join(header)})"
            )
            continue
        values = []
        for column, field in zip(SCATTER_COLUMNS, fields[:3], strict=True):
            x = _number(field, column)
            if x is None:
                problems.append(
                    f"{where}: row {row} (line {n}): {column} = {field!r}; allowed: "
                    f"{_ALLOWED[column]}"
                )
            values.append(x)
        if None in values:
            continue
        hs, tp, p = values
        name = fields[3] if len(fields) > 3 and fields[3] else scatter_case_name(hs, tp)
        cells.append((hs, tp, p, name))
    if not problems and not cells:
        problems.append(f"{where}: no rows after the header; give at least one cell")
    if not problems:
        total = math.fsum(c[2] for c in cells)
        if abs(total - 1.0) > PROBABILITY_TOLERANCE:
            probs = ", ".join(f"{c[2]:g}" for c in cells)
            problems.append(
                f"{where}: the probabilities ({probs}) add up to {total:.9g}; they must "
                f"add up to 1 (within {PROBABILITY_TOLERANCE:g})"
            )
    if problems:
        raise ConfigError(problems, where)
    return ScatterDiagram(
        path=path,
        significant_height=tuple(c[0] for c in cells),
        peak_period=tuple(c[1] for c in cells),
        probability=tuple(c[2] for c in cells),
        names=tuple(c[3] for c in cells),
    )
