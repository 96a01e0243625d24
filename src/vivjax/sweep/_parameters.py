"""The swept parameters of a sweep config: the model-config keys that can be swept
(:data:`NUMBER_KEYS`), a ``[[sweep.parameters]]`` entry resolved against the model schema
and the base config with its values checked against the key's bounds
(:func:`resolve_parameter`, :func:`checked_values`), the values of a list, a linear or a
geometric range (:func:`parameter_values`), a wave scatter diagram's cells as two zipped
parameters (:func:`with_scatter`), the limit on the number of cases
(:func:`case_count_problems`) and a case's values written into the base config
(:func:`apply_values`).
"""

from __future__ import annotations

import copy
import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vivjax._io.config import SCHEMA as MODEL_SCHEMA
from vivjax._io.config import ConfigError
from vivjax._io.schema import ANY_TABLE, Key, check_value

__all__ = [
    "MAX_CASES",
    "NUMBER_KEYS",
    "Parameter",
    "apply_values",
    "case_count_problems",
    "checked_values",
    "parameter_values",
    "resolve_parameter",
    "values_source",
    "with_scatter",
]


#: the most cases of one sweep: each case's config and model are built and kept before the
#: first chunk runs (about 70 kB per case at 100 segments, so 20 000 cases take 1.4 GB)
MAX_CASES = 20_000


_NUMBER_KINDS = ("float", "int", "coefficient", "number_or_str")

_LIST_KINDS = ("vec3", "floats")

_RUN_TABLES = ("simulation", "statics")

_ALLOWED = (
    "a swept key holds a number: a float or integer key, one entry of a list key "
    "(with index), or a coefficient the base config gives as a number"
)


def _number_keys(node, prefix: str = "") -> list[str]:
    """Every dotted model-config key that can be swept (arrays of tables at entry 0)."""
    out = []
    for name, spec in node.items():
        full = f"{prefix}{name}"
        if spec is ANY_TABLE or (not prefix and name in _RUN_TABLES):
            continue
        if isinstance(spec, dict):
            out += _number_keys(spec, full + ".")
        elif isinstance(spec, list):
            out += _number_keys(spec[0], full + ".0.")
        elif spec.kind in _NUMBER_KINDS + _LIST_KINDS:
            out.append(full)
    return out


NUMBER_KEYS: tuple[str, ...] = tuple(_number_keys(MODEL_SCHEMA))


@dataclass(frozen=True)
class Parameter:
    """One swept key: its dotted ``key`` (and ``index`` into a list key), the values, the
    path into the config data, and the model schema's kind, unit and description."""

    key: str
    index: int | None
    values: tuple
    path: tuple
    kind: str
    unit: str
    doc: str

    @property
    def name(self) -> str:
        """The coordinate name: the key, with ``[index]`` for an entry of a list key."""
        return self.key if self.index is None else f"{self.key}[{self.index}]"

    def __len__(self) -> int:
        return len(self.values)


def apply_values(base_raw: dict, base_data: dict, parameters, values) -> dict:
    """A deep copy of ``base_raw`` with each parameter's value written at its path (a list
    entry starting from the base value, the default filled in where the raw data lacks it)."""
    raw = copy.deepcopy(base_raw)
    for p, value in zip(parameters, values, strict=True):
        node, data = raw, base_data
        for part in p.path[:-1]:
            node = node[part] if isinstance(part, int) else node.setdefault(part, {})
            data = data[part]
        last = p.path[-1]
        if p.index is None:
            node[last] = value
        else:
            entries = list(node.get(last, data[last]))
            entries[p.index] = value
            node[last] = entries
    return raw


def parameter_values(p: dict) -> list[float]:
    if p["values"] is not None:
        return list(p["values"])
    for kind, space in (("range", np.linspace), ("logrange", np.geomspace)):
        r = p[kind]
        if r["num"] is not None:
            return [float(x) for x in space(r["start"], r["stop"], r["num"])]
    raise AssertionError("checked by structure_checks")


def values_source(p: dict) -> str:
    return (
        "values"
        if p["values"] is not None
        else ("range" if p["range"]["num"] is not None else "logrange")
    )


def _kind_words(spec: Key) -> str:
    if spec.kind == "bool":
        return "true or false"
    if spec.kind in ("str", "path"):
        allowed = f" (one of {', '.join(repr(c) for c in spec.choices)})" if spec.choices else ""
        return f"a string{allowed}"
    if spec.kind == "strs":
        return "a list of strings"
    if spec.kind == "node":
        return "a node ('top', 'bottom' or a node index)"
    return spec.kind


