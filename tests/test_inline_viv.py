"""In-line VIV (vivjax._physics.inline) on a spring-mounted rigid cylinder (one segment on
elastic supports, free in-line only): lock-in and self-limited amplitude at the power
balance of the Ce_IL table, no growth outside the excitation regions; the estimators at
twice the cross-flow frequency; drag amplification against its closed forms; default off;
gradients against central differences."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

from vivjax._physics.dynamics import external_loads
from vivjax._physics.hydrodynamics import segment_flow
from vivjax._physics.inline import dnv_inline_amplitude, inline_excitation_table
from vivjax._solvers.simulate import initial_state, solve_dynamics

from cases import spring_cylinder
from support import model_from, straight

RHO, D, ST, MU, XI, FN, CD = 1000.0, 0.1, 0.2, 2.5, 0.01, 1.0, 1.2
M_TOTAL = MU * RHO * D**2  # structure + potential added mass (CM = 1), kg/m
M_ADDED = RHO * np.pi * D**2 / 4
K = (2 * np.pi * FN) ** 2 * M_TOTAL
C = 2 * XI * np.sqrt(K * M_TOTAL)


def cylinder(inline='model = "response"', lift_model="none"):
    return spring_cylinder(
        RHO,
        D,
        M_TOTAL - M_ADDED,
        0.5,
        (K / 2, 0.0, K / 2),
        (C / 2, 0.0, C / 2),
        f"""[hydrodynamics]
