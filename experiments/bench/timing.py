"""Wall-time benchmarks of vivjax against MoorDyn on the benchmark riser (see common.py).

Every number is the best of ``repeats`` runs after compilation, timed to the result
(``jax.block_until_ready``). vivjax: velocity Verlet at its default constant step
(``solver="verlet"``, 0.9 of the stability limit, rounded to fit the output interval) or
IMEX, both through the lean loop ``vivjax._solvers.fixed_step`` that ``simulate`` uses
(``loop="diffrax"`` for diffrax's loop instead), or Dopri5 with the PID controller;
MoorDyn with its own RK4 at dtM = l0 sqrt(m / EA) (12.9 ms at 50 segments, about 0.7 of its
RK4 stability limit; RK2 is unstable at any step on this undamped line), one ``Step`` call
from Python per dtM carrying the prescribed fairlead motion (``moordyn_coupled``), and once
more with 0.1 s coupling steps so that MoorDyn sub-steps internally (``moordyn_internal``).
Both start from their own static equilibrium at t = 0 and run the same ramped surge.
"""

from __future__ import annotations

import os
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import yaml
from common import SEED, bench_data, vivjax_model
from moordyn_case import MoorDynCase

from vivjax._io.build import build_model, initial_positions
from vivjax._io.config import parse_config
from vivjax._physics.builtin_tables import builtin_table, builtin_table_names
from vivjax._physics.coefficients import CoefficientTable
from vivjax._physics.dynamics import rhs
from vivjax._solvers.fixed_step import integrate_fixed_step
from vivjax._solvers.imex import default_time_step as imex_time_step
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax._solvers.statics import solve_statics
from vivjax._solvers.verlet import stable_time_step
from vivjax.post._quantities import dynamic_results


def _best(fn, repeats):
    best = np.inf
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t)
    return best, out


def _load():
    return round(os.getloadavg()[0], 2)


def static_start(n_segments, **kw):
    cfg, model, settings, r0 = vivjax_model(n_segments=n_segments, **kw)
    st = solve_statics(model, r0)
    return model, initial_state(model, jnp.asarray(st.position))


EVALS_PER_STEP = {"verlet": 1, "imex": 1, "dopri5": 6, "tsit5": 6, "bosh3": 3, "heun": 2}


def fixed_step(model, y0, solver, output_interval):
    """The constant step :func:`vivjax._solvers.simulate.simulate` takes for ``solver`` ("verlet" or
    "imex"): its default, rounded down to a whole number of steps per output. Returns
    (step, steps per output)."""
    dt = float(
        stable_time_step(model) if solver == "verlet" else imex_time_step(model, y0.position, 0.0)
    )
    k = int(np.ceil(output_interval / dt * (1 - 1e-12)))
    return output_interval / k, k


def make_forward(
    duration,
    solver="verlet",
    output_interval=0.1,
    rtol=1e-6,
    atol=1e-8,
    max_steps=200_000,
    dt0=None,
    loop="fixed",
):
    """A jitted forward run returning saved states, steps and rejected steps.

    ``verlet`` and ``imex`` run as :func:`vivjax._solvers.simulate.simulate` runs them: the
    lean constant-step loop (:func:`vivjax._solvers.fixed_step.integrate_fixed_step`) at the
    default step rounded to the outputs (``dt0`` overrides it; the step is an argument of
    the compiled function). ``loop="diffrax"`` runs them through ``diffrax.diffeqsolve``
    instead, for contrast; the other solvers always go through diffrax."""
    n_out = int(round(duration / output_interval))
    ts = jnp.asarray(np.arange(1, n_out + 1) * output_interval)
    fixed = solver in ("verlet", "imex")

    @eqx.filter_jit
    def run(model, y0, dt):
        sol = solve_dynamics(
            model,
            y0,
            0.0,
            ts[-1],
            ts,
            solver=solver,
            rtol=rtol,
            atol=atol,
            max_steps=max_steps,
            dt0=dt,
            throw=False,
        )
        return sol.ys, sol.stats["num_steps"], sol.stats["num_rejected_steps"]

    @eqx.filter_jit
    def run_fixed(model, y0, dt, k):
        ys = integrate_fixed_step(model, y0, 0.0, dt, n_out, k, solver)
        return ys, jnp.asarray(n_out * k), jnp.asarray(0)

    def forward(model, y0):
        if not fixed:
            return run(model, y0, None)
        if dt0 is None:
            dt, k = fixed_step(model, y0, solver, output_interval)
        else:  # given outside a trace (a vmapped batch traces the model)
            k = int(round(output_interval / dt0))
            dt = output_interval / k
        if loop == "diffrax":
            return run(model, y0, jnp.asarray(dt))
        return run_fixed(model, y0, jnp.asarray(dt), k)

    return forward, ts


