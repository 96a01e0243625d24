"""Strain gauges on flexible risers, missing samples and excluded sensors.

- the simulated bending strain of a pinned riser bent into its first mode shape against the
  closed form and the finite-difference curvature (sign convention included);
- the record schema of gauges and strain;
- NaN samples and sensors left out by name never enter a flexible loss term;
- a twin (8 segments, 3 s) recovers CL from RMS strains alone (slow).
"""

import dataclasses

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.records import ModelInfo, Record, Run, read_record, validate_record
from vivjax.calibration import (
    build_problem,
    fit,
    parse_calibration_config,
    synthesize_record,
    write_record,
)
from vivjax.calibration._losses import (
    flexible_observation_residuals,
    make_flexible_run_data,
    with_flexible_measured,
)
from vivjax.calibration._modal import modal_projector, sine_mode_shapes
from vivjax.calibration._setups import (
    bending_strain,
    flexible_riser_model,
    gauge_operator,
    interpolation_matrix,
)

D, L, M, EI, T_TOP = 0.04, 8.5, 2.0, 30.0, 600.0
EA_STIFF = 5.0e9  # axial strain T / EA ~ 1e-7: unstretched and stretched arc lengths agree
SENSORS = list(np.linspace(0.85, 7.65, 8))
GAUGES = [1.7, 3.4, 4.25, 5.1, 6.8]
CL_TRUE = 0.6


def flexible_record(ea=EA_STIFF, gauges=True, runs=()) -> Record:
    extra = {}
    if gauges:
        extra = dict(
            gauge_arc_length=np.array(GAUGES),
            gauge_angle=np.full(len(GAUGES), 0.5 * np.pi),
        )
    info = ModelInfo(
        diameter=D,
        length=L,
        mass_per_length=M,
        bending_stiffness=EI,
        axial_stiffness=ea,
        top_tension=T_TOP,
        sensor_arc_length=np.array(SENSORS),
        **extra,
    )
    runs = runs or (Run(name="u0.5", time=np.arange(10) * 0.1, tow_speed=0.5),)
    return Record("flexible_riser", "tank", "test", info, 1000.0, 1e-6, tuple(runs))


# --- strain from curvature ----------------------------------------------------------------


def bent_model(segments=32):
    record = flexible_record()
    model = flexible_riser_model(record, record.runs, segments=segments)[0][0]
    s = np.asarray(model.arc_length)
    return model, s


def test_strain_of_first_mode_shape_equals_r_times_curvature():
    """y(s) = a sin(pi s / L) (pinned string, first mode): at a gauge on the +y side
    (theta = 90 deg) eps = -r y''(s) = r a (pi / L)^2 sin(pi s / L) > 0, tension on the
    convex side of the bow; on the -y side the opposite; at the nodes the simulated strain
    is -r times the finite-difference second derivative of the node positions."""
    model, s = bent_model()
    a = 1e-4 * L
    r = np.array(model.boundary.anchor)
    r[:, 1] += a * np.sin(np.pi * s / L)
    radius = 0.5 * D

    # gauges at the interior nodes: the finite-difference curvature (uniform spacing)
    h = s[1] - s[0]
    y = r[:, 1]
    fd = (y[2:] - 2.0 * y[1:-1] + y[:-2]) / h**2
    nodes = gauge_operator(model, s[1:-1], np.full(s.size - 2, 0.5 * np.pi), radius)
    eps = np.asarray(bending_strain(model, jnp.asarray(r), nodes))
    np.testing.assert_allclose(eps, -radius * fd, rtol=1e-5, atol=1e-12 * radius / L**2)

    # gauges anywhere: the closed form, to the O(h^2) errors of the second difference,
    # (pi h / L)^2 / 12, and of linear interpolation between joints, (pi h / L)^2 / 8
    arc = np.array(GAUGES)
    up = gauge_operator(model, arc, np.full(arc.size, 0.5 * np.pi), radius)
    down = gauge_operator(model, arc, np.full(arc.size, -0.5 * np.pi), radius)
    side = gauge_operator(model, arc, np.zeros(arc.size), radius)
    exact = radius * a * (np.pi / L) ** 2 * np.sin(np.pi * arc / L)
    bound = (np.pi * h / L) ** 2 * (1.0 / 12.0 + 1.0 / 8.0) + 1e-5
    eps_up = np.asarray(bending_strain(model, jnp.asarray(r), up))
    np.testing.assert_allclose(eps_up, exact, rtol=bound)
    assert np.all(eps_up > 0)
    np.testing.assert_allclose(np.asarray(bending_strain(model, jnp.asarray(r), down)), -eps_up)
    # a cross-flow bow does not strain the in-line fibre (theta = 0, neutral axis)
    assert np.max(np.abs(np.asarray(bending_strain(model, jnp.asarray(r), side)))) < (
        1e-9 * exact.max()
    )


