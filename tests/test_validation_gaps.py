"""Nonsense refused by the config engine, one line naming the key, exit 2: every numeric key
of every schema against NaN, +-inf, huge integers and wrong types; one-segment risers; a
riser stretched past the linear-elastic range; table axes no lift model supplies; broken
lift-record and record CSV files."""

import contextlib
import io
import sys
from pathlib import Path

import numpy as np
import pytest

from vivjax._io.config import MAX_STRETCH_STRAIN, SCHEMA, config_warnings, parse_config
from vivjax._io.record_csv import record_from_csv
from vivjax._io.records import RecordError
from vivjax._io.schema import ANY_TABLE, MAX_INT, REQUIRED, ConfigError, Key, MapOf, OneOf, validate
from vivjax.calibration._config import SCHEMA as CALIBRATION_SCHEMA
from vivjax.calibration._synth import INLINE_TABLE_SCHEMA
from vivjax.calibration._synth import SCHEMA as SYNTH_SCHEMA
from vivjax.cli import main
from vivjax.post._fatigue_config import FATIGUE_SCHEMA
from vivjax.sweep._config import SWEEP_SCHEMA

sys.path.insert(0, str(Path(__file__).parent))
from test_records import rigid_record, write_csv_layout  # noqa: E402

SCHEMAS = {
    "model": SCHEMA,
    "sweep": SWEEP_SCHEMA,
    "fatigue": FATIGUE_SCHEMA,
    "calibration": CALIBRATION_SCHEMA,
    "synth": SYNTH_SCHEMA,
    "synth_inline_table": INLINE_TABLE_SCHEMA,
}
NUMERIC = (
    "float",
    "int",
    "coefficient",
    "number_or_str",
    "vec3",
    "floats",
    "interval",
    "scalar_or_list",
)
#: the keys of a one-of that may also be written as a table of their own
TABLE_FORMS: set = set()


def _sample(key: Key):
    """A value the key accepts, from its kind and bounds alone."""
    if key.kind == "interval":
        x = 1.0 if key.minimum is None else key.minimum + 1.0
        return [x, x + 1.0]
    if key.kind in ("float", "int", "coefficient", "number_or_str", "vec3", "floats"):
        x = 1.0 if key.minimum is None else key.minimum + 1.0
        if key.maximum is not None:
            x = min(x, key.maximum)
        x = int(x) if key.kind == "int" else x
        return [x, x, x] if key.kind == "vec3" else [x] if key.kind == "floats" else x
    if key.kind == "bool":
        return True
    if key.kind == "node":
        return "top"
    if key.kind == "strs":
        return list(key.choices[:1]) or ["x"]
    return key.choices[0] if key.choices else "x"


def _minimal(schema: dict) -> dict:
    """Raw data with every required key, one entry in every array of tables."""
    out = {}
    for name, spec in schema.items():
        if spec is ANY_TABLE:
            continue
        if isinstance(spec, dict):
            out[name] = _minimal(spec)
        elif isinstance(spec, list):
            out[name] = [_minimal(spec[0])]
        elif spec.default is REQUIRED:
            out[name] = _sample(spec)
    return out


def _numeric_keys(schema: dict, path=()):
    for name, spec in schema.items():
        if spec is ANY_TABLE or isinstance(spec, MapOf):
            continue
        if isinstance(spec, OneOf):  # its table forms are audited as schemas of their own
            if any(isinstance(o, dict) for o in spec.options):
                TABLE_FORMS.add((*path, name))
            for option in spec.options:
                if isinstance(option, Key) and option.kind in NUMERIC:
                    yield (*path, name), option
            continue
        if isinstance(spec, dict):
            yield from _numeric_keys(spec, (*path, name))
        elif isinstance(spec, list):
            yield from _numeric_keys(spec[0], (*path, name, 0))
        elif spec.kind in NUMERIC and not (spec.kind == "scalar_or_list" and spec.item != "float"):
            yield (*path, name), spec


CASES = [
    pytest.param(which, path, spec, id=f"{which}:{'.'.join(map(str, path))}")
    for which, schema in SCHEMAS.items()
    for path, spec in _numeric_keys(schema)
]


