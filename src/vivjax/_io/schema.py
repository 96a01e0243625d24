"""The config engine: schemas of keys, validation that reports every problem, safe loading.

Every file a user writes (model, calibration, synth, sweep and fatigue configs) is read
into a plain dict by :func:`read_config_file` and checked against a schema by
:func:`validate`. A schema is a nested dict whose leaves are :class:`Key` objects; a
one-element list ``[{...}]`` is an array of tables (``[[name]]`` in TOML); :data:`ANY_TABLE`
accepts a free-form table whose contents another engine checks (for example a model config
inline in a sweep); a :class:`OneOf` takes one of several forms (a number, or a table of
its own). Beside the scalar and list kinds, a key may take a number or a list of numbers
(:func:`scalar_or_list`) or an interval ``[start, end]`` (:func:`interval`). Every
problem becomes one line naming the key, the value (shortened) and what is allowed, with a
did-you-mean for unknown keys; :class:`ConfigError` carries them all, so a user sees every
mistake of a file at once. :func:`check` is the best-effort form: it checks every key of
every table however many are broken, returns the data with :data:`INVALID` in place of
each broken value, and the problems, so the rules between keys can still run on the sound
parts (:func:`sound`). :func:`schema_markdown` writes the reference tables of
``docs/config.md``. :func:`config_format` is the one place a file's suffix decides
between TOML and YAML.

Loading is defensive: a file that is not UTF-8 text, larger than :data:`MAX_CONFIG_BYTES`,
a YAML document whose aliases would expand past :data:`MAX_YAML_NODES` nodes ("billion
laughs"), or a syntax error are each one line.

Imports only :mod:`vivjax._errors`.
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from vivjax._errors import UserError

REQUIRED = object()
ANY_TABLE = object()


class _Invalid:
    """The value of a key that failed its check (best-effort validation, :func:`check`)."""

    def __repr__(self) -> str:
        return "INVALID"

    def __bool__(self) -> bool:
        return False


#: what :func:`check` puts in place of a value that failed its check.
INVALID = _Invalid()
MAX_CONFIG_BYTES = 4 * 1024 * 1024
MAX_YAML_NODES = 100_000
#: the largest value of an integer key that gives no ``maximum`` of its own (2^31 - 1): a
#: count, a budget or a seed beyond it is a typo, and the code after the check need not
#: guard against integers that overflow its arrays.
MAX_INT = 2**31 - 1
CONFIG_SUFFIXES = {".toml": "toml", ".yml": "yaml", ".yaml": "yaml"}


class ConfigError(UserError, ValueError):
    """One or more problems of a config; ``problems`` holds one line each."""

    def __init__(self, problems: str | list[str], source: str | None = None) -> None:
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        self.source = source
        super().__init__("\n".join(self.problems))


@dataclass(frozen=True)
class Key:
    """One config key: kind, default, unit, description and optional bounds or choices.

    ``kind`` is one of float, int, bool, str, vec3, floats, strs, node, coefficient, path,
    number_or_str, scalar_or_list and interval. ``minimum``/``maximum`` bound numbers
    (``exclusive_minimum`` and ``exclusive_maximum`` make the bounds strict); ``choices``
    lists the allowed strings.

    ``scalar_or_list``: one ``item`` (``"float"`` or ``"bool"``) or a non-empty list of
    them, the bounds applying to every entry (:func:`scalar_or_list`). ``interval``: two
    finite numbers ``[start, end]`` with start < end, named ``labels`` in messages, the
    bounds applying to both (:func:`interval`).

    Every number is finite (NaN and +-inf are refused for every numeric kind, list entries
    included); an int key without a ``maximum`` is bounded by :data:`MAX_INT`.
    """

    kind: str
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""
    choices: tuple = ()
    minimum: float | None = None
    exclusive_minimum: bool = False
    maximum: float | None = None
    exclusive_maximum: bool = False
    item: str = "float"
    labels: tuple[str, str] = ("start", "end")


@dataclass(frozen=True)
class OneOf:
    """A key whose value is one of several forms: each option a :class:`Key` or a
    sub-schema (a dict, for a value written as a table).

    A table value is checked against the first sub-schema option; any other value against
    the :class:`Key` options in order, the first that accepts it giving the value. When a
    single option fits the value's shape, its own problem is reported; otherwise one line
    lists every form allowed. ``default`` is the value of a key left out.
    """

    options: tuple
    default: Any = None
    unit: str = ""
    doc: str = ""


@dataclass(frozen=True)
class MapOf:
    """A table of keys the user names (runs, sensors), each value checked by ``value``
    (a :class:`Key`); left out, the key is ``default``."""

    value: Key
    doc: str = ""
    default: Any = None


def positive(doc: str, unit: str, default=REQUIRED, strict: bool = True) -> Key:
    """A float key > 0 (``strict``) or >= 0."""
    return Key("float", default, unit, doc, minimum=0.0, exclusive_minimum=strict)


def scalar_or_list(item: str, doc: str, unit: str = "", default=REQUIRED, **bounds) -> Key:
    """A key that takes one ``item`` (``"float"`` or ``"bool"``) or a non-empty list."""
    return Key("scalar_or_list", default, unit, doc, item=item, **bounds)


def interval(
    doc: str,
    unit: str = "s",
    default=None,
    labels: tuple[str, str] = ("t_start", "t_end"),
    **bounds,
) -> Key:
    """A key ``[start, end]`` of two finite numbers, start < end (a time window by default)."""
    return Key("interval", default, unit, doc, labels=labels, **bounds)


def _part(p) -> str:
    text = str(p)
    if text and text.isprintable() and not any(c.isspace() for c in text) and len(text) <= 40:
        return text
    return show(text, 40)


def key_name(path) -> str:
    """A dotted key for messages; odd names (empty, spaces, control characters, very long)
    are quoted and shortened so a message stays one line."""
    return ".".join(_part(p) for p in path)


def show(value, limit: int = 60) -> str:
    """The value as a user wrote it, shortened to ``limit`` characters."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a value whose repr fails is shown by its type
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 5] + " ...]"


