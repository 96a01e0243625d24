"""Hydrodynamic loads on a fixed rigid segment: mean drag and the lift frequency; internal
flow against the divergence of a pipe conveying fluid."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._solvers.modes import solve_modes
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax.post._quantities import batched_dynamic_results

from support import model_from, statics_from, straight

RHO, CD, D, L, U, ST, CL = 1025.0, 1.1, 0.1, 2.0, 1.0, 0.2, 0.4
DRAG_TOL = 1e-9  # a fixed segment: drag is exact up to round-off
FREQ_TOL = 1e-2  # the required accuracy of the shedding frequency


def fixed_segment(lift_model="strouhal"):
    return f"""
[environment]
water_depth = 100.0
water_density = {RHO}
[environment.current]
profile = "uniform"
surface_speed = {U}
[riser]
length = {L}
segments = 1
outer_diameter = {D}
mass_per_length = 10.0
axial_stiffness = 1.0e8
bending_stiffness = 1.0e3
[riser.bottom]
position = [0.0, 0.0, -10.0]
[riser.top]
position = [0.0, {L}, -10.0]
[hydrodynamics]
drag_normal = {CD}
lift = {CL}
strouhal = {ST}
[hydrodynamics.lift_model]
model = "{lift_model}"
"""


@pytest.mark.slow
def test_fixed_segment_drag_and_lift_frequency():
    text = fixed_segment()
    _, model, _ = model_from(text)
    y0 = initial_state(model, straight(text))
    dt, n = 0.01, 4000
    ts = jnp.arange(1.0, n + 1.0) * dt
    sol = eqx.filter_jit(solve_dynamics)(model, y0, 0.0, ts[-1], ts, rtol=1e-9, atol=1e-9)
    res = batched_dynamic_results(model, ts, sol.ys.position, sol.ys.velocity, sol.ys.lift)
    hydro = -(np.asarray(res["reaction_top"]) + np.asarray(res["reaction_bottom"]))
    drag = hydro[:, 0]
    np.testing.assert_allclose(drag, 0.5 * RHO * CD * D * L * U**2, rtol=DRAG_TOL)
    # lift along t x u_n = y x x = -z, on top of the constant apparent weight
    lift = -(hydro[:, 2] - hydro[:, 2].mean())
    amp = np.sqrt(2) * CL * 0.5 * RHO * D * L * U**2
    assert np.sqrt(np.mean(lift**2)) == pytest.approx(amp / np.sqrt(2), rel=1e-2)
    spec = np.abs(np.fft.rfft(lift * np.hanning(n)))
    freq = np.fft.rfftfreq(n, dt)
    k = int(np.argmax(spec))
    a, b, c = np.log(spec[k - 1 : k + 2])
    peak = freq[k] + 0.5 * (a - c) / (a - 2 * b + c) * (freq[1] - freq[0])
    assert peak == pytest.approx(ST * U / D, rel=FREQ_TOL)


def flow_pipe(flow_rate, segments=20):
    """Pinned-pinned pipe in air without tension or gravity, conveying fluid."""
    return f"""