def moordyn_forward(n_segments, duration, repeats=3, cd=None):
    """MoorDyn wall time (s) for ``duration`` from statics, coupled at dtM and at 0.1 s."""
    best_c = best_i = np.inf
    dtm = None
    for _ in range(repeats):
        md = MoorDynCase(n_segments, cd=cd, tscheme="RK4")
        dtm = md.dtm
        best_c = min(best_c, md.time_steps(duration))
        md.close()
        md = MoorDynCase(n_segments, cd=cd, tscheme="RK4")
        _, _, _, wall = md.run(duration, 0.1, coupling_dt=0.1)
        best_i = min(best_i, wall)
        md.close()
    return dict(
        dtm=dtm,
        steps=int(round(duration / dtm)),
        coupled=best_c,
        internal=best_i,
        duration=duration,
    )


def rhs_cost(model, y0, evals=1000, repeats=3):
    """Wall time of one right-hand side evaluation inside a compiled loop (s)."""

    @eqx.filter_jit
    def loop(model, y0):
        def body(y, t):
            d = rhs(t, y, model)
            return jax.tree_util.tree_map(lambda a, b: a + 1e-9 * b, y, d), None

        return jax.lax.scan(body, y0, jnp.arange(evals) * 1e-3)[0].position

    jax.block_until_ready(loop(model, y0))
    best, _ = _best(lambda: loop(model, y0), repeats)
    return best / evals


def single_case(
    n_segments, duration, solver="verlet", rtol=1e-6, atol=1e-8, repeats=3, moordyn=None
):
    """vivjax / MoorDyn wall time per simulated second for one case (``moordyn``: a result
    of :func:`moordyn_forward` to reuse)."""
    model, y0 = static_start(n_segments)
    forward, _ = make_forward(duration, solver=solver, rtol=rtol, atol=atol)
    load0 = _load()
    t = time.perf_counter()
    _, steps, rejected = jax.block_until_ready(forward(model, y0))
    first = time.perf_counter() - t
    wall, _ = _best(lambda: forward(model, y0), repeats)
    md = moordyn_forward(n_segments, duration, repeats) if moordyn is None else moordyn
    per_eval = rhs_cost(model, y0)
    steps = int(steps)
    evals = EVALS_PER_STEP.get(solver, 0) * steps
    return dict(
        segments=n_segments,
        duration=duration,
        solver=solver,
        rtol=rtol,
        atol=atol,
        vivjax_wall=wall,
        vivjax_per_sim_s=wall / duration,
        vivjax_steps=steps,
        vivjax_rejected=int(rejected),
        vivjax_mean_dt=duration / steps,
        vivjax_us_per_step=wall / steps * 1e6,
        vivjax_rhs_us=per_eval * 1e6,
        vivjax_rhs_share=per_eval * evals / wall,
        vivjax_first_call=first,
        vivjax_compile_estimate=first - wall,
        moordyn_dtm=md["dtm"],
        moordyn_steps=md["steps"],
        moordyn_per_sim_s=md["coupled"] / md["duration"],
        moordyn_internal_per_sim_s=md["internal"] / md["duration"],
        moordyn_us_per_step=md["coupled"] / md["steps"] * 1e6,
        ratio=(wall / duration) / (md["coupled"] / md["duration"]),
        ratio_vs_internal=(wall / duration) / (md["internal"] / md["duration"]),
        load=[load0, _load()],
        moordyn=md,
    )


def _top_tension(model, ts, ys, remat=False):
    """Top support force magnitude (N) at the saved states (traceable).

    ``remat=True`` evaluates the outputs one after another (``lax.map``), each under
    ``jax.checkpoint``: reverse mode then keeps the saved states only and recomputes the
    forces of one output at a time. The default evaluates all outputs at once (``vmap``),
    whose temporaries alone take 413 MiB at 6000 outputs of 100 segments, and reverse mode
    holds every output's residuals (docs/benchmarks.md). A ``vmap`` of ``jax.checkpoint``
    does not help: the recomputation is batched over all outputs again."""

    def one(t, r, v, w):
        return dynamic_results(model, t, r, v, w)["reaction_top"]

    args = (ts, ys.position, ys.velocity, ys.lift)
    if remat:
        res = jax.lax.map(lambda a: jax.checkpoint(one)(*a), args)
    else:
        res = jax.vmap(one)(*args)
    return jnp.sqrt(jnp.sum(res**2, axis=-1))


