"""``vivjax record import``: a tank CSV made here from closed forms (a carriage speed
ramp-plateau-ramp, a sinusoid with a known offset, linear drift, a high-frequency tone,
white noise and a calibration factor) through the steps, each checked against its closed
form; bad metadata is one line each; the inputs are never overwritten."""

import hashlib
import importlib.util
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from vivjax._io.record_import import IMPORT_SCHEMA, import_record
from vivjax._io.records import read_record, validate_record
from vivjax._io.schema import ConfigError, schema_markdown
from vivjax.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "calibration" / "record_import"

FS = 200.0  # Hz
T_START, T_RAMP, T_PLATEAU, T_REST = 4.0, 2.1, 20.0, 4.0  # s: rest, ramp, plateau, ramp, rest
SPEED = 0.8  # m/s
OFFSET, DRIFT = 3.0, 0.05  # N, N/s
AMP, FREQ = 2.0, 1.0  # N, Hz: the "VIV" sinusoid, its amplitude proportional to the speed
TONE, TONE_FREQ = 0.5, 8.0  # N, Hz: the high-frequency tone
SIGMA = 0.01  # N: white noise
SCALE, CAL_OFFSET = 0.02, -0.004  # kN per raw unit, kN: value = scale * raw + offset
CUTOFF, ORDER = 5.0, 4
REL_TOL = 0.02
T_END = T_START + 2 * T_RAMP + T_PLATEAU + T_REST


def tank_signals(seed=7):
    t = np.arange(int(round(T_END * FS)) + 1) / FS
    up = np.clip((t - T_START) / T_RAMP, 0.0, 1.0)
    down = np.clip((t - T_START - T_RAMP - T_PLATEAU) / T_RAMP, 0.0, 1.0)
    u = SPEED * (up - down)
    force = (
        OFFSET
        + DRIFT * t
        + AMP * (u / SPEED) * np.sin(2 * np.pi * FREQ * t)
        + TONE * np.sin(2 * np.pi * TONE_FREQ * t)
        + SIGMA * np.random.default_rng(seed).standard_normal(t.size)
    )
    raw = (force / 1000.0 - CAL_OFFSET) / SCALE  # what the load cell's column holds
    return t, u, raw


def write_tank(folder: Path, processing: str = "", channel_extra: str = "", model_extra=""):
    t, u, raw = tank_signals()
    rows = ["# exported by the tank's acquisition", "time,carriage,Fy,spare"]
    rows += [f"{a:.4f},{b * 1000:.10g},{c:.12g},1" for a, b, c in zip(t, u, raw, strict=True)]
    csv = folder / "run1.csv"
    csv.write_text("\n".join(rows) + "\n")
    meta = folder / "import.toml"
    meta.write_text(
        f"""kind = "rigid_cylinder"
[model]
diameter = 0.1
length = 1.0
mass = 5.0
dof = "fixed"
{model_extra}
[environment]
water_density = 1000.0
kinematic_viscosity = 1.0e-6
[processing.steady]
relative_tolerance = {REL_TOL}
min_duration = 10.0
{processing}
[[channels]]
name = "lift"
column = "Fy"
kind = "force"
direction = "cf"
units = "kN"
scale = {SCALE}
offset = {CAL_OFFSET}
{channel_extra}
[[runs]]
name = "u0.8"
file = "run1.csv"
speed_column = "carriage"
speed_units = "mm/s"
"""
    )
    return meta, csv


def imported(tmp_path, processing="", **kw):
    meta, csv = write_tank(tmp_path, processing, **kw)
    out = tmp_path / "tank.h5"
    import_record(meta, out)
    assert validate_record(out) == []
    with h5py.File(out) as f:
        run = f["runs/u0.8"]
        attrs = dict(run.attrs)
        ds = run["force_lift"]
        return run["time"][()], ds[()], attrs, dict(ds.attrs)


def butterworth_zero_phase_gain(f, fc=CUTOFF, order=ORDER, fs=FS):
    """|H|^2 of the digital Butterworth (bilinear transform, cut-off pre-warped): a
    forward-backward pass squares the magnitude."""
    return 1.0 / (1.0 + (np.tan(np.pi * f / fs) / np.tan(np.pi * fc / fs)) ** (2 * order))


