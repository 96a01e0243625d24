"""The structured node mass (Woodbury solve) against the dense matrices it stands for."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._model import Boundary
from vivjax._physics.node_mass import NodeMass


def _random_mass(key, nodes=7, zero_ends=False):
    k1, k2, k3 = jax.random.split(key, 3)
    t = jax.random.normal(k1, (nodes - 1, 3))
    t = t / jnp.linalg.norm(t, axis=-1, keepdims=True)
    b = jax.random.uniform(k2, (nodes - 1,), minval=0.5, maxval=3.0)
    if zero_ends:  # dry end segments: no added mass
        b = b.at[0].set(0.0).at[-1].set(0.0)
    m = jax.random.uniform(k3, (nodes,), minval=0.1, maxval=2.0)
    b_left = jnp.concatenate([jnp.zeros(1), b])
    b_right = jnp.concatenate([b, jnp.zeros(1)])
    return NodeMass(scalar=m + b_left + b_right, coefficient=b, tangent=t)


def _dense_reference(mass: NodeMass):
    """M_i = m_i I + b_{i-1} (I - t t^T) + b_i (I - t t^T), written out term by term."""
    n = mass.scalar.shape[0]
    eye = np.eye(3)
    b = np.asarray(mass.coefficient)
    t = np.asarray(mass.tangent)
    m = np.asarray(mass.scalar).copy()
    out = np.zeros((n, 3, 3))
    for s in range(n - 1):
        m[s] -= b[s]
        m[s + 1] -= b[s]
    for i in range(n):
        out[i] = m[i] * eye
        for s in (i - 1, i):
            if 0 <= s < n - 1:
                out[i] += b[s] * (eye - np.outer(t[s], t[s]))
    return out


@pytest.mark.parametrize("zero_ends", [False, True])
def test_dense_matches_the_added_mass_formula(zero_ends):
    mass = _random_mass(jax.random.PRNGKey(0), zero_ends=zero_ends)
    np.testing.assert_allclose(mass.dense(), _dense_reference(mass), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("zero_ends", [False, True])
def test_solve_inverts_the_dense_matrices(zero_ends):
    mass = _random_mass(jax.random.PRNGKey(1), zero_ends=zero_ends)
    f = jax.random.normal(jax.random.PRNGKey(2), mass.scalar.shape + (3,))
    x = mass.solve(f)
    np.testing.assert_allclose(
        x, jnp.linalg.solve(mass.dense(), f[..., None])[..., 0], rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(mass.matvec(x), f, rtol=1e-12, atol=1e-12)


def test_solve_with_parallel_tangents():
    """A straight riser: t1 = t2, the 2x2 system is at its most ill-conditioned (det =
    a (a - b1 - b2) = a m)."""
    nodes = 5
    t = jnp.tile(jnp.array([[0.0, 0.6, 0.8]]), (nodes - 1, 1))
    b = jnp.full(nodes - 1, 40.0)
    m = jnp.full(nodes, 1e-3)
    a = m + jnp.concatenate([jnp.zeros(1), b]) + jnp.concatenate([b, jnp.zeros(1)])
    mass = NodeMass(scalar=a, coefficient=b, tangent=t)
    f = jnp.arange(3.0 * nodes).reshape(nodes, 3)
    x = mass.solve(f)
    # along t the mass is m_i alone, across it m_i + the added mass
    along = jnp.sum(f * t[0], axis=-1) / m
    np.testing.assert_allclose(jnp.sum(x * t[0], axis=-1), along, rtol=1e-9)
    np.testing.assert_allclose(mass.matvec(x), f, rtol=1e-9, atol=1e-9)


def test_partly_prescribed_node_is_rejected():
    fixed = np.zeros((3, 3), dtype=bool)
    fixed[0] = True
    fixed[2, 2] = True
    z = jnp.zeros((3, 3))
    with pytest.raises(ValueError, match=r"nodes \[2\] are prescribed in some axes only"):
        Boundary(
            fixed=jnp.asarray(fixed),
            anchor=z,
            bottom_motion=None,
            top_motion=None,
            bottom_clamp_direction=jnp.zeros(3),
            top_clamp_direction=jnp.zeros(3),
            support_stiffness=z,
            support_damping=z,
            support_anchor=z,
            point_loads=z,
        )


def test_solve_derivatives_match_finite_differences():
    """The hand-written JVP (dx = M^-1 (df - dM x)) against central differences of the
    solve in every input, in forward and reverse mode."""
    mass = _random_mass(jax.random.PRNGKey(3), zero_ends=True)
    f = jax.random.normal(jax.random.PRNGKey(4), mass.scalar.shape + (3,))
    w = jax.random.normal(jax.random.PRNGKey(5), f.shape)

    def loss(a, b, t, f):
        return jnp.sum(w * NodeMass(scalar=a, coefficient=b, tangent=t).solve(f))

    args = (mass.scalar, mass.coefficient, mass.tangent, f)
    grads = jax.grad(loss, argnums=(0, 1, 2, 3))(*args)
    keys = jax.random.split(jax.random.PRNGKey(6), 4)
    dirs = [jax.random.normal(k, x.shape) for k, x in zip(keys, args, strict=True)]
    h = 1e-6
    plus = [x + h * d for x, d in zip(args, dirs, strict=True)]
    minus = [x - h * d for x, d in zip(args, dirs, strict=True)]
    fd = (loss(*plus) - loss(*minus)) / (2 * h)
    reverse = sum(jnp.sum(g * d) for g, d in zip(grads, dirs, strict=True))
    forward = jax.jvp(loss, args, tuple(dirs))[1]
    np.testing.assert_allclose(reverse, fd, rtol=1e-7)
    np.testing.assert_allclose(forward, fd, rtol=1e-7)
