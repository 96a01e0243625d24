"""The noise check of flexible-riser runs: every channel the flexible loss uses is perturbed.

- closed forms of E_noise for the RMS terms (accelerations, strain, tracking) and the mean
  terms (tension, in-line deflection) on a run with missing samples, by Monte Carlo over
  the measured side alone (no simulation);
- a run without strain and tracking gets the draws of the cross-flow and tension check;
- a twin with strain gauges and tracking targets and stated noise gives rho near 1 at the
  true coefficients, and a record made with another CD gives the warning (slow: the
  riser is simulated).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.records import Run
from vivjax.calibration import (
    build_problem,
    noise_check,
    parse_calibration_config,
    synthesize_record,
    write_record,
)
from vivjax.calibration._flexible_residuals import (
    FLEXIBLE_TERMS,
    flexible_observation_residuals,
    make_flexible_run_data,
    with_flexible_measured,
)
from vivjax.calibration._modal import modal_projector, sine_mode_shapes
from vivjax.calibration._noise import (
    FLEXIBLE_NOISE_CHANNELS,
    NOISE_FACTOR,
    WARNING,
    _flexible_changes,
)
from vivjax.calibration._setups import gauge_operator, interpolation_matrix

D, L = 0.04, 8.5
SENSORS = np.linspace(0.85, 7.65, 8)
GAUGES = np.array([1.7, 3.4, 4.25, 5.1, 6.8])
TARGETS = np.array([2.125, 4.25, 6.375])
NODES = np.linspace(0.0, L, 9)  # an 8-segment riser
NT, DT = 200, 0.02
# noise of each channel over its RMS: small, so that the O(sigma^2 / RMS^2) remainder of
# the RMS closed form (below 0.2 %) is far inside the Monte-Carlo tolerance
REL = 0.03


def _field(points, a1, a2, t, offset=0.0):
    """Two standing waves (2 and 3.1 Hz, modes 1 and 3) on the points, plus an offset."""
    return (
        offset
        + a1 * np.sin(2 * np.pi * 2.0 * t)[:, None] * np.sin(np.pi * points / L)
        + a2 * np.sin(2 * np.pi * 3.1 * t + 0.3)[:, None] * np.sin(3 * np.pi * points / L)
    )


def _run_and_data():
    """A measured run with every flexible channel (NaN holes in one accelerometer, one
    gauge and one target), its FlexibleRunData with all terms on, and a 'simulated' side."""
    t = np.arange(NT) * DT
    acc = _field(SENSORS, 1.0, 0.4, t)
    strain = _field(GAUGES, 2e-5, 1e-5, t)
    track_cf = _field(TARGETS, 0.02, 0.008, t)
    track_il = _field(TARGETS, 0.004, 0.002, t, offset=0.05 * np.sin(np.pi * TARGETS / L))
    tension = 600.0 + 5.0 * np.sin(2 * np.pi * 4.0 * t)
    acc[10:30, 2] = np.nan
    strain[50:90, 4] = np.nan  # 40 missing
    track_cf[5:25, 1] = np.nan
    track_il[100:160, 0] = np.nan
    run = Run(
        "u0.5",
        t,
        tow_speed=0.5,
        acceleration_cf=acc,
        axial_tension=tension,
        strain=strain,
        tracking_cf=track_cf,
        tracking_il=track_il,
    )
    from vivjax._io.records import ModelInfo, Record
    from vivjax.calibration._setups import flexible_riser_model

    info = ModelInfo(
        diameter=D,
        length=L,
        mass_per_length=2.0,
        bending_stiffness=30.0,
        axial_stiffness=5.0e6,
        top_tension=600.0,
        sensor_arc_length=SENSORS,
        gauge_arc_length=GAUGES,
        gauge_angle=np.full(GAUGES.size, 0.5 * np.pi),
        tracking_arc_length=TARGETS,
    )
    record = Record("flexible_riser", "tank", "test", info, 1000.0, 1e-6, (run,))
    model = flexible_riser_model(record, record.runs, segments=8)[0][0]
    s = np.asarray(model.arc_length)
    data = make_flexible_run_data(
        run,
        interpolation_matrix(s, SENSORS),
        modal_projector(sine_mode_shapes(SENSORS, L, 4)),
        weights={term: 1.0 for term in FLEXIBLE_TERMS},
        gauges=gauge_operator(model, GAUGES, np.full(GAUGES.size, 0.5 * np.pi), 0.5 * D),
        target_weights=interpolation_matrix(s, TARGETS),
        f_low=0.5,
    )
    obs = {
        "acceleration_cf": jnp.asarray(np.nan_to_num(_field(SENSORS, 1.1, 0.3, t))),
        "axial_tension": jnp.asarray(tension + 3.0),
        "strain": jnp.asarray(_field(GAUGES, 2.2e-5, 0.8e-5, t)),
        "tracking_cf": jnp.asarray(_field(TARGETS, 0.021, 0.007, t)),
        "tracking_il": jnp.asarray(np.nan_to_num(track_il) * 1.05),
    }
    return run, data, obs


@pytest.fixture(scope="module")
def flexible_run():
    return _run_and_data()


_changes = jax.jit(_flexible_changes, static_argnums=4)
DRAWS = 4000  # E_noise to sqrt(2 / 4000) = 2.2 % at most; one compile for every call


def _slices(data):
    """The parts of the flexible residual vector, by term."""
    sizes = [
        data.rms.size,
        1,
        data.modal.size,
        data.psd.size,
        1,
        data.rms_strain.size,
        data.rms_track.size,
        data.rms_track.size,
    ]
    edges = np.cumsum([0, *sizes])
    return {t: slice(a, b) for t, a, b in zip(FLEXIBLE_TERMS, edges[:-1], edges[1:], strict=True)}


def _rms_closed_form(sigma, rms, count):
    """E[(RMS(x + e) - RMS(x))^2] for white e of std sigma over `count` samples, about the
    mean: the linear part sigma^2 / n (the scatter of <x, e> / RMS) plus the square of the
    bias sigma^2 (n - 1) / n / (2 RMS), to O(sigma^2 / RMS^2) relative (delta method)."""
    return sigma**2 / count + (sigma**2 * (count - 1) / count / (2.0 * rms)) ** 2


def test_noise_of_every_flexible_channel_matches_the_closed_forms(flexible_run):
    """E_noise of each term, from 4000 draws, against its closed form: the RMS terms
    (accelerations, strain, tracking_cf) per point sigma^2 / n plus the squared bias,
    over the squared normalisation (mean RMS sqrt(points))^2; the means (tension,
    tracking_il) sigma^2 / n over theirs, exact. n is each point's own count of valid
    samples (NaN holes). Monte-Carlo scatter of E: at most sqrt(2 / 4000) = 2.2 %."""
    _, data, obs = flexible_run
    fields = (f.name for f in dataclasses.fields(data) if f.name != "gauges")
    d = {name: np.asarray(getattr(data, name)) for name in fields}
    n = {
        "cf": d["valid_cf"].sum(0),
        "strain": d["valid_strain"].sum(0),
        "tcf": d["valid_track_cf"].sum(0),
        "til": d["valid_track_il"].sum(0),
    }
    sigma = (
        REL * d["rms"],
        np.asarray(5.0 * REL),
        REL * d["rms_strain"],
        REL * d["rms_track"],
        np.full(TARGETS.size, REL * 0.05),
    )
    draws = DRAWS
    _, dr = _changes(obs, data, tuple(jnp.asarray(s) for s in sigma), jax.random.PRNGKey(1), draws)
    e = np.mean(np.asarray(dr) ** 2, axis=0)
    parts = _slices(data)

    def scale(values):
        return np.mean(values) * np.sqrt(values.size)

    expected = {
        "rms_amplitude": np.sum(_rms_closed_form(sigma[0], d["rms"], n["cf"]))
        / scale(d["rms"]) ** 2,
        "mean_tension": float(sigma[1]) ** 2 / NT / float(d["mean_tension"]) ** 2,
        "rms_strain": np.sum(_rms_closed_form(sigma[2], d["rms_strain"], n["strain"]))
        / scale(d["rms_strain"]) ** 2,
        "rms_displacement": np.sum(_rms_closed_form(sigma[3], d["rms_track"], n["tcf"]))
        / scale(d["rms_track"]) ** 2,
        "mean_deflection": np.sum(sigma[4] ** 2 / n["til"]) / scale(np.abs(d["mean_track"])) ** 2,
    }
    for term, value in expected.items():
        got = float(np.sum(e[parts[term]]))
        print(f"{term}: E_noise {got:.4e}, closed form {value:.4e}")
        assert got == pytest.approx(value, rel=0.07), term
    # per gauge, over its own samples (the one with 40 missing scatters more); 2.2 %
    # Monte-Carlo scatter each
    per_gauge = e[parts["rms_strain"]] * scale(d["rms_strain"]) ** 2
    closed = _rms_closed_form(sigma[2], d["rms_strain"], n["strain"])
    np.testing.assert_allclose(per_gauge, closed, rtol=0.1)
    per_sample = closed / sigma[2] ** 2
    assert n["strain"][4] == NT - 40 and per_sample[4] > 1.2 * per_sample[3]
    # noise of one channel moves only the terms of that channel
    zero = tuple(jnp.zeros_like(jnp.asarray(s)) for s in sigma)
    only_strain = (*zero[:2], jnp.asarray(sigma[2]), *zero[3:])
    _, dr = _changes(obs, data, only_strain, jax.random.PRNGKey(2), DRAWS)
    # (the others change by round-off only: the statistics recomputed in another program)
    moved = np.flatnonzero(np.max(np.abs(np.asarray(dr)), axis=0) > 1e-12)
    assert set(moved) == set(range(parts["rms_strain"].start, parts["rms_strain"].stop))


def test_without_strain_and_tracking_noise_the_cross_flow_and_tension_draws_stay(
    flexible_run,
):
    """Strain and tracking noise come from a key of their own: the cross-flow and tension
    noise of each draw are those of the two keys split from it, as in a check of those two
    channels alone (a record without strain or tracking gets its former draws)."""
    _, data, obs = flexible_run
    sigma = (0.01 * np.asarray(data.rms), np.asarray(0.5), *(np.zeros(n) for n in (5, 3, 3)))
    sigma = tuple(jnp.asarray(s) for s in sigma)
    key = jax.random.PRNGKey(7)
    _, dr = _changes(obs, data, sigma, key, DRAWS)

    @jax.jit
    def two_channel_draws(obs, data, s_cf, s_t, key):
        strain, tracking = obs["strain"], (obs["tracking_cf"], obs["tracking_il"])
        cf, tension = obs["acceleration_cf"], obs["axial_tension"]
        r0 = flexible_observation_residuals(cf, tension, data, strain=strain, tracking=tracking)

        def change(kk):
            k1, k2 = jax.random.split(kk)
            e_cf = jax.random.normal(k1, data.measured_cf.shape) * s_cf * data.mask[:, None]
            e_t = jax.random.normal(k2, data.measured_tension.shape) * s_t * data.mask
            ref = with_flexible_measured(data, data.measured_cf + e_cf, data.measured_tension + e_t)
            r = flexible_observation_residuals(cf, tension, data, ref, strain, tracking)
            return r - r0

        return jax.vmap(change)(jax.random.split(key, DRAWS))

    expected = np.asarray(two_channel_draws(obs, data, sigma[0], sigma[1], key))
    assert np.max(np.abs(expected)) > 1e-4
    np.testing.assert_allclose(np.asarray(dr), expected, rtol=1e-10, atol=1e-15)
    assert FLEXIBLE_NOISE_CHANNELS[:2] == ("acceleration_cf", "axial_tension")


# --- twin -----------------------------------------------------------------------------------

SYNTH = {
    "kind": "flexible_riser",
    "seed": 3,
    "noise": 0.02,
    "duration": 3.0,
    "sample_interval": 0.02,
    "segments": 8,
    "rtol": 1e-8,
    "atol": 1e-10,
    "channels": ["acceleration_cf", "axial_tension", "strain", "tracking_cf", "tracking_il"],
    "model": {
        "diameter": D,
        "length": L,
        "mass_per_length": 2.0,
        "bending_stiffness": 30.0,
        "axial_stiffness": 5.0e6,
        "top_tension": 600.0,
        "sensor_arc_length": SENSORS.tolist(),
        "gauge_arc_length": GAUGES.tolist(),
        "gauge_angle": [0.5 * np.pi] * GAUGES.size,
        "tracking_arc_length": TARGETS.tolist(),
    },
    "hydrodynamics": {
        "lift": 0.6,
        "drag_normal": 1.2,
        "strouhal": 0.2,
        "lift_model": {"model": "strouhal", "seed": 1, "phases": "correlated"},
    },
    "runs": [{"name": "u0.5", "tow_speed": 0.5}, {"name": "u0.6", "tow_speed": 0.6}],
}

BODY = """
[calibration.model]
segments = 8
modes = 4
[calibration.hydrodynamics]
strouhal = 0.2
drag_normal = 1.2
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
terms = ["rms_amplitude", "rms_strain", "rms_displacement", "mean_deflection"]
"""


def _config(path, tmp):
    return parse_calibration_config(f'[calibration]\nrecords = ["{path}"]\n' + BODY, tmp)


@pytest.mark.slow
def test_strain_and_tracking_twin_is_noise_and_another_cd_is_not(tmp_path):
    """At the true CL the residuals of 2 runs x (8 + 5 + 3 + 3) = 38 points are one draw of
    the noise: rho = 1 within its scatter 1 / sqrt(2 n) = 0.11 (band 0.7 .. 1.3: 2.6
    times it; 16 draws add sqrt(1 / (2 n 16)) = 3 %). With the levels estimated from the
    record there is no warning either. The same runs with CD = 1.5 move the mean deflection
    far beyond the noise: rho > 1.5 and the warning."""
    path = tmp_path / "twin.h5"
    record = synthesize_record(SYNTH)
    write_record(path, record)
    truth = {"lift": np.array([0.6])}
    check = noise_check(build_problem(_config(path, tmp_path)), truth)
    sources = check.noise_sources[(str(path), "u0.5")]
    assert sources == {name: "record" for name in FLEXIBLE_NOISE_CHANNELS}
    assert 0.7 <= check.ratio <= 1.3 and check.explained, check.ratio

    bare = tmp_path / "bare.h5"  # no noise_std: every level estimated from the record
    runs = tuple(dataclasses.replace(r, noise_std=None) for r in record.runs)
    write_record(bare, dataclasses.replace(record, runs=runs))
    estimated = noise_check(build_problem(_config(bare, tmp_path)), truth)
    assert set(estimated.noise_sources[(str(bare), "u0.6")].values()) == {"estimated"}
    assert estimated.noise_sources[(str(bare), "u0.6")].keys() == set(FLEXIBLE_NOISE_CHANNELS)
    # levels from 76 samples (about 19 ordinates each: 1.4 / sqrt(19) = 32 % in variance
    # per column) and, in the faster run, response power above half the Nyquist frequency
    # at some accelerometers (an estimate on the high side): no warning all the same
    assert estimated.explained, estimated.ratio

    other = tmp_path / "other.h5"
    hydro = {**SYNTH["hydrodynamics"], "drag_normal": 1.5}
    write_record(other, synthesize_record({**SYNTH, "hydrodynamics": hydro}))
    misfit = noise_check(build_problem(_config(other, tmp_path)), truth)
    assert misfit.ratio > NOISE_FACTOR and not misfit.explained
    assert WARNING in misfit.message
    print(
        f"rho: stated {check.ratio:.3f}, estimated {estimated.ratio:.3f}, CD 1.5 {misfit.ratio:.3g}"
    )