def amplitudes(t, x, freqs):
    """Least-squares amplitudes of sinusoids at ``freqs`` (with a line) in ``x(t)``."""
    cols = [np.ones_like(t), t - t.mean()]
    for f in freqs:
        cols += [np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)]
    coef = np.linalg.lstsq(np.stack(cols, axis=1), x, rcond=None)[0]
    return [math.hypot(coef[2 + 2 * k], coef[3 + 2 * k]) for k in range(len(freqs))]


def test_steady_interval_within_one_sample_and_tow_speed(tmp_path):
    _, _, attrs, _ = imported(tmp_path, "trim_start = 0.5\ntrim_end = 0.5")
    # the linear ramps enter and leave the band |u - U| <= REL_TOL U at these times
    enter = T_START + (1 - REL_TOL) * T_RAMP
    leave = T_START + T_RAMP + T_PLATEAU + REL_TOL * T_RAMP
    truth = (math.ceil(enter * FS - 1e-9) / FS, math.floor(leave * FS + 1e-9) / FS)
    found = attrs["provenance_steady_interval"]
    assert abs(found[0] - truth[0]) <= 1 / FS + 1e-12, (found, truth)
    assert abs(found[1] - truth[1]) <= 1 / FS + 1e-12, (found, truth)
    assert attrs["provenance_steady_band"] == pytest.approx(REL_TOL * SPEED, rel=1e-12)
    np.testing.assert_allclose(attrs["window"], [found[0] + 0.5, found[1] - 0.5], rtol=1e-14)
    # the trimmed window lies on the plateau: the tow speed is U
    assert attrs["tow_speed"] == pytest.approx(SPEED, rel=1e-9)


def test_offset_and_drift_removed_to_the_noise(tmp_path):
    t, x, attrs, ds = imported(tmp_path, "[processing.drift]\nmethod = 'linear'")
    assert ds["provenance_zero"] == "pre_run" and ds["provenance_drift"] == "linear"
    pre, post = attrs["provenance_pre_run_interval"], attrs["provenance_post_run_interval"]
    n_pre = np.count_nonzero((t >= pre[0]) & (t <= pre[1]))
    n_post = np.count_nonzero((t >= post[0]) & (t <= post[1]))
    # the error of a rest mean: white noise (5 standard errors) and the tone's mean over
    # the interval, at most TONE / (pi f T)
    tol_pre = 5 * SIGMA / math.sqrt(n_pre) + TONE / (math.pi * TONE_FREQ * (pre[1] - pre[0]))
    tol_post = 5 * SIGMA / math.sqrt(n_post) + TONE / (math.pi * TONE_FREQ * (post[1] - post[0]))
    t_ref = ds["provenance_drift_reference_time"]
    removed_at_ref = ds["provenance_zero_removed"]
    assert abs(removed_at_ref - (OFFSET + DRIFT * t_ref)) <= tol_pre
    t_post = 0.5 * (post[0] + post[1])
    assert abs(ds["provenance_drift_removed"] - DRIFT) <= (tol_pre + tol_post) / (t_post - t_ref)
    # the calibration factor and the unit: kN -> N
    assert ds["provenance_scale"] == SCALE and ds["provenance_to_si"] == 1000.0
    # what is left at rest has no offset or drift beyond those bounds
    rest = (t >= pre[0]) & (t <= pre[1])
    assert abs(np.mean(x[rest])) <= tol_pre


