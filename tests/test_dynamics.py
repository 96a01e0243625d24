"""Dynamics: rest state, energy conservation, gradients against finite differences,
jit and vmap against separate runs."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.dynamics import mechanical_energy, node_forces
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax._solvers.statics import solve_statics
from vivjax.post._quantities import dynamic_results

from cases import forced_riser, pendulum_beam
from support import model_from, straight

ENERGY_TOL = 1e-6
GRAD_TOL = 1e-5


def weightless_riser(segments=8):
    """A straight vertical riser in still water, stress-free, with gravity off."""
    return f"""
[environment]
water_depth = 100.0
gravity = 0.0
[riser]
length = 40.0
segments = {segments}
outer_diameter = 0.3
inner_diameter = 0.2
[riser.bottom]
position = [0.0, 0.0, -50.0]
[riser.top]
position = [0.0, 0.0, -10.0]
[hydrodynamics]
drag_normal = 1.2
drag_tangential = 0.01
added_mass_normal = 1.0
"""


@pytest.mark.slow
def test_weightless_riser_stays_at_rest():
    text = weightless_riser()
    _, model, _ = model_from(text)
    r = straight(text)
    y0 = initial_state(model, r)
    ls = y0.lift
    f, mass, _ = node_forces(model, 0.0, r, jnp.zeros_like(r), ls)
    assert jnp.all(f == 0)
    assert jnp.all(jnp.isfinite(mass.dense()))

    def loss(m, rr):
        ff, _, _ = node_forces(m, 0.0, rr, jnp.zeros_like(rr), ls)
        return jnp.sum(ff**2) + jnp.sum(
            dynamic_results(m, 0.0, rr, jnp.zeros_like(rr), ls)["bending_moment"]
        )

    g_model, g_r = eqx.filter_jit(eqx.filter_grad(lambda mr: loss(*mr)))((model, r))
    leaves = [x for x in jax.tree_util.tree_leaves(g_model) if eqx.is_inexact_array(x)]
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in leaves)
    assert bool(jnp.all(jnp.isfinite(g_r)))
    sol = solve_dynamics(model, y0, 0.0, 2.0, jnp.linspace(0.5, 2.0, 4))
    assert float(jnp.max(jnp.abs(sol.ys.position - r))) == 0.0
    assert float(jnp.max(jnp.abs(sol.ys.velocity))) == 0.0


@pytest.mark.slow
def test_energy_conserved_over_100_periods():
    text = pendulum_beam(segments=6)
    _, model, _ = model_from(text)
    r_static = jnp.asarray(solve_statics(model, straight(text)).position)
    s = np.asarray(model.arc_length) / float(model.arc_length[-1])
    # free vibration from a displaced first-mode shape, in both lateral planes
    disp = np.zeros_like(np.asarray(r_static))
    disp[:, 1] = 0.1 * np.sin(np.pi * s)
    disp[:, 2] = 0.05 * np.sin(2 * np.pi * s)
    r0 = r_static + jnp.asarray(disp)
    y0 = initial_state(model, r0)
    period = 1 / 0.77
    ts = jnp.linspace(0.0, 100 * period, 201)
    sol = eqx.filter_jit(solve_dynamics)(
        model, y0, 0.0, ts[-1], ts, rtol=1e-11, atol=1e-13, max_steps=2_000_000
    )
    energy = jax.vmap(lambda r, v: mechanical_energy(model, r, v))(sol.ys.position, sol.ys.velocity)
    e_static = mechanical_energy(model, r_static, jnp.zeros_like(r_static))
    vibration = energy[0] - e_static  # the energy that moves; stricter than the total
    drift = float(jnp.max(jnp.abs(energy - energy[0])) / vibration)
    print(f"energy drift over 100 periods: {drift:.2e} of the vibration energy")
    assert vibration > 0
    assert drift < ENERGY_TOL


@pytest.fixture(scope="module")
def forced():
    text = forced_riser()
    _, model, _ = model_from(text)
    r = jnp.asarray(solve_statics(model, straight(text)).position)
    return model, initial_state(model, r)


def mean_top_tension(params, model, y0):
    cd, cm, ei_scale = params
    model = eqx.tree_at(
        lambda m: (
            m.hydrodynamics.drag_normal.value,
            m.hydrodynamics.added_mass_normal.value,
            m.section.bending_stiffness,
        ),
        model,
        (cd, cm, model.section.bending_stiffness * ei_scale),
    )
    ts = jnp.linspace(0.1, 3.0, 30)
    sol = solve_dynamics(model, y0, 0.0, 3.0, ts, rtol=1e-11, atol=1e-11, max_steps=200_000)
    res = jax.vmap(dynamic_results, in_axes=(None, 0, 0, 0, 0))(
        model, ts, sol.ys.position, sol.ys.velocity, sol.ys.lift
    )
    return jnp.mean(jnp.linalg.norm(res["reaction_top"], axis=-1))


@pytest.mark.slow
def test_gradient_matches_finite_differences(forced):
    model, y0 = forced
    p = jnp.asarray([1.1, 0.9, 1.0])
    f = eqx.filter_jit(mean_top_tension)
    grad = eqx.filter_jit(jax.grad(mean_top_tension))(p, model, y0)
    for i in range(3):
        h = 1e-4 * float(p[i])
        e = jnp.zeros(3).at[i].set(h)
        fd = (f(p + e, model, y0) - f(p - e, model, y0)) / (2 * h)
        assert float(grad[i]) == pytest.approx(float(fd), rel=GRAD_TOL), i
    assert float(jnp.min(jnp.abs(grad))) > 0


@pytest.mark.slow
def test_vmap_over_currents_matches_separate_runs(forced):
    model, y0 = forced
    speeds = jnp.asarray([0.3, 0.8, 1.4])

    def run(speed):
        m = eqx.tree_at(lambda m: m.environment.current.speeds, model, jnp.full((1,), speed))
        ts = jnp.linspace(0.5, 2.0, 4)
        return solve_dynamics(m, y0, 0.0, 2.0, ts, rtol=1e-8, atol=1e-9, throw=False).ys.position

    batched = eqx.filter_jit(jax.vmap(run))(speeds)
    single = eqx.filter_jit(run)
    for i, u in enumerate(speeds):
        np.testing.assert_allclose(batched[i], single(u), rtol=0, atol=1e-7)
    # the current does something
    assert float(jnp.max(jnp.abs(batched[0] - batched[2]))) > 1e-2
