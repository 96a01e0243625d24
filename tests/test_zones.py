"""Zones along the riser (``[[riser.zones]]``): a lazy-wave riser against an independent
shooting solution of the piecewise catenary, a strake zone's drag and missing lift, the
modes of a string of two densities against its frequency equation, the default unchanged,
and the errors of misplaced zones."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

from vivjax._io.config import ConfigError, parse_config
from vivjax._physics.coefficients import ConstantCoefficient, ZonedCoefficient
from vivjax._physics.dynamics import accelerations, external_loads
from vivjax._physics.hydrodynamics import lift_forces, morison_forces, segment_flow
from vivjax._solvers.modes import solve_modes

from support import model_from, statics_from, straight

RHO, G = 1025.0, 9.81

# ----------------------------------------------------------------------------------------
# Lazy wave: a buoyancy zone between two bare sections, pinned ends, no bending stiffness
# ----------------------------------------------------------------------------------------

LW_LENGTH, LW_EA = 300.0, 1.0e9
LW_BOTTOM, LW_TOP = (0.0, -250.0), (196.0, -50.0)
#: (start, end, structural mass per length, hydrodynamic diameter) along the arc length
LW_PIECES = ((0.0, 100.0, 100.0, 0.3), (100.0, 180.0, 200.0, 0.56), (180.0, 300.0, 100.0, 0.3))
#: the discretisation error of the node positions at N = 30 (measured 6.8e-4 L; it falls as
#: l0^2: 2.9e-3 L at N = 15)
LW_TOL = 1.0e-3
#: the discretisation error of the horizontal tension at N = 30 (measured 4.9e-3; 2.0e-2
#: at N = 15, second order as well)
LW_H_TOL = 1.0e-2


def lazy_wave(segments: int) -> str:
    return f"""
[environment]
water_depth = 1000.0
water_density = {RHO}
gravity = {G}
[riser]
length = {LW_LENGTH}
segments = {segments}
outer_diameter = 0.3
inner_diameter = 0.2
mass_per_length = 100.0
axial_stiffness = {LW_EA}
bending_stiffness = 0.0
[riser.bottom]
position = [{LW_BOTTOM[0]}, 0.0, {LW_BOTTOM[1]}]
[riser.top]
position = [{LW_TOP[0]}, 0.0, {LW_TOP[1]}]
[[riser.zones]]
name = "buoyancy"
start = 100.0
end = 180.0
hydrodynamic_diameter = 0.56
mass_per_length = 200.0
"""


def shoot(h, v0, s_eval=()):
    """The elastic catenary with piecewise submerged weight w(s) from the bottom end: H
    constant, V(s) = V0 + int w ds, T = sqrt(H^2 + V^2) the effective tension, stretched by
    the wall tension T - p_o A_o (p_o = rho g (-z), A_o of the hydrodynamic diameter):
    dx/ds = H / T (1 + T_w / EA), dz/ds = V / T (1 + T_w / EA), integrated piece by piece.
    Returns the top end and (x, z) at the arc lengths ``s_eval``."""
    s_eval = np.asarray(s_eval, dtype=float)
    x, z, v = LW_BOTTOM[0], LW_BOTTOM[1], v0
    out = np.zeros((s_eval.size, 2))
    for s0, s1, m, d in LW_PIECES:
        area = 0.25 * np.pi * d**2
        w = (m - RHO * area) * G

        def rhs(s, y, v=v, s0=s0, w=w, area=area):
            vv = v + w * (s - s0)
            t = np.hypot(h, vv)
            stretch = 1.0 + (t - RHO * G * max(-y[1], 0.0) * area) / LW_EA
            return [h / t * stretch, vv / t * stretch]

        sol = solve_ivp(
            rhs, (s0, s1), [x, z], rtol=1e-11, atol=1e-9, method="DOP853", dense_output=True
        )
        inside = (s_eval >= s0) & (s_eval <= s1)
        if inside.any():
            out[inside] = sol.sol(s_eval[inside]).T
        x, z = sol.y[:, -1]
        v = v + w * (s1 - s0)
    return np.array([x, z]), out


def lazy_wave_reference():
    h, v0 = fsolve(lambda p: shoot(*p)[0] - np.array(LW_TOP), [2e4, 0.0], xtol=1e-13)
    assert np.allclose(shoot(h, v0)[0], LW_TOP, atol=1e-8)
    return h, v0


def lazy_wave_error(out, h, v0):
    """The largest node distance from the reference over the length."""
    r = out.results["position"]
    _, ref = shoot(h, v0, out.arc["nodes"])
    return np.max(np.hypot(r[:, 0] - ref[:, 0], r[:, 2] - ref[:, 1])) / LW_LENGTH


def test_lazy_wave_statics_match_the_piecewise_catenary():
    h, v0 = lazy_wave_reference()
    out = statics_from(lazy_wave(30))
    r = out.results["position"]
    s = out.arc["nodes"]
    assert lazy_wave_error(out, h, v0) < LW_TOL
    # a lazy wave: the buoyancy zone lifts the riser into a hump and a sag above it
    z = r[:, 2]
    hump = int(np.argmax(np.where((s > 150) & (s < 200), z, -np.inf)))
    assert np.any(z[hump:] < z[hump] - 0.5)
    # the horizontal tension is H everywhere; the top support holds it
    assert out.results["reaction_top"][0] == pytest.approx(h, rel=LW_H_TOL)
    # the buoyancy zone's segments carry its diameter and mass; the others the riser's
    sec = out.model.section
    zone = (out.arc["segments"] > 100) & (out.arc["segments"] < 180)
    assert np.all(np.asarray(sec.outer_diameter)[zone] == 0.56)
    assert np.all(np.asarray(sec.outer_diameter)[~zone] == 0.3)
    assert np.all(np.asarray(sec.pipe_diameter) == 0.3)
    assert np.all(np.asarray(sec.mass_per_length)[zone] == 200.0)


@pytest.mark.slow
def test_lazy_wave_converges_at_second_order():
    """Halving the segments divides the position error by about four (funicular polygon
    against the continuous catenary, the zone ends on nodes)."""
    h, v0 = lazy_wave_reference()
    coarse = lazy_wave_error(statics_from(lazy_wave(15)), h, v0)
    fine = lazy_wave_error(statics_from(lazy_wave(30)), h, v0)
    assert 3.0 < coarse / fine < 5.0


# ----------------------------------------------------------------------------------------
# Strakes: a zone with its own CD and no lift excitation
# ----------------------------------------------------------------------------------------

CD, CD_STRAKE, CL, D, U = 1.1, 1.8, 0.6, 0.2, 1.3


def straked(lift_model: str, zone: str = "") -> str:
    return f"""
