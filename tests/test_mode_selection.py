"""The response lift model with mode-tuned components (``lift_model.components = "modes"``):
the component filters, mode selection on a tensioned string in uniform current (variance
and the mode's power balance, from random and from correlated shedding phases), the
excitation and damping zones in a sheared current, and gradients."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

from vivjax._errors import UserError
from vivjax._io.config import ConfigError
from vivjax._physics.builtin_tables import excitation_table
from vivjax._physics.hydrodynamics import segment_flow
from vivjax._physics.lift import ModalResponseLift, ResponseLift, SegmentFlow
from vivjax._solvers.modes import with_lift_modes
from vivjax._solvers.simulate import initial_state, solve_dynamics

from support import assert_gradient_matches_central_differences, model_from, straight

# pinned-pinned string in water, no gravity: L = 20 m, D = 0.05 m, m = 5 kg/m, Ca = 1;
# tension for f_1 = 0.5 Hz in water (continuum), strain 0.9 % (small stretching by the
# vibration: (A k)^2 / 4 is 1 % of it at A/D = 1.1 in mode 2)
L, D, RHO, M, N = 20.0, 0.05, 1000.0, 5.0, 16
M_ADDED = RHO * np.pi * D**2 / 4
TENSION = (2 * L * 0.5) ** 2 * (M + M_ADDED)
EA = TENSION / 0.009
L0 = L / (1 + TENSION / EA)
F_HAT = 0.18  # mode 2 in the band of the synthetic Ce, modes 1 and 3 outside
T_END, T_MEASURE = 60.0, 35.0
VARIANCE_SHARE = 0.9  # of the cross-flow variance in the locked mode
AMP_RTOL = 0.05  # peak A/D against the mode's power balance
CE_CLEAR = 0.1  # |Ce| of the segments whose power sign the sheared test checks
# f_hat band of the synthetic Ce at A/D = 0.1 (b = exp(-((f_hat - 0.17) / 0.05)^2) > 0.05)
BAND = (0.17 - 0.05 * np.sqrt(np.log(20)), 0.17 + 0.05 * np.sqrt(np.log(20)))


def uniform(speed):
    return f"""[environment.current]
profile = "uniform"
surface_speed = {float(speed)!r}
"""


def string(current: str, phases="random", lift="", segments=N) -> str:
    return f"""
