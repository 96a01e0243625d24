"""Flexible riser in a sheared current, fitted from strain gauges: the response lift model's
excitation Ce (the excitation curve family) and added mass Ca(A/D, f_hat).

- the curve family: at its default parameters the built-in ``synthetic`` table, and its
  closed-form properties (peak, zero crossing, damping outside the band);
- config rules of the curve parameters (one line each);
- the loss gradient with respect to a Ce table entry and a curve parameter against
  central finite differences (a tiny model, the full derivative through the warm-up);
- the fitted-table file: the curve's table in group ``lift``, Ca in ``added_mass_normal``,
  both read back by a model config;
- the twin of ``calibration/flexible_riser/calibrate_sheared.toml`` (slow): recovery of
  the identified values within 3 %, the Ca entries no run reaches flagged as not
  identified, and the held-out run's RMS strain profile within 10 %.
"""

from pathlib import Path

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.records import ModelInfo, Record, Run, write_record
from vivjax._physics.builtin_tables import (
    EXCITATION_CURVE_DEFAULTS,
    excitation_curve,
    excitation_curve_table,
    excitation_table,
)
from vivjax.calibration import build_problem, parse_calibration_config
from vivjax.calibration._config import CalibrationConfigError
from vivjax.calibration._problem import total_loss

CAMPAIGN = Path(__file__).resolve().parents[1] / "calibration" / "flexible_riser"


# --- the curve family ---------------------------------------------------------------------


def test_curve_at_its_defaults_is_the_builtin_synthetic_table():
    table, builtin = excitation_curve_table(), excitation_table("synthetic")
    for g, h in zip(table.grids, builtin.grids, strict=True):
        np.testing.assert_array_equal(np.asarray(g), np.asarray(h))
    np.testing.assert_allclose(np.asarray(table.values), np.asarray(builtin.values), atol=1e-14)


def test_curve_peak_zero_and_damping_in_closed_form():
    p = dict(
        ce_max=0.7,
        amplitude_peak=0.3,
        amplitude_zero=0.8,
        frequency_centre=0.16,
        frequency_width=0.04,
        damping=0.4,
    )
    ce = lambda a, f: float(excitation_curve(a, f, **p))  # noqa: E731
    assert ce(0.3, 0.16) == pytest.approx(0.7, abs=1e-15)  # the peak, in the band centre
    assert ce(0.8, 0.16) == pytest.approx(0.0, abs=1e-15)  # the zero crossing a_0
    # at A/D = 0: ce_max (1 - (a_p / (a_0 - a_p))^2) = 0.7 (1 - 0.36)
    assert ce(0.0, 0.16) == pytest.approx(0.7 * 0.64, rel=1e-14)
    # far outside the band (b = exp(-100) ~ 4e-44): the damping -c_d A/D
    assert ce(0.5, 0.56) == pytest.approx(-0.4 * 0.5, rel=1e-14)
    # one band half-width off the centre b = 1/e
    b = np.exp(-1.0)
    assert ce(0.5, 0.20) == pytest.approx(b * 0.7 * (1 - 0.16) - (1 - b) * 0.2, rel=1e-14)
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['peak'\]"):
        excitation_curve_table(peak=0.3)


def test_closed_form_curve_is_the_table_at_its_nodes_and_a_model_config_name():
    """``lift_model.excitation = "synthetic_curve"`` is the family in closed form: equal to
    the ``synthetic`` table at the table's nodes, clamped beyond them as the table is."""
    from vivjax._io.build import build_model
    from vivjax._io.config import parse_config
    from vivjax._physics.builtin_tables import ExcitationCurve

    cfg = parse_config(
        """
[riser]
length = 10.0
segments = 2
outer_diameter = 0.04
[riser.bottom]
position = [0.0, 0.0, -10.0]
[riser.top]
position = [0.0, 0.0, 0.0]
[hydrodynamics]
lift_model = {model = "response", excitation = "synthetic_curve"}
"""
    )
    curve = build_model(cfg)[0].lift_model.excitation
    assert isinstance(curve, ExcitationCurve)
    table = excitation_table("synthetic")
    a, f = np.meshgrid(np.asarray(table.grids[1]), np.asarray(table.grids[2]), indexing="ij")
    a, f = jnp.asarray(a.ravel()), jnp.asarray(f.ravel())
    at_nodes = curve(jnp.zeros_like(a), amplitude_ratio=a, frequency_ratio=f)
    np.testing.assert_allclose(at_nodes, np.asarray(table.values).ravel(), atol=1e-14)
    beyond = curve(
        0.0, amplitude_ratio=jnp.array([2.0, -0.1]), frequency_ratio=jnp.array([0.5, 0.0])
    )
    edges = table(
        jnp.zeros(2), amplitude_ratio=jnp.array([2.0, -0.1]), frequency_ratio=jnp.array([0.5, 0.0])
    )
    np.testing.assert_allclose(beyond, edges, atol=1e-14)