def suggest(name: str, allowed, cutoff: float = 0.6) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``allowed`` (difflib ratio >= ``cutoff``),
    or ""."""
    close = difflib.get_close_matches(str(name), [str(a) for a in allowed], n=1, cutoff=cutoff)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except OverflowError:
        return False


def _bound(x) -> str:
    """A bound as a user reads it: whole numbers without exponent."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e16 else f"{x:g}"


def _check_bounds(key: Key, value, name: str) -> str | None:
    if key.minimum is not None:
        if key.exclusive_minimum and value <= key.minimum:
            return f"{name} = {show(value)}: must be > {_bound(key.minimum)}"
        if not key.exclusive_minimum and value < key.minimum:
            return f"{name} = {show(value)}: must be >= {_bound(key.minimum)}"
    maximum = key.maximum
    if maximum is None and key.kind == "int":
        maximum = MAX_INT
    if maximum is not None:
        if key.exclusive_maximum and value >= maximum:
            return f"{name} = {show(value)}: must be < {_bound(maximum)}"
        if not key.exclusive_maximum and value > maximum:
            return f"{name} = {show(value)}: must be <= {_bound(maximum)}"
    return None


def check_value(key: Key, value, path) -> tuple[Any, str | None]:
    """The checked value (converted) and None, or None and the problem line."""
    name = key_name(path)
    kind = key.kind
    if kind == "float":
        if not _is_number(value):
            return None, f"{name} = {show(value)}: expected a number"
        if not _finite(value):
            return None, f"{name} = {show(value)}: must be a finite number"
        value = float(value)
        return (None, p) if (p := _check_bounds(key, value, name)) else (value, None)
    if kind == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            if _is_number(value) and _finite(value) and float(value).is_integer():
                return None, f"{name} = {show(value)}: expected an integer (write it without '.')"
            return None, f"{name} = {show(value)}: expected an integer"
        return (None, p) if (p := _check_bounds(key, value, name)) else (value, None)
    if kind == "bool":
        if not isinstance(value, bool):
            return None, f"{name} = {show(value)}: expected true or false"
        return value, None
    if kind in ("str", "path"):
        if not isinstance(value, str):
            return None, f"{name} = {show(value)}: expected a string"
        if key.choices and value not in key.choices:
            allowed = ", ".join(repr(c) for c in key.choices)
            return (
                None,
                f"{name} = {show(value)}: allowed values are {allowed}"
                + suggest(value, key.choices),
            )
        return value, None
    if kind in ("vec3", "floats"):
        ok = isinstance(value, list | tuple) and all(_is_number(x) for x in value)
        if kind == "vec3" and not (ok and len(value) == 3):
            return None, f"{name} = {show(value)}: expected a list of 3 numbers"
        if kind == "floats" and not (ok and len(value) > 0):
            return None, f"{name} = {show(value)}: expected a non-empty list of numbers"
        if not all(_finite(x) for x in value):
            return None, f"{name} = {show(value)}: every entry must be a finite number"
        values = [float(x) for x in value]
        for x in values:
            if p := _check_bounds(key, x, name):
                return None, p.replace(
                    f"{name} = {show(x)}", f"{name} = {show(value)}: entry {x:g}"
                )
        return values, None
    if kind == "strs":
        if not isinstance(value, list | tuple) or not all(isinstance(x, str) for x in value):
            return None, f"{name} = {show(value)}: expected a list of strings"
        bad = [x for x in value if key.choices and x not in key.choices]
        if bad:
            allowed = ", ".join(repr(c) for c in key.choices)
            return (
                None,
                f"{name} = {show(value)}: {bad[0]!r} is not allowed; allowed values are {allowed}",
            )
        return list(value), None
    if kind == "node":
        if value in ("top", "bottom") or (isinstance(value, int) and not isinstance(value, bool)):
            return value, None
        return None, f"{name} = {show(value)}: expected 'top', 'bottom' or a node index"
    if kind in ("coefficient", "number_or_str"):
        if isinstance(value, str):
            return value, None
        if not _is_number(value):
            return None, f"{name} = {show(value)}: expected a number, a table name or a file"
        if not _finite(value):
            return None, f"{name} = {show(value)}: must be a finite number"
        if kind == "coefficient" and value < 0:
            return None, f"{name} = {show(value)}: must be a finite number >= 0"
        value = float(value)
        return (None, p) if (p := _check_bounds(key, value, name)) else (value, None)
    if kind == "scalar_or_list":
        return _check_scalar_or_list(key, value, name)
    if kind == "interval":
        return _check_interval(key, value, name)
    raise AssertionError(kind)


