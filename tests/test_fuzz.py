"""Property-based tests of the loaders: random and corrupted inputs end in a clear error
(one line per problem, naming what is wrong) and never in anything else."""

import string
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from vivjax._io.config import parse_config, validate_config
from vivjax._io.records import RecordError, read_record
from vivjax._io.schema import ConfigError, parse_text
from vivjax._io.tables import load_table

from cases import tensioned_beam

SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=12), inner, max_size=4)
    ),
    max_leaves=12,
)
KEYS = [
    "environment",
    "riser",
    "hydrodynamics",
    "simulation",
    "statics",
    "length",
    "segments",
    "outer_diameter",
    "bottom",
    "top",
    "position",
    "current",
    "profile",
]


def _clear(err: ConfigError):
    assert err.problems and all(isinstance(p, str) and p and "\n" not in p for p in err.problems)
    assert all(len(p) < 400 for p in err.problems)


@SETTINGS
@given(st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=10), values, max_size=6))
def test_random_config_data_is_a_config_error(raw):
    try:
        validate_config(raw)
    except ConfigError as err:
        _clear(err)


@SETTINGS
@given(
    st.sampled_from(["riser", "environment", "simulation", "hydrodynamics"]),
    st.sampled_from(
        [
            "length",
            "segments",
            "outer_diameter",
            "water_depth",
            "duration",
            "drag_normal",
            "position",
            "surface_speed",
            "lift_model",
        ]
    ),
    values,
)
def test_a_corrupted_value_in_a_valid_config_is_a_config_error(section, key, value):
    from vivjax._io.config import dict_to_toml

    base = parse_text(tensioned_beam(6), "toml")
    base.setdefault(section, {})[key] = value
    try:
        text = dict_to_toml(base)
    except TypeError:  # None or a type TOML cannot write: validate the data directly
        text = None
    try:
        if text is None:
            validate_config(base)
        else:
            parse_config(text)
    except ConfigError as err:
        _clear(err)


@SETTINGS
@given(st.text(alphabet=string.printable, max_size=300), st.sampled_from(["toml", "yaml"]))
def test_random_text_is_a_config_error(text, fmt):
    try:
        parse_config(text, fmt)
    except ConfigError as err:
        _clear(err)


@SETTINGS
@given(
    st.lists(
        st.lists(st.one_of(st.floats(allow_nan=True), st.text(max_size=6)), min_size=1, max_size=4),
        max_size=6,
    ),
    st.sampled_from(["reynolds,values", "reynolds,roughness,values", "values", "x,y", ""]),
)
def test_random_table_files_are_value_errors(tmp_path, rows, header):
    path = tmp_path / "t.csv"
    path.write_text("\n".join([header] + [",".join(map(str, r)) for r in rows]) + "\n")
    try:
        load_table(path, "drag_normal")
    except ValueError as err:
        assert str(err)


RECORD = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder" / "fixed.h5"


@SETTINGS
@given(st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), min_size=1, max_size=40))
@example(flips=[(0.02734375, 128)])  # an attribute name that is no longer text
def test_corrupted_records_are_record_errors(tmp_path, flips):
    data = bytearray(RECORD.read_bytes())
    for where, byte in flips:
        data[int(where * (len(data) - 1))] = byte
    path = tmp_path / "r.h5"
    path.write_bytes(bytes(data))
    try:
        record = read_record(path)
    except RecordError as err:
        assert err.problems if hasattr(err, "problems") else str(err)
    else:  # a flip in unused bytes: the record still reads and is finite where it must be
        assert all(np.all(np.isfinite(run.time)) for run in record.runs)


def test_random_bytes_are_not_a_record(tmp_path):
    rng = np.random.default_rng(0)
    path = tmp_path / "noise.h5"
    path.write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
    with pytest.raises(RecordError):
        read_record(path)
