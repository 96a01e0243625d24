"""Per-run windows and the noise check of the residuals, on a forced cross-flow campaign
of 12 cycles at each of three periods (runs of 6 s, 12 s and 24 s).

The twin record is simulated through the calibration problem itself at the true CD, CM
(one vmapped kinematic compile), with Gaussian noise of a stated standard deviation; the
fits and the command line are slow tests.
"""

import dataclasses

import h5py
import numpy as np
import pytest

from vivjax.calibration import (
    CalibrationConfigError,
    ModelInfo,
    Record,
    Run,
    build_problem,
    estimate_noise_std,
    fit,
    noise_check,
    parse_calibration_config,
    read_record,
    simulated_observations,
    write_record,
)
from vivjax.calibration import _commands as commands
from vivjax.calibration._noise import NOISE_FACTOR, WARNING

D, L, MASS, AMPLITUDE = 0.1, 1.0, 10.0, 0.05
PERIODS = (0.5, 1.0, 2.0)
SPEEDS = (0.3, 0.5, 0.7)
CYCLES, DT, NOISE = 12, 0.04, 0.02
CD_TRUE, CM_TRUE = 1.1, 0.9
TRUTH = {"drag_normal": np.array([CD_TRUE]), "added_mass_normal": np.array([CM_TRUE])}

BODY = """
[calibration.parameters.drag_normal]
initial = 0.8
[calibration.parameters.added_mass_normal]
initial = 1.2
[calibration.data]
max_samples = 2000
warmup = 0.5
{data}
[calibration.loss]
terms = ["time_series"]
[calibration.optimizer]
method = "levenberg_marquardt"
iterations = 20
tolerance = 1e-10
[calibration.output]
write_plots = false
"""


def own_window(period):
    return (2.0 * period, CYCLES * period)


def campaign(runs) -> Record:
    model = ModelInfo(diameter=D, length=L, mass=MASS, dof="forced_cf")
    return Record("rigid_cylinder", "test", "", model, 1000.0, 1.0e-6, tuple(runs))


def config(tmp, path, data=""):
    text = f'[calibration]\nrecords = ["{path}"]\n' + BODY.format(data=data)
    return parse_calibration_config(text, tmp)


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """(folder, the twin record's path, the twin Record, per run the noise std)."""
    tmp = tmp_path_factory.mktemp("windows")
    runs = []
    for i, (u, period) in enumerate(zip(SPEEDS, PERIODS, strict=True)):
        t = np.arange(int(round(CYCLES * period / DT)) + 1) * DT
        zero = np.zeros_like(t)
        motion = AMPLITUDE * np.sin(2 * np.pi * t / period)
        runs.append(
            Run(f"r{i}", t, tow_speed=u, forced_motion_cf=motion, force_drag=zero, force_lift=zero)
        )
    plain = tmp / "plain.h5"
    write_record(plain, campaign(runs))
    ((names, _, mask, sim, _),) = simulated_observations(build_problem(config(tmp, plain)), TRUTH)
    rng = np.random.default_rng(5)
    twin_runs = []
    for run, s, m in zip(runs, sim, mask, strict=True):
        n = int(m.sum())
        assert n == run.time.size
        noisy, noise_std = {}, {}
        for name in ("force_drag", "force_lift"):
            x = s[["displacement_cf", "displacement_il", "force_drag", "force_lift"].index(name)]
            std = NOISE * float(np.sqrt(np.mean(x[:n] ** 2)))
            noisy[name] = x[:n] + std * rng.standard_normal(n)
            noise_std[name] = std
        period = PERIODS[int(run.name[1])]
        twin_runs.append(
            dataclasses.replace(run, window=own_window(period), noise_std=noise_std, **noisy)
        )
    twin = campaign(twin_runs)
    path = tmp / "twin.h5"
    write_record(path, twin)
    return tmp, path, read_record(path)


def test_each_run_is_fitted_on_its_own_window_after_its_own_warm_up(records):
    tmp, path, twin = records
    problem = build_problem(config(tmp, path))
    data = problem.batches[0].data
    mask, ts, t0 = (np.asarray(a) for a in (data.mask, data.ts, data.t0))
    total = 0
    for i, run in enumerate(twin.runs):
        lo, hi = own_window(PERIODS[i])
        inside = (run.time >= lo - 1e-9) & (run.time <= hi + 1e-9)
        assert run.window == (lo, hi)
        assert mask[i].sum() == inside.sum()  # the samples of its own window, no fewer
        np.testing.assert_array_equal(ts[i][mask[i] > 0], run.time[inside])
        assert t0[i] == pytest.approx(lo - 0.5, abs=1e-12)  # warm-up before its window
        total += 2 * int(inside.sum())  # two measured channels
    assert problem.n_residuals == total
    # the longest run is not cut to the span the runs share
    assert ts[2][mask[2] > 0][-1] == pytest.approx(CYCLES * PERIODS[2])