def test_strain_around_the_section_of_a_biaxial_bow():
    """x = b sin(pi s / L), y = a sin(pi s / L): the curvature vector (-y'', x'') on
    (e1, e2) = (+x, +y) gives eps(theta) = -r (x'' cos theta + y'' sin theta) for the
    fibre at r (cos theta, sin theta): largest on the outside of the combined bow."""
    model, s = bent_model()
    a, b = 1e-4 * L, -0.6e-4 * L
    r = np.array(model.boundary.anchor)
    r[:, 0] += b * np.sin(np.pi * s / L)
    r[:, 1] += a * np.sin(np.pi * s / L)
    theta = np.linspace(0.0, 2.0 * np.pi, 9)[:-1]
    arc = np.full(theta.size, 4.25)  # mid-span, a node of the 32-segment model
    radius = 0.3 * D
    eps = np.asarray(
        bending_strain(model, jnp.asarray(r), gauge_operator(model, arc, theta, radius))
    )
    k = (np.pi / L) ** 2
    exact = radius * k * (b * np.cos(theta) + a * np.sin(theta))
    h = s[1] - s[0]
    np.testing.assert_allclose(eps, exact, rtol=0, atol=(np.pi * h / L) ** 2 * np.abs(exact).max())
    assert np.argmax(eps) == np.argmax(exact)


# --- record schema --------------------------------------------------------------------------


def test_record_with_gauges_and_strain_round_trips(tmp_path):
    nt = 10
    strain = np.random.default_rng(0).normal(size=(nt, len(GAUGES))) * 1e-5
    acc = np.zeros((nt, len(SENSORS)))
    acc[3, 2] = np.nan  # a missing sample
    run = Run(
        name="u0.5",
        time=np.arange(nt) * 0.1,
        tow_speed=0.5,
        acceleration_cf=acc,
        strain=strain,
    )
    record = flexible_record(runs=(run,))
    record = dataclasses.replace(
        record, model=dataclasses.replace(record.model, gauge_radius=np.full(5, 0.018))
    )
    write_record(tmp_path / "r.h5", record)
    assert read_record(tmp_path / "r.h5") == record
    with h5py.File(tmp_path / "r.h5") as f:
        assert f["runs/u0.5/strain"].attrs["units"] == "1"
        assert f["model/gauge_angle"].attrs["units"] == "rad"
        assert f["model/gauge_radius"].attrs["units"] == "m"
    assert read_record(tmp_path / "r.h5").model.gauge_radii().tolist() == [0.018] * 5
    assert flexible_record().model.gauge_radii().tolist() == [0.5 * D] * 5


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda f: f["model"].__delitem__("gauge_angle"),
            "/model/gauge_angle: missing dataset (strain gauge angle from in-line towards "
            "cross-flow; strain gauges need it)",
        ),
        (
            lambda f: f["model/gauge_arc_length"].__setitem__(1, 9.0),
            "/model/gauge_arc_length: 1 arc length(s) outside [0, length] = [0, 8.5] m, "
            "first 9.0 at index 1",
        ),
        (
            lambda f: (
                f["model"]
                .create_dataset("gauge_radius", data=[0.02, 0.0, 0.02, 0.02, 0.02])
                .attrs.__setitem__("units", "m")
            ),
            "/model/gauge_radius: 1 radius (radii) <= 0, first 0.0 at index 1",
        ),
        (
            lambda f: f["model/gauge_angle"].attrs.__setitem__("units", "deg"),
            "/model/gauge_angle: units 'deg', expected 'rad'",
        ),
        (
            lambda f: (
                f["runs/u0.5"].__delitem__("strain"),
                f["runs/u0.5"].create_dataset("strain", data=np.zeros((10, 4))),
                f["runs/u0.5/strain"].attrs.__setitem__("units", "1"),
            ),
            "/runs/u0.5/strain: expected shape (nt, n_gauges) = (10, 5), got (10, 4)",
        ),
        (
            lambda f: (
                f["model"].__delitem__("gauge_angle"),
                f["model"].__delitem__("gauge_arc_length"),
            ),
            "/runs/u0.5/strain: strain without gauges: /model needs gauge_arc_length and "
            "gauge_angle",
        ),
        (
            lambda f: f["runs/u0.5/strain"].__setitem__((2, 1), np.inf),
            "/runs/u0.5/strain: contains 1 inf value(s), first at index (2, 1)",
        ),
    ],
)
def test_bad_gauges_are_one_line_each(tmp_path, edit, message):
    run = Run(name="u0.5", time=np.arange(10) * 0.1, tow_speed=0.5, strain=np.zeros((10, 5)))
    path = tmp_path / "r.h5"
    write_record(path, flexible_record(runs=(run,)))
    with h5py.File(path, "r+") as f:
        edit(f)
    assert validate_record(path) == [message]


