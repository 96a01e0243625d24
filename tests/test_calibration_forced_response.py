"""Calibration of the response lift model's tables: Ce(A/D, f_hat) and Ca(A/D, f_hat).

Fast tests: the ``excitation`` parameter's config rules, its placement into the model's
``ResponseLift`` (the observed lift force against its closed form at a converged estimator
state), and the gradient of a small loss w.r.t. the table values against central finite
differences. The slow test is a twin of the forced cross-flow campaign
(calibration/rigid_cylinder/synth_forced_response.toml, fewer and shorter runs): the fit
recovers the synthetic truth tables at the grid points the data constrain.
"""

import math
import re
import sys
import time
from pathlib import Path

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

from vivjax._io.records import ModelInfo, Record, Run  # noqa: E402
from vivjax._physics.dynamics import State  # noqa: E402
from vivjax._physics.motion import HarmonicMotion  # noqa: E402
from vivjax._physics.response import REGULARISATION  # noqa: E402
from vivjax._solvers.simulate import initial_state  # noqa: E402
from vivjax.calibration._config import (  # noqa: E402
    CalibrationConfigError,
    parse_calibration_config,
)
from vivjax.calibration._losses import with_coefficients  # noqa: E402
from vivjax.calibration._parameters import Parameters  # noqa: E402
from vivjax.calibration._setups import hydrodynamic_force, rigid_cylinder_model  # noqa: E402

CAMPAIGN = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder"
RHO, D, L, U, ST = 1000.0, 0.325, 6.3, 1.0, 0.2
AMPLITUDES = (0.1, 0.3, 0.5, 0.8)
FREQUENCIES = (0.10, 0.14, 0.18, 0.22, 0.26)
FD_STEP = 1e-6
GRAD_RTOL = 1e-6  # closed-form force (no solve): FD truncation and round-off only


def _grid_body(key, initial, transform="identity", amplitudes=AMPLITUDES, freqs=FREQUENCIES):
    values = ", ".join(repr(float(v)) for v in np.ravel(initial))
    return (
        f"[calibration.parameters.{key}]\nreynolds = [1.0e4]\n"
        f"amplitude_ratio = {list(amplitudes)}\nfrequency_ratio = {list(freqs)}\n"
        f"initial = [{values}]\ntransform = {transform!r}\n"
    )


def _config(body, lift_model="response", hydro="drag_normal = 0.0\nlift = 0.0\n"):
    text = (
        '[calibration]\nrecords = ["none.h5"]\n[calibration.hydrodynamics]\n'
        f"{hydro}strouhal = {ST}\n[calibration.hydrodynamics.lift_model]\n"
        f'model = "{lift_model}"\n' + body
    )
    return parse_calibration_config(text, ".")


def _problems(body, **kw):
    with pytest.raises(CalibrationConfigError) as err:
        _config(body, **kw)
    return err.value.problems


def test_excitation_needs_the_response_lift_model():
    body = _grid_body("excitation", np.full(20, 0.5))
    for model in ("strouhal", "wake_oscillator", "none"):
        (line,) = _problems(body, lift_model=model)
        assert line == (
            "calibration.parameters.excitation: needs calibration.hydrodynamics.lift_model"
            f".model = 'response' (it is {model!r})"
        )
    cfg = _config(body)
    assert [s.key for s in cfg.parameters] == ["excitation"]
    assert cfg.parameters[0].shape == (1, 4, 5)


def test_excitation_grid_rules():
    two_re = _grid_body("excitation", np.full(40, 0.5)).replace("[1.0e4]", "[1.0e4, 1.0e5]")
    (line,) = _problems(two_re)
    assert line.startswith("calibration.parameters.excitation.reynolds = [10000.0, 100000.0]")
    assert "one Reynolds point" in line
    one_axis = "[calibration.parameters.excitation]\nreynolds = [1.0e4]\n"
    one_axis += "amplitude_ratio = [0.1, 0.5]\ninitial = 0.5\ntransform = 'identity'\n"
    (line,) = _problems(one_axis)
    assert line == (
        "calibration.parameters.excitation: axes ['amplitude_ratio']; the excitation table "
        "needs the grids amplitude_ratio and frequency_ratio (and no other)"
    )
    both = _grid_body("excitation", np.full(20, 0.5)) + "[calibration.parameters.lift]\n"
    (line,) = _problems(both)
    assert line == (
        "calibration.parameters.excitation: is written to group 'lift' of the fitted-table "
        "file, as is calibration.parameters.lift; fit one of them"
    )


