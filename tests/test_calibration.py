"""Calibration: losses, gradients, twin experiments, batching, resume, bad records.

Models are one-segment rigid cylinders with short runs; each problem is built and
compiled once per module (fixtures), and the fits reuse the compiled step.
"""

import ast
import dataclasses
import graphlib
import subprocess
import sys
from pathlib import Path

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.config import dict_to_toml
from vivjax._io.schema import ConfigError
from vivjax._io.tables import load_table
from vivjax._physics.builtin_tables import builtin_table
from vivjax._physics.coefficients import CoefficientTable
from vivjax._solvers.simulate import default_max_steps
from vivjax.calibration import (
    CalibrationConfigError,
    build_problem,
    fit,
    gauss_newton_covariance,
    loss_and_grad,
    parse_calibration_config,
    run_residuals,
    synthesize_record,
    total_loss,
    write_record,
)
from vivjax.calibration import _commands as commands
from vivjax.calibration._noise import WARNING as NOISE_WARNING
from vivjax.calibration._output import plots_folder

RHO, NU, D, L = 1000.0, 1.0e-6, 0.325, 6.3
GRAD_RTOL_KINEMATIC = 1e-6  # closed-form states: FD error only
GRAD_RTOL_SOLVER = 2e-3  # adaptive solve at rtol 1e-10: FD through step-size changes
FD_STEP = 1e-5


def synth_table(dof, hydro, runs, *, channels=None, seed=0, noise=0.02, duration=3.0, dt=0.02):
    table = {
        "seed": seed,
        "noise": noise,
        "duration": duration,
        "sample_interval": dt,
        "model": {"diameter": D, "length": L, "mass": 520.0, "dof": dof},
        "environment": {"water_density": RHO, "kinematic_viscosity": NU},
        "hydrodynamics": hydro,
        "runs": runs,
    }
    if dof == "cf":
        table["model"] |= {"stiffness_cf": 4000.0, "damping_ratio_cf": 0.01}
    if channels:
        table["channels"] = channels
    return table


def config_text(record, body):
    return f'[calibration]\nrecords = ["{record}"]\n' + body


def problem_from(tmp, name, synth, body):
    path = tmp / f"{name}.h5"
    write_record(path, synthesize_record(synth))
    cfg = parse_calibration_config(config_text(path, body), tmp)
    return build_problem(cfg)


def fd_check(problem, theta, rtol):
    lg = loss_and_grad(problem)
    value, grad = lg(theta)
    for i in range(theta.size):
        e = np.zeros_like(theta)
        e[i] = FD_STEP
        fd = (float(lg(theta + e)[0]) - float(lg(theta - e)[0])) / (2 * FD_STEP)
        assert grad[i] == pytest.approx(fd, rel=rtol, abs=1e-9 * abs(float(value))), i
    return value, grad


# --- forced cross-flow oscillation: CD and CM -------------------------------------------

FORCED_BODY = """
[calibration.parameters.drag_normal]
initial = 0.77
[calibration.parameters.added_mass_normal]
initial = 1.17
[calibration.loss]
terms = ["time_series"]
[calibration.optimizer]
method = "adam"
learning_rate = 0.05
iterations = 150
checkpoint_every = 5
"""
CD_TRUE, CM_TRUE = 1.1, 0.9