[environment]
water_depth = 100.0
water_density = {RHO}
[environment.current]
profile = "uniform"
surface_speed = {U}
[riser]
length = 8.0
segments = 4
outer_diameter = {D}
mass_per_length = 30.0
axial_stiffness = 1.0e8
bending_stiffness = 1.0e3
[riser.bottom]
position = [0.0, 0.0, -20.0]
[riser.top]
position = [0.0, 8.0, -20.0]
[hydrodynamics]
drag_normal = {CD}
lift = {CL}
[hydrodynamics.lift_model]
model = "{lift_model}"
{zone}
"""


STRAKE_ZONE = f"""
[[riser.zones]]
name = "strakes"
start = 4.0
end = 8.0
drag_normal = {CD_STRAKE}
lift_model = "none"
"""


@pytest.mark.parametrize("lift_model", ["strouhal", "wake_oscillator"])
def test_strake_zone_drag_and_no_lift(lift_model):
    text = straked(lift_model, STRAKE_ZONE)
    _, model, _ = model_from(text)
    r = straight(text)
    v = jnp.zeros_like(r)
    w = model.lift_model.initial_state(model.n_segments)
    flow, extras = segment_flow(model, 0.0, r, v, w)
    drag = np.asarray(morison_forces(model, flow, extras))
    # the current flows along +x across the riser along +y: drag 0.5 rho CD D l |u| u
    cd = np.array([CD, CD, CD_STRAKE, CD_STRAKE])
    np.testing.assert_allclose(drag[:, 0], 0.5 * RHO * cd * D * 2.0 * U * U, rtol=1e-12)
    lift = np.asarray(lift_forces(model, w, flow))
    assert np.all(lift[2:] == 0.0)  # the straked segments: no excitation
    free = np.asarray(model.lift_model.force(w, flow))
    assert np.all(np.abs(free[:2, 2]) > 1.0)  # the bare ones are excited ...
    np.testing.assert_array_equal(lift[:2], free[:2])  # ... by the lift model itself
    # the dynamics see the same: the loads differ from the lift-free ones on the bare part
    seg, _, _ = external_loads(model, 0.0, r, v, w)
    quiet = eqx.tree_at(lambda m: m.lift_excitation, model, jnp.zeros(4))
    seg0, _, _ = external_loads(quiet, 0.0, r, v, w)
    diff = np.abs(np.asarray(seg - seg0))
    assert np.all(diff[2:] == 0.0) and np.all(diff[:2].max(axis=1) > 1.0)


def test_zone_coefficient_gradient_reaches_its_segments_only():
    text = straked("none", STRAKE_ZONE)
    _, model, _ = model_from(text)
    r = straight(text)
    v = jnp.zeros_like(r)
    cd = model.hydrodynamics.drag_normal
    assert isinstance(cd, ZonedCoefficient) and cd.segment_part == (0, 0, 1, 1)

    def drag_x(value, j):
        m = eqx.tree_at(lambda m: m.hydrodynamics.drag_normal.parts[1].value, model, value)
        flow, extras = segment_flow(m, 0.0, r, v)
        return morison_forces(m, flow, extras)[j, 0]

    grad = jax.jit(jax.grad(drag_x), static_argnums=1)
    for j in range(4):
        expected = 0.5 * RHO * D * 2.0 * U * U if j >= 2 else 0.0
        assert float(grad(jnp.asarray(CD_STRAKE), j)) == pytest.approx(expected, rel=1e-12)
    batched = jax.vmap(lambda c: drag_x(c, 3))(jnp.array([1.0, 2.0]))
    np.testing.assert_allclose(batched, 0.5 * RHO * np.array([1.0, 2.0]) * D * 2.0 * U * U)


# ----------------------------------------------------------------------------------------
# Modes: a taut string of two densities
# ----------------------------------------------------------------------------------------

STR_L, STR_N, STR_A, STR_EA, STR_CHORD = 10.0, 40, 4.0, 1.0e9, 10.01
STR_MU1, STR_MU2 = 1.0, 4.0
STR_TOL = 1e-2  # the accuracy of the lowest three at N = 40 (as the beam's at N = 50)


def two_density_string() -> str:
    return f"""
