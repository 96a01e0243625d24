"""Calibration turnaround: how long a user waits for ``vivjax calibrate`` on each campaign.

    python experiments/bench/calibration_turnaround.py [--only fixed,forced] [--out FILE]
        [--method levenberg_marquardt] [--no-compile-times]

For each shipped campaign (``calibration/rigid_cylinder/calibrate_fixed.toml``,
``calibrate_forced.toml``, ``calibrate_fixed_rough.toml``,
``calibrate_forced_response.toml``, ``calibration/flexible_riser/calibrate_flexible.toml``,
``calibrate_towed.toml``), as shipped or with ``--method`` in place of its optimiser
(then at most 30 iterations, and a tolerance of 1e-10 where the config has none, so that
a method that converges stops there):

- **turnaround**: ``vivjax calibrate CONFIG -o FITTED`` in a fresh process (JAX's import,
  the records, compilation, the fit, the Gauss-Newton covariance, the file; no plots, an
  empty persistent compilation cache), wall time to its exit;
- **compile**: in this process, for the problem of that config, the first call of the
  jitted loss and of the jitted loss-and-gradient minus a steady call (the best of 3),
  and the steady times themselves.

Prints a table and writes ``experiments/bench/calibration_turnaround.json`` (the host, the
load average before and after each campaign, the package versions). On shared cores
compare the numbers of one run with each other, not across runs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGNS = {
    "fixed": ROOT / "calibration" / "rigid_cylinder" / "calibrate_fixed.toml",
    "forced": ROOT / "calibration" / "rigid_cylinder" / "calibrate_forced.toml",
    "fixed_rough": ROOT / "calibration" / "rigid_cylinder" / "calibrate_fixed_rough.toml",
    "forced_response": ROOT / "calibration" / "rigid_cylinder" / "calibrate_forced_response.toml",
    "flexible": ROOT / "calibration" / "flexible_riser" / "calibrate_flexible.toml",
    "towed": ROOT / "calibration" / "flexible_riser" / "calibrate_towed.toml",
}
METHODS = ("adam", "lbfgs", "levenberg_marquardt")


def _no_plots(config: Path, method: str | None = None) -> Path:
    """A copy of ``config`` with plots off (and ``method`` as its optimiser), in the
    config's folder (its records are named relative to it) under a hidden name; the caller
    removes it."""
    text = config.read_text()
    lines = [ln for ln in text.splitlines() if not ln.strip().startswith("plots =")]
    if method is not None:
        drop = ("method =", "iterations =", "tolerance =", "learning_rate =", "memory_size =")
        old = [ln for ln in lines if ln.strip().startswith("tolerance =")]
        lines = [ln for ln in lines if not ln.strip().startswith(drop)]
        at = lines.index("[calibration.optimizer]") + 1
        tolerance = old[0].split("=")[1].split("#")[0].strip() if old else "1e-10"
        lines[at:at] = [f'method = "{method}"', "iterations = 30", f"tolerance = {tolerance}"]
    text = "\n".join(lines) + "\n"
    if "[calibration.output]" in text:
        text = text.replace("[calibration.output]", "[calibration.output]\nwrite_plots = false")
    else:
        text += "\n[calibration.output]\nwrite_plots = false\n"
    path = config.with_name(f".turnaround_{config.stem}.toml")
    path.write_text(text)
    return path


def turnaround(config: Path, method: str | None = None) -> dict:
    """Wall time of ``vivjax calibrate`` in a fresh process with an empty compilation cache."""
    with tempfile.TemporaryDirectory() as tmp:
        cfg = _no_plots(config, method)
        env = {**os.environ, "VIVJAX_CACHE_DIR": str(Path(tmp) / "cache")}  # empty cache
        start = time.perf_counter()
        try:
            p = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "vivjax.cli",
                    "calibrate",
                    str(cfg),
                    "-o",
                    str(Path(tmp) / "fitted.h5"),
                    "--no-progress",
                ],
                capture_output=True,
                text=True,
                env=env,
            )
        finally:
            cfg.unlink(missing_ok=True)
        wall = time.perf_counter() - start
        summary = p.stdout.strip().splitlines()[0] if p.stdout.strip() else p.stderr[-300:]
        return {"wall_s": wall, "returncode": p.returncode, "summary": summary}


def compile_times(config: Path) -> dict:
    """First-call minus steady-call times of the jitted loss and loss-and-gradient."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from vivjax.calibration import build_problem, load_calibration_config, loss_and_grad, total_loss

    problem = build_problem(load_calibration_config(config))
    theta = jnp.asarray(problem.parameters.initial_theta())
    arrays = (problem.base_hydrodynamics, problem.batches)
    params, smooth = problem.parameters, problem.config.smoothness
    loss = eqx.filter_jit(lambda th, a: total_loss(th, a, params, smooth))
    grad = loss_and_grad(problem)

    def timed(fn):
        start = time.perf_counter()
        jax.block_until_ready(fn())
        first = time.perf_counter() - start
        steady = []
        for _ in range(3):
            start = time.perf_counter()
            jax.block_until_ready(fn())
            steady.append(time.perf_counter() - start)
        return first - min(steady), min(steady)

    loss_compile, loss_steady = timed(lambda: loss(theta, arrays))
    grad_compile, grad_steady = timed(lambda: grad(theta))
    return {
        "runs": sum(len(names) for names in problem.run_names),
        "parameters": int(theta.size),
        "forward_compile_s": loss_compile,
        "forward_s": loss_steady,
        "gradient_compile_s": grad_compile,
        "gradient_s": grad_steady,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", default=",".join(CAMPAIGNS), help="comma-separated campaigns")
    p.add_argument("--out", default=str(Path(__file__).with_name("calibration_turnaround.json")))
    p.add_argument("--method", choices=METHODS, help="optimiser in place of the config's")
    p.add_argument("--no-compile-times", action="store_true", help="turnaround only")
    args = p.parse_args()
    import jax

    jax.config.update("jax_enable_x64", True)
    names = [n for n in args.only.split(",") if n]
    unknown = sorted(set(names) - set(CAMPAIGNS))
    if unknown:
        print(f"--only: unknown campaign(s) {unknown}; allowed: {', '.join(CAMPAIGNS)}")
        return 2
    results = {}
    for name in names:
        load0 = os.getloadavg()
        row = {"config": str(CAMPAIGNS[name].relative_to(ROOT)), "method": args.method}
        row.update(turnaround(CAMPAIGNS[name], args.method))
        line = f"{name:16s} turnaround {row['wall_s']:7.1f} s (exit {row['returncode']}); "
        if not args.no_compile_times:
            row.update(compile_times(CAMPAIGNS[name]))
            line += (
                f"{row['runs']} runs, {row['parameters']} parameters; compile forward "
                f"{row['forward_compile_s']:.1f} s, gradient {row['gradient_compile_s']:.1f} s; "
                f"steady forward {row['forward_s']:.3f} s, gradient {row['gradient_s']:.3f} s; "
            )
        row["load_before_after"] = [load0[0], os.getloadavg()[0]]
        results[name] = row
        print(line + row["summary"], flush=True)
    import equinox
    import optax

    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "versions": {
            "jax": jax.__version__,
            "equinox": equinox.__version__,
            "optax": optax.__version__,
        },
        "campaigns": results,
    }
    tmp = Path(args.out).with_suffix(".json.tmp")
    tmp.write_text(json.dumps(out, indent=1))
    shutil.move(tmp, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
