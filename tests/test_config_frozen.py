"""Validated configs are read-only: each table a frozen dataclass read by attribute or item,
arrays and lists tuples, free-key tables read-only mappings; ``to_dict`` gives back the
plain data the engine validated."""

from __future__ import annotations

import dataclasses
import pickle
from collections.abc import Mapping
from pathlib import Path

import jax
import pytest

import vivjax
from vivjax._io.config import (
    SCHEMA,
    config_from_dict,
    cross_checks,
    dict_to_toml,
    load_config,
    parse_config,
    validate_config,
)
from vivjax._io.schema import (
    FrozenMap,
    Key,
    MapOf,
    Table,
    check,
    freeze,
    parse_text,
    read_config_file,
    to_dict,
    validate,
)
from vivjax.calibration._config import load_calibration_config
from vivjax.calibration._config_rules import validate_calibration_config
from vivjax.calibration._config_schema import SCHEMA as CALIBRATION_SCHEMA
from vivjax.sweep._config import parse_sweep

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "src" / "vivjax" / "examples").glob("*.toml"))
CALIBRATION = ROOT / "calibration" / "rigid_cylinder" / "calibrate_fixed.toml"

SWEEP = """
[sweep]
base = "scr_3000m.toml"
[[sweep.parameters]]
key = "environment.current.surface_speed"
values = [0.5, 1.0]
[[sweep.parameters]]
key = "riser.top.position"
index = 0
values = [-1000.0, -1001.0]
"""


def _nodes(value, path=()):
    """Every (path, value) of a frozen tree, the root first."""
    yield path, value
    if isinstance(value, Mapping):
        for k in value:
            yield from _nodes(value[k], (*path, k))
    elif isinstance(value, tuple):
        for i, v in enumerate(value):
            yield from _nodes(v, (*path, i))


def _no_none(value):
    """Plain data without the keys left at None (a config file cannot write None)."""
    if isinstance(value, dict):
        return {k: _no_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_no_none(v) for v in value]
    return value


def _plain(value) -> bool:
    """Only dicts, lists and scalars, at every level."""
    if isinstance(value, dict):
        return type(value) is dict and all(_plain(v) for v in value.values())
    if isinstance(value, list):
        return type(value) is list and all(_plain(v) for v in value)
    return not isinstance(value, tuple | Mapping)


def _assert_read_only(root) -> int:
    """Every table, mapping and tuple of ``root`` refuses assignment; the count checked."""
    count = 0
    for _, node in _nodes(root):
        if isinstance(node, Table):
            key = next(iter(node))
            field = dataclasses.fields(node)[0].name
            with pytest.raises(dataclasses.FrozenInstanceError):
                setattr(node, field, 0)
            with pytest.raises(dataclasses.FrozenInstanceError):
                node.new_attribute = 0
            with pytest.raises(TypeError):
                node[key] = 0
            with pytest.raises(TypeError):
                del node[key]
            count += 1
        elif isinstance(node, FrozenMap):
            with pytest.raises(TypeError):
                node["new key"] = 0
            with pytest.raises(TypeError):
                node.new_attribute = 0
            count += 1
        elif isinstance(node, tuple) and node:
            with pytest.raises(TypeError):
                node[0] = 0
            count += 1
        assert not isinstance(node, dict | list), node
    return count


def _assert_access_agrees(root) -> int:
    """Attribute and item access give the same object, and the mapping methods read the
    keys, at every table; the count of keys checked."""
    count = 0
    for _, node in _nodes(root):
        if not isinstance(node, Table):
            continue
        keys = list(node)
        assert keys == list(node.keys()) and len(node) == len(keys)
        assert [k for k, _ in node.items()] == keys
        assert "no such key" not in node and node.get("no such key") is None
        with pytest.raises(KeyError):
            node["no such key"]
        for k in keys:
            assert k in node and node.get(k) is node[k]
            assert getattr(node, k) is node[k]
            count += 1
    return count


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_model_config_is_read_only_and_reads_by_attribute_and_item(path):
    config = load_config(path)
    data = config.data
    assert isinstance(data, Table)
    assert data.riser.segments == data["riser"]["segments"]
    assert _assert_read_only(data) > 20
    assert _assert_access_agrees(data) > 100
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.data = {}
    # a list value, an array of tables and a nested item
    position = data.riser.top.position
    assert isinstance(position, tuple) and len(position) == 3
    with pytest.raises(TypeError):
        data["riser"]["top"]["position"][0] = 1.0
    assert isinstance(data.riser.supports, tuple)