# --- config rules ---------------------------------------------------------------------------

RULES = """[calibration]
records = ["x.h5"]
[calibration.hydrodynamics]
lift_model = {model = "MODEL"}
[calibration.parameters.excitation_amplitude_zero]
initial = 0.8
EXTRA
"""


@pytest.mark.parametrize(
    ("model", "extra", "line"),
    [
        (
            "strouhal",
            "",
            "calibration.parameters.excitation_amplitude_zero: needs "
            "calibration.hydrodynamics.lift_model.model = 'response' (it is 'strouhal')",
        ),
        (
            "response",
            "[calibration.parameters.lift]\ninitial = 0.3",
            "calibration.parameters.excitation_amplitude_zero: the excitation curve's table "
            "is written to group 'lift' of the fitted-table file, as is "
            "calibration.parameters.lift; fit one of them",
        ),
        (
            "response",
            "[calibration.parameters.excitation_ce_max]\nreynolds = [1e4]\ninitial = 0.5",
            "calibration.parameters.excitation_ce_max.reynolds: a parameter of the excitation "
            "curve is a constant (no Reynolds grid or further axes)",
        ),
    ],
)
def test_curve_parameter_rules_are_one_line(tmp_path, model, extra, line):
    text = RULES.replace("MODEL", model).replace("EXTRA", extra)
    with pytest.raises(CalibrationConfigError) as err:
        parse_calibration_config(text, tmp_path)
    assert err.value.problems == [line]


# --- gradient against finite differences (tiny model) ---------------------------------------

D, L, M, EI, EA, T_TOP = 0.04, 8.5, 2.0, 30.0, 5.0e6, 800.0
TINY_GAUGES = [2.0, 4.25, 6.5]
TINY_SENSORS = [2.5, 6.0]


def tiny_record(path):
    """A 3-gauge, 2-accelerometer riser record in linear shear with made-up measurements
    (a sine of the second mode's shape): the gradient check needs a loss, not a twin."""
    t = np.arange(0.0, 1.5 + 1e-9, 0.025)
    s = np.asarray(TINY_GAUGES)
    strain = 2e-5 * np.sin(2 * np.pi * s / L)[None, :] * np.sin(2 * np.pi * 1.8 * t)[:, None]
    a = np.asarray(TINY_SENSORS)
    acc = 0.5 * np.sin(2 * np.pi * a / L)[None, :] * np.sin(2 * np.pi * 1.8 * t)[:, None]
    run = Run(
        name="shear",
        time=t,
        current_profile=np.array([[0.0, 0.6], [20.0, 0.0]]),
        strain=strain,
        acceleration_cf=acc,
    )
    info = ModelInfo(
        diameter=D,
        length=L,
        mass_per_length=M,
        bending_stiffness=EI,
        axial_stiffness=EA,
        top_tension=T_TOP,
        sensor_arc_length=np.asarray(TINY_SENSORS),
        gauge_arc_length=s,
        gauge_angle=np.full(s.size, 0.5 * np.pi),
    )
    write_record(path, Record("flexible_riser", "tank", "tiny", info, 1000.0, 1e-6, (run,)))


# Ce on a 3 x 3 grid with its centre entry free, and the curve's zero crossing: two
# problems (the two cannot be fitted together)
TINY_BODY = """
[calibration.model]
segments = 4
modes = 2
[calibration.hydrodynamics]
strouhal = 0.2
lift = 0.3
added_mass_normal = 1.0
lift_model = {model = "response", components = "modes", modes = 2, seed = 1, seed_amplitude = 0.2}
PARAMETER
[calibration.data]
window = [0.5, 1.5]
warmup = 0.5
stop_gradient_warmup = false
[calibration.simulation]
rtol = 1e-10
atol = 1e-12
[calibration.loss]
terms = ["rms_strain", "frequency"]
"""
CE_TABLE = """[calibration.parameters.excitation]
reynolds = [1.0e4]
amplitude_ratio = [0.0, 0.3, 0.6]
frequency_ratio = [0.1, 0.17, 0.25]
initial = [0.3, 0.5, 0.1, 0.5, 0.8, 0.2, 0.3, 0.6, 0.0]
free = [false, false, false, false, true, false, false, false, false]
transform = "identity"
"""
CE_CURVE = """[calibration.parameters.excitation_amplitude_zero]
initial = 0.9
transform = "identity"
"""