[environment]
water_depth = 100.0
water_density = {RHO}
gravity = 0.0
{current}
[riser]
length = {L0!r}
segments = {segments}
outer_diameter = {D}
mass_per_length = {M * L / L0!r}
axial_stiffness = {EA!r}
bending_stiffness = 1.0
[riser.bottom]
position = [0.0, 0.0, -30.0]
[riser.top]
position = [0.0, 0.0, -10.0]
[hydrodynamics]
drag_normal = 0.0
added_mass_normal = 1.0
lift = 0.3
strouhal = 0.2
[hydrodynamics.lift_model]
model = "response"
components = "modes"
modes = 3
phases = "{phases}"
seed = 3
{lift}
"""


def string_frequency(n, segments=N):
    """Natural frequency (Hz) of mode n of the lumped string: node masses (M + Ca M_a) l,
    springs T / l (l = L / N): omega_n = (2 / l) sqrt(T / (M + M_a)) sin(n pi / (2 N))."""
    seg = L / segments
    return (
        2
        / seg
        * np.sqrt(TENSION / (M + M_ADDED))
        * np.sin(n * np.pi / (2 * segments))
        / (2 * np.pi)
    )


def run(text_random, text_correlated, t_end=T_END, t_measure=T_MEASURE):
    """The random and the correlated start of the same model (the frequencies of the
    modes at the static state, the straight string), solved together."""
    _, model, _ = model_from(text_random)
    r0 = straight(text_random)
    model = with_lift_modes(model, r0)
    _, other, _ = model_from(text_correlated)
    other = eqx.tree_at(lambda m: m.lift_model.frequencies, other, model.lift_model.frequencies)
    y0 = jax.tree.map(lambda *a: jnp.stack(a), initial_state(model, r0), initial_state(other, r0))
    ts = jnp.linspace(t_measure, t_end, int(round((t_end - t_measure) * 20)) + 1)

    def one(y):
        return solve_dynamics(model, y, 0.0, t_end, ts, max_steps=100_000, throw=False)

    sol = eqx.filter_jit(jax.vmap(one))(y0)
    return model, np.asarray(ts), sol


@pytest.fixture(scope="module")
def uniform_runs():
    u = string_frequency(2) * D / F_HAT
    return run(string(uniform(u), "random"), string(uniform(u), "correlated"))


def mode_shapes(n_modes=5, segments=N):
    s = np.linspace(0.0, 1.0, segments + 1)
    return np.array([np.sin(n * np.pi * s) for n in range(1, n_modes + 1)])


def power_balance_amplitude(excitation, f_hat, blend=0.05):
    """Peak A/D of mode 2 where the excitation's power over a cycle vanishes (no other
    damping: CD = 0, no structural damping). The force acts at the segment midpoints,
    where the mode's amplitude is A |phi_j|, phi_j the mean of the sine at the end nodes;
    per unit length it is (1 - w_j) (1/2) rho D U^2 Ce(a_j, f_hat) in phase with the
    velocity, w_j = exp(-(a_j / a_b)^2), a_j = A |phi_j| / D, so the cycle-averaged power
    (1/4) rho D U^2 omega A sum_j l (1 - w_j) Ce(a_j, f_hat) |phi_j| is zero at
    sum_j (1 - w_j) Ce(a_j, f_hat) |phi_j| = 0."""
    shape = mode_shapes(2)[1]
    phi = np.abs(0.5 * (shape[1:] + shape[:-1]))

    def g(a_peak):
        a = a_peak * phi
        ce = np.asarray(excitation(0.0 * a, amplitude_ratio=a, frequency_ratio=f_hat + 0.0 * a))
        return np.sum((1 - np.exp(-((a / blend) ** 2))) * ce * phi)

    return brentq(g, 0.3, 1.4)


@pytest.mark.slow
def test_component_frequencies_are_the_wet_natural_frequencies(uniform_runs):
    model, _, _ = uniform_runs
    f = np.asarray(model.lift_model.frequencies)
    print("component frequencies", f, "string", string_frequency(np.arange(1, 4)))
    # the stretched segment length against the unstretched one in the added mass: 0.9 %
    np.testing.assert_allclose(f, string_frequency(np.arange(1, 4)), rtol=5e-3)


@pytest.mark.slow
def test_locked_mode_holds_the_variance_and_its_power_balance(uniform_runs):
    """Mode 2 at f_hat = 0.18 (inside the band), modes 1 and 3 at 0.09 and 0.27 (Ce < 0
    at the amplitudes they reach): mode 2 takes the cross-flow variance and its peak A/D is
    that of its own power balance; from a correlated start too (the seeded components
    start the antisymmetric mode, which the uniform Strouhal lift does not)."""
    model, ts, sol = uniform_runs
    shapes = mode_shapes()
    f_hat = float(model.lift_model.frequencies[1]) * D / float(model.environment.current.speeds[0])
    expected = power_balance_amplitude(model.lift_model.excitation, f_hat)
    for i, start in enumerate(("random", "correlated")):
        y = np.asarray(sol.ys.position[i, :, :, 1])
        y = y - y.mean(axis=0)
        modal = y @ shapes.T / np.sum(shapes**2, axis=1)
        share = modal.var(axis=0) * np.sum(shapes**2, axis=1) / np.sum(y.var(axis=0))
        amp = np.sqrt(2) * modal[:, 1].std() / D
        print(f"{start}: variance shares of modes 1-5 {np.round(share, 4)}")
        print(f"{start}: mode 2 A/D {amp:.4f}, power balance {expected:.4f}")
        assert share[1] >= VARIANCE_SHARE
        assert amp == pytest.approx(expected, rel=AMP_RTOL)


@pytest.mark.slow
def test_sheared_current_excitation_and_damping_zones():
    """Linear shear, f_hat of mode 2 from 0.15 at the top to 0.3 at the bottom: the lift's
    power on the structure, <F_j . v_j>, is positive where Ce(A/D, f_hat) at the measured
    local amplitude and frequency is positive (the excitation zone) and negative where it
    is negative (damping); the two cancel over the riser (no other damping)."""
    f2 = string_frequency(2)
    top, bottom = f2 * D / 0.15, f2 * D / 0.3
    current = f"""[environment.current]
