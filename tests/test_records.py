"""Tests of vivjax._io.records and vivjax._io.record_csv: the towing-tank record format,
its I/O and CSV import."""

import dataclasses
import re
from pathlib import Path

import h5py
import numpy as np
import pytest

from vivjax.calibration import (
    ModelInfo,
    Record,
    RecordError,
    Run,
    convert_csv_to_record,
    read_record,
    record_from_csv,
    validate_record,
    write_record,
)

DOCS = Path(__file__).resolve().parents[1] / "docs" / "records.md"
NT = 200
N_SENSORS = 4


def rigid_record(dof: str = "cf_il") -> Record:
    t = np.linspace(0.0, 2.0, NT)
    runs = []
    # Names out of alphabetical order: the file must keep the order they were given in.
    for name, speed in (("u1.2", 1.2), ("u0.4", 0.4), ("u0.8", 0.8)):
        extra = {"forced_motion_cf": 0.01 * np.sin(3.0 * t)} if dof == "forced_cf" else {}
        runs.append(
            Run(
                name=name,
                tow_speed=speed,
                time=t,
                displacement_cf=0.02 * np.sin(5.0 * t),
                displacement_il=0.002 * np.sin(10.0 * t),
                force_drag=1.0 + 0.1 * np.cos(10.0 * t),
                force_lift=0.5 * np.sin(5.0 * t + 0.3),
                **extra,
            )
        )
    springs = {"fixed": {}, "forced_cf": {}}.get(
        dof,
        dict(
            stiffness_cf=650.0, stiffness_il=700.0, damping_ratio_cf=0.003, damping_ratio_il=0.004
        ),
    )
    model = ModelInfo(diameter=0.05, length=1.0, mass=4.2, dof=dof, roughness_kd=1e-4, **springs)
    return Record(
        kind="rigid_cylinder",
        facility="Test tank",
        description="Free cross-flow and in-line VIV",
        model=model,
        water_density=998.2,
        kinematic_viscosity=1.004e-6,
        runs=tuple(runs),
    )


def flexible_record() -> Record:
    t = np.linspace(0.0, 1.0, NT)
    rng = np.random.default_rng(0)
    model = ModelInfo(
        diameter=0.02,
        length=10.0,
        mass_per_length=0.6,
        bending_stiffness=30.0,
        axial_stiffness=6.0e5,
        top_tension=800.0,
        pretension=750.0,
        sensor_arc_length=np.array([2.0, 4.0, 6.0, 8.0]),
    )
    uniform = Run(
        name="u0.4",
        tow_speed=0.4,
        time=t,
        acceleration_cf=rng.normal(size=(NT, N_SENSORS)),
        acceleration_il=rng.normal(size=(NT, N_SENSORS)),
        axial_tension=800.0 + rng.normal(size=NT),
    )
    step = Run(
        name="step",
        current_profile=np.array([[0.0, 0.6], [5.0, 0.6], [5.01, 0.0], [10.0, 0.0]]),
        time=t,
        acceleration_cf=rng.normal(size=(NT, N_SENSORS)),
    )
    return Record(
        kind="flexible_riser",
        facility="Test tank",
        description="Riser in uniform and step current",
        model=model,
        water_density=1000.0,
        kinematic_viscosity=1e-6,
        runs=(uniform, step),
    )


def all_datasets(path: Path) -> dict[str, h5py.Dataset]:
    found = {}
    with h5py.File(path, "r") as f:
        f.visititems(
            lambda name, obj: (
                found.setdefault(name, dict(obj.attrs)) if isinstance(obj, h5py.Dataset) else None
            )
        )
    return found


# --- round trips ------------------------------------------------------------------------


@pytest.mark.parametrize("make", [rigid_record, flexible_record, lambda: rigid_record("forced_cf")])
def test_round_trip(tmp_path, make):
    record = make()
    path = tmp_path / "record.h5"
    write_record(path, record)
    assert validate_record(path) == []
    back = read_record(path)
    assert back == record
    assert [run.name for run in back.runs] == [run.name for run in record.runs]
    for name, attrs in all_datasets(path).items():
        assert "units" in attrs, name
    # No temporary file is left beside the record.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.h5"]


