"""The noise check in the fitted file: ``/fit/noise`` holds, per run, rho and the noise level
of each channel the check used with its source, read back from a small fit.

A forced cross-flow twin (two runs of 8 cycles, kinematic: no ODE solve) is simulated
through the calibration problem at the true CD, CM and given Gaussian noise of a known
standard deviation; run r0 states it for both forces, run r1 for the drag only (its lift
level is estimated from the record).
"""

import dataclasses

import h5py
import numpy as np
import pytest

from vivjax.calibration import (
    ModelInfo,
    Record,
    Run,
    build_problem,
    estimate_noise_std,
    fit,
    noise_check,
    parse_calibration_config,
    simulated_observations,
    write_record,
)
from vivjax.calibration._output import write_fit
from vivjax.calibration._setups import CHANNELS

D, L, MASS, AMPLITUDE, PERIOD = 0.1, 1.0, 10.0, 0.05, 1.0
SPEEDS = (0.3, 0.5)
CYCLES, DT, NOISE = 8, 0.02, 0.02
TRUTH = {"drag_normal": np.array([1.1]), "added_mass_normal": np.array([0.9])}

BODY = """
[calibration.parameters.drag_normal]
initial = 0.8
[calibration.parameters.added_mass_normal]
initial = 1.2
[calibration.data]
max_samples = 2000
warmup = 0.5
[calibration.loss]
terms = ["time_series"]
[calibration.optimizer]
method = "levenberg_marquardt"
iterations = 20
tolerance = 1e-10
[calibration.output]
write_plots = false
"""


def _record(runs) -> Record:
    model = ModelInfo(diameter=D, length=L, mass=MASS, dof="forced_cf")
    return Record("rigid_cylinder", "test", "", model, 1000.0, 1.0e-6, tuple(runs))


def _config(tmp, path):
    return parse_calibration_config(f'[calibration]\nrecords = ["{path}"]\n' + BODY, tmp)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """(folder, twin path, twin Record, true noise std per run and force, NoiseCheck, the
    fitted file's path)."""
    tmp = tmp_path_factory.mktemp("noise_output")
    t = np.arange(int(round(CYCLES * PERIOD / DT)) + 1) * DT
    zero = np.zeros_like(t)
    motion = AMPLITUDE * np.sin(2 * np.pi * t / PERIOD)
    runs = [
        Run(f"r{i}", t, tow_speed=u, forced_motion_cf=motion, force_drag=zero, force_lift=zero)
        for i, u in enumerate(SPEEDS)
    ]
    plain = tmp / "plain.h5"
    write_record(plain, _record(runs))
    ((_, _, _, sim, _),) = simulated_observations(build_problem(_config(tmp, plain)), TRUTH)
    rng = np.random.default_rng(11)
    twin_runs, truth_std = [], {}
    for i, (run, s) in enumerate(zip(runs, sim, strict=True)):
        noisy, std = {}, {}
        for name in ("force_drag", "force_lift"):
            x = s[CHANNELS.index(name)][: t.size]
            std[name] = NOISE * float(np.sqrt(np.mean(x**2)))
            noisy[name] = x + std[name] * rng.standard_normal(t.size)
        stated = std if i == 0 else {"force_drag": std["force_drag"]}
        twin_runs.append(dataclasses.replace(run, noise_std=stated, **noisy))
        truth_std[run.name] = std
    twin = _record(twin_runs)
    path = tmp / "twin.h5"
    write_record(path, twin)
    problem = build_problem(_config(tmp, path))
    result = fit(problem, progress=False)
    check = noise_check(problem, result.values)
    out = tmp / "fitted.h5"
    write_fit(out, problem, result, noise=check)
    return tmp, path, twin, truth_std, check, out


@pytest.mark.slow  # one fit: a kinematic compile and 20 Levenberg-Marquardt steps
def test_fitted_file_holds_each_runs_ratio_and_noise_levels(fitted):
    _, path, twin, truth_std, check, out = fitted
    with h5py.File(out, "r") as f:
        fit_attrs = dict(f["fit"].attrs)
        noise = f["fit/noise"]
        assert sorted(noise) == ["run_0", "run_1"]
        runs = {noise[g].attrs["run"]: noise[g] for g in noise}
        assert {noise[g].attrs["record"] for g in noise} == {str(path)}
        stored = {
            name: {
                "ratio": float(g.attrs["residual_noise_ratio"]),
                "levels": {c: float(g[c][()]) for c in g},
                "sources": {c: g[c].attrs["source"] for c in g},
                "units": {c: g[c].attrs["units"] for c in g},
            }
            for name, g in runs.items()
        }
        r2, e2 = noise.attrs["residual_sum_squares"], noise.attrs["noise_sum_squares"]
        every_dataset: list = []
        f.visititems(lambda n, o: every_dataset.append(o) if isinstance(o, h5py.Dataset) else None)
        assert all("units" in ds.attrs for ds in every_dataset)
    # the runs' rho are those of the check; the whole file's rho from the stored sums
    for name in ("r0", "r1"):
        assert stored[name]["ratio"] == check.run_ratios[(str(path), name)]
    assert float(np.sqrt(r2 / e2)) == pytest.approx(fit_attrs["residual_noise_ratio"], rel=1e-12)
    # stated levels come back as the record states them, in newtons
    assert stored["r0"]["sources"] == {"force_drag": "record", "force_lift": "record"}
    assert stored["r0"]["levels"] == pytest.approx(truth_std["r0"], rel=1e-12)
    assert stored["r1"]["sources"] == {"force_drag": "record", "force_lift": "estimated"}
    assert set(stored["r0"]["units"].values()) == {"N"}
    assert stored["r1"]["levels"]["force_drag"] == pytest.approx(
        truth_std["r1"]["force_drag"], rel=1e-12
    )
    # the estimated level is the periodogram estimate of the run's window, near the truth:
    # 401 samples give about 100 ordinates above half the Nyquist frequency, whose median
    # scatters by 1.4 / sqrt(100) = 14 % in variance, 7 % in standard deviation (3 of it)
    estimate = float(estimate_noise_std(twin.runs[1].force_lift))  # every sample fitted
    assert stored["r1"]["levels"]["force_lift"] == pytest.approx(estimate, rel=1e-12)
    assert estimate == pytest.approx(truth_std["r1"]["force_lift"], rel=0.21)
    # at the fitted values the residuals are one noise draw: rho near 1 (2 x 401 residuals
    # a run: scatter 1 / sqrt(2 n) = 2.5 %; the estimated level adds up to 7 %)
    for name in ("r0", "r1"):
        assert 0.7 <= stored[name]["ratio"] <= 1.3, stored[name]["ratio"]
    print(
        f"rho r0 {stored['r0']['ratio']:.3f}, r1 {stored['r1']['ratio']:.3f}; estimated lift "
        f"level / true {estimate / truth_std['r1']['force_lift']:.3f}"
    )
