"""The in-line acceleration term ``rms_amplitude_il`` of flexible-riser runs.

Fast, on a measured side made of standing waves (no simulation): NaN samples and a
left-out sensor are masked, the term's normalisation is that of ``rms_amplitude``, its
gradient matches central differences, and a run whose config does not weight the term has
no in-line part. Slow, on a twin: a tiny riser (8 segments, 8 biaxial accelerometers, one
3 s tow at 0.5 m/s, 2 % noise of each channel's RMS, stated in the record) synthesised
once; the loss uses the in-line term alone, which CD sets (the drag of the relative flow,
whose magnitude the cross-flow motion modulates at twice the shedding frequency): one
loss-and-gradient compile, one forward solve, the noise check's solve.
"""

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.records import Run
from vivjax.calibration import (
    build_problem,
    fit,
    loss_and_grad,
    noise_check,
    parse_calibration_config,
    synthesize_record,
    write_record,
)
from vivjax.calibration._flexible_residuals import (
    FLEXIBLE_TERMS,
    INLINE_TERM,
    flexible_observation_residuals,
    make_flexible_run_data,
    simulate_flexible_channels,
    with_flexible_measured,
)
from vivjax.calibration._losses import with_coefficients
from vivjax.calibration._modal import modal_projector, sine_mode_shapes
from vivjax.calibration._output import _write_noise
from vivjax.calibration._setups import interpolation_matrix

D, L = 0.04, 8.5
SENSORS = list(np.linspace(0.85, 7.65, 8))
CD_TRUE, CD_START = 1.2, 1.0
FD_STEP = 1e-5  # in log CD
GRAD_RTOL = 1e-4  # adaptive solve at rtol 1e-6, as the cross-flow gradient check
DRAWS = 4000

SYNTH = {
    "kind": "flexible_riser",
    "seed": 3,
    "noise": 0.02,
    "duration": 3.0,
    "sample_interval": 0.02,
    "segments": 8,
    "rtol": 1e-8,
    "atol": 1e-10,
    "channels": ["acceleration_cf", "acceleration_il", "axial_tension"],
    "model": {
        "diameter": D,
        "length": L,
        "mass_per_length": 2.0,
        "bending_stiffness": 30.0,
        "axial_stiffness": 5.0e6,
        "top_tension": 600.0,
        "sensor_arc_length": SENSORS,
    },
    "hydrodynamics": {
        "lift": 0.6,
        "drag_normal": CD_TRUE,
        "strouhal": 0.2,
        "lift_model": {"model": "strouhal", "seed": 1, "phases": "correlated"},
    },
    "runs": [{"name": "u0.5", "tow_speed": 0.5}],
}

BODY = f"""
[calibration.model]
segments = 8
modes = 4
[calibration.hydrodynamics]
lift = 0.6
strouhal = 0.2
lift_model = {{model = "strouhal", seed = 1, phases = "correlated"}}
[calibration.parameters.drag_normal]
initial = {CD_START}
[calibration.data]
window = [1.5, 3.0]
warmup = 1.5
stop_gradient_warmup = false
[calibration.simulation]
rtol = 1e-6
atol = 1e-8
[calibration.loss]
terms = ["{INLINE_TERM}"]
"""


def _rms(x, valid):
    """RMS about the mean of each column over its valid samples (NumPy)."""
    n = valid.sum(0)
    mean = (x * valid).sum(0) / n
    return np.sqrt((((x - mean) * valid) ** 2).sum(0) / n)


def _standing(t, a1, a2):
    """In-line accelerations (t, sensors): modes 1 and 3 at 4 and 6.2 Hz."""
    s = np.asarray(SENSORS)
    return a1 * np.sin(2 * np.pi * 4.0 * t)[:, None] * np.sin(np.pi * s / L) + a2 * np.sin(
        2 * np.pi * 6.2 * t + 0.3
    )[:, None] * np.sin(3 * np.pi * s / L)


def _data(il, t, weights, sensor_on=None):
    cf = _standing(t, 1.0, 0.5)
    run = Run("u0.5", t, tow_speed=0.5, acceleration_cf=cf, acceleration_il=il)
    s = np.asarray(SENSORS)
    return make_flexible_run_data(
        run,
        interpolation_matrix(np.linspace(0.0, L, 9), s),
        modal_projector(sine_mode_shapes(s, L, 4)),
        weights=weights,
        sensor_on=sensor_on,
    )