def accuracy(n_segments, duration, output_interval=0.1):
    """Time-integration error of each code against its own converged run: the largest
    difference of the top tension over the run divided by the tension range of the
    converged run. vivjax's reference is Dopri5 at rtol 1e-10, MoorDyn's is its RK4 at
    dtM / 8; the cross-code difference is given against the vivjax reference."""
    model, y0 = static_start(n_segments)
    out = dict(segments=n_segments, duration=duration)

    def vj(solver, **kw):
        fwd, ts = make_forward(
            duration, solver=solver, output_interval=output_interval, max_steps=2_000_000, **kw
        )
        ys, steps, _ = jax.block_until_ready(fwd(model, y0))
        return np.asarray(_top_tension(model, ts, ys)), int(steps)

    ref, ref_steps = vj("dopri5", rtol=1e-10, atol=1e-10)
    span = float(ref.max() - ref.min())
    out["reference"] = dict(solver="dopri5", rtol=1e-10, steps=ref_steps, range=span)
    for label, solver, kw in [
        ("vivjax_verlet", "verlet", {}),
        ("vivjax_imex", "imex", {}),
        ("vivjax_dopri5", "dopri5", dict(rtol=1e-6, atol=1e-8)),
    ]:
        series, steps = vj(solver, **kw)
        out[label] = dict(steps=steps, error=float(np.max(np.abs(series - ref)) / span))
    md_series = {}
    for label, sub in [("moordyn", 1), ("moordyn_reference", 8)]:
        dtm = MoorDynCase(n_segments).dtm
        k = int(np.ceil(output_interval / dtm)) * sub  # whole MoorDyn steps per output
        md = MoorDynCase(n_segments, dtm=output_interval / k, tscheme="RK4")
        _, react, _, _ = md.run(duration, output_interval)
        md.close()
        md_series[label] = (output_interval / k, np.linalg.norm(react, axis=-1))
    dtm, md = md_series["moordyn"]
    _, md_ref = md_series["moordyn_reference"]
    md_span = float(md_ref.max() - md_ref.min())
    out["moordyn"] = dict(dtm=dtm, error=float(np.max(np.abs(md - md_ref)) / md_span))
    out["moordyn_reference"] = dict(dtm=md_series["moordyn_reference"][0])
    out["cross_code"] = float(np.max(np.abs(md_ref - ref[: len(md_ref)])) / span)
    return out


def batched(
    n_segments,
    batch,
    duration,
    solver="verlet",
    rtol=1e-6,
    atol=1e-8,
    repeats=2,
    md_cases=8,
    md_per_case=None,
):
    """vmapped batch over CD in [0.8, 1.2] against MoorDyn running cases one by one.

    MoorDyn's per-case time is measured on ``md_cases`` cases (its cost per case does not
    depend on the batch size); ``md_per_case`` reuses a measured value."""
    model, y0 = static_start(n_segments)
    # the step outside the trace (the vmapped model is traced)
    dt0 = fixed_step(model, y0, solver, 0.1)[0] if solver in ("verlet", "imex") else None
    forward, _ = make_forward(duration, solver=solver, rtol=rtol, atol=atol, dt0=dt0)
    cds = jnp.linspace(0.8, 1.2, batch)

    def run_batch(model, y0, cds):
        def one(cd):
            m = eqx.tree_at(lambda m: m.hydrodynamics.drag_normal.value, model, cd)
            ys, steps, _ = forward(m, y0)
            return ys.position[-1], steps

        return jax.vmap(one)(cds)

    run_batch = eqx.filter_jit(run_batch)
    load0 = _load()
    t = time.perf_counter()
    jax.block_until_ready(run_batch(model, y0, cds))
    first = time.perf_counter() - t
    wall, (_, steps) = _best(lambda: run_batch(model, y0, cds), repeats)
    if md_per_case is None:
        # the median over cases of the best of two runs each, so that a load spike from
        # other jobs on the machine does not pass for a cost
        per_case = []
        for cd in np.linspace(0.8, 1.2, md_cases):
            best = np.inf
            for _ in range(2):
                md = MoorDynCase(n_segments, cd=float(cd), tscheme="RK4")
                best = min(best, md.time_steps(duration))
                md.close()
            per_case.append(best)
        md_per_case = float(np.median(per_case))
    return dict(
        segments=n_segments,
        batch=batch,
        duration=duration,
        solver=solver,
        vivjax_wall=wall,
        vivjax_per_case=wall / batch,
        vivjax_max_steps_in_batch=int(np.max(steps)),
        vivjax_first_call=first,
        moordyn_per_case=md_per_case,
        ratio_per_case=(wall / batch) / md_per_case,
        load=[load0, _load()],
    )


