"""Frequency-domain VIV over current profiles: profiles per second on the example riser.

The example riser (``src/vivjax/examples/scr_3000m.toml``: 50 segments, linear current
2 m/s at the surface to 0 at 1000 m, ramped, so the statics are in still water) with the
fatigue config of ``experiments/scr_3000m/fatigue.toml``, zeta = 0.005, dominant-mode
rule. Once: statics and the wet modes (every mode, ``solve_modes`` with 3 (N + 1)), timed
apart. Then for P = 1, 16, 256 profiles, factors on the config's current evenly spaced from
0.25 to 1.25 with equal probabilities, ``vivjax.viv._profiles.predict_viv_profiles`` with
the modes given (the union of candidates, the stress per unit amplitude of every
candidate, the vmapped response of the profiles in chunks of 64, the long-term damage):

- compile: the first call's wall time less the steady time (tracing and XLA compilation of
  the programs for that P; JAX's persistent cache is not used);
- steady: the median of 3 further calls; profiles per second = P / steady.

For comparison the steady time of one ``predict_viv`` call (one profile, its own problem
build) at the config's current. Writes ``viv_profiles.json`` next to this file.

    python experiments/bench/viv_profiles.py [--counts 1 16 256] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CONFIG = ROOT / "src" / "vivjax" / "examples" / "scr_3000m.toml"
FATIGUE = ROOT / "experiments" / "scr_3000m" / "fatigue.toml"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[1, 16, 256])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()

    from vivjax import load_config, load_fatigue_config, run_statics, solve_modes
    from vivjax.viv import predict_viv, predict_viv_profiles

    config = load_config(CONFIG)
    fatigue = load_fatigue_config(FATIGUE)
    t0 = time.perf_counter()
    out = run_statics(config)
    model, r = out.model, out.solution.position
    t_statics = time.perf_counter() - t0
    t0 = time.perf_counter()
    # the example's Ca is a constant, so these are the modes predict_viv solves for
    modes = solve_modes(model, r, count=3 * model.n_nodes)
    t_modes = time.perf_counter() - t0

    def single():
        return predict_viv(model, r, modes=modes, fatigue=fatigue)

    first = time.perf_counter()
    single()
    single_first = time.perf_counter() - first
    single_rounds = []
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        pred = single()
        single_rounds.append(time.perf_counter() - t0)

    rows = []
    for n in args.counts:
        scales = np.linspace(0.25, 1.25, n) if n > 1 else np.ones(1)
        prob = np.full(n, 1.0 / n)

        def run(scales=scales, prob=prob):
            return predict_viv_profiles(model, r, scales, prob, modes=modes, fatigue=fatigue)

        t0 = time.perf_counter()
        sweep = run()
        t_first = time.perf_counter() - t0
        times = []
        for _ in range(args.rounds):
            t0 = time.perf_counter()
            sweep = run()
            times.append(time.perf_counter() - t0)
        steady = statistics.median(times)
        row = dict(
            profiles=n,
            candidate_modes=int(len(sweep.modes)),
            first_call_s=t_first,
            compile_s=max(t_first - steady, 0.0),
            steady_s=steady,
            steady_rounds_s=times,
            profiles_per_second=n / steady,
            long_term_life_years=sweep.critical["life"],
        )
        rows.append(row)
        print(json.dumps(row))

    result = dict(
        config=str(CONFIG.relative_to(ROOT)),
        segments=int(model.n_segments),
        modes_solved=int(len(modes.frequency)),
        statics_s=t_statics,
        modes_s=t_modes,
        single_predict_viv=dict(
            first_call_s=single_first,
            steady_s=statistics.median(single_rounds),
            steady_rounds_s=single_rounds,
            candidate_modes=int(len(pred.modes)),
        ),
        rounds=args.rounds,
        chunk_profiles=64,
        rows=rows,
        host=dict(
            cpu=cpu_model(),
            cores=os.cpu_count(),
            load_average_1min=os.getloadavg()[0],
            note="shared machine: other processes were running during the measurement",
        ),
        jax=jax.__version__,
        backend=jax.default_backend(),
    )
    (HERE / "viv_profiles.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "rows"}, indent=2))


if __name__ == "__main__":
    main()