def _model(hydro):
    info = ModelInfo(diameter=D, length=L, mass=520.0, dof="forced_cf")
    t = np.linspace(0.0, 4.0, 201)
    run = Run(name="r", time=t, tow_speed=U, forced_motion_cf=0.1 * np.sin(2.0 * np.pi * t))
    rec = Record("rigid_cylinder", "test", "", info, RHO, 1.0e-6, (run,))
    (model,), _ = rigid_cylinder_model(rec, rec.runs, hydro)
    return model


def _state(model, amplitude_ratio, f_hat, phase):
    """The state at the phase omega t = ``phase`` of y = A sin(omega t) with the estimator
    (vivjax._physics.response) at A/D = ``amplitude_ratio`` and f_hat = ``f_hat`` exactly:
    p = A^2 / 2 and q = omega^2 (p + eps) - eps omega_St^2, eps = (delta D)^2. Returns
    (state, A, omega, V = sqrt(2 q))."""
    a, omega = amplitude_ratio * D, 2.0 * math.pi * f_hat * U / D
    y, v = a * math.sin(phase), a * omega * math.cos(phase)
    y0 = initial_state(model, model.boundary.anchor)
    pos = y0.position.at[:, 1].add(y)
    vel = jnp.zeros_like(y0.velocity).at[:, 1].set(v)
    eps, omega_st = (REGULARISATION * D) ** 2, 2.0 * math.pi * ST * U / D
    p = 0.5 * a**2
    q = omega**2 * (p + eps) - eps * omega_st**2
    lift = jnp.asarray([[0.0, y, p, p, q, q]])
    return State(position=pos, velocity=vel, lift=lift), a, omega, math.sqrt(2.0 * q)


def _forced(model, a, omega):
    """``model`` with y = a sin(omega t) imposed on both nodes."""
    end = HarmonicMotion(
        amplitude=jnp.asarray([0.0, a, 0.0]),
        period=jnp.asarray(2.0 * math.pi / omega),
        phase=jnp.zeros(3),
        ramp=jnp.asarray(0.0),
    )
    return eqx.tree_at(
        lambda m: (m.boundary.bottom_motion, m.boundary.top_motion), model, (end, end)
    )


@pytest.mark.slow
def test_placed_excitation_sets_the_lift_force():
    """At a grid point, the observed cross-flow force at zero acceleration (y = 0) is the
    excitation alone (CD = CL = 0): F = (1 - w) q Ce v_y / sqrt(V^2 + (delta omega_St D)^2),
    q = rho D L U^2 / 2, w = exp(-((A/D) / 0.05)^2), v_y = A omega, V = sqrt(2 q_2)."""
    hydro = {"drag_normal": 0.0, "lift": 0.0, "strouhal": ST, "lift_model": {"model": "response"}}
    base = _model(hydro)
    ce = np.linspace(-0.4, 0.9, 20)
    cfg = _config(_grid_body("excitation", ce))
    params = Parameters(list(cfg.parameters))
    values = params.values(jnp.asarray(ce))
    model = with_coefficients(base, base.hydrodynamics, params.lift_fields(values))
    table = model.lift_model.excitation
    assert table.axes == ("reynolds", "amplitude_ratio", "frequency_ratio")
    np.testing.assert_array_equal(np.asarray(table.values), ce.reshape(1, 4, 5))
    np.testing.assert_array_equal(np.asarray(table.grids[2]), FREQUENCIES)
    assert not np.allclose(
        np.asarray(base.lift_model.excitation(0.0, amplitude_ratio=0.5, frequency_ratio=0.18)),
        ce[12],
    )
    q = 0.5 * RHO * D * L * U**2
    for i, a_d in enumerate(AMPLITUDES):
        for j, f_hat in enumerate(FREQUENCIES):
            state, a, omega, v_amp = _state(model, a_d, f_hat, 0.0)
            force = hydrodynamic_force(_forced(model, a, omega), 0.0, state)
            w = math.exp(-((a_d / 0.05) ** 2))
            floor = (REGULARISATION * 2.0 * math.pi * ST * U) ** 2
            expected = (1.0 - w) * q * ce[5 * i + j] * a * omega / math.sqrt(v_amp**2 + floor)
            assert float(force[1]) == pytest.approx(expected, rel=1e-9), (a_d, f_hat)