[environment]
water_density = 0.0
gravity = 0.0
[riser]
length = {STR_L}
segments = {STR_N}
outer_diameter = 0.05
mass_per_length = {STR_MU1}
axial_stiffness = {STR_EA}
bending_stiffness = 0.0
[riser.bottom]
position = [0.0, 0.0, -10.0]
[riser.top]
position = [{STR_CHORD}, 0.0, -10.0]
[[riser.zones]]
name = "heavy"
start = {STR_A}
end = {STR_L}
mass_per_length = {STR_MU2}
"""


def string_frequencies(count: int) -> np.ndarray:
    """Roots of the frequency equation of a string fixed at both ends, tension T, masses
    mu1 over a and mu2 over b per stretched length: y = sin(k1 x) on the first part,
    sin(k2 (L - x)) on the second, y and y' continuous at x = a:
    sqrt(mu1) cos(k1 a) sin(k2 b) + sqrt(mu2) sin(k1 a) cos(k2 b) = 0, k_i = omega
    sqrt(mu_i / T)."""
    eps = STR_CHORD / STR_L - 1.0
    tension = STR_EA * eps
    a, b = STR_A * (1 + eps), (STR_L - STR_A) * (1 + eps)
    mu1, mu2 = STR_MU1 / (1 + eps), STR_MU2 / (1 + eps)

    def f(omega):
        k1, k2 = omega * np.sqrt(mu1 / tension), omega * np.sqrt(mu2 / tension)
        return np.sqrt(mu1) * np.cos(k1 * a) * np.sin(k2 * b) + np.sqrt(mu2) * np.sin(
            k1 * a
        ) * np.cos(k2 * b)

    grid = np.linspace(1e-3, 40.0 * np.pi * np.sqrt(tension / mu2) / (a + b), 20000)
    values = f(grid)
    roots = [
        brentq(f, grid[i], grid[i + 1], xtol=1e-12)
        for i in np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    ]
    return np.array(roots[:count]) / (2.0 * np.pi)


def test_two_density_string_modes():
    out = statics_from(two_density_string())
    modes = solve_modes(out.model, out.solution.position, count=6)
    ref = np.repeat(string_frequencies(3), 2)  # the two lateral planes
    assert np.max(np.abs(modes.frequency / ref - 1)) < STR_TOL
    # the zone matters: a uniform string of either density is far off
    tension = STR_EA * (STR_CHORD / STR_L - 1.0)
    for mu in (STR_MU1, STR_MU2):
        uniform = np.sqrt(tension / (mu / (1 + tension / STR_EA))) / (2 * STR_CHORD)
        assert abs(modes.frequency[0] / uniform - 1) > 10 * STR_TOL


# ----------------------------------------------------------------------------------------
# The default unchanged
# ----------------------------------------------------------------------------------------

BASE = """
[environment]
water_depth = 500.0
[environment.current]
profile = "linear"
surface_speed = 1.0
zero_depth = 300.0
[riser]
length = 400.0
segments = 20
outer_diameter = 0.4
inner_diameter = 0.3
axial_damping_ratio = 0.01
[riser.internal_fluid]
density = 800.0
flow_rate = 0.1
[riser.bottom]
position = [0.0, 0.0, -400.0]
[riser.top]
position = [50.0, 0.0, -10.0]
[hydrodynamics]
drag_normal = 1.2
lift = 0.5
[hydrodynamics.lift_model]
model = "strouhal"
"""

SAME_ZONE = """
[[riser.zones]]
start = 100.0
end = 240.0
outer_diameter = 0.4
inner_diameter = 0.3
hydrodynamic_diameter = 0.4
youngs_modulus = 2.0e11
density = 7850.0
contents_density = 800.0
drag_normal = 1.2
lift = 0.5
lift_model = "riser"
"""


def _per_segment(model):
    """The model's per-segment properties, the coefficients evaluated per segment."""
    sec, n = model.section, model.n_segments
    re = jnp.linspace(1e4, 1e6, n)
    out = {
        name: np.asarray(getattr(sec, name))
        for name in (
            "length",
            "outer_diameter",
            "inner_diameter",
            "mass_per_length",
            "axial_stiffness",
            "bending_stiffness",
            "youngs_modulus",
            "axial_damping",
            "bending_damping",
            "wall_area",
            "wall_diameter",
        )
    }
    out["contents"] = np.broadcast_to(np.asarray(model.fluid.density), (n,))
    for key in ("drag_normal", "lift", "strouhal", "added_mass_normal"):
        out[key] = np.asarray(getattr(model.hydrodynamics, key)(re))
    return out