def test_inline_term_masks_missing_samples_and_left_out_sensors():
    """NaN in-line samples at one accelerometer: its RMS is NumPy's over the finite
    samples, the simulated values there do not matter; a left-out sensor enters neither
    the residuals nor the normalisation mean RMS sqrt(sensors in use); the residual is
    (RMS_sim - RMS_meas) / that normalisation; the gradient of the term in a scale of the
    simulated accelerations matches central differences; without the term's weight the
    run has no in-line part and the rest of its residual vector is the same."""
    t = np.arange(200) * 0.02
    il = _standing(t, 0.3, 0.2)
    holes = [3, 4, 50, 51, 52, 120]
    il[holes, 2] = np.nan
    on = np.ones(8)
    on[6] = 0.0  # "a7" left out
    weights = {"rms_amplitude": 1.0, INLINE_TERM: 1.0}
    data = _data(il, t, weights, on)
    assert data.rms_il.shape == (8,)
    rms = np.asarray(data.rms_il)
    assert rms[2] == pytest.approx(np.nanstd(il[:, 2]), rel=1e-12)
    assert rms[6] == 0.0 and rms[0] == pytest.approx(np.std(il[:, 0]), rel=1e-12)
    sim_il = _standing(t, 0.33, 0.18)
    sim_cf = jnp.asarray(_standing(t, 1.0, 0.5))

    @eqx.filter_jit
    def residuals(data, sim):
        return flexible_observation_residuals(sim_cf, jnp.zeros(t.size), data, inline=sim)

    full = np.asarray(residuals(data, jnp.asarray(sim_il)))
    r = full[-8:]
    kept = on > 0
    rms_sim = np.array(
        [np.std(np.delete(sim_il[:, j], holes) if j == 2 else sim_il[:, j]) for j in range(8)]
    )
    scale = np.mean(rms[kept]) * np.sqrt(kept.sum())
    np.testing.assert_allclose(r[kept], (rms_sim - rms)[kept] / scale, rtol=1e-10)
    assert r[6] == 0.0
    other = sim_il.copy()
    other[holes, 2] = 1e3
    other[:, 6] = 5.0 * sim_il[:, 6]
    np.testing.assert_allclose(np.asarray(residuals(data, jnp.asarray(other))), full, rtol=1e-12)

    def term(a):
        return jnp.sum(residuals(data, a * jnp.asarray(sim_il))[-8:] ** 2)

    h = 1e-6
    fd = (float(term(1.0 + h)) - float(term(1.0 - h))) / (2 * h)
    assert float(jax.grad(term)(1.0)) == pytest.approx(fd, rel=1e-7)

    without = _data(il, t, {"rms_amplitude": 1.0}, on)
    assert without.rms_il.shape == (0,)
    plain = np.asarray(residuals(without, jnp.asarray(sim_il)))
    assert plain.size == full.size - 8
    np.testing.assert_array_equal(plain, full[:-8])


@pytest.fixture(scope="module")
def twin(tmp_path_factory):
    """(folder, record path, Record) of the in-line twin."""
    tmp = tmp_path_factory.mktemp("inline")
    path = tmp / "inline.h5"
    record = synthesize_record(SYNTH)
    write_record(path, record)
    return tmp, path, record


def _problem(tmp, path, extra=""):
    text = f'[calibration]\nrecords = ["{path}"]\n' + BODY + extra
    return build_problem(parse_calibration_config(text, tmp))