def test_config_run_window_overrides_the_record_and_names_its_source(records):
    tmp, path, twin = records
    problem = build_problem(config(tmp, path, "[calibration.data.run_windows]\nr0 = [1.0, 3.0]"))
    mask = np.asarray(problem.batches[0].data.mask)
    t = twin.runs[0].time
    assert mask[0].sum() == np.sum((t >= 1.0 - 1e-9) & (t <= 3.0 + 1e-9))
    assert mask[1].sum() == np.sum(twin.runs[1].time >= 2.0 - 1e-9)  # record's own
    # a global window is overridden by the record's run windows
    problem = build_problem(config(tmp, path, "window = [0.0, 2.0]"))
    assert np.asarray(problem.batches[0].data.mask)[2].sum() == twin.runs[2].time.size - 100
    with pytest.raises(CalibrationConfigError) as info:
        build_problem(config(tmp, path, "[calibration.data.run_windows]\nr1 = [30.0, 31.0]"))
    assert "widen calibration.data.run_windows.r1" in str(info.value)
    with pytest.raises(CalibrationConfigError) as info:
        build_problem(config(tmp, path, "[calibration.data.run_windows]\nr9 = [1.0, 2.0]"))
    assert "calibration.data.run_windows.r9: no run 'r9' in any record" in str(info.value)
    with pytest.raises(CalibrationConfigError) as info:
        config(tmp, path, "[calibration.data.run_windows]\nr0 = [3.0, 1.0]")
    assert len(str(info.value).splitlines()) == 1
    assert "calibration.data.run_windows.r0 = [3.0, 1.0]: expected [t_start, t_end]" in str(
        info.value
    )


def test_noise_level_estimated_from_the_spectrum():
    """White noise under a slow two-tone signal: the median of the upper half of the
    periodogram gives its standard deviation (1000 ordinates: a few per cent)."""
    rng = np.random.default_rng(0)
    t = np.arange(4000) * 0.01
    signal = np.sin(2 * np.pi * 1.3 * t) + 0.3 * np.sin(2 * np.pi * 4.1 * t + 1.0)
    for sigma in (0.01, 0.1):
        x = signal + sigma * rng.standard_normal(t.size)
        assert float(estimate_noise_std(x)) == pytest.approx(sigma, rel=0.06)
    two = np.stack(
        [signal + 0.02 * rng.standard_normal(t.size), 0.05 * rng.standard_normal(t.size)]
    )
    np.testing.assert_allclose(estimate_noise_std(two.T), [0.02, 0.05], rtol=0.06)


def with_extra_lift(record: Record) -> Record:
    """The record with a third harmonic of the forcing added to the lift (30 % of its RMS),
    which a Morison model of a cylinder in a steady tow does not produce."""
    runs = []
    for run, period in zip(record.runs, PERIODS, strict=True):
        rms = np.sqrt(np.mean(run.force_lift**2))
        extra = 0.3 * rms * np.sin(2 * np.pi * 3 * run.time / period + 0.4)
        runs.append(dataclasses.replace(run, force_lift=run.force_lift + extra))
    return dataclasses.replace(record, runs=tuple(runs))


def test_residuals_at_the_truth_are_noise_and_an_unmodelled_component_is_not(records):
    tmp, path, twin = records
    check = noise_check(build_problem(config(tmp, path)), TRUTH)
    # sum r^2 over 2 x 880 residuals is one noise draw: rho = 1 +- 1 / sqrt(2 n) ~ 1.7 %
    assert check.explained and check.ratio == pytest.approx(1.0, abs=0.1)
    assert set(check.noise_sources[(str(path), "r0")].values()) == {"record"}
    bare = tmp / "bare.h5"  # no noise_std: the level is estimated from the record
    write_record(
        bare,
        dataclasses.replace(
            twin, runs=tuple(dataclasses.replace(r, noise_std=None) for r in twin.runs)
        ),
    )
    check = noise_check(build_problem(config(tmp, bare)), TRUTH)
    assert set(check.noise_sources[(str(bare), "r2")].values()) == {"estimated"}
    assert check.explained and check.ratio == pytest.approx(1.0, abs=0.15)
    other = tmp / "other.h5"
    write_record(other, with_extra_lift(twin))
    check = noise_check(build_problem(config(tmp, other)), TRUTH)
    assert not check.explained and check.ratio > 3 * NOISE_FACTOR
    assert WARNING in check.message


@pytest.mark.slow
def test_fit_on_own_windows_recovers_the_truth_and_the_command_line_flags_a_misfit(records, capsys):
    tmp, path, twin = records
    result = fit(build_problem(config(tmp, path)), progress=False)
    assert float(result.values["drag_normal"][0]) == pytest.approx(CD_TRUE, rel=0.01)
    assert float(result.values["added_mass_normal"][0]) == pytest.approx(CM_TRUE, rel=0.01)
    for name, record in (("twin", None), ("other", with_extra_lift(twin))):
        source = path
        if record is not None:
            source = tmp / "misfit.h5"
            write_record(source, record)
        cfg_path = tmp / f"{name}.toml"
        cfg_path.write_text(f'[calibration]\nrecords = ["{source}"]\n' + BODY.format(data=""))
        out = tmp / f"{name}_fit.h5"
        assert commands.calibrate_main(cfg_path, out, progress=False) == 0
        err = capsys.readouterr().err
        with h5py.File(out, "r") as f:
            attrs = dict(f["fit"].attrs)
        if record is None:
            assert WARNING not in err
            assert attrs["model_explains_data"] == 1 and attrs["noise_warning"] == ""
            assert attrs["residual_noise_ratio"] < NOISE_FACTOR
        else:
            assert f"vivjax: warning: {WARNING}" in err
            assert attrs["model_explains_data"] == 0 and attrs["noise_warning"] == WARNING
            assert attrs["residual_noise_ratio"] > NOISE_FACTOR
        assert attrs["noise_factor"] == NOISE_FACTOR