profile = "table"
depths = [10.0, 30.0]
speeds = [{float(top)!r}, {float(bottom)!r}]
"""
    model, ts, sol = run(string(current), string(current, "correlated"), t_end=70.0, t_measure=45.0)
    lift = model.lift_model

    def power(t, r, v, w):
        flow, _ = segment_flow(model, t, r, v, w)
        f = lift.force(w, flow)
        return jnp.sum(f * 0.5 * (v[1:] + v[:-1]), axis=-1), ResponseLift.incoming(flow)[0]

    for i, start in enumerate(("random", "correlated")):
        p, u = jax.jit(jax.vmap(power))(
            jnp.asarray(ts), sol.ys.position[i], sol.ys.velocity[i], sol.ys.lift[i]
        )
        p, u = np.asarray(p).mean(axis=0), np.asarray(u).mean(axis=0)
        y = np.asarray(sol.ys.position[i, :, :, 1])
        y_mid = 0.5 * (y[:, 1:] + y[:, :-1])
        a = np.sqrt(2) * y_mid.std(axis=0) / D
        yc = y_mid[:, np.argmax(a)] - y_mid[:, np.argmax(a)].mean()
        up = np.flatnonzero(np.diff(np.sign(yc)) > 0)
        freq = (len(up) - 1) / (ts[up[-1]] - ts[up[0]])
        f_hat = freq * D / u
        ce = np.asarray(lift.excitation(0.0 * a, amplitude_ratio=a, frequency_ratio=f_hat))
        print(f"{start}: f / f_2 = {freq / f2:.4f}")
        print("f_hat", np.round(f_hat, 3), "\nA/D", np.round(a, 3))
        print("Ce", np.round(ce, 3), "\npower W", np.round(p, 4))
        assert freq == pytest.approx(f2, rel=0.02)
        # Ce's slope at its zero (-3 per unit A/D) turns the estimate's few-% amplitude
        # difference from the RMS into 0.1 of Ce: segments with |Ce| above that
        clear = np.abs(ce) > CE_CLEAR
        excite, damp = clear & (ce > 0), clear & (ce < 0)
        assert excite.sum() >= 2 and damp.sum() >= 2
        assert np.all(p[excite] > 0) and np.all(p[damp] < 0)
        # power in only inside the band, out wherever f_hat is above it
        assert np.all((f_hat[p > 0] > BAND[0]) & (f_hat[p > 0] < BAND[1]))
        assert np.all(p[f_hat > BAND[1]] < 0) and np.any(f_hat > BAND[1])
        assert abs(p.sum()) < 0.05 * np.abs(p).sum()


def driven(lift, omega_drive, amplitude, t_end, dt=4e-3):
    """The component states of one segment driven by v_y = amplitude cos(omega t) in a
    flow of 1 m/s across a vertical segment (RK4)."""
    one = jnp.ones((1,))

    def flow(t):
        vy = amplitude * jnp.cos(omega_drive * t)
        v = jnp.array([[0.0, vy, 0.0]])
        u_f = jnp.array([[1.0, 0.0, 0.0]])
        un = u_f - v
        speed = jnp.linalg.norm(un, axis=-1)
        t_hat = jnp.array([[0.0, 0.0, 1.0]])
        return SegmentFlow(
            tangent=t_hat,
            normal_velocity=un,
            normal_speed=speed,
            lift_direction=jnp.cross(t_hat, un / speed[:, None]),
            drag_direction=un / speed[:, None],
            diameter=D * one,
            wetted_length=one,
            water_density=jnp.asarray(RHO),
            lift=0.3 * one,
            fluctuating_drag=0.0 * one,
            strouhal=0.2 * one,
            structure_velocity=v,
        )

    def rate(t, w):
        return lift.state_rate(w, flow(t), jnp.zeros((1, 3)))

    def step(w, t):
        k1 = rate(t, w)
        k2 = rate(t + dt / 2, w + dt / 2 * k1)
        k3 = rate(t + dt / 2, w + dt / 2 * k2)
        k4 = rate(t + dt, w + dt * k3)
        return w + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), None

    n = int(round(t_end / dt))
    w0 = jnp.zeros((1, lift.n_states))
    w, _ = jax.lax.scan(step, w0, dt * jnp.arange(n, dtype=jnp.float64))
    return w, flow(n * dt)


def bank(frequencies, filter_cycles=5.0):
    k = len(frequencies)
    return ModalResponseLift(
        excitation=excitation_table("synthetic"),
        filter_cycles=jnp.asarray(filter_cycles),
        blend_amplitude=jnp.asarray(0.05),
        initial_phase=jnp.zeros(1),
        frequencies=jnp.asarray(frequencies, dtype=jnp.float64),
        seed_phase=jnp.zeros((1, k)),
        seed_displacement=jnp.zeros(1),
    )


def test_components_split_the_velocity_by_frequency():
    """A harmonic v_y at f_1 passes the first filter with unit gain (A_1 = V / omega_1)
    and the second with the resonator's gain |H_2(i omega_1)|,
    H(s) = 2 r s / (s^2 + 2 r s + omega_2^2), r = St U / (n_c D)."""
    f1, f2, vel = 0.7, 1.1, 0.04
    lift = bank([f1, f2])
    w, flow = driven(lift, 2 * np.pi * f1, vel, t_end=30.0)
    speed, _, _ = ResponseLift.incoming(flow)
    _, _, v_k, a_k, f_hat_k, a_tot, f_hat = lift.components(w, flow.diameter, speed, flow.strouhal)
    r = 0.2 * 1.0 / (5.0 * D)
    omega, t_end = 2 * np.pi * f1, 30.0
    s = 1j * omega
    h2 = 2 * r * s / (s**2 + 2 * r * s + (2 * np.pi * f2) ** 2)
    # steady state (the transient decays as exp(-r t), 4e-11 at 30 s; RK4 error 1e-6):
    # w_2 = Re(H V e^(i w t)), u_2 = Re(H V e^(i w t) / (i w))
    phasor = h2 * vel * np.exp(1j * omega * t_end)
    print("V_k / V", np.asarray(v_k[0]) / vel, "|H_2|", abs(h2))
    assert float(v_k[0, 0]) == pytest.approx(vel, rel=1e-5)
    assert float(a_k[0, 0]) == pytest.approx(vel / omega / D, rel=1e-5)
    assert float(w[0, 4]) == pytest.approx(phasor.real, rel=1e-5)
    assert float(w[0, 3]) == pytest.approx((phasor / s).real, rel=1e-5)
    np.testing.assert_allclose(f_hat_k[0], np.array([f1, f2]) * D / 1.0, rtol=1e-12)


def test_at_rest_the_force_is_the_strouhal_lift_of_the_single_model():
    """At rest (A/D = 0, no seed) the force is the single model's, the Strouhal lift."""
    modal = bank([0.5, 1.0])
    single = ResponseLift(
        excitation=modal.excitation,
        filter_cycles=modal.filter_cycles,
        blend_amplitude=modal.blend_amplitude,
        initial_phase=jnp.full(1, 0.7),
    )
    modal = eqx.tree_at(lambda m: m.initial_phase, modal, jnp.full(1, 0.7))
    assert modal.n_states == 5
    _, flow = driven(modal, 1.0, 0.01, t_end=0.0)
    f_modal = modal.force(modal.initial_state(1), flow)
    f_single = single.force(single.initial_state(1), flow)
    assert float(jnp.max(jnp.abs(f_single))) > 1e-3
    np.testing.assert_allclose(f_modal, f_single, rtol=0, atol=1e-12)