def test_read_arrays_are_float64_and_read_only(tmp_path):
    path = tmp_path / "r.h5"
    write_record(path, flexible_record())
    run = read_record(path).run("u0.4")
    assert run.acceleration_cf.dtype == np.float64
    assert run.acceleration_cf.shape == (NT, N_SENSORS)
    assert set(run.measured) == {"acceleration_cf", "acceleration_il", "axial_tension"}
    with pytest.raises(ValueError):
        run.time[0] = 1.0
    with pytest.raises(KeyError, match="u0.4, step"):
        read_record(path).run("nope")


def test_equality_compares_array_values():
    a, b = rigid_record(), rigid_record()
    assert a == b
    time = a.runs[0].time.copy()
    time[-1] += 1e-9
    assert dataclasses.replace(a.runs[0], time=time) != a.runs[0]
    assert dataclasses.replace(a.runs[0], force_drag=None) != a.runs[0]
    assert dataclasses.replace(a.runs[0]) == a.runs[0]


def test_write_is_atomic_and_refuses_invalid_records(tmp_path):
    path = tmp_path / "r.h5"
    write_record(path, rigid_record())
    before = path.read_bytes()
    bad = rigid_record()
    bad_run = Run(name="u9", tow_speed=-1.0, time=np.array([0.0, 1.0, 1.0]))
    bad = Record(**{**bad.__dict__, "runs": (*bad.runs, bad_run)})
    with pytest.raises(RecordError) as info:
        write_record(path, bad)
    assert "/runs/u9: attribute 'tow_speed' must be >= 0, got -1.0" in info.value.problems
    assert any(
        p.startswith("/runs/u9/time: time not strictly increasing") for p in info.value.problems
    )
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.h5"]


def test_dimension_scales_for_xarray(tmp_path):
    path = tmp_path / "r.h5"
    write_record(path, rigid_record())
    with h5py.File(path, "r") as f:
        run = f["runs/u1.2"]
        assert run["displacement_cf"].dims[0]["time"] == run["time"]
        assert run["force_lift"].attrs["long_name"] == "hydrodynamic lift force"


def test_xarray_opens_a_run_with_a_time_axis(tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    path = tmp_path / "r.h5"
    write_record(path, flexible_record())
    with xr.open_dataset(path, engine="h5netcdf", group="runs/u0.4", phony_dims="access") as ds:
        assert ds["axial_tension"].dims == ("time",)
        assert ds["acceleration_cf"].shape == (NT, N_SENSORS)
        np.testing.assert_array_equal(ds["time"].values, flexible_record().runs[0].time)


# --- files written without write_record -------------------------------------------------


def test_plain_h5py_flexible_riser_loads(tmp_path):
    path = tmp_path / "plain.h5"
    t = np.arange(100) * 0.01
    with h5py.File(path, "w") as f:
        f.attrs.update(
            schema="vivjax.record",
            schema_version=1,
            kind="flexible_riser",
            facility="Tank",
            description="",
        )
        model = f.create_group("model")
        model.attrs.update(
            diameter=0.02,
            length=10,
            mass_per_length=0.6,
            bending_stiffness=30.0,
            axial_stiffness=6e5,
            pretension=700.0,
        )
        model.create_dataset("sensor_arc_length", data=[2.5, 5.0, 7.5]).attrs["units"] = "m"
        f.create_group("environment").attrs.update(water_density=1000.0, kinematic_viscosity=1e-6)
        run = f.create_group("runs").create_group("r1")
        run.attrs["tow_speed"] = 0.5
        run.create_dataset("time", data=t).attrs["units"] = "s"
        acc = run.create_dataset("acceleration_il", data=np.ones((100, 3), dtype=np.float32))
        acc.attrs["units"] = np.bytes_("m/s2")  # fixed-length bytes, as MATLAB writes them
    assert validate_record(path) == []
    record = read_record(path)
    assert record.kind == "flexible_riser"
    assert record.model.length == 10.0 and record.model.pretension == 700.0
    assert record.model.top_tension is None and record.model.mass is None
    (r1,) = record.runs
    assert r1.acceleration_il.dtype == np.float64 and r1.acceleration_il.shape == (100, 3)
    assert r1.acceleration_cf is None and r1.axial_tension is None


def _python_blocks(markdown: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", markdown, flags=re.DOTALL)


def test_docs_example_script_writes_a_valid_record(tmp_path, monkeypatch):
    blocks = [b for b in _python_blocks(DOCS.read_text()) if "h5py.File" in b]
    assert len(blocks) == 1
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], str(DOCS), "exec"), {})
    assert validate_record("cylinder.h5") == []
    record = read_record("cylinder.h5")
    assert record.model.dof == "cf"
    assert [r.name for r in record.runs] == ["u0.3", "u0.4"]
    assert record.runs[0].displacement_il is None