def _with(raw: dict, path, value) -> dict:
    raw = _minimal_copy(raw)
    node = raw
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return raw


def _minimal_copy(raw):
    if isinstance(raw, dict):
        return {k: _minimal_copy(v) for k, v in raw.items()}
    if isinstance(raw, list):
        return [_minimal_copy(v) for v in raw]
    return raw


def _entry(spec: Key, x):
    """``x`` as the key's kind takes a number: an entry of a list for list kinds."""
    if spec.kind == "interval":
        return [x, x + 1.0]
    return [x, 0.0, 0.0] if spec.kind == "vec3" else [x] if spec.kind == "floats" else x


def _in_bounds(spec: Key, x: float) -> bool:
    maximum = spec.maximum if spec.maximum is not None or spec.kind != "int" else MAX_INT
    low = spec.minimum is None or (
        x > spec.minimum if spec.exclusive_minimum else x >= spec.minimum
    )
    return low and (maximum is None or x <= maximum)


def test_the_minimal_configs_are_valid():
    """The base of the audit below: each schema accepts its minimal data."""
    for schema in SCHEMAS.values():
        validate(schema, _minimal(schema))
    assert len(CASES) > 150  # the walk finds the keys of every schema


@pytest.mark.parametrize(("which", "path", "spec"), CASES)
def test_every_numeric_key_refuses_nan_inf_huge_and_wrong_types(which, path, spec):
    """NaN, +-inf, a huge integer, a boolean, a string and an empty list: refused in one line
    naming the key and the value, unless the kind and the key's declared bounds allow it."""
    schema = SCHEMAS[which]
    base = _minimal(schema)
    name = ".".join(map(str, path))
    huge = 10**12
    bad = [float("nan"), float("inf"), float("-inf"), 10**400, True, [1.0, "a"], {"a": 1}]
    if spec.kind not in ("coefficient", "number_or_str"):
        bad.append("abc")
    if spec.kind in ("vec3", "floats", "scalar_or_list"):
        bad += [[], [float("nan")] * 3, [float("inf")] * 3]
    if spec.kind == "interval":
        bad += [[], [float("nan"), 1.0], [0.0, float("inf")], [2.0, 1.0], [1.0, 2.0, 3.0]]
    if path in TABLE_FORMS:  # a table is the other form, checked key by key
        bad.remove({"a": 1})
    if not _in_bounds(spec, huge):
        bad.append(_entry(spec, huge))
    if not _in_bounds(spec, -huge):
        bad.append(_entry(spec, -huge))
    for value in bad:
        if spec.kind in ("vec3", "floats") and isinstance(value, float | int) and value is not True:
            value = _entry(spec, value)
        with pytest.raises(ConfigError) as info:
            validate(schema, _with(base, path, value))
        (line,) = info.value.problems
        assert line.startswith(f"{name} = ") and "\n" not in line, (value, line)
    if _in_bounds(spec, huge):  # a huge number inside the declared range is a number
        value = _entry(spec, float(huge) if spec.kind != "int" else huge)
        out = validate(schema, _with(base, path, value))
        node = out
        for part in path:
            node = node[part]
        assert np.ravel(node)[0] == huge


def test_int_keys_refuse_integers_past_their_arrays():
    """An int key without a maximum is bounded by 2^31 - 1; with one, by its own."""
    key = Key("int", 1, minimum=1)
    validate({"n": key}, {"n": MAX_INT})
    with pytest.raises(ConfigError) as info:
        validate({"n": key}, {"n": MAX_INT + 1})
    assert info.value.problems == [f"n = {MAX_INT + 1}: must be <= {MAX_INT}"]
    with pytest.raises(ConfigError) as info:
        validate({"n": key}, {"n": 10**400})
    assert info.value.problems[0].startswith("n = 1000") and "must be <= 2147483647" in str(
        info.value
    )


