# ruff: noqa: E501
"""Run the vivjax vs MoorDyn benchmarks, print a table and write results.json.

    python experiments/bench/run_all.py            # everything
    python experiments/bench/run_all.py --quick    # 50 and 100 segments, batch of 8 only

Needs the optional extra ``.[bench]`` (moordyn, moorpy). Method and targets: docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap
from importlib import metadata
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import parity  # noqa: E402
import profile_rhs  # noqa: E402
import timing  # noqa: E402

TARGETS = dict(
    single_ratio_50=1.0,
    batch64_per_case_ratio=0.2,
    gradient_ratio=4.0,
    first_compile_s=15.0,
    cached_compile_s=2.0,
)


def machine() -> dict:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for pkg in ["vivjax", "jax", "jaxlib", "equinox", "diffrax", "numpy", "moordyn", "moorpy"]:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return dict(
        date=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        platform=platform.platform(),
        cpu=cpu,
        cores=os.cpu_count(),
        python=platform.python_version(),
        versions=versions,
        xla_flags=os.environ.get("XLA_FLAGS", ""),
    )


CACHE_SCRIPT = textwrap.dedent("""
    import sys, time, json
    sys.path.insert(0, {here!r})
    import jax
    jax.config.update("jax_compilation_cache_dir", {cache!r})
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    import timing
    model, y0 = timing.static_start(50)
    forward, _ = timing.make_forward(1.0)
    t = time.perf_counter()
    jax.block_until_ready(forward(model, y0))
    first = time.perf_counter() - t
    t = time.perf_counter()
    jax.block_until_ready(forward(model, y0))
    print(json.dumps(dict(first=first, second=time.perf_counter() - t)))
