"""The metadata TOML of ``vivjax record import`` (:data:`IMPORT_SCHEMA`, docs/records.md):
the units a channel may be given in and their factors to SI, the record dataset each kind
and direction of a channel fills, the rules between keys (run names, channel units,
directions, positions, strain gauges, offset and drift removal), loading
(:func:`load_import_metadata`) and the channels of each run as the processing reads them.
Each problem is one line naming the key, the value and what is allowed (the config engine
:mod:`vivjax._io.schema`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vivjax._io.records import _FLEX, _KINDS, _RIGID
from vivjax._io.schema import Key, positive, read_config_file, show, suggest, validate

__all__ = [
    "CHANNEL_UNITS",
    "IMPORT_SCHEMA",
    "SPEED_UNITS",
    "STANDARD_GRAVITY",
    "TIME_UNITS",
    "load_import_metadata",
]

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

    **Raises:** :class:`vivjax._io.schema.ConfigError` with one line per problem.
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
