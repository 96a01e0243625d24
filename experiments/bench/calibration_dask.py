"""Calibration on Dask workers: wall time per iteration of a 200-run campaign.

    python experiments/bench/calibration_dask.py [--runs 200] [--iterations 5]
        [--methods levenberg_marquardt,adam] [--four] [--out FILE]

The campaign is synthetic, made in a temporary folder with the ``vivjax synth`` machinery
(:func:`vivjax.calibration._synth.synthesize_record`): ``--runs`` forced cross-flow runs of
the rigid cylinder of ``calibration/rigid_cylinder/synth_forced.toml`` (D = 0.325 m,
L = 6.3 m; CD = 1.10 and CM = 0.90 the truth, 2 % noise), tow speeds from 0.5 to 2.5 m/s
and amplitudes from 0.05 to 0.5 m, each at the period of a Strouhal number of 0.17
(T = D / (0.17 U)), 3 s sampled at 0.02 s. The fit is that of ``calibrate_forced.toml``:
constant CD and CM from the time series of the drag and lift forces, started 30 % off.

For each of ``--methods``, the same fit of ``--iterations`` iterations runs in this
process and then on a local Dask
cluster (:func:`vivjax._workers.dask_client`, the cluster of ``vivjax calibrate
--workers N``) of 1 and 2 worker processes (and 4 with ``--four``); each fit's iterations
are timed from the ``stop`` callback that :func:`vivjax.calibration.fit` asks after every
iteration. Reported per setting: the cluster's start, the first iteration (on workers:
the payloads' transfer and each worker's compilation of its chunks), the later iterations
(median), and whether the fitted values and loss history equal the one-process fit's bit
for bit. Writes ``experiments/bench/calibration_dask.json`` (the host, its load average
before and after, the package versions).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import os
import platform
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
D = 0.325


def synth_text(n_runs: int) -> str:
    speeds = np.linspace(0.5, 2.5, 20)
    amplitudes = np.linspace(0.05, 0.5, max(1, -(-n_runs // 20)))
    runs = [(u, a) for a in amplitudes for u in speeds][:n_runs]
    lines = [
        "[synth]",
        'facility = "synthetic towing tank (vivjax synth)"',
        "seed = 5",
        "noise = 0.02",
        "duration = 3.0",
        "sample_interval = 0.02",
        "[synth.model]",
        f"diameter = {D}",
        "length = 6.3",
        "mass = 520.0",
        'dof = "forced_cf"',
        "[synth.environment]",
        "water_density = 1000.0",
        "kinematic_viscosity = 1.0e-6",
        "[synth.hydrodynamics]",
        "drag_normal = 1.10",
        "added_mass_normal = 0.90",
    ]
    for i, (u, a) in enumerate(runs):
        lines += [
            "[[synth.runs]]",
            f'name = "r{i:03d}"',
            f"tow_speed = {u:.6g}",
            f"amplitude = {a:.6g}",
            f"period = {D / (0.17 * u):.6g}",
        ]
    return "\n".join(lines) + "\n"


def calibrate_text(record: Path, method: str, iterations: int) -> str:
    return f"""
[calibration]
records = ["{record}"]
[calibration.model]
motion = "harmonic"
[calibration.parameters.drag_normal]
initial = 0.77
[calibration.parameters.added_mass_normal]
initial = 1.17
[calibration.loss]
terms = ["time_series"]
[calibration.optimizer]
method = "{method}"
learning_rate = 0.05
iterations = {iterations}
"""


def timed_fit(problem, **where) -> dict:
    from vivjax.calibration import fit

    stamps = []

    def stop():
        stamps.append(time.perf_counter())
        return False

    start = time.perf_counter()
    result = fit(problem, progress=False, stop=stop, **where)
    end = time.perf_counter()
    # stop() is asked after every iteration but the last; the last ends with the final
    # loss (Adam: one more evaluation) and the fit's return
    ticks = [start, *stamps]
    per = np.diff(ticks)
    return {
        "result": result,
        "wall_s": end - start,
        "first_iteration_s": float(per[0]) if per.size else float("nan"),
        "later_iteration_s": float(np.median(per[1:])) if per.size > 1 else float("nan"),
        "iterations": int(result.iterations),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--methods", default="levenberg_marquardt,adam")
    parser.add_argument("--four", action="store_true", help="also 4 workers")
    parser.add_argument("--out", type=Path, default=HERE / "calibration_dask.json")
    args = parser.parse_args()

    from vivjax.cli import start_jax

    jax = start_jax()
    from vivjax._io.schema import parse_text
    from vivjax._workers import dask_client
    from vivjax.calibration import (
        build_problem,
        parse_calibration_config,
        synthesize_record,
        write_record,
    )

    load_before = os.getloadavg()
    settings = [None, 1, 2] + ([4] if args.four else [])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        synth = parse_text(synth_text(args.runs), "toml", "bench synth")["synth"]
        record = tmp / "forced_200.h5"
        write_record(record, synthesize_record(synth, tmp))
        synth_s = time.perf_counter() - t0
        methods = args.methods.split(",")
        cfg = parse_calibration_config(
            calibrate_text(record, methods[0], args.iterations), tmp, "bench calibration"
        )
        t0 = time.perf_counter()
        built = build_problem(cfg)
        build_s = time.perf_counter() - t0
        for method, workers in itertools.product(methods, settings):
            problem = dataclasses.replace(
                built, config=dataclasses.replace(built.config, method=method)
            )
            if workers is None:
                reference = None
            t0 = time.perf_counter()
            if workers is None:
                row = timed_fit(problem)
                start_s = 0.0
            else:
                with dask_client(workers=workers) as client:
                    start_s = time.perf_counter() - t0
                    row = timed_fit(problem, client=client)
            result = row.pop("result")
            if reference is None:
                reference = result
            row["method"] = method
            row["workers"] = workers
            row["cluster_start_s"] = start_s
            row["equal_to_one_process"] = bool(
                np.array_equal(result.theta, reference.theta)
                and np.array_equal(result.loss_history, reference.loss_history)
            )
            row["final_loss"] = float(result.loss_history[-1])
            rows.append(row)
            name = "this process" if workers is None else f"{workers} worker(s)"
            print(
                f"{method:>19} {name:>14}: start {start_s:6.1f} s, first iteration "
                f"{row['first_iteration_s']:7.2f} s, later {row['later_iteration_s']:7.3f} s, "
                f"equal {row['equal_to_one_process']}",
                flush=True,
            )
    from importlib import metadata

    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "host": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(),
            "python": sys.version.split()[0],
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
        },
        "versions": {
            p: metadata.version(p) for p in ("jax", "jaxlib", "diffrax", "optimistix", "dask")
        },
        "campaign": {
            "runs": args.runs,
            "methods": methods,
            "iterations": args.iterations,
            "runs_per_batch": cfg.runs_per_batch,
            "synth_s": synth_s,
            "build_problem_s": build_s,
            "jax_devices": [str(d) for d in jax.devices()],
        },
        "rows": rows,
    }
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
