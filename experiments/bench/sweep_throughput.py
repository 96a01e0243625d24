"""Sweep throughput: cases per second of a sweep of the benchmark riser on 2 Dask workers,
against a process pool of 2 MoorDyn runs of the same cases.

The case is the benchmark riser of ``common.py`` (50 segments, still water, the ramped
10 m top surge, CD = 1) for ``--duration`` simulated seconds with outputs every 0.5 s;
the sweep varies CD (``hydrodynamics.drag_normal``) over ``--cases`` values from 0.8 to
1.2. vivjax runs ``vivjax.sweep.run_sweep`` with IMEX at 0.05 s (its default step on this
riser) on a ``LocalCluster`` of 2 worker processes, chunks of ``--chunk`` cases, each case
from its own statics, responses reduced in the compiled chunk. MoorDyn (``moordyn_case``,
RK4 at 12.6 ms, one ``Step`` per coupling step from Python, its own static relaxation in
``Init``) runs each case in a ``ProcessPoolExecutor`` of 2 spawned processes, which return
the largest top reaction.

Reported: the end-to-end wall time of each (vivjax: plan, cluster start, worker JAX import
and compilation, statics, dynamics, file; MoorDyn: pool start, Init, stepping), cases per
second from it, and the steady rates: vivjax's the cases of the chunks completed after
each worker's first chunk over the time they took, MoorDyn's the processes times the cases
over the summed wall time of the cases (the first case of a process holds its imports).
Writes ``sweep_throughput.json``.

    python experiments/bench/sweep_throughput.py [--cases 256] [--duration 60]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def sweep_text(n_cases: int, duration: float, chunk: int) -> str:
    from common import bench_data

    from vivjax import dict_to_toml

    model = bench_data(n_segments=50)
    model["simulation"] = {
        "duration": duration,
        "output_interval": 0.5,
        "solver": "imex",
        "time_step": 0.05,
    }
    return dict_to_toml(
        {
            "sweep": {
                "parameters": [
                    {
                        "key": "hydrodynamics.drag_normal",
                        "range": {"start": 0.8, "stop": 1.2, "num": n_cases},
                    }
                ],
                "responses": {"keep": ["rms_ad_il", "max_effective_tension", "max_tensile_stress"]},
                "execution": {"chunk_cases": chunk},
                "model": model,
            }
        }
    )


def run_vivjax(n_cases: int, duration: float, chunk: int, workers: int) -> dict:
    import jax

    jax.config.update("jax_enable_x64", True)
    from vivjax.sweep import parse_sweep, run_sweep

    sweep = parse_sweep(sweep_text(n_cases, duration, chunk), "toml", HERE, "throughput")
    stamps = []
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        outcome = run_sweep(
            sweep,
            Path(tmp) / "bench.sweep.h5",
            workers=workers,
            progress=False,
            modes=False,
            on_chunk=lambda i, r: stamps.append((time.perf_counter(), len(r["cases"]))),
        )
        wall = time.perf_counter() - start
    times = np.array([t for t, _ in stamps]) - start
    sizes = np.array([n for _, n in stamps])
    steady = None
    if len(stamps) > workers + 1:  # after each worker's first (compiling) chunk
        k = workers
        steady = float(sizes[k + 1 :].sum() / (times[-1] - times[k]))
    return {
        "wall_s": wall,
        "cases_per_s": n_cases / wall,
        "steady_cases_per_s": steady,
        "first_chunk_s": float(times[0]),
        "chunk_times_s": times.tolist(),
        "failed": outcome.failed,
        "workers": workers,
        "chunk_cases": chunk,
        "solver": "imex",
        "time_step_s": 0.05,
    }


def _moordyn_case(cd: float, duration: float) -> tuple[float, float]:
    """(largest top reaction (N), wall time of the case: set-up, Init and stepping (s))."""
    start = time.perf_counter()
    from moordyn_case import MoorDynCase

    case = MoorDynCase(50, cd=cd)
    try:
        _, react, _, _ = case.run(duration, 0.5)
    finally:
        case.close()
    return float(np.max(np.linalg.norm(react, axis=-1))), time.perf_counter() - start


def run_moordyn(n_cases: int, duration: float, processes: int) -> dict:
    cds = np.linspace(0.8, 1.2, n_cases)
    start = time.perf_counter()
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(processes, mp_context=context) as pool:
        out = list(pool.map(_moordyn_case, cds, [duration] * n_cases))
    wall = time.perf_counter() - start
    tops, per_case = [t for t, _ in out], np.array([w for _, w in out])
    return {
        "wall_s": wall,
        "cases_per_s": n_cases / wall,
        "processes": processes,
        "steady_cases_per_s": float(processes * n_cases / per_case.sum()),
        "case_wall_s_median": float(np.median(per_case)),
        "max_top_reaction_N": [min(tops), max(tops)],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=256)
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--chunk", type=int, default=16)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=str(HERE / "sweep_throughput.json"))
    args = p.parse_args()
    result = {
        "cases": args.cases,
        "duration_s": args.duration,
        "segments": 50,
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "load_before": list(os.getloadavg()),
    }
    result["vivjax"] = run_vivjax(args.cases, args.duration, args.chunk, args.workers)
    print(
        f"vivjax: {args.cases} cases in {result['vivjax']['wall_s']:.1f} s, "
        f"{result['vivjax']['cases_per_s']:.3g} cases/s (steady "
        f"{result['vivjax']['steady_cases_per_s']}) on {args.workers} Dask workers",
        flush=True,
    )
    try:
        import moordyn  # noqa: F401
    except ImportError:
        result["moordyn"] = None
        print("moordyn is not installed: pip install moordyn")
    else:
        result["moordyn"] = run_moordyn(args.cases, args.duration, args.workers)
        ratio = result["vivjax"]["cases_per_s"] / result["moordyn"]["cases_per_s"]
        result["ratio_cases_per_s_vivjax_over_moordyn"] = ratio
        steady = result["vivjax"]["steady_cases_per_s"]
        if steady:
            result["ratio_steady_vivjax_over_moordyn"] = steady / result["moordyn"]["cases_per_s"]
        print(
            f"MoorDyn: {args.cases} cases in {result['moordyn']['wall_s']:.1f} s, "
            f"{result['moordyn']['cases_per_s']:.3g} cases/s on {args.workers} processes"
        )
        print(f"ratio vivjax / MoorDyn (cases per second, end to end): {ratio:.3g}")
    result["load_after"] = list(os.getloadavg())
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
