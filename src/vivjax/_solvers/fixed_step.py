"""A lean constant-step loop for the constant-step solvers (``verlet``, ``imex``).

``diffrax.diffeqsolve`` drives any solver through one general loop: a step-size
controller, interpolation to the save times, event and termination checks, and, for
reverse mode, ``RecursiveCheckpointAdjoint``'s checkpointed while loop. With a constant
step whose ends fall on the output times none of that is needed, so
:func:`integrate_fixed_step` calls the same diffrax solvers' ``init`` and ``step``
(:class:`vivjax._solvers.verlet.VelocityVerlet`, :class:`vivjax._solvers.imex.IMEXNewmark`)
from two nested ``lax.scan`` loops: the outer one over the outputs, the inner one over the
``steps_per_output`` steps between two outputs. Step i runs from t0 + i dt to
t0 + (i + 1) dt (times from the integer step index, not accumulated).

Reverse mode, ``checkpoint="output"`` (the default): the inner loop sits under
``jax.checkpoint``, so the backward pass stores the state (and the solver's
first-same-as-last rates) at every output and recomputes one output interval at a time,
holding that interval's step residuals only. Memory is
O(outputs x state + steps_per_output x residuals), whatever the duration; the cost is one
extra forward pass. ``checkpoint="step"`` puts each step under ``jax.checkpoint``
instead: the forward pass stores the solver's carry at every step (state and rates, 8.4 kB
per step at 100 segments with one lift state per segment) and the backward pass
recomputes one step at a time, with no stacked per-step residuals, at memory
O(steps x state); which of the two is faster depends on the run's length (the figures are
in docs/benchmarks.md). Both give the same gradient (the same arithmetic). The loop is free
of the checkpoint problem of diffrax 0.7.2 with step ends on the save times
(docs/theory.md).

``checkpoint="batched"`` replaces JAX's reverse pass through the loop by one written here
(:func:`_integrate_batched`, an ``equinox.filter_custom_vjp``). The forward pass stores the
carry at every step, as ``"step"`` does. The backward pass takes the steps in blocks of
``BLOCK_STEPS``: it linearises all steps of a block at once (``jax.vmap`` of ``jax.vjp``
over their stored carries; every step's linearisation point is known after the forward
pass, only the cotangent is sequential), then applies the block's transposed steps one
after another. The linearisation, most of a step's reverse-mode cost when the steps are
differentiated one at a time, thus runs on arrays a block wide in one set of kernels
instead of one step's small arrays per kernel; what remains is the sequential transposes.
It gives the same gradient to rounding; its gradient times against ``"output"`` and
``"step"`` are in docs/benchmarks.md. Reverse mode
only: forward mode (``jax.jvp``, ``jax.jacfwd``) through it is not defined; use
``"output"`` or ``"step"``.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from vivjax._model import Model
from vivjax._physics.dynamics import State, rhs
from vivjax._solvers.imex import IMEXNewmark
from vivjax._solvers.verlet import VelocityVerlet

FIXED_STEP_SOLVERS = {"verlet": VelocityVerlet, "imex": IMEXNewmark}
#: What reverse mode stores: the carry at every output, or at every step; "batched" stores
#: every step's carry and runs the reverse pass written here (module docstring).
CHECKPOINT_POLICIES = ("output", "step", "batched")
#: Steps linearised together in the backward pass of ``checkpoint="batched"``.
BLOCK_STEPS = 8


def rhs_term() -> diffrax.ODETerm:
    """The right-hand side as a diffrax term, behind optimization barriers: it runs as one
    block, not fused into (and duplicated across) the solver's update kernels (measured
    4-5x on the seed riser's right-hand side, experiments/bench/profile_rhs.py). On
    jaxlib 0.10's CPU backend the optimised HLO holds no barrier any more (they are
    expanded before fusion; docs/benchmarks.md), so re-measure before relying on it."""
    barrier = jax.lax.optimization_barrier
    return diffrax.ODETerm(lambda t, y, m: barrier(rhs(t, barrier(y), m)))


def integrate_fixed_step(
    model: Model,
    y0: State,
    t0,
    dt,
    n_outputs: int,
    steps_per_output: int,
    solver: str = "verlet",
    checkpoint: str = "output",
) -> State:
    """States at t0 + j * steps_per_output * dt, j = 1 .. n_outputs (leading axis), from
    ``y0`` at ``t0`` with ``solver`` ("verlet" or "imex") at the constant step ``dt``.

    Pure, jittable, vmappable and differentiable in every array of ``model``, ``y0``,
    ``t0`` and ``dt``; ``n_outputs`` and ``steps_per_output`` are static. Like the diffrax
    path it leaves the prescribed entries of the state at their initial values (they are
    imposed from the end motion wherever the state is used). ``checkpoint`` ("output",
    "step" or "batched", static) chooses what reverse mode stores and how it runs (module
    docstring); the values do not depend on it, and forward mode works with "output" and
    "step"."""
    if solver not in FIXED_STEP_SOLVERS:
        raise ValueError(
            f"solver = {solver!r}: the fixed-step loop takes {', '.join(FIXED_STEP_SOLVERS)}"
        )
    if int(n_outputs) < 1 or int(steps_per_output) < 1:
        raise ValueError(
            f"n_outputs = {n_outputs} and steps_per_output = {steps_per_output} must be at least 1"
        )
    if checkpoint not in CHECKPOINT_POLICIES:
        raise ValueError(
            f"checkpoint = {checkpoint!r}: the fixed-step loop takes "
            f"{', '.join(repr(c) for c in CHECKPOINT_POLICIES[:-1])} or "
            f"{CHECKPOINT_POLICIES[-1]!r}"
        )
    t0 = jnp.asarray(t0, dtype=float)
    dt = jnp.asarray(dt, dtype=float)
    if checkpoint == "batched":
        return _integrate_batched(
            (model, y0, t0, dt), int(n_outputs), int(steps_per_output), solver
        )
    return _run((model, y0, t0, dt), int(n_outputs), int(steps_per_output), solver, checkpoint)[0]


def _step(method, term, model, t0, dt, carry, i):
    """Step ``i`` (a float index) of the loop: the carry (state, solver rates) at
    t0 + i dt to that at t0 + (i + 1) dt."""
    y, rates = carry
    y1, _, _, rates1, _ = method.step(
        term, t0 + i * dt, t0 + (i + 1.0) * dt, y, model, rates, False
    )
    return y1, rates1


def _run(args, n_outputs, steps_per_output, solver, policy):
    """The loop: the output states, and the carry before every step stacked
    (n_outputs * steps_per_output, ...) when ``policy`` is "keep" (the forward pass of
    ``checkpoint="batched"``; None otherwise). "output" and "step" put the output interval
    or the step under ``jax.checkpoint``; "plain" neither."""
    model, y0, t0, dt = args
    term, method = rhs_term(), FIXED_STEP_SOLVERS[solver]()
    keep = policy == "keep"

    def one_step(carry, i):
        return _step(method, term, model, t0, dt, carry, i), carry if keep else None

    step = jax.checkpoint(one_step) if policy == "step" else one_step

    def one_output(carry, j):
        steps = j * steps_per_output + jnp.arange(steps_per_output, dtype=t0.dtype)
        carry, before = jax.lax.scan(step, carry, steps)
        return carry, (carry[0], before)

    if policy == "output":
        one_output = jax.checkpoint(one_output)
    carry = (y0, method.init(term, t0, t0 + dt, y0, model))
    _, (ys, before) = jax.lax.scan(one_output, carry, jnp.arange(n_outputs, dtype=t0.dtype))
    n_steps = n_outputs * steps_per_output
    return ys, jax.tree_util.tree_map(lambda x: x.reshape((n_steps,) + x.shape[2:]), before)


@eqx.filter_custom_vjp
def _integrate_batched(args, n_outputs, steps_per_output, solver):
    """``integrate_fixed_step`` with ``args = (model, y0, t0, dt)`` and the reverse pass
    of ``checkpoint="batched"`` (module docstring)."""
    return _run(args, n_outputs, steps_per_output, solver, "plain")[0]


@_integrate_batched.def_fwd
def _integrate_batched_fwd(perturbed, args, n_outputs, steps_per_output, solver):
    return _run(args, n_outputs, steps_per_output, solver, "keep")


@_integrate_batched.def_bwd
def _integrate_batched_bwd(before, g_ys, perturbed, args, n_outputs, steps_per_output, solver):
    """Cotangents of (model, y0, t0, dt) from those of the outputs ``g_ys``.

    With c_s the carry before step s (stored), c_{s+1} = step(c_s, s), and output j the
    state of c_{(j + 1) k}: the cotangent lambda of the carry runs backwards,
    lambda_s = (d step_s / d c)^T (lambda_{s+1} + output cotangent ending at s + 1), and
    each step adds (d step_s / d theta)^T lambda_{s+1} to the parameters' cotangent. The
    step Jacobians are taken at the stored carries, ``BLOCK_STEPS`` steps per
    ``jax.vmap``; the remainder of the steps (fewer than a block) forms one shorter
    block."""
    model, y0, t0, dt = args
    term, method = rhs_term(), FIXED_STEP_SOLVERS[solver]()
    k = steps_per_output
    n_steps = n_outputs * k
    # theta: the perturbed leaves of model, t0, dt; everything else enters as a constant
    theta, fixed = eqx.partition((model, t0, dt), (perturbed[0], perturbed[2], perturbed[3]))

    def output_cotangent(g, y):
        if y is None:  # a part of the state the model does not have (no soil seabed)
            return None
        return jnp.zeros((n_outputs,) + y.shape[1:], y.dtype) if g is None else g

    g_ys = jax.tree_util.tree_map(output_cotangent, g_ys, before[0], is_leaf=lambda x: x is None)

    def step_of(th, carry, i):
        m, ta, h = eqx.combine(th, fixed)
        return _step(method, term, m, ta, h, carry, i)

    def reverse_block(acc, block):
        """Linearise the steps of one block together, then transpose them in reverse."""
        carries, index = block
        pulls = jax.vmap(lambda c, i: jax.vjp(lambda th, c_: step_of(th, c_, i), theta, c)[1])(
            carries, index
        )

        def transposed_step(acc, pull_and_index):
            lam, g_theta = acc
            pull, i = pull_and_index
            # step i ends output j = (i + 1) / k - 1 when (i + 1) is a multiple of k
            j = jnp.floor((i + 1.0) / k).astype(int) - 1
            ends = jnp.mod(i + 1.0, k) == 0
            g_y = jax.tree_util.tree_map(lambda g: jnp.where(ends, g[jnp.maximum(j, 0)], 0.0), g_ys)
            lam = (jax.tree_util.tree_map(jnp.add, lam[0], g_y), lam[1])
            g_th, lam = pull(lam)
            return (lam, jax.tree_util.tree_map(jnp.add, g_theta, g_th)), None

        acc, _ = jax.lax.scan(transposed_step, acc, (pulls, index), reverse=True)
        return acc, None

    index = jnp.arange(n_steps, dtype=t0.dtype)
    zeros = jax.tree_util.tree_map(jnp.zeros_like, jax.tree_util.tree_map(lambda x: x[0], before))
    acc = (zeros, jax.tree_util.tree_map(jnp.zeros_like, theta))
    n_full = n_steps // BLOCK_STEPS
    split = n_full * BLOCK_STEPS
    if split < n_steps:  # the last, shorter block first
        tail = jax.tree_util.tree_map(lambda x: x[split:], (before, index))
        acc, _ = reverse_block(acc, tail)
    if n_full:
        blocks = jax.tree_util.tree_map(
            lambda x: x[:split].reshape((n_full, BLOCK_STEPS) + x.shape[1:]), (before, index)
        )
        acc, _ = jax.lax.scan(reverse_block, acc, blocks, reverse=True)
    lam, g_theta = acc
    # the first carry: y0 itself and the solver's initial rates of y0
    pert_y0 = perturbed[1]
    y0_diff, y0_fixed = eqx.partition(y0, pert_y0)

    def initial_rates(th, y_diff):
        m, ta, h = eqx.combine(th, fixed)
        return method.init(term, ta, ta + h, eqx.combine(y_diff, y0_fixed), m)

    g_th0, g_y0 = jax.vjp(initial_rates, theta, y0_diff)[1](lam[1])
    g_theta = jax.tree_util.tree_map(jnp.add, g_theta, g_th0)
    lam_y, _ = eqx.partition(lam[0], pert_y0)
    g_y0 = jax.tree_util.tree_map(jnp.add, g_y0, lam_y)
    g_model, g_t0, g_dt = g_theta
    return g_model, g_y0, g_t0, g_dt