MODEL = """
[riser]
length = 100.0
segments = 10
outer_diameter = 0.3
[riser.bottom]
position = [0.0, 0.0, -99.0]
[riser.top]
position = [0.0, 0.0, 0.0]
"""


def _problems(parse, *args, **kwargs) -> list[str]:
    with pytest.raises(ConfigError) as info:
        parse(*args, **kwargs)
    return info.value.problems


def test_each_config_engine_refuses_huge_integers_and_non_finite_numbers(tmp_path):
    """Through the parse function of each config (model, sweep, fatigue, calibration,
    synth): the key named, one line."""
    from vivjax.calibration._config import parse_calibration_config
    from vivjax.calibration._synth import validate_synth_table
    from vivjax.post._fatigue_config import parse_fatigue_config
    from vivjax.sweep._config import parse_sweep

    (line,) = _problems(parse_config, MODEL + "[simulation]\nmax_steps = 1000000000000\n")
    assert line == "simulation.max_steps = 1000000000000: must be <= 2147483647"
    (line,) = _problems(parse_config, MODEL + "[simulation]\nduration = 1.0e12\n")
    assert line == (
        "simulation.duration = 1000000000000.0: 2e+12 saved states at "
        "simulation.output_interval = 0.5; allowed at most 10000000 (a longer "
        "output_interval or a shorter duration)"
    )
    parse_config(MODEL + "[simulation]\nduration = 5.0e6\n")  # 1e7 states: accepted
    (line,) = _problems(parse_config, MODEL + "[statics]\ntolerance = nan\n")
    assert line == "statics.tolerance = nan: must be a finite number"
    sweep = (
        "[sweep]\nbase = 'model.toml'\n[[sweep.parameters]]\nkey = 'riser.length'\n"
        "values = [100.0, 101.0]\n[sweep.execution]\nchunk_cases = 1000000000000\n"
    )
    (tmp_path / "model.toml").write_text(MODEL)
    (line,) = _problems(parse_sweep, sweep, folder=tmp_path)
    assert line == "sweep.execution.chunk_cases = 1000000000000: must be <= 2147483647"
    (line,) = _problems(parse_sweep, sweep.replace("101.0", "inf").replace("1000000000000", "4"))
    assert line.startswith("sweep.parameters.0.values = [100.0, inf]: every entry must be")
    (line,) = _problems(parse_fatigue_config, "[fatigue]\ncurve = 'D'\nscf = -inf\n")
    assert line == "fatigue.scf = -inf: must be a finite number"
    cal = (
        "[calibration]\nrecords = ['r.h5']\n[calibration.parameters.drag_normal]\n"
        "initial = 1.0\n[calibration.optimizer]\niterations = 1000000000000\n"
    )
    problems = _problems(parse_calibration_config, cal, tmp_path)
    assert "calibration.optimizer.iterations = 1000000000000: must be <= 2147483647" in problems
    problems = _problems(
        parse_calibration_config,
        cal.replace("1000000000000", "3") + "[calibration.loss]\nchannels = []\n",
        tmp_path,
    )
    assert any(p.startswith("calibration.loss.channels = []: name at least one") for p in problems)
    synth = {
        "segments": 10**12,
        "model": {"diameter": 0.1, "length": 1.0, "mass": 1.0, "dof": "fixed"},
        "runs": [{"name": "a", "tow_speed": 1.0}],
    }
    (line,) = _problems(validate_synth_table, synth)
    assert line == "synth.segments = 1000000000000: must be <= 20000"


# --- one end to end through the command line ---------------------------------------------


def cli(*args) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main([str(a) for a in args])
    return rc, err.getvalue()


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr and "internal error" not in stderr, lines
    return lines[0]


RISER = """
[environment]
water_depth = {depth}
[environment.current]
profile = "uniform"
surface_speed = 0.5
[riser]
length = {length}
segments = {segments}
outer_diameter = 0.3
inner_diameter = 0.25
[riser.bottom]
position = [0.0, 0.0, -100.0]
condition = "{bottom}"
{bottom_direction}
[riser.top]
position = [{x_top}, 0.0, 0.0]
condition = "{top}"
{top_direction}
"""


