"""IMEX Newmark (implicit axial springs): second-order convergence to a tight Dopri5
reference with drag, added mass and a wake-oscillator state; stability and accuracy at
steps 5-20x above velocity Verlet's stability limit (a steel riser in water, a stiff
beam in air); gradients against
central finite differences; tension-only sections rejected."""

import dataclasses

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.dynamics import mechanical_energy
from vivjax._solvers.imex import IMEXNewmark, default_time_step
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax._solvers.statics import solve_statics
from vivjax._solvers.verlet import stable_time_step
from vivjax.post._quantities import dynamic_results

from cases import WAKE, forced_riser, pendulum_beam
from support import model_from, straight


def _imex(model, y0, dt, t1, ts, max_steps=100_000):
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, m: y),  # the solver reads the model from args
        IMEXNewmark(),
        t0=0.0,
        t1=t1,
        dt0=dt,
        y0=y0,
        args=model,
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.ConstantStepSize(),
        max_steps=max_steps,
        throw=False,
    )
    return sol.ys


_imex_jit = eqx.filter_jit(_imex)


@eqx.filter_jit
def _verlet(model, y0, dt, t1, ts):
    return solve_dynamics(
        model, y0, 0.0, t1, ts, solver="verlet", dt0=dt, max_steps=100_000, throw=False
    ).ys


@eqx.filter_jit
def _reference(model, y0, t1, ts):
    return solve_dynamics(model, y0, 0.0, t1, ts, rtol=1e-10, atol=1e-10, max_steps=200_000).ys


@eqx.filter_jit
def _top_tension(model, ts, ys):
    res = jax.vmap(dynamic_results, in_axes=(None, 0, 0, 0, 0))(
        model, ts, ys.position, ys.velocity, ys.lift
    )
    return jnp.linalg.norm(res["reaction_top"], axis=-1)


def _start(text):
    _, model, _ = model_from(text)
    r = jnp.asarray(solve_statics(model, straight(text)).position)
    return model, initial_state(model, r)


def _steel(text):
    """The forced riser with a steel wall (E = 2e11 Pa): axial waves 100x stiffer."""
    return text.replace("youngs_modulus = 2.0e9", "youngs_modulus = 2.0e11")


@pytest.mark.slow
def test_second_order_with_drag_and_wake_state():
    model, y0 = _start(forced_riser() + WAKE)
    ts = jnp.asarray([1.0, 2.0, 3.0])
    ref = _reference(model, y0, 3.0, ts)
    assert float(jnp.max(jnp.abs(ref.lift))) > 1e-2  # the wake state moves
    h = float(stable_time_step(model))

    def errors(steps):
        out = []
        for dt in steps:
            dt = 3.0 / np.ceil(3.0 / dt)  # land on the output times
            ys = _imex_jit(model, y0, dt, 3.0, ts)
            out.append(
                [
                    float(jnp.max(jnp.abs(ys.position - ref.position))),
                    float(jnp.max(jnp.abs(ys.lift - ref.lift))),
                    float(jnp.max(jnp.abs(ys.velocity - ref.velocity))),
                ]
            )
        out = np.asarray(out)
        return out, np.log2(out[:-1] / out[1:])

    # positions and the wake state: second order from Verlet's step down
    coarse, order = errors((h, h / 2, h / 4))
    print("errors (position, lift, velocity)", coarse, "observed orders", order)
    assert np.all(order[:, :2] > 1.8) and np.all(order[:, :2] < 2.3)
    # the velocity error is the axial wave's (omega_ax h = 1.8 at h): like Verlet's it
    # reaches second order once that wave is resolved
    fine, order = errors((h / 8, h / 16, h / 32))
    print("velocity errors", fine[:, 2], "observed orders", order[:, 2])
    assert np.all(order[:, 2] > 1.6) and np.all(order[:, 2] < 2.3)
    errors = coarse
    assert errors[0, 0] < 5e-3  # m, on a 45 m riser surging 1 m


@pytest.fixture(scope="module")
def steel():
    model, y0 = _start(_steel(forced_riser()))
    ts = jnp.linspace(0.05, 3.0, 60)
    ref = _reference(model, y0, 3.0, ts)
    return model, y0, ts, ref