def test_nan_samples_of_accelerations_and_strain_are_valid():
    acc = np.ones((10, len(SENSORS)))
    acc[4, 0] = np.nan
    strain = np.ones((10, len(GAUGES)))
    strain[:, 3] = np.nan
    run = Run("u0.5", np.arange(10) * 0.1, tow_speed=0.5, acceleration_cf=acc, strain=strain)
    from vivjax._io.records import _check_tree, _tree_from_record

    tree, problems = _tree_from_record(flexible_record(runs=(run,)))
    assert problems == [] and _check_tree(tree) == []


# --- missing samples and excluded sensors -------------------------------------------------


def _loss_inputs(seed=0, nt=120):
    """A measured run (two modes at 2 and 3.1 Hz on 8 accelerometers, strains at 5 gauges)
    and a 'simulated' one (other amplitudes), on the 8-segment model."""
    rng = np.random.default_rng(seed)
    t = np.arange(nt) * 0.02
    s, g = np.asarray(SENSORS), np.asarray(GAUGES)

    def field(points, a1, a2):
        return a1 * np.sin(2 * np.pi * 2.0 * t)[:, None] * np.sin(np.pi * points / L) + (
            a2 * np.sin(2 * np.pi * 3.1 * t + 0.3)[:, None] * np.sin(3 * np.pi * points / L)
        )

    meas = field(s, 1.0, 0.4) + 0.01 * rng.normal(size=(nt, s.size))
    strain = field(g, 2e-5, 1e-5)
    sim = field(s, 1.2, 0.3)
    sim_strain = field(g, 2.4e-5, 0.7e-5)
    record = flexible_record(ea=5.0e6)
    model = flexible_riser_model(record, record.runs, segments=8)[0][0]
    weights = interpolation_matrix(np.asarray(model.arc_length), s)
    gauges = gauge_operator(model, g, np.full(g.size, 0.5 * np.pi), 0.5 * D)
    return t, meas, strain, sim, sim_strain, weights, gauges


TERMS_ALL = {
    "rms_amplitude": 1.0,
    "frequency": 1.0,
    "modal_amplitude": 1.0,
    "psd": 1.0,
    "rms_strain": 1.0,
}


def _data(t, acc, strain, weights, gauges, projector, **kw):
    run = Run("u", t, tow_speed=0.5, acceleration_cf=acc, strain=strain)
    return make_flexible_run_data(
        run, weights, projector, weights=TERMS_ALL, gauges=gauges, f_low=0.5, **kw
    )


