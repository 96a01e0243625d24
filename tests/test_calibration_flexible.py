"""Flexible-riser calibration: set-up, observation operators, modal analysis, CL twin.

One tiny riser (8 segments, 8 sensors, 3 s records) is synthesised once per module; the
fit and the gradient checks each compile one loss-and-gradient.
"""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from vivjax.calibration import (
    build_problem,
    fit,
    loss_and_grad,
    parse_calibration_config,
    synthesize_record,
    write_record,
)
from vivjax.calibration._modal import (
    double_integrate,
    modal_amplitudes,
    modal_projector,
    sine_mode_shapes,
)
from vivjax.calibration._setups import flexible_riser_model, interpolation_matrix, top_tension

D, L, M, EI, EA, T_TOP = 0.04, 8.5, 2.0, 30.0, 5.0e6, 600.0
SENSORS = list(np.linspace(0.85, 7.65, 8))
CL_TRUE = 0.6
GRAD_RTOL = 1e-4  # adaptive solve at rtol 1e-6 (FD step 1e-5): observed 4e-7
FD_STEP = 1e-5
HYDRO = {
    "lift": CL_TRUE,
    "strouhal": 0.2,
    "lift_model": {"model": "strouhal", "seed": 1, "phases": "correlated"},
}

SYNTH = {
    "kind": "flexible_riser",
    "seed": 3,
    "noise": 0.02,
    "duration": 3.0,
    "sample_interval": 0.02,
    "segments": 8,
    "rtol": 1e-8,
    "atol": 1e-10,
    "model": {
        "diameter": D,
        "length": L,
        "mass_per_length": M,
        "bending_stiffness": EI,
        "axial_stiffness": EA,
        "top_tension": T_TOP,
        "sensor_arc_length": SENSORS,
    },
    "hydrodynamics": HYDRO,
    "runs": [{"name": "u0.5", "tow_speed": 0.5}],
}

BODY = """
[calibration.model]
segments = 8
modes = 4
[calibration.hydrodynamics]
lift = 0.6
strouhal = 0.2
lift_model = {model = "strouhal", seed = 1, phases = "correlated"}
[calibration.parameters.lift]
initial = 0.42
[calibration.data]
window = [1.5, 3.0]
warmup = 1.5
[calibration.simulation]
rtol = 1e-6
atol = 1e-8
[calibration.loss]
terms = ["rms_amplitude", "modal_amplitude", "psd"]
[calibration.optimizer]
method = "adam"
learning_rate = 0.05
iterations = 60
"""