@pytest.mark.slow
def test_stable_and_accurate_far_above_the_verlet_limit(steel):
    model, y0, ts, ref = steel
    limit = float(stable_time_step(model)) / 0.9  # Verlet: 2 / omega_max
    dt_default = float(default_time_step(model, y0.position))
    assert dt_default > 10 * limit  # the default step is not held by the axial wave
    # explicit Verlet past its limit blows up; it is the axial wave that sets that limit
    assert not bool(jnp.all(jnp.isfinite(_verlet(model, y0, 1.2 * limit, 3.0, ts).position)))
    t_ref = _top_tension(model, ts, ref)
    span = float(t_ref.max() - t_ref.min())
    # 5x Verlet's limit, and the default step (8.5x here, on the 0.05 s output grid): the
    # transverse bound of default_time_step is what holds it (17x is unstable)
    for dt in (0.05 / np.ceil(0.05 / (5.0 * limit)), 0.05 / np.ceil(0.05 / dt_default)):
        ys = _imex_jit(model, y0, dt, 3.0, ts)
        pos = float(jnp.max(jnp.abs(ys.position - ref.position)))
        ten = float(jnp.max(jnp.abs(_top_tension(model, ts, ys) - t_ref))) / span
        print(
            f"dt {dt:.3g} s = {dt / limit:.1f} x Verlet's limit: position error {pos:.2e} m, "
            f"top tension error {ten:.2e} of its range {span:.3g} N"
        )
        assert pos < 2e-2  # 2% of the surge amplitude
        assert ten < 0.05


@pytest.mark.slow
def test_energy_bounded_at_twenty_times_the_verlet_limit():
    """A stiff tensioned beam in air (EA 1e8 N): no damping, so the mechanical energy is
    conserved; at 20x Verlet's step its error stays small and does not drift."""
    model, y0 = _start(pendulum_beam(segments=8, ea=1e8))
    s = np.asarray(model.arc_length) / float(model.arc_length[-1])
    y0 = initial_state(model, y0.position.at[:, 1].add(jnp.asarray(0.1 * np.sin(np.pi * s))))
    limit = float(stable_time_step(model)) / 0.9
    assert float(default_time_step(model, y0.position)) > 20 * limit
    ts = jnp.linspace(0.1, 8.0, 80)
    dt = 0.1 / np.ceil(0.1 / (20 * limit))
    ys = _imex_jit(model, y0, dt, 8.0, ts)
    e0 = mechanical_energy(model, y0.position, y0.velocity)
    energy = jax.vmap(lambda r, v: mechanical_energy(model, r, v))(ys.position, ys.velocity)
    err = np.abs(np.asarray(energy - e0)) / float(e0)
    print(
        f"dt {dt:.3g} s = {dt / limit:.1f} x Verlet's limit; energy error first half "
        f"{err[:40].max():.2e}, second half {err[40:].max():.2e}"
    )
    assert err.max() < 0.05
    assert err[40:].max() < 2.0 * err[:40].max()


@pytest.mark.slow
def test_gradient_matches_finite_differences(steel):
    model, y0, _, _ = steel
    dt = 0.01  # 6.8x Verlet's limit on this riser
    ts = jnp.linspace(0.1, 1.0, 10)

    def loss(p):
        m = eqx.tree_at(
            lambda m: (m.hydrodynamics.drag_normal.value, m.hydrodynamics.added_mass_normal.value),
            model,
            (p[0], p[1]),
        )
        ys = _imex(m, y0, dt, 1.0, ts, max_steps=100)
        return jnp.mean(_top_tension(m, ts, ys))

    p = jnp.asarray([1.1, 0.9])
    grad = eqx.filter_jit(jax.grad(loss))(p)
    f = eqx.filter_jit(loss)
    # five-point differences at a 1% step: on a steel riser (EA 8e9 N) the round-off of the
    # tension makes differences at steps below 1e-3 noisy at the 1e-5 level
    for i in range(2):
        h = 1e-2 * float(p[i])
        e = jnp.zeros(2).at[i].set(h)
        fd = (-f(p + 2 * e) + 8 * f(p + e) - 8 * f(p - e) + f(p - 2 * e)) / (12 * h)
        assert float(grad[i]) == pytest.approx(float(fd), rel=1e-5), i
    assert float(jnp.min(jnp.abs(grad))) > 0


def test_tension_only_is_rejected(steel):
    model, y0, ts, _ = steel
    model = eqx.tree_at(
        lambda m: m.section, model, dataclasses.replace(model.section, tension_only=True)
    )
    with pytest.raises(ValueError, match="tension-only"):
        _imex(model, y0, 0.01, 0.1, ts[:1])