def test_arrays_of_tables_are_tuples_of_frozen_tables():
    text = EXAMPLES[0].read_text() + "\n[[riser.point_loads]]\nnode = 10\nforce = [1.0, 0, 0]\n"
    data = parse_config(text).data
    (load,) = data.riser.point_loads
    assert isinstance(load, Table) and load.force == load["force"] == (1.0, 0.0, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        data.riser.point_loads[0].node = 11
    with pytest.raises(TypeError):
        data["riser"]["point_loads"][0]["force"][0] = 2.0
    with pytest.raises(TypeError):
        data["riser"]["point_loads"][0] = {}
    assert _assert_read_only(data) > 20 and _assert_access_agrees(data) > 100
    assert to_dict(data)["riser"]["point_loads"] == [{"node": 10, "force": [1.0, 0.0, 0.0]}]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_to_dict_round_trips_to_what_the_engine_validated(path):
    raw, text, _ = read_config_file(path)
    config = load_config(path)
    plain = to_dict(config.data)
    assert _plain(plain)
    assert plain == validate(SCHEMA, raw, cross_checks)
    # a copy: changing it leaves the config as it was
    plain["riser"]["segments"] += 1
    assert config.data.riser.segments == plain["riser"]["segments"] - 1
    plain = to_dict(config.data)
    # validated again, as data and as TOML text: the same data
    assert validate_config(_no_none(plain)) == plain
    assert to_dict(parse_config(dict_to_toml(config.data)).data) == plain
    assert dict_to_toml(config.data) == dict_to_toml(plain)
    assert config_from_dict(_no_none(plain)).data == config.data
    # frozen again: equal (by value), hashed alike, and pickled (what a worker receives)
    again = freeze(SCHEMA, plain, "ModelConfig")
    assert again == config.data and hash(again) == hash(config.data)
    assert pickle.loads(pickle.dumps(config.data)) == config.data
    assert parse_config(text).data == config.data


def test_frozen_data_is_one_leaf_to_jax():
    """Config data is no pytree: jax never walks into it (the model is built from it)."""
    data = load_config(EXAMPLES[0]).data
    assert jax.tree_util.tree_leaves(data) == [data]
    assert jax.tree_util.tree_leaves(data.riser.top) == [data.riser.top]


def test_calibration_config_is_read_only():
    config = load_calibration_config(CALIBRATION)
    hydro = config.hydrodynamics
    assert isinstance(hydro, Table)
    assert _assert_read_only(hydro) >= 3
    assert _assert_access_agrees(hydro) > 10
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.hydrodynamics = {}
    with pytest.raises(TypeError):
        config.weights["time_series"] = 2.0
    with pytest.raises(TypeError):
        config.run_windows["run"] = (0.0, 1.0)
    assert isinstance(config.runs, tuple) and isinstance(config.records, tuple)

    raw, _, _ = read_config_file(CALIBRATION)
    data, _ = validate_calibration_config(raw, CALIBRATION.parent)
    assert _assert_read_only(data) > 10
    assert _assert_access_agrees(data) > 30
    plain = to_dict(data)
    assert _plain(plain)
    checked, problems = check(CALIBRATION_SCHEMA, raw)
    assert problems == []
    given = raw["calibration"].get("parameters", {})
    checked["calibration"]["parameters"] = {
        k: v for k, v in checked["calibration"]["parameters"].items() if k in given
    }
    assert plain == checked
    assert to_dict(config.hydrodynamics) == plain["calibration"]["hydrodynamics"]
    again, _ = validate_calibration_config(_no_none(plain), CALIBRATION.parent)
    assert to_dict(again) == plain


def test_sweep_is_read_only_and_its_cases_are_plain_copies():
    folder = EXAMPLES[0].parent
    sweep = parse_sweep(SWEEP, "toml", folder)
    assert _assert_read_only(sweep.base.data) > 20
    assert _assert_read_only(sweep.base_raw) > 5
    assert _assert_access_agrees(sweep.base.data) > 100
    with pytest.raises(dataclasses.FrozenInstanceError):
        sweep.base_raw = {}
    assert isinstance(sweep.parameters[0].values, tuple)
    with pytest.raises(TypeError):
        sweep.parameters[0].values[0] = 2.0

    base = to_dict(sweep.base.data)
    assert base == to_dict(load_config(folder / "scr_3000m.toml").data)
    case = sweep.case_raw(3)
    assert _plain(case)
    assert case["environment"]["current"]["surface_speed"] == 1.0
    assert case["riser"]["top"]["position"][0] == -1001.0
    case["riser"]["segments"] = 3  # a plain copy: the sweep's data stays as it was
    assert to_dict(sweep.base.data) == base
    assert sweep.base.data.riser.top.position == tuple(base["riser"]["top"]["position"])
    assert sweep.case_config(3).data.environment.current.surface_speed == 1.0
    # what a Dask worker receives: the sweep pickled
    again = pickle.loads(pickle.dumps(sweep.payload()))["sweep"]
    assert again == sweep and again.case_raw(3) == sweep.case_raw(3)


ODD = {
    "a-b": Key("float", 1.0),
    "class": Key("int", 2),
    "_private": Key("str", "p"),
    "values": Key("floats", [1.0, 2.0]),
    "table": {"x y": Key("str", "s"), "n": Key("int", 0)},
    "runs": MapOf(Key("float")),
}


def test_keys_that_are_not_identifiers_are_read_by_item():
    raw = {"a-b": 3.0, "table": {"x y": "t"}, "runs": {"run 1": 1.5, "r2": 2.5}}
    data = validate(ODD, raw, frozen=True)
    assert list(data) == list(ODD)
    assert data["a-b"] == 3.0 and data["class"] == 2 and data["_private"] == "p"
    assert "a-b" in data and "class" in data
    assert data["table"]["x y"] == "t" and data.table.n == 0 and data.table["n"] == 0
    # a key named like a mapping method reads as its field by attribute and by item
    assert data.values == data["values"] == (1.0, 2.0)
    assert isinstance(data["runs"], FrozenMap) and data["runs"]["run 1"] == 1.5
    assert dict(data["runs"].items()) == {"run 1": 1.5, "r2": 2.5}
    with pytest.raises(TypeError):
        data["a-b"] = 1.0
    with pytest.raises(TypeError):
        data["runs"]["run 1"] = 1.0
    _assert_read_only(data)
    assert to_dict(data) == validate(ODD, raw)
    assert to_dict(pickle.loads(pickle.dumps(data))) == validate(ODD, raw)


def test_to_dict_is_public():
    assert vivjax.to_dict is to_dict
    text = EXAMPLES[0].read_text()
    assert to_dict(parse_config(text).data) == validate_config(parse_text(text, "toml"))