def resolve_parameter(
    p: dict, where: str, base_data: dict, add: Callable[[str], object]
) -> tuple[tuple, Key] | None:
    """(path, Key) of a parameter's key, or None after ``add``-ing why not."""
    key, index = p["key"], p["index"]
    parts = key.split(".")
    data: Any  # the base config at path: a table, an array of tables, a value or None
    node, data, path = MODEL_SCHEMA, base_data, []
    for n, part in enumerate(parts):
        above = ".".join(parts[:n])
        if isinstance(node, list):
            if not part.isdigit():
                add(
                    f"{where}.key = {key!r}: {above} is an array of tables; name the entry by "
                    f"its index, as in {above}.0.{part}"
                )
                return None
            i = int(part)
            entries = data if isinstance(data, list) else []
            if i >= len(entries):
                add(
                    f"{where}.key = {key!r}: the base config has {len(entries)} [[{above}]] "
                    f"entr{'y' if len(entries) == 1 else 'ies'} (indices from 0)"
                )
                return None
            node, data = node[0], entries[i]
            path.append(i)
            continue
        if not isinstance(node, dict) or part not in node:
            local = [k for k in node] if isinstance(node, dict) else []
            close = difflib.get_close_matches(part, local, n=1)
            if close:
                hint = f" (did you mean '{'.'.join(parts[:n] + close)}'?)"
            else:
                best = difflib.get_close_matches(key, NUMBER_KEYS, n=1)
                hint = f" (did you mean '{best[0]}'?)" if best else ""
            add(f"{where}.key = {key!r}: unknown model-config key{hint}")
            return None
        node = node[part]
        path.append(part)
        data = data.get(part) if isinstance(data, dict) else None
    if parts[0] in _RUN_TABLES:
        add(
            f"{where}.key = {key!r}: a run setting, not a model parameter; the cases of a sweep "
            "share [simulation] and [statics] (set them in the base config)"
        )
        return None
    if node is ANY_TABLE or isinstance(node, dict | list):
        inside = [k for k in NUMBER_KEYS if k.startswith(key + ".")]
        hint = f" such as '{inside[0]}'" if inside else ""
        add(f"{where}.key = {key!r}: a table, not a number; name a key inside it{hint}")
        return None
    spec: Key = node
    if spec.kind not in _NUMBER_KINDS + _LIST_KINDS:
        add(f"{where}.key = {key!r}: holds {_kind_words(spec)}, not a number; {_ALLOWED}")
        return None
    if spec.kind in _LIST_KINDS:
        size = 3 if spec.kind == "vec3" else (len(data) if isinstance(data, list) else None)
        if spec.kind == "floats" and size is None:
            add(
                f"{where}.key = {key!r}: the base config does not set this list; set it there "
                "to sweep one of its entries"
            )
            return None
        if index is None:
            which = "0, 1 or 2 (x, y, z)" if spec.kind == "vec3" else f"0 to {size - 1}"
            add(
                f"{where}.key = {key!r}: holds a list of {size} numbers; give index = {which} "
                "for the entry to sweep"
            )
            return None
        if index >= size:
            add(f"{where}.index = {index}: {key} has {size} entries (indices 0 to {size - 1})")
            return None
        if data is None:
            add(
                f"{where}.key = {key!r}: the base config does not set this vector; set it "
                "there to sweep one of its entries"
            )
            return None
    else:
        if index is not None:
            add(f"{where}.index = {index}: {key} holds one number; leave index out")
            return None
        if spec.kind in ("coefficient", "number_or_str") and isinstance(data, str):
            add(
                f"{where}.key = {key!r}: the base config gives it as {data!r} (a table), not a "
                "number; only a coefficient given as a number can be swept"
            )
            return None
    if (
        path[:2] == ["environment", "current"]
        and base_data["environment"]["current"]["profile"] == "none"
    ):
        add(
            f"{where}.key = {key!r}: the base config's environment.current.profile is 'none', "
            "which has no current to change; set the profile in the base config"
        )
        return None
    return tuple(path), spec


def checked_values(values, spec: Key, key: str, where: str, add) -> tuple | None:
    entry = Key(
        "float",
        None,
        spec.unit,
        minimum=spec.minimum,
        exclusive_minimum=spec.exclusive_minimum,
        maximum=spec.maximum,
    )
    checker = entry if spec.kind in _LIST_KINDS else spec
    out = []
    for x in values:
        if spec.kind == "int":
            if not float(x).is_integer():
                add(f"{where}: {key} = {x!r}: expected an integer")
                return None
            x = int(x)
        value, problem = check_value(checker, x, key.split("."))
        if problem:
            add(f"{where}: {problem}")
            return None
        out.append(value)
    return tuple(out)


def with_scatter(raw: Any, folder: Path, source: str) -> Any:
    """``raw`` with a ``sweep.scatter`` diagram's cells as two zipped parameters (Hs, Tp)."""
    s = raw.get("sweep") if isinstance(raw, dict) else None
    if not isinstance(s, dict) or not isinstance(s.get("scatter"), str):
        return raw
    from vivjax._io.scatter import SCATTER_KEYS, read_scatter

    if s.get("parameters"):
        raise ConfigError(
            "sweep.scatter and sweep.parameters: give the cases either as a scatter diagram "
            "or as [[sweep.parameters]], not both",
            source,
        )
    if s.get("combine", "zip") != "zip":
        raise ConfigError(
            f"sweep.combine = {s['combine']!r}: a scatter diagram's cells are a case list; "
            "leave combine out (or 'zip')",
            source,
        )
    diagram = read_scatter(folder / s["scatter"])
    raw = copy.deepcopy(raw)
    raw["sweep"]["combine"] = "zip"
    raw["sweep"]["parameters"] = [
        {"key": SCATTER_KEYS[0], "values": list(diagram.significant_height)},
        {"key": SCATTER_KEYS[1], "values": list(diagram.peak_period)},
    ]
    return raw


def case_count_problems(params, combine: str) -> list[str]:
    """The line refusing more than :data:`MAX_CASES` cases, naming the axes (or none)."""
    if combine == "zip":
        count, axes = len(params[0]), f"zip of {len(params[0])} values each"
    else:
        count = math.prod(len(p) for p in params)
        axes = " x ".join(f"{p.name} ({len(p)} values)" for p in params)
    if count <= MAX_CASES:
        return []
    return [
        f"sweep.parameters: {axes} gives {count} cases; at most {MAX_CASES} per sweep "
        "(every case's model is built before the first chunk): use fewer values or split "
        "the sweep into several files"
    ]