def table_model(n_segments, current_speed=1.0):
    """The benchmark riser in a uniform current with coefficient tables: CD the built-in
    DNV smooth-cylinder curve, CL the built-in lift table with the Strouhal lift model,
    CM a flat table on the same Re grid (all entries are parameters of the gradient)."""
    data = bench_data(n_segments=n_segments, current_speed=current_speed)
    data["hydrodynamics"]["lift_model"] = {"model": "strouhal"}
    cfg = parse_config(yaml.safe_dump(data), "yaml", base_dir=SEED.parent)
    model, _ = build_model(cfg)
    cd = builtin_table("drag_normal", "dnv_smooth")
    cl = builtin_table("lift", builtin_table_names("lift")[0])
    cm = CoefficientTable(("reynolds",), cd.grids, jnp.ones_like(cd.values), "benchmark", "cm_flat")
    model = eqx.tree_at(
        lambda m: (
            m.hydrodynamics.drag_normal,
            m.hydrodynamics.lift,
            m.hydrodynamics.added_mass_normal,
        ),
        model,
        (cd, cl, cm),
    )
    st = solve_statics(model, initial_positions(cfg))
    return model, initial_state(model, jnp.asarray(st.position))


def _table_values(m):
    """The gradient benchmarks' parameters: the CD, CL and CM tables' values."""
    hyd = m.hydrodynamics
    return hyd.drag_normal.values, hyd.lift.values, hyd.added_mass_normal.values


def _memory(compiled):
    m = compiled.memory_analysis()
    if m is None:
        return None
    return dict(
        temp=m.temp_size_in_bytes,
        arguments=m.argument_size_in_bytes,
        outputs=m.output_size_in_bytes,
        peak_estimate=m.temp_size_in_bytes + m.argument_size_in_bytes + m.output_size_in_bytes,
    )


