"""Tension-only segments going slack and snapping taut; seabed contact."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.dynamics import mechanical_energy
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax.post._quantities import batched_dynamic_results

from cases import AIR
from support import model_from, statics_from, straight

G = 9.81


def slack_chain():
    """A 2 m tension-only cable hanging from a pin, its free end 1 m below the pin: slack."""
    return (
        AIR.format(g=G)
        + """
[riser]
length = 2.0
segments = 1
outer_diameter = 0.02
mass_per_length = 1.0
axial_stiffness = 1.0e5
bending_stiffness = 0.0
tension_only = true
[riser.bottom]
position = [0.0, 0.0, -11.0]
condition = "free"
[riser.top]
position = [0.0, 0.0, -10.0]
condition = "pinned"
"""
    )


@pytest.mark.slow
def test_slack_then_taut():
    text = slack_chain()
    _, model, _ = model_from(text)
    y0 = initial_state(model, straight(text))
    ts = jnp.linspace(0.01, 1.2, 120)
    sol = eqx.filter_jit(solve_dynamics)(
        model, y0, 0.0, ts[-1], ts, rtol=1e-10, atol=1e-12, max_steps=1_000_000
    )
    z = np.asarray(sol.ys.position[:, 0, 2])
    res = batched_dynamic_results(model, ts, sol.ys.position, sol.ys.velocity, sol.ys.lift)
    tension = np.asarray(res["wall_tension"][:, 0])
    t = np.asarray(ts)
    # free fall until the cable is taut: the end falls 1 m, to 2 m below the pin
    t_taut = np.sqrt(2 * 1.0 / G)
    slack = t < t_taut - 0.01
    np.testing.assert_allclose(z[slack], -11.0 - 0.5 * G * t[slack] ** 2, rtol=0, atol=1e-8)
    assert np.all(tension[slack] == 0.0)
    # it snaps taut, bounces back up, and the cable never pushes
    assert tension.max() > 10 * G  # far above the static weight share
    assert np.all(tension >= 0.0)
    assert z.min() < -12.0 and z[-1] > z.min()
    energy = jax.vmap(lambda r, v: mechanical_energy(model, r, v))(sol.ys.position, sol.ys.velocity)
    e0 = mechanical_energy(model, y0.position, y0.velocity)
    scale = 1.0 * G * 1.0  # the energy the fall releases: the free node (1 kg) falls 1 m
    assert float(jnp.max(jnp.abs(energy - e0))) / scale < 1e-6


def test_riser_resting_on_the_seabed():
    """A pipe pinned at both ends on the seabed sinks into it by w / k between the ends."""
    k = 2.0e5
    text = f"""
[environment]
water_depth = 100.0
[environment.seabed]
stiffness = {k}
[riser]
length = 100.0
segments = 20
outer_diameter = 0.3
inner_diameter = 0.25
bending_stiffness = 1.0e4
[riser.bottom]
position = [0.0, 0.0, -100.0]
[riser.top]
position = [100.0, 0.0, -100.0]
"""
    out = statics_from(text)
    a_o, a_w = np.pi / 4 * 0.3**2, np.pi / 4 * (0.3**2 - 0.25**2)
    w = (7850.0 * a_w - 1025.0 * a_o) * G
    z = out.results["position"][:, 2]
    mid = slice(5, -5)  # away from the pinned ends, where bending holds the pipe up
    np.testing.assert_allclose(-100.0 - z[mid], w / k, rtol=1e-6)