""")


def persistent_cache() -> dict:
    """First call of the forward solve in two fresh processes sharing a compilation cache."""
    with tempfile.TemporaryDirectory() as cache:
        script = CACHE_SCRIPT.format(here=str(HERE), cache=cache)
        env = dict(os.environ, EQX_ON_ERROR="nan")
        out = []
        for _ in range(2):
            res = subprocess.run(
                [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True
            )
            out.append(json.loads(res.stdout.strip().splitlines()[-1]))
    return dict(
        cold_first_call=out[0]["first"], warm_first_call=out[1]["first"], run_time=out[1]["second"]
    )


def gradient_memory(n_segments=100, duration=600.0, **kw):
    """The memory case: the table gradient of a 600 s run at 100 segments."""
    g = timing.gradient(n_segments, duration, repeats=1, fd=False, **kw)
    return g


def single_cases(sizes):
    """Verlet and IMEX at every size, Dopri5 for contrast up to 100 segments (MoorDyn
    timed once per size)."""
    print("single case ...", flush=True)
    single, dopri, imex = [], [], []
    for n, d in sizes.items():
        one = timing.single_case(n, d, repeats=5)
        single.append(one)
        imex.append(timing.single_case(n, d, solver="imex", repeats=5, moordyn=one["moordyn"]))
        print(f"  N={n}: ratio {one['ratio']:.2f}, imex {imex[-1]['ratio']:.2f}", flush=True)
        if n <= 100:
            dopri.append(
                timing.single_case(n, min(d, 10.0), solver="dopri5", moordyn=one["moordyn"])
            )
    for case in single + dopri + imex:
        case.pop("moordyn", None)
    return single, dopri, imex


def batches_for(sizes, solvers=("verlet", "imex")):
    out = {}
    for solver in solvers:
        rows, md_case = [], None
        for b in sizes:
            one = timing.batched(50, b, 2.0, solver=solver, md_per_case=md_case)
            md_case = one["moordyn_per_case"]
            rows.append(one)
        out[solver] = rows
    return out


SECTIONS = (
    "parity",
    "accuracy",
    "single",
    "batch",
    "gradient",
    "memory",
    "scaling",
    "implicit",
    "profile",
    "cache",
)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(HERE / "results.json"))
    ap.add_argument(
        "--only",
        default="",
        help=f"comma-separated sections to re-measure ({', '.join(SECTIONS)}), "
        "updating --out in place",
    )
    args = ap.parse_args(argv)
    only = [x for x in args.only.split(",") if x]
    for x in only:
        if x not in SECTIONS:
            ap.error(f"--only: unknown section {x!r}; allowed: {', '.join(SECTIONS)}")
    # windows of about 0.1 s of wall time or more per run: shorter ones are noise on a
    # shared machine (both codes take 10-20 ms for 10 simulated s at 50 segments)
    sizes = {50: 30.0, 100: 10.0} if args.quick else {50: 60.0, 100: 30.0, 200: 8.0, 400: 3.0}
    batch_sizes = [8] if args.quick else [8, 64, 256]
    run = (
        set(only)
        if only
        else set(SECTIONS) - ({"memory", "scaling", "implicit"} if args.quick else set())
    )
    if only and Path(args.out).exists():
        res = json.loads(Path(args.out).read_text())
        res.setdefault("remeasured", []).append(
            dict(sections=only, **machine(), load=list(os.getloadavg()))
        )
    else:  # a whole run, or --only into a new file (then it holds those sections only)
        res = dict(machine=machine(), targets=TARGETS, load_start=list(os.getloadavg()))
    if "parity" in run:
        print("parity ...", flush=True)
        res["statics"] = [parity.statics_parity(n) for n in (50, 100)]
        dyn = parity.dynamic_parity(50, 60.0)
        dyn.pop("series")
        res["dynamics"] = dyn
    if "accuracy" in run:
        print("accuracy ...", flush=True)
        res["accuracy"] = timing.accuracy(50, 10.0)
    if "single" in run:
        res["single"], res["single_dopri5"], res["single_imex"] = single_cases(sizes)
    if "batch" in run:
        print("batches ...", flush=True)
        b = batches_for(batch_sizes)
        res["batch"], res["batch_imex"] = b["verlet"], b["imex"]
    if "gradient" in run:
        print("gradient ...", flush=True)
        res["gradient"] = timing.gradient(50, 5.0)
        res["gradient_imex"] = timing.gradient(50, 5.0, solver="imex")
        # the same gradient through diffrax's loop, for contrast (no FD)
        res["gradient_diffrax"] = timing.gradient(50, 5.0, loop="diffrax", fd=False)
        # each step under jax.checkpoint (O(steps) memory), and the floor of reverse mode
        res["gradient_step_checkpoint"] = timing.gradient(50, 5.0, checkpoint="step", fd=False)
        # the reverse pass that linearises blocks of steps together (vivjax._solvers.fixed_step)
        res["gradient_batched"] = timing.gradient(50, 5.0, checkpoint="batched", fd=False)
        res["gradient_floor"] = [timing.gradient_floor(n) for n in (50, 100)]
    if "memory" in run:
        print("gradient memory, 600 s at 100 segments ...", flush=True)
        res["gradient_memory"] = gradient_memory()
        # the loss's forces one output at a time under jax.checkpoint, then also each step
        res["gradient_memory_loss_remat"] = gradient_memory(loss_remat=True)
        res["gradient_memory_step"] = gradient_memory(checkpoint="step", loss_remat=True)
        # the target's configuration: every step's carry stored, steps linearised in blocks
        res["gradient_memory_batched"] = gradient_memory(
            checkpoint="batched", loss_remat=True, paired_rounds=4
        )
    if "scaling" in run:
        print("duration scaling ...", flush=True)
        res["duration_scaling"] = timing.duration_scaling(50)
    if "implicit" in run:
        res["implicit"] = [timing.implicit_case(50, 1.0)]
    if "profile" in run:
        print("profile ...", flush=True)
        res["rhs_profile_50"] = profile_rhs.profile(50)
    if "cache" in run:
        print("persistent cache ...", flush=True)
        try:
            res["persistent_cache"] = persistent_cache()
        except subprocess.CalledProcessError as err:
            res["persistent_cache"] = dict(error=err.stderr[-2000:])
    if not only:
        res["load_end"] = list(os.getloadavg())
    Path(args.out).write_text(json.dumps(res, indent=1))
    import report

    print(report.markdown(res))
    return res


if __name__ == "__main__":
    main()