drag_normal = {CD}
added_mass_normal = 1.0
strouhal = {ST}
[hydrodynamics.lift_model]
model = "{lift_model}"
phases = "correlated"
[hydrodynamics.inline]
{inline}
""",
    )


def inline_rig(text):
    """The model free in-line (x, along the current) only, and its state at rest."""
    _, model, _ = model_from(text)
    fixed = model.boundary.fixed.at[:, 1:].set(True)
    model = eqx.tree_at(lambda m: m.boundary.fixed, model, fixed)
    return model, initial_state(model, straight(text))


def at_speed(model, speed):
    return eqx.tree_at(lambda m: m.environment.current.speeds, model, jnp.full((1,), speed))


def balanced_amplitude(ur, f):
    """A/D where the in-line excitation balances the damping over a cycle of frequency f:
    q Ce_IL(A/D, f D / U) V / 2 = (c + rho CD D U) V^2 / 2, V = 2 pi f A, q = rho D U^2 / 2
    per unit length (the support dampers c and the linear part of the relative-velocity
    drag, exact for harmonic motion with 2 pi f A < U)."""
    table = inline_excitation_table("dnv_f105")
    u = ur * FN * D
    q = 0.5 * RHO * D * u**2
    damping = C + RHO * CD * D * u

    def g(a):
        ce = float(table(0.0, amplitude_ratio=a, frequency_ratio=f * D / u))
        return q * ce - damping * 2 * np.pi * f * a * D

    return brentq(g, 0.02, 0.3)


REDUCED_VELOCITY = np.array([0.7, 2.0, 2.8, 3.6, 5.5])
T_END, T_MEASURE = 70.0, 50.0


@pytest.mark.slow
def test_lock_in_and_self_limited_amplitude_at_the_power_balance():
    model, y0 = inline_rig(cylinder())
    ts = jnp.linspace(0.0, T_END, int(T_END * 50) + 1)

    def run(speed):
        sol = solve_dynamics(
            at_speed(model, speed), y0, 0.0, T_END, ts, rtol=1e-6, atol=1e-9, max_steps=200_000
        )
        return sol.ys.position[:, 0, 0]

    x = np.asarray(eqx.filter_jit(jax.vmap(run))(jnp.asarray(REDUCED_VELOCITY * FN * D)))
    t = np.asarray(ts)
    late, early = t >= T_MEASURE, t <= 3.0
    for ur, xi in zip(REDUCED_VELOCITY, x, strict=True):
        z = xi[late] - xi[late].mean()
        amp = np.sqrt(2) * np.std(z) / D
        amp_early = np.sqrt(2) * np.std(xi[early]) / D
        if 1.0 < ur < 4.5:  # inside the excitation regions of the built-in table
            up = np.flatnonzero(np.diff(np.sign(z)) > 0)
            f = (len(up) - 1) / (t[late][up[-1]] - t[late][up[0]])
            expected = balanced_amplitude(ur, f)
            print(f"V_R {ur}: A/D {amp:.4f} (balance {expected:.4f}), f/fn {f / FN:.4f}")
            assert f == pytest.approx(FN, rel=0.01)  # locked to the natural frequency
            assert amp == pytest.approx(expected, rel=0.02)
            assert amp > amp_early  # grew from the start (the mean drag's step)
        else:
            print(f"V_R {ur}: A/D {amp:.2e} (from {amp_early:.2e} in the first 3 s)")
            assert amp < 0.01 * amp_early  # decays: no in-line VIV outside the regions


def test_builtin_table_balance_is_the_dnv_curve():
    """With CD = 1.2 (the drag damping the built-in table includes) the power balance at
    f = f_n falls on A0 (1 - K_s / K_max) of the construction from the DNV-RP-F105 curve
    (at grid columns f D / U = 0.5, 0.3, 0.25: between columns the curve's corners are
    rounded by the interpolation)."""
    ks = 4 * np.pi * M_TOTAL * XI / (RHO * D**2)
    for ur in (2.0, 1 / 0.3, 4.0):
        k_max = 1.2 + 0.6 * np.clip((ur - 2.8) / (4.24 - 2.8), 0, 1)
        a0 = float(dnv_inline_amplitude(ur))
        assert balanced_amplitude(ur, FN) == pytest.approx(a0 * (1 - ks / k_max), rel=2e-3)


def _flow(speed=0.5):
    """A segment along y in a current along x: e_D = x, e_L = t x e_D = -z."""
    _, model, _ = model_from(cylinder('model = "response"\ndrag_amplification = "vandiver"'))
    model = at_speed(model, speed)
    r = straight(cylinder())
    return model, r


def test_estimators_at_twice_the_cross_flow_frequency_and_the_force_in_phase():
    """Prescribed motion: in-line v_x = V_x cos(2 w t), cross-flow v_y = V_y cos(w t). The
    in-line estimator reads A = V_x / (2 w) at f D / U = 2 f D / U, the cross-flow one
    A = V_y / w, and the force follows v_x: a cycle's mean power is q Ce V_x / 2."""
    model, r = _flow()
    il = model.inline
    w, vx_amp, vy_amp, u = 2 * np.pi * 0.9, 0.2, 0.3, 0.5
    dt, n = 5e-3, 10_000  # 50 s: 10 time constants of the cross-flow filter

    def kin(t):
        v = jnp.stack([vx_amp * jnp.cos(2 * w * t), 0.0, -vy_amp * jnp.cos(w * t)])
        a = jnp.stack([-2 * w * vx_amp * jnp.sin(2 * w * t), 0.0, w * vy_amp * jnp.sin(w * t)])
        return jnp.broadcast_to(v, (2, 3)), a[None, :]

    def rate(t, s):
        v, a = kin(t)
        flow, _ = segment_flow(model, t, r, v)
        return il.state_rate(s, flow, a)

    def step(s, t):  # classical Runge-Kutta
        k1 = rate(t, s)
        k2 = rate(t + dt / 2, s + dt / 2 * k1)
        k3 = rate(t + dt / 2, s + dt / 2 * k2)
        k4 = rate(t + dt, s + dt * k3)
        return s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), None

    period = 2 * np.pi / (2 * w)
    times = n * dt + jnp.linspace(0.0, period, 401)[:-1]

    @jax.jit
    def run(s):
        s, _ = jax.lax.scan(step, s, dt * jnp.arange(n, dtype=jnp.float64))
        est = il.estimates(s, segment_flow(model, n * dt, r, kin(n * dt)[0])[0])
        ce = il.excitation(
            jnp.zeros(1),
            amplitude_ratio=est["inline_amplitude_ratio"],
            frequency_ratio=est["inline_frequency_ratio"],
        )
        # the force over one in-line period, with the (slow) estimate frozen
        forces = jax.vmap(lambda t: il.force(s, segment_flow(model, t, r, kin(t)[0])[0])[0])(times)
        return est, ce[0], forces

    est, ce, forces = run(il.initial_state(1))
    est = {k: float(v[0]) for k, v in est.items()}
    assert est["inline_amplitude_ratio"] == pytest.approx(vx_amp / (2 * w) / D, 2e-3)
    assert est["inline_frequency_ratio"] == pytest.approx(2 * w * D / (2 * np.pi * u), 2e-3)
    assert est["cross_amplitude_ratio"] == pytest.approx(vy_amp / w / D, 2e-3)
    times, forces, ce = np.asarray(times), np.asarray(forces), float(ce)
    vx = vx_amp * np.cos(2 * w * times)
    assert np.allclose(forces[:, 1:], 0.0, atol=1e-12)  # along e_D only
    q = 0.5 * RHO * D * 1.0 * u**2
    assert np.mean(forces[:, 0] * vx) == pytest.approx(q * ce * vx_amp / 2, rel=1e-3)
    assert np.corrcoef(forces[:, 0], vx)[0, 1] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize(
    "law, closed_form",
    [
        ("vandiver", lambda a: 1 + 1.043 * (2 * a / np.sqrt(2)) ** 0.65),
        ("blevins", lambda a: 1 + 2.1 * a),
    ],
)
def test_drag_amplification_closed_form(law, closed_form):
    """A cross-flow estimator state of a harmonic motion of amplitude A (p2 = (w A)^2 / 2,
    q2 = w^2 p2) multiplies the normal drag by G(A/D) (A_rms = A / sqrt(2)); w is the
    Strouhal frequency 2 pi St U / D, which the estimator's regularisation leaves exact."""
    text = cylinder(f'drag_amplification = "{law}"')
    _, model, _ = model_from(text)
    _, plain, _ = model_from(cylinder(""))
    assert plain.inline is None and not model.inline.excite
    r = straight(text)
    zero = jnp.zeros_like(r)
    loads_of = eqx.filter_jit(external_loads)
    base = loads_of(plain, 0.0, r, zero, plain.lift_model.initial_state(1))[0]
    for a in (0.05, 0.3, 0.8):
        w = 2 * np.pi * ST * 0.5 / D
        p2 = (w * a * D) ** 2 / 2
        state = jnp.zeros((1, 8)).at[0, 4:].set(jnp.array([p2, p2, w**2 * p2, w**2 * p2]))
        loads = loads_of(model, 0.0, r, zero, model.lift_model.initial_state(1), state)[0]
        assert float(loads[0, 0] / base[0, 0]) == pytest.approx(closed_form(a), rel=1e-9)
    # at rest (no state, or the state of rest) no amplification
    loads = loads_of(model, 0.0, r, zero, model.lift_model.initial_state(1))[0]
    np.testing.assert_array_equal(loads, base)


