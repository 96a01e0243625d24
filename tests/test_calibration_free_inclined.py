"""Twins of the rigid-cylinder record types free in two directions (``cf_il``) and inclined.

The cf_il twin synthesises a cylinder on springs in x and y with a Strouhal lift model of a
known seed, fits CD, CM and CL back from the four channels and checks that the uncertainty
flags CDt, on which no residual of a cylinder normal to the flow depends. The inclined tests
check the set-up against the cross-flow (independence) principle in closed form and fit a
table with an inclination axis from runs at three inclinations.
"""

import math

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

from vivjax._io.records import ModelInfo, Record, RecordError, Run, read_record  # noqa: E402
from vivjax._solvers.simulate import initial_state  # noqa: E402
from vivjax.calibration import (  # noqa: E402
    build_problem,
    fit,
    parse_calibration_config,
    synthesize_record,
    write_record,
)
from vivjax.calibration._covariance import fit_uncertainty, per_key  # noqa: E402
from vivjax.calibration._setups import (  # noqa: E402
    SetupError,
    hydrodynamic_force,
    observe,
    rigid_cylinder_model,
)

RHO, NU, D, L, MASS = 1000.0, 1.0e-6, 0.325, 6.3, 520.0

# --- free in x and y (cf_il): CD, CM, CL back, CDt flagged ---------------------------------

CF_IL_TRUE = {"drag_normal": 1.1, "added_mass_normal": 0.9, "lift": 0.5}
LIFT_MODEL = {"model": "strouhal", "seed": 3}


def cf_il_synth(runs, noise=0.02, seed=5):
    return {
        "seed": seed,
        "noise": noise,
        "duration": 3.0,
        "sample_interval": 0.02,
        "model": {
            "diameter": D,
            "length": L,
            "mass": MASS,
            "dof": "cf_il",
            "stiffness_cf": 4000.0,
            "stiffness_il": 9000.0,
            "damping_ratio_cf": 0.01,
            "damping_ratio_il": 0.02,
        },
        "environment": {"water_density": RHO, "kinematic_viscosity": NU},
        "hydrodynamics": {**CF_IL_TRUE, "strouhal": 0.2, "lift_model": LIFT_MODEL},
        "runs": runs,
    }


CF_IL_BODY = """
[calibration.hydrodynamics]
strouhal = 0.2
[calibration.hydrodynamics.lift_model]
model = "strouhal"
seed = 3
[calibration.parameters.drag_normal]
initial = 0.8
bounds = [0.1, 3.0]
[calibration.parameters.added_mass_normal]
initial = 1.2
bounds = [0.1, 3.0]
[calibration.parameters.lift]
initial = 0.35
bounds = [0.01, 2.0]
[calibration.parameters.drag_tangential]
initial = 0.02
bounds = [0.0, 1.0]
[calibration.simulation]
rtol = 1e-9
atol = 1e-11
[calibration.loss]
terms = ["time_series"]
[calibration.optimizer]
method = "levenberg_marquardt"
iterations = 12
tolerance = 1e-12
"""


