"""Configuration: the :class:`Config` type, validation with clear errors, loading from TOML
or YAML, and plain data written back as TOML (:func:`dict_to_toml`).

A config file (TOML, or the same schema in YAML) is read into a plain dict, checked
against :data:`SCHEMA` (unknown keys, types, ranges, cross-field rules) and turned into a
:class:`vivjax._model.Model` plus the run settings. Every error is a :class:`ConfigError`
whose message names the key, the value and what is allowed, so the CLI can print one line.
The reference of every key, with unit and default, is ``docs/config.md`` (generated from
this schema by :func:`schema_markdown`).

The parts live in their own modules and are importable from here too: the schema's tables
(:mod:`vivjax._io.model_schema`), the rules between keys and the warnings
(:mod:`vivjax._io.model_checks`) and the solver keys every config shares
(:mod:`vivjax._io.solver_keys`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from vivjax._io.model_checks import MAX_OUTPUTS as MAX_OUTPUTS
from vivjax._io.model_checks import MAX_STRETCH_STRAIN as MAX_STRETCH_STRAIN
from vivjax._io.model_checks import PROBABILITY_SUM_TOLERANCE as PROBABILITY_SUM_TOLERANCE
from vivjax._io.model_checks import STRETCH_WARNING_STRAIN as STRETCH_WARNING_STRAIN
from vivjax._io.model_checks import ZONE_NODE_TOLERANCE as ZONE_NODE_TOLERANCE
from vivjax._io.model_checks import config_warnings as config_warnings
from vivjax._io.model_checks import cross_checks
from vivjax._io.model_checks import zone_label as zone_label
from vivjax._io.model_schema import END_SCHEMA as END_SCHEMA
from vivjax._io.model_schema import MAX_SEGMENTS as MAX_SEGMENTS
from vivjax._io.model_schema import SCHEMA
from vivjax._io.model_schema import ZONE_SCHEMA as ZONE_SCHEMA
from vivjax._io.model_schema import schema_markdown as schema_markdown
from vivjax._io.schema import ConfigError as ConfigError
from vivjax._io.schema import parse_text, read_config_file, validate
from vivjax._io.solver_keys import SOLVER_DOC as SOLVER_DOC
from vivjax._io.solver_keys import SOLVER_NAMES as SOLVER_NAMES
from vivjax._io.solver_keys import solver_keys as solver_keys

__all__ = [
    "SCHEMA",
    "Config",
    "ConfigError",
    "config_warnings",
    "default_config_path",
    "load_config",
    "parse_config",
    "schema_markdown",
]


@dataclass(frozen=True)
class Config:
    """A validated config: the nested dict with defaults filled in, its source text (what a
    results file stores; empty for a config built from data that no file stores), the
    folder relative paths are resolved against and the text's format ("toml" or "yaml")."""

    data: dict
    text: str
    base_dir: Path
    source: str = "<config>"
    format: str = "toml"


def validate_config(raw, source: str = "the config") -> dict:
    """Check a model config given as plain data (dict); defaults filled in.

    **Raises:** :class:`~vivjax._io.schema.ConfigError` listing every problem.
    """
    return validate(SCHEMA, raw, cross_checks, source=source)


def parse_config(text: str, fmt: str = "toml", base_dir: Path | str = ".") -> Config:
    """Parse and validate config text (``fmt`` "toml" or "yaml")."""
    data = validate_config(parse_text(text, fmt))
    return Config(data=data, text=text, base_dir=Path(base_dir), format=fmt)


def config_from_dict(raw: dict, base_dir: Path | str = ".", text: str = "") -> Config:
    """A validated :class:`Config` from plain data, built from the validated data (no text
    is written or parsed). ``text`` is what a results file stores as the config: give it
    (for example ``dict_to_toml(raw)``) where a file is written; empty otherwise."""
    return Config(data=validate_config(raw), text=text, base_dir=Path(base_dir))


def load_config(path: str | Path) -> Config:
    """Read and validate a TOML (``.toml``) or YAML (``.yml``, ``.yaml``) config file."""
    raw, text, fmt = read_config_file(path)
    data = validate_config(raw, str(path))
    return Config(data=data, text=text, base_dir=Path(path).parent, source=str(path), format=fmt)


def default_config_path() -> Path:
    """The built-in seed example (the 3000 m steel catenary riser)."""
    return Path(__file__).resolve().parents[1] / "examples" / "scr_3000m.toml"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, np.generic):
        return _toml_value(v.item())
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def dict_to_toml(data: dict, prefix: str = "") -> str:
    """Plain data (tables of keys, arrays of tables, numbers, strings, lists) as TOML text."""
    lines, tables, arrays = [], [], []
    for k, v in data.items():
        if v is None:
            continue
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    out = "\n".join(lines)
    for k, v in tables:
        name = f"{prefix}{k}"
        body = dict_to_toml(v, name + ".")
        out += f"\n\n[{name}]\n{body}" if body.strip() else ""
    for k, items in arrays:
        name = f"{prefix}{k}"
        for item in items:
            out += f"\n\n[[{name}]]\n" + dict_to_toml(item, name + ".")
    return out.strip("\n") + "\n" if prefix == "" else out


def as_array(x) -> jnp.ndarray:
    """``x`` as a float64 JAX array."""
    return jnp.asarray(x, dtype=jnp.float64)
