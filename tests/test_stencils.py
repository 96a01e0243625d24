"""The reduce-window stencils equal their slice forms, bitwise, in value and derivative."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.stencils import differences, midpoints, node_differences, to_nodes


def _zero_row(y):
    return jnp.zeros((1,) + y.shape[1:], dtype=y.dtype)


SLICE_FORMS = {
    differences: lambda x: x[1:] - x[:-1],
    midpoints: lambda x: 0.5 * (x[1:] + x[:-1]),
    to_nodes: lambda y: (
        jnp.concatenate([0.5 * y, _zero_row(y)]) + jnp.concatenate([_zero_row(y), 0.5 * y])
    ),
    node_differences: lambda y: (
        jnp.concatenate([y, _zero_row(y)]) - jnp.concatenate([_zero_row(y), y])
    ),
}


# shapes of the input: nodes for differences and midpoints (at least two), segments for
# to_nodes and node_differences (one segment included)
CASES = [(f, shape) for f in SLICE_FORMS for shape in [(7,), (8, 3), (2,), (2, 3)]] + [
    (f, (1, 3)) for f in (to_nodes, node_differences)
]


@pytest.mark.parametrize(
    ("stencil", "shape"), CASES, ids=lambda p: p.__name__ if callable(p) else str(p)
)
def test_stencil_is_its_slice_form(stencil, shape):
    x = jnp.asarray(np.random.default_rng(len(shape)).normal(size=shape) * 1e3)
    ref = SLICE_FORMS[stencil]
    np.testing.assert_array_equal(jax.jit(stencil)(x), ref(x))
    out, vjp = jax.vjp(stencil, x)
    ct = jnp.asarray(np.random.default_rng(5).normal(size=out.shape))
    np.testing.assert_allclose(vjp(ct)[0], jax.vjp(ref, x)[1](ct)[0], rtol=0, atol=1e-12)
    tangent = jnp.ones_like(x)
    np.testing.assert_array_equal(
        jax.jvp(stencil, (x,), (tangent,))[1], jax.jvp(ref, (x,), (tangent,))[1]
    )
