"""The in-line acceleration term ``rms_amplitude_il`` of flexible-riser runs, on a twin.

A tiny riser (8 segments, 8 biaxial accelerometers, one 3 s tow at 0.5 m/s, 2 % noise of
each channel's RMS, stated in the record) is synthesised once; the loss uses the in-line
term alone and fits CD, which sets the in-line response (the drag of the relative flow,
whose magnitude the cross-flow motion modulates at twice the shedding frequency). The
twin is slow: the riser is simulated (one loss-and-gradient compile, one forward solve,
the noise check's solve).
"""

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax.calibration import (
    build_problem,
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
    simulate_flexible_channels,
    with_flexible_measured,
)
from vivjax.calibration._losses import with_coefficients
from vivjax.calibration._output import _write_noise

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


@pytest.mark.slow
def test_inline_term_is_noise_at_the_truth_and_its_gradient_moves_cd(tmp_path):
    """At the true CD the in-line term is one draw of the noise: over 4000 noise draws on
    the simulated in-line accelerations its mean is the closed form
    sum_s [sigma_s^2 / n + (sigma_s^2 (n - 1) / n / (2 RMS_s))^2] / (mean RMS sqrt(8))^2
    (the scatter of each sensor's RMS and its squared bias; Monte-Carlo scatter of the
    mean 0.5 / sqrt(4000) = 0.8 %), and the record's own value is the closed form times
    about chi^2_8 / 8. The gradient in log CD at CD = 1.0 matches central differences; the
    noise check perturbs the in-line accelerations with the record's levels."""
    path = tmp_path / "inline.h5"
    record = synthesize_record(SYNTH)
    write_record(path, record)
    run = record.runs[0]
    sigma = np.asarray(run.noise_std["acceleration_il"])
    problem = build_problem(
        parse_calibration_config(f'[calibration]\nrecords = ["{path}"]\n' + BODY, tmp_path)
    )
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
