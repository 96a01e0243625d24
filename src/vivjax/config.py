"""Configuration: schema, validation with clear errors, defaults, loading from TOML or YAML.

A config file (TOML, or the same schema in YAML) is read into a plain dict, checked
against :data:`SCHEMA` (unknown keys, types, ranges, cross-field rules) and turned into a
:class:`vivjax.model.Model` plus the run settings. Every error is a :class:`ConfigError`
whose message names the key, the value and what is allowed, so the CLI can print one line.
The reference of every key, with unit and default, is ``docs/config.md`` (generated from
this schema by :func:`schema_markdown`).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax.numpy as jnp
import numpy as np
import yaml

REQUIRED = object()


class ConfigError(ValueError):
    """A config value is missing, unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class Key:
    """One config key: type, default, unit, description and an optional check."""

    kind: str  # float | int | bool | str | vec3 | floats | node | coefficient | table
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""
    choices: tuple = ()
    minimum: float | None = None
    exclusive_minimum: bool = False


def _pos(doc, unit, default=REQUIRED, strict=True):
    return Key("float", default, unit, doc, minimum=0.0, exclusive_minimum=strict)


SCHEMA: dict[str, Any] = {
    "environment": {
        "water_depth": _pos("depth of the flat seabed below the mean surface", "m", 2500.0),
        "water_density": _pos("sea water density; 0 puts the riser in air", "kg/m3", 1025.0, False),
        "kinematic_viscosity": _pos("kinematic viscosity of the water", "m2/s", 1.0e-6),
        "gravity": _pos("acceleration of gravity", "m/s2", 9.81, False),
        "current": {
            "profile": Key("str", "none", "", "current profile",
                           choices=("none", "uniform", "linear", "table")),
            "surface_speed": _pos("speed at the surface (uniform: everywhere)", "m/s", 0.0, False),
            "zero_depth": _pos("depth where the linear profile reaches zero", "m", 1000.0),
            "heading_deg": Key("float", 0.0, "deg", "direction the current flows towards, "
                               "from +x towards +y"),
            "depths": Key("floats", None, "m", "table: depths below the surface, increasing"),
            "speeds": Key("floats", None, "m/s", "table: speeds at the depths"),
            "headings_deg": Key("floats", None, "deg", "table: headings at the depths "
                                "(default: heading_deg everywhere)"),
            "ramp": _pos("duration of the smooth start-up ramp (0: none)", "s", 0.0, False),
        },
        "seabed": {
            "stiffness": _pos("normal stiffness per unit contact length", "N/m/m", 1.0e5, False),
            "damping": _pos("normal damping per unit contact length", "N s/m/m", 1.0e3, False),
            "friction": _pos("Coulomb friction coefficient", "", 0.0, False),
            "friction_velocity": _pos("speed below which friction is smoothed", "m/s", 0.01),
        },
        "waves": {
            "theory": Key("str", "none", "", "wave theory", choices=("none", "airy", "stokes2")),
            "height": _pos("wave height, crest to trough", "m", 0.0, False),
            "period": _pos("wave period", "s", 10.0),
            "heading_deg": Key("float", 0.0, "deg", "direction the waves travel towards"),
        },
    },
    "riser": {
        "length": _pos("unstretched length", "m"),
        "segments": Key("int", REQUIRED, "", "number of segments N", minimum=1),
        "outer_diameter": _pos("outer (hydrodynamic) diameter", "m"),
        "inner_diameter": _pos("inner diameter; 0 for a solid section", "m", 0.0, False),
        "youngs_modulus": _pos("Young's modulus of the wall", "Pa", 2.0e11),
        "density": _pos("density of the wall material", "kg/m3", 7850.0, False),
        "tension_only": Key("bool", False, "", "segments carry no compression (chains, cables)"),
        "axial_damping_ratio": _pos("fraction of critical damping of one segment's axial mode",
                                    "", 0.0, False),
        "bending_damping_ratio": _pos("fraction of critical damping of one joint's bending "
                                      "mode", "", 0.0, False),
        "mass_per_length": _pos("override: structural mass per length", "kg/m", None),
        "axial_stiffness": _pos("override: axial stiffness EA", "N", None),
        "bending_stiffness": _pos("override: bending stiffness EI (0 for a cable)", "N m2",
                                  None, False),
        "bottom": "end",
        "top": "end",
        "internal_fluid": {
            "density": _pos("density of the contents", "kg/m3", 0.0, False),
            "flow_rate": Key("float", 0.0, "m3/s", "volume flow rate, bottom to top"),
            "pressure_bottom": Key("float", 0.0, "Pa", "internal pressure at the bottom end"),
            "pressure_top": Key("float", 0.0, "Pa", "internal pressure at the top end"),
        },
        "point_loads": [
            {
                "node": Key("node", REQUIRED, "", '"top", "bottom" or a node index 0..N'),
                "force": Key("vec3", REQUIRED, "N", "force on the node"),
            }
        ],
        "supports": [
            {
                "node": Key("node", REQUIRED, "", '"top", "bottom" or a node index 0..N'),
                "stiffness": Key("vec3", [0.0, 0.0, 0.0], "N/m", "spring stiffness per axis"),
                "damping": Key("vec3", [0.0, 0.0, 0.0], "N s/m", "damper per axis"),
                "anchor": Key("vec3", None, "m", "fixed point of the springs (default: the "
                              "node's initial position)"),
            }
        ],
    },
    "hydrodynamics": {
        "drag_normal": Key("coefficient", 1.0, "", "mean drag coefficient CD: number, table "
                           "name or table file"),
        "drag_tangential": Key("coefficient", 0.0, "", "tangential drag coefficient (on pi D)"),
        "added_mass_normal": Key("coefficient", 1.0, "", "added mass coefficient CM"),
        "lift": Key("coefficient", 0.0, "", "RMS lift coefficient CL"),
        "fluctuating_drag": Key("coefficient", 0.0, "", "RMS fluctuating drag coefficient CD'"),
        "strouhal": Key("coefficient", 0.2, "", "Strouhal number St"),
        "roughness": _pos("relative roughness k/D (for tables with that axis)", "", 0.0, False),
        "turbulence_intensity": _pos("turbulence intensity of the incoming flow (for tables "
                                     "with that axis)", "", 0.0, False),
        "aspect_ratio": Key("str", "none", "", "Roshko's drag reduction of a finite cylinder "
                            "at L/D = riser.length / riser.outer_diameter",
                            choices=("none", "subcritical", "supercritical")),
        "lift_model": {
            "model": Key("str", "none", "", "lift model",
                         choices=("none", "strouhal", "wake_oscillator", "synchronisation")),
            "seed": Key("int", 0, "", "PRNG seed of the initial shedding phases", minimum=0),
            "phases": Key("str", "random", "", "initial phases", choices=("random", "correlated")),
            "a": _pos("wake oscillator: coupling A", "", 12.0),
            "epsilon": _pos("wake oscillator: van der Pol epsilon", "", 0.3),
            "cl0": _pos("wake oscillator: fixed-cylinder lift amplitude CL0", "", 0.3),
            "cf": _pos("synchronisation: centre frequency", "", 0.18),
            "df": _pos("synchronisation: frequency band", "", 0.08, False),
            "cl": _pos("synchronisation: lift coefficient", "", 0.7, False),
        },
    },
    "simulation": {
        "duration": _pos("simulated time", "s", 300.0),
        "output_interval": _pos("time between saved states", "s", 0.5),
        "solver": Key("str", "dopri5", "", "time integrator: diffrax's adaptive Runge-Kutta "
                      "solvers; `verlet` (velocity Verlet, one force evaluation per step, "
                      "constant step under the axial stability limit); `imex` (axial springs "
                      "implicit, the rest Verlet: steps far above the axial limit on long "
                      "risers); see docs/theory.md",
                      choices=("dopri5", "tsit5", "dopri8", "heun", "bosh3", "kvaerno5",
                               "verlet", "imex")),
        "rtol": _pos("relative tolerance of the step controller", "", 1.0e-6),
        "atol": _pos("absolute tolerance of the step controller", "", 1.0e-8),
        "time_step": _pos("constant time step; default for `verlet` 0.9 of its stability "
                          "limit 2 / omega_max (estimated from the section), for `imex` 0.9 of "
                          "the transverse limit (at most 0.05 s), for the other solvers the "
                          "adaptive step", "s", None),
        "max_steps": Key("int", None, "", "cap on solver steps per chunk (default: scales with "
                         "the chunk duration and the axial wave time step)", minimum=1),
        "chunk_outputs": Key("int", 50, "", "saved states per compiled chunk (progress and "
                             "checkpoint granularity)", minimum=1),
    },
    "statics": {
        "tolerance": _pos("residual force relative to the force scale", "", 1.0e-8),
        "max_iterations": Key("int", 200, "", "Newton iterations per load step", minimum=1),
        "load_steps": Key("int", 1, "", "load increments (more if the first try fails)",
                          minimum=1),
    },
}