@pytest.mark.slow  # 3 to 4 min each: compiles the loss and its derivative through the solve
@pytest.mark.parametrize(
    ("parameter", "mode"),
    [(CE_TABLE, "reverse"), (CE_CURVE, "forward")],
    ids=["table_entry_reverse", "curve_forward"],
)
def test_loss_derivative_wrt_ce_matches_central_differences(tmp_path, parameter, mode):
    """d loss / d Ce of a Ce table entry by reverse mode (``loss_and_grad``'s Adam and
    L-BFGS) and of the curve's zero crossing by forward mode (the Jacobian of
    Levenberg-Marquardt and of the covariance) against central differences."""
    from vivjax.calibration._problem import with_adjoint

    path = tmp_path / "tiny.h5"
    tiny_record(path)
    text = f'[calibration]\nrecords = ["{path}"]\n' + TINY_BODY.replace("PARAMETER", parameter)
    problem = build_problem(parse_calibration_config(text, tmp_path))
    batches = problem.batches if mode == "reverse" else with_adjoint(problem.batches, "forward")
    arrays = (problem.base_hydrodynamics, batches)
    theta = jnp.asarray(problem.parameters.initial_theta())
    assert theta.shape == (1,)

    def f(th):
        return total_loss(th, arrays, problem.parameters, 0.0)

    derivative = jax.grad(f) if mode == "reverse" else jax.jacfwd(f)
    grad = float(eqx.filter_jit(derivative)(theta)[0])
    loss = eqx.filter_jit(f)
    h = 1e-4
    fd = (float(loss(theta + h)) - float(loss(theta - h))) / (2 * h)
    print(f"{mode} derivative {grad:.8e}, central difference {fd:.8e}")
    assert abs(fd) > 1e-3 * float(loss(theta))
    assert grad == pytest.approx(fd, rel=1e-5)


# --- the fitted-table file --------------------------------------------------------------------

CA_TABLE = """[calibration.parameters.added_mass_normal]
reynolds = [1.0e4]
amplitude_ratio = [0.0, 0.5]
frequency_ratio = [0.1, 0.3]
initial = 1.0
free = [false, false, true, true]
"""


@pytest.mark.slow  # 6 to 30 s: the calibration set-up of a flexible riser
def test_fitted_file_holds_the_curve_table_and_ca_where_the_model_reads_them(tmp_path):
    from vivjax._io.tables import load_table
    from vivjax.calibration._optimise import FitResult
    from vivjax.calibration._output import write_fit

    path = tmp_path / "tiny.h5"
    tiny_record(path)
    # the single estimator: no modes to compute, so the set-up is quick
    body = (
        TINY_BODY.replace("PARAMETER", CE_CURVE + CA_TABLE)
        .replace("added_mass_normal = 1.0\n", "")
        .replace(', components = "modes", modes = 2, seed = 1, seed_amplitude = 0.2', "")
    )
    text = f'[calibration]\nrecords = ["{path}"]\n' + body
    problem = build_problem(parse_calibration_config(text, tmp_path))
    values = {
        "excitation_amplitude_zero": np.array([0.83]),
        "added_mass_normal": np.array([1.0, 1.0, 0.7, 1.2]),
    }
    result = FitResult(np.zeros(3), values, np.array([1.0, 0.5]), 1, True, "test")
    out = tmp_path / "fitted.h5"
    write_fit(out, problem, result)
    ce = load_table(out, "lift")  # what lift_model.excitation = "fitted.h5" reads
    expected = excitation_curve_table(amplitude_zero=0.83)
    assert ce.axes == ("reynolds", "amplitude_ratio", "frequency_ratio")
    np.testing.assert_allclose(np.asarray(ce.values), np.asarray(expected.values), rtol=1e-15)
    ca = load_table(out, "added_mass_normal")  # what added_mass_normal = "fitted.h5" reads
    assert ca.axes == ("reynolds", "amplitude_ratio", "frequency_ratio")
    np.testing.assert_array_equal(np.asarray(ca.values).ravel(), values["added_mass_normal"])
    with h5py.File(out) as f:
        assert f["fit/lift_model/excitation_amplitude_zero"][()] == 0.83
        assert f["fit/lift_model/excitation_amplitude_zero"].attrs["units"] == "1"
    # a model config reads both
    from vivjax._io.build import build_model
    from vivjax._io.config import parse_config

    cfg = parse_config(
        f"""
[riser]
length = 10.0
segments = 4
outer_diameter = 0.04
[riser.bottom]
position = [0.0, 0.0, -10.0]
[riser.top]
position = [0.0, 0.0, 0.0]
[hydrodynamics]
added_mass_normal = "{out}"
lift_model = {{model = "response", excitation = "{out}"}}
""",
        "toml",
        tmp_path,
    )
    model, _ = build_model(cfg)
    np.testing.assert_allclose(
        np.asarray(model.lift_model.excitation.values), np.asarray(expected.values), rtol=1e-15
    )