@pytest.mark.slow
def test_excitation_gradient_matches_finite_differences():
    """d/d(theta) of sum_k (F_y(state_k) - target_k)^2 over off-grid (A/D, f_hat) states at
    several phases, with Ce (identity transform) and Ca (log transform) both free."""
    hydro = {
        "drag_normal": 1.2,
        "lift": 0.3,
        "strouhal": ST,
        "lift_model": {"model": "response"},
    }
    base = _model(hydro)
    amplitudes, freqs = (0.2, 0.6), (0.12, 0.18, 0.24)
    ce0 = np.array([0.3, 0.7, -0.1, 0.2, 0.4, -0.3])
    ca0 = np.array([0.8, 1.1, 1.5, 0.7, 1.0, 1.3])
    body = _grid_body("excitation", ce0, amplitudes=amplitudes, freqs=freqs)
    body += _grid_body("added_mass_normal", ca0, "log", amplitudes, freqs)
    cfg = _config(body, hydro="drag_normal = 1.2\nlift = 0.3\n")
    params = Parameters(list(cfg.parameters))
    points = [(0.33, 0.15, 0.4), (0.45, 0.2, 1.9), (0.27, 0.21, 4.0), (0.5, 0.13, 2.6)]
    cases = []
    for a_d, f_hat, phase in points:
        state, a, omega, _ = _state(base, a_d, f_hat, phase)
        cases.append((_forced(base, a, omega), phase / omega, state))
    targets = np.array([100.0, -50.0, 20.0, 0.0])

    def loss(theta):
        values = params.values(theta)
        hydro = params.hydrodynamics(base.hydrodynamics, values)
        lift = params.lift_fields(values)
        total = jnp.zeros(())
        for (m, t, state), target in zip(cases, targets, strict=True):
            force = hydrodynamic_force(with_coefficients(m, hydro, lift), t, state)
            total = total + (force[1] - target) ** 2
        return total

    loss = jax.jit(loss)
    theta = np.asarray(params.initial_theta())
    grad = np.asarray(jax.jit(jax.grad(loss))(jnp.asarray(theta)))
    fd = np.empty_like(theta)
    for k in range(theta.size):
        e = np.zeros_like(theta)
        e[k] = FD_STEP
        fd[k] = (float(loss(jnp.asarray(theta + e))) - float(loss(jnp.asarray(theta - e)))) / (
            2 * FD_STEP
        )
    assert np.count_nonzero(np.abs(grad) > 1e-3 * np.max(np.abs(grad))) >= 8
    np.testing.assert_allclose(grad, fd, rtol=GRAD_RTOL, atol=1e-9 * np.max(np.abs(fd)))


# --- twin of the forced cross-flow campaign ----------------------------------------------

TWIN_AMPLITUDES = (0.3, 0.5)
TWIN_FREQUENCIES = (0.14, 0.18, 0.22)
TWIN_START = (1.15, 0.85)  # Ce and Ca at the start of the fit, as multiples of the truth
TWIN_RTOL = 0.03  # recovery of each constrained grid value
CONSTRAINED = 0.01  # a grid value is constrained when its standard deviation is below 1 %