def test_nan_samples_are_masked_in_every_flexible_term():
    """NaN samples in one accelerometer and one gauge give the loss of the clean record
    with exactly those samples taken out of its masks; the per-sensor RMS is NumPy's
    nanstd of the column; the simulated values at those samples do not matter."""
    t, meas, strain, sim, sim_strain, weights, gauges = _loss_inputs()
    projector = modal_projector(sine_mode_shapes(np.asarray(SENSORS), L, 4))
    holes = [5, 6, 7, 40, 41, 90]
    acc_nan, strain_nan = meas.copy(), strain.copy()
    acc_nan[holes, 2] = np.nan
    strain_nan[holes[:3], 4] = np.nan
    data_nan = _data(t, acc_nan, strain_nan, weights, gauges, projector)
    assert np.all(np.isfinite(np.asarray(data_nan.measured_cf)))

    clean = _data(t, meas, strain, weights, gauges, projector)
    valid_cf = np.asarray(clean.valid_cf).copy()
    valid_cf[holes, 2] = 0.0
    valid_st = np.asarray(clean.valid_strain).copy()
    valid_st[holes[:3], 4] = 0.0
    # the frequency bands come from the measured spectrum: take those of the masked data
    ref = eqx.tree_at(
        lambda d: (d.valid_cf, d.valid_strain, d.freq_grid, d.psd_grid, d.f_low),
        clean,
        (
            jnp.asarray(valid_cf),
            jnp.asarray(valid_st),
            data_nan.freq_grid,
            data_nan.psd_grid,
            data_nan.f_low,
        ),
    )
    ref = with_flexible_measured(ref, ref.measured_cf, ref.measured_tension)
    from vivjax.calibration._losses import strain_statistics

    ref = eqx.tree_at(lambda d: d.rms_strain, ref, strain_statistics(ref.measured_strain, ref))

    kept = np.delete(meas[:, 2], holes)
    assert float(data_nan.rms[2]) == pytest.approx(np.std(kept), rel=1e-12)
    assert float(data_nan.rms_strain[4]) == pytest.approx(np.nanstd(strain_nan[:, 4]), rel=1e-12)

    @eqx.filter_jit
    def residuals(data, sim_cf, sim_st):
        return flexible_observation_residuals(sim_cf, jnp.zeros(t.size), data, strain=sim_st)

    def res(data, sim_cf, sim_st):
        return np.asarray(residuals(data, jnp.asarray(sim_cf), jnp.asarray(sim_st)))

    r_nan, r_ref = res(data_nan, sim, sim_strain), res(ref, sim, sim_strain)
    assert np.all(np.isfinite(r_nan)) and np.sum(r_nan**2) > 1e-3
    np.testing.assert_allclose(r_nan, r_ref, rtol=1e-10, atol=1e-14)
    sim_other = sim.copy()
    sim_other[holes, 2] = 1e3
    np.testing.assert_allclose(res(data_nan, sim_other, sim_strain), r_nan, rtol=1e-10, atol=1e-14)


