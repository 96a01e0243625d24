"""Tests of the hydrodynamic coefficient tables (vivjax._physics.coefficients,
vivjax._io.tables)."""

import math

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax import (
    CoefficientTable,
    ConstantCoefficient,
    aspect_ratio_factor,
    builtin_table,
    load_table,
    resolve_coefficient,
    save_table_csv,
    save_tables,
)

# Tolerances. Table values are reproduced to rounding; finite differences use central
# steps whose truncation error is far below FD_RTOL.
EXACT_ATOL = 1e-12  # interpolant against the data at grid points
FD_STEP = 1e-6  # central-difference step (relative for Re, absolute for values)
FD_RTOL = 1e-6  # gradient against finite differences, relative to the gradient scale
FD_ATOL = 1e-9
C1_OFFSET = 1e-9  # distance in log10(Re) either side of a grid point
C1_ATOL = 1e-6  # left/right derivative mismatch allowed (second derivative * offset)
CONTINUITY_ATOL = 1e-8  # left/right value mismatch allowed
LINEAR_FIT_ATOL = 0.01  # built-in curves against the published piecewise forms

# DNV-RP-C205 smooth-cylinder drag, transcribed independently from
# docs/references.md#dnv-smooth-drag.
DNV_SMOOTH = [
    (1.021e4, 1.208), (2.443e4, 1.208), (6.088e4, 1.211), (1.181e5, 1.211),
    (1.493e5, 1.211), (2.147e5, 1.212), (2.309e5, 1.201), (2.716e5, 1.169),
    (2.971e5, 1.112), (3.253e5, 1.009), (3.619e5, 0.894), (4.098e5, 0.709),
    (4.753e5, 0.532), (5.247e5, 0.408), (5.789e5, 0.327), (6.383e5, 0.284),
    (7.440e5, 0.297), (8.532e5, 0.323), (1.069e6, 0.389), (1.393e6, 0.470),
    (1.832e6, 0.539), (2.258e6, 0.584), (2.899e6, 0.629), (3.663e6, 0.648),
    (4.937e6, 0.678),
]  # fmt: skip


@pytest.fixture(scope="module")
def dnv():
    return builtin_table("drag_normal", "dnv_smooth")


@pytest.fixture(scope="module")
def generic():
    """A 1-D table with generic (no flat, no symmetric) data, for gradient checks."""
    re = np.array([1e3, 4e3, 2e4, 1e5, 3e5, 1e6, 5e6])
    cd = np.array([1.3, 1.1, 1.25, 0.9, 0.4, 0.55, 0.7])
    return CoefficientTable(("reynolds",), (re,), cd, "test data", "drag_normal")


@pytest.fixture(scope="module")
def table2d():
    re = np.array([1e4, 1e5, 3e5, 1e6, 4e6])
    rough = np.array([0.0, 1e-3, 5e-3, 2e-2])
    rng = np.random.default_rng(0)
    values = 0.5 + rng.random((re.size, rough.size))
    return CoefficientTable(("reynolds", "roughness"), (re, rough), values, "test", "drag_normal")


def test_exact_at_grid_points(dnv, generic):
    for table in (dnv, generic):
        got = table(table.grids[0])
        np.testing.assert_allclose(got, table.values, rtol=0, atol=EXACT_ATOL)


def test_dnv_smooth_reproduces_references(dnv):
    re, cd = np.array(DNV_SMOOTH).T
    np.testing.assert_array_equal(np.asarray(dnv.grids[0]), re)
    np.testing.assert_allclose(dnv(jnp.asarray(re)), cd, rtol=0, atol=EXACT_ATOL)
    assert "DNV-RP-C205" in dnv.source and "cylinderDrag.m" in dnv.source


def test_dnv_smooth_no_overshoot(dnv):
    """Shape preservation: in every cell the curve stays between its two data values."""
    re, cd = np.array(DNV_SMOOTH).T
    for i in range(re.size - 1):
        q = np.logspace(np.log10(re[i]), np.log10(re[i + 1]), 41)
        v = np.asarray(dnv(jnp.asarray(q)))
        assert v.min() >= min(cd[i], cd[i + 1]) - EXACT_ATOL
        assert v.max() <= max(cd[i], cd[i + 1]) + EXACT_ATOL