def riser(segments=1, bottom="pinned", top="pinned", seabed=False, length=None, x_top=None):
    return RISER.format(
        depth=100.0 if seabed else 1000.0,
        length=length or (120.0 if seabed else 100.0),
        segments=segments,
        bottom=bottom,
        top=top,
        x_top=x_top if x_top is not None else (60.0 if seabed else 0.0),
        bottom_direction="direction = [0.0, 0.0, 1.0]" if bottom == "clamped" else "",
        top_direction="direction = [0.0, 0.0, -1.0]" if top == "clamped" else "",
    )


ENDS = [
    ("pinned", "pinned"),
    ("clamped", "pinned"),
    ("clamped", "clamped"),
    ("pinned", "free"),
    ("free", "clamped"),
]


STATICS_CASES = [  # one segment: no joint, and between held ends no free node
    (1, "pinned", "pinned", False),
    (1, "clamped", "clamped", False),
    (1, "pinned", "pinned", True),  # on the seabed
]


@pytest.mark.parametrize(("segments", "bottom", "top", "seabed"), STATICS_CASES)
def test_statics_of_one_segment(tmp_path, segments, bottom, top, seabed):
    """Statics of one-segment risers held at both ends, on the seabed or not: exit 0 and
    the result file written. (A free end: tests/test_contact.py, the sweeps' cylinders.)"""
    cfg = tmp_path / "r.toml"
    cfg.write_text(riser(segments, bottom, top, seabed))
    out = tmp_path / "r.h5"
    rc, err = cli("statics", cfg, "-o", out)
    assert rc == 0, err
    assert out.is_file()


@pytest.mark.parametrize(("bottom", "top"), ENDS[:3])
def test_modes_of_one_held_segment_refused(tmp_path, bottom, top):
    """One segment between held ends has no free node and so no modes: exit 2, one line."""
    cfg = tmp_path / "r.toml"
    cfg.write_text(riser(1, bottom, top))
    rc, err = cli("modes", cfg)
    assert rc == 2
    line = one_line(err)
    assert "riser.segments = 1" in line and "at least 2 segments or a free end" in line


@pytest.mark.slow
def test_run_of_one_held_segment_and_its_post_processing(tmp_path):
    """A one-segment run between pinned ends writes its result (joint series of width 0);
    `vivjax post` refuses it in one line: stresses are evaluated at joints and it has none."""
    cfg = tmp_path / "r.toml"
    cfg.write_text(riser(1) + "\n[simulation]\nduration = 1.0\noutput_interval = 0.1\n")
    out = tmp_path / "r.h5"
    rc, err = cli("run", cfg, "-o", out, "--no-progress")
    assert rc == 0, err
    import h5py

    with h5py.File(out) as f:
        assert f["joints/bending_moment"].shape == (10, 0)  # outputs at 0.1 .. 1 s
        assert f["segments/effective_tension"].shape == (10, 1)
    rc, err = cli("post", out, "-o", tmp_path / "p.h5", "--no-plots")
    assert rc == 2
    assert "1 segment and no joint" in one_line(err)


def test_stretched_riser_refused_above_the_elastic_limit(tmp_path):
    """100 m between ends 640 m apart: strain 5.4, refused by `check` and `run`, one line with
    the keys and the strain; a strain under the limit only warns."""
    cfg = tmp_path / "r.toml"
    cfg.write_text(riser(10, length=100.0, x_top=0.0).replace("-100.0", "-640.0"))
    before = cfg.read_bytes()
    for verb in ("check", "run"):
        rc, err = cli(verb, cfg)
        assert rc == 2
        line = one_line(err)
        assert "riser.length = 100" in line and "riser.top.position" in line
        assert "at least 5.4 (540 %)" in line and "at most 0.01 (1 %)" in line
    assert cfg.read_bytes() == before
    chord = 100.0 * (1.0 + 0.5 * MAX_STRETCH_STRAIN)
    text = riser(10, length=100.0, x_top=0.0).replace("-100.0", f"{-chord!r}")
    (warning,) = config_warnings(parse_config(text).data)
    assert "axial strain of at least 0.005" in warning
    with pytest.raises(ConfigError):
        parse_config(text.replace("length = 100.0", "length = 98.9"))