def _expected_scalar_or_list(key: Key) -> str:
    if key.item == "bool":
        return "expected true, false or a non-empty list of them"
    return "expected a number or a non-empty list of numbers"


def _check_scalar_or_list(key: Key, value, name: str) -> tuple[Any, str | None]:
    many = isinstance(value, list | tuple)
    entries = list(value) if many else [value]
    if key.item == "bool":
        if (many and not entries) or not all(isinstance(x, bool) for x in entries):
            return None, f"{name} = {show(value)}: {_expected_scalar_or_list(key)}"
        return (list(entries) if many else value), None
    if (many and not entries) or not all(_is_number(x) for x in entries):
        return None, f"{name} = {show(value)}: {_expected_scalar_or_list(key)}"
    if not all(_finite(x) for x in entries):
        what = "every entry must be a finite number" if many else "must be a finite number"
        return None, f"{name} = {show(value)}: {what}"
    values = [float(x) for x in entries]
    for x in values:
        if p := _check_bounds(key, x, name):
            if many:
                p = p.replace(f"{name} = {show(x)}", f"{name} = {show(value)}: entry {x:g}")
            return None, p
    return (values if many else values[0]), None


def _check_interval(key: Key, value, name: str) -> tuple[Any, str | None]:
    start, end = key.labels
    unit = f" ({key.unit})" if key.unit else ""
    expected = f"expected [{start}, {end}] with {start} < {end}{unit}"
    if not (
        isinstance(value, list | tuple)
        and len(value) == 2
        and all(_is_number(x) for x in value)
        and all(_finite(x) for x in value)
    ):
        return None, f"{name} = {show(value)}: {expected}"
    values = [float(x) for x in value]
    for x in values:
        if p := _check_bounds(key, x, name):
            return None, p.replace(f"{name} = {show(x)}", f"{name} = {show(value)}: entry {x:g}")
    if not values[0] < values[1]:
        return None, f"{name} = {show(value)}: {expected}"
    return values, None


_KIND_WORDS = {
    "float": "a number",
    "int": "an integer",
    "bool": "true or false",
    "str": "a string",
    "path": "a file name",
    "vec3": "a list of 3 numbers",
    "floats": "a non-empty list of numbers",
    "strs": "a list of strings",
    "node": "'top', 'bottom' or a node index",
    "coefficient": "a number, a table name or a file",
    "number_or_str": "a number, a table name or a file",
    "interval": "[start, end] with start < end",
}


def kind_words(spec) -> str:
    """What a key or sub-schema accepts, in words (for messages and the reference)."""
    if isinstance(spec, dict) or spec is ANY_TABLE or isinstance(spec, MapOf):
        return "a table of keys"
    if isinstance(spec, OneOf):
        return " or ".join(kind_words(o) for o in spec.options)
    if spec.kind == "scalar_or_list":
        return _expected_scalar_or_list(spec).removeprefix("expected ")
    if spec.kind == "interval":
        start, end = spec.labels
        return f"[{start}, {end}] with {start} < {end}"
    return _KIND_WORDS.get(spec.kind, spec.kind)