def _derivative_log(table):
    return jax.jit(jax.grad(lambda log_re: table(10.0**log_re)))


@pytest.mark.parametrize("which", ["dnv", "generic"])
def test_c1_at_grid_points(which, request):
    table = request.getfixturevalue(which)
    value = jax.jit(lambda log_re: table(10.0**log_re))
    slope = _derivative_log(table)
    for log_re in np.log10(np.asarray(table.grids[0])):
        left, right = log_re - C1_OFFSET, log_re + C1_OFFSET
        assert abs(float(value(left)) - float(value(right))) < CONTINUITY_ATOL
        assert abs(float(slope(left)) - float(slope(right))) < C1_ATOL
    # The derivative at the ends matches the constant extrapolation (zero).
    ends = np.log10(np.asarray(table.grids[0])[[0, -1]])
    for log_re in ends:
        assert abs(float(slope(log_re - C1_OFFSET))) < C1_ATOL
        assert abs(float(slope(log_re + C1_OFFSET))) < C1_ATOL


def test_c1_check_detects_a_kink():
    """The C1 test above would catch a kink: linear interpolation fails it."""
    x = jnp.log10(jnp.array([1e4, 1e5, 1e6]))
    f = jnp.array([1.2, 0.5, 0.7])
    lin = jax.grad(lambda q: jnp.interp(q, x, f))
    assert abs(float(lin(5.0 - C1_OFFSET)) - float(lin(5.0 + C1_OFFSET))) > 100 * C1_ATOL


def test_gradient_values_matches_finite_differences(generic, dnv):
    for table, queries in ((generic, [2.5e3, 5e4, 2e5, 7e5, 2e6]), (dnv, [4.3e5, 8e5])):
        re = jnp.asarray(queries)

        @jax.jit
        def loss(values, table=table, re=re):
            return jnp.sum(eqx.tree_at(lambda t: t.values, table, values)(re) ** 2)

        grad = np.asarray(jax.grad(loss)(table.values))
        values = np.asarray(table.values)
        fd = np.empty_like(values)
        for i in range(values.size):
            e = np.zeros_like(values)
            e[i] = FD_STEP
            fd[i] = (loss(jnp.asarray(values + e)) - loss(jnp.asarray(values - e))) / (2 * FD_STEP)
        np.testing.assert_allclose(grad, fd, rtol=FD_RTOL, atol=FD_ATOL * np.max(np.abs(fd)))


def test_gradient_at_a_plateau_is_one_sided():
    """Where two neighbouring values are equal (a zero secant: plateaus, flat start tables)
    the Fritsch-Carlson slopes have a kink in the values: reverse mode returns one of the
    two one-sided derivatives, which differ, and central differences average them. Away
    from it the gradient is the derivative (checked against both sides)."""
    grid = jnp.asarray([1e4, 1e5, 1e6, 1e7])
    table = CoefficientTable(
        ("reynolds",), (grid,), jnp.asarray([1.0, 1.0, 0.8, 0.5]), "test", "drag_normal"
    )
    re = jnp.asarray([2e4, 3e5, 2e6])
    loss = jax.jit(lambda v: jnp.sum(eqx.tree_at(lambda t: t.values, table, v)(re) ** 2))
    values = np.asarray(table.values)
    grad = np.asarray(jax.grad(loss)(table.values))
    h = 1e-7
    for i in range(values.size):
        e = np.zeros_like(values)
        e[i] = h
        up = float(loss(jnp.asarray(values + e)) - loss(jnp.asarray(values))) / h
        down = float(loss(jnp.asarray(values)) - loss(jnp.asarray(values - e))) / h
        side = min(abs(grad[i] - up), abs(grad[i] - down))
        assert side < 1e-6 * abs(grad[i]), (i, grad[i], up, down)
        if i in (0, 1):  # the two ends of the zero secant: a kink
            assert abs(up - down) > 0.1 * abs(grad[i])
        else:
            assert abs(up - down) < 1e-6 * abs(grad[i])