# --- validation -------------------------------------------------------------------------


def test_malformed_file_reports_every_problem(tmp_path):
    path = tmp_path / "bad.h5"
    write_record(path, flexible_record())
    with h5py.File(path, "r+") as f:
        del f["model"].attrs["bending_stiffness"]  # missing attribute
        run = f["runs/u0.4"]
        data = run["axial_tension"][()]
        data[7] = np.nan
        run["axial_tension"][...] = data  # NaN
        time = run["time"][()]
        time[50] = time[49]
        run["time"][...] = time  # non-monotonic time
        del run["acceleration_il"]
        run.create_dataset("acceleration_il", data=np.zeros((NT, 3)))  # wrong shape, no units
        run.create_dataset("displacment_cf", data=np.zeros(NT)).attrs["units"] = "m"  # typo
    expected = [
        "/model: missing attribute 'bending_stiffness'",
        "/runs/u0.4/time: time not strictly increasing at 1 place(s), first at index 50",
        "/runs/u0.4/axial_tension: contains 1 NaN value(s), first at index 7",
        f"/runs/u0.4/acceleration_il: expected shape (nt, n_sensors) = ({NT}, 4), got ({NT}, 3)",
        "/runs/u0.4/acceleration_il: missing 'units' attribute (expected 'm/s2')",
        "/runs/u0.4/displacment_cf: unknown dataset (did you mean 'displacement_cf'?)",
    ]
    problems = validate_record(path)
    for text in expected:
        assert any(p.startswith(text) for p in problems), (text, problems)
    assert len(problems) == len(expected), problems
    with pytest.raises(RecordError) as info:
        read_record(path)
    assert info.value.problems == tuple(problems)
    lines = str(info.value).splitlines()
    assert lines[1:] == problems and str(path) in lines[0]
    assert isinstance(info.value, ValueError)


def _set(obj, name, value):
    obj.attrs[name] = value


