"""Velocity Verlet: the stability bound against the true highest frequency, bounded energy
error (symplectic), second-order convergence with drag and a lift-model state, and
gradients against finite differences."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.dynamics import mechanical_energy
from vivjax._physics.structure import strain_energy
from vivjax._solvers.simulate import initial_state, simulate, solve_dynamics
from vivjax._solvers.statics import solve_statics
from vivjax._solvers.verlet import (
    damping_rate_bound,
    highest_frequency_bound,
    stable_step_limit,
    stable_time_step,
)

from cases import WAKE, forced_riser, pendulum_beam
from support import (
    assert_gradient_matches_central_differences,
    mean_top_tension,
    model_from,
    straight,
    with_cd_cm,
)


@eqx.filter_jit
def _verlet(model, y0, dt, t1, ts):
    """One compiled Verlet run for every step size (dt is traced)."""
    sol = solve_dynamics(model, y0, 0.0, t1, ts, solver="verlet", dt0=dt, max_steps=100_000)
    return sol.ys, sol.stats["num_steps"]


def _statics(text):
    _, model, _ = model_from(text)
    return model, jnp.asarray(solve_statics(model, straight(text)).position)


def _true_highest_frequency(model, r):
    """sqrt of the largest eigenvalue of M^-1 K on the free DOFs (no fluid)."""
    free = np.flatnonzero(~np.asarray(model.boundary.fixed).ravel())
    stiffness = jax.hessian(lambda x: strain_energy(model, x.reshape(r.shape)))(r.ravel())
    k = np.asarray(stiffness)[np.ix_(free, free)]
    sec = model.section
    seg = np.asarray(sec.mass_per_length * sec.length)
    node_mass = 0.5 * (np.r_[seg, 0.0] + np.r_[0.0, seg])
    m = np.repeat(node_mass, 3)[free]
    eig = np.linalg.eigvalsh(k / np.sqrt(np.outer(m, m)))
    return float(np.sqrt(eig.max()))


@pytest.mark.slow
def test_stability_bound_is_an_upper_bound_and_tight():
    model, r = _statics(pendulum_beam(segments=8, ea=1.0e5))
    # no seabed within reach (it is 5 km down): the bound counts its stiffness anyway
    model = eqx.tree_at(lambda m: m.environment.seabed.stiffness, model, jnp.zeros(()))
    true = _true_highest_frequency(model, r)
    bound = float(highest_frequency_bound(model))
    print(f"highest frequency {true:.4g} rad/s, bound {bound:.4g} rad/s")
    assert bound >= true
    assert bound <= 1.1 * true  # a loose bound would waste steps
    # the discrete scheme: stable just below 2 / omega_max, unstable just above it
    y0 = initial_state(model, r.at[1:-1, 1].add(1e-3))
    ts = jnp.linspace(0.5, 20.0, 40)
    below, _ = _verlet(model, y0, 0.98 * 2.0 / true, 20.0, ts)
    above, _ = _verlet(model, y0, 1.05 * 2.0 / true, 20.0, ts)
    assert float(jnp.max(jnp.abs(below.position - r))) < 1e-2
    assert not float(jnp.max(jnp.abs(above.position - r))) < 1e-2


def _damped_oscillators(k, c, mass):
    """One segment whose two free nodes each sit on a spring k and a damper c (per node,
    along z), with nothing else acting on z: two equal oscillators of mass ``mass``."""
    return f"""
