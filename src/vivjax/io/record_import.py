"""``vivjax record import``: a towing-tank CSV export and a metadata TOML to a record.

A tank's data file is one CSV per run with the columns its acquisition system names
(time, the carriage speed, one column per channel, in the instrument's units), often with
lines of metadata above the header and a row of units below it. The metadata TOML
(:data:`IMPORT_SCHEMA`, checked by the config engine :mod:`vivjax.io.schema`, so a bad key
is one line naming the key, the value and what is allowed) says what each column is: the
record-level model and water, and per channel its kind (acceleration, strain,
displacement, force, tension, imposed displacement), direction, position along the riser,
units and calibration factor ``value = scale * raw + offset``. Each run is processed in
these steps, each written to the run's ``provenance_*`` attributes with its parameters and
what it found:

1. ``calibration``: ``x = (scale * raw + offset) * u``, ``u`` the factor from the
   channel's units to SI (``g`` = 9.80665 m/s2, ``ustrain`` = 1e-6, ``mm`` = 1e-3 m, ...);
   the time column's samples are replaced by the uniform grid ``t_k = t_0 + k / f_s``
   through its first and last time (refused when a time is off it by half a step).
2. ``steady_interval``: the carriage speed (optionally smoothed by a centred moving
   average) within ``max(tolerance, relative_tolerance * U)`` of its plateau ``U`` (the
   median over the interval, found by fixed-point iteration from the median of the
   samples above half the top speed), the longest such stretch, at least
   ``min_duration`` long; trimmed by ``trim_start`` / ``trim_end``, it is the run's
   ``window`` and its mean speed the run's ``tow_speed``. The pre-run and post-run rest
   intervals are the samples before the carriage leaves and after it returns into the
   band about zero (the post-run one after ``settle`` s).
3. ``zero``: subtract the mean over the pre-run rest interval (``pre_run``) or over the
   window (``steady``).
4. ``drift``: subtract a line: through the means of the pre-run and post-run rest
   intervals (with ``pre_run``), or the least-squares line over the window (``steady``).
5. ``lowpass``: a Butterworth low-pass of order N run forwards and backwards
   (``scipy.signal.sosfiltfilt``): zero phase, gain ``1 / (1 + (tan(pi f / f_s) /
   tan(pi f_c / f_s))^(2N))`` (the square of the bilinear-transform Butterworth's).
6. ``resample``: to a uniform rate, polyphase (``scipy.signal.resample_poly``, its own
   anti-aliasing FIR) or linear interpolation; the new times are ``t_0 + k / rate``.
7. ``noise_std``: the standard deviation of each processed channel about its
   least-squares line over the pre-run rest interval, the channel's measurement noise
   (the model is at rest in still water); ``order / cutoff`` s (the filter's transient)
   and the polyphase FIR's half length are left out at both ends of the interval.

The record is validated (:func:`vivjax.io.records.validate_record` rules) and written
atomically; the output may not be one of the inputs. Imports only :mod:`vivjax.io`
modules and :mod:`vivjax.errors`.
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import h5py
import numpy as np

from vivjax.io.files import claim_output
from vivjax.io.records import (
    _FLEX,
    _KINDS,
    _RIGID,
    ModelInfo,
    Record,
    RecordError,
    Run,
    _check_tree,
    _Dataset,
    _Group,
    _tree_from_record,
    _write_tree,
    validate_record,
)
from vivjax.io.schema import (
    ConfigError,
    Key,
    positive,
    read_config_file,
    show,
    suggest,
    validate,
)

__all__ = ["IMPORT_SCHEMA", "STANDARD_GRAVITY", "import_record", "load_import_metadata"]

#: standard acceleration of gravity, m/s2 (3rd CGPM, 1901; ISO 80000-3): the unit ``g``
STANDARD_GRAVITY = 9.80665

#: channel kind -> {unit: factor to SI}
CHANNEL_UNITS: dict[str, dict[str, float]] = {
    "acceleration": {"m/s2": 1.0, "mm/s2": 1e-3, "g": STANDARD_GRAVITY},
    "strain": {"1": 1.0, "ustrain": 1e-6},
    "displacement": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "imposed_displacement": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "force": {"N": 1.0, "kN": 1e3},
    "tension": {"N": 1.0, "kN": 1e3},
}
SPEED_UNITS = {"m/s": 1.0, "cm/s": 1e-2, "mm/s": 1e-3}
TIME_UNITS = {"s": 1.0, "ms": 1e-3}
#: (record kind, channel kind, direction) -> record dataset
_TARGETS = {
    (_RIGID, "displacement", "cf"): "displacement_cf",
    (_RIGID, "displacement", "il"): "displacement_il",
    (_RIGID, "force", "il"): "force_drag",
    (_RIGID, "force", "cf"): "force_lift",
    (_RIGID, "imposed_displacement", "cf"): "forced_motion_cf",
    (_FLEX, "acceleration", "cf"): "acceleration_cf",
    (_FLEX, "acceleration", "il"): "acceleration_il",
    (_FLEX, "strain", "axial"): "strain",
    (_FLEX, "displacement", "cf"): "tracking_cf",
    (_FLEX, "displacement", "il"): "tracking_il",
    (_FLEX, "tension", "axial"): "axial_tension",
}
#: per-position datasets of a flexible riser -> the /model dataset of their positions
_PER_POSITION = {
    "acceleration_cf": "sensor",
    "acceleration_il": "sensor",
    "strain": "gauge",
    "tracking_cf": "target",
    "tracking_il": "target",
}
_MAX_CELL_PROBLEMS = 5

_opt = None  # an optional key's default


def _channel_schema() -> dict:
    kinds = tuple(CHANNEL_UNITS)
    return {
        "name": Key("str", doc="the channel's label (messages, provenance)"),
        "column": Key("str", doc="its column in the CSV header"),
        "kind": Key("str", doc="what it measures", choices=kinds),
        "direction": Key(
            "str",
            "",
            doc="cf (cross-flow, +y), il (in-line, +x, the tow direction) or axial (the "
            "default of strain and tension)",
            choices=("", "cf", "il", "axial"),
        ),
        "units": Key("str", doc="units of scale * raw + offset (docs/records.md)"),
        "scale": Key("float", 1.0, "units per raw unit", "calibration factor"),
        "offset": Key("float", 0.0, "units", "calibration offset: value = scale * raw + offset"),
        "position": Key(
            "float", _opt, "m", "arc length from the bottom end (flexible risers)", minimum=0.0
        ),
        "angle_deg": Key(
            "float", _opt, "deg", "strain gauge angle from in-line (+x) towards cross-flow (+y)"
        ),
        "radius": positive("strain gauge distance from the axis (default diameter / 2)", "m", _opt),
        "zero": Key(
            "str",
            "",
            doc="offset removal of this channel (default processing.zero.method)",
            choices=("", "pre_run", "steady", "none"),
        ),
        "drift": Key(
            "str",
            "",
            doc="drift removal of this channel (default processing.drift.method)",
            choices=("", "linear", "none"),
        ),
    }


#: the metadata TOML of ``vivjax record import`` (docs/records.md, "Importing a tank file")
IMPORT_SCHEMA: dict = {
    "kind": Key("str", doc="the test", choices=_KINDS),
    "facility": Key("str", "", doc="the towing tank"),
    "description": Key("str", "", doc="the campaign"),
    "model": {
        "diameter": positive("outer diameter", "m"),
        "length": positive("immersed length", "m"),
        "mass": positive("moving mass (rigid) or total mass", "kg", _opt),
        "mass_per_length": positive("mass per length", "kg/m", _opt),
        "dof": Key(
            "str",
            _opt,
            doc="rigid cylinder: degrees of freedom",
            choices=("fixed", "cf", "cf_il", "forced_cf"),
        ),
        "stiffness_cf": positive("cross-flow spring stiffness", "N/m", _opt),
        "stiffness_il": positive("in-line spring stiffness", "N/m", _opt),
        "damping_ratio_cf": positive("cross-flow damping ratio", "1", _opt, strict=False),
        "damping_ratio_il": positive("in-line damping ratio", "1", _opt, strict=False),
        "bending_stiffness": positive("flexible riser: EI", "N m2", _opt),
        "axial_stiffness": positive("flexible riser: EA", "N", _opt),
        "top_tension": positive("flexible riser: top tension", "N", _opt),
        "pretension": positive("flexible riser: pretension", "N", _opt),
        "roughness_kd": positive("roughness k/D", "1", _opt, strict=False),
        "turbulence_intensity": positive("turbulence intensity", "1", _opt, strict=False),
    },
    "environment": {
        "water_density": positive("water density", "kg/m3"),
        "kinematic_viscosity": positive("kinematic viscosity", "m2/s"),
    },
    "csv": {
        "delimiter": Key("str", ",", doc="column separator (one character)"),
        "header_line": Key(
            "int", 1, "", "line number of the header row (lines above skipped)", minimum=1
        ),
        "skip_rows": Key("int", 0, "", "rows after the header to skip (a units row)", minimum=0),
    },
    "processing": {
        "steady": {
            "relative_tolerance": Key(
                "float",
                0.02,
                "1",
                "speed band about the plateau, fraction of it",
                minimum=0.0,
                exclusive_minimum=True,
                maximum=0.5,
            ),
            "tolerance": positive("speed band about the plateau, at least", "m/s", 0.0, False),
            "min_duration": positive("shortest steady interval", "s", 5.0),
            "smoothing": positive("moving-average width on the speed", "s", 0.0, False),
            "trim_start": positive("cut from the start of the steady interval", "s", 0.0, False),
            "trim_end": positive("cut from the end of the steady interval", "s", 0.0, False),
        },
        "zero": {
            "method": Key(
                "str",
                "pre_run",
                doc="offset removal: mean over the pre-run rest interval, over the window, or none",
                choices=("pre_run", "steady", "none"),
            ),
            "min_rest_duration": positive("shortest rest interval", "s", 1.0),
            "settle": positive("wait after the carriage stops (post-run rest)", "s", 0.0, False),
        },
        "drift": {
            "method": Key("str", "none", doc="linear drift removal", choices=("linear", "none")),
        },
        "lowpass": {
            "cutoff": positive("Butterworth cut-off frequency (none: no filter)", "Hz", _opt),
            "order": Key("int", 4, "", "Butterworth order", minimum=1, maximum=10),
        },
        "resample": {
            "rate": positive("output sample rate (none: keep the input's)", "Hz", _opt),
            "method": Key("str", "polyphase", doc="resampling", choices=("polyphase", "linear")),
        },
        "noise_std": Key("bool", True, "", "store noise_std from the pre-run rest interval"),
    },
    "channels": [_channel_schema()],
    "runs": [
        {
            "name": Key("str", doc="run name in the record"),
            "file": Key("path", doc="the run's CSV, relative to the TOML"),
            "time_column": Key("str", "time", doc="column of the sample times"),
            "time_units": Key(
                "str", "s", doc="units of the time column", choices=tuple(TIME_UNITS)
            ),
            "speed_column": Key("str", doc="column of the carriage speed"),
            "speed_units": Key(
                "str", "m/s", doc="units of the speed column", choices=tuple(SPEED_UNITS)
            ),
            "speed_scale": Key("float", 1.0, "", "calibration factor of the speed column"),
            "tow_speed": positive(
                "tow speed (default: the steady interval's mean)", "m/s", _opt, False
            ),
            "pre_run": Key(
                "floats", _opt, "s", "[t0, t1] rest interval before the run (default: detected)"
            ),
            "post_run": Key(
                "floats", _opt, "s", "[t0, t1] rest interval after the run (default: detected)"
            ),
            "channels": [_channel_schema()],
        }
    ],
}


@dataclass(frozen=True)
class _Channel:
    name: str
    column: str
    kind: str
    direction: str
    units: str
    scale: float
    offset: float
    position: float | None
    angle_deg: float | None
    radius: float | None
    zero: str
    drift: str
    dataset: str
    key: str  # its key path in the TOML, for messages


def _cross_checks(cfg: dict, add_line) -> None:
    said: set[str] = set()

    def add(line: str) -> None:  # the shared [[channels]] are checked with every run: once
        if line not in said:
            said.add(line)
            add_line(line)

    kind = cfg["kind"]
    model = cfg["model"]
    if not cfg["runs"]:
        add("runs: list at least one run ([[runs]] with name, file, speed_column)")
    names = [r["name"] for r in cfg["runs"]]
    for i, name in enumerate(names):
        if "/" in name or name in ("", ".", ".."):
            add(f"runs.{i}.name = {show(name)}: a run name is not empty and has no '/'")
        elif name in names[:i]:
            add(f"runs.{i}.name = {show(name)}: also the name of runs.{names.index(name)}")
    if len(cfg["csv"]["delimiter"]) != 1:
        add(f"csv.delimiter = {show(cfg['csv']['delimiter'])}: must be one character")
    for i, run in enumerate(cfg["runs"]):
        for key in ("pre_run", "post_run"):
            span = run[key]
            if span is not None and not (len(span) == 2 and span[0] < span[1]):
                add(f"runs.{i}.{key} = {show(span)}: expected [t0, t1] with t0 < t1 (s)")
        channels = run["channels"] or cfg["channels"]
        where = f"runs.{i}.channels" if run["channels"] else "channels"
        if not channels:
            add(f"runs.{i}: no channels (give [[channels]] for every run or [[runs.channels]])")
        seen: dict = {}
        for j, ch in enumerate(channels):
            _check_channel(ch, f"{where}.{j}", kind, model, cfg["processing"], seen, add)
    flexible_sensors = any(
        ch["kind"] == "acceleration"
        for run in cfg["runs"]
        for ch in (run["channels"] or cfg["channels"])
    )
    if kind == _FLEX and cfg["runs"] and not flexible_sensors:
        add(
            "channels: a flexible_riser record needs an 'acceleration' channel "
            "(its positions are the record's sensor_arc_length)"
        )


def _direction(ch: dict) -> str:
    if ch["direction"] or ch["kind"] not in ("strain", "tension"):
        return ch["direction"]
    return "axial"


def _check_channel(ch: dict, key: str, kind: str, model: dict, processing: dict, seen, add):
    allowed_units = CHANNEL_UNITS[ch["kind"]]
    if ch["units"] not in allowed_units:
        units = ", ".join(repr(u) for u in allowed_units)
        same = [u for u in allowed_units if u.lower() == ch["units"].lower()]
        hint = f" (did you mean '{same[0]}'?)" if same else suggest(ch["units"], allowed_units)
        add(f"{key}.units = {show(ch['units'])}: allowed for kind {ch['kind']!r}: {units}{hint}")
    if not _direction(ch):
        add(f"{key}.direction: missing required key (cf, il or axial)")
        return
    target = _TARGETS.get((kind, ch["kind"], _direction(ch)))
    if target is None:
        pairs = [f"{k} {d}" for (rk, k, d) in _TARGETS if rk == kind]
        add(
            f"{key}: kind {ch['kind']!r} with direction {_direction(ch)!r} is not a channel "
            f"of a {kind} record; allowed (kind direction): {', '.join(pairs)}"
        )
        return
    per_position = target in _PER_POSITION
    if per_position:
        if ch["position"] is None:
            add(
                f"{key}.position: missing required key (arc length from the bottom end, m; "
                f"a {ch['kind']} channel of a flexible riser)"
            )
        elif ch["position"] > model["length"]:
            add(
                f"{key}.position = {show(ch['position'])}: must be <= model.length = "
                f"{show(model['length'])}"
            )
    elif ch["position"] is not None:
        add(
            f"{key}.position = {show(ch['position'])}: only per-position channels "
            "(acceleration, strain, displacement of a flexible riser) have one"
        )
    if target == "strain" and ch["angle_deg"] is None:
        add(
            f"{key}.angle_deg: missing required key (gauge angle from in-line towards "
            "cross-flow, deg)"
        )
    if target != "strain":
        for name in ("angle_deg", "radius"):
            if ch[name] is not None:
                add(f"{key}.{name} = {show(ch[name])}: only strain gauges have one")
    zero = ch["zero"] or processing["zero"]["method"]
    drift = ch["drift"] or processing["drift"]["method"]
    if drift == "linear" and zero == "none":
        add(
            f"{key}: drift 'linear' needs zero 'pre_run' or 'steady' (the line goes through "
            "the rest or the steady samples), got zero 'none'"
        )
    if ch["name"] in seen:
        add(f"{key}.name = {show(ch['name'])}: also the name of {seen[ch['name']]}")
    seen.setdefault(ch["name"], key)
    slot = (target, ch["position"], ch["angle_deg"]) if per_position else (target,)
    if slot in seen:
        add(
            f"{key}: measures what {seen[slot]} measures ({target}"
            + (f" at {ch['position']} m" if per_position else "")
            + ")"
        )
    seen.setdefault(slot, key)


def load_import_metadata(path: str | Path) -> dict:
    """The checked metadata TOML (or YAML) of :func:`import_record`, defaults filled in.

    **Raises:** :class:`vivjax.io.schema.ConfigError` with one line per problem.
    """
    raw, _, _ = read_config_file(path, "import metadata")
    return validate(IMPORT_SCHEMA, raw, _cross_checks, source=str(path))


def _channels(cfg: dict) -> list[list[_Channel]]:
    kind, processing = cfg["kind"], cfg["processing"]
    out = []
    for i, run in enumerate(cfg["runs"]):
        where = f"runs.{i}.channels" if run["channels"] else "channels"
        out.append(
            [
                _Channel(
                    name=ch["name"],
                    column=ch["column"],
                    kind=ch["kind"],
                    direction=_direction(ch),
                    units=ch["units"],
                    scale=ch["scale"],
                    offset=ch["offset"],
                    position=ch["position"],
                    angle_deg=ch["angle_deg"],
                    radius=ch["radius"],
                    zero=ch["zero"] or processing["zero"]["method"],
                    drift=ch["drift"] or processing["drift"]["method"],
                    dataset=_TARGETS[(kind, ch["kind"], _direction(ch))],
                    key=f"{where}.{j}",
                )
                for j, ch in enumerate(run["channels"] or cfg["channels"])
            ]
        )
    return out


# --- The CSV file ------------------------------------------------------------------------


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


# --- The steps ----------------------------------------------------------------------------


def _moving_average(x: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return x
    kernel = np.ones(width)
    return np.convolve(x, kernel, "same") / np.convolve(np.ones_like(x), kernel, "same")


def _longest_run(mask: np.ndarray) -> tuple[int, int] | None:
    """(first, last) index of the longest stretch of True, or None."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    if starts.size == 0:
        return None
    k = int(np.argmax(ends - starts))
    return int(starts[k]), int(ends[k])