# Mutations of a valid rigid cf_il record, each with the one message it must produce.
RIGID_CASES = {
    "schema": (lambda f: _set(f, "schema", "other"), "/: attribute 'schema' is 'other'"),
    "schema missing": (lambda f: f.attrs.__delitem__("schema"), "/: missing attribute 'schema'"),
    "version": (lambda f: _set(f, "schema_version", 2), "/: unsupported schema_version 2"),
    "kind": (lambda f: _set(f, "kind", "rigid"), "/: attribute 'kind' is 'rigid'; expected"),
    "facility": (lambda f: f.attrs.__delitem__("facility"), "/: missing attribute 'facility'"),
    "dof": (lambda f: _set(f["model"], "dof", "cf_ll"), "/model: attribute 'dof' is 'cf_ll'"),
    "no dof": (lambda f: f["model"].attrs.__delitem__("dof"), "/model: missing attribute 'dof'"),
    "diameter": (
        lambda f: _set(f["model"], "diameter", -0.05),
        "/model: attribute 'diameter' must be > 0, got -0.05",
    ),
    "length": (
        lambda f: _set(f["model"], "length", 0.0),
        "/model: attribute 'length' must be > 0, got 0.0",
    ),
    "mass": (
        lambda f: f["model"].attrs.__delitem__("mass"),
        "/model: missing attribute 'mass' or 'mass_per_length'",
    ),
    "stiffness": (
        lambda f: _set(f["model"], "stiffness_il", 0.0),
        "/model: attribute 'stiffness_il' must be > 0",
    ),
    "stiffness missing": (
        lambda f: f["model"].attrs.__delitem__("stiffness_il"),
        "/model: missing attribute 'stiffness_il'",
    ),
    "damping": (
        lambda f: _set(f["model"], "damping_ratio_cf", -0.01),
        "/model: attribute 'damping_ratio_cf' must be >= 0, got -0.01",
    ),
    "inf attribute": (
        lambda f: _set(f["model"], "roughness_kd", np.inf),
        "/model: attribute 'roughness_kd' is inf",
    ),
    "string number": (
        lambda f: _set(f["model"], "mass", "4.2"),
        "/model: attribute 'mass' must be a number",
    ),
    "other kind": (
        lambda f: _set(f["model"], "top_tension", 100.0),
        "/model: attribute 'top_tension' is not part of a rigid_cylinder record",
    ),
    "unknown attr": (
        lambda f: _set(f["model"], "diamter", 0.05),
        "/model: unknown attribute 'diamter' (did you mean 'diameter'?)",
    ),
    "env": (
        lambda f: f["environment"].attrs.__delitem__("water_density"),
        "/environment: missing attribute 'water_density'",
    ),
    "no env": (lambda f: f.__delitem__("environment"), "/environment: missing group"),
    "no runs": (lambda f: [f["runs"].__delitem__(n) for n in list(f["runs"])], "/runs: no runs"),
    "no time": (lambda f: f["runs/u0.4"].__delitem__("time"), "/runs/u0.4/time: missing dataset"),
    "no speed": (
        lambda f: f["runs/u0.4"].attrs.__delitem__("tow_speed"),
        "/runs/u0.4: neither attribute 'tow_speed' nor dataset 'current_profile'",
    ),
    "units": (
        lambda f: _set(f["runs/u0.4/displacement_cf"], "units", "mm"),
        "/runs/u0.4/displacement_cf: units 'mm', expected 'm'",
    ),
    "shape": (
        lambda f: (
            f["runs/u0.4"].__delitem__("force_drag"),
            f["runs/u0.4"]
            .create_dataset("force_drag", data=np.zeros(NT - 1))
            .attrs.__setitem__("units", "N"),
        ),
        f"/runs/u0.4/force_drag: expected shape (nt,) = ({NT},), got ({NT - 1},)",
    ),
    "inf data": (
        lambda f: f["runs/u0.8/force_lift"].__setitem__(3, np.inf),
        "/runs/u0.8/force_lift: contains 1 inf value(s), first at index 3",
    ),
    "flexible dataset": (
        lambda f: (
            f["runs/u0.4"]
            .create_dataset("axial_tension", data=np.ones(NT))
            .attrs.__setitem__("units", "N")
        ),
        "/runs/u0.4/axial_tension: dataset not part of a rigid_cylinder record",
    ),
    "stray group": (lambda f: f.create_group("results"), "/results: unknown group"),
    "forced motion in cf_il": (
        lambda f: (
            f["runs/u0.4"]
            .create_dataset("forced_motion_cf", data=np.zeros(NT))
            .attrs.__setitem__("units", "m")
        ),
        "/runs/u0.4/forced_motion_cf: imposed motion in a record with dof",
    ),
}


@pytest.mark.parametrize("case", RIGID_CASES)
def test_each_problem_is_reported_alone(tmp_path, case):
    mutate, expected = RIGID_CASES[case]
    path = tmp_path / "r.h5"
    write_record(path, rigid_record())
    with h5py.File(path, "r+") as f:
        mutate(f)
    problems = validate_record(path)
    assert len(problems) == 1 and problems[0].startswith(expected), problems


FLEX_CASES = {
    "arc length": (
        lambda f: f["model/sensor_arc_length"].__setitem__(2, 10.5),
        "/model/sensor_arc_length: 1 arc length(s) outside [0, length] = [0, 10.0] m, "
        "first 10.5 at index 2",
    ),
    "no arc length": (
        lambda f: f["model"].__delitem__("sensor_arc_length"),
        "/model/sensor_arc_length: missing dataset",
    ),
    "no tension": (
        lambda f: [f["model"].attrs.__delitem__(n) for n in ("top_tension", "pretension")],
        "/model: missing attribute 'top_tension' or 'pretension'",
    ),
    "rigid attribute": (
        lambda f: _set(f["model"], "dof", "cf"),
        "/model: attribute 'dof' is not part of a flexible_riser record",
    ),
    "profile and speed": (
        lambda f: _set(f["runs/step"], "tow_speed", 0.5),
        "/runs/step: both attribute 'tow_speed' and dataset 'current_profile'",
    ),
    "profile units": (
        lambda f: _set(f["runs/step/current_profile"], "units", "m"),
        "/runs/step/current_profile: units 'm', expected 'm, m/s'",
    ),
    "profile depth": (
        lambda f: f["runs/step/current_profile"].__setitem__((2, 0), 4.0),
        "/runs/step/current_profile: depth not strictly increasing",
    ),
    "sensor shape": (
        lambda f: (
            f["runs/step"].__delitem__("acceleration_cf"),
            f["runs/step"]
            .create_dataset("acceleration_cf", data=np.ones(NT))
            .attrs.__setitem__("units", "m/s2"),
        ),
        f"/runs/step/acceleration_cf: expected shape (nt, n_sensors) = ({NT}, 4), got ({NT},)",
    ),
    "string data": (
        lambda f: (
            f["runs/step"].__delitem__("acceleration_cf"),
            f["runs/step"]
            .create_dataset("acceleration_cf", data="abc")
            .attrs.__setitem__("units", "m/s2"),
        ),
        "/runs/step/acceleration_cf: expected real numbers",
    ),
}