[environment]
water_depth = 100.0
water_density = 0.0
gravity = 0.0
[riser]
length = 10.0
segments = {segments}
outer_diameter = 0.1
inner_diameter = 0.08
mass_per_length = 5.0
axial_stiffness = 1.0e8
bending_stiffness = 2.0e3
[riser.bottom]
position = [0.0, 0.0, -50.0]
[riser.top]
position = [10.0, 0.0, -50.0]
[riser.internal_fluid]
density = 1000.0
flow_rate = {float(flow_rate)!r}
"""


@pytest.mark.slow
def test_internal_flow_divergence():
    ei, length, rho_i, m_s = 2.0e3, 10.0, 1000.0, 5.0
    a_i = np.pi / 4 * 0.08**2
    u_c = np.pi / length * np.sqrt(ei / (rho_i * a_i))  # Paidoussis: divergence speed
    f0 = (np.pi / length) ** 2 * np.sqrt(ei / (m_s + rho_i * a_i)) / (2 * np.pi)

    def lowest(ratio):
        out = statics_from(flow_pipe(ratio * u_c * a_i))
        return solve_modes(out.model, out.solution.position, count=1).frequency[0]

    for ratio in (0.0, 0.5, 0.8, 0.95):
        expected = f0 * np.sqrt(1 - ratio**2)
        assert lowest(ratio) == pytest.approx(expected, rel=2e-2, abs=2e-2 * f0), ratio
    assert lowest(0.98) > 0.0
    assert lowest(1.02) == 0.0


def test_internal_flow_forces_match_the_continuum():
    """Paidoussis (Fluid-Structure Interactions vol. 1, eq. 3.38): on a straight pipe the
    conveyed fluid pushes with -M U^2 w'' (centrifugal) - 2 M U dw'/dt (Coriolis) per unit
    length, M U = rho_i Q. A sine deflection (at rest) and a sine velocity (straight)
    checked at the interior nodes; the discretisation error is O((pi / N)^2)."""
    from vivjax._physics.internal_flow import internal_flow_forces

    q, n, length = 0.02, 40, 10.0
    _, model, _ = model_from(flow_pipe(q, segments=n))
    assert model.fluid.flowing
    r = straight(flow_pipe(q, segments=n))
    s = np.asarray(model.arc_length)
    k = np.pi / length
    l0 = length / n
    mdot = 1000.0 * q
    speed = q / (np.pi / 4 * 0.08**2)
    amp = 1e-4  # small: the continuum formula is linear in the deflection
    bent = r.at[:, 2].add(amp * np.sin(k * s))
    f = np.asarray(internal_flow_forces(model, bent, jnp.zeros_like(r)))
    expected = mdot * speed * amp * k**2 * np.sin(k * s) * l0  # -M U^2 w'' l0
    np.testing.assert_allclose(f[1:-1, 2], expected[1:-1], rtol=0, atol=2e-3 * expected.max())
    v = jnp.zeros_like(r).at[:, 2].set(np.sin(k * s))
    f = np.asarray(internal_flow_forces(model, r, v))
    expected = -2.0 * mdot * k * np.cos(k * s) * l0  # -2 M U dw'/dt l0
    np.testing.assert_allclose(
        f[1:-1, 2], expected[1:-1], rtol=0, atol=2e-3 * np.abs(expected).max()
    )


def test_the_flowing_switch_skips_only_zero_forces():
    """A model built without flow (``fluid.flowing`` false) leaves the internal-flow forces
    out; with a zero flow rate they are zero, so the node forces are the same as with the
    switch on. A flow rate set afterwards without the switch is refused by name."""
    from vivjax._model import check_switches, with_switches
    from vivjax._physics.dynamics import node_forces
    from vivjax._solvers.simulate import simulate

    _, model, _ = model_from(flow_pipe(0.0))
    assert not model.fluid.flowing
    r = straight(flow_pipe(0.0))
    r = r.at[:, 2].add(0.01 * np.sin(np.linspace(0.0, np.pi, r.shape[0])))
    v = jnp.asarray(np.random.default_rng(0).normal(size=r.shape))
    ls = model.lift_model.initial_state(model.n_segments)
    on = with_switches(model, flowing=True)
    assert on.fluid.flowing and not on.section.damped
    off_f = np.asarray(node_forces(model, 0.0, r, v, ls)[0])
    on_f = np.asarray(node_forces(on, 0.0, r, v, ls)[0])
    np.testing.assert_allclose(off_f, on_f, rtol=0, atol=1e-12 * np.abs(on_f).max())
    check_switches(model)
    flowing = eqx.tree_at(lambda m: m.fluid.flow_rate, model, jnp.asarray(0.02))
    with pytest.raises(
        ValueError, match=r"fluid\.flow_rate = 0\.02 m3/s in .*fluid\.flowing false"
    ):
        simulate(flowing, initial_state(flowing, r), 0.1, 0.1)
    check_switches(with_switches(flowing, flowing=True))
    undamped = eqx.tree_at(
        lambda m: m.section.axial_damping, model, jnp.full(model.n_segments, 5.0)
    )
    assert not model.section.damped
    with pytest.raises(
        ValueError,
        match=r"section\.axial_damping = 5 N s \(largest entry\) "
        r".*section\.damped false",
    ):
        check_switches(undamped)


def _total_fluid_force(model, t, r):
    from vivjax._physics.dynamics import node_forces

    ls = model.lift_model.initial_state(model.n_segments)
    f, _, _ = node_forces(model, t, r, jnp.zeros_like(r), ls)
    return np.asarray(jnp.sum(f, axis=0))


def test_user_current_field_drives_the_drag():
    from vivjax._physics.current import FieldCurrent

    text = fixed_segment("none")
    _, model, _ = model_from(text)
    r = straight(text)
    weight = _total_fluid_force(
        eqx.tree_at(lambda m: m.environment.current.speeds, model, jnp.zeros(1)), 0.0, r
    )

    def carriage(t, x):  # a towing carriage accelerating from rest
        speed = 1.5 * jnp.tanh(t / 4.0)
        return jnp.stack([speed, 0.0 * speed, 0.0 * speed]) * jnp.ones_like(x)

    field = FieldCurrent(fn=carriage, ramp=jnp.asarray(0.0))
    m = eqx.tree_at(lambda m: m.environment.current, model, field)
    for t in (0.5, 2.0, 8.0):
        speed = 1.5 * np.tanh(t / 4.0)
        accel = 1.5 / 4.0 / np.cosh(t / 4.0) ** 2
        f = _total_fluid_force(m, t, r) - weight
        drag = 0.5 * RHO * CD * D * L * speed**2
        froude_krylov = RHO * np.pi / 4 * D**2 * L * (1 + 1.0) * accel  # CM = 1
        assert f[0] == pytest.approx(drag + froude_krylov, rel=1e-10)


def test_waves_load_a_fixed_segment():
    from vivjax._physics.waves import AiryWaves

    text = fixed_segment("none").replace("surface_speed = 1.0", "surface_speed = 0.0")
    _, model, _ = model_from(text)
    r = straight(text)
    waves = AiryWaves(height=2.0, period=6.0, heading=0.0, depth=100.0, gravity=9.81)
    m = eqx.tree_at(lambda m: m.environment.waves, model, waves)
    still = _total_fluid_force(model, 0.0, r)
    mid = jnp.asarray([[0.0, L / 2, -10.0]])
    for t in (0.0, 1.3, 4.1):
        u = np.asarray(waves.velocity(t, mid))[0]
        a = np.asarray(waves.acceleration(t, mid))[0]
        un, an = u * [1, 0, 1], a * [1, 0, 1]  # normal to a segment along y
        expected = (
            0.5 * RHO * CD * D * L * np.linalg.norm(un) * un + RHO * np.pi / 4 * D**2 * L * 2.0 * an
        )
        np.testing.assert_allclose(
            _total_fluid_force(m, t, r) - still, expected, rtol=1e-10, atol=1e-9
        )


def test_inclination_and_aspect_ratio_reach_the_drag():
    import jax

    from vivjax._physics.coefficients import aspect_ratio_factor
    from vivjax._physics.hydrodynamics import flow_inclination

    np.testing.assert_allclose(
        flow_inclination(jnp.asarray([1.0, 1.0, 0.0, 0.0]), jnp.asarray([0.0, 1.0, 1.0, 0.0])),
        [0.0, 45.0, 90.0, 0.0],
    )
    # finite gradients where there is no flow (the jnp.where guard)
    grad = jax.grad(flow_inclination, argnums=(0, 1))(0.0, 0.0)
    assert np.all(np.isfinite(grad))
    text = fixed_segment("none")
    _, model, _ = model_from(text)
    _, short, _ = model_from(
        text.replace("[hydrodynamics]", '[hydrodynamics]\naspect_ratio = "subcritical"')
    )
    r = straight(text)
    f, fs = _total_fluid_force(model, 0.0, r), _total_fluid_force(short, 0.0, r)
    # L/D = 20: the subcritical factor 0.74 (DNV-RP-C205 via MSS cylinderDrag.m;
    # docs/references.md#finite-length-drag-factor)
    assert float(aspect_ratio_factor(L / D, "subcritical")) == pytest.approx(0.74, abs=1e-12)
    assert fs[0] == pytest.approx(0.74 * f[0], rel=1e-12)