def _check_map(spec: MapOf, value, path, problems: list[str]):
    if not isinstance(value, dict):
        problems.append(f"{key_name(path)} = {show(value)}: expected a table of keys")
        return INVALID
    out: dict[str, Any] = {}
    for name, entry in value.items():
        checked, problem = check_value(spec.value, entry, [*path, name])
        if problem:
            problems.append(problem)
            checked = INVALID
        out[name] = checked
    return out


def _check_one_of(spec: OneOf, value, path, problems: list[str]):
    """The value of a :class:`OneOf` key, or :data:`INVALID` with its problems added."""
    tables = [o for o in spec.options if isinstance(o, dict)]
    keys = [o for o in spec.options if isinstance(o, Key)]
    if isinstance(value, dict) and tables:
        return _validate(tables[0], value, path, problems)
    found = []
    for key in keys:
        checked, problem = check_value(key, value, path)
        if problem is None:
            return checked
        found.append(problem)
    if len(found) == 1 and not (isinstance(value, dict) and not tables):
        problems.append(found[0])
    else:
        allowed = " or ".join(kind_words(o) for o in spec.options)
        problems.append(f"{key_name(path)} = {show(value)}: expected {allowed}")
    return INVALID


def _validate(schema, data, path, problems: list[str]):
    if not isinstance(data, dict):
        where = key_name(path) or "the file"
        problems.append(f"{where} = {show(data)}: expected a table of keys")
        return INVALID
    out: dict[str, Any] = {}
    for name in data:
        if name not in schema:
            problems.append(f"{key_name(path + [name])}: unknown key{suggest(_part(name), schema)}")
    for name, spec in schema.items():
        sub = path + [name]
        if spec is ANY_TABLE:
            value = data.get(name)
            if value is not None and not isinstance(value, dict):
                problems.append(f"{key_name(sub)} = {show(value)}: expected a table of keys")
                out[name] = INVALID
            else:
                out[name] = value
        elif isinstance(spec, dict):
            out[name] = _validate(spec, data.get(name, {}), sub, problems)
        elif isinstance(spec, list):
            items = data.get(name, [])
            if not isinstance(items, list):
                problems.append(
                    f"{key_name(sub)}: expected an array of tables ([[{key_name(sub)}]])"
                )
                out[name] = INVALID
                continue
            out[name] = [
                _validate(spec[0], item, sub + [i], problems) for i, item in enumerate(items)
            ]
        elif isinstance(spec, MapOf):
            out[name] = (
                _check_map(spec, data[name], sub, problems) if name in data else spec.default
            )
        elif isinstance(spec, OneOf):
            out[name] = (
                _check_one_of(spec, data[name], sub, problems) if name in data else spec.default
            )
        elif name in data:
            value, problem = check_value(spec, data[name], sub)
            if problem:
                problems.append(problem)
                value = INVALID
            out[name] = value
        elif spec.default is REQUIRED:
            what = ", ".join(x for x in (spec.doc, spec.unit) if x)
            problems.append(f"{key_name(sub)}: missing required key ({what})")
            out[name] = INVALID
        else:
            out[name] = spec.default
    return out


def check(schema: dict, raw: Any, *, prefix: tuple = ()) -> tuple[Any, list[str]]:
    """Best-effort validation: ``(data, problems)``, every key of ``raw`` checked against
    ``schema`` and defaults filled in, whatever fails its check replaced by
    :data:`INVALID`; every table and key is checked however many others are broken, so
    the rules between keys can run on the parts that are sound (:func:`sound`).
    """
    problems: list[str] = []
    data = _validate(schema, {} if raw is None else raw, list(prefix), problems)
    return data, problems


def sound(value) -> bool:
    """Whether ``value`` (a checked value or table of :func:`check`) holds no
    :data:`INVALID` anywhere."""
    if value is INVALID:
        return False
    if isinstance(value, dict):
        return all(sound(v) for v in value.values())
    if isinstance(value, list):
        return all(sound(v) for v in value)
    return True


def validate(
    schema: dict,
    raw: Any,
    cross_checks: Callable[[dict, Callable[[str], None]], None] | None = None,
    *,
    prefix: tuple = (),
    source: str | None = None,
) -> dict:
    """Check ``raw`` against ``schema``; fill in defaults.

    ``cross_checks(data, add)`` runs after the keys are valid and calls ``add(line)`` for
    each rule between keys that is broken.

    **Raises:** :class:`ConfigError` with every problem found.
    """
    data, problems = check(schema, raw, prefix=prefix)
    if not problems and cross_checks is not None:
        cross_checks(data, problems.append)
    if problems:
        raise ConfigError(problems, source)
    return data