@pytest.mark.parametrize("case", FLEX_CASES)
def test_each_flexible_problem_is_reported_alone(tmp_path, case):
    mutate, expected = FLEX_CASES[case]
    path = tmp_path / "r.h5"
    write_record(path, flexible_record())
    with h5py.File(path, "r+") as f:
        mutate(f)
    problems = validate_record(path)
    if case == "string data":  # a string has no shape (nt, n_sensors) either
        problems = problems[:1]
    assert len(problems) == 1 and problems[0].startswith(expected), problems


def test_forced_cf_run_without_forced_motion(tmp_path):
    path = tmp_path / "r.h5"
    write_record(path, rigid_record("forced_cf"))
    with h5py.File(path, "r+") as f:
        del f["runs/u0.8/forced_motion_cf"]
    assert validate_record(path) == [
        "/runs/u0.8/forced_motion_cf: missing; dof 'forced_cf' runs need the imposed motion, m"
    ]


def test_not_an_hdf5_file(tmp_path):
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    assert validate_record(text) == [f"/: not an HDF5 file: {text}"]
    with pytest.raises(RecordError, match="not an HDF5 file"):
        read_record(text)
    assert validate_record(tmp_path / "missing.h5")[0].startswith("/: no such file")
    with pytest.raises(FileNotFoundError):
        read_record(tmp_path / "missing.h5")


# --- CSV --------------------------------------------------------------------------------


def _toml_value(value) -> str:
    if isinstance(value, str):
        return '"' + value + '"'
    if isinstance(value, np.ndarray):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value))


def write_csv_layout(folder: Path, record: Record) -> Path:
    """Write ``record`` in the documented CSV layout; repr() keeps floats exact."""
    (folder / "runs").mkdir(parents=True, exist_ok=True)
    lines = [
        f"{key} = {_toml_value(getattr(record, key))}"
        for key in ("kind", "facility", "description")
    ]
    lines.append("[model]")
    for key, value in record.model.__dict__.items():
        if value is not None:
            lines.append(f"{key} = {_toml_value(value)}")
    lines += [
        "[environment]",
        f"water_density = {record.water_density!r}",
        f"kinematic_viscosity = {record.kinematic_viscosity!r}",
    ]
    for run in record.runs:
        lines.append(f'[runs."{run.name}"]')
        lines.append(f'file = "runs/{run.name}.csv"')
        if run.tow_speed is not None:
            lines.append(f"tow_speed = {run.tow_speed!r}")
        else:
            lines.append(f"current_profile = {_toml_value(run.current_profile)}")
        columns = {"time": run.time}
        for name, data in run.measured.items():
            if data.ndim == 2:
                columns.update({f"{name}_{i}": data[:, i] for i in range(data.shape[1])})
            else:
                columns[name] = data
        names = list(columns)[::-1]  # any column order is allowed
        rows = [",".join(names)] + [
            ",".join(repr(float(columns[n][k])) for n in names) for k in range(len(run.time))
        ]
        (folder / "runs" / f"{run.name}.csv").write_text("# exported\n" + "\n".join(rows) + "\n")
    toml = folder / "campaign.toml"
    toml.write_text("\n".join(lines) + "\n")
    return toml


@pytest.mark.parametrize("make", [rigid_record, flexible_record])
def test_csv_round_trip(tmp_path, make):
    record = make()
    toml = write_csv_layout(tmp_path, record)
    assert record_from_csv(toml) == record
    out = tmp_path / "campaign.h5"
    assert convert_csv_to_record(toml, out) == record
    assert read_record(out) == record


