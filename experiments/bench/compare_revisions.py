"""The table gradient of an earlier revision of vivjax and of the working tree, paired.

    python experiments/bench/compare_revisions.py REV [--duration 600] [--rounds 6]
                                                  [--out compare.json]

``REV`` (a git revision) is extracted with ``git archive`` into a temporary folder and
imported as the package ``vivjax_old`` (the package uses relative imports only), so both
versions run in one process, on the same model (built by the working tree's builder; the
older code reads the attributes it knows). The loss is ``timing.gradient``'s: the mean top
reaction over the outputs of the benchmark riser with coefficient tables, Verlet at its
default step, ``checkpoint="batched"``, the loss's forces one output at a time under
``jax.checkpoint``; its gradient w.r.t. the 54 table entries. Forward and gradient are
timed in alternation, the order of the two versions swapped every round; the summary holds
the medians of the per-round ratios (docs/benchmarks.md, eleventh session).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

import timing  # noqa: E402

import vivjax.dynamics  # noqa: E402
import vivjax.fixed_step  # noqa: E402
import vivjax.results  # noqa: E402


def import_revision(rev: str, folder: Path):
    """``src/vivjax`` at ``rev`` as the package ``vivjax_old`` (its fixed_step and results)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src/vivjax"],
                             check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    (folder / "src" / "vivjax").rename(folder / "vivjax_old")
    sys.path.insert(0, str(folder))
    import vivjax_old.fixed_step
    import vivjax_old.results

    # one State class for both, so that the older solvers accept the newer initial state
    for name, mod in list(sys.modules.items()):
        if name.startswith("vivjax_old") and hasattr(mod, "State"):
            mod.State = vivjax.dynamics.State
    return vivjax_old.fixed_step, vivjax_old.results


def make_loss(fixed_step, results, ts, dt, k):
    n_out = ts.shape[0]

    def loss(p, m, y0):
        m = eqx.tree_at(timing._table_values, m, p)
        ys = fixed_step.integrate_fixed_step(m, y0, 0.0, dt, n_out, k, "verlet",
                                             checkpoint="batched")

        def one(a):
            return results.dynamic_results(m, *a)["reaction_top"]

        top = jax.lax.map(jax.checkpoint(one), (ts, ys.position, ys.velocity, ys.lift))
        return jnp.mean(jnp.sqrt(jnp.sum(top**2, axis=-1)))

    return eqx.filter_jit(loss), eqx.filter_jit(jax.value_and_grad(loss))


def measure(rev: str, duration: float, rounds: int, segments: int = 100) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        old_fixed_step, old_results = import_revision(rev, Path(tmp))
        model, y0 = timing.table_model(segments)
        n_out = int(round(duration / 0.1))
        ts = jnp.asarray(np.arange(1, n_out + 1) * 0.1)
        dt, k = timing.fixed_step(model, y0, "verlet", 0.1)
        fns = {"old": make_loss(old_fixed_step, old_results, ts, dt, k),
               "new": make_loss(vivjax.fixed_step, vivjax.results, ts, dt, k)}
        p0 = timing._table_values(model)
        first, grads, losses = {}, {}, {}
        for key, (f, g) in fns.items():
            t = time.perf_counter()
            jax.block_until_ready(f(p0, model, y0))
            tf = time.perf_counter() - t
            t = time.perf_counter()
            val, gr = jax.block_until_ready(g(p0, model, y0))
            first[key] = dict(forward=tf, gradient=time.perf_counter() - t)
            losses[key] = float(val)
            grads[key] = np.concatenate([np.ravel(x) for x in gr])
        rec = {key: [] for key in fns}
        for i in range(rounds):
            for key in (list(fns) if i % 2 == 0 else list(fns)[::-1]):
                f, g = fns[key]
                t = time.perf_counter()
                jax.block_until_ready(f(p0, model, y0))
                tf = time.perf_counter() - t
                t = time.perf_counter()
                jax.block_until_ready(g(p0, model, y0))
                tg = time.perf_counter() - t
                rec[key].append(dict(forward=tf, gradient=tg, ratio=tg / tf))
                print(f"round {i} {key}: forward {tf:.3f} s, gradient {tg:.3f} s, "
                      f"ratio {tg / tf:.2f}", flush=True)
    arr = {key: {q: np.asarray([r[q] for r in rec[key]]) for q in ("forward", "gradient",
                                                                     "ratio")}
           for key in rec}
    summary = {key: dict(ratio_median=float(np.median(a["ratio"])),
                         ratio_range=[float(a["ratio"].min()), float(a["ratio"].max())],
                         forward_best=float(a["forward"].min()),
                         gradient_best=float(a["gradient"].min()))
               for key, a in arr.items()}
    summary["new_over_old"] = dict(
        forward_median=float(np.median(arr["new"]["forward"] / arr["old"]["forward"])),
        gradient_median=float(np.median(arr["new"]["gradient"] / arr["old"]["gradient"])))
    scale = np.max(np.abs(grads["old"]))
    return dict(revision=rev, duration=duration, segments=segments, steps=n_out * k, step=dt,
                rounds=rec, summary=summary, first_calls=first, loss=losses,
                grad_diff_over_max=float(np.max(np.abs(grads["new"] - grads["old"])) / scale),
                load=list(os.getloadavg()), xla_flags=os.environ.get("XLA_FLAGS", ""),
                jax=jax.__version__)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="git revision to compare the working tree against")
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--segments", type=int, default=100)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    res = measure(args.rev, args.duration, args.rounds, args.segments)
    print(json.dumps(dict(summary=res["summary"], grad_diff_over_max=res["grad_diff_over_max"]),
                     indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
