"""Twins of the rigid-cylinder record types free in two directions (``cf_il``) and inclined.

The cf_il twin synthesises a cylinder on springs in x and y with a Strouhal lift model of a
known seed, fits CD, CM and CL back from the four channels and checks that the uncertainty
flags CDt, on which no residual of a cylinder normal to the flow depends. The inclined tests
check the set-up against the cross-flow (independence) principle in closed form and fit a
table with an inclination axis from runs at three inclinations.
"""

import math

import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

from vivjax.calibration import (  # noqa: E402
    build_problem,
    fit,
    parse_calibration_config,
    synthesize_record,
    write_record,
)
from vivjax.calibration.covariance import fit_uncertainty, per_key  # noqa: E402
from vivjax.calibration.setups import SetupError, observe, rigid_cylinder_model  # noqa: E402
from vivjax.io.records import ModelInfo, Record, RecordError, Run, read_record  # noqa: E402
from vivjax.physics.dynamics import State  # noqa: E402
from vivjax.solvers.simulate import initial_state  # noqa: E402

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
