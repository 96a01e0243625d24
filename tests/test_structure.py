"""The closed-form structural forces against jax.grad of the strain energy and the
Rayleigh dissipation function they are derived from (docs/theory.md)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.structure import cross, damping_forces, strain_energy, structural_forces

from cases import AIR
from support import model_from

# Ends: free/pinned, a clamped bottom, a clamped top, both clamped.
ENDS = {
    "pinned": ('condition = "pinned"', 'condition = "pinned"'),
    "clamped bottom": (
        'condition = "clamped"\ndirection = [0.6, 0.0, 0.8]',
        'condition = "pinned"',
    ),
    "clamped top": ('condition = "pinned"', 'condition = "clamped"\ndirection = [0.0, 0.6, 0.8]'),
    "both clamped": (
        'condition = "clamped"\ndirection = [0.0, 0.0, 1.0]',
        'condition = "clamped"\ndirection = [0.0, 0.0, 1.0]',
    ),
}


def _model(ends, tension_only=False, segments=7):
    bottom, top = ENDS[ends]
    return model_from(
        AIR.format(g=9.81)
        + f"""
[riser]
length = 12.0
segments = {segments}
outer_diameter = 0.1
mass_per_length = 3.0
axial_stiffness = 2.0e6
bending_stiffness = 40.0
axial_damping_ratio = 0.05
bending_damping_ratio = 0.2
tension_only = {str(tension_only).lower()}
[riser.bottom]
position = [0.0, 0.0, -20.0]
{bottom}
[riser.top]
position = [1.0, 0.5, -9.0]
{top}
"""
    )[1]


def _disturbed(model, seed):
    """Positions far from any straight line, 10% longer than the riser on average (with
    several segments, some stretched and some compressed), and random velocities."""
    rng = np.random.default_rng(seed)
    n = model.arc_length.shape[0]
    s = np.asarray(model.arc_length) / float(model.arc_length[-1])
    chord = np.array([1.0, 0.5, 11.0])
    r = np.array([0.0, 0.0, -20.0]) + s[:, None] * 1.1 * 12.0 * chord / np.linalg.norm(chord)
    r = r + rng.normal(scale=0.4, size=(n, 3))
    return jnp.asarray(r), jnp.asarray(rng.normal(scale=2.0, size=(n, 3)))


CASES = [(ends, tension_only, 7) for ends in ENDS for tension_only in (False, True)] + [
    ("pinned", False, 1),
    ("pinned", True, 1),
]  # one segment: no joint


@pytest.mark.parametrize(("ends", "tension_only", "segments"), CASES)
def test_structural_forces_are_the_energy_gradients(ends, tension_only, segments):
    model = _model(ends, tension_only, segments)
    assert model.section.damped
    for seed in range(3):
        r, v = _disturbed(model, seed)
        elastic = -jax.grad(strain_energy, argnums=1)(model, r)
        damping = damping_forces(model, r, v)  # -jax.grad of the dissipation, jvp inside
        scale = float(jnp.max(jnp.abs(elastic)))
        assert scale > 1.0  # the elastic forces are not trivially zero (N)
        np.testing.assert_allclose(structural_forces(model, r), elastic, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(
            structural_forces(model, r, v), elastic + damping, rtol=0, atol=1e-12 * scale
        )
        # the damping part is far above round-off, so it is checked too
        assert float(jnp.max(jnp.abs(damping))) > 1e-6 * scale


@pytest.mark.slow
def test_structural_forces_derivative_matches_energy_hessian():
    """Reverse mode through the closed form gives the (symmetric) stiffness matrix."""
    model = _model("clamped bottom")
    r, _ = _disturbed(model, 4)
    flat = r.ravel()
    k_closed = -jax.jacrev(lambda x: structural_forces(model, x.reshape(r.shape)).ravel())(flat)
    k_energy = jax.hessian(lambda x: strain_energy(model, x.reshape(r.shape)))(flat)
    np.testing.assert_allclose(
        k_closed, k_energy, rtol=0, atol=1e-10 * float(jnp.max(jnp.abs(k_energy)))
    )


def test_cross_is_the_vector_product():
    """Against NumPy's cross product, and its defining identities: orthogonal to both
    factors, antisymmetric, e_x x e_y = e_z."""
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(2, 7, 3))
    c = np.asarray(cross(jnp.asarray(a), jnp.asarray(b)))
    np.testing.assert_allclose(c, np.cross(a, b), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.sum(c * a, axis=-1), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.sum(c * b, axis=-1), 0.0, atol=1e-14)
    np.testing.assert_array_equal(np.asarray(cross(jnp.asarray(b), jnp.asarray(a))), -c)
    np.testing.assert_array_equal(np.asarray(cross(jnp.eye(3)[0], jnp.eye(3)[1])), [0, 0, 1])
