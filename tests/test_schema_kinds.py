"""The config engine's kinds: scalar-or-list, interval, one-of, and best-effort checking."""

import pytest

from vivjax._io.schema import (
    INVALID,
    ConfigError,
    Key,
    OneOf,
    check,
    interval,
    scalar_or_list,
    schema_markdown,
    sound,
    validate,
)

SCHEMA = {
    "t": {
        "initial": scalar_or_list("float", "start", default=1.0, minimum=0.0),
        "free": scalar_or_list("bool", "fit it", default=True),
        "window": interval("time window", minimum=0.0),
        "coefficient": OneOf(
            (
                Key("coefficient", None),
                {
                    "reynolds": Key("floats", None),
                    "values": Key("floats", None),
                },
            ),
            doc="a number, a table name or an inline table",
        ),
    },
    "u": {"n": Key("int", 3, minimum=1)},
}


def _problems(raw) -> list[str]:
    with pytest.raises(ConfigError) as err:
        validate(SCHEMA, raw)
    return err.value.problems


def test_scalar_or_list_takes_one_value_or_a_list():
    data = validate(SCHEMA, {"t": {"initial": 2, "free": [True, False]}})["t"]
    assert data["initial"] == 2.0 and isinstance(data["initial"], float)
    assert data["free"] == [True, False]
    data = validate(SCHEMA, {"t": {"initial": [1, 2.5], "free": False}})["t"]
    assert data["initial"] == [1.0, 2.5] and data["free"] is False


@pytest.mark.parametrize(
    ("raw", "line"),
    [
        ({"initial": "x"}, "t.initial = 'x': expected a number or a non-empty list of numbers"),
        ({"initial": []}, "t.initial = []: expected a number or a non-empty list of numbers"),
        ({"initial": [1, True]}, "t.initial = [1, True]: expected a number or a non-empty"),
        ({"initial": -1}, "t.initial = -1.0: must be >= 0"),
        ({"initial": [1, -2]}, "t.initial = [1, -2]: entry -2: must be >= 0"),
        ({"initial": [1, float("nan")]}, "t.initial = [1, nan]: every entry must be a finite"),
        ({"free": [1, 0]}, "t.free = [1, 0]: expected true, false or a non-empty list of them"),
        ({"free": []}, "t.free = []: expected true, false or a non-empty list of them"),
    ],
)
def test_scalar_or_list_problems_name_key_value_and_what_is_allowed(raw, line):
    (problem,) = _problems({"t": raw})
    assert problem.startswith(line)


def test_interval_is_two_increasing_finite_numbers():
    assert validate(SCHEMA, {"t": {"window": [1, 2.5]}})["t"]["window"] == [1.0, 2.5]
    assert validate(SCHEMA, {})["t"]["window"] is None
    expected = "expected [t_start, t_end] with t_start < t_end (s)"
    for bad in ([2, 1], [1, 1], [1], [1, 2, 3], "1, 2", [1, float("inf")], [True, 2]):
        (problem,) = _problems({"t": {"window": bad}})
        assert problem.startswith("t.window = ") and problem.endswith(expected), problem
    (problem,) = _problems({"t": {"window": [-1, 2]}})
    assert problem == "t.window = [-1, 2]: entry -1: must be >= 0"


def test_one_of_checks_the_form_the_value_has():
    data = validate(SCHEMA, {"t": {"coefficient": 1.2}})["t"]
    assert data["coefficient"] == 1.2
    assert validate(SCHEMA, {"t": {"coefficient": "cd.csv"}})["t"]["coefficient"] == "cd.csv"
    table = validate(SCHEMA, {"t": {"coefficient": {"reynolds": [1, 2], "values": [3, 4]}}})
    assert table["t"]["coefficient"] == {"reynolds": [1.0, 2.0], "values": [3.0, 4.0]}
    assert validate(SCHEMA, {})["t"]["coefficient"] is None
    # a table: the sub-schema's own problems, with did-you-mean
    (problem,) = _problems({"t": {"coefficient": {"reynold": [1, 2]}}})
    assert problem == "t.coefficient.reynold: unknown key (did you mean 'reynolds'?)"
    # a scalar of the wrong form: the one key option's problem
    (problem,) = _problems({"t": {"coefficient": -1}})
    assert problem == "t.coefficient = -1: must be a finite number >= 0"
    (problem,) = _problems({"t": {"coefficient": [1, 2]}})
    assert problem == "t.coefficient = [1, 2]: expected a number, a table name or a file"