@pytest.mark.slow
def test_inline_term_is_noise_at_the_truth_and_its_gradient_moves_cd(twin):
    """At the true CD the in-line term is one draw of the noise: over 4000 noise draws on
    the simulated in-line accelerations its mean is the closed form
    sum_s [sigma_s^2 / n + (sigma_s^2 (n - 1) / n / (2 RMS_s))^2] / (mean RMS sqrt(8))^2
    (the scatter of each sensor's RMS and its squared bias; Monte-Carlo scatter of the
    mean 0.5 / sqrt(4000) = 0.8 %), and the record's own value is the closed form times
    about chi^2_8 / 8. The gradient in log CD at CD = 1.0 matches central differences; the
    noise check perturbs the in-line accelerations with the record's levels."""
    tmp_path, path, record = twin
    run = record.runs[0]
    sigma = np.asarray(run.noise_std["acceleration_il"])
    problem = _problem(tmp_path, path)
    batch = problem.batches[0]
    data = jax.tree.map(lambda x: x[0], batch.data)
    assert data.rms_il.shape == (8,) and problem.n_residuals == 8
    weights = np.asarray(data.weights)
    assert weights[FLEXIBLE_TERMS.index(INLINE_TERM)] == 1.0 and weights.sum() == 1.0

    # the simulated in-line accelerations at the truth
    params = problem.parameters
    truth = {"drag_normal": jnp.array([CD_TRUE])}
    hydro = params.hydrodynamics(problem.base_hydrodynamics, truth)
    lift = params.lift_fields(truth)

    @eqx.filter_jit
    def simulate(models, datas):
        def one(model, d):
            return simulate_flexible_channels(
                with_coefficients(model, hydro, lift), d, batch.settings
            )

        return jax.vmap(one)(models, datas)

    obs = jax.tree.map(lambda x: x[0], simulate(batch.models, batch.data))
    valid = np.asarray(data.mask)[:, None] * np.asarray(data.valid_il)
    n = valid.sum(0)
    assert np.all(n == 76)  # 1.5 s .. 3.0 s at 0.02 s
    sim_il = np.asarray(obs["acceleration_il"])
    rms_clean = _rms(sim_il, valid)
    scale = np.mean(np.asarray(data.rms_il)) * np.sqrt(8)
    closed = np.sum(sigma**2 / n + (sigma**2 * (n - 1) / n / (2 * rms_clean)) ** 2) / scale**2

    # the loss at the truth is this run's in-line term, from the record's samples
    lg = loss_and_grad(problem)
    theta_truth = np.log([CD_TRUE])
    value = float(lg(theta_truth)[0])
    measured = np.nan_to_num(run.acceleration_il[(run.time >= 1.5 - 1e-9)]) * valid[:76]
    by_hand = np.sum(((rms_clean - _rms(measured, valid[:76])) / scale) ** 2)
    assert value == pytest.approx(by_hand, rel=1e-6)

    @jax.jit
    def term_draws(key):
        def one(k):
            e = jax.random.normal(k, data.measured_il.shape) * sigma * valid
            ref = with_flexible_measured(
                data, data.measured_cf, data.measured_tension, inline=sim_il * valid + e
            )
            r = flexible_observation_residuals(
                obs["acceleration_cf"],
                obs["axial_tension"],
                data,
                ref,
                inline=obs["acceleration_il"],
            )
            return jnp.sum(r**2)

        return jax.vmap(one)(jax.random.split(key, DRAWS))

    mc = float(np.mean(np.asarray(term_draws(jax.random.PRNGKey(4)))))
    print(
        f"in-line term at the truth: record {value:.4e}, mean of {DRAWS} draws {mc:.4e}, "
        f"closed form {closed:.4e}"
    )
    assert mc == pytest.approx(closed, rel=0.04)  # 5 times the Monte-Carlo scatter
    assert 0.11 < value / closed < 3.3  # chi^2_8 / 8 between its 0.1 % and 99.9 % points

    # the in-line term sets CD: far above the noise at CD = 1.0, its gradient exact
    theta0 = problem.parameters.initial_theta()
    start, grad = lg(theta0)
    fd = (float(lg(theta0 + FD_STEP)[0]) - float(lg(theta0 - FD_STEP)[0])) / (2 * FD_STEP)
    print(f"CD = {CD_START}: loss {float(start):.4e}, gradient {float(grad[0]):.6e}, FD {fd:.6e}")
    assert float(start) > 100 * closed
    assert float(grad[0]) == pytest.approx(fd, rel=GRAD_RTOL)

    # the noise check perturbs the in-line accelerations with the stated levels
    check = noise_check(problem, {"drag_normal": np.array([CD_TRUE])})
    key = (str(path), "u0.5")
    assert check.noise_sources[key]["acceleration_il"] == "record"
    np.testing.assert_allclose(check.noise_levels[key]["acceleration_il"], sigma, rtol=1e-12)
    # 16 draws over 8 sensors: E_noise scatters by 0.5 / sqrt(16) = 12.5 % (3.2 times it)
    assert check.noise_sum_squares == pytest.approx(closed, rel=0.4)
    assert check.residual_sum_squares == pytest.approx(value, rel=1e-6)
    print(f"noise check: E_noise {check.noise_sum_squares:.4e}, rho {check.ratio:.3f}")
    # and the fitted file's /fit/noise carries the per-sensor levels in m/s2
    with h5py.File(tmp_path / "noise.h5", "w") as f:
        _write_noise(f.create_group("fit"), check)
    with h5py.File(tmp_path / "noise.h5", "r") as f:
        ds = f["fit/noise/run_0/acceleration_il"]
        assert ds.shape == (8,) and ds.attrs["units"] == "m/s2"
        assert ds.attrs["source"] == "record"
        np.testing.assert_allclose(ds[()], sigma, rtol=1e-12)
        assert f["fit/noise/run_0"].attrs["run"] == "u0.5"


@pytest.mark.slow
def test_fit_on_the_inline_term_alone_recovers_cd(twin):
    """Levenberg-Marquardt on the in-line RMS profile alone, from CD = 1.0, recovers the
    true CD = 1.2: the noise moves it by about sqrt(E_noise) / |dr / d ln CD| = 0.004 / 3.7,
    0.1 %, and the solver tolerance (1e-6) far less; 1 % is ten times that."""
    tmp, path, _ = twin
    extra = """
[calibration.optimizer]
method = "levenberg_marquardt"
iterations = 15
tolerance = 1e-10
"""
    result = fit(_problem(tmp, path, extra), progress=False)
    cd = float(result.values["drag_normal"][0])
    print(f"in-line fit: CD = {cd:.5f} in {result.iterations} iterations")
    assert cd == pytest.approx(CD_TRUE, rel=0.01)