def test_gradient_query_matches_finite_differences(generic, dnv):
    for table in (generic, dnv):
        grad = jax.jit(jax.vmap(jax.grad(lambda r, t=table: t(r))))
        re = np.array([2.5e3, 5e4, 2e5, 4.3e5, 7e5, 2e6])
        h = FD_STEP * re
        fd = (np.asarray(table(jnp.asarray(re + h))) - np.asarray(table(jnp.asarray(re - h)))) / (
            2 * h
        )
        got = np.asarray(grad(jnp.asarray(re)))
        np.testing.assert_allclose(got, fd, rtol=FD_RTOL, atol=FD_ATOL * np.max(np.abs(fd)))


def test_constant_extrapolation(dnv):
    re = jnp.array([0.0, -5.0, 1.0, 5e3, 1e7, 1e12, jnp.inf])
    expected = [1.208, 1.208, 1.208, 1.208, 0.678, 0.678, 0.678]
    np.testing.assert_allclose(dnv(re), expected, rtol=0, atol=EXACT_ATOL)


def test_no_nan_gradients_at_and_beyond_ends(dnv, table2d):
    re = jnp.array([0.0, -1.0, 1.0, 1.021e4, 4.937e6, 1e12, jnp.inf])
    d_re = jax.jit(jax.vmap(jax.grad(lambda r: dnv(r))))(re)
    assert np.all(np.isfinite(d_re))
    np.testing.assert_allclose(d_re, 0.0, rtol=0, atol=EXACT_ATOL)
    d_values = jax.jit(jax.grad(lambda t: jnp.sum(t(re))))(dnv).values
    assert np.all(np.isfinite(d_values))

    rough = jnp.array([0.0, 0.0, -1.0, 2e-2, 5e-3, 1.0])
    re2 = jnp.array([1e4, 0.0, 1e3, 4e6, 1e7, 1e5])

    def loss(table, re2, rough):
        return jnp.sum(table(re2, roughness=rough))

    d_table, d_re2, d_rough = jax.jit(jax.grad(loss, argnums=(0, 1, 2)))(table2d, re2, rough)
    for g in (d_table.values, *d_table.grids, d_re2, d_rough):
        assert np.all(np.isfinite(g))


def test_two_dimensional_table(table2d):
    re, rough = (np.asarray(g) for g in table2d.grids)
    rr, kk = np.meshgrid(re, rough, indexing="ij")
    got = table2d(jnp.asarray(rr), roughness=jnp.asarray(kk))
    np.testing.assert_allclose(got, table2d.values, rtol=0, atol=EXACT_ATOL)
    # PCHIP in roughness too, at every Re grid point: in the interior cell both node
    # slopes are the Fritsch-Carlson ones, which SciPy's PchipInterpolator computes
    # independently (the end slopes differ: vivjax sets them to zero).
    from scipy.interpolate import PchipInterpolator

    mid = 0.3 * rough[1] + 0.7 * rough[2]
    got = table2d(jnp.asarray(re), roughness=mid)
    expected = PchipInterpolator(rough, np.asarray(table2d.values), axis=1)(mid)
    np.testing.assert_allclose(got, expected, rtol=0, atol=EXACT_ATOL)
    # Clamped in roughness, and a scalar roughness broadcasts to the Re shape.
    np.testing.assert_allclose(
        table2d(jnp.asarray(re), roughness=1.0), table2d.values[:, -1], atol=EXACT_ATOL
    )
    with pytest.raises(ValueError, match="roughness"):
        table2d(jnp.asarray(re))


def test_one_and_two_point_grids():
    one = CoefficientTable(("reynolds",), ([1e5],), [0.9], "one", "drag_normal")
    np.testing.assert_allclose(one(jnp.array([0.0, 1e3, 1e5, 1e8])), 0.9, atol=EXACT_ATOL)
    assert np.all(np.isfinite(jax.grad(lambda r: one(r))(1e5)))
    two = CoefficientTable(("reynolds",), ([1e5, 1e6],), [1.2, 0.4], "two", "drag_normal")
    np.testing.assert_allclose(two(jnp.array([1e4, 1e5, 1e6, 1e7])), [1.2, 1.2, 0.4, 0.4])
    mid = float(two(math.sqrt(1e5 * 1e6)))
    assert 0.4 < mid < 1.2
    one_2d = CoefficientTable(
        ("reynolds", "roughness"), ([1e6], [0.0, 1e-2]), [[0.6, 1.0]], "x", "drag_normal"
    )
    np.testing.assert_allclose(one_2d(1e4, roughness=5e-3), 0.8, atol=EXACT_ATOL)