def _csv_problems(toml: Path) -> tuple[str, ...]:
    with pytest.raises(RecordError) as info:
        record_from_csv(toml)
    return info.value.problems


def _edit_csv(path: Path, line: int, column: str, value: str) -> None:
    rows = [r.split(",") for r in path.read_text().splitlines()]
    header = rows[1]  # line 1 is the comment
    rows[line - 1][header.index(column)] = value
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")


def test_csv_errors_name_file_line_and_column(tmp_path):
    toml = write_csv_layout(tmp_path, flexible_record())
    csv = tmp_path / "runs" / "u0.4.csv"
    _edit_csv(csv, 5, "axial_tension", "n/a")
    _edit_csv(csv, 6, "acceleration_cf_1", "nan")
    _edit_csv(csv, 8, "time", "0.0")
    _edit_csv(csv, 9, "acceleration_il_3", " ")
    text = csv.read_text().splitlines()
    text[10] += ",1.0"  # line 11: one cell too many
    csv.write_text("\n".join(text) + "\n")
    step = tmp_path / "runs" / "step.csv"
    rows = step.read_text().splitlines()
    rows[1] = rows[1].replace("acceleration_cf_2", "accel_cf_2")
    step.write_text("\n".join(rows) + "\n")
    toml.write_text(toml.read_text().replace("diameter = 0.02", "diameter = -0.02"))
    problems = _csv_problems(toml)
    expected = [
        f"{csv}: line 5, column 'axial_tension': 'n/a' is not a number",
        f"{csv}: line 6, column 'acceleration_cf_1': 'nan' is not a finite number",
        f"{csv}: line 8, column 'time': 0.0 is not after the previous time",
        f"{csv}: line 9, column 'acceleration_il_3': empty cell",
        f"{csv}: line 11: ",
        f"{step}: line 2, column 'accel_cf_2': unknown column",
        f"{step}: line 2: missing column(s) acceleration_cf_2 (one per sensor, 4 sensors",
        f"{toml}: [model]: attribute 'diameter' must be > 0, got -0.02",
    ]
    for text in expected:
        assert any(p.startswith(text) for p in problems), (text, problems)
    assert len(problems) == len(expected), problems


def test_csv_structure_errors(tmp_path):
    toml = write_csv_layout(tmp_path, rigid_record("forced_cf"))
    (tmp_path / "runs" / "u0.8.csv").unlink()
    u04 = tmp_path / "runs" / "u0.4.csv"
    rows = u04.read_text().splitlines()
    header = rows[1].split(",")
    keep = [j for j, n in enumerate(header) if n not in ("time", "forced_motion_cf")]
    u04.write_text("\n".join(",".join(r.split(",")[j] for j in keep) for r in rows[1:]) + "\n")
    text = toml.read_text().replace("tow_speed = 1.2", "tow_sped = 1.2")
    toml.write_text(text + "[runs.extra]\ntow_speed = 0.1\n")
    problems = _csv_problems(toml)
    expected = [
        f"{tmp_path / 'runs' / 'u0.8.csv'}: no such file",
        f"{u04}: line 1: no 'time' column in the header",
        f"{u04}: column 'forced_motion_cf': missing; dof 'forced_cf' runs need",
        f"{toml}: [runs.extra]: key 'file' must name the run's CSV file",
        f"{toml}: [runs.\"u1.2\"]: unknown attribute 'tow_sped' (did you mean 'tow_speed'?)",
        f"{toml}: [runs.\"u1.2\"]: neither attribute 'tow_speed' nor dataset",
    ]
    for text in expected:
        assert any(p.startswith(text) for p in problems), (text, problems)
    assert len(problems) == len(expected), problems


def test_csv_invalid_toml(tmp_path):
    toml = tmp_path / "campaign.toml"
    toml.write_text('kind = "rigid_cylinder"\n[model\n')
    (problem,) = _csv_problems(toml)
    assert problem.startswith(f"{toml}: invalid TOML:") and "line 2" in problem
    with pytest.raises(FileNotFoundError):
        record_from_csv(tmp_path / "none.toml")