END_SCHEMA = {
    "position": Key("vec3", REQUIRED, "m", "position of the end"),
    "condition": Key("str", "pinned", "", "boundary condition",
                     choices=("pinned", "clamped", "free")),
    "direction": Key("vec3", None, "", "clamped: unit tangent leaving the end into the riser"),
    "motion": {
        "amplitude": Key("vec3", None, "m", "harmonic amplitude per axis"),
        "period": _pos("harmonic period", "s", None),
        "phase_deg": Key("vec3", [0.0, 0.0, 0.0], "deg", "harmonic phase per axis"),
        "ramp": _pos("duration of the smooth start-up ramp", "s", 0.0, False),
        "table": Key("str", None, "", "CSV file with columns t, x, y, z: displacement from "
                     "`position` against time"),
    },
}


def _fmt(path):
    return ".".join(str(p) for p in path)


def _suggest(name, allowed):
    close = difflib.get_close_matches(name, list(allowed), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _check_value(key: Key, value, path):
    name = _fmt(path)
    if key.kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{name} = {value!r}: expected a number")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{name} = {value!r}: must be finite")
        if key.minimum is not None:
            if key.exclusive_minimum and value <= key.minimum:
                raise ConfigError(f"{name} = {value!r}: must be > {key.minimum:g}")
            if not key.exclusive_minimum and value < key.minimum:
                raise ConfigError(f"{name} = {value!r}: must be >= {key.minimum:g}")
        return value
    if key.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name} = {value!r}: expected an integer")
        if key.minimum is not None and value < key.minimum:
            raise ConfigError(f"{name} = {value!r}: must be >= {int(key.minimum)}")
        return value
    if key.kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{name} = {value!r}: expected true or false")
        return value
    if key.kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{name} = {value!r}: expected a string")
        if key.choices and value not in key.choices:
            allowed = ", ".join(repr(c) for c in key.choices)
            raise ConfigError(f"{name} = {value!r}: allowed values are {allowed}")
        return value
    if key.kind == "vec3":
        if (not isinstance(value, list | tuple) or len(value) != 3
                or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in value)):
            raise ConfigError(f"{name} = {value!r}: expected a list of 3 numbers")
        if not all(math.isfinite(x) for x in value):
            raise ConfigError(f"{name} = {value!r}: must be finite")
        return [float(x) for x in value]
    if key.kind == "floats":
        if (not isinstance(value, list | tuple) or not value
                or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in value)):
            raise ConfigError(f"{name} = {value!r}: expected a non-empty list of numbers")
        return [float(x) for x in value]
    if key.kind == "node":
        if value in ("top", "bottom") or (isinstance(value, int) and not isinstance(value, bool)):
            return value
        raise ConfigError(f"{name} = {value!r}: expected 'top', 'bottom' or a node index")
    if key.kind == "coefficient":
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise ConfigError(f"{name} = {value!r}: expected a number, a table name or a file")
        if isinstance(value, int | float):
            if not math.isfinite(value) or value < 0:
                raise ConfigError(f"{name} = {value!r}: must be a finite number >= 0")
            return float(value)
        return value
    raise AssertionError(key.kind)


