"""The lean constant-step loop (vivjax._solvers.fixed_step): the same trajectory as the solvers
driven by diffrax's loop, reverse-mode gradients with the step ends on the outputs
against central finite differences, and a vmapped batch against single runs."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.coefficients import CoefficientTable
from vivjax._solvers.fixed_step import BLOCK_STEPS, integrate_fixed_step
from vivjax._solvers.imex import default_time_step
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax._solvers.statics import solve_statics
from vivjax._solvers.verlet import stable_time_step

from cases import WAKE, forced_riser
from support import (
    assert_gradient_matches_central_differences,
    mean_top_tension,
    model_from,
    straight,
)

OUTPUT = 0.1  # s
N_OUT = 20


def _riser(text):
    _, model, _ = model_from(text)
    r = jnp.asarray(solve_statics(model, straight(text)).position)
    return model, initial_state(model, r)


@pytest.fixture(scope="module")
def riser():
    """With a wake-oscillator state (Verlet)."""
    return _riser(forced_riser() + WAKE)


@pytest.fixture(scope="module")
def riser_no_wake():
    """Without it (these tests compare loops, not lift models; IMEX's 50 ms default step
    does not resolve the wake's phase, docs/theory.md)."""
    return _riser(forced_riser())


def _steps(model, y0, solver):
    dt = float(
        stable_time_step(model) if solver == "verlet" else default_time_step(model, y0.position)
    )
    k = int(np.ceil(OUTPUT / dt))
    return OUTPUT / k, k


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["verlet", "imex"])
def test_same_trajectory_as_the_diffrax_loop(riser, riser_no_wake, solver):
    model, y0 = riser if solver == "verlet" else riser_no_wake
    dt, k = _steps(model, y0, solver)
    ys = eqx.filter_jit(integrate_fixed_step)(model, y0, 0.0, dt, N_OUT, k, solver)
    ts = OUTPUT * jnp.arange(1.0, N_OUT + 1.0)
    ref = solve_dynamics(
        model, y0, 0.0, ts[-1], ts, solver=solver, dt0=dt, max_steps=10 * N_OUT * k
    ).ys
    scale = float(jnp.max(jnp.abs(ref.position - y0.position)))
    diff = float(jnp.max(jnp.abs(ys.position - ref.position)))
    lift = float(jnp.max(jnp.abs(ys.lift - ref.lift), initial=0.0))
    print(
        f"{solver}: {k} steps per output, largest motion {scale:.3g} m, "
        f"difference {diff:.2e} m, lift-state difference {lift:.2e}"
    )
    assert scale > 0.1  # the riser moves
    # the same arithmetic, up to the rounding of the step times
    assert diff < 1e-9 * scale
    if solver == "verlet":
        assert float(jnp.max(jnp.abs(ref.lift))) > 1e-2  # the wake state moves
    assert lift < 1e-9 * max(float(jnp.max(jnp.abs(ref.lift), initial=0.0)), 1.0)


# CD as a table on Re (PCHIP, what calibration fits) and a constant CM
CD_RE = jnp.asarray([5.0e4, 1.5e5, 3.0e5, 6.0e5, 1.2e6])
P0 = jnp.asarray([1.2, 1.1, 0.9, 0.6, 0.7, 0.9])  # the CD table's values, CM


def with_cd_table_cm(model, p):
    table = CoefficientTable(("reynolds",), (CD_RE,), p[:-1], "test", "drag_normal")
    return eqx.tree_at(
        lambda m: (m.hydrodynamics.drag_normal, m.hydrodynamics.added_mass_normal.value),
        model,
        (table, p[-1]),
    )


@pytest.fixture(scope="module")
def tension_loss(riser):
    """Mean top tension over the outputs against P0, for a checkpoint policy."""
    model, y0 = riser
    dt, k = _steps(model, y0, "verlet")
    ts = OUTPUT * jnp.arange(1.0, N_OUT + 1.0)

    def loss(p, checkpoint="output"):
        m = with_cd_table_cm(model, p)
        ys = integrate_fixed_step(m, y0, 0.0, dt, N_OUT, k, "verlet", checkpoint=checkpoint)
        return mean_top_tension(m, ts, ys)

    return loss


@pytest.fixture(scope="module")
def reverse_gradient(tension_loss):
    return np.asarray(jax.jit(jax.grad(tension_loss))(P0))


def test_gradient_with_steps_on_the_outputs_matches_finite_differences(
    tension_loss, reverse_gradient
):
    """Step ends on every output time: the configuration in which diffrax 0.7.2's
    checkpointed reverse pass went wrong on the benchmark riser (docs/theory.md). The
    reverse gradient w.r.t. every entry of the CD table and CM matches central
    differences.

    Richardson-extrapolated differences at a relative step of 1e-3: the smallest entry
    (CD at the lowest Re, 40 N per unit CD against 3700 for the largest) sits on this
    loss's rounding floor at 1e-4 (5e-6 off the reverse value), and single differences at
    1e-2 and 1e-3 are 1e-3 and 1.1e-5 off, the O(h^2) truncation."""
    assert_gradient_matches_central_differences(
        tension_loss, P0, step=1e-3, reverse=reverse_gradient, extrapolate=True
    )