# --- table axes and lift records -----------------------------------------------------------


def test_fitted_table_axis_needs_the_response_lift_model(tmp_path):
    """A fitted drag_normal table with an amplitude_ratio axis needs the lift model that
    supplies A/D: exit 2 naming the key, the axis and the lift model."""
    cal = tmp_path / "cal.toml"
    cal.write_text(
        '[calibration]\nrecords = ["none.h5"]\n[calibration.parameters.drag_normal]\n'
        "reynolds = [1.0e4, 1.0e5]\namplitude_ratio = [0.0, 0.5]\ninitial = 1.0\n"
    )
    rc, err = cli("calibrate", cal, "-o", tmp_path / "fit.h5")
    assert rc == 2 and "Traceback" not in err and "internal error" not in err
    (line,) = [x for x in err.splitlines() if "amplitude_ratio" in x]
    assert line.startswith(
        "vivjax: config error: calibration.parameters.drag_normal: the table has axes"
    )
    assert "calibration.hydrodynamics.lift_model.model = \"response\", it is 'none'" in line
    ok = cal.read_text() + '[calibration.hydrodynamics.lift_model]\nmodel = "response"\n'
    cal.write_text(ok)
    rc, err = cli("calibrate", cal, "-o", tmp_path / "fit.h5")
    assert rc == 2 and "amplitude_ratio" not in err and "none.h5" in err


@pytest.mark.parametrize(
    ("content", "expect"),
    [
        (b"t,cl\n", "0 data rows after the header; needs at least 4"),
        (bytes(range(256)) * 8, "not a CSV text file (UTF-8)"),
        (b"t,cl\x00\n0,1\n", "not a CSV text file (UTF-8)"),
        (b"t,cl\n0,1\n1,2\n2\n3,4\n4,5\n", "line 4 has 1 cells, the header t,cl has 2"),
        (b"t,cl\n0,1\n1,x\n2,1\n3,4\n", "line 3: ['1', 'x'] is not a row of numbers"),
        (b"t,cl\n0,1\n1,2\n1,1\n3,4\n", "line 4: t must be strictly increasing"),
        (b"t,cd\n0,1\n1,2\n2,1\n3,4\n", "the header must be t,cl, got ['t', 'cd']"),
    ],
)
def test_lift_record_files_refused_in_one_line(tmp_path, content, expect):
    (tmp_path / "cl.csv").write_bytes(content)
    cfg = tmp_path / "r.toml"
    cfg.write_text(
        riser(10, length=100.0)
        + '[hydrodynamics.lift_model]\nmodel = "record"\nrecord = "cl.csv"\n'
    )
    rc, err = cli("check", cfg)
    assert rc == 2
    line = one_line(err)
    assert "hydrodynamics.lift_model.record = " in line and line.endswith(expect), line


def test_record_csv_rows_of_a_wrong_cell_count_are_one_line(tmp_path):
    """A duplicated header column over 20,000 rows of the old width: two lines, the column
    and the rows as a range, not one line per row."""
    toml = write_csv_layout(tmp_path, rigid_record("fixed"))
    csv = sorted((tmp_path / "runs").glob("*.csv"))[0]
    header = csv.read_text().splitlines()[1]
    width = len(header.split(","))
    column = header.split(",").index("time") + 1
    rows = [",".join([repr(0.001 * k)] * width) for k in range(20_000)]
    rows[100] += ",1.0"  # one row of the new width
    csv.write_text(f"{header},time\n" + "\n".join(rows) + "\n")
    with pytest.raises(RecordError) as info:
        record_from_csv(toml)
    problems = [p for p in info.value.problems if p.startswith(str(csv))]
    assert problems == [
        f"{csv}: line 1, column 'time': duplicate column (also column {column})",
        f"{csv}: lines 2-101, 103-20001 (19999 rows): {width} cells, the header has "
        f"{width + 1} columns",
    ], problems
