# ruff: noqa: E501
"""The damped deck: the benchmark riser with critical axial damping, vivjax run vs library vs MoorDyn.

The deck of :mod:`common` with ``axial_damping_ratio = 1.0`` (the highest axial mode of the
chain critically damped; MoorDyn's BA = -1), the surge of :mod:`common`, 50 segments,
``DURATION`` simulated seconds with outputs every 0.5 s (the example's settings). For each
of the solvers dopri5, verlet and imex, in one process, round after round:

- ``library``: :func:`vivjax._solvers.simulate.simulate` from the static state in one chunk,
  no post-processing or file (what the library benchmarks measure);
- ``cli``: :func:`vivjax._pipeline.run_dynamics`, what ``vivjax run`` does after parsing the
  config: statics, modal set-up, the chunked integration, post-processing, checkpoints and
  the HDF5 file; ``cli_dynamics`` is the same less the statics; with ``--marginal``, the
  solver also runs 3 x the duration, and the extra steps' cost (the difference of the two
  runs, less the statics) gives ``marginal_cli_over_library``, free of the run's fixed
  costs (statics, the file's layout, the partial folder's removal).

Both after a first call that compiles, with JAX started as the CLI starts it
(:func:`vivjax.cli.start_jax`: its XLA flags and ``EQX_ON_ERROR=nan``). MoorDyn (``pip install moordyn``, the extra
``.[bench]``): RK2 and RK4 at dtM = 12.5 ms, one ``Step`` per dtM from Python, from its own
static equilibrium. Writes ``damped.json`` beside this file (ratios per round; the host's
load average before and after).

    python experiments/bench/damped.py [--rounds 3] [--duration 300]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from vivjax.cli import start_jax  # noqa: E402

start_jax()  # as `vivjax run` starts JAX: its XLA flags, EQX_ON_ERROR=nan, the cache

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402
from common import DAMPED_AXIAL_DAMPING_RATIO, SEED, bench_data, machine_load  # noqa: E402

from vivjax import _pipeline as pipeline  # noqa: E402
from vivjax._io.config import parse_config  # noqa: E402
from vivjax._solvers.modes import with_lift_modes, with_structural_damping  # noqa: E402
from vivjax._solvers.simulate import initial_state, simulate  # noqa: E402

OUTPUT_INTERVAL = 0.5
DTM = 12.5e-3


def deck(solver: str, duration: float):
    data = bench_data(50, axial_damping_ratio=DAMPED_AXIAL_DAMPING_RATIO)
    data["simulation"].update(duration=duration, output_interval=OUTPUT_INTERVAL, solver=solver)
    return parse_config(yaml.safe_dump(data), "yaml", base_dir=SEED.parent)


class Case:
    """One solver on the damped deck: the library call and the CLI path, compiled."""

    def __init__(self, solver: str, duration: float, folder: Path):
        self.solver, self.duration = solver, duration
        self.cfg = deck(solver, duration)
        self.path = folder / f"{solver}.h5"
        out = pipeline.run_statics(self.cfg)
        p = out.solution.position
        self.model = with_lift_modes(with_structural_damping(out.model, p), p)
        self.position = p
        self.y0 = initial_state(self.model, jnp.asarray(p))
        self.st = out.settings
        self.phase = {}
        t = time.perf_counter()
        self.steps = self.library()
        self.cli()
        self.first = time.perf_counter() - t

    def library(self) -> int:
        st = self.st
        tr = simulate(
            self.model,
            self.y0,
            self.duration,
            OUTPUT_INTERVAL,
            solver=self.solver,
            rtol=st.rtol,
            atol=st.atol,
            max_steps=st.max_steps,
            step_position=self.position,
            chunk_outputs=10**9,  # one chunk
            progress=False,
        )
        return tr.steps

    def cli(self):
        statics = pipeline.run_statics

        def timed(config):
            t = time.perf_counter()
            out = statics(config)
            self.phase["statics"] = time.perf_counter() - t
            return out

        pipeline.run_statics = timed
        try:
            pipeline.run_dynamics(self.cfg, self.path, progress=False)
        finally:
            pipeline.run_statics = statics

    def round(self) -> dict:
        t = time.perf_counter()
        steps = self.library()
        lib = time.perf_counter() - t
        t = time.perf_counter()
        self.cli()
        cli = time.perf_counter() - t
        dyn = cli - self.phase["statics"]
        return dict(
            steps=steps,
            library_s=lib,
            cli_s=cli,
            cli_statics_s=self.phase["statics"],
            library_us_per_step=lib / steps * 1e6,
            cli_us_per_step=cli / steps * 1e6,
            cli_dynamics_us_per_step=dyn / steps * 1e6,
            cli_over_library=cli / lib,
            cli_dynamics_over_library=dyn / lib,
        )


def moordyn_wall(duration: float, scheme: str) -> dict:
    from moordyn_case import MoorDynCase

    md = MoorDynCase(50, dtm=DTM, tscheme=scheme, axial_damping_ratio=DAMPED_AXIAL_DAMPING_RATIO)
    try:
        wall = md.time_steps(duration)
        finite = bool(np.all(np.isfinite(md.node_positions())))
    finally:
        md.close()
    return dict(
        scheme=scheme, dtm=DTM, wall_s=wall, steps=int(round(duration / DTM)), finite=finite
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--solvers", default="dopri5,verlet,imex")
    ap.add_argument(
        "--marginal",
        default="imex",
        help="solvers also run at 3 x the duration: the cost of the extra steps, CLI over "
        "library (the fixed costs of a run cancel; empty: none)",
    )
    args = ap.parse_args()
    try:
        from run_all import machine

        host = machine()
    except (ImportError, SystemExit):  # run_all needs the extra .[bench]
        import platform

        host = dict(platform=platform.platform(), cores=os.cpu_count())
    result = dict(machine=host, load_start=machine_load(), duration=args.duration)
    try:
        import moordyn  # noqa: F401

        have_md = True
    except ImportError:
        have_md = False
    folder = Path(tempfile.mkdtemp(prefix="damped_bench_"))
    cases, longer = {}, {}
    for s in args.solvers.split(","):
        cases[s] = Case(s, args.duration, folder)
        print(f"{s}: compiled and first runs in {cases[s].first:.1f} s", flush=True)
    for s in filter(None, args.marginal.split(",")):
        longer[s] = Case(s, 3 * args.duration, folder)
    rounds = []
    for r in range(args.rounds):
        row = {"load": os.getloadavg()[0]}
        if have_md:
            row["moordyn"] = {sc: moordyn_wall(args.duration, sc) for sc in ("RK2", "RK4")}
        for s, case in cases.items():
            row[s] = case.round()
            if have_md:
                for sc, md in row["moordyn"].items():
                    row[s][f"library_over_moordyn_{sc}"] = row[s]["library_s"] / md["wall_s"]
                    row[s][f"cli_over_moordyn_{sc}"] = row[s]["cli_s"] / md["wall_s"]
            if s in longer:
                long = longer[s].round()
                x = row[s]
                extra = long["steps"] - x["steps"]
                lib = (long["library_s"] - x["library_s"]) / extra
                cli = (
                    long["cli_s"] - long["cli_statics_s"] - x["cli_s"] + x["cli_statics_s"]
                ) / extra
                x["marginal_library_us_per_step"] = lib * 1e6
                x["marginal_cli_us_per_step"] = cli * 1e6
                x["marginal_cli_over_library"] = cli / lib
                print(
                    f"round {r} {s} at 3 x the duration: the extra {extra} steps cost "
                    f"{lib * 1e6:.1f} us each in the library, {cli * 1e6:.1f} in the CLI "
                    f"(ratio {cli / lib:.2f})",
                    flush=True,
                )
            x = row[s]
            print(
                f"round {r} {s}: {x['steps'] / args.duration:.0f} steps/s, library "
                f"{x['library_us_per_step']:.1f} us/step, cli {x['cli_us_per_step']:.1f} "
                f"(dynamics {x['cli_dynamics_us_per_step']:.1f}), cli/library "
                f"{x['cli_over_library']:.2f} (dynamics {x['cli_dynamics_over_library']:.2f})"
                + (
                    f", cli/MoorDyn RK2 {x['cli_over_moordyn_RK2']:.2f}, RK4 {x['cli_over_moordyn_RK4']:.2f}"
                    if have_md
                    else ""
                ),
                flush=True,
            )
        if have_md:
            print(
                f"round {r} MoorDyn: "
                + ", ".join(
                    f"{k} {v['wall_s']:.3f} s ({v['wall_s'] / v['steps'] * 1e6:.1f} us/step, finite {v['finite']})"
                    for k, v in row["moordyn"].items()
                ),
                flush=True,
            )
        rounds.append(row)
    result["rounds"] = rounds
    summary = {}
    for s in cases:
        keys = [k for k in rounds[0][s] if "over_library" in k or "over_moordyn" in k]
        summary[s] = {
            k: dict(
                median=float(np.median([row[s][k] for row in rounds])),
                min=float(min(row[s][k] for row in rounds)),
                max=float(max(row[s][k] for row in rounds)),
            )
            for k in keys
        }
        summary[s]["steps_per_simulated_s"] = rounds[0][s]["steps"] / args.duration
    result["summary"] = summary
    result["load_end"] = machine_load()
    (HERE / "damped.json").write_text(json.dumps(result, indent=1))
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