def gradient(
    n_segments,
    duration,
    solver="verlet",
    repeats=2,
    fd_step=1e-5,
    fd=True,
    loop="fixed",
    checkpoint="output",
    loss_remat=False,
    paired_rounds=0,
):
    """Reverse-mode gradient of the mean top tension w.r.t. every entry of the CD, CL and CM
    tables, against the forward time and against central finite differences (two forward
    runs per entry). Memory: XLA's buffer assignment of the compiled functions
    (``memory_analysis``: temporaries + arguments + outputs).

    ``loop="fixed"`` integrates as :func:`vivjax._solvers.simulate.simulate` does (the lean loop at
    the default step rounded to the 0.1 s outputs, checkpointed per output);
    ``loop="diffrax"`` through ``diffeqsolve`` with ``RecursiveCheckpointAdjoint``, at the
    unrounded default step: with step ends on the save times its reverse gradient is wrong
    under the default checkpoints (diffrax 0.7.2, also with its own Heun;
    docs/benchmarks.md). ``checkpoint`` is the fixed-step loop's reverse-mode policy
    (``"output"``, ``"step"`` or ``"batched"``,
    :func:`vivjax._solvers.fixed_step.integrate_fixed_step`);
    ``loss_remat`` evaluates the loss's forces one output at a time under
    ``jax.checkpoint`` (:func:`_top_tension`). ``paired_rounds`` > 0 then times forward
    and gradient in alternation that many rounds more and reports each round's gradient
    over the forward just before it (``paired_ratios``) and their median
    (``paired_ratio_median``): on a shared machine whose speed drifts between minutes, the
    ratio of two best-of times taken minutes apart moves by 20-27 %."""
    model, y0 = table_model(n_segments)
    output_interval = 0.1
    n_out = int(round(duration / output_interval))
    ts = jnp.asarray(np.arange(1, n_out + 1) * output_interval)
    dt, k = fixed_step(model, y0, solver, output_interval)
    if loop == "diffrax":
        dt = float(
            stable_time_step(model)
            if solver == "verlet"
            else imex_time_step(model, y0.position, 0.0)
        )
        steps = int(np.ceil(float(ts[-1]) / dt))
        # a step cap just above what the run needs keeps the checkpoint buffer small
        cap = int(1.05 * steps) + 10
    else:
        cap = steps = n_out * k

    def loss(p, model, y0):
        m = eqx.tree_at(_table_values, model, p)
        if loop == "diffrax":
            ys = solve_dynamics(
                m,
                y0,
                0.0,
                ts[-1],
                ts,
                solver=solver,
                max_steps=cap,
                dt0=jnp.asarray(dt),
                throw=False,
            ).ys
        else:
            ys = integrate_fixed_step(m, y0, 0.0, dt, n_out, k, solver, checkpoint=checkpoint)
        return jnp.mean(_top_tension(m, ts, ys, remat=loss_remat))

    p0 = _table_values(model)
    f_loss = eqx.filter_jit(loss)
    g_loss = eqx.filter_jit(jax.value_and_grad(loss))
    t = time.perf_counter()
    jax.block_until_ready(f_loss(p0, model, y0))
    first_fwd = time.perf_counter() - t
    t = time.perf_counter()
    jax.block_until_ready(g_loss(p0, model, y0))
    first_grad = time.perf_counter() - t
    fwd_wall, _ = _best(lambda: f_loss(p0, model, y0), repeats)
    grad_wall, (val, grad) = _best(lambda: g_loss(p0, model, y0), repeats)
    paired = []
    for _ in range(paired_rounds):
        tf, _ = _best(lambda: f_loss(p0, model, y0), 1)
        tg, _ = _best(lambda: g_loss(p0, model, y0), 1)
        paired.append(dict(forward=tf, gradient=tg, ratio=tg / tf))
        fwd_wall, grad_wall = min(fwd_wall, tf), min(grad_wall, tg)
    mem_f = _memory(jax.jit(loss).lower(p0, model, y0).compile())
    mem_g = _memory(jax.jit(jax.value_and_grad(loss)).lower(p0, model, y0).compile())
    flat_g = np.concatenate([np.ravel(np.asarray(g)) for g in grad])
    n_par = flat_g.size
    out = dict(
        segments=n_segments,
        duration=duration,
        solver=solver,
        loop=loop,
        checkpoint=checkpoint,
        loss_remat=loss_remat,
        steps=int(steps),
        step=dt,
        max_steps=cap,
        parameters=n_par,
        loss=float(val),
        forward_wall=fwd_wall,
        gradient_wall=grad_wall,
        ratio=grad_wall / fwd_wall,
        forward_first_call=first_fwd,
        gradient_first_call=first_grad,
        gradient_compile_estimate=first_grad - grad_wall,
        memory_forward=mem_f,
        memory_gradient=mem_g,
        load=_load(),
    )
    if paired:
        ratios = [r["ratio"] for r in paired]
        out.update(
            paired_ratios=paired,
            paired_ratio_median=float(np.median(ratios)),
            paired_ratio_range=[float(min(ratios)), float(max(ratios))],
        )
    if fd:
        flat0 = [np.asarray(a) for a in p0]
        fd_vals = []
        t = time.perf_counter()
        for which, arr in enumerate(flat0):
            for idx in np.ndindex(arr.shape):
                h = fd_step * max(abs(float(arr[idx])), 1e-3)
                up = [a.copy() for a in flat0]
                dn = [a.copy() for a in flat0]
                up[which][idx] += h
                dn[which][idx] -= h
                fu = f_loss(tuple(jnp.asarray(a) for a in up), model, y0)
                fdn = f_loss(tuple(jnp.asarray(a) for a in dn), model, y0)
                fd_vals.append(float((fu - fdn) / (2 * h)))
        fd_wall = time.perf_counter() - t
        fd_vals = np.asarray(fd_vals)
        scale = np.max(np.abs(fd_vals))
        out.update(
            fd_wall=fd_wall,
            fd_ratio=fd_wall / fwd_wall,
            grad_max_abs_diff_over_max=float(np.max(np.abs(flat_g - fd_vals)) / scale),
            grad_nonzero=int(np.sum(np.abs(fd_vals) > 1e-9 * scale)),
        )
    return out