def test_excluded_sensors_do_not_enter_the_loss():
    """With a3 and g2 left out, changing what they measured or what is simulated at them
    changes no residual; every other sensor still counts."""
    t, meas, strain, sim, sim_strain, weights, gauges = _loss_inputs()
    shapes = sine_mode_shapes(np.asarray(SENSORS), L, 4)
    on = np.ones(len(SENSORS))
    on[2] = 0.0
    gauge_on = np.ones(len(GAUGES))
    gauge_on[1] = 0.0
    projector = np.zeros((4, len(SENSORS)))
    projector[:, on > 0] = modal_projector(shapes[:, on > 0])

    def res(acc, st, sim_cf, sim_st):
        data = _data(t, acc, st, weights, gauges, projector, sensor_on=on, gauge_on=gauge_on)
        return np.asarray(
            flexible_observation_residuals(
                jnp.asarray(sim_cf), jnp.zeros(t.size), data, strain=jnp.asarray(sim_st)
            )
        )

    base = res(meas, strain, sim, sim_strain)
    acc2, st2, sim2, sim_st2 = meas.copy(), strain.copy(), sim.copy(), sim_strain.copy()
    acc2[:, 2] *= 7.0
    st2[:, 1] *= 5.0
    sim2[:, 2] = 3.0
    sim_st2[:, 1] = 1e-3
    np.testing.assert_allclose(res(acc2, st2, sim2, sim_st2), base, rtol=1e-10, atol=1e-14)
    acc3 = meas.copy()
    acc3[:, 4] *= 7.0
    assert np.max(np.abs(res(acc3, strain, sim, sim_strain) - base)) > 1e-3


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
    "model": {
        "diameter": D,
        "length": L,
        "mass_per_length": M,
        "bending_stiffness": EI,
        "axial_stiffness": 5.0e6,
        "top_tension": T_TOP,
        "sensor_arc_length": SENSORS,
        "gauge_arc_length": GAUGES,
        "gauge_angle": [0.5 * np.pi] * len(GAUGES),
    },
    "hydrodynamics": {
        "lift": CL_TRUE,
        "strouhal": 0.2,
        "lift_model": {"model": "strouhal", "seed": 1, "phases": "correlated"},
    },
    "runs": [{"name": "u0.5", "tow_speed": 0.5}],
}

BODY = """
[calibration.model]
segments = 8
modes = 4
[calibration.hydrodynamics]
strouhal = 0.2
lift_model = {model = "strouhal", seed = 1, phases = "correlated"}
[calibration.parameters.lift]
initial = 0.42
[calibration.data]
window = [1.5, 3.0]
warmup = 1.5
EXCLUDE
[calibration.simulation]
rtol = 1e-6
atol = 1e-8
[calibration.loss]
terms = ["rms_strain"]
[calibration.optimizer]
method = "levenberg_marquardt"
iterations = 15
tolerance = 1e-6
"""