def test_lowpass_passes_the_sinusoid_and_attenuates_the_tone(tmp_path):
    text = f"[processing.lowpass]\ncutoff = {CUTOFF}\norder = {ORDER}"
    t, x, attrs, _ = imported(tmp_path, text)
    assert attrs["provenance_lowpass_cutoff"] == CUTOFF
    assert attrs["provenance_lowpass_order"] == ORDER
    inside = (t >= T_START + T_RAMP + 1.0) & (t <= T_START + T_RAMP + T_PLATEAU - 1.0)
    a, tone = amplitudes(t[inside], x[inside], (FREQ, TONE_FREQ))
    assert abs(a / AMP - 1) < 0.01
    assert (
        abs(a / AMP - butterworth_zero_phase_gain(FREQ))
        < 5 * SIGMA * math.sqrt(2 / inside.sum()) / AMP
    )
    expected = TONE * butterworth_zero_phase_gain(TONE_FREQ)
    assert expected < 0.03 * TONE  # the tone is well into the stop band
    # the white noise at the tone's frequency passes the same gain: 5 standard errors
    tol = 5 * SIGMA * butterworth_zero_phase_gain(TONE_FREQ) * math.sqrt(2 / inside.sum())
    assert abs(tone - expected) <= tol, (tone, expected, tol)


@pytest.mark.parametrize(
    ("rate", "method", "ratio"), [(50.0, "polyphase", [1, 4]), (30.0, "linear", None)]
)
def test_resampled_rate_exact(tmp_path, rate, method, ratio):
    text = f"[processing.lowpass]\ncutoff = {CUTOFF}\n[processing.resample]\nrate = {rate}\n"
    text += f"method = '{method}'"
    t, x, attrs, _ = imported(tmp_path, text)
    k = np.arange(t.size)
    np.testing.assert_array_equal(t, t[0] + k / rate)
    np.testing.assert_allclose(np.diff(t), 1 / rate, rtol=1e-12, atol=0)
    assert t[0] == 0.0 and t[-1] <= T_END and T_END - t[-1] < 1 / rate
    assert attrs["provenance_resample_rate"] == rate
    assert attrs["provenance_sample_rate"] == FS
    if ratio is not None:
        assert list(attrs["provenance_resample_ratio"]) == ratio
    inside = (t >= T_START + T_RAMP + 1.0) & (t <= T_START + T_RAMP + T_PLATEAU - 1.0)
    (a,) = amplitudes(t[inside], x[inside], (FREQ,))
    assert abs(a / AMP - 1) < 0.01


def test_provenance_attributes_present_and_noise_std(tmp_path):
    text = f"[processing.lowpass]\ncutoff = {CUTOFF}\n[processing.resample]\nrate = 50.0"
    t, x, attrs, ds = imported(tmp_path, text)
    assert list(attrs["provenance_steps"]) == [
        "calibration",
        "steady_interval",
        "zero",
        "lowpass",
        "resample",
        "noise_std",
    ]
    for name in (
        "provenance_source",
        "provenance_source_sha256",
        "provenance_sample_rate",
        "provenance_steady_interval",
        "provenance_steady_plateau",
        "provenance_steady_band",
        "provenance_pre_run_interval",
        "provenance_lowpass_filter",
        "provenance_resample_method",
        "window",
        "tow_speed",
    ):
        assert name in attrs, name
    for name in (
        "provenance_columns",
        "provenance_units",
        "provenance_scale",
        "provenance_offset",
        "provenance_zero_removed",
        "noise_std",
        "units",
    ):
        assert name in ds, name
    assert ds["provenance_columns"] == "Fy" and ds["provenance_units"] == "kN"
    # noise_std: the tone and the white noise through the filter's gain, at rest; 2 %
    # bounds the std of a sinusoid over a part cycle (1 / (4 pi f T) = 0.5 %) and the
    # sampling error of the white part (7 % of the variance, 1 / sqrt(100 samples))
    f = np.linspace(0.0, FS / 2, 200001)
    white = SIGMA**2 * (2 / FS) * np.trapezoid(butterworth_zero_phase_gain(f) ** 2, f)
    tone = 0.5 * (TONE * butterworth_zero_phase_gain(TONE_FREQ)) ** 2
    assert ds["noise_std"] == pytest.approx(math.sqrt(white + tone), rel=0.02)
    record = read_record(tmp_path / "tank.h5")
    assert record.runs[0].window == tuple(attrs["window"])


