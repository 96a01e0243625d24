"""A lean constant-step loop for the constant-step solvers (``verlet``, ``imex``).

``diffrax.diffeqsolve`` drives any solver through one general loop: a step-size
controller, interpolation to the save times, event and termination checks, and, for
reverse mode, ``RecursiveCheckpointAdjoint``'s checkpointed while loop. With a constant
step whose ends fall on the output times none of that is needed, so
:func:`integrate_fixed_step` calls the same diffrax solvers' ``init`` and ``step``
(:class:`vivjax.verlet.VelocityVerlet`, :class:`vivjax.imex.IMEXNewmark`) from two nested
``lax.scan`` loops: the outer one over the outputs, the inner one over the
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
recomputes one step at a time, with no stacked per-step residuals: measured 0.76-0.85 of
the default's gradient time on the benchmark riser at 50 segments over 5 s, 0.9-1.0 on
600 s at 100 segments, at memory O(steps x state) (docs/benchmarks.md). Both give the
same gradient (the same arithmetic). Measured on the benchmark riser: the gradient costs
fewer multiples of the forward time than through diffrax's loop, and the loop is free of
the checkpoint problem of diffrax 0.7.2 with step ends on the save times
(docs/theory.md).
"""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp

from .dynamics import State, rhs
from .imex import IMEXNewmark
from .model import Model
from .verlet import VelocityVerlet

FIXED_STEP_SOLVERS = {"verlet": VelocityVerlet, "imex": IMEXNewmark}
#: What reverse mode stores: the carry at every output, or at every step.
CHECKPOINT_POLICIES = ("output", "step")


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
    imposed from the end motion wherever the state is used). ``checkpoint`` ("output" or
    "step", static) chooses what reverse mode stores (module docstring); forward mode and
    the values do not depend on it."""
    if solver not in FIXED_STEP_SOLVERS:
        raise ValueError(f"solver = {solver!r}: the fixed-step loop takes "
                         f"{', '.join(FIXED_STEP_SOLVERS)}")
    if int(n_outputs) < 1 or int(steps_per_output) < 1:
        raise ValueError(f"n_outputs = {n_outputs} and steps_per_output = "
                         f"{steps_per_output} must be at least 1")
    if checkpoint not in CHECKPOINT_POLICIES:
        raise ValueError(f"checkpoint = {checkpoint!r}: the fixed-step loop takes "
                         f"{' or '.join(repr(c) for c in CHECKPOINT_POLICIES)}")
    term, method = rhs_term(), FIXED_STEP_SOLVERS[solver]()
    t0 = jnp.asarray(t0, dtype=float)
    dt = jnp.asarray(dt, dtype=float)
    rates0 = method.init(term, t0, t0 + dt, y0, model)

    def one_step(carry, i):
        y, rates = carry
        ta = t0 + i * dt
        y1, _, _, rates1, _ = method.step(term, ta, t0 + (i + 1.0) * dt, y, model, rates,
                                          False)
        return (y1, rates1), None

    step = jax.checkpoint(one_step) if checkpoint == "step" else one_step

    def one_output(carry, j):
        first = j * steps_per_output
        steps = first + jnp.arange(steps_per_output, dtype=t0.dtype)
        carry, _ = jax.lax.scan(step, carry, steps)
        return carry, carry[0]

    if checkpoint == "output":
        one_output = jax.checkpoint(one_output)

    _, ys = jax.lax.scan(one_output, (y0, rates0),
                         jnp.arange(n_outputs, dtype=t0.dtype))
    return ys