def _validate(schema, data, path):
    if not isinstance(data, dict):
        raise ConfigError(f"{_fmt(path)}: expected a table of keys, got {data!r}")
    out = {}
    for name in data:
        if name not in schema:
            where = _fmt(path + [name])
            raise ConfigError(f"{where}: unknown key{_suggest(name, schema)}")
    for name, spec in schema.items():
        sub = path + [name]
        if spec == "end":
            spec = END_SCHEMA
        if isinstance(spec, dict):
            out[name] = _validate(spec, data.get(name, {}), sub)
        elif isinstance(spec, list):
            items = data.get(name, [])
            if not isinstance(items, list):
                raise ConfigError(f"{_fmt(sub)}: expected an array of tables ([[{_fmt(sub)}]])")
            out[name] = [_validate(spec[0], item, sub + [i]) for i, item in enumerate(items)]
        elif name in data:
            out[name] = _check_value(spec, data[name], sub)
        elif spec.default is REQUIRED:
            raise ConfigError(f"{_fmt(sub)}: missing required key ({spec.doc}, {spec.unit})")
        else:
            out[name] = spec.default
    return out


def _cross_checks(cfg):
    env, riser = cfg["environment"], cfg["riser"]
    if riser["inner_diameter"] >= riser["outer_diameter"]:
        raise ConfigError(
            f"riser.inner_diameter = {riser['inner_diameter']!r}: must be less than "
            f"riser.outer_diameter = {riser['outer_diameter']!r}"
        )
    seabed = -env["water_depth"]
    tol = 1e-9 * max(env["water_depth"], 1.0)
    for end in ("bottom", "top"):
        e = riser[end]
        if e["position"][2] < seabed - tol:
            raise ConfigError(
                f"riser.{end}.position = {e['position']}: z = {e['position'][2]:g} is below the "
                f"seabed at z = -environment.water_depth = {seabed:g}"
            )
        if e["condition"] == "clamped":
            if e["direction"] is None:
                raise ConfigError(f"riser.{end}.direction: required when condition = 'clamped'")
            if np.linalg.norm(e["direction"]) == 0:
                raise ConfigError(f"riser.{end}.direction = {e['direction']}: must not be zero")
        m = e["motion"]
        harmonic = m["amplitude"] is not None or m["period"] is not None
        if harmonic and m["table"] is not None:
            raise ConfigError(f"riser.{end}.motion: give either amplitude and period or table")
        if harmonic and (m["amplitude"] is None or m["period"] is None):
            raise ConfigError(f"riser.{end}.motion: harmonic motion needs amplitude and period")
        if (harmonic or m["table"] is not None) and e["condition"] == "free":
            raise ConfigError(f"riser.{end}.motion: a free end cannot have prescribed motion")
    n = riser["segments"]
    for group in ("point_loads", "supports"):
        for i, item in enumerate(riser[group]):
            node = item["node"]
            if isinstance(node, int) and not 0 <= node <= n:
                raise ConfigError(
                    f"riser.{group}.{i}.node = {node}: must be between 0 and riser.segments = {n}"
                )
    cur = env["current"]
    if cur["profile"] == "table":
        for k in ("depths", "speeds"):
            if cur[k] is None:
                raise ConfigError(f"environment.current.{k}: required when profile = 'table'")
        d = np.asarray(cur["depths"])
        if len(cur["speeds"]) != d.size or (
            cur["headings_deg"] is not None and len(cur["headings_deg"]) != d.size
        ):
            raise ConfigError(
                "environment.current.speeds: must have as many entries as "
                f"environment.current.depths ({d.size})"
            )
        if np.any(np.diff(d) <= 0):
            raise ConfigError(
                f"environment.current.depths = {cur['depths']}: must be strictly increasing"
            )
    waves = env["waves"]
    if waves["theory"] != "none" and waves["height"] <= 0:
        raise ConfigError(
            f"environment.waves.height = {waves['height']!r}: must be > 0 for theory = "
            f"{waves['theory']!r}"
        )
    sim = cfg["simulation"]
    if sim["output_interval"] > sim["duration"]:
        raise ConfigError(
            f"simulation.output_interval = {sim['output_interval']!r}: must not exceed "
            f"simulation.duration = {sim['duration']!r}"
        )