def step_loops(n_segments, solver="verlet", repeats=1000):
    """Jitted ``forward(p, c)``: one step chained ``repeats`` times in a ``lax.fori_loop``;
    ``products(p, c)``: the vector-Jacobian product of one step (its recomputation plus
    the backward pass, w.r.t. the carry and the CD, CL and CM tables) chained the same way
    (no dispatch, no stored residuals). Returns them with the tables' values ``p0`` and
    the carry ``c0`` (state and first-same-as-last rates) of the benchmark riser."""
    from vivjax._solvers.fixed_step import FIXED_STEP_SOLVERS, rhs_term

    model, y0 = table_model(n_segments)
    dt, _ = fixed_step(model, y0, solver, 0.1)
    term, method = rhs_term(), FIXED_STEP_SOLVERS[solver]()

    def step(p, carry, t):
        m = eqx.tree_at(_table_values, model, p)
        y1, _, _, rates1, _ = method.step(term, t, t + dt, carry[0], m, carry[1], False)
        return y1, rates1

    p0 = _table_values(model)
    c0 = (y0, method.init(term, 0.0, dt, y0, model))

    @jax.jit
    def forward(p, c):
        return jax.lax.fori_loop(0, repeats, lambda i, c: step(p, c, i * dt), c)

    @jax.jit
    def products(p, c):
        def body(i, acc):
            ct, gp = acc
            _, pull = jax.vjp(lambda p_, c_: step(p_, c_, i * dt), p, c)
            gpi, ctc = pull(ct)
            return ctc, jax.tree_util.tree_map(jnp.add, gp, gpi)

        ones = jax.tree_util.tree_map(jnp.ones_like, c)
        return jax.lax.fori_loop(
            0, repeats, body, (ones, jax.tree_util.tree_map(jnp.zeros_like, p))
        )

    return forward, products, p0, c0


def gradient_floor(n_segments, solver="verlet", repeats=1000):
    """What reverse mode through the steps costs at the least: one forward step against
    the vector-Jacobian product of one step (:func:`step_loops`). A gradient that
    recomputes the steps (any checkpointing: memory below every step's residuals) needs
    the forward run plus one such product per step, at least ``1 + vjp / forward`` times
    the forward (what the per-step checkpoint approaches); one that kept every step's
    residuals would still pay ``vjp / forward`` (its forward pass stores what the product
    recomputes)."""
    forward, products, p0, c0 = step_loops(n_segments, solver, repeats)
    jax.block_until_ready(forward(p0, c0))
    jax.block_until_ready(products(p0, c0))
    t_f, _ = _best(lambda: forward(p0, c0), 5)
    t_v, _ = _best(lambda: products(p0, c0), 5)
    return dict(
        segments=n_segments,
        solver=solver,
        forward_step=t_f / repeats,
        vjp_step=t_v / repeats,
        vjp_over_forward=t_v / t_f,
        floor_ratio=1.0 + t_v / t_f,
        load=_load(),
    )


def duration_scaling(n_segments=50, durations=(2.0, 5.0, 10.0, 20.0, 40.0), solver="verlet"):
    """Wall time per simulated second against the simulated duration."""
    model, y0 = static_start(n_segments)
    out = []
    for d in durations:
        forward, _ = make_forward(d, solver=solver)
        jax.block_until_ready(forward(model, y0))
        wall, _ = _best(lambda f=forward: f(model, y0), 2)
        out.append(dict(duration=d, per_sim_s=wall / d))
    return out


def implicit_case(n_segments, duration, solver="kvaerno5", rtol=1e-6, atol=1e-8):
    """An implicit diffrax solver (dense Newton Jacobian) on the same case."""
    model, y0 = static_start(n_segments)
    forward, _ = make_forward(duration, solver=solver, rtol=rtol, atol=atol)
    t = time.perf_counter()
    _, steps, rejected = jax.block_until_ready(forward(model, y0))
    first = time.perf_counter() - t
    wall, _ = _best(lambda: forward(model, y0), 1)
    return dict(
        segments=n_segments,
        duration=duration,
        solver=solver,
        rtol=rtol,
        steps=int(steps),
        rejected=int(rejected),
        per_sim_s=wall / duration,
        first_call=first,
        load=_load(),
    )


if __name__ == "__main__":
    import json
    import sys

    which = sys.argv[1] if len(sys.argv) > 1 else "single"
    if which == "single":
        print(json.dumps(single_case(50, 10.0), indent=1))
    elif which == "batch":
        print(json.dumps(batched(50, 8, 2.0), indent=1))
    elif which == "grad":
        print(json.dumps(gradient(50, 5.0), indent=1))
    elif which == "accuracy":
        print(json.dumps(accuracy(50, 10.0), indent=1))
