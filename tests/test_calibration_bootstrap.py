"""Bootstrap error bars (refits over runs resampled with replacement) against Gauss-Newton
on a well-posed twin: a constant CD from the mean drag of ten fixed-cylinder tows."""

import h5py
import numpy as np
import pytest

from vivjax.calibration import _commands as commands
from vivjax.calibration import (
    bootstrap_uncertainty,
    build_problem,
    fit,
    fit_uncertainty,
    parse_calibration_config,
    synthesize_record,
    write_record,
)
from vivjax.calibration._bootstrap import resampled_problem
from vivjax.calibration._problem import residual_vector

SPEEDS = np.linspace(0.3, 1.2, 10)
CD_TRUE = 1.05
BODY = """
[calibration.parameters.drag_normal]
initial = 0.8
[calibration.loss]
terms = ["mean_drag"]
[calibration.optimizer]
method = "levenberg_marquardt"
iterations = 20
tolerance = 1e-12
[calibration.uncertainty]
method = "bootstrap"
samples = 40
seed = 1
[calibration.output]
write_plots = false
"""


@pytest.mark.slow
def test_bootstrap_over_runs_agrees_with_gauss_newton(tmp_path, capsys):
    synth = {
        "seed": 2,
        "noise": 0.2,  # the mean drag of each 1 s run then scatters by about 3 %
        "duration": 1.0,
        "sample_interval": 0.02,
        "channels": ["force_drag"],
        "model": {"diameter": 0.1, "length": 1.0, "mass": 10.0, "dof": "fixed"},
        "hydrodynamics": {"drag_normal": CD_TRUE},
        "runs": [{"name": f"u{u:.1f}", "tow_speed": float(u)} for u in SPEEDS],
    }
    path = tmp_path / "fixed.h5"
    write_record(path, synthesize_record(synth))
    cfg_path = tmp_path / "cal.toml"
    cfg_path.write_text(f'[calibration]\nrecords = ["{path}"]\n' + BODY)
    problem = build_problem(parse_calibration_config(cfg_path.read_text(), tmp_path))
    result = fit(problem, progress=False)
    values = result.values
    assert float(values["drag_normal"][0]) == pytest.approx(CD_TRUE, rel=0.03)

    # resampling weights: a run drawn k times adds k times its squared residuals
    counts = np.array([2, 0, 1, 0, 3, 1, 0, 1, 1, 1])
    params = problem.parameters
    vals = {k: np.asarray(v) for k, v in values.items()}
    r = np.asarray(residual_vector(params, vals, problem.base_hydrodynamics, problem.batches))
    rb = resampled_problem(problem, counts, values)
    r_b = np.asarray(residual_vector(params, vals, rb.base_hydrodynamics, rb.batches))
    np.testing.assert_allclose(np.sum(r_b**2), np.sum(counts * r.reshape(10, -1).sum(-1) ** 2))

    gn = fit_uncertainty(problem, values).standard_deviations[0]
    boot = bootstrap_uncertainty(problem, values, samples=100, seed=1)
    assert boot.failed == 0 and boot.values.shape == (100, 1)
    # pairs bootstrap of a mean: sqrt((n - 1) / n) of Gauss-Newton, +- 1 / sqrt(2 B) = 7 %
    print(f"bootstrap sd {boot.standard_deviations[0]:.4g}, Gauss-Newton sd {gn:.4g}")
    assert boot.standard_deviations[0] == pytest.approx(gn, rel=0.3)

    out = tmp_path / "fit.h5"
    assert commands.calibrate_main(cfg_path, out, progress=False) == 0
    assert "bootstrap over the runs, 40 refits" in capsys.readouterr().out
    with h5py.File(out, "r") as f:
        assert f["fit"].attrs["uncertainty_method"] == "bootstrap"
        assert f["fit/bootstrap_values"].shape == (40, 1)
        covariance = f["drag_normal/covariance"][()]
    # the command's covariance is that of 40 refits with seed 1
    expected = bootstrap_uncertainty(problem, values, samples=40, seed=1).covariance
    np.testing.assert_allclose(covariance, expected, rtol=1e-6)