def test_bad_component_settings_name_the_key():
    text = string(uniform(0.3))
    with pytest.raises(ConfigError, match=r"hydrodynamics.lift_model.components = 'mode'"):
        model_from(text.replace('components = "modes"', 'components = "mode"'))
    with pytest.raises(ConfigError, match=r"hydrodynamics.lift_model.modes = 0"):
        model_from(text.replace("modes = 3", "modes = 0"))
    with pytest.raises(ConfigError, match=r"hydrodynamics.lift_model.frequencies"):
        model_from(string(uniform(0.3), lift="frequencies = [1.0, -1.0]"))
    _, model, _ = model_from(text)
    assert isinstance(model.lift_model, ModalResponseLift)
    _, single, _ = model_from(text.replace('components = "modes"', ""))
    assert isinstance(single.lift_model, ResponseLift)  # the default: the single model
    with pytest.raises(UserError, match="with_lift_modes"):
        initial_state(model, straight(text))


@pytest.mark.slow
def test_gradient_matches_central_differences():
    """d/dp of the final cross-flow displacements' square sum, p = (scale of Ce,
    f_1 of the components), on a 4-segment string started in its second mode with the
    components at its amplitude (the excitation acting), at a constant step."""
    # U = 0.23 m/s: f_hat_k = 0.109, 0.217, away from the Ce table's grid lines (kinks)
    text = string(uniform(0.23), lift="frequencies = [0.5, 1.0]", segments=4)
    _, model, _ = model_from(text)
    r0 = straight(text)
    y0 = initial_state(model, r0)
    s = np.linspace(0.0, 1.0, 5)
    vel0 = 0.5 * D * 2 * np.pi * 1.0 * np.sin(2 * np.pi * s)
    y0 = eqx.tree_at(lambda y: y.velocity, y0, y0.velocity.at[:, 1].set(vel0))
    vmid = 0.5 * (vel0[1:] + vel0[:-1])
    y0 = eqx.tree_at(lambda y: y.lift, y0, y0.lift.at[:, 4].set(vmid))
    ce_values = model.lift_model.excitation.values

    def loss(p):
        m = eqx.tree_at(
            lambda m: (m.lift_model.excitation.values, m.lift_model.frequencies),
            model,
            (p[0] * ce_values, jnp.stack([p[1], 1.0 + 0.0 * p[1]])),
        )
        sol = solve_dynamics(
            m, y0, 0.0, 0.5, jnp.array([0.5]), solver="heun", dt0=5e-3, constant_step=True
        )
        return jnp.sum(sol.ys.position[-1, :, 1] ** 2)

    assert_gradient_matches_central_differences(
        loss, jnp.array([1.0, 0.5]), rel=1e-6, extrapolate=True
    )
