"""Where the reverse pass of ``checkpoint="batched"`` spends its time, per step.

    python experiments/bench/reverse_split.py [--segments 100] [--blocks 40] [--rounds 8]
                                              [--out reverse_split.json]

On carries stored by a real forward run of the benchmark riser with coefficient tables
(:func:`timing.table_model`, Verlet at its default step), three compiled loops over
``--blocks`` blocks of ``vivjax.fixed_step.BLOCK_STEPS`` steps:

- ``forward``: each step from its stored carry, one after another (what a forward run
  costs per step, without the dependence between steps);
- ``reverse``: the backward pass of ``checkpoint="batched"``: a block's steps linearised in
  one ``jax.vmap`` of ``jax.vjp``, then transposed in reverse order, carrying the state's
  cotangent and accumulating that of the 54 table entries (the outputs' cotangents are
  left out: here only the last carry has one);
- ``reverse_state_only``: the same without the tables' cotangent, which bounds what any
  change to the parameters' path could save.

The model is an argument of the compiled functions, as in the benchmark's gradient (a
model captured as a constant folds its derived arrays into the program and runs faster).
The loops are timed in alternation; ratios are medians over rounds of the ratio within a
round, since this machine's speed drifts between minutes (docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import timing  # noqa: E402

from vivjax import fixed_step  # noqa: E402


def _total(tree):
    return sum(jnp.sum(x) for x in jax.tree_util.tree_leaves(tree))


def build(n_segments: int, n_blocks: int):
    """The three loops and their arguments."""
    block = fixed_step.BLOCK_STEPS
    model, y0 = timing.table_model(n_segments)
    dt, _ = timing.fixed_step(model, y0, "verlet", 0.1)
    term, method = fixed_step.rhs_term(), fixed_step.FIXED_STEP_SOLVERS["verlet"]()
    n_steps = n_blocks * block
    t0, h = jnp.asarray(0.0), jnp.asarray(dt)
    _, before = jax.jit(lambda m, y: fixed_step._run((m, y, t0, h), n_blocks, block, "verlet",
                                                     "keep"))(model, y0)
    index = jnp.arange(n_steps, dtype=float)
    blocks = jax.tree_util.tree_map(lambda x: x.reshape((n_blocks, block) + x.shape[1:]),
                                    (before, index))
    theta = timing._table_values(model)

    def step_of(th, m, carry, i):
        return fixed_step._step(method, term, eqx.tree_at(timing._table_values, m, th), t0, h,
                                carry, i)

    @jax.jit
    def forward(th, m, blocks):
        def one_block(acc, b):
            def one_step(acc, ci):
                return acc + _total(step_of(th, m, *ci)), None
            return jax.lax.scan(one_step, acc, b)[0], None
        return jax.lax.scan(one_block, 0.0, blocks)[0]

    def make_reverse(with_theta: bool):
        def linearise(th, m, carries, ii):
            if with_theta:
                return jax.vmap(lambda c, i: jax.vjp(
                    lambda th_, c_: step_of(th_, m, c_, i), th, c)[1])(carries, ii)
            return jax.vmap(lambda c, i: jax.vjp(
                lambda c_: step_of(th, m, c_, i), c)[1])(carries, ii)

        def transposed(acc, pull_and_index):
            lam, g = acc
            pull = pull_and_index[0]
            if with_theta:
                g_th, lam = pull(lam)
                return (lam, jax.tree_util.tree_map(jnp.add, g, g_th)), None
            (lam,) = pull(lam)
            return (lam, g), None

        @jax.jit
        def reverse(th, m, blocks):
            def one_block(acc, b):
                pulls = linearise(th, m, *b)
                return jax.lax.scan(transposed, acc, (pulls, b[1]), reverse=True)[0], None
            lam = jax.tree_util.tree_map(lambda x: jnp.ones_like(x[0, 0]), blocks[0])
            acc = (lam, jax.tree_util.tree_map(jnp.zeros_like, th))
            return _total(jax.lax.scan(one_block, acc, blocks, reverse=True)[0])

        return reverse

    loops = dict(forward=forward, reverse=make_reverse(True),
                 reverse_state_only=make_reverse(False))
    return loops, (theta, model, blocks), n_steps


def measure(n_segments=100, n_blocks=40, rounds=8) -> dict:
    loops, args, n_steps = build(n_segments, n_blocks)
    for f in loops.values():
        jax.block_until_ready(f(*args))
    times = {k: [] for k in loops}
    for _ in range(rounds):
        for k, f in loops.items():
            t = time.perf_counter()
            jax.block_until_ready(f(*args))
            times[k].append(time.perf_counter() - t)
    per_step = {k: 1e6 * min(v) / n_steps for k, v in times.items()}
    fwd = np.asarray(times["forward"])
    ratios = {k: float(np.median(np.asarray(times[k]) / fwd)) for k in loops if k != "forward"}
    state_only = float(np.median(np.asarray(times["reverse_state_only"])
                                 / np.asarray(times["reverse"])))
    return dict(segments=n_segments, steps=n_steps, block_steps=fixed_step.BLOCK_STEPS,
                rounds=rounds, best_us_per_step=per_step, median_ratio_to_forward=ratios,
                median_state_only_over_reverse=state_only, jax=jax.__version__)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=100)
    ap.add_argument("--blocks", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    res = measure(args.segments, args.blocks, args.rounds)
    for k, us in res["best_us_per_step"].items():
        print(f"{k:20s} {us:7.1f} us per step (best of {args.rounds})")
    for k, r in res["median_ratio_to_forward"].items():
        print(f"{k} / forward: {r:.2f} (median of the rounds' ratios)")
    print(f"reverse_state_only / reverse: {res['median_state_only_over_reverse']:.3f}")
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=1))
    return res


if __name__ == "__main__":
    main()
