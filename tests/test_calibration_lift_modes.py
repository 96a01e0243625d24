"""Calibration with the mode-tuned response lift model (``lift_model.components = "modes"``)
and in-line VIV (``[hydrodynamics.inline]``): ``vivjax synth`` and the calibration set-ups
set the component frequencies to the set-up's cross-flow natural frequencies, and the
observation operators carry the in-line VIV states, so the loss of a noise-free twin at its
true coefficients is zero (the same model simulated twice)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.config import dict_to_toml
from vivjax._io.records import ModelInfo, Record, Run
from vivjax._solvers.modes import cross_flow_frequencies
from vivjax.calibration import build_problem, parse_calibration_config, read_record
from vivjax.calibration._commands import synth_main
from vivjax.calibration._problem import total_loss
from vivjax.calibration._setups import SetupError, flexible_riser_model, rigid_cylinder_model

D, L, M, EI, EA, T_TOP = 0.04, 8.5, 2.0, 30.0, 5.0e6, 600.0
SENSORS = [float(s) for s in np.linspace(0.85, 7.65, 4)]
CL_TRUE = 0.6
LIFT = {"model": "response", "components": "modes", "modes": 2, "seed": 1}
INLINE = {"model": "response"}

SYNTH = {
    "kind": "flexible_riser",
    "seed": 3,
    "noise": 0.0,
    "duration": 1.0,
    "sample_interval": 0.02,
    "segments": 4,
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
    "hydrodynamics": {"lift": CL_TRUE, "strouhal": 0.2, "lift_model": LIFT, "inline": INLINE},
    "runs": [{"name": "u0.5", "tow_speed": 0.5}],
}

BODY = """
[calibration.model]
segments = 4
modes = 2
[calibration.hydrodynamics]
lift = 0.6
strouhal = 0.2
lift_model = {model = "response", components = "modes", modes = 2, seed = 1}
inline = {model = "response"}
[calibration.parameters.lift]
initial = 0.6
[calibration.data]
window = [0.5, 1.0]
warmup = 0.5
[calibration.simulation]
rtol = 1e-8
atol = 1e-10
[calibration.loss]
terms = ["rms_amplitude", "modal_amplitude", "psd"]
"""


@pytest.mark.slow  # 100 to 150 s: compiles the synth solve and the loss
def test_synth_and_flexible_loss_with_mode_tuned_lift_and_inline_viv(tmp_path):
    synth = tmp_path / "synth.toml"
    synth.write_text(dict_to_toml({"synth": SYNTH}))
    path = tmp_path / "twin.h5"
    assert synth_main(synth, path) == 0
    record = read_record(path)
    cf = np.asarray(record.runs[0].acceleration_cf)
    assert np.all(np.isfinite(cf)) and np.std(cf) > 0
    cfg = parse_calibration_config(f'[calibration]\nrecords = ["{path}"]\n' + BODY, tmp_path)
    problem = build_problem(cfg)
    one = jax.tree.map(lambda x: x[0], problem.batches[0].models)
    # the components sit at the set-up's two lowest cross-flow natural frequencies
    expected = cross_flow_frequencies(one, one.boundary.anchor, 2)
    np.testing.assert_allclose(np.asarray(one.lift_model.frequencies), expected, rtol=1e-12)
    assert one.inline is not None
    arrays = (problem.base_hydrodynamics, problem.batches)
    loss = eqx.filter_jit(total_loss)
    theta = jnp.asarray(problem.parameters.initial_theta())
    at_truth = float(loss(theta, arrays, problem.parameters, 0.0))
    # the loss sees the coefficient: CL 10 % off the truth
    away = float(loss(theta + np.log(1.1), arrays, problem.parameters, 0.0))  # 'log' transform
    print(f"loss at the truth {at_truth:.3e}, at 1.1 CL {away:.3e}")
    assert at_truth < 1e-8 * away


def _record(kind, info, runs):
    return Record(kind, "synthetic", "", info, 1000.0, 1.0e-6, tuple(runs))


@pytest.mark.slow  # 10 to 20 s: compiles the stiffness of the modes
def test_setups_tune_the_components_to_the_cross_flow_modes():

    info = ModelInfo(**SYNTH["model"])
    run = Run(name="u0.5", time=np.linspace(0.0, 1.0, 11), tow_speed=0.5)
    hydro = {"lift": CL_TRUE, "lift_model": LIFT}
    record = _record("flexible_riser", info, [run])
    (model,), _ = flexible_riser_model(record, [run], hydro, segments=4)
    expected = cross_flow_frequencies(model, model.boundary.anchor, 2)
    np.testing.assert_allclose(np.asarray(model.lift_model.frequencies), expected, rtol=1e-12)
    # a pinned-pinned string: f_n = n / (2 L) sqrt(T / (m + m_a)); 4 lumped segments give
    # (8 / (pi n)) sin(n pi / 8) of it (with bending and the tension's fall along the
    # riser 2 % off)
    m_a = 1000.0 * np.pi * D**2 / 4
    n = np.arange(1, 3)
    string = n / (2 * L) * np.sqrt(T_TOP / (M + m_a)) * 8 / (np.pi * n) * np.sin(n * np.pi / 8)
    np.testing.assert_allclose(expected, string, rtol=0.05)
    (raw,), _ = flexible_riser_model(record, [run], hydro, segments=4, lift_modes=False)
    assert np.all(np.isnan(np.asarray(raw.lift_model.frequencies)))


def test_forced_motion_with_mode_tuned_lift_is_one_line():

    info = ModelInfo(diameter=0.1, length=1.0, mass=10.0, dof="forced_cf")
    t = np.linspace(0.0, 2.0, 41)
    run = Run(name="f", time=t, tow_speed=0.5, forced_motion_cf=0.01 * np.sin(2 * np.pi * t))
    record = _record("rigid_cylinder", info, [run])
    with pytest.raises(SetupError) as err:
        rigid_cylinder_model(record, [run], {"lift_model": LIFT})
    assert str(err.value) == (
        "hydrodynamics.lift_model.components = 'modes': a forced-motion record "
        "(dof 'forced_cf') has no natural modes; give hydrodynamics.lift_model.frequencies"
    )