# --- the twin -------------------------------------------------------------------------------


def _truth(problem):
    """The truth of the shipped records by parameter key: the curve at its defaults,
    Ca the table ``truth_ca_sheared.h5``."""
    from vivjax._io.tables import load_table
    from vivjax.calibration._parameters import EXCITATION_CURVE_KEYS

    ca = load_table(CAMPAIGN / "truth_ca_sheared.h5", "added_mass_normal")
    out = {}
    for spec in problem.parameters.specs:
        if spec.key in EXCITATION_CURVE_KEYS:
            out[spec.key] = jnp.array([EXCITATION_CURVE_DEFAULTS[EXCITATION_CURVE_KEYS[spec.key]]])
        else:
            out[spec.key] = jnp.asarray(ca.values).reshape(-1)
    return out


@pytest.mark.slow  # the shipped sheared campaign's fit (19 iterations), covariance, prediction
def test_sheared_twin_recovers_identified_values_and_predicts_the_held_out_run():
    """calibrate_sheared.toml on the shipped records (2 % noise, 22 s, fitted over the
    steady 10 to 22 s, from a self-excited start): every value whose standard deviation
    is below 1 % is within 3 % of the truth (the curve at its defaults and the table of
    make_truth_tables.py), the Ca entries at A/D 0.6 and 1.2 (no run reaches them) are
    flagged not identified, and the held-out run's RMS strain profile is predicted within
    10 %."""
    import importlib.util

    from vivjax.calibration import fit, fit_uncertainty, load_calibration_config
    from vivjax.calibration._prediction import flexible_strain_prediction

    problem = build_problem(load_calibration_config(CAMPAIGN / "calibrate_sheared.toml"))
    result = fit(problem, progress=False)
    print(
        f"{result.iterations} iterations, loss {result.loss_history[0]:.4e} -> "
        f"{result.loss_history[-1]:.4e}, {result.message}"
    )
    print("loss history", np.array2string(np.asarray(result.loss_history), precision=3))
    u = fit_uncertainty(problem, result.values)
    params = problem.parameters
    fitted = np.asarray(params.free_values({k: jnp.asarray(v) for k, v in result.values.items()}))
    truth = np.asarray(params.free_values(_truth(problem)))
    sd = u.standard_deviations / np.abs(truth)
    for name, f, t, s, ok in zip(u.names, fitted, truth, sd, u.identified, strict=True):
        print(
            f"{name}: fitted {f:.5f}, truth {t:.5f}, error {100 * (f / t - 1):+.3f} %, "
            f"sd {100 * s:.3f} %, identified {ok}"
        )
    unreached = {f"added_mass_normal[0, {i}, {j}]" for i in (2, 3) for j in (0, 1, 2)}
    assert {n for n, ok in zip(u.names, u.identified, strict=True) if not ok} == unreached
    precise = u.identified & (sd < 0.01)
    # the four curve parameters and the three Ca entries at A/D = 0.3
    assert int(np.sum(precise)) == 7
    np.testing.assert_allclose(fitted[precise], truth[precise], rtol=0.03)
    spec = importlib.util.spec_from_file_location(
        "predict_sheared", CAMPAIGN / "predict_sheared.py"
    )
    predict = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(predict)
    (pred,) = flexible_strain_prediction(predict.held_out_problem(), result.values)
    print(
        f"held-out {pred.run}: profile error {100 * pred.profile_error:.2f} %, "
        f"per gauge {np.round(100 * pred.relative_error, 2)} %"
    )
    assert pred.run == "t1200_s0.70"
    assert pred.profile_error < 0.10