def test_constant_coefficient():
    c = ConstantCoefficient(1.1)
    out = c(jnp.ones((3, 2)), roughness=0.1)
    assert out.shape == (3, 2)
    np.testing.assert_allclose(out, 1.1)
    grad = jax.grad(lambda k: jnp.sum(k(jnp.ones(4))))(c)
    np.testing.assert_allclose(grad.value, 4.0)
    with pytest.raises(ValueError, match="finite"):
        ConstantCoefficient(float("nan"))


def test_jit_and_vmap(dnv, table2d):
    re = jnp.logspace(3.5, 7.0, 37)
    direct = dnv(re)
    np.testing.assert_allclose(eqx.filter_jit(dnv)(re), direct, rtol=0, atol=EXACT_ATOL)
    np.testing.assert_allclose(jax.vmap(dnv)(re), direct, rtol=0, atol=EXACT_ATOL)
    np.testing.assert_allclose(dnv(re.reshape(37, 1)), direct.reshape(37, 1), atol=EXACT_ATOL)
    # The table is a pytree: pass it through jit as an argument.
    np.testing.assert_allclose(jax.jit(lambda t, r: t(r))(dnv, re), direct, atol=EXACT_ATOL)
    re, rough = re[::6], jnp.linspace(0.0, 2e-2, 7)
    looped = np.array([float(table2d(r, roughness=k)) for r, k in zip(re, rough, strict=True)])
    got = jax.jit(jax.vmap(lambda r, k: table2d(r, roughness=k)))(re, rough)
    np.testing.assert_allclose(got, looped, rtol=0, atol=EXACT_ATOL)


