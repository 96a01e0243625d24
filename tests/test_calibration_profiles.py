"""Current profiles instead of tow speeds in calibration records: the set-ups, the loss,
``vivjax synth`` and a flexible-riser twin in sheared and stepped currents.

The loss comparisons use kinematic forced runs (no solve) with made-up measurements."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.config import dict_to_toml
from vivjax._solvers.simulate import initial_state
from vivjax.calibration import (
    CalibrationConfigError,
    ModelInfo,
    Record,
    Run,
    SetupError,
    build_problem,
    fit,
    flexible_riser_model,
    hydrodynamic_force,
    noise_check,
    parse_calibration_config,
    read_record,
    rigid_cylinder_model,
    write_record,
)
from vivjax.calibration import _commands as commands
from vivjax.calibration._problem import compiled, theta_residuals
from vivjax.calibration._synth import current_profile, validate_synth_table

RHO, NU = 1000.0, 1.0e-6
D, L = 0.1, 1.0
BODY = """
[calibration.parameters.drag_normal]
initial = 0.8
[calibration.parameters.added_mass_normal]
initial = 1.2
[calibration.loss]
terms = ["time_series", "mean_drag"]
"""


def forced_record(flows) -> Record:
    """Two forced runs with made-up measurements (the loss only has to be evaluated);
    ``flows`` per run: a tow speed or a current profile."""
    t = np.arange(60) * 0.05
    runs = []
    for i, flow in enumerate(flows):
        speed = {"tow_speed": flow} if np.ndim(flow) == 0 else {"current_profile": flow}
        runs.append(
            Run(
                f"r{i}",
                t,
                forced_motion_cf=0.05 * np.sin(2 * np.pi * t / (1.0 + i)),
                force_drag=2.0 + 0.3 * np.cos(4 * np.pi * t / (1.0 + i)),
                force_lift=3.0 * np.sin(2 * np.pi * t / (1.0 + i) + 0.3),
                **speed,
            )
        )
    model = ModelInfo(diameter=D, length=L, mass=10.0, dof="forced_cf")
    return Record("rigid_cylinder", "test", "", model, RHO, NU, tuple(runs))


def loss_of(tmp, name, record):
    path = tmp / f"{name}.h5"
    write_record(path, record)
    text = f'[calibration]\nrecords = ["{path}"]\n' + BODY
    problem = build_problem(parse_calibration_config(text, tmp))
    theta = problem.parameters.initial_theta() + np.array([0.1, -0.2])
    params = problem.parameters

    def make():  # one compiled function for problems of one parameter set (and shapes)
        return eqx.filter_jit(lambda theta, arrays: theta_residuals(theta, arrays, params, 0.0))

    residuals = compiled(problem, "test_profile_residuals", make)
    return np.asarray(residuals(theta, (problem.base_hydrodynamics, problem.batches)))


def test_uniform_profile_gives_the_loss_of_the_same_tow_speed(tmp_path):
    towed = loss_of(tmp_path, "towed", forced_record([0.4, 0.9]))
    one_level = loss_of(tmp_path, "one", forced_record([[[0.0, 0.4]], [[0.0, 0.9]]]))
    assert np.sum(towed**2) > 0.1
    # a profile of one level is the same model, bit for bit
    np.testing.assert_array_equal(towed, one_level)
    # a tow speed next to a three-level uniform profile: its table is padded to three
    # levels of one speed, and the profile's interpolation gives the speed exactly
    mixed = loss_of(tmp_path, "mixed", forced_record([0.4, [[0.0, 0.9], [0.5, 0.9], [3.0, 0.9]]]))
    np.testing.assert_allclose(mixed, towed, rtol=1e-12, atol=1e-15)


def test_fixed_cylinder_in_shear_feels_the_drag_of_the_speed_at_its_midpoint():
    """The one segment spans depths 1 to 2 m (top 1 m below the surface); in a linear
    profile from 1.2 m/s at the surface to 0 at 8 m its midpoint (1.5 m) sees
    U = 1.2 (1 - 1.5 / 8) = 0.975 m/s, and the drag is 1/2 rho CD D L U^2."""
    t = np.arange(8) * 0.1
    run = Run("shear", t, current_profile=[[0.0, 1.2], [8.0, 0.0]], force_drag=np.ones(8))
    info = ModelInfo(diameter=D, length=L, mass=10.0, dof="fixed")
    record = Record("rigid_cylinder", "", "", info, RHO, NU, (run,))
    (model,), (note,) = rigid_cylinder_model(record, [run], {"drag_normal": 1.1})
    u = 1.2 * (1.0 - 1.5 / 8.0)
    assert note["speed_max"] == pytest.approx(u, rel=1e-12)
    assert note["reynolds"] == pytest.approx(u * D / NU, rel=1e-12)
    assert note["tow_speed"] is None
    state = initial_state(model, model.boundary.anchor)
    force = np.asarray(eqx.filter_jit(hydrodynamic_force)(model, jnp.asarray(0.3), state))
    assert force[0] == pytest.approx(0.5 * RHO * 1.1 * D * L * u**2, rel=1e-12)
    assert abs(force[1]) < 1e-12


def synth_runs(*runs):
    return {
        "model": {"diameter": D, "length": L, "mass": 10.0, "dof": "fixed"},
        "hydrodynamics": {},
        "runs": list(runs),
    }


def test_synth_runs_take_uniform_linear_and_tabulated_currents():
    s = validate_synth_table(
        synth_runs(
            {"name": "a", "current": {"profile": "uniform", "surface_speed": 0.5}},
            {"name": "b", "current": {"profile": "linear", "surface_speed": 0.5, "zero_depth": 4}},
            {
                "name": "c",
                "current": {"profile": "table", "depths": [0, 2, 2.01, 6], "speeds": [1, 1, 0, 0]},
            },
        )
    )
    profiles = [current_profile(r["current"]) for r in s["runs"]]
    np.testing.assert_array_equal(profiles[0], [[0.0, 0.5]])
    np.testing.assert_array_equal(profiles[1], [[0.0, 0.5], [4.0, 0.0]])
    np.testing.assert_array_equal(profiles[2], [[0, 1], [2, 1], [2.01, 0], [6, 0]])
    assert all(r["tow_speed"] is None for r in s["runs"])
    bad = [
        ({"name": "x", "tow_speed": 1.0, "current": {"profile": "uniform", "surface_speed": 1}},
         "synth.runs.0: both tow_speed and current.profile given"),
        ({"name": "x"}, "synth.runs.0: neither tow_speed nor current.profile given"),
        ({"name": "x", "current": {"profile": "linear", "surface_speed": 1.0}},
         "synth.runs.0.current.zero_depth: required when profile = 'linear'"),
        ({"name": "x", "current": {"profile": "table", "depths": [0, 1], "speeds": [1.0]}},
         "synth.runs.0.current.speeds: 1 speeds for 2 depths (one per depth)"),
        ({"name": "x", "current": {"profile": "table", "depths": [1, 0], "speeds": [1, 1]}},
         "synth.runs.0.current.depths = [1.0, 0.0]: must be strictly increasing"),
    ]  # fmt: skip
    for run, line in bad:
        with pytest.raises(CalibrationConfigError) as info:
            validate_synth_table(synth_runs(run))
        assert str(info.value).splitlines()[-1].startswith(line), str(info.value)


FLEX = {
    "diameter": 0.04,
    "length": 8.5,
    "mass_per_length": 2.0,
    "bending_stiffness": 30.0,
    "axial_stiffness": 5.0e6,
    "top_tension": 600.0,
    "sensor_arc_length": [float(s) for s in np.linspace(0.85, 7.65, 8)],
}


def test_horizontal_riser_refuses_a_profile_that_varies_with_depth():
    t = np.arange(8) * 0.1
    acc = np.zeros((8, 8))
    runs = [
        Run("flat", t, current_profile=[[0.0, 0.5], [9.0, 0.5]], acceleration_cf=acc),
        Run("shear", t, current_profile=[[0.0, 0.5], [9.0, 0.0]], acceleration_cf=acc),
    ]
    record = Record("flexible_riser", "", "", ModelInfo(**FLEX), RHO, NU, tuple(runs))
    models, notes = flexible_riser_model(record, runs[:1], segments=4, orientation="horizontal")
    assert notes[0]["speed_max"] == pytest.approx(0.5)
    with pytest.raises(SetupError, match="run 'shear': a current profile that varies with depth"):
        flexible_riser_model(record, runs, segments=4, orientation="horizontal")
    # vertical: the riser spans depths 1 to 9.5 m, so the segments see different speeds
    models, _ = flexible_riser_model(record, runs, segments=4)
    assert np.asarray(models[1].environment.current.speeds).tolist() == [0.5, 0.0]


CL_TRUE = 0.6
SYNTH = {
    "kind": "flexible_riser",
    "seed": 3,
    "noise": 0.02,
    "duration": 3.0,
    "sample_interval": 0.02,
    "segments": 8,
    "rtol": 1e-8,
    "atol": 1e-10,
    "model": FLEX,
    "hydrodynamics": {
        "lift": CL_TRUE,
        "strouhal": 0.2,
        "lift_model": {"model": "strouhal", "seed": 1, "phases": "correlated"},
    },
    "runs": [
        {"name": "shear", "current": {"profile": "linear", "surface_speed": 0.7, "zero_depth": 12}},
        {
            "name": "step",
            "current": {
                "profile": "table",
                "depths": [0, 5, 5.2, 12],
                "speeds": [0.6, 0.6, 0.2, 0.2],
            },
        },
    ],
}
FLEX_BODY = """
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
method = "levenberg_marquardt"
iterations = 8
tolerance = 1e-6
"""


@pytest.mark.slow
def test_flexible_twin_in_sheared_and_stepped_currents_recovers_cl(tmp_path, capsys):
    """`vivjax synth` writes the runs' current profiles; the fit from CL = 0.42 finds the
    true 0.6 within 3 % (2 % noise), and its residuals are those of the noise."""
    synth = tmp_path / "synth.toml"
    synth.write_text(dict_to_toml({"synth": SYNTH}))
    record_path = tmp_path / "sheared.h5"
    assert commands.synth_main(synth, record_path) == 0
    record = read_record(record_path)
    np.testing.assert_array_equal(record.run("shear").current_profile, [[0, 0.7], [12, 0]])
    assert record.run("step").tow_speed is None
    assert len(record.run("step").noise_std["acceleration_cf"]) == 8
    text = f'[calibration]\nrecords = ["{record_path}"]\n' + FLEX_BODY
    problem = build_problem(parse_calibration_config(text, tmp_path))
    speeds = np.asarray(problem.batches[0].models.environment.current.speeds)
    assert speeds.shape == (2, 4)  # the linear profile padded to the step's four levels
    result = fit(problem, progress=False)
    assert float(result.values["lift"][0]) == pytest.approx(CL_TRUE, rel=0.03)
    assert noise_check(problem, result.values).explained