@pytest.mark.slow
@pytest.mark.parametrize("checkpoint", ["step", "batched"])
def test_other_checkpoint_policies_give_the_same_gradient(
    tension_loss, reverse_gradient, checkpoint
):
    """checkpoint="step" stores other residuals but runs the same arithmetic;
    "batched" runs the reverse pass written in vivjax._solvers.fixed_step (steps linearised in
    vmapped blocks; this riser carries the wake oscillator's stiff part in the solver
    state). Both: the same reverse gradient as the default to rounding, and the same
    loss."""
    value, grad = jax.jit(jax.value_and_grad(lambda p: tension_loss(p, checkpoint=checkpoint)))(P0)
    rel = np.max(np.abs(np.asarray(grad) - reverse_gradient) / np.abs(reverse_gradient))
    print(f"{checkpoint} vs per-output checkpoint: largest relative difference {rel:.1e}")
    assert float(value) == pytest.approx(float(tension_loss(P0)), rel=1e-13)
    np.testing.assert_allclose(np.asarray(grad), reverse_gradient, rtol=1e-11, atol=0)
    assert np.all(np.abs(reverse_gradient) > 0)  # every parameter matters


@pytest.mark.slow  # two more compiles (about 90 s on 2 cores): the slow tier
def test_batched_reverse_pass_in_every_argument(riser_no_wake):
    """The batched reverse pass w.r.t. every floating-point array of the model, the initial
    state, t0 and dt at once (IMEX, 5 outputs of 2 steps: one block of
    ``BLOCK_STEPS`` = 8 and a shorter last block): the reverse directional derivative
    g . v along a random relative direction v against Richardson-extrapolated central
    differences of the loss along v."""
    model, y0 = riser_no_wake
    dt, k = _steps(model, y0, "imex")
    assert k == 2 and (5 * k) % BLOCK_STEPS
    args = (model, y0, jnp.asarray(0.3), jnp.asarray(dt))

    def loss(a):
        m, y, t0, h = a
        ys = integrate_fixed_step(m, y, t0, h, 5, k, "imex", checkpoint="batched")
        return (
            jnp.sum(ys.position[:, :, 0] ** 2)
            + jnp.sum(ys.velocity**2)
            + jnp.mean(ys.position[:, :, 2])
        )

    diff, static = eqx.partition(args, eqx.is_inexact_array)
    leaves, tree = jax.tree_util.tree_flatten(diff)
    keys = jax.random.split(jax.random.PRNGKey(7), len(leaves))
    direction = jax.tree_util.tree_unflatten(
        tree,
        [
            x * jax.random.uniform(kk, x.shape, minval=-1.0, maxval=1.0)
            for x, kk in zip(leaves, keys, strict=True)
        ],
    )
    grad = eqx.filter_jit(eqx.filter_grad(loss))(args)
    reverse = sum(
        float(jnp.vdot(g, v))
        for g, v in zip(
            jax.tree_util.tree_leaves(grad), jax.tree_util.tree_leaves(direction), strict=True
        )
    )
    f = eqx.filter_jit(
        lambda e: loss(
            eqx.combine(jax.tree_util.tree_map(lambda x, v: x + e * v, diff, direction), static)
        )
    )
    h = 1e-5

    def central(h):
        return (float(f(jnp.asarray(h))) - float(f(jnp.asarray(-h)))) / (2 * h)

    fd = (4.0 * central(h) - central(2 * h)) / 3.0
    print(f"{len(leaves)} arrays: reverse {reverse:.10g}, central differences {fd:.10g}")
    assert abs(reverse) > 0
    assert reverse == pytest.approx(fd, rel=1e-7)


@pytest.mark.slow
def test_vmapped_batch_equals_single_runs(riser_no_wake):
    model, y0 = riser_no_wake
    dt, k = _steps(model, y0, "imex")
    cds = jnp.asarray([0.8, 1.3])

    def final(cd):
        m = eqx.tree_at(lambda m: m.hydrodynamics.drag_normal.value, model, cd)
        return integrate_fixed_step(m, y0, 0.0, dt, 5, k, "imex").position[-1]

    batch = eqx.filter_jit(jax.vmap(final))(cds)
    single = [eqx.filter_jit(final)(cd) for cd in cds]
    for b, s in zip(batch, single, strict=True):
        np.testing.assert_allclose(np.asarray(b), np.asarray(s), rtol=0, atol=1e-10)
    # the drag coefficient changes the answer: the batch is not one case repeated
    assert float(jnp.max(jnp.abs(batch[0] - batch[1]))) > 1e-4


def test_bad_arguments_name_the_problem(riser):
    model, y0 = riser
    with pytest.raises(ValueError, match="solver = 'dopri5'"):
        integrate_fixed_step(model, y0, 0.0, 0.01, 2, 2, "dopri5")
    with pytest.raises(ValueError, match="steps_per_output = 0"):
        integrate_fixed_step(model, y0, 0.0, 0.01, 2, 0, "verlet")
    with pytest.raises(ValueError, match="checkpoint = 'steps'.*'output', 'step' or 'batched'"):
        integrate_fixed_step(model, y0, 0.0, 0.01, 2, 2, "verlet", checkpoint="steps")
