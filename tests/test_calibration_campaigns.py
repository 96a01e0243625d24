"""Twin experiments of the rigid-cylinder calibration campaigns (calibration/rigid_cylinder).

The fast tests check that a record's roughness and turbulence intensity reach the model and
survive the placement of fitted coefficients; the slow test synthesises the fixed-cylinder
campaign at three roughnesses (fewer, shorter runs than the shipped one) and fits the 2-D
table CD(Re, k/D).
"""

import sys
from pathlib import Path

import jax
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

from vivjax._io.records import ModelInfo, Record, Run, write_record  # noqa: E402
from vivjax._io.tables import load_table  # noqa: E402
from vivjax.calibration import _commands as commands  # noqa: E402
from vivjax.calibration._config import parse_calibration_config  # noqa: E402
from vivjax.calibration._losses import with_coefficients  # noqa: E402
from vivjax.calibration._parameters import Parameters  # noqa: E402
from vivjax.calibration._setups import rigid_cylinder_model  # noqa: E402
from vivjax.calibration._synth import load_synth_config, synthesize_record  # noqa: E402

CAMPAIGN = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder"
ROUGH = {"k0": (0.0, 21), "k0008": (0.0008, 22), "k0025": (0.0025, 23)}
SPEEDS = (0.15, 0.30, 0.50, 0.95, 1.35, 2.30)


def _record(roughness_kd=None, turbulence_intensity=None) -> Record:
    info = ModelInfo(
        diameter=0.325,
        length=6.3,
        mass=520.0,
        dof="fixed",
        roughness_kd=roughness_kd,
        turbulence_intensity=turbulence_intensity,
    )
    run = Run(name="u1", time=np.linspace(0.0, 1.0, 11), tow_speed=1.0)
    return Record("rigid_cylinder", "test", "", info, 1000.0, 1.0e-6, (run,))


def test_record_roughness_and_turbulence_reach_the_model():
    rec = _record(0.0025, 0.08)
    (model,), _ = rigid_cylinder_model(rec, rec.runs, {"roughness": 0.5})
    assert float(model.hydrodynamics.roughness) == 0.0025
    assert float(model.hydrodynamics.turbulence_intensity) == 0.08
    plain = _record()
    (other,), _ = rigid_cylinder_model(plain, plain.runs, {"roughness": 0.001})
    assert float(other.hydrodynamics.roughness) == 0.001  # the config's, the record has none
    assert float(other.hydrodynamics.turbulence_intensity) == 0.0


def test_fitted_coefficients_keep_each_models_roughness():
    smooth, rough = _record(0.0), _record(0.0025)
    (m0,), _ = rigid_cylinder_model(smooth, smooth.runs)
    (m1,), _ = rigid_cylinder_model(rough, rough.runs)
    placed = with_coefficients(m1, m0.hydrodynamics)
    assert float(placed.hydrodynamics.roughness) == 0.0025


def test_two_axis_parameter_table_and_smoothness():
    cfg = parse_calibration_config(
        """
[calibration]
records = ["none.h5"]
[calibration.parameters.drag_normal]
reynolds = [1e5, 2e5, 4e5, 8e5]
roughness = [0.0, 0.001, 0.003]
initial = 1.0
bounds = [0.05, 3.0]
"""
    )
    (spec,) = cfg.parameters
    assert spec.shape == (4, 3) and spec.size == 12
    params = Parameters([spec])
    values = params.values(params.initial_theta())
    table = params.coefficient(spec, values["drag_normal"])
    assert table.axes == ("reynolds", "roughness")
    assert float(table(3e5, roughness=0.002)) == pytest.approx(1.0)
    assert float(params.smoothness(values)) == pytest.approx(0.0, abs=1e-20)
    bumpy = {"drag_normal": values["drag_normal"].at[4].set(2.0)}  # (1, 1): interior
    assert float(params.smoothness(bumpy)) > 0.0


@pytest.mark.slow
def test_fixed_rough_twin_recovers_cd_within_2_percent(tmp_path):
    sys.path.insert(0, str(CAMPAIGN))
    try:
        import make_truth_tables
    finally:
        sys.path.remove(str(CAMPAIGN))
    from vivjax._io.tables import save_tables

    truth_path = tmp_path / "truth_cd_rough.h5"
    save_tables(truth_path, {"drag_normal": make_truth_tables.drag_table()})
    synth, _ = load_synth_config(CAMPAIGN / "synth_fixed_rough.toml")
    runs = [{"name": f"u{u:.2f}", "tow_speed": u} for u in SPEEDS]
    names = []
    for tag, (k_over_d, seed) in ROUGH.items():
        table = {
            **synth,
            "duration": 1.0,
            "model": {**synth["model"], "roughness_kd": k_over_d},
            "hydrodynamics": {"drag_normal": str(truth_path)},
            "runs": runs,
        }
        write_record(tmp_path / f"{tag}.h5", synthesize_record(table, tmp_path, seed=seed))
        names.append(f'"{tag}.h5"')
    reynolds = np.asarray(SPEEDS) * 0.325 / 1.0e-6
    (tmp_path / "cal.toml").write_text(
        f"""
[calibration]
records = [{", ".join(names)}]
[calibration.parameters.drag_normal]
reynolds = [{", ".join(f"{r:.6g}" for r in reynolds)}]
roughness = [0.0, 0.0008, 0.0025]
initial = 1.0
bounds = [0.05, 3.0]
[calibration.loss]
terms = ["mean_drag"]
[calibration.optimizer]
method = "lbfgs"
iterations = 80
tolerance = 1e-12
[calibration.output]
write_plots = false
"""
    )
    assert commands.calibrate_main(tmp_path / "cal.toml", tmp_path / "fit.h5") == 0
    truth = load_table(truth_path, "drag_normal")
    fit = load_table(tmp_path / "fit.h5", "drag_normal")
    for k_over_d, _ in ROUGH.values():
        t = np.asarray(truth(reynolds, roughness=k_over_d))
        f = np.asarray(fit(reynolds, roughness=k_over_d))
        np.testing.assert_allclose(f, t, rtol=0.02)