[environment]
water_depth = 100.0
gravity = 0.0
[environment.current]
profile = "uniform"
surface_speed = 0.0
[environment.seabed]
stiffness = 0.0
damping = 0.0
[riser]
length = 1.0
segments = 1
outer_diameter = 0.1
mass_per_length = {2.0 * mass!r}
axial_stiffness = 1.0e-9
bending_stiffness = 1.0e-9
[riser.bottom]
position = [0.0, 0.0, -10.0]
condition = "free"
[riser.top]
position = [0.0, 1.0, -10.0]
condition = "free"
[[riser.supports]]
node = "bottom"
stiffness = [0.0, 0.0, {k!r}]
damping = [0.0, 0.0, {c!r}]
[[riser.supports]]
node = "top"
stiffness = [0.0, 0.0, {k!r}]
damping = [0.0, 0.0, {c!r}]
[hydrodynamics]
drag_normal = 0.0
drag_tangential = 0.0
added_mass_normal = 0.0
"""


@pytest.mark.slow
@pytest.mark.parametrize("zeta", [0.0, 0.15, 0.5, 1.0])
def test_damped_stability_limit_of_the_scheme(zeta):
    """x'' + gamma x' + omega^2 x = 0 with the predicted velocity: stable just below
    dt = 2 / (sqrt(omega^2 + gamma^2) + gamma), unstable just above (undamped: 2 / omega);
    the bounds of M^-1 K and M^-1 C are exact for these oscillators."""
    mass, omega = 2.0, 3.0
    k, c = mass * omega**2, 2.0 * zeta * omega * mass
    text = _damped_oscillators(k, c, mass)
    _, model, _ = model_from(text)
    model = eqx.tree_at(lambda m: m.boundary.fixed, model, model.boundary.fixed.at[:, :2].set(True))
    # the negligible axial and bending springs (1e-9) keep the bound 1e-9 above omega
    assert float(highest_frequency_bound(model)) == pytest.approx(omega, rel=1e-8)
    assert float(damping_rate_bound(model)) == pytest.approx(c / mass, rel=1e-12)
    limit = float(stable_step_limit(omega, c / mass))
    assert float(stable_time_step(model, safety=1.0)) == pytest.approx(limit, rel=1e-8)
    r = straight(text)
    y0 = initial_state(model, r.at[:, 2].add(jnp.asarray([1e-3, -1e-3])))
    ts = jnp.linspace(1.0, 2000 * limit, 50)
    below, _ = _verlet(model, y0, 0.99 * limit, ts[-1], ts)
    above, _ = _verlet(model, y0, 1.05 * limit, ts[-1], ts)
    assert float(jnp.max(jnp.abs(below.position - r))) <= 1.0e-3 * (1 + 1e-9)
    assert not float(jnp.max(jnp.abs(above.position[-1] - r))) < 1.0e-2  # grown (or NaN)


@pytest.mark.slow
def test_energy_error_bounded_without_drift():
    text = pendulum_beam(segments=6)
    model, r_static = _statics(text)
    s = np.asarray(model.arc_length) / float(model.arc_length[-1])
    disp = np.zeros_like(np.asarray(r_static))
    disp[:, 1] = 0.1 * np.sin(np.pi * s)
    disp[:, 2] = 0.05 * np.sin(2 * np.pi * s)
    y0 = initial_state(model, r_static + jnp.asarray(disp))
    period = 1 / 0.77
    n_out = 400
    ts = jnp.linspace(0.0, 100 * period, n_out + 1)[1:]
    dt = float(stable_time_step(model))

    def energy_error(step):
        ys, _ = _verlet(model, y0, step, ts[-1], ts)
        energy = jax.vmap(lambda r, v: mechanical_energy(model, r, v))(ys.position, ys.velocity)
        return np.abs(np.asarray(energy - e0)) / vibration

    e0 = mechanical_energy(model, y0.position, y0.velocity)
    vibration = float(e0 - mechanical_energy(model, r_static, jnp.zeros_like(r_static)))
    err, err_half = energy_error(dt), energy_error(dt / 2)
    first, last = err[: n_out // 10].max(), err[-n_out // 10 :].max()
    print(
        f"dt {dt:.3g} s; energy error, first 10 periods {first:.2e}, last {last:.2e}; "
        f"largest {err.max():.2e}, at dt / 2 {err_half.max():.2e}"
    )
    assert 3.0 < err.max() / err_half.max() < 5.0  # the error of a second-order scheme
    assert last < 2.0 * first  # bounded: a symplectic scheme does not drift


@pytest.fixture(scope="module")
def forced_wake():
    text = forced_riser() + WAKE
    model, r = _statics(text)
    return model, initial_state(model, r)


@pytest.mark.slow
def test_second_order_with_drag_and_wake_state(forced_wake):
    model, y0 = forced_wake
    ts = jnp.asarray([1.0, 2.0, 3.0])
    ref = solve_dynamics(model, y0, 0.0, 3.0, ts, rtol=1e-11, atol=1e-12, max_steps=200_000).ys
    assert float(jnp.max(jnp.abs(ref.lift))) > 1e-2  # the wake state moves
    h = float(stable_time_step(model))
    errors = []
    for dt in (h / 2, h / 4, h / 8):
        dt = 3.0 / np.ceil(3.0 / dt)  # land on the output times
        ys, _ = _verlet(model, y0, dt, 3.0, ts)
        errors.append(
            [
                float(jnp.max(jnp.abs(ys.position - ref.position))),
                float(jnp.max(jnp.abs(ys.lift - ref.lift))),
            ]
        )
    errors = np.asarray(errors)
    order = np.log2(errors[:-1] / errors[1:])
    print("errors", errors, "observed orders", order)
    assert np.all(order > 1.8) and np.all(order < 2.3)


@pytest.mark.slow
def test_gradient_matches_finite_differences(forced_wake):
    model, y0 = forced_wake
    ts = jnp.linspace(0.1, 3.0, 30)

    def loss(p):
        m = with_cd_cm(model, p)
        ys = solve_dynamics(m, y0, 0.0, 3.0, ts, solver="verlet", max_steps=5_000).ys
        return mean_top_tension(m, ts, ys)

    assert_gradient_matches_central_differences(loss, jnp.asarray([1.1, 0.9]))


@pytest.mark.slow
def test_simulate_lines_steps_up_with_outputs(forced_wake):
    """simulate rounds Verlet's step to fit the output interval; chunk restarts (which
    re-evaluate the forces at the true velocity) change the result by less than the
    scheme's own error."""
    model, y0 = forced_wake
    out = 0.25
    k = int(np.ceil(out / float(stable_time_step(model))))
    traj = simulate(model, y0, 3.0, out, solver="verlet", chunk_outputs=4, progress=False)
    assert traj.steps == 12 * k
    ts = jnp.asarray(traj.time)
    one, _ = _verlet(model, y0, out / k, 3.0, ts)
    ref = solve_dynamics(model, y0, 0.0, 3.0, ts, rtol=1e-11, atol=1e-12, max_steps=200_000).ys
    chunked = float(np.max(np.abs(traj.position - np.asarray(one.position))))
    error = float(jnp.max(jnp.abs(one.position - ref.position)))
    print(f"chunked vs one solve {chunked:.2e} m, one solve vs reference {error:.2e} m")
    assert chunked < error
