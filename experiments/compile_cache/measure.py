"""Wall time of `vivjax run` on the seed riser (4 simulated seconds) in a first process
with an empty persistent compilation cache and in a second process that finds it filled,
against the same run with a diffrax progress meter inside the compiled solve (a host
callback, which the cache skips). Prints a table and writes results.json next to this file.

    python experiments/compile_cache/measure.py
"""

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SEED = ROOT / "experiments" / "scr_3000m" / "riser.toml"

METER = r"""
import sys, time, jax
jax.config.update("jax_enable_x64", True)
jax.config.update("jax_compilation_cache_dir", sys.argv[1])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
import diffrax, jax.numpy as jnp
from vivjax import build_model, initial_positions, initial_state, load_config, solve_statics
from vivjax._physics.dynamics import rhs  # internal: the raw diffrax solve is what is cached
t = time.perf_counter()
cfg = load_config(sys.argv[2])
model, st = build_model(cfg)
y0 = initial_state(model, solve_statics(model, initial_positions(cfg)).position)
ts = jnp.linspace(0.5, 4.0, 8)
sol = diffrax.diffeqsolve(diffrax.ODETerm(rhs), diffrax.Dopri5(), 0.0, 4.0, None, y0, args=model,
    saveat=diffrax.SaveAt(ts=ts), stepsize_controller=diffrax.PIDController(rtol=1e-6, atol=1e-8),
    max_steps=100000, progress_meter=diffrax.TqdmProgressMeter())
jax.block_until_ready(sol.ys)
print(time.perf_counter() - t)
"""


def timed(cmd, env):
    t = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-2000:])
    return time.perf_counter() - t, p.stdout


def main():
    work = Path(tempfile.mkdtemp())
    cfg = work / "riser.toml"
    cfg.write_text(SEED.read_text().replace("duration = 300.0", "duration = 4.0"))
    rows = {}
    for label, cache in (("chunked (vivjax run)", work / "cache_run"),):
        env = dict(os.environ, VIVJAX_CACHE_DIR=str(cache))
        cmd = [
            sys.executable,
            "-m",
            "vivjax.cli",
            "run",
            str(cfg),
            "-o",
            str(work / "o.h5"),
            "--no-progress",
        ]
        first, _ = timed(cmd, env)
        second, _ = timed(cmd, env)
        rows[label] = (first, second)
    cache = work / "cache_meter"
    cmd = [sys.executable, "-c", METER, str(cache), str(cfg)]
    first, _ = timed(cmd, dict(os.environ))
    second, _ = timed(cmd, dict(os.environ))
    rows["diffrax progress meter (one solve)"] = (first, second)
    print(f"{'variant':40s} {'1st process [s]':>16s} {'2nd process [s]':>16s}")
    for k, (a, b) in rows.items():
        print(f"{k:40s} {a:16.1f} {b:16.1f}")
    out = {
        "machine": platform.platform(),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d"),
        "python": platform.python_version(),
        "case": "seed riser, 50 segments, statics + 4 s of dynamics, whole process wall time",
        "results_s": {k: {"first": a, "second": b} for k, (a, b) in rows.items()},
    }
    (HERE / "results.json").write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