@pytest.mark.parametrize(
    ("edit", "expect"),
    [
        ({"model_extra": "lenght = 1.0"}, "model.lenght: unknown key (did you mean 'length'?)"),
        ({"channel_extra": "colour = 'red'"}, "channels.0.colour: unknown key"),
        (
            {"replace": ('column = "Fy"', 'column = "Fz"')},
            "channels.0.column = 'Fz': no such column in",
        ),
        (
            {"processing": "[processing.lowpass]\ncutoff = 150.0"},
            "processing.lowpass.cutoff = 150.0: must be < 100 Hz, half the sample rate",
        ),
        (
            {"replace": ('units = "kN"', 'units = "kn"')},
            "channels.0.units = 'kn': allowed for kind 'force': 'N', 'kN' (did you mean 'kN'?)",
        ),
        (
            {"replace": ('direction = "cf"', 'direction = "axial"')},
            "channels.0: kind 'force' with direction 'axial' is not a channel of a "
            "rigid_cylinder record",
        ),
        (
            {"replace": ("min_duration = 10.0", "min_duration = 30.0")},
            "no steady interval of processing.steady.min_duration = 30 s",
        ),
        (
            {"replace": ("min_duration = 10.0", "[processing.zero]\nmin_rest_duration = 5.0")},
            "no pre-run rest interval of at least processing.zero.min_rest_duration = 5 s",
        ),
        (
            {"channel_extra": "zero = 'none'\ndrift = 'linear'"},
            "channels.0: drift 'linear' needs zero 'pre_run' or 'steady'",
        ),
    ],
)
def test_bad_metadata_is_one_line(tmp_path, capsys, edit, expect):
    edit = dict(edit)
    replace = edit.pop("replace", None)
    meta, _ = write_tank(tmp_path, **edit)
    if replace:
        meta.write_text(meta.read_text().replace(*replace))
    out = tmp_path / "out.h5"
    assert main(["record", "import", str(meta), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("vivjax: ") and expect in err[0], err
    assert not out.exists()
    with pytest.raises(ConfigError):
        import_record(meta, out)


def test_the_input_csv_is_never_overwritten(tmp_path, capsys):
    meta, csv = write_tank(tmp_path)
    before = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (meta, csv)}
    for target in (csv, meta):
        assert main(["record", "import", str(meta), "-o", str(target)]) == 2
        err = capsys.readouterr().err
        assert "is an input of this command" in err, err
    out = tmp_path / "tank.h5"
    assert main(["record", "import", str(meta), "-o", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (meta, csv)} == before
    assert main(["record", "check", str(out)]) == 0


def test_flexible_riser_channels_by_position(tmp_path):
    t, u, raw = tank_signals()
    g = raw * SCALE * 1000 / 9.80665 / 1000  # any signal, in g
    rows = ["t,U,a1,a2,a2x,sg,T"]
    rows += [
        f"{a:.4f},{b:.10g},{c:.10g},{-c:.10g},{0.5 * c:.10g},{10 * c:.10g},{500 + c:.10g}"
        for a, b, c in zip(t, u, g, strict=True)
    ]
    (tmp_path / "r.csv").write_text("\n".join(rows) + "\n")
    meta = tmp_path / "flex.toml"
    meta.write_text(
        """kind = "flexible_riser"
[model]
diameter = 0.02
length = 10.0
mass_per_length = 0.6
bending_stiffness = 30.0
axial_stiffness = 6.0e5
top_tension = 500.0
[environment]
water_density = 1000.0
kinematic_viscosity = 1.0e-6
[processing.steady]
min_duration = 10.0
[[channels]]
name = "a_6"
column = "a2"
kind = "acceleration"
direction = "cf"
position = 6.0
units = "g"
[[channels]]
name = "a_3"
column = "a1"
kind = "acceleration"
direction = "cf"
position = 3.0
units = "g"
[[channels]]
name = "a_6x"
column = "a2x"
kind = "acceleration"
direction = "il"
position = 6.0
units = "g"
[[channels]]
name = "gauge"
column = "sg"
kind = "strain"
position = 5.0
angle_deg = 90.0
units = "ustrain"
[[channels]]
name = "tension"
column = "T"
kind = "tension"
units = "N"
zero = "none"
[[runs]]
name = "r"
file = "r.csv"
time_column = "t"
speed_column = "U"
"""
    )
    out = tmp_path / "flex.h5"
    record = import_record(meta, out)
    assert validate_record(out) == []
    np.testing.assert_array_equal(record.model.sensor_arc_length, [3.0, 6.0])
    np.testing.assert_allclose(record.model.gauge_angle, [np.pi / 2])
    run = record.runs[0]
    a = run.acceleration_cf
    np.testing.assert_allclose(a[:, 1], -a[:, 0], atol=1e-12)  # a2 = -a1, sorted by position
    assert np.isnan(run.acceleration_il[:, 0]).all()  # no in-line sensor at 3 m
    np.testing.assert_allclose(run.acceleration_il[:, 1], 0.5 * a[:, 0], atol=1e-12)
    np.testing.assert_allclose(run.strain[:, 0], 10 * a[:, 0] / 9.80665 * 1e-6, rtol=1e-9)
    assert run.axial_tension.mean() == pytest.approx(500.0, abs=1.0)  # zero = "none"
    assert "acceleration_il" not in run.noise_std and "acceleration_cf" in run.noise_std
    with h5py.File(out) as f:
        cols = f["runs/r/acceleration_il"].attrs["provenance_columns"]
        assert [c.decode() if isinstance(c, bytes) else c for c in cols] == ["", "a2x"]


def test_import_schema_in_the_docs():
    text = (ROOT / "docs" / "records.md").read_text()
    assert schema_markdown(IMPORT_SCHEMA) in text


def _example_module():
    spec = importlib.util.spec_from_file_location("make_tank", EXAMPLE / "make_tank_files.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_files_are_the_scripts_and_import(tmp_path, capsys):
    _example_module().main(tmp_path)
    for path in sorted((EXAMPLE / "tank").glob("*.csv")):
        assert (tmp_path / path.name).read_bytes() == path.read_bytes(), path.name
    out = tmp_path / "tank.h5"
    assert main(["record", "import", str(EXAMPLE / "import.toml"), "-o", str(out)]) == 0
    assert validate_record(out) == []
    record = read_record(out)
    speeds = [run.tow_speed for run in record.runs]
    np.testing.assert_allclose(speeds, [0.30, 0.50, 0.70], rtol=2e-3)


@pytest.mark.slow
def test_example_calibrates_its_drag_coefficient(tmp_path, capsys):
    """The imported example through ``vivjax calibrate``: CD = 1.2 (the synthetic truth)
    to 1 %, about three standard errors of the zero estimated from the rest intervals at
    the slowest tow (white noise 0.2 N over 3.2 s at 100 Hz on a drag of 8 N)."""
    from vivjax.calibration._commands import calibrate_main

    assert (
        main(["record", "import", str(EXAMPLE / "import.toml"), "-o", str(tmp_path / "tank.h5")])
        == 0
    )
    config = tmp_path / "calibrate_import.toml"
    config.write_text((EXAMPLE / "calibrate_import.toml").read_text())
    out = tmp_path / "fitted_cd.h5"
    assert calibrate_main(config, out, progress=False) == 0
    with h5py.File(out) as f:
        cd = float(np.asarray(f["drag_normal/values"]).reshape(-1)[0])
    assert cd == pytest.approx(1.2, rel=0.01)


def test_provenance_attributes_pass_the_validator_and_typos_do_not(tmp_path):
    """``provenance_*`` attributes are kept on the root and on runs; another unknown
    attribute is still a problem."""
    meta, _ = write_tank(tmp_path)
    out = tmp_path / "tank.h5"
    import_record(meta, out)
    with h5py.File(out, "a") as f:
        f["runs/u0.8"].attrs["provenance_note"] = "kept"
        f["runs/u0.8"].attrs["provenence_note"] = "a typo"
    assert validate_record(out) == ["/runs/u0.8: unknown attribute 'provenence_note'"]


def test_record_verbs_parse_without_jax():
    from vivjax.cli import _parser

    args = _parser().parse_args(["record", "import", "m.toml", "-o", "r.h5"])
    assert (args.verb, args.record_verb, args.metadata, args.output) == (
        "record",
        "import",
        "m.toml",
        "r.h5",
    )
    args = _parser().parse_args(["record", "check", "r.h5"])
    assert (args.record_verb, args.record) == ("check", "r.h5")