@dataclass(frozen=True)
class Config:
    """A validated config: the nested dict with defaults filled in, its source text and the
    folder relative paths are resolved against."""

    data: dict
    text: str
    base_dir: Path


def parse_config(text: str, fmt: str = "toml", base_dir: Path | str = ".") -> Config:
    """Parse and validate config text (``fmt`` "toml" or "yaml")."""
    try:
        raw = tomllib.loads(text) if fmt == "toml" else yaml.safe_load(text)
    except (tomllib.TOMLDecodeError, yaml.YAMLError) as e:
        raise ConfigError(f"cannot parse the config as {fmt.upper()}: {e}") from None
    if raw is None:
        raw = {}
    data = _validate(SCHEMA, raw, [])
    _cross_checks(data)
    return Config(data=data, text=text, base_dir=Path(base_dir))


def load_config(path: str | Path) -> Config:
    """Read and validate a TOML (``.toml``) or YAML (``.yml``, ``.yaml``) config file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".yml", ".yaml"):
        raise ConfigError(f"config file {str(path)!r}: expected a .toml, .yml or .yaml file")
    fmt = "toml" if suffix == ".toml" else "yaml"
    return parse_config(path.read_text(), fmt, path.parent)


def default_config_path() -> Path:
    """The built-in seed example (the 3000 m steel catenary riser)."""
    return Path(__file__).parent / "examples" / "scr_3000m.toml"


def schema_markdown() -> str:
    """The config reference as a Markdown table (key, type, unit, default, meaning)."""
    rows = ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]

    def walk(schema, prefix):
        for name, spec in schema.items():
            if spec == "end":
                spec = END_SCHEMA
            full = f"{prefix}{name}"
            if isinstance(spec, dict):
                walk(spec, full + ".")
            elif isinstance(spec, list):
                walk(spec[0], f"{full}[].")
            else:
                default = "required" if spec.default is REQUIRED else (
                    "-" if spec.default is None else repr(spec.default))
                kind = spec.kind + (f" ({', '.join(spec.choices)})" if spec.choices else "")
                rows.append(f"| `{full}` | {kind} | {spec.unit} | {default} | {spec.doc} |")

    walk(SCHEMA, "")
    return "\n".join(rows) + "\n"


def as_array(x) -> jnp.ndarray:
    return jnp.asarray(x, dtype=jnp.float64)