@pytest.fixture(scope="module")
def cf_il(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cf_il")
    runs = [{"name": "u0.4", "tow_speed": 0.4}, {"name": "u0.7", "tow_speed": 0.7}]
    path = tmp / "cf_il.h5"
    write_record(path, synthesize_record(cf_il_synth(runs)))
    text = f'[calibration]\nrecords = ["{path}"]\n' + CF_IL_BODY
    return path, build_problem(parse_calibration_config(text, tmp))


@pytest.mark.slow
def test_cf_il_record_moves_in_both_directions(cf_il):
    """The synthetic record is a free 2-DOF test: all four channels, and both
    displacements move (the in-line one pushed downstream by the mean drag)."""
    path, _ = cf_il
    record = read_record(path)
    assert record.model.dof == "cf_il"
    for run in record.runs:
        assert set(run.measured) == {
            "displacement_cf",
            "displacement_il",
            "force_drag",
            "force_lift",
        }
        x, y = run.displacement_il, run.displacement_cf
        assert np.max(x) > 0.5 * np.max(run.force_drag) / 9000.0  # towards the static offset
        assert np.std(y) > 1e-3 * D


@pytest.mark.slow
def test_cf_il_twin_recovers_cd_cm_cl_and_flags_cdt(cf_il):
    _, problem = cf_il
    result = fit(problem, progress=False)
    for key, truth in CF_IL_TRUE.items():
        assert float(result.values[key][0]) == pytest.approx(truth, rel=0.03), key
    u = fit_uncertainty(problem, result.values)
    identified = per_key(problem, u.identified, True)
    assert {k: bool(v[0]) for k, v in identified.items()} == {
        "drag_normal": True,
        "added_mass_normal": True,
        "lift": True,
        "drag_tangential": False,
    }
    assert "not identified: drag_tangential (no residual depends on it)" in u.warnings
    sd = per_key(problem, u.standard_deviations, np.nan)
    for key, truth in CF_IL_TRUE.items():
        assert 0.0 < sd[key][0] < 0.03 * truth, key
        assert abs(result.values[key][0] - truth) < 5.0 * sd[key][0] + 1e-3, key


# --- inclined cylinders: the record attribute, the set-up, a table with an inclination axis --

INCLINATION_GRID = (0.0, 20.0, 40.0)  # the table axis: theta from normal flow, deg
CD_INCLINED = (1.15, 1.0, 0.85)  # truth at the inclinations above


def inclined_record(runs, dof="fixed") -> Record:
    info = ModelInfo(diameter=D, length=L, mass=MASS, dof=dof)
    return Record("rigid_cylinder", "test", "", info, RHO, NU, tuple(runs))


def test_inclination_round_trips_and_bad_values_are_one_line(tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    run = Run(name="u1", time=t, tow_speed=1.0, inclination_deg=30, force_drag=np.ones(11))
    path = tmp_path / "incl.h5"
    write_record(path, inclined_record([run]))
    back = read_record(path)
    assert back.runs[0].inclination_deg == 30.0 and back == inclined_record([run])
    with h5py.File(path, "r+") as f:
        f["runs/u1"].attrs["inclination_deg"] = 90.0
    with pytest.raises(RecordError) as info:
        read_record(path)
    assert info.value.problems == (
        "/runs/u1: attribute 'inclination_deg' must be >= 0 and < 90, got 90.0",
    )
    synth = cf_il_synth([{"name": "u1", "tow_speed": 1.0, "inclination_deg": -5.0}])
    with pytest.raises(Exception) as info:
        synthesize_record(synth)
    (line,) = info.value.problems
    assert "synth.runs.0.inclination_deg" in line and "-5" in line


@eqx.filter_jit
def forces(model, state):
    """The observed channels at t = 0 and the whole hydrodynamic force (N)."""
    states = jax.tree.map(lambda x: x[None], state)
    return observe(model, jnp.zeros(1), states), hydrodynamic_force(model, 0.0, state)


def test_inclined_fixed_cylinder_drag_follows_the_cross_flow_principle(tmp_path):
    """Fixed cylinder inclined by theta in steady uniform flow U: by the independence
    (cross-flow) principle the normal force is 0.5 rho CD D L (U cos theta)^2 along the
    normal part of the flow, with CD read at the inclination theta; the tangential
    drag 0.5 rho CDt pi D L (U sin theta)^2 acts along the axis. Their x and z components
    in closed form; the lift direction stays +y."""
    from vivjax._io.tables import save_tables
    from vivjax._physics.coefficients import CoefficientTable

    table = CoefficientTable(
        ("reynolds", "inclination_deg"),
        (np.array([1e5, 1e7]), np.array(INCLINATION_GRID)),
        np.array([CD_INCLINED, CD_INCLINED]),
        "test",
        "drag_normal",
    )
    save_tables(tmp_path / "cd.h5", {"drag_normal": table})
    cdt, speed = 0.04, 1.3
    hydro = {"drag_normal": str(tmp_path / "cd.h5"), "drag_tangential": cdt}
    t = np.linspace(0.0, 1.0, 11)
    for theta, cd in zip(INCLINATION_GRID, CD_INCLINED, strict=True):
        run = Run(name="u", time=t, tow_speed=speed, inclination_deg=theta)
        (model,), notes = rigid_cylinder_model(inclined_record([run]), [run], hydro)
        anchor = np.asarray(model.boundary.anchor)
        axis = (anchor[1] - anchor[0]) / L
        c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
        np.testing.assert_allclose(axis, [s, 0.0, c], atol=1e-14)
        assert anchor[1, 2] == -1.0 and notes[0]["inclination_deg"] == theta
        state = initial_state(model, model.boundary.anchor)
        obs, force = forces(model, state)
        q = 0.5 * RHO * D * L * speed**2
        normal = q * cd * c**2  # the normal force 0.5 rho CD D L (U cos theta)^2
        tangential = q * cdt * math.pi * s**2
        assert float(obs["force_drag"][0]) == pytest.approx(normal * c + tangential * s, rel=1e-9)
        assert float(obs["force_lift"][0]) == pytest.approx(0.0, abs=1e-9 * q)
        assert force[2] == pytest.approx(-normal * s + tangential * c, rel=1e-9, abs=1e-9 * q)


def inclined_campaign(tmp, thetas, name):
    """A fixed-cylinder record with runs at the inclinations ``thetas`` whose normal
    Reynolds numbers U cos(theta) D / nu are the table's grid points, made by vivjax
    synth from the truth table CD(Re, inclination)."""
    from vivjax._io.tables import save_tables
    from vivjax._physics.coefficients import CoefficientTable

    truth = CoefficientTable(
        ("reynolds", "inclination_deg"),
        (np.array(REYNOLDS), np.array(INCLINATION_GRID)),
        np.array([CD_INCLINED, [1.05 * v for v in CD_INCLINED]]),
        "truth",
        "drag_normal",
    )
    save_tables(tmp / "truth.h5", {"drag_normal": truth})
    runs = []
    for theta in thetas:
        for re in REYNOLDS:
            u = re * NU / D / math.cos(math.radians(theta))
            for repeat in "ab":  # two tows per point: degrees of freedom for the error bars
                name = f"re{re:.0e}_th{theta:g}{repeat}"
                runs.append({"name": name, "tow_speed": u, "inclination_deg": theta})
    synth = {
        "seed": 11,
        "noise": 0.02,
        "duration": 1.0,
        "sample_interval": 0.02,
        "channels": ["force_drag"],
        "model": {"diameter": D, "length": L, "mass": MASS, "dof": "fixed"},
        "environment": {"water_density": RHO, "kinematic_viscosity": NU},
        "hydrodynamics": {"drag_normal": "truth.h5"},
        "runs": runs,
    }
    path = tmp / f"{name}.h5"
    write_record(path, synthesize_record(synth, tmp))
    text = mean_drag_config([f'"{path}"'], "inclination_deg", INCLINATION_GRID)
    return truth, build_problem(parse_calibration_config(text, tmp))


def mean_drag_config(records, axis: str, grid) -> str:
    """A calibration config fitting CD(Re, ``axis``) on ``grid`` to the mean drag of
    ``records`` (quoted paths) by Levenberg-Marquardt."""
    return f"""
[calibration]
records = [{", ".join(records)}]
[calibration.parameters.drag_normal]
reynolds = [{", ".join(f"{r:g}" for r in REYNOLDS)}]
{axis} = [{", ".join(f"{a:g}" for a in grid)}]
initial = 1.0
bounds = [0.05, 3.0]
[calibration.loss]
terms = ["mean_drag"]
[calibration.optimizer]
method = "levenberg_marquardt"
iterations = 20
tolerance = 1e-12
"""


REYNOLDS = (2.0e5, 4.0e5)


@pytest.mark.slow
def test_inclined_twin_recovers_cd_on_the_inclination_axis(tmp_path):
    truth, problem = inclined_campaign(tmp_path, (0.0, 20.0, 40.0), "inclined")
    result = fit(problem, progress=False)
    fitted = np.asarray(result.values["drag_normal"]).reshape(len(REYNOLDS), -1)
    np.testing.assert_allclose(fitted, np.asarray(truth.values), rtol=0.03)
    u = fit_uncertainty(problem, result.values)
    assert u.identified.all() and u.warnings == ()
    sd = np.sqrt(np.diag(u.covariance)).reshape(fitted.shape)
    assert np.all(sd < 0.03 * fitted)
    assert np.all(np.abs(fitted - np.asarray(truth.values)) < 5.0 * sd + 1e-3)


@pytest.mark.slow
def test_normal_flow_record_flags_the_inclination_axis(tmp_path):
    """Runs in normal flow only: the table is read at the inclination 0 deg, so no
    residual depends on its entries at 20 and 40 deg; the uncertainty says so."""
    truth, problem = inclined_campaign(tmp_path, (0.0,), "normal")
    result = fit(problem, progress=False)
    fitted = np.asarray(result.values["drag_normal"]).reshape(len(REYNOLDS), -1)
    np.testing.assert_allclose(fitted[:, 0], np.asarray(truth.values)[:, 0], rtol=0.03)
    u = fit_uncertainty(problem, result.values)
    assert u.identified.reshape(len(REYNOLDS), -1).tolist() == [[True, False, False]] * 2
    assert "not identified: drag_normal[0, 1] (no residual depends on it)" in u.warnings
    assert "not identified: drag_normal[0, 2] (no residual depends on it)" in u.warnings


def test_inclined_cf_il_run_is_refused_in_one_line():
    t = np.linspace(0.0, 1.0, 11)
    run = Run(name="u1", time=t, tow_speed=1.0, inclination_deg=15.0)
    info = ModelInfo(
        diameter=D,
        length=L,
        mass=MASS,
        dof="cf_il",
        stiffness_cf=4000.0,
        stiffness_il=9000.0,
        damping_ratio_cf=0.01,
        damping_ratio_il=0.01,
    )
    record = Record("rigid_cylinder", "test", "", info, RHO, NU, (run,))
    with pytest.raises(SetupError) as err:
        rigid_cylinder_model(record, record.runs)
    assert str(err.value).startswith("run 'u1': inclination_deg = 15 with dof 'cf_il'")
    assert "\n" not in str(err.value)


# --- turbulence intensity: the query point of a table's turbulence_intensity axis ----------

TI_GRID = (0.0, 0.05, 0.1)


@pytest.mark.slow
def test_turbulence_intensity_campaign_recovers_cd_on_its_axis(tmp_path):
    """One fixed-cylinder record per turbulence intensity (the record's /model attribute),
    made by vivjax synth from a truth table CD(Re, TI); the records together fit the table
    back, each constraining its own point of the TI axis."""
    from vivjax._io.tables import save_tables
    from vivjax._physics.coefficients import CoefficientTable

    values = np.array([[1.2, 1.1, 0.95], [1.0, 0.8, 0.6]])  # CD falls with TI
    truth = CoefficientTable(
        ("reynolds", "turbulence_intensity"),
        (np.array(REYNOLDS), np.array(TI_GRID)),
        values,
        "truth",
        "drag_normal",
    )
    save_tables(tmp_path / "truth.h5", {"drag_normal": truth})
    names = []
    for k, ti in enumerate(TI_GRID):
        runs = [
            {"name": f"re{re:.0e}{rep}", "tow_speed": re * NU / D}
            for re in REYNOLDS
            for rep in "ab"
        ]
        synth = {
            "seed": 20 + k,
            "noise": 0.02,
            "duration": 1.0,
            "sample_interval": 0.02,
            "channels": ["force_drag"],
            "model": {
                "diameter": D,
                "length": L,
                "mass": MASS,
                "dof": "fixed",
                "turbulence_intensity": ti,
            },
            "environment": {"water_density": RHO, "kinematic_viscosity": NU},
            "hydrodynamics": {"drag_normal": "truth.h5"},
            "runs": runs,
        }
        write_record(tmp_path / f"ti{k}.h5", synthesize_record(synth, tmp_path))
        names.append(f'"{tmp_path / f"ti{k}.h5"}"')
    text = mean_drag_config(names, "turbulence_intensity", TI_GRID)
    problem = build_problem(parse_calibration_config(text, tmp_path))
    result = fit(problem, progress=False)
    fitted = np.asarray(result.values["drag_normal"]).reshape(values.shape)
    np.testing.assert_allclose(fitted, values, rtol=0.03)
    u = fit_uncertainty(problem, result.values)
    assert u.identified.all()


def test_shipped_inclined_campaign_is_the_cross_flow_principle_of_its_truth():
    """calibration/rigid_cylinder/fixed_inclined.h5 (run_campaign.py --case fixed_inclined):
    each run's mean drag is 0.5 rho CD D L (U cos theta)^2 cos theta, CD the truth table's
    at the normal Re and the inclination theta, within its 2 % noise; the runs' normal
    Re are the fitted table's grid."""
    import tomllib
    from pathlib import Path

    from vivjax._io.tables import load_table

    here = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder"
    record = read_record(here / "fixed_inclined.h5")
    truth = load_table(here / "truth_cd_inclined.h5", "drag_normal")
    grid = tomllib.loads((here / "calibrate_fixed_inclined.toml").read_text())
    grid = grid["calibration"]["parameters"]["drag_normal"]
    assert sorted({run.inclination_deg for run in record.runs}) == [0.0, 20.0, 40.0]
    for run in record.runs:
        theta = math.radians(run.inclination_deg)
        normal = run.tow_speed * math.cos(theta)
        re = normal * D / NU
        assert min(abs(re / g - 1.0) for g in grid["reynolds"]) < 1e-9
        cd = float(truth(re, inclination_deg=run.inclination_deg))
        drag = 0.5 * RHO * cd * D * L * normal**2 * math.cos(theta)
        n = run.force_drag.size
        assert np.mean(run.force_drag) == pytest.approx(drag, rel=5 * 0.02 / math.sqrt(n))