def test_csv_sensor_columns_must_match_sensor_count(tmp_path):
    toml = write_csv_layout(tmp_path, flexible_record())
    toml.write_text(
        toml.read_text().replace(
            "sensor_arc_length = [2.0, 4.0, 6.0, 8.0]", "sensor_arc_length = [2.0, 4.0, 6.0]"
        )
    )
    problems = _csv_problems(toml)
    for run in ("u0.4", "step"):
        csv = tmp_path / "runs" / f"{run}.csv"
        assert any(
            p.startswith(
                f"{csv}: line 2, column 'acceleration_cf_3': sensor index 3 out of range 0..2"
            )
            for p in problems
        ), problems
    assert all("out of range" in p for p in problems), problems


# --- per-run windows and noise levels ------------------------------------------------------


def test_run_window_and_noise_std_round_trip(tmp_path):
    record = flexible_record()
    run = dataclasses.replace(
        record.runs[0],
        window=(0.5, 1.5),
        noise_std={"acceleration_cf": [0.01, 0.02, 0.03, 0.04], "axial_tension": 1.5},
    )
    record = dataclasses.replace(record, runs=(run, *record.runs[1:]))
    path = tmp_path / "noise.h5"
    write_record(path, record)
    assert validate_record(path) == []
    back = read_record(path)
    assert back == record
    assert back.runs[0].window == (0.5, 1.5)
    assert back.runs[0].noise_std == {
        "acceleration_cf": (0.01, 0.02, 0.03, 0.04),
        "axial_tension": 1.5,
    }
    assert back.runs[1].window is None and back.runs[1].noise_std is None
    with h5py.File(path, "r") as f:
        name = record.runs[0].name
        assert f[f"runs/{name}"].attrs["window"].tolist() == [0.5, 1.5]
        assert f[f"runs/{name}/axial_tension"].attrs["noise_std"] == 1.5


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda f: f["runs/u0.4"].attrs.__setitem__("window", [2.0, 1.0]),
            "/runs/u0.4: attribute 'window' must be [t_start, t_end] in s with "
            "t_start < t_end, got [2.0, 1.0]",
        ),
        (
            lambda f: f["runs/u0.4"].attrs.__setitem__("window", 3.0),
            "/runs/u0.4: attribute 'window' must be [t_start, t_end]",
        ),
        (
            lambda f: f["runs/u0.4/force_lift"].attrs.__setitem__("noise_std", -0.1),
            "/runs/u0.4/force_lift: attribute 'noise_std' must be one number, finite and "
            ">= 0 (N), got -0.1",
        ),
        (
            lambda f: f["runs/u0.4/force_drag"].attrs.__setitem__("noise_std", [0.1, 0.2]),
            "/runs/u0.4/force_drag: attribute 'noise_std' must be one number",
        ),
    ],
)
def test_bad_window_or_noise_std_is_one_line(tmp_path, edit, message):
    path = tmp_path / "r.h5"
    write_record(path, rigid_record())
    with h5py.File(path, "a") as f:
        edit(f)
    problems = validate_record(path)
    assert len(problems) == 1 and problems[0].startswith(message), problems


def test_noise_std_of_an_unmeasured_channel_is_refused(tmp_path):
    record = rigid_record()
    run = dataclasses.replace(
        record.runs[0], displacement_il=None, noise_std={"displacement_il": 1}
    )
    with pytest.raises(RecordError, match="noise_std of 'displacement_il', which the run does not"):
        write_record(tmp_path / "x.h5", dataclasses.replace(record, runs=(run,)))


def test_record_attribute_rules_are_schemas_that_match_the_reference_table():
    """The attributes' rules are config-engine keys; docs/records.md gives each the same
    unit and the same bound (> 0 or >= 0)."""
    from vivjax._io.records import ENVIRONMENT_ATTRS, MODEL_ATTRS, RUN_ATTRS

    doc = (Path(__file__).resolve().parents[1] / "docs" / "records.md").read_text()
    groups = {"/model": MODEL_ATTRS, "/environment": ENVIRONMENT_ATTRS, "/runs/<name>": RUN_ATTRS}
    for group, keys in groups.items():
        for name, key in keys.items():
            (row,) = [r for r in doc.splitlines() if r.startswith(f"| `{group}` `{name}` |")]
            cells = [c.strip() for c in row.split("|")]
            assert cells[5] == key.unit, (name, cells[5], key.unit)
            if key.kind == "float":
                bound = ">" if key.exclusive_minimum else ">="
                assert f"{bound} 0" in cells[6], (name, cells[6])