def test_hdf5_round_trip(tmp_path, dnv, table2d):
    path = tmp_path / "tables.h5"
    save_tables(path, {"drag_normal": table2d, "lift": builtin_table("lift", "default")})
    # Writing again replaces the file as a whole.
    save_tables(path, {"drag_normal": dnv, "lift": table2d})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tables.h5"]  # no temp file left
    for key, original in (("drag_normal", dnv), ("lift", table2d)):
        loaded = load_table(path, key)
        assert loaded.axes == original.axes
        assert loaded.source == original.source
        assert loaded.name == key
        for a, b in zip(loaded.grids, original.grids, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(loaded.values, original.values)
    with h5py.File(path, "r") as f:
        group = f["lift"]
        assert group["values"].shape == (5, 4)
        assert group["reynolds"].attrs["units"] == "1"
        assert group["values"].attrs["units"] == "1"
        assert "source" in group.attrs
    with pytest.raises(ValueError, match="strouhal"):
        load_table(path, "strouhal")
    # Without the `axes` attribute the order comes from the dimension scales.
    with h5py.File(path, "r+") as f:
        del f["lift"].attrs["axes"]
    assert load_table(path, "lift").axes == ("reynolds", "roughness")


def test_hdf5_opens_in_xarray(tmp_path, table2d):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    path = tmp_path / "tables.h5"
    save_tables(path, {"drag_normal": table2d})
    with xr.open_dataset(path, group="drag_normal", engine="h5netcdf") as ds:
        assert ds["values"].dims == ("reynolds", "roughness")
        np.testing.assert_array_equal(ds["values"].values, table2d.values)


def test_hdf5_inclination_units(tmp_path):
    table = CoefficientTable(
        ("reynolds", "inclination_deg"), ([1e5], [0.0, 45.0]), [[1.2, 0.6]], "t", "drag_normal"
    )
    path = tmp_path / "incl.hdf5"
    save_tables(path, {"drag_normal": table})
    with h5py.File(path, "r+") as f:
        assert f["drag_normal/inclination_deg"].attrs["units"] == "deg"
        f["drag_normal/inclination_deg"].attrs["units"] = "rad"
    with pytest.raises(ValueError, match="units"):
        load_table(path, "drag_normal")


def test_csv_round_trip(tmp_path, dnv, table2d):
    for table in (dnv, table2d):
        path = tmp_path / "table.csv"
        save_table_csv(path, table)
        loaded = load_table(path, "drag_normal")
        assert loaded.axes == table.axes and loaded.source == table.source
        for a, b in zip(loaded.grids, table.grids, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(loaded.values, table.values)


def test_csv_hand_written(tmp_path):
    path = tmp_path / "cd.csv"
    path.write_text(
        "# source: hand-made test numbers\n"
        "roughness, reynolds, values\n"
        "0.01, 1e6, 1.0\n"
        "0.0, 1e5, 1.2\n"
        "0.0, 1e6, 0.6\n"
        "0.01, 1e5, 1.2\n"
    )
    table = load_table(path, "drag_normal")
    assert table.axes == ("reynolds", "roughness")
    assert table.source == "hand-made test numbers"
    np.testing.assert_array_equal(table.values, [[1.2, 1.2], [0.6, 1.0]])
    path.write_text("reynolds,roughness,values\n1e5,0,1.2\n1e6,0,0.6\n1e5,0.01,1.2\n")
    with pytest.raises(ValueError, match="missing"):
        load_table(path, "drag_normal")
    path.write_text("reynolds,values\n1e5,1.2\n1e5,0.6\n")
    with pytest.raises(ValueError, match="more than once"):
        load_table(path, "drag_normal")


def test_builtin_lift_and_strouhal():
    lift = builtin_table("lift", "default")
    np.testing.assert_allclose(lift(jnp.array([1e4, 2e5, 5e5, 1e7])), [0.7, 0.7, 0.2, 0.2])
    re = np.logspace(np.log10(2e5), np.log10(5e5), 21)
    cicind = 0.7 - 0.5 * np.log10(re / 2e5) / np.log10(2.5)
    np.testing.assert_allclose(lift(jnp.asarray(re)), cicind, atol=LINEAR_FIT_ATOL)
    strouhal = builtin_table("strouhal", "default")
    st = np.asarray(strouhal(jnp.array([1e3, 1e5, 2e5, 3.5e6, 1e8])))
    np.testing.assert_allclose(st, [0.2, 0.2, 0.2, 0.27, 0.27], atol=EXACT_ATOL)
    crit = np.asarray(strouhal(jnp.logspace(np.log10(2e5), np.log10(3.5e6), 30)))
    assert np.all(np.diff(crit) >= 0)
    assert "Roshko" in strouhal.source and "UNVERIFIED" in strouhal.source


def test_builtin_fluctuating_drag_is_a_tenth_of_the_cicind_lift():
    """CD'(Re) = 0.1 CL(Re) of the CICIND curve at every Re, the plateaus included."""
    fluct = builtin_table("fluctuating_drag", "default")
    lift = builtin_table("lift", "default")
    re = jnp.logspace(3, 7, 41)
    np.testing.assert_allclose(fluct(re), 0.1 * np.asarray(lift(re)), rtol=1e-12)
    np.testing.assert_allclose(fluct(jnp.array([1e4, 1e7])), [0.07, 0.02], atol=EXACT_ATOL)
    assert "UNVERIFIED" in fluct.source


def test_builtin_dnv_rough():
    rough = builtin_table("drag_normal", "dnv_rough")
    assert rough.axes == ("reynolds", "roughness")
    assert "UNVERIFIED" in rough.source
    k = np.array([0.0, 5e-5, 1e-4, 1e-3, 3e-3, 1e-2, 0.1])
    formula = np.clip((29 + 4 * np.log10(np.maximum(k, 1e-300))) / 20, 0.65, 1.05)
    got = rough(jnp.full(k.shape, 1e6), roughness=jnp.asarray(k))
    np.testing.assert_allclose(got, formula, atol=LINEAR_FIT_ATOL)


def test_aspect_ratio_factor():
    ld = jnp.array([2.0, 5.0, 10.0, 20.0, 40.0, 50.0, 100.0])
    np.testing.assert_allclose(
        aspect_ratio_factor(ld, "subcritical"), [0.58, 0.62, 0.68, 0.74, 0.82, 0.87, 0.98]
    )
    np.testing.assert_allclose(
        aspect_ratio_factor(ld, "supercritical"), [0.80, 0.80, 0.82, 0.90, 0.98, 0.99, 1.00]
    )
    np.testing.assert_allclose(aspect_ratio_factor(1e4, "subcritical"), 0.98)
    assert 0.68 < float(aspect_ratio_factor(19.5, "subcritical")) < 0.74
    assert np.isfinite(jax.grad(lambda x: aspect_ratio_factor(x, "subcritical"))(19.5))
    with pytest.raises(ValueError, match="regime"):
        aspect_ratio_factor(10.0, "critical")


def test_resolve_coefficient(tmp_path, dnv):
    const = resolve_coefficient(1.2, "drag_normal")
    assert isinstance(const, ConstantCoefficient) and float(const.value) == 1.2
    added_mass = resolve_coefficient(1, "hydrodynamics.added_mass_normal")
    assert isinstance(added_mass, ConstantCoefficient)
    named = resolve_coefficient("dnv_smooth", "drag_normal")
    np.testing.assert_array_equal(named.values, dnv.values)
    sub = tmp_path / "tables"
    sub.mkdir()
    save_tables(sub / "hydro.h5", {"lift": builtin_table("lift", "default")})
    loaded = resolve_coefficient("tables/hydro.h5", "lift", base_dir=tmp_path)
    assert isinstance(loaded, CoefficientTable) and loaded.name == "lift"
    assert resolve_coefficient(const, "drag_normal") is const


@pytest.mark.parametrize(
    ("spec", "key", "match"),
    [
        ("dnv_smoth", "drag_normal", r"hydrodynamics\.drag_normal.*'dnv_smoth'.*'dnv_smooth'"),
        ("default", "added_mass_normal", r"no built-in tables exist for added_mass_normal"),
        ("missing.h5", "drag_normal", r"hydrodynamics\.drag_normal.*does not exist"),
        ("table.txt", "lift", r"hydrodynamics\.lift.*\.csv"),
        (-1.0, "drag_normal", r"hydrodynamics\.drag_normal = -1\.0.*non-negative"),
        (0.0, "strouhal", r"hydrodynamics\.strouhal.*positive"),
        (float("nan"), "lift", r"hydrodynamics\.lift.*finite"),
        (True, "lift", r"boolean"),
        ([1.0], "lift", r"hydrodynamics\.lift.*list"),
        (1.0, "drag", r"unknown coefficient key 'drag'"),
    ],
)
def test_resolve_coefficient_errors(tmp_path, spec, key, match):
    with pytest.raises(ValueError, match=match):
        resolve_coefficient(spec, key, base_dir=tmp_path)


def test_resolve_file_without_group(tmp_path):
    save_tables(tmp_path / "t.h5", {"lift": builtin_table("lift", "default")})
    with pytest.raises(ValueError, match=r"hydrodynamics\.strouhal.*no group 'strouhal'"):
        resolve_coefficient("t.h5", "strouhal", base_dir=tmp_path)


def test_builtin_table_unknown_name():
    with pytest.raises(ValueError, match="'dnv_smooth', 'dnv_rough'"):
        builtin_table("drag_normal", "nope")


@pytest.mark.parametrize(
    ("axes", "grids", "values", "match"),
    [
        (("reynolds",), ([1e4, 1e4, 1e5],), [1.0, 1.0, 1.0], r"'reynolds'.*strictly increasing"),
        (("reynolds",), ([-1.0, 1e5],), [1.0, 1.0], r"'reynolds'.*positive"),
        (("reynolds",), ([1e4, np.inf],), [1.0, 1.0], r"'reynolds'.*finite"),
        (("reynolds",), ([1e4, 1e5],), [1.0, 1.0, 1.0], r"shape \(3,\).*\(2,\)"),
        (("reynolds",), ([1e4, 1e5],), [1.0, np.nan], r"values must be finite"),
        (("reynolds", "roughness"), ([1e4], [0.1, 0.0]), [[1.0, 1.0]], r"'roughness'.*increasing"),
        (("roughness", "reynolds"), ([0.0], [1e5]), [[1.0]], r"first axis must be 'reynolds'"),
        (("reynolds", "speed"), ([1e5], [1.0]), [[1.0]], r"unknown axis 'speed'"),
        (("reynolds",), ([],), [], r"'reynolds'.*at least one point"),
    ],
)
def test_validation(axes, grids, values, match):
    with pytest.raises(ValueError, match=match) as info:
        CoefficientTable(axes, grids, values, "test", "drag_normal")
    assert "drag_normal" in str(info.value)