def test_default_off_and_config_errors():
    from vivjax._io.config import ConfigError

    _, model, _ = model_from(cylinder(""))
    assert model.inline is None
    assert initial_state(model, straight(cylinder(""))).inline is None
    with pytest.raises(ConfigError, match="hydrodynamics.inline.drag_amplification"):
        model_from(cylinder('drag_amplification = "huge"'))
    with pytest.raises(ConfigError, match="hydrodynamics.inline.excitation = 'nope'"):
        model_from(cylinder('model = "response"\nexcitation = "nope"'))


@pytest.mark.slow
def test_gradient_matches_central_differences():
    """d/ds of the in-line displacement's mean square over 2-4 s with the Ce_IL table
    scaled by s (at s = 1), against central differences of the same constant-step
    (Verlet) solve."""
    model, y0 = inline_rig(cylinder())
    model = at_speed(model, 2.8 * FN * D)
    ts = jnp.linspace(2.0, 4.0, 21)

    def loss(s):
        m = eqx.tree_at(
            lambda m: m.inline.excitation.values, model, s * model.inline.excitation.values
        )
        sol = solve_dynamics(m, y0, 0.0, 4.0, ts, solver="verlet", dt0=0.005, max_steps=1000)
        x = sol.ys.position[:, 0, 0]
        return jnp.mean((x - jnp.mean(x)) ** 2) / D**2

    grad = float(jax.jit(jax.grad(loss))(1.0))
    h = 1e-4
    f = jax.jit(loss)
    fd = (float(f(1.0 + h)) - float(f(1.0 - h))) / (2 * h)
    print("gradient", grad, "central differences", fd)
    assert abs(fd) > 1e-6
    assert grad == pytest.approx(fd, rel=1e-4)