@pytest.fixture(scope="session")  # shared with a slow test, which runs last
def twin(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("flex")
    record = synthesize_record(SYNTH)
    path = tmp / "flex.h5"
    write_record(path, record)
    cfg = parse_calibration_config(f'[calibration]\nrecords = ["{path}"]\n' + BODY, tmp)
    return record, cfg, build_problem(cfg)


def test_flexible_model_tension_profile_and_sensors(twin):
    record, _, _ = twin
    models, notes = flexible_riser_model(record, record.runs, HYDRO, segments=8)
    model = models[0]
    r = model.boundary.anchor
    assert float(top_tension(model, r, jnp.zeros_like(r))) == pytest.approx(T_TOP, rel=1e-9)
    # the effective tension falls by the submerged weight towards the bottom
    from vivjax._physics.structure import pressure_tension, wall_tension

    t_e = np.asarray(wall_tension(model, r, jnp.zeros_like(r)) + pressure_tension(model, r))
    w = (M - 1000.0 * 0.25 * np.pi * D**2) * 9.80665
    np.testing.assert_allclose(np.diff(t_e), w * L / 8, rtol=1e-6)
    weights = interpolation_matrix(np.asarray(model.arc_length), np.asarray(SENSORS))
    np.testing.assert_allclose(weights @ np.asarray(model.arc_length), SENSORS, rtol=1e-12)
    run = record.runs[0]
    assert run.acceleration_cf.shape == (run.time.size, len(SENSORS))
    assert notes[0]["reynolds"] == pytest.approx(0.5 * D / 1e-6)


def test_modal_projection_recovers_modal_amplitudes():
    t = np.arange(400) * 0.01
    s = np.asarray(SENSORS)
    shapes = sine_mode_shapes(s, L, 4)
    true = np.array([0.0, 0.3, 1.0, 0.05])
    f = np.array([0.8, 1.6, 2.4, 3.2])
    q = true[None] * np.sin(2 * np.pi * f[None] * t[:, None])
    signal = q @ shapes
    amps = modal_amplitudes(
        jnp.asarray(signal), jnp.asarray(modal_projector(shapes)), jnp.ones(t.size)
    )
    np.testing.assert_allclose(np.asarray(amps), true, atol=0.02)
    # double integration in the frequency domain: x = -a / w^2 for a periodic record
    acc = -((2 * np.pi * 2.5) ** 2) * 0.01 * np.sin(2 * np.pi * 2.5 * t)
    x = double_integrate(jnp.asarray(acc)[:, None], jnp.ones(t.size), 0.01, 0.5)
    np.testing.assert_allclose(np.asarray(x)[:, 0], 0.01 * np.sin(2 * np.pi * 2.5 * t), atol=2e-4)


def test_measured_response_is_dominated_by_the_expected_mode(twin):
    _, _, problem = twin
    note = problem.notes[0][0]
    # f_shedding = St U / D = 2.5 Hz; f_n ~ n 0.8 Hz: mode 3 lies nearest, the shedding is
    # symmetric about mid-length only for odd modes, so modes 1 and 3 carry the response
    assert note["dominant_mode"] in (1, 3)
    assert note["modal_amplitude"][1] < 0.1 * note["modal_amplitude"].max()


@pytest.mark.slow
def test_fit_plots_show_the_rms_profile_at_the_fitted_values(twin, tmp_path):
    """At the true CL the simulated RMS accelerations along the riser are the measured
    ones (2 % noise, another solver tolerance); 30 % below it they are lower on average.
    The fit's plots include that profile."""
    from vivjax.calibration import FitResult
    from vivjax.calibration._output import plot_fit, simulated_flexible_statistics

    _, _, problem = twin
    ((names, path, sensors, rms_m, rms_s, _, _),) = simulated_flexible_statistics(
        problem, {"lift": np.array([CL_TRUE])}
    )
    assert names == ("u0.5",) and np.allclose(sensors, SENSORS)
    np.testing.assert_allclose(rms_s, rms_m, rtol=0.05)
    low = simulated_flexible_statistics(problem, {"lift": np.array([0.42])})[0][4]
    assert np.mean(low) < 0.9 * np.mean(rms_s)
    result = FitResult(
        theta=np.log([CL_TRUE]),
        values={"lift": np.array([CL_TRUE])},
        loss_history=np.array([1.0, 0.1]),
        iterations=1,
        converged=True,
        message="",
    )
    written = plot_fit(tmp_path / "plots", problem, result)
    assert tmp_path / "plots" / "flexible_flex.png" in written
    assert (tmp_path / "plots" / "flexible_flex.png").stat().st_size > 10_000


@pytest.mark.slow
def test_free_vibration_cl_twin(twin):
    _, _, problem = twin
    assert problem.batches[0].settings.detach_warmup
    result = fit(problem, progress=False)
    cl = float(result.values["lift"][0])
    assert cl == pytest.approx(CL_TRUE, rel=0.05)
    assert result.loss_history[0] / result.loss_history[-1] >= 100.0


@pytest.mark.slow
def test_statistics_gradient_matches_finite_differences(twin):
    _, cfg, _ = twin
    # the full gradient (warm-up differentiated too) is the derivative of the loss that
    # finite differences see; the detached one leaves out the warm state's sensitivity
    problem = build_problem(dataclasses.replace(cfg, stop_gradient_warmup=False))
    assert not problem.batches[0].settings.detach_warmup
    lg = loss_and_grad(problem)
    theta = problem.parameters.initial_theta()
    value, grad = lg(theta)
    fd = (float(lg(theta + FD_STEP)[0]) - float(lg(theta - FD_STEP)[0])) / (2 * FD_STEP)
    assert float(grad[0]) == pytest.approx(fd, rel=GRAD_RTOL)
    assert float(value) > 0


@pytest.mark.slow
def test_towed_campaign_of_realistic_size_recovers_cl():
    """The shipped towed-riser campaign (4 speeds x 16 accelerometers x 30 s windows, 24
    segments; record by Dopri5 at rtol 1e-8, fit by IMEX Newmark and Levenberg-Marquardt)
    recovers CL = 0.6 from 0.42 within 5 %, and converges by the tolerance."""
    from pathlib import Path

    import h5py

    from vivjax.calibration import load_calibration_config

    folder = Path(__file__).parents[1] / "calibration" / "flexible_riser"
    problem = build_problem(load_calibration_config(folder / "calibrate_towed.toml"))
    with h5py.File(folder / "towed.h5", "r") as f:
        assert f["model/sensor_arc_length"].shape == (16,)
    assert len(problem.run_names[0]) == 4 and problem.config.segments == 24
    assert problem.config.window[1] - problem.config.window[0] >= 30.0
    result = fit(problem, progress=False)
    assert result.converged and not result.failed
    assert float(result.values["lift"][0]) == pytest.approx(CL_TRUE, rel=0.05)
    assert result.loss_history[0] / result.loss_history[-1] >= 1000.0