class _BoundedLoader(yaml.SafeLoader):
    """A safe YAML loader that refuses documents whose aliases expand past a node budget."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._sizes: dict[int, int] = {}
        self._nodes = 0

    def _size(self, node) -> int:
        known = self._sizes.get(id(node))
        if known is not None:
            return known
        if isinstance(node, yaml.SequenceNode):
            size = 1 + sum(self._size(n) for n in node.value)
        elif isinstance(node, yaml.MappingNode):
            size = 1 + sum(self._size(k) + self._size(v) for k, v in node.value)
        else:
            size = 1
        self._sizes[id(node)] = size
        return size

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            node = self.anchors.get(event.anchor)
            if node is not None:
                self._nodes += self._size(node)
        else:
            self._nodes += 1
        if self._nodes > MAX_YAML_NODES:
            raise yaml.YAMLError(
                f"the document expands to more than {MAX_YAML_NODES} values through its "
                "aliases (&anchor / *alias); write the values out"
            )
        return super().compose_node(parent, index)


def parse_text(text: str, fmt: str, source: str = "the config") -> Any:
    """TOML or YAML text as plain Python data; a syntax error is one line."""
    if fmt == "toml":
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"{source}: not valid TOML: {err}") from None
    if fmt == "yaml":
        try:
            return yaml.load(text, Loader=_BoundedLoader)  # noqa: S506 - a SafeLoader
        except yaml.YAMLError as err:
            mark = getattr(err, "problem_mark", None)
            where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
            what = getattr(err, "problem", None) or str(err).splitlines()[0]
            raise ConfigError(f"{source}: not valid YAML{where}: {what}") from None
    raise ValueError(f"unknown config format {fmt!r}")


def config_format(path: str | Path) -> str | None:
    """``"toml"`` or ``"yaml"`` by the file's suffix (:data:`CONFIG_SUFFIXES`), None for
    another suffix: the one place a config's format is decided."""
    return CONFIG_SUFFIXES.get(Path(path).suffix.lower())


def read_config_file(path: str | os.PathLike, kind: str = "config") -> tuple[Any, str, str]:
    """Read a TOML or YAML file: (raw data, text, format).

    **Raises:** :class:`ConfigError` for a missing file, a folder, another suffix, a file
    that is not UTF-8 text or is too large, and syntax errors.
    """
    path = Path(path)
    name = str(path)
    if not path.exists():
        raise ConfigError(f"{kind} file {name!r} does not exist")
    if not path.is_file():
        raise ConfigError(f"{kind} file {name!r} is not a file")
    fmt = config_format(path)
    if fmt is None:
        raise ConfigError(f"{kind} file {name!r}: expected a .toml, .yml or .yaml file")
    size = path.stat().st_size
    if size > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"{kind} file {name!r}: {size} bytes, more than a config can be "
            f"({MAX_CONFIG_BYTES} bytes)"
        )
    data = path.read_bytes()
    if b"\x00" in data:
        raise ConfigError(f"{kind} file {name!r} is not a text file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{kind} file {name!r} is not UTF-8 text") from None
    return parse_text(text, fmt, name), text, fmt


def schema_markdown(schema: dict, prefix: str = "") -> str:
    """The reference of a schema as a Markdown table (key, type, unit, default, meaning)."""
    rows = ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]

    def walk(node, pre):
        for name, spec in node.items():
            full = f"{pre}{name}"
            if spec is ANY_TABLE:
                rows.append(f"| `{full}` | table | | - | a table checked by its own schema |")
            elif isinstance(spec, dict):
                walk(spec, full + ".")
            elif isinstance(spec, list):
                walk(spec[0], f"{full}[].")
            elif isinstance(spec, MapOf):
                kind = f"table of {spec.value.kind}"
                rows.append(f"| `{full}.<name>` | {kind} | {spec.value.unit} | - | {spec.doc} |")
            elif isinstance(spec, OneOf):
                default = "-" if spec.default is None else repr(spec.default)
                rows.append(
                    f"| `{full}` | {kind_words(spec)} | {spec.unit} | {default} | {spec.doc} |"
                )
                for option in spec.options:
                    if isinstance(option, dict):
                        walk(option, full + ".")
            else:
                default = (
                    "required"
                    if spec.default is REQUIRED
                    else ("-" if spec.default is None else repr(spec.default))
                )
                kind = spec.kind
                if kind == "scalar_or_list":
                    kind = f"{'number' if spec.item == 'float' else spec.item} or list"
                kind += f" ({', '.join(spec.choices)})" if spec.choices else ""
                rows.append(f"| `{full}` | {kind} | {spec.unit} | {default} | {spec.doc} |")

    walk(schema, prefix)
    return "\n".join(rows) + "\n"
