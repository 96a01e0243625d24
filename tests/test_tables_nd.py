"""Tensor-product PCHIP of 2-D and 3-D coefficient tables (vivjax._physics.interpolation):
exact at nodes, C1 across grid lines along every axis, shape-preserving along every axis,
gradients in values and query against central differences, clear errors."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax import CoefficientTable

EXACT_ATOL = 1e-12  # interpolant against the data at the nodes
C1_OFFSET = 1e-7  # distance either side of a grid line (log10 Re, or the axis coordinate)
C1_RTOL = 1e-4  # left/right derivative mismatch, relative to the derivative scale
MONOTONE_ATOL = 1e-12  # rounding allowed in a monotone sequence and in the bounds
FD_STEP = 1e-6
FD_RTOL = 1e-6
FD_ATOL = 1e-9

RE = np.array([1e4, 5e4, 2e5, 1e6, 4e6])
AMP = np.array([0.0, 0.2, 0.45, 0.8, 1.2])
FREQ = np.array([0.1, 0.15, 0.2, 0.3])
KEYS = {"amplitude_ratio": AMP, "frequency_ratio": FREQ}


def table(axes, values):
    grids = [RE] + [KEYS[a] for a in axes[1:]]
    return CoefficientTable(axes, grids, values, "test data", "drag_normal")


@pytest.fixture(scope="module")
def t2():
    rng = np.random.default_rng(2)
    return table(("reynolds", "amplitude_ratio"), 0.5 + rng.random((5, 5)))


@pytest.fixture(scope="module")
def t3():
    rng = np.random.default_rng(3)
    return table(("reynolds", "amplitude_ratio", "frequency_ratio"), 0.5 + rng.random((5, 5, 4)))


def call(tab, x):
    """Evaluate at coordinates x = (log10 Re, A/D[, f_hat]) (vector or batch)."""
    x = jnp.asarray(x)
    kw = {a: x[..., k + 1] for k, a in enumerate(tab.axes[1:])}
    return tab(10.0 ** x[..., 0], **kw)


_COMPILED = {}
BATCH = 256  # queries per compiled call: every test pads to it, so each table compiles once


def value_and_grad(tab, pts):
    """Values and query gradients at points (P, ndim), from one compiled function per table."""
    pts = np.asarray(pts, dtype=float)
    if id(tab) not in _COMPILED:
        _COMPILED[id(tab)] = jax.jit(jax.vmap(jax.value_and_grad(lambda x: call(tab, x))))
    n = pts.shape[0]
    pad = -n % BATCH
    full = np.concatenate([pts, np.repeat(pts[:1], pad, axis=0)]) if pad else pts
    out = [_COMPILED[id(tab)](jnp.asarray(full[i : i + BATCH])) for i in range(0, len(full), BATCH)]
    v = np.concatenate([np.asarray(o[0]) for o in out])[:n]
    g = np.concatenate([np.asarray(o[1]) for o in out])[:n]
    return v, g


def grid_points(tab):
    coords = [np.log10(RE)] + [KEYS[a] for a in tab.axes[1:]]
    mesh = np.meshgrid(*coords, indexing="ij")
    return np.stack(mesh, axis=-1), coords


@pytest.mark.parametrize("which", ["t2", "t3"])
def test_exact_at_nodes(which, request):
    tab = request.getfixturevalue(which)
    pts, _ = grid_points(tab)
    got, _ = value_and_grad(tab, pts.reshape(-1, pts.shape[-1]))
    np.testing.assert_allclose(got.reshape(tab.values.shape), tab.values, rtol=0, atol=EXACT_ATOL)


@pytest.mark.parametrize("which", ["t2", "t3"])
def test_c1_across_grid_lines_along_each_axis(which, request):
    """At every grid line of each axis (interior and ends), the derivative along that axis
    from the left equals the one from the right; the other coordinates are off the grid."""
    tab = request.getfixturevalue(which)
    _, coords = grid_points(tab)
    ndim = len(coords)
    rng = np.random.default_rng(5)
    pairs, where = [], []
    for axis in range(ndim):
        for node in coords[axis]:
            base = np.array([rng.uniform(c[0], c[-1]) for c in coords])
            left, right = base.copy(), base.copy()
            left[axis] = node - C1_OFFSET
            right[axis] = node + C1_OFFSET
            pairs += [left, right]
            where.append((axis, node))
    _, grads = value_and_grad(tab, np.stack(pairs))
    for j, (axis, node) in enumerate(where):
        g = grads[2 * j : 2 * j + 2, axis]
        scale = np.ptp(np.asarray(tab.values)) / np.min(np.diff(coords[axis]))
        assert abs(g[0] - g[1]) < C1_RTOL * scale, (axis, node, g)


def monotone_table(axes, shape, seed):
    """Values increasing along every axis, not separable: the sum of an increasing
    sequence along each axis plus the product of positive increasing sequences."""
    rng = np.random.default_rng(seed)
    values, product = np.zeros(shape), np.ones(shape)
    for axis, n in enumerate(shape):
        bcast = [1] * len(shape)
        bcast[axis] = n
        values = values + np.cumsum(rng.random(n)).reshape(bcast)
        product = product * np.cumsum(rng.random(n)).reshape(bcast)
    return table(axes, values + product)


@pytest.mark.parametrize(
    "axes", [("reynolds", "amplitude_ratio"), ("reynolds", "amplitude_ratio", "frequency_ratio")]
)
def test_shape_preserving_on_grid_lines(axes):
    """Monotone data stay monotone along each axis on every grid line, with no overshoot
    of the line's data; off the grid lines the result stays within the table's range."""
    shape = (5, 5, 4)[: len(axes)]
    tab = monotone_table(axes, shape, seed=len(axes))
    _, coords = grid_points(tab)
    values = np.asarray(tab.values)

    def f(x):
        return value_and_grad(tab, x)[0]

    fine = 201
    for axis in range(len(axes)):
        others = [range(len(c)) for k, c in enumerate(coords) if k != axis]
        for idx in np.ndindex(*[len(o) for o in others]):
            line = np.empty((fine, len(axes)))
            it = iter(idx)
            for k, c in enumerate(coords):
                line[:, k] = np.linspace(c[0], c[-1], fine) if k == axis else c[next(it)]
            got = np.asarray(f(jnp.asarray(line)))
            data = np.moveaxis(values, axis, -1)[idx]
            assert np.all(np.diff(got) >= -MONOTONE_ATOL), (axis, idx)
            assert got.min() >= data.min() - MONOTONE_ATOL
            assert got.max() <= data.max() + MONOTONE_ATOL
    rng = np.random.default_rng(0)
    pts = np.stack([rng.uniform(c[0], c[-1], 2000) for c in coords], axis=-1)
    got = np.asarray(f(jnp.asarray(pts)))
    assert got.min() >= values.min() - MONOTONE_ATOL
    assert got.max() <= values.max() + MONOTONE_ATOL


@pytest.mark.parametrize("which", ["t2", "t3"])
def test_gradients_match_central_differences(which, request):
    tab = request.getfixturevalue(which)
    _, coords = grid_points(tab)
    rng = np.random.default_rng(7)
    pts = np.stack([rng.uniform(c[0], c[-1], 3) for c in coords], axis=-1)
    weights = jnp.asarray(rng.random(3))

    def loss(values, x):
        t = CoefficientTable(tab.axes, tab.grids, values, "x", "drag_normal")
        return jnp.sum(weights * jax.vmap(lambda p: call(t, p))(x))

    vg = jax.jit(jax.value_and_grad(loss, argnums=(0, 1)))
    gv, gx = vg(tab.values, jnp.asarray(pts))[1]

    def f(values, x):
        return vg(values, x)[0]

    v0 = np.asarray(tab.values)
    for flat in rng.choice(v0.size, 6, replace=False):
        e = np.zeros(v0.size)
        e[flat] = FD_STEP
        e = e.reshape(v0.shape)
        fd = (f(v0 + e, pts) - f(v0 - e, pts)) / (2 * FD_STEP)
        np.testing.assert_allclose(gv.reshape(-1)[flat], fd, rtol=FD_RTOL, atol=FD_ATOL)
    for i in range(pts.shape[0]):
        for k in range(pts.shape[1]):
            e = np.zeros_like(pts)
            e[i, k] = FD_STEP
            fd = (f(v0, pts + e) - f(v0, pts - e)) / (2 * FD_STEP)
            np.testing.assert_allclose(gx[i, k], fd, rtol=FD_RTOL, atol=FD_ATOL)


def test_clamped_beyond_ends_with_zero_finite_gradients(t3):
    values = np.asarray(t3.values)
    x = jnp.array([[2.0, -1.0, 0.0], [8.0, 5.0, 1.0], [np.log10(RE[2]), 0.2, 0.05]])
    got, g = value_and_grad(t3, x)
    np.testing.assert_allclose(
        got, [values[0, 0, 0], values[-1, -1, -1], values[2, 1, 0]], rtol=0, atol=EXACT_ATOL
    )
    assert np.all(np.isfinite(g))
    np.testing.assert_allclose(g[:2], 0.0, atol=EXACT_ATOL)
    np.testing.assert_allclose(g[2, 2], 0.0, atol=EXACT_ATOL)
    gv = jax.jit(jax.grad(lambda t: jnp.sum(jax.vmap(lambda p: call(t, p))(x))))(t3).values
    assert np.all(np.isfinite(gv))


def test_one_point_axis_is_constant():
    rng = np.random.default_rng(1)
    v = 0.5 + rng.random((5, 1, 4))
    tab = CoefficientTable(
        ("reynolds", "amplitude_ratio", "frequency_ratio"), (RE, [0.3], FREQ), v, "x", "drag_normal"
    )
    a = tab(2e5, amplitude_ratio=0.0, frequency_ratio=0.2)
    b = tab(2e5, amplitude_ratio=0.9, frequency_ratio=0.2)
    np.testing.assert_allclose(a, v[2, 0, 2], atol=EXACT_ATOL)
    np.testing.assert_allclose(b, a, atol=EXACT_ATOL)
    g = jax.jit(jax.grad(lambda q: tab(1.3e5, amplitude_ratio=q[0], frequency_ratio=q[1])))(
        jnp.array([0.4, 0.17])
    )
    assert np.all(np.isfinite(g)) and g[0] == 0.0


@pytest.mark.parametrize(
    "grids, values, match",
    [
        ((RE, AMP), np.ones((5, 4)), r"'drag_normal'.*shape \(5, 4\).*\(5, 5\)"),
        ((RE, AMP[::-1]), np.ones((5, 5)), r"'drag_normal'.*'amplitude_ratio'.*increasing"),
        (
            (RE, np.r_[AMP[:4], np.nan]),
            np.ones((5, 5)),
            r"'drag_normal'.*'amplitude_ratio'.*finite",
        ),
        ((RE, AMP), np.where(np.eye(5) > 0, np.nan, 1.0), r"'drag_normal'.*finite"),
    ],
)
def test_mis_shaped_tables_raise(grids, values, match):
    with pytest.raises(ValueError, match=match):
        CoefficientTable(("reynolds", "amplitude_ratio"), grids, values, "x", "drag_normal")