def detect_steady(time, speed, steady: dict, fs: float):
    """The steady interval of a run from its carriage speed (m/s).

    Returns ``(i0, i1, plateau, band, smoothed)``: the first and last sample of the longest stretch
    where the (smoothed) speed magnitude is within ``band = max(tolerance,
    relative_tolerance * plateau)`` of the plateau, the plateau being the median over that
    stretch (a fixed point, started from the median of the samples above half the top
    speed), and the smoothed speed magnitude. ``None`` when the carriage never moves.
    """
    width = int(round(steady["smoothing"] * fs)) // 2 * 2 + 1
    s = _moving_average(np.abs(speed), width)
    top = float(np.max(s))
    if not top > 0:
        return None
    plateau = float(np.median(s[s >= 0.5 * top]))
    found = None
    for _ in range(50):
        band = max(steady["tolerance"], steady["relative_tolerance"] * plateau)
        run = _longest_run(np.abs(s - plateau) <= band)
        if run is None:
            break
        new = float(np.median(s[run[0] : run[1] + 1]))
        if run == found and new == plateau:
            break
        found, plateau = run, new
    if found is None:
        return None
    band = max(steady["tolerance"], steady["relative_tolerance"] * plateau)
    return found[0], found[1], plateau, band, s


@dataclass
class _RunResult:
    run: Run
    attrs: dict
    dataset_attrs: dict
    summary: str