@pytest.fixture(scope="module")
def gauge_record(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("gauges")
    record = synthesize_record(SYNTH)
    path = tmp / "gauges.h5"
    write_record(path, record)
    return record, path, tmp


def _config(path, tmp, exclude=""):
    text = f'[calibration]\nrecords = ["{path}"]\n' + BODY.replace("EXCLUDE", exclude)
    return parse_calibration_config(text, tmp)


def test_synthesized_strain_matches_the_gauges(gauge_record):
    record, _, _ = gauge_record
    run = record.runs[0]
    assert run.strain.shape == (run.time.size, len(GAUGES))
    assert min(run.noise_std["strain"]) > 0
    # f_shedding = St U / D = 2.5 Hz; strain ~ r kappa ~ r A (n pi / L)^2: of order 1e-5
    rms = np.std(run.strain[run.time > 1.5], axis=0)
    assert np.all(rms > 1e-7) and np.all(rms < 1e-3)


def test_exclude_sensors_by_name(gauge_record):
    _, path, tmp = gauge_record
    problem = build_problem(_config(path, tmp, 'exclude_sensors = ["a3", "g2"]'))
    data = problem.batches[0].data
    np.testing.assert_array_equal(np.asarray(data.sensor_on)[0], [1, 1, 0, 1, 1, 1, 1, 1])
    assert not np.any(np.asarray(data.valid_strain)[0][:, 1])
    assert np.all(np.asarray(data.valid_strain)[0][:, [0, 2, 3, 4]].any(axis=0))
    with pytest.raises(ValueError, match=r"'a9' is not a sensor of the record \(a1 .. a8, g1"):
        build_problem(_config(path, tmp, 'exclude_sensors = ["a9"]'))


@pytest.mark.slow
def test_strain_gauge_twin_recovers_cl(gauge_record):
    _, path, tmp = gauge_record
    result = fit(build_problem(_config(path, tmp)), progress=False)
    assert float(result.values["lift"][0]) == pytest.approx(CL_TRUE, rel=0.03)


# --- optical tracking -----------------------------------------------------------------------


def test_tracking_of_a_bent_riser_is_its_displacement_at_the_targets():
    """Targets at arc lengths s_k read the node displacement from the rest shape,
    interpolated linearly: for x = b sin(pi s / L), y = a sin(pi s / L) the closed form
    to the interpolation error (pi h / L)^2 / 8, exact at the nodes."""
    from vivjax._solvers.simulate import initial_state

    model, s = bent_model()
    a, b = 0.02, -0.01
    r = np.array(model.boundary.anchor)
    r[:, 0] += b * np.sin(np.pi * s / L)
    r[:, 1] += a * np.sin(np.pi * s / L)
    targets = np.concatenate([np.array(GAUGES), s[[3, 16]]])
    tw = jnp.asarray(interpolation_matrix(np.asarray(model.arc_length), targets))
    state = initial_state(model, jnp.asarray(r))
    states = jax.tree.map(lambda x: x[None], state)
    sw = jnp.asarray(interpolation_matrix(np.asarray(model.arc_length), np.asarray(SENSORS)))
    from vivjax.calibration._setups import observe_flexible

    obs = observe_flexible(model, jnp.zeros(1), states, sw, None, tw)
    shape = np.sin(np.pi * targets / L)
    h = s[1] - s[0]
    tol = (np.pi * h / L) ** 2 / 8.0
    np.testing.assert_allclose(np.asarray(obs["tracking_cf"])[0], a * shape, rtol=tol)
    np.testing.assert_allclose(np.asarray(obs["tracking_il"])[0], b * shape, rtol=tol)
    np.testing.assert_allclose(np.asarray(obs["tracking_cf"])[0, -2:], a * shape[-2:], rtol=1e-12)


def test_record_with_tracking_round_trips_and_needs_targets(tmp_path):
    nt = 10
    run = Run(
        "u0.5",
        np.arange(nt) * 0.1,
        tow_speed=0.5,
        tracking_cf=np.zeros((nt, 3)),
        tracking_il=np.full((nt, 3), np.nan),
    )
    record = flexible_record(gauges=False, runs=(run,))
    record = dataclasses.replace(
        record,
        model=dataclasses.replace(record.model, tracking_arc_length=np.array([2.0, 4.0, 6.0])),
    )
    write_record(tmp_path / "r.h5", record)
    assert read_record(tmp_path / "r.h5") == record
    with h5py.File(tmp_path / "r.h5", "r+") as f:
        assert f["runs/u0.5/tracking_cf"].attrs["units"] == "m"
        del f["model/tracking_arc_length"]
    assert validate_record(tmp_path / "r.h5") == [
        "/runs/u0.5/tracking_cf: tracking without targets: /model needs tracking_arc_length",
        "/runs/u0.5/tracking_il: tracking without targets: /model needs tracking_arc_length",
    ]


@pytest.mark.slow
def test_tracking_twin_recovers_cd_from_the_mean_deflection(tmp_path):
    """The mean in-line deflection at 3 tracking targets fits CD = 1.2 from 0.9."""
    synth = {
        **SYNTH,
        "model": {**SYNTH["model"], "tracking_arc_length": [2.125, 4.25, 6.375]},
        "hydrodynamics": {**SYNTH["hydrodynamics"], "drag_normal": 1.2},
    }
    path = tmp_path / "tracked.h5"
    write_record(path, synthesize_record(synth))
    body = BODY.replace("EXCLUDE", "").replace(
        "[calibration.parameters.lift]\ninitial = 0.42",
        "[calibration.parameters.drag_normal]\ninitial = 0.9",
    )
    body = body.replace('terms = ["rms_strain"]', 'terms = ["mean_deflection"]')
    body = body.replace("strouhal = 0.2\n", "strouhal = 0.2\nlift = 0.6\n", 1)
    cfg = parse_calibration_config(f'[calibration]\nrecords = ["{path}"]\n' + body, tmp_path)
    result = fit(build_problem(cfg), progress=False)
    assert float(result.values["drag_normal"][0]) == pytest.approx(1.2, rel=0.03)