def test_a_zone_of_the_risers_own_properties_changes_nothing():
    _, plain, _ = model_from(BASE)
    _, zoned, _ = model_from(BASE + SAME_ZONE)
    assert isinstance(zoned.hydrodynamics.drag_normal, ZonedCoefficient)
    a, b = _per_segment(plain), _per_segment(zoned)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    # a bent, moving shape: every force of the dynamics (the statics' too), node by node
    r = straight(BASE)
    r = r.at[:, 0].add(5.0 * jnp.sin(jnp.linspace(0.0, jnp.pi, 21)))
    v = jnp.full_like(r, 0.01)
    w = plain.lift_model.initial_state(plain.n_segments)
    acc = eqx.filter_jit(accelerations)
    acc_a, forces_a, _, _ = acc(plain, 0.5, r, v, w)
    acc_b, forces_b, _, _ = acc(zoned, 0.5, r, v, w)
    np.testing.assert_array_equal(forces_a, forces_b)
    np.testing.assert_array_equal(acc_a, acc_b)


def test_a_zone_without_properties_is_the_same_pytree():
    _, plain, _ = model_from(BASE)
    _, zoned, _ = model_from(BASE + "[[riser.zones]]\nstart = 100.0\nend = 240.0\n")
    leaves_a, tree_a = jax.tree_util.tree_flatten(plain)
    leaves_b, tree_b = jax.tree_util.tree_flatten(zoned)
    assert tree_a == tree_b
    for x, y in zip(leaves_a, leaves_b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert isinstance(zoned.hydrodynamics.drag_normal, ConstantCoefficient)
    assert zoned.lift_excitation is None and zoned.section.pipe_diameter is None


def test_zone_contents_enter_weight_and_mass():
    zone = "[[riser.zones]]\nstart = 0.0\nend = 100.0\ncontents_density = 1200.0\n"
    _, model, _ = model_from(BASE + zone)
    rho = np.asarray(model.fluid.density)
    assert rho.shape == (20,) and np.all(rho[:5] == 1200.0) and np.all(rho[5:] == 800.0)
    r = straight(BASE)
    v = jnp.zeros_like(r)
    w = model.lift_model.initial_state(20)
    _, mass, _ = external_loads(model, 0.0, r, v, w)
    _, base_mass, _ = external_loads(model_from(BASE)[1], 0.0, r, v, w)
    extra = 400.0 * 0.25 * np.pi * 0.3**2 * 20.0  # (1200 - 800) A_i l0 per segment
    dm = np.asarray(mass.scalar - base_mass.scalar)
    np.testing.assert_allclose(dm[1:5], extra, rtol=1e-12)  # half of each adjacent segment
    np.testing.assert_allclose(dm[[0, 5]], 0.5 * extra, rtol=1e-12)
    np.testing.assert_allclose(dm[6:], 0.0, atol=1e-9)


# ----------------------------------------------------------------------------------------
# Errors
# ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("zones", "message"),
    [
        (
            '[[riser.zones]]\nname = "strakes"\nstart = 30.0\nend = 100.0\n',
            "riser.zones.0 ('strakes').start = 30 m: inside segment 1, between the nodes at "
            "20 m (node 1) and 40 m (node 2)",
        ),
        (
            "[[riser.zones]]\nstart = 0.0\nend = 100.0\n"
            "[[riser.zones]]\nstart = 80.0\nend = 120.0\n",
            "riser.zones.1.start = 80 m: overlaps riser.zones.0 (0 m to 100 m)",
        ),
        (
            "[[riser.zones]]\nstart = 380.0\nend = 420.0\n",
            "riser.zones.0.end = 420 m: outside the riser, whose arc length runs from 0 to "
            "riser.length = 400 m",
        ),
        (
            "[[riser.zones]]\nstart = 100.0\nend = 100.0\n",
            "riser.zones.0.end = 100 m: must be greater than start = 100 m",
        ),
        (
            "[[riser.zones]]\nstart = 100.0\nend = 200.0\ninner_diameter = 0.5\n",
            "riser.zones.0.inner_diameter = 0.5: must be less than the zone's outer_diameter",
        ),
        (
            '[[riser.zones]]\nstart = 100.0\nend = 200.0\nlift_model = "strouhal"\n',
            "riser.zones.0.lift_model",
        ),
        ("[[riser.zones]]\nstart = 100.0\nend = 200.0\ncd = 1.0\n", "riser.zones.0.cd"),
    ],
)
def test_zone_errors(zones, message):
    with pytest.raises(ConfigError) as err:
        parse_config(BASE + zones)
    assert len(err.value.problems) == 1
    assert message in err.value.problems[0]


