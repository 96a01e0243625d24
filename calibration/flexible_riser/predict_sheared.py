"""Predict the held-out run of the sheared flexible-riser twin from the fitted tables.

    python calibration/flexible_riser/predict_sheared.py [--fitted fitted_sheared.h5]

Builds the calibration problem of ``calibrate_sheared.toml`` for the run it holds out
(``t1200_s0.70``: the higher tension at the highest speed, not fitted), simulates it with
the fitted excitation curve and added-mass table (``/fit/lift_model/excitation_*`` and
group ``added_mass_normal`` of the fitted-table file) and prints the RMS bending strain at
each gauge, recorded and predicted, and the dominant cross-flow frequency
(``vivjax.calibration.flexible_strain_prediction``).
"""

import argparse
import re
from pathlib import Path

import h5py
import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from vivjax.calibration import (  # noqa: E402
    EXCITATION_CURVE_KEYS,
    build_problem,
    flexible_strain_prediction,
    parse_calibration_config,
)

HERE = Path(__file__).parent
HELD_OUT = "t1200_s0.70"


def held_out_problem(config: Path = HERE / "calibrate_sheared.toml", run: str = HELD_OUT):
    """The problem of ``config`` with ``calibration.runs`` replaced by ``[run]``."""
    text = re.sub(r"(?m)^runs = \[.*\]$", f'runs = ["{run}"]', config.read_text())
    return build_problem(parse_calibration_config(text, config.parent))


def fitted_values(path: Path, problem) -> dict:
    """The parameters' values by key from a fitted-table file of ``vivjax calibrate``."""
    out = {}
    with h5py.File(path) as f:
        for spec in problem.parameters.specs:
            if spec.key in EXCITATION_CURVE_KEYS:
                out[spec.key] = np.array([f["fit/lift_model"][spec.key][()]])
            else:
                out[spec.key] = np.asarray(f[spec.key]["values"]).reshape(-1)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fitted", type=Path, default=HERE / "fitted_sheared.h5")
    args = parser.parse_args(argv)
    problem = held_out_problem()
    (pred,) = flexible_strain_prediction(problem, fitted_values(args.fitted, problem))
    print(f"held-out run {pred.run} ({pred.record}), RMS bending strain (1e-6):")
    print("| s (m) | recorded | predicted | error |")
    print("|---|---|---|---|")
    for s, m, p, e in zip(
        pred.gauge_arc_length, pred.measured, pred.predicted, pred.relative_error, strict=True
    ):
        print(f"| {s:.2f} | {1e6 * m:.2f} | {1e6 * p:.2f} | {100 * e:+.2f} % |")
    print(f"profile error {100 * pred.profile_error:.2f} %")
    print(
        f"dominant frequency: recorded {pred.measured_frequency:.4f} Hz, "
        f"predicted {pred.predicted_frequency:.4f} Hz"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