@pytest.fixture(scope="session")  # shared with a slow test, which runs last
def forced(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("forced")
    runs = [
        {"name": "u0.8", "tow_speed": 0.8, "amplitude": 0.15, "period": 1.5},
        {"name": "u1.6", "tow_speed": 1.6, "amplitude": 0.10, "period": 1.0},
        {"name": "u2.4", "tow_speed": 2.4, "amplitude": 0.10, "period": 0.8},
    ]
    synth = synth_table(
        "forced_cf", {"drag_normal": CD_TRUE, "added_mass_normal": CM_TRUE}, runs, seed=4
    )
    return tmp, problem_from(tmp, "forced", synth, FORCED_BODY)


@pytest.mark.slow
def test_forced_twin_recovers_cd_cm(forced):
    _, problem = forced
    result = fit(problem, progress=False)
    cd = float(result.values["drag_normal"][0])
    cm = float(result.values["added_mass_normal"][0])
    assert cd == pytest.approx(CD_TRUE, rel=0.02)
    assert cm == pytest.approx(CM_TRUE, rel=0.02)
    assert result.loss_history[0] / result.loss_history[-1] >= 100.0
    cov, s2 = gauss_newton_covariance(problem, result.values)
    sd_cd = np.sqrt(cov["drag_normal"][0, 0])
    assert 0 < sd_cd < 0.02 * CD_TRUE
    assert abs(cd - CD_TRUE) < 5 * sd_cd + 1e-3  # the estimate is consistent with its error


def test_time_series_gradient_matches_finite_differences(forced):
    _, problem = forced
    theta = problem.parameters.initial_theta()
    fd_check(problem, theta, GRAD_RTOL_KINEMATIC)


def test_batched_loss_is_sum_of_run_losses(forced):
    _, problem = forced
    theta = problem.parameters.initial_theta()
    total = float(loss_and_grad(problem)(theta)[0])
    hydro = problem.parameters.hydrodynamics(
        problem.base_hydrodynamics, problem.parameters.values(jnp.asarray(theta))
    )
    batch = problem.batches[0]
    one = jax.jit(lambda m, d: jnp.sum(run_residuals(m, d, batch.settings) ** 2))
    parts = []
    for i in range(len(problem.run_names[0])):
        model = jax.tree.map(lambda x, i=i: x[i], batch.models)
        data = jax.tree.map(lambda x, i=i: x[i], batch.data)
        model = dataclasses.replace(model, hydrodynamics=hydro)
        parts.append(float(one(model, data)))
    assert total == pytest.approx(sum(parts), rel=1e-12)


@pytest.mark.slow
def test_kinematic_shortcut_equals_solver(forced):
    tmp, problem = forced
    cfg = dataclasses.replace(problem.config, kinematic="never", rtol=1e-10, atol=1e-12)
    solved = build_problem(cfg)
    assert not solved.batches[0].settings.kinematic
    theta = jnp.asarray(problem.parameters.initial_theta())
    loss = eqx.filter_jit(total_loss)
    a = float(loss(theta, (problem.base_hydrodynamics, problem.batches), problem.parameters, 0.0))
    b = float(loss(theta, (solved.base_hydrodynamics, solved.batches), solved.parameters, 0.0))
    assert a == pytest.approx(b, rel=1e-8)


def test_resumed_fit_equals_uninterrupted(forced, tmp_path):
    _, problem = forced
    whole = fit(problem, iterations=20, progress=False)
    ckpt = tmp_path / "fit.checkpoint.h5"
    first = fit(problem, iterations=12, checkpoint=ckpt, progress=False)
    assert first.iterations == 12
    resumed = fit(problem, iterations=20, checkpoint=ckpt, resume=True, progress=False)
    np.testing.assert_array_equal(resumed.theta, whole.theta)
    np.testing.assert_array_equal(resumed.loss_history, whole.loss_history)


@pytest.mark.slow
@pytest.mark.parametrize("method, total, stop_at", [("adam", 12, 5), ("levenberg_marquardt", 8, 3)])
def test_fit_stopped_on_request_resumes_to_the_uninterrupted_fit(
    forced, tmp_path, method, total, stop_at
):
    """A stop request (what Ctrl-C sets) ends the fit after the iteration in progress with
    its state in the checkpoint; resuming gives the uninterrupted result exactly."""
    from vivjax.calibration import FitInterrupted

    _, problem = forced
    cfg = dataclasses.replace(problem.config, method=method, tolerance=0.0)
    problem = dataclasses.replace(problem, config=cfg)
    whole = fit(problem, iterations=total, progress=False)
    ckpt = tmp_path / "fit.checkpoint.h5"
    asked = []

    def stop():
        asked.append(1)
        return len(asked) == stop_at

    with pytest.raises(FitInterrupted, match=f"after iteration {stop_at} of {total}"):
        fit(problem, iterations=total, checkpoint=ckpt, progress=False, stop=stop)
    resumed = fit(problem, iterations=total, checkpoint=ckpt, resume=True, progress=False)
    np.testing.assert_array_equal(resumed.theta, whole.theta)
    np.testing.assert_array_equal(resumed.loss_history, whole.loss_history)


def least_squares(problem, **changes):
    """The problem fitted by Levenberg-Marquardt instead (same records and loss)."""
    cfg = dataclasses.replace(problem.config, method="levenberg_marquardt", **changes)
    return dataclasses.replace(problem, config=cfg)


@pytest.mark.slow
def test_levenberg_marquardt_reaches_the_least_squares_minimum(forced):
    """Levenberg-Marquardt converges in a few iterations to the minimum that L-BFGS reaches
    in many; its accepted losses never increase (a trust-region method)."""
    _, problem = forced
    lm = fit(least_squares(problem, tolerance=1e-12), iterations=30, progress=False)
    assert lm.converged and lm.iterations <= 15 and not lm.failed
    assert np.all(np.diff(lm.loss_history) <= 0.0)
    cfg = dataclasses.replace(problem.config, method="lbfgs", tolerance=1e-14)
    ref = fit(dataclasses.replace(problem, config=cfg), iterations=200, progress=False)
    assert lm.loss_history[-1] <= ref.loss_history[-1] * (1 + 1e-9)
    for key in ("drag_normal", "added_mass_normal"):
        np.testing.assert_allclose(lm.values[key], ref.values[key], rtol=1e-5)
    assert float(lm.values["drag_normal"][0]) == pytest.approx(CD_TRUE, rel=0.02)
    assert float(lm.values["added_mass_normal"][0]) == pytest.approx(CM_TRUE, rel=0.02)
    # the loss history's last entry is the loss at the returned parameters
    final = float(loss_and_grad(problem)(lm.theta)[0])
    assert lm.loss_history[-1] == pytest.approx(final, rel=1e-12)


# --- fixed cylinder across the drag crisis: CD(Re) ------------------------------------

FIXED_SPEEDS = (0.5, 0.75, 0.95, 1.15, 1.35, 1.6, 1.9, 2.3, 2.9, 3.6)
FIXED_BODY = """
[calibration.parameters.drag_normal]
reynolds = [1.5e5, 2.5e5, 3.2e5, 4.0e5, 5.0e5, 6.5e5, 8.5e5, 1.2e6]
initial = 1.0
bounds = [0.05, 3.0]
[calibration.loss]
terms = ["mean_drag"]
[calibration.optimizer]
method = "lbfgs"
iterations = 60
tolerance = 1e-12
"""
NOISE = 0.02


def fitted_drag_check(problem, result):
    spec = problem.parameters.specs[0]
    table = CoefficientTable(
        ("reynolds",), (spec.reynolds,), result.values["drag_normal"], "fit", "drag_normal"
    )
    re = np.array([n["reynolds"] for n in problem.notes[0]])
    speed = re * NU / D
    drag = np.asarray(table(jnp.asarray(re))) * 0.5 * RHO * D * L * speed**2
    measured = np.asarray(problem.batches[0].data.stats[:, 0])
    np.testing.assert_array_less(np.abs(drag / measured - 1.0), NOISE)
    return re, np.asarray(table(jnp.asarray(re)))


@pytest.fixture(scope="session")  # shared with a slow test, which runs last
def fixed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fixed")
    runs = [{"name": f"u{u:.2f}", "tow_speed": u} for u in FIXED_SPEEDS]
    synth = synth_table(
        "fixed",
        {"drag_normal": "dnv_smooth"},
        runs,
        channels=["force_drag"],
        seed=7,
        duration=1.0,
        dt=0.02,
    )
    return tmp, problem_from(tmp, "fixed", synth, FIXED_BODY)


@pytest.mark.slow
def test_fixed_campaign_fits_cd_table_across_drag_crisis(fixed):
    _, problem = fixed
    re = np.array([n["reynolds"] for n in problem.notes[0]])
    assert re.min() < 2e5 and re.max() > 1.1e6
    result = fit(problem, progress=False)
    assert result.loss_history[0] / result.loss_history[-1] >= 100.0
    re, cd = fitted_drag_check(problem, result)
    truth = np.asarray(builtin_table("drag_normal", "dnv_smooth")(jnp.asarray(re)))
    np.testing.assert_allclose(cd, truth, rtol=0.02)
    assert cd.max() / cd.min() > 3.5  # the crisis is there


def test_mean_drag_gradient_matches_finite_differences(fixed):
    _, problem = fixed
    theta = problem.parameters.initial_theta() + 0.1 * np.arange(8) / 8
    fd_check(problem, theta, GRAD_RTOL_KINEMATIC)


def test_residuals_square_to_the_loss_with_the_smoothness_penalty(fixed):
    """Levenberg-Marquardt minimises the sum of squares of theta_residuals: the loss the
    gradient methods minimise, smoothness penalty included."""
    from vivjax.calibration._problem import theta_residuals

    _, problem = fixed
    params = problem.parameters
    arrays = (problem.base_hydrodynamics, problem.batches)
    wiggle = 0.1 * jnp.sin(jnp.arange(params.n_free, dtype=jnp.float64))
    theta = jnp.asarray(params.initial_theta()) + wiggle
    r = eqx.filter_jit(theta_residuals)(theta, arrays, params, 1e-3)
    loss = eqx.filter_jit(total_loss)(theta, arrays, params, 1e-3)
    rough = params.smoothness(params.values(theta))
    assert float(rough) > 0.0
    assert float(jnp.sum(r**2)) == pytest.approx(float(loss), rel=1e-12)


@pytest.mark.slow
def test_plain_h5py_record_fits_the_same(tmp_path):
    rng = np.random.default_rng(3)
    dnv = builtin_table("drag_normal", "dnv_smooth")
    t = np.linspace(0.0, 1.0, 51)
    path = tmp_path / "plain.h5"
    with h5py.File(path, "w") as f:
        f.attrs["schema"] = "vivjax.record"
        f.attrs["schema_version"] = 1
        f.attrs["kind"] = "rigid_cylinder"
        f.attrs["facility"] = "plain h5py"
        f.attrs["description"] = "fixed cylinder"
        m = f.create_group("model")
        m.attrs["diameter"], m.attrs["length"], m.attrs["mass"] = D, L, 520.0
        m.attrs["dof"] = "fixed"
        e = f.create_group("environment")
        e.attrs["water_density"], e.attrs["kinematic_viscosity"] = RHO, NU
        runs = f.create_group("runs")
        for u in FIXED_SPEEDS:
            g = runs.create_group(f"tow_{u:.2f}")
            g.attrs["tow_speed"] = u
            g.create_dataset("time", data=t).attrs["units"] = "s"
            cd = float(dnv(jnp.asarray(u * D / NU)))
            drag = 0.5 * RHO * cd * D * L * u**2
            noisy = drag * (1.0 + NOISE * rng.standard_normal(t.size))
            g.create_dataset("force_drag", data=noisy).attrs["units"] = "N"
    problem = build_problem(parse_calibration_config(config_text(path, FIXED_BODY), tmp_path))
    result = fit(problem, progress=False)
    fitted_drag_check(problem, result)


# --- free vibration statistics: rms_amplitude, rms_lift, frequency ----------------------

VIV_BODY = """
[calibration.hydrodynamics]
lift = 0.5
strouhal = 0.2
[calibration.hydrodynamics.lift_model]
model = "strouhal"
seed = 1
[calibration.parameters.lift]
initial = 0.4
[calibration.parameters.strouhal]
initial = 0.18
[calibration.data]
window = [0.5, 2.0]
[calibration.simulation]
rtol = 1e-10
atol = 1e-12
[calibration.loss]
terms = ["rms_amplitude", "rms_lift", "frequency"]
"""


@pytest.fixture(scope="module")
def viv(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("viv")
    synth = synth_table(
        "cf",
        {"lift": 0.5, "strouhal": 0.2, "lift_model": {"model": "strouhal", "seed": 1}},
        [{"name": "u0.5", "tow_speed": 0.5}],
        noise=0.0,
        duration=2.0,
        dt=0.02,
    )
    return tmp, problem_from(tmp, "viv", synth, VIV_BODY)


@pytest.mark.slow
def test_statistics_gradients_match_finite_differences(viv):
    _, problem = viv
    assert not problem.batches[0].settings.kinematic
    theta = problem.parameters.initial_theta()
    value, grad = fd_check(problem, theta, GRAD_RTOL_SOLVER)
    assert float(value) > 0 and np.all(np.abs(grad) > 0)


# --- bad input ---------------------------------------------------------------------------


def test_malformed_record_reports_every_problem_and_no_fit_starts(tmp_path, capsys):
    path = tmp_path / "bad.h5"
    with h5py.File(path, "w") as f:
        f.attrs["schema"] = "vivjax.record"
        f.attrs["schema_version"] = 1
        f.attrs["kind"] = "rigid_cylinder"
        f.attrs["facility"] = ""
        f.attrs["description"] = ""
        m = f.create_group("model")
        m.attrs["length"], m.attrs["mass"], m.attrs["dof"] = L, 520.0, "fixed"  # no diameter
        e = f.create_group("environment")
        e.attrs["water_density"], e.attrs["kinematic_viscosity"] = RHO, NU
        g = f.create_group("runs").create_group("u1")
        g.attrs["tow_speed"] = 1.0
        g.create_dataset("time", data=[0.0, 0.1, 0.1, 0.3]).attrs["units"] = "s"
        g.create_dataset("force_drag", data=[1.0, np.nan, 1.0, 1.0]).attrs["units"] = "N"
    cfg_path = tmp_path / "cal.toml"
    cfg_path.write_text(config_text(path, FIXED_BODY))
    out = tmp_path / "fitted.h5"
    assert commands.calibrate_main(cfg_path, out, progress=False) == 2
    err = capsys.readouterr().err
    assert "diameter" in err and "NaN" in err.replace("nan", "NaN") and "/runs/u1/time" in err
    assert not out.exists() and not out.with_suffix(".checkpoint.h5").exists()
    with pytest.raises(CalibrationConfigError) as info:
        build_problem(parse_calibration_config(config_text(path, FIXED_BODY), tmp_path))
    assert len(info.value.problems) >= 3


def test_bad_config_lists_every_problem(tmp_path):
    text = config_text(
        "x.h5",
        """
[calibration.parameters.drag_normall]
initial = 1.0
[calibration.parameters.added_mass_normal]
initial = -1.0
[calibration.optimizer]
method = "sgd"
[calibration.simulation]
solver = "dorpi5"
""",
    )
    with pytest.raises(CalibrationConfigError) as info:
        parse_calibration_config(text, tmp_path)
    text = str(info.value)
    assert "drag_normall" in text and "added_mass_normal" in text and "sgd" in text
    assert "calibration.simulation.solver" in text and "dorpi5" in text


# --- the command and the shipped campaign ------------------------------------------------


def snapshot(folder: Path) -> dict:
    """Every file under ``folder`` with its modification time."""
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_calibrate_command_writes_loadable_tables(tmp_path, capsys):
    here = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder"
    text = (here / "calibrate_forced.toml").read_text()
    assert 'plots = "plots_forced"' in text  # relative: next to the fitted tables
    text = text.replace('records = ["forced.h5"]', f'records = ["{here / "forced.h5"}"]')
    text = text.replace("iterations = 150", "iterations = 5")
    cfg = tmp_path / "cal.toml"
    cfg.write_text(text)
    (tmp_path / "out").mkdir()
    out = tmp_path / "out" / "fitted.h5"
    before = snapshot(here)
    assert commands.calibrate_main(cfg, out, progress=False) == 0
    table = load_table(out, "drag_normal")
    assert table.values.shape == (1,)
    with h5py.File(out) as f:
        assert f["fit/loss_history"].shape == (6,)
        assert f["drag_normal/covariance"].shape == (1, 1)
        assert f["added_mass_normal/covariance"][0, 0] > 0
        assert f["drag_normal/identified"][()].tolist() == [1]
        assert f["fit"].attrs["degrees_of_freedom"] == f["fit"].attrs["n_data"] - 2 > 0
        assert f["fit"].attrs["warnings"] == ""
        assert f["fit/singular_values"].shape == (2,)
        sd = float(np.sqrt(f["drag_normal/covariance"][0, 0]))
    printed, err = capsys.readouterr()
    # after 5 of the 150 iterations the residuals are still more than the noise (the
    # converged fit's are not: tests/test_calibration_windows.py); no other warning
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert all(NOISE_WARNING in line for line in warnings), warnings
    assert f"  drag_normal: {table.values[0]:.4g} +- {sd:.2g}" in printed.splitlines()
    written = sorted(p.name for p in (tmp_path / "out" / "plots_forced").iterdir())
    assert written == [
        "loss_history.png",
        "run_u0.8_a0.15.png",
        "run_u1.6_a0.10.png",
        "run_u2.4_a0.10.png",
    ]
    assert snapshot(here) == before  # nothing written next to the shipped config


def test_plots_folder_rule(tmp_path):
    cfg = parse_calibration_config(config_text("x.h5", FORCED_BODY), tmp_path)
    out = tmp_path / "fits" / "cd.h5"
    assert plots_folder(cfg, out) == tmp_path / "fits" / "cd_plots"
    rel = dataclasses.replace(cfg, plots=Path("figures"))
    assert plots_folder(rel, out) == tmp_path / "fits" / "figures"
    assert plots_folder(rel, out, "elsewhere") == Path("elsewhere")
    assert plots_folder(dataclasses.replace(cfg, plots=tmp_path / "abs"), out) == tmp_path / "abs"
    assert plots_folder(dataclasses.replace(cfg, write_plots=False), out) is None


# --- one config engine: one line per problem, every problem at once ------------------------

SYNTH_FIXED = {
    "model": {"diameter": D, "length": L, "mass": 520.0, "dof": "fixed"},
    "hydrodynamics": {"drag_normal": 1.0},
    "runs": [{"name": "u1", "tow_speed": 1.0}],
}


def test_synth_model_typo_is_one_did_you_mean_line(tmp_path, capsys):
    synth = SYNTH_FIXED | {"model": {"diamter": 0.3, "length": L, "mass": 520.0, "dof": "fixed"}}
    with pytest.raises(CalibrationConfigError) as info:
        synthesize_record(synth)
    assert "synth.model.diamter: unknown key (did you mean 'diameter'?)" in info.value.problems
    assert isinstance(info.value, ConfigError)
    path = tmp_path / "synth.toml"
    path.write_text(dict_to_toml({"synth": synth}))
    assert commands.synth_main(path, tmp_path / "rec.h5") == 2
    err = capsys.readouterr().err.splitlines()
    assert (
        "vivjax: config error: synth.model.diamter: unknown key (did you mean 'diameter'?)" in err
    )
    assert all(line.startswith("vivjax: ") for line in err)
    assert not (tmp_path / "rec.h5").exists()


@pytest.mark.parametrize(
    ("body", "key"),
    [
        (
            "[calibration.parameters.drag_normal]\nbounds = [3.0, 0.1]\ntransform = 'log'\n",
            "calibration.parameters.drag_normal.bounds",
        ),
        (
            "[calibration.parameters.drag_normal]\nbounds = [0.1, inf]\n",
            "calibration.parameters.drag_normal.bounds",
        ),
        (
            "[calibration.parameters.drag_normal]\n[calibration.optimizer]\niterations = -1\n",
            "calibration.optimizer.iterations",
        ),
        (
            "[calibration.parameters.drag_normal]\n[calibration.data]\nwindow = [2.0, 1.0]\n",
            "calibration.data.window",
        ),
        (
            "[calibration.parameters.drag_normal]\n[calibration.simulation]\nmax_steps = 0\n",
            "calibration.simulation.max_steps",
        ),
    ],
)
def test_bad_calibration_value_is_one_line_naming_its_key(tmp_path, body, key):
    with pytest.raises(CalibrationConfigError) as info:
        parse_calibration_config(config_text("x.h5", body), tmp_path)
    assert len(info.value.problems) == 1, info.value.problems
    assert info.value.problems[0].startswith(key)
    assert str(info.value) == info.value.problems[0]


def test_negative_synth_duration_is_one_line():
    with pytest.raises(CalibrationConfigError) as info:
        synthesize_record(SYNTH_FIXED | {"duration": -2.0})
    assert info.value.problems == ["synth.duration = -2.0: must be > 0"]


def test_missing_output_folder_is_reported_before_any_compile(tmp_path, capsys, monkeypatch):
    cfg = tmp_path / "cal.toml"
    cfg.write_text(config_text(tmp_path / "x.h5", FIXED_BODY))

    def no_build(config):
        raise AssertionError("the problem was built")

    monkeypatch.setattr(commands, "build_problem", no_build)
    out = tmp_path / "missing" / "fitted.h5"
    assert commands.calibrate_main(cfg, out, progress=False) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("vivjax: config error: output ") and str(out.parent) in err[0]
    assert "does not exist" in err[0]


def test_bad_config_reports_every_problem_at_once(tmp_path):
    text = config_text(
        "x.h5",
        """
typo = 1
[calibration.model]
segmnts = 2
[calibration.hydrodynamics]
drag_normal = -1.0
[calibration.parameters.drag_normal]
bounds = [2.0, 1.0]
[calibration.parameters.lift]
initial = [0.1, 0.2]
reynolds = [1e5]
[calibration.data]
window = [3.0, 1.0]
[calibration.loss]
terms = ["rms_lift"]
weights = {mean_drag = 2.0}
[calibration.optimizer]
learning_rate = 0.0
""",
    )
    with pytest.raises(CalibrationConfigError) as info:
        parse_calibration_config(text, tmp_path)
    keys = sorted(p.split(":")[0].split(" = ")[0] for p in info.value.problems)
    assert keys == sorted(
        [
            "calibration.typo",
            "calibration.model.segmnts",
            "calibration.hydrodynamics.drag_normal",
            "calibration.parameters.drag_normal.bounds",
            "calibration.parameters.lift.initial",
            "calibration.data.window",
            "calibration.loss.weights.mean_drag",
            "calibration.optimizer.learning_rate",
        ]
    ), info.value.problems


# --- the step budget -----------------------------------------------------------------------


def test_default_step_budget_follows_the_model(viv):
    _, problem = viv
    batch = problem.batches[0]
    model = jax.tree.map(lambda x: x[0], batch.models)
    span = float(batch.data.ts[0, -1] - batch.data.t0[0])
    assert problem.config.max_steps is None
    assert batch.settings.max_steps == default_max_steps(model, span)


@pytest.mark.slow
def test_exhausted_step_budget_stops_the_fit_naming_the_run(viv):
    _, problem = viv
    short = build_problem(dataclasses.replace(problem.config, max_steps=20))
    assert short.batches[0].settings.max_steps == 20
    result = fit(short, iterations=3, progress=False)
    assert result.failed and result.iterations == 0
    assert "run 'u0.5'" in result.message and "step budget (20 steps)" in result.message
    assert "calibration.simulation.max_steps" in result.message


# --- module order ---------------------------------------------------------------------------

CALIBRATION = Path(__file__).resolve().parents[1] / "src" / "vivjax" / "calibration"
MODULES = sorted(p.stem for p in CALIBRATION.glob("*.py") if p.stem != "__init__")


def test_calibration_imports_are_top_level_and_acyclic():
    graph = {}
    for name in MODULES:
        tree = ast.parse((CALIBRATION / f"{name}.py").read_text())
        top = [n for n in tree.body if isinstance(n, ast.ImportFrom) and n.module]
        nested = [
            n.lineno
            for n in ast.walk(tree)
            if isinstance(n, ast.Import | ast.ImportFrom) and n not in tree.body
        ]
        assert not nested, (name, nested)  # imports inside functions hide cycles
        graph[name] = {
            n.module.split(".")[2] for n in top if n.module.startswith("vivjax.calibration.")
        }
    order = list(graphlib.TopologicalSorter(graph).static_order())  # CycleError on a cycle
    assert set(order) == set(MODULES)


@pytest.mark.slow
def test_each_calibration_module_imports_first_in_a_fresh_interpreter():
    procs = {
        name: subprocess.Popen(
            [sys.executable, "-c", f"import vivjax.calibration.{name}"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for name in MODULES
    }
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, (name, err.decode()[-2000:])


def test_number_or_list_and_window_keys_say_what_is_allowed(tmp_path):
    """`initial` and `free` take one value or a list, a run's window is [t_start, t_end]:
    each wrong value is one line naming the key, the value and what is allowed, and the
    rules of the sound tables still run (the weight of a term not fitted)."""
    text = config_text(
        "x.h5",
        """
[calibration.parameters.drag_normal]
reynolds = [1e5, 1e6]
initial = "x"
free = [true, 1]
[calibration.data.run_windows]
"u1.0" = [2.0, 1.0]
"u1.2" = [0.5, 3.0]
[calibration.loss]
terms = ["time_series"]
weights = {rms_lift = 2.0}
""",
    )
    with pytest.raises(CalibrationConfigError) as info:
        parse_calibration_config(text, tmp_path)
    assert sorted(info.value.problems) == [
        "calibration.data.run_windows.u1.0 = [2.0, 1.0]: expected [t_start, t_end] with "
        "t_start < t_end (s)",
        "calibration.loss.weights.rms_lift = 2.0: 'rms_lift' is not in "
        "calibration.loss.terms = ['time_series']",
        "calibration.parameters.drag_normal.free = [True, 1]: expected true, false or a "
        "non-empty list of them",
        "calibration.parameters.drag_normal.initial = 'x': expected a number or a non-empty "
        "list of numbers",
    ]
    good = text.replace('initial = "x"', "initial = [1.0, 0.5]").replace(
        "[true, 1]", "[true, false]"
    )
    good = good.replace("[2.0, 1.0]", "[1.0, 2.0]").replace("rms_lift = 2.0", "time_series = 2.0")
    cfg = parse_calibration_config(good, tmp_path)
    (spec,) = cfg.parameters
    assert spec.initial.tolist() == [1.0, 0.5] and spec.free.tolist() == [True, False]
    assert cfg.run_windows == {"u1.0": (1.0, 2.0), "u1.2": (0.5, 3.0)}