def _truth():
    sys.path.insert(0, str(CAMPAIGN))
    try:
        import make_truth_tables
    finally:
        sys.path.remove(str(CAMPAIGN))
    from vivjax._physics.builtin_tables import excitation_table

    ce = excitation_table("synthetic")
    a, f = np.meshgrid(TWIN_AMPLITUDES, TWIN_FREQUENCIES, indexing="ij")
    ce_true = np.asarray(ce(np.zeros(a.shape), amplitude_ratio=a, frequency_ratio=f)).ravel()
    ca_true = make_truth_tables.response_added_mass(a, f).ravel()
    return make_truth_tables, ce_true, ca_true


@pytest.mark.slow
def test_forced_response_twin_recovers_ce_and_ca(tmp_path):
    """2 A/D x 3 f_hat forced runs (the campaign's set-up, 36 s each: 30 s warm-up, 6 s
    window), 2 % noise; Ce and Ca fitted on that grid from force_lift, 15 % off at the
    start. Every grid value whose standard deviation (Gauss-Newton) is below 1 % of its
    truth is recovered within 3 %."""
    from vivjax._io.tables import save_tables
    from vivjax.calibration import _commands as commands
    from vivjax.calibration import synthesize_record, write_record
    from vivjax.calibration._synth import load_synth_config

    make_truth_tables, ce_true, ca_true = _truth()
    save_tables(
        tmp_path / "truth_ca.h5", {"added_mass_normal": make_truth_tables.added_mass_table()}
    )
    synth, _ = load_synth_config(CAMPAIGN / "synth_forced_response.toml")
    runs = [
        {"name": f"a{a}_f{f}", "tow_speed": U, "amplitude": a * D, "period": D / (f * U)}
        for a in TWIN_AMPLITUDES
        for f in TWIN_FREQUENCIES
    ]
    hydro = {**synth["hydrodynamics"], "added_mass_normal": "truth_ca.h5"}
    table = {**synth, "duration": 36.0, "hydrodynamics": hydro, "runs": runs}
    start = time.perf_counter()
    write_record(tmp_path / "twin.h5", synthesize_record(table, tmp_path))
    text = (CAMPAIGN / "calibrate_forced_response.toml").read_text()
    cfg = text[: text.index("[calibration.parameters.excitation]")]
    cfg = cfg.replace('"forced_response.h5"', '"twin.h5"').replace("[40.0, 48.0]", "[30.0, 36.0]")
    cfg = cfg.replace("warmup = 40.0", "warmup = 30.0")
    ce0, ca0 = TWIN_START[0] * ce_true, TWIN_START[1] * ca_true
    cfg += _grid_body("excitation", ce0, "identity", TWIN_AMPLITUDES, TWIN_FREQUENCIES)
    cfg += _grid_body("added_mass_normal", ca0, "log", TWIN_AMPLITUDES, TWIN_FREQUENCIES)
    tail = text[text.index("[calibration.loss]") :]
    tail = re.sub(r"iterations = \d+", "iterations = 250", tail)  # stops at the tolerance
    cfg += tail.replace('plots = "plots_forced_response"', "write_plots = false")
    (tmp_path / "cal.toml").write_text(cfg)
    out = tmp_path / "fit.h5"
    assert commands.calibrate_main(tmp_path / "cal.toml", out, progress=False) == 0
    wall = time.perf_counter() - start

    with h5py.File(out, "r") as f:
        fits = {"lift": (f["lift/values"][()].ravel(), ce_true)}
        fits["added_mass_normal"] = (f["added_mass_normal/values"][()].ravel(), ca_true)
        sds = {k: np.sqrt(np.diag(f[f"{k}/covariance"][()])) for k in fits}
        iterations = int(f["fit"].attrs["iterations"])
    print(f"twin: {iterations} iterations, {wall:.0f} s wall")
    counts = {}
    for group, (fitted, truth) in fits.items():
        err = np.abs(fitted - truth) / np.abs(truth)
        constrained = sds[group] < CONSTRAINED * np.abs(truth)
        print(
            group,
            "error %:",
            np.round(100 * err, 3),
            "sd %:",
            np.round(100 * sds[group] / np.abs(truth), 3),
        )
        assert np.all(err[constrained] < TWIN_RTOL), (group, err, constrained)
        counts[group] = int(np.sum(constrained))
    assert min(counts.values()) >= 1, counts  # each table has values the data constrain