def _interval_mask(t: np.ndarray, span) -> np.ndarray:
    return (t >= span[0] - 1e-12) & (t <= span[1] + 1e-12)


def _process_run(i, run_cfg, channels, cfg, base_dir, positions, problems):
    """One run through the steps; None (with problems appended) when it cannot be."""
    from scipy import signal

    path = Path(run_cfg["file"]).expanduser()
    path = path if path.is_absolute() else base_dir / path
    tag = f"runs.{i} ({run_cfg['name']!r})"
    wanted = {run_cfg["time_column"]: f"runs.{i}.time_column"}
    wanted.setdefault(run_cfg["speed_column"], f"runs.{i}.speed_column")
    for ch in channels:
        wanted.setdefault(ch.column, f"{ch.key}.column")
    columns = _read_columns(path, cfg["csv"], wanted, problems)
    if columns is None:
        return None
    time_raw = columns[run_cfg["time_column"]] * TIME_UNITS[run_cfg["time_units"]]
    grid = _uniform_grid(time_raw, path, run_cfg["time_column"], problems)
    if grid is None:
        return None
    t0, dt, jitter = grid
    fs = 1.0 / dt
    n = time_raw.size
    t = t0 + dt * np.arange(n)
    speed = (
        columns[run_cfg["speed_column"]]
        * run_cfg["speed_scale"]
        * SPEED_UNITS[run_cfg["speed_units"]]
    )
    proc = cfg["processing"]
    steady = proc["steady"]
    found = detect_steady(t, speed, steady, fs)
    if found is None:
        problems.append(
            f"{tag}: the carriage speed (column {run_cfg['speed_column']!r}) is zero "
            "throughout; no steady interval"
        )
        return None
    i0, i1, plateau, band, smooth = found
    duration = t[i1] - t[i0]
    if duration < steady["min_duration"]:
        problems.append(
            f"{tag}: no steady interval of processing.steady.min_duration = "
            f"{steady['min_duration']:g} s: the carriage speed stays within {band:.3g} m/s of "
            f"its plateau {plateau:.4g} m/s for {duration:.3g} s at most (relative_tolerance = "
            f"{steady['relative_tolerance']:g}, tolerance = {steady['tolerance']:g} m/s)"
        )
        return None
    window = (t[i0] + steady["trim_start"], t[i1] - steady["trim_end"])
    if not window[1] - window[0] > 0:
        problems.append(
            f"{tag}: trim_start + trim_end = "
            f"{steady['trim_start'] + steady['trim_end']:g} s leave nothing of the "
            f"steady interval [{t[i0]:.6g}, {t[i1]:.6g}] s"
        )
        return None
    in_window = _interval_mask(t, window)

    # rest intervals: before the carriage leaves the band about zero, after it comes back
    zero_cfg = proc["zero"]
    moving = np.flatnonzero(smooth > band)
    rest = {}
    if run_cfg["pre_run"] is not None:
        rest["pre_run"] = (tuple(run_cfg["pre_run"]), "given")
    elif moving.size and moving[0] > 0:
        rest["pre_run"] = ((t[0], t[moving[0] - 1]), "detected")
    if run_cfg["post_run"] is not None:
        rest["post_run"] = (tuple(run_cfg["post_run"]), "given")
    elif moving.size and moving[-1] < n - 1:
        start = t[moving[-1] + 1] + zero_cfg["settle"]
        if start < t[-1]:
            rest["post_run"] = ((start, t[-1]), "detected")
    masks = {}
    for name, (span, how) in list(rest.items()):
        mask = _interval_mask(t, span)
        long_enough = span[1] - span[0] >= zero_cfg["min_rest_duration"]
        if mask.sum() < 2 or (how == "detected" and not long_enough):
            del rest[name]
        else:
            masks[name] = mask

    def named(chs: list[_Channel]) -> str:
        text = ", ".join(f"{ch.key} ({ch.name!r})" for ch in chs[:3])
        return text + (f" and {len(chs) - 3} more" if len(chs) > 3 else "")

    needs = {
        "pre_run": ("zero = 'pre_run'", [ch for ch in channels if ch.zero == "pre_run"]),
        "post_run": (
            "drift = 'linear' with zero = 'pre_run'",
            [ch for ch in channels if ch.zero == "pre_run" and ch.drift == "linear"],
        ),
    }
    missing = False
    for name, (why, chs) in needs.items():
        if chs and name not in masks:
            missing = True
            problems.append(
                f"{tag}: no {name.replace('_', '-')} rest interval of at least "
                f"processing.zero.min_rest_duration = {zero_cfg['min_rest_duration']:g} s (the "
                f"carriage speed within {band:.3g} m/s of zero) for {why} of {named(chs)}; "
                f"give runs.{i}.{name} = [t0, t1]"
            )
    if missing:
        return None

    # calibration, zero, drift
    series: dict[str, np.ndarray] = {}
    info: dict[str, dict] = {}
    for ch in channels:
        to_si = CHANNEL_UNITS[ch.kind][ch.units]
        x = (ch.scale * columns[ch.column] + ch.offset) * to_si
        c, slope, t_ref = 0.0, 0.0, 0.0
        if ch.zero == "pre_run":
            pre = masks["pre_run"]
            c, t_ref = float(np.mean(x[pre])), float(np.mean(t[pre]))
            if ch.drift == "linear":
                post = masks["post_run"]
                slope = (float(np.mean(x[post])) - c) / (float(np.mean(t[post])) - t_ref)
        elif ch.zero == "steady":
            tw, xw = t[in_window], x[in_window]
            c, t_ref = float(np.mean(xw)), float(np.mean(tw))
            if ch.drift == "linear":
                slope = float(np.sum((tw - t_ref) * (xw - c)) / np.sum((tw - t_ref) ** 2))
        series[ch.name] = x - c - slope * (t - t_ref)
        info[ch.name] = {"to_si": to_si, "zero_removed": c, "drift_removed": slope, "t_ref": t_ref}

    steps = ["calibration", "steady_interval"]
    if any(ch.zero != "none" for ch in channels):
        steps.append("zero")
    if any(ch.drift == "linear" for ch in channels):
        steps.append("drift")

    low = proc["lowpass"]
    rate = proc["resample"]["rate"]
    if low["cutoff"] is not None:
        limit, why = 0.5 * fs, f"half the sample rate of {path} ({fs:.6g} Hz)"
        if rate is not None and 0.5 * rate < limit:
            limit, why = 0.5 * rate, f"half of processing.resample.rate = {rate:g} Hz"
        if not low["cutoff"] < limit:
            problems.append(
                f"processing.lowpass.cutoff = {show(low['cutoff'])}: must be < "
                f"{limit:.6g} Hz, {why}"
            )
            return None
        sos = signal.butter(low["order"], low["cutoff"], fs=fs, output="sos")
        for name in series:
            series[name] = signal.sosfiltfilt(sos, series[name])
        steps.append("lowpass")

    t_out = t
    ratio = None
    if rate is not None:
        method = proc["resample"]["method"]
        count = int(np.floor((t[-1] - t0) * rate * (1 + 1e-12))) + 1
        t_out = t0 + np.arange(count) / rate
        if method == "polyphase":
            ratio = Fraction(rate / fs).limit_denominator(1000)
            if abs(ratio * fs - rate) > 1e-6 * rate:
                problems.append(
                    f"processing.resample.rate = {show(rate)}: not p/q times the sample rate "
                    f"{fs:.6g} Hz of {path} with q <= 1000; use processing.resample.method = "
                    "'linear'"
                )
                return None
            for name in series:
                y = signal.resample_poly(
                    series[name], ratio.numerator, ratio.denominator, padtype="line"
                )
                series[name] = y[:count]  # it returns ceil(n p / q) >= count samples
        else:
            for name in series:
                series[name] = np.interp(t_out, t, series[name])
        steps.append("resample")

    # assemble the record's datasets
    datasets: dict[str, np.ndarray] = {}
    ds_attrs: dict[str, dict] = {}
    by_dataset: dict[str, list[_Channel]] = {}
    for ch in channels:
        by_dataset.setdefault(ch.dataset, []).append(ch)
    for name, members in by_dataset.items():
        group = _PER_POSITION.get(name)
        if group is None:
            slots = [members[0]]
            datasets[name] = series[members[0].name]
        else:
            keys = positions[group]
            slots = [None] * len(keys)
            for ch in members:
                slots[keys.index(_slot_key(ch))] = ch
            datasets[name] = np.stack(
                [
                    series[ch.name] if ch is not None else np.full(t_out.size, np.nan)
                    for ch in slots
                ],
                axis=1,
            )
        ds_attrs[name] = _channel_attrs(slots, info, group is not None)

    noise = {}
    pre_out = None
    # the filter's transients (order / cutoff) and the polyphase FIR's half length (10
    # max(up, down) input samples) at both ends of the rest interval are left out of the
    # noise estimate: the record's start, and the tow that a zero-phase filter smears back
    edge = low["order"] / low["cutoff"] if "lowpass" in steps else 0.0
    if ratio is not None:
        edge += 10 * max(ratio.numerator, ratio.denominator) / fs
    if "pre_run" in rest:
        span = rest["pre_run"][0]
        noise_span = (max(span[0], t0) + edge, span[1] - edge)  # both: zero phase
        pre_out = _interval_mask(t_out, noise_span)
    if proc["noise_std"] and pre_out is not None and pre_out.sum() >= 2:
        attrs_noise = {"provenance_noise_interval": list(noise_span)}
        for name, data in datasets.items():
            if data.ndim == 1:
                noise[name] = float(_detrended_std(t_out[pre_out], data[pre_out])[0])
            elif not np.isnan(data).all(axis=0).any():
                noise[name] = _detrended_std(t_out[pre_out], data[pre_out])
        if noise:
            steps.append("noise_std")
    else:
        attrs_noise = {}

    speed_w = np.abs(speed[in_window])
    tow_speed = (
        run_cfg["tow_speed"] if run_cfg["tow_speed"] is not None else float(np.mean(speed_w))
    )
    attrs = {
        "provenance_steps": steps,
        "provenance_source": str(run_cfg["file"]),
        "provenance_source_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "provenance_time_column": run_cfg["time_column"],
        "provenance_speed_column": run_cfg["speed_column"],
        "provenance_sample_rate": fs,
        "provenance_time_jitter": jitter,
        "provenance_steady_interval": [t[i0], t[i1]],
        "provenance_steady_plateau": plateau,
        "provenance_steady_band": band,
        "provenance_steady_speed": float(np.mean(speed_w)),
        "provenance_steady_speed_std": float(np.std(speed_w)),
        "provenance_steady_min_duration": steady["min_duration"],
        "provenance_steady_smoothing": steady["smoothing"],
        "provenance_steady_trim": [steady["trim_start"], steady["trim_end"]],
    }
    attrs.update(attrs_noise if noise else {})
    for name, (span, how) in rest.items():
        attrs[f"provenance_{name}_interval"] = list(span)
        attrs[f"provenance_{name}_interval_source"] = how
    if "lowpass" in steps:
        attrs["provenance_lowpass_filter"] = "butterworth, scipy.signal.sosfiltfilt (zero phase)"
        attrs["provenance_lowpass_cutoff"] = low["cutoff"]
        attrs["provenance_lowpass_order"] = low["order"]
    if "resample" in steps:
        attrs["provenance_resample_rate"] = rate
        attrs["provenance_resample_method"] = proc["resample"]["method"]
        if ratio is not None:
            attrs["provenance_resample_ratio"] = [ratio.numerator, ratio.denominator]
    run = Run(
        name=run_cfg["name"],
        time=t_out,
        tow_speed=tow_speed,
        window=window,
        noise_std=noise or None,
        **datasets,
    )
    out_rate = rate if rate is not None else fs
    summary = (
        f"{run_cfg['name']}: steady {t[i0]:.6g} to {t[i1]:.6g} s at {plateau:.4g} m/s, "
        f"window {window[0]:.6g} to {window[1]:.6g} s, {fs:.6g} -> {out_rate:.6g} Hz, "
        f"{len(channels)} channels"
    )
    return _RunResult(run, attrs, ds_attrs, summary)