def test_one_of_without_a_table_form_lists_every_form():
    schema = {"x": OneOf((Key("float"), Key("strs")))}
    assert validate(schema, {"x": ["a"]})["x"] == ["a"]
    assert validate(schema, {"x": 2})["x"] == 2.0
    with pytest.raises(ConfigError) as err:
        validate(schema, {"x": {"a": 1}})
    assert err.value.problems == ["x = {'a': 1}: expected a number or a list of strings"]


def test_every_problem_of_every_table_is_reported():
    raw = {
        "t": {"initial": "x", "free": 3, "window": [2, 1], "coefficient": {"values": "v"}},
        "u": {"n": 0, "m": 1},
        "v": {},
    }
    problems = _problems(raw)
    assert len(problems) == 7, problems
    for start in (
        "t.initial = 'x'",
        "t.free = 3",
        "t.window = [2, 1]",
        "t.coefficient.values = 'v'",
        "u.n = 0",
        "u.m: unknown key",
        "v: unknown key",
    ):
        assert sum(p.startswith(start) for p in problems) == 1, (start, problems)


def test_check_keeps_the_sound_parts():
    data, problems = check(SCHEMA, {"t": {"initial": "x"}, "u": {"n": 2}})
    assert len(problems) == 1
    assert data["t"]["initial"] is INVALID and not sound(data["t"]) and not sound(data)
    assert data["t"]["free"] is True
    assert sound(data["u"]) and data["u"]["n"] == 2
    data, problems = check(SCHEMA, {"t": 5})
    assert data["t"] is INVALID and problems == ["t = 5: expected a table of keys"]


def test_schema_markdown_names_the_new_kinds():
    table = schema_markdown(SCHEMA)
    assert "| `t.initial` | number or list |" in table
    assert "| `t.window` | interval | s |" in table
    assert "| `t.coefficient` | a number, a table name or a file or a table of keys |" in table
    assert "| `t.coefficient.reynolds` | floats |" in table


def test_the_solver_keys_are_one_schema_with_each_configs_defaults():
    """Model, calibration and synth configs share the solver keys; each keeps its own
    tolerances, and the solver names are the solvers the simulator has."""
    from vivjax._io.config import SCHEMA as MODEL
    from vivjax._io.config import SOLVER_NAMES
    from vivjax._solvers.simulate import SOLVERS
    from vivjax.calibration._config import SCHEMA as CALIBRATION
    from vivjax.calibration._synth import TABLE_SCHEMA as SYNTH

    assert set(SOLVER_NAMES) == set(SOLVERS)
    tables = (MODEL["simulation"], CALIBRATION["calibration"]["simulation"], SYNTH)
    defaults = [(t["rtol"].default, t["atol"].default) for t in tables]
    assert defaults == [(1e-6, 1e-8), (1e-7, 1e-9), (1e-9, 1e-11)]
    for t in tables:
        assert t["max_steps"].kind == "int" and t["max_steps"].default is None
    assert MODEL["simulation"]["solver"].choices == SOLVER_NAMES
    assert CALIBRATION["calibration"]["simulation"]["solver"].choices == SOLVER_NAMES
    assert "solver" not in SYNTH


def test_every_time_window_is_the_interval_kind():
    from vivjax.calibration._config import SCHEMA as CALIBRATION
    from vivjax.calibration._synth import RUN_SCHEMA
    from vivjax.sweep._config import SWEEP_SCHEMA

    data = CALIBRATION["calibration"]["data"]
    for key in (
        data["window"],
        data["run_windows"].value,
        RUN_SCHEMA["window"],
        SWEEP_SCHEMA["sweep"]["responses"]["window"],
    ):
        assert key.kind == "interval" and key.labels == ("t_start", "t_end") and key.unit == "s"


def test_one_function_decides_toml_or_yaml():
    from vivjax._io.schema import config_format

    assert config_format("a/model.toml") == "toml"
    assert config_format("model.YML") == "yaml" and config_format("m.yaml") == "yaml"
    assert config_format("model.json") is None
    assert config_format("sweep.yaml [sweep.model]") is None  # an inline model: no file