def test_zone_coefficient_file_error_names_the_zone():
    text = BASE + '[[riser.zones]]\nstart = 100.0\nend = 200.0\ndrag_normal = "no_such.csv"\n'
    with pytest.raises(ConfigError) as err:
        model_from(text)
    line = str(err.value)
    assert "\n" not in line and line.startswith("riser.zones.0.drag_normal = 'no_such.csv'")


def test_a_sweep_over_zone_values_batches(tmp_path):
    from vivjax.sweep._config import parse_sweep
    from vivjax.sweep._run import make_plan

    (tmp_path / "base.toml").write_text(straked("strouhal", STRAKE_ZONE))
    text = """
[sweep]
base = "base.toml"
[[sweep.parameters]]
key = "riser.zones.0.drag_normal"
values = [1.2, 1.8]
[[sweep.parameters]]
key = "riser.zones.0.hydrodynamic_diameter"
values = [0.25, 0.3]
"""
    _, built = make_plan(parse_sweep(text, "toml", tmp_path, "sweep.toml"))
    got = [
        (float(m.hydrodynamics.drag_normal.parts[1].value), float(m.section.outer_diameter[-1]))
        for _, m, _ in built
    ]
    assert got == [(1.2, 0.25), (1.2, 0.3), (1.8, 0.25), (1.8, 0.3)]
    assert all(float(m.section.outer_diameter[0]) == D for _, m, _ in built)