def _detrended_std(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Standard deviation about the least-squares line of each column of ``x(t)``: the
    noise of a channel at rest, without what is left of a slow drift."""
    x = x.reshape(t.size, -1)
    basis = np.stack([np.ones_like(t), t - t.mean()], axis=1)
    coef = np.linalg.lstsq(basis, x, rcond=None)[0]
    return np.sqrt(np.mean((x - basis @ coef) ** 2, axis=0))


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


def import_record(metadata: str | Path, output: str | Path, *, verbose: bool = False) -> Record:
    """Import a tank's CSV files described by the metadata TOML ``metadata`` into the
    record ``output`` (HDF5), through the steps of :mod:`vivjax.io.record_import`.

    Returns the :class:`vivjax.io.records.Record` written. **Raises:**
    :class:`vivjax.io.schema.ConfigError` listing every problem of the metadata and the
    CSV files (nothing is written); :class:`vivjax.io.files.OutputError` for an output
    that is an input, a folder or in a folder that does not exist.
    """
    metadata = Path(metadata)
    cfg = load_import_metadata(metadata)
    base_dir = metadata.parent
    inputs = [metadata]
    for run in cfg["runs"]:
        path = Path(run["file"]).expanduser()
        inputs.append(path if path.is_absolute() else base_dir / path)
    with claim_output(output, inputs) as out:
        channel_lists = _channels(cfg)
        positions = _positions(channel_lists)
        problems: list[str] = []
        results = []
        for i, (run_cfg, channels) in enumerate(zip(cfg["runs"], channel_lists, strict=True)):
            result = _process_run(i, run_cfg, channels, cfg, base_dir, positions, problems)
            if result is not None:
                results.append(result)
        if problems:
            raise ConfigError(list(dict.fromkeys(problems)), str(metadata))
        record = _record(cfg, positions, [r.run for r in results])
        root, tree_problems = _tree_from_record(record)
        root.attrs["provenance_tool"] = "vivjax record import"
        root.attrs["provenance_metadata"] = metadata.name
        root.attrs["provenance_metadata_sha256"] = hashlib.sha256(metadata.read_bytes()).hexdigest()
        runs = root.members["runs"]
        assert isinstance(runs, _Group)  # the tree of a Record has its runs group
        for result in results:
            group = runs.members[result.run.name]
            assert isinstance(group, _Group)
            group.attrs.update({k: _h5_value(v) for k, v in result.attrs.items()})
            for name, extra in result.dataset_attrs.items():
                member = group.members[name]
                assert isinstance(member, _Dataset)
                member.attrs.update({k: _h5_value(v) for k, v in extra.items()})
        problems = tree_problems + [
            f"{_toml_table(p)}: {m.replace('attribute', 'key')}" for p, m in _check_tree(root)
        ]
        if problems:  # a record rule the metadata checks do not cover (dof needs springs)
            raise ConfigError(problems, str(metadata))
        _write_tree(out, root)
        if verbose:
            for result in results:
                print(result.summary)
    return record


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


def import_main(metadata: str | Path, output: str | Path) -> int:
    """``vivjax record import META.toml -o RECORD.h5`` for scripts: 0, or 2 with every
    problem on stderr as ``vivjax: ...`` lines (:func:`vivjax._exit.exit_status`)."""
    from vivjax._exit import exit_status

    def run() -> None:
        record = import_record(metadata, output, verbose=True)
        print(f"wrote {output}: {len(record.runs)} runs, {record.kind}")

    return exit_status(run)


def check_record(path: str | Path) -> None:
    """``vivjax record check RECORD.h5``: nothing when the record is valid, else
    :class:`RecordError` with every problem (its first line names the file)."""
    problems = validate_record(path)
    if problems:
        raise RecordError(path, problems)


def check_main(path: str | Path) -> int:
    """:func:`check_record` for scripts: 0 when valid (a line saying so), else 2 with every
    problem on stderr (:func:`vivjax._exit.exit_status`)."""
    from vivjax._exit import exit_status

    def run() -> None:
        check_record(path)
        print(f"{path}: a valid record")

    return exit_status(run)
