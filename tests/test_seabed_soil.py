"""Seabed: regularised Coulomb friction with axial and lateral coefficients, a sloping
plane, and the non-linear hysteretic soil (docs/seabed.md), against closed forms, an
independent numpy integration of the soil equations and finite differences."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest
from scipy.optimize import brentq

from vivjax._io.config import ConfigError, parse_config
from vivjax._physics.seabed import acting_resistance, penetration, seabed_forces, soil_rates
from vivjax._solvers.simulate import initial_state, solve_dynamics

from support import model_from, statics_from

G = 9.81
DEPTH = 50.0
M = 10.0  # kg/m of the block
K = 1.0e6  # N/m/m, linear seabed
V_EPS = 1.0e-4  # friction_velocity
LENGTH = 1.0

SOIL = dict(s_u0=2.0e3, rho=1.5e3, k_max=200.0, a=6.0, b=0.25, f_suc=0.7)


def block_text(seabed: str, slope=0.0, loads=(0.0, 0.0, 0.0), mass=M) -> str:
    """A 1 m rigid-ish segment (two free nodes) lying on the seabed plane along its rise
    direction (x) in air, with the same point load on both nodes."""
    th = np.radians(slope)
    ex = np.array([np.cos(th), 0.0, np.sin(th)])  # along the plane, rising
    a = np.array([0.0, 0.0, -DEPTH])
    b = a + LENGTH * ex
    return f"""
[environment]
water_depth = {DEPTH}
water_density = 0.0
gravity = {G}
[environment.seabed]
stiffness = {K}
damping = 0.0
friction_velocity = {V_EPS}
slope_deg = {slope}
{seabed}
[riser]
length = {LENGTH}
segments = 1
outer_diameter = 0.2
mass_per_length = {mass}
axial_stiffness = 1.0e6
bending_stiffness = 0.0
[riser.bottom]
position = [{float(a[0])!r}, {float(a[1])!r}, {float(a[2])!r}]
condition = "free"
[riser.top]
position = [{float(b[0])!r}, {float(b[1])!r}, {float(b[2])!r}]
condition = "free"
[[riser.point_loads]]
node = 0
force = [{loads[0]}, {loads[1]}, {loads[2]}]
[[riser.point_loads]]
node = 1
force = [{loads[0]}, {loads[1]}, {loads[2]}]
"""


def run_block(text, t1=0.5, n=6):
    """Dynamics of the block from rest at the closed-form penetration W cos(theta) / k of
    its weight into the plane."""
    cfg = parse_config(text)
    _, model, _ = model_from(text)
    th = np.radians(cfg.data["environment"]["seabed"]["slope_deg"])
    n_plane = np.array([-np.sin(th), 0.0, np.cos(th)])
    r0 = np.array([cfg.data["riser"]["bottom"]["position"], cfg.data["riser"]["top"]["position"]])
    r0 = r0 - M * G * np.cos(th) / K * n_plane
    y0 = initial_state(model, jnp.asarray(r0))
    ts = jnp.linspace(t1 / n, t1, n)
    sol = eqx.filter_jit(solve_dynamics)(
        model, y0, 0.0, t1, ts, rtol=1e-10, atol=1e-12, max_steps=200_000
    )
    return model, np.asarray(ts), np.asarray(sol.ys.position), np.asarray(sol.ys.velocity), sol


def late_acceleration(ts, v):
    """Mean acceleration (3,) of node 0 between the second and the last saved state."""
    return (v[-1, 0] - v[1, 0]) / (ts[-1] - ts[1])


def creep_speed(ratio):
    """Steady speed of the regularised law under a pull of ``ratio`` x its Coulomb limit:
    mu N v / sqrt(v^2 + v_eps^2) = F."""
    return V_EPS * ratio / np.sqrt(1.0 - ratio**2)


@pytest.mark.parametrize("mu", [0.3])
def test_block_slides_at_coulomb_rate_and_sticks_below(mu):
    w = M * G * LENGTH / 2  # weight of one node = its normal force
    pull = 0.5 * M * G * LENGTH / 2 * 1.0  # per node: 0.5 x weight, above mu N
    _, ts, _, v, _ = run_block(block_text(f"friction = {mu}", loads=(pull, 0.0, 0.0)))
    a = late_acceleration(ts, v)
    np.testing.assert_allclose(a[0], (pull - mu * w) / (M * LENGTH / 2), rtol=1e-5)
    assert abs(v[-1, 0, 2]) < 1e-6  # stays on the seabed
    hold = 0.5 * mu * w  # below mu N: sticks, creeping at the regularised law's speed
    _, _, r, v, _ = run_block(block_text(f"friction = {mu}", loads=(hold, 0.0, 0.0)))
    np.testing.assert_allclose(v[-1, :, 0], creep_speed(0.5), rtol=1e-4)
    assert abs(r[-1, 0, 0] - r[0, 0, 0]) < 1e-3 * LENGTH


def test_axial_and_lateral_coefficients_act_along_and_across_the_riser():
    mu_a, mu_l = 0.2, 0.6
    seabed = f"friction_axial = {mu_a}\nfriction_lateral = {mu_l}"
    w = M * G * LENGTH / 2
    pull = 0.4 * w  # between mu_a N and mu_l N
    _, ts, _, v, _ = run_block(block_text(seabed, loads=(pull, 0.0, 0.0)))
    np.testing.assert_allclose(late_acceleration(ts, v)[0], (pull - mu_a * w) / (M / 2), rtol=1e-5)
    _, ts, _, v, _ = run_block(block_text(seabed, loads=(0.0, pull, 0.0)))
    np.testing.assert_allclose(v[-1, :, 1], creep_speed(pull / (mu_l * w)), rtol=1e-4)
    assert np.all(np.abs(v[-1, :, 0]) < 1e-9)


@pytest.mark.parametrize("slope,mu", [(10.0, 0.3), (20.0, 0.2)])
def test_block_on_a_slope(slope, mu):
    """tan(theta) < mu: it stays, pressed W cos(theta) / k into the plane;
    tan(theta) > mu: it slides down at g (sin(theta) - mu cos(theta))."""
    th = np.radians(slope)
    model, ts, r, v, _ = run_block(block_text(f"friction = {mu}", slope=slope))
    delta = np.asarray(penetration(model, jnp.asarray(r[-1])))
    np.testing.assert_allclose(delta, M * G * np.cos(th) / K, rtol=1e-6)
    down = np.array([-np.cos(th), 0.0, -np.sin(th)])
    if np.tan(th) < mu:
        ratio = np.tan(th) / mu
        np.testing.assert_allclose(v[-1, :] @ down, creep_speed(ratio), rtol=1e-4)
    else:
        a = late_acceleration(ts, v) @ down
        np.testing.assert_allclose(a, G * (np.sin(th) - mu * np.cos(th)), rtol=1e-5)


# ---------------------------------------------------------------- soil


def soil_table(**kw):
    p = {"lam_suc": 0.6, "lam_rep": 0.3, **SOIL, **kw}
    return f"""model = "soil"
[environment.seabed.soil]
shear_strength = {p["s_u0"]}
strength_gradient = {p["rho"]}
max_stiffness = {p["k_max"]}
bearing_a = {p["a"]}
bearing_b = {p["b"]}
suction_ratio = {p["f_suc"]}
suction_decay = {p["lam_suc"]}
repenetration_offset = {p["lam_rep"]}"""


def np_backbone(z, d, s_u0, rho, k_max, a, b, **_):
    """P_b(z) = a (z/D)^b (s_u0 + rho z) D zeta / (1 + zeta), zeta = K_max z / D."""
    z = np.maximum(z, 0.0)
    zeta = k_max * z / d
    return a * (z / d) ** b * (s_u0 + rho * z) * d * zeta / (1.0 + zeta)


def np_soil_rate(z, zdot, state, d, s_u0, rho, k_max, a, b, f_suc, lam_suc=0.6, lam_rep=0.3):
    """The soil state equations of docs/seabed.md, written again in numpy: the rates of
    (q, z_m, u_m, s)."""
    q, z_max, u_max, s = state
    p = dict(s_u0=s_u0, rho=rho, k_max=k_max, a=a, b=b)
    h = 1e-7 * d

    def slope(x):
        return (np_backbone(x + h, d, **p) - np_backbone(x - h, d, **p)) / (2 * h)

    shift = lam_rep * u_max
    upper = np_backbone(max(z, z_max) - shift, d, **p)
    lower = -f_suc * np_backbone(z, d, **p)
    band = max(upper - lower, 1e-12 * a * (s_u0 + rho * d) * d)  # the floor at contact
    kk = k_max / d
    wu, wl = np.clip(upper - q, -band, band), np.clip(q - lower, -band, band)
    virgin = z >= z_max
    ramp = min(max((z - z_max) / (1e-4 * d) + 1.0, 0.0), 1.0)
    down, up = max(zdot, 0.0), max(-zdot, 0.0)
    r = -kk * wl * abs(wl) / band + f_suc * slope(z) * np.clip(1 - wl / band, 0, 1)
    dq = down * (kk * wu * abs(wu) / band + ramp * slope(z - shift)) + up * r
    tiny = 1e-12 * a * (s_u0 + rho * d)
    peak = np.clip(r / (0.01 * f_suc * slope(z) + tiny), 0, 1)
    peak *= np.clip(-q / (0.01 * f_suc * np_backbone(z, d, **p) + tiny * d), 0, 1)
    e = 1e-4 * d
    gate = max(peak, np.clip(s / e - 1, 0, 1))
    ds = up * gate * np.clip((lam_suc * d + e - s) / e, 0, 1) - down * np.clip(s / e, 0, 1)
    du = up if z_max - z >= u_max else 0.0
    return np.array([dq, down if virgin else 0.0, du, ds])


def np_acting(state, d, lam_suc=0.6):
    """max(q, 0) + a min(q, 0), a = clip(1 - s / (lambda_suc D), 0, 1)."""
    q, s = state[..., 0], state[..., 3]
    return np.maximum(q, 0) + np.clip(1 - s / (lam_suc * d), 0, 1) * np.minimum(q, 0)


def soil_model():
    text = block_text(soil_table())
    _, model, _ = model_from(text)
    return model


def test_soil_backbone_static_penetration_is_the_root_of_the_backbone():
    d, od, idm = 0.3, 0.3, 0.25
    w = (7850.0 * np.pi / 4 * (od**2 - idm**2) - 1025.0 * np.pi / 4 * od**2) * G
    text = f"""
[environment]
water_depth = 100.0
[environment.seabed]
{soil_table()}
[riser]
length = 100.0
segments = 20
outer_diameter = {od}
inner_diameter = {idm}
bending_stiffness = 1.0e4
[riser.bottom]
position = [0.0, 0.0, -100.0]
[riser.top]
position = [100.0, 0.0, -100.0]
"""
    out = statics_from(text)
    z = -100.0 - out.results["position"][:, 2]
    root = brentq(lambda zz: np_backbone(zz, d, **SOIL) - w, 1e-12, d)
    mid = slice(6, -6)  # away from the pinned ends, where bending holds the pipe up
    np.testing.assert_allclose(z[mid], root, rtol=1e-6)
    assert 0.01 * d < root < d  # a realistic embedment, not the power law's corner


def cycle(zs, step=1e-5):
    """Penetration path through the turning points ``zs`` in steps of ``step`` D."""
    d = 0.2
    path = [np.zeros(1)]
    for z0, z1 in zip(zs[:-1], zs[1:], strict=True):
        k = int(abs(z1 - z0) / (step * d)) + 1
        path.append(np.linspace(z0, z1, k + 1)[1:])
    return np.concatenate(path)


def soil_of(**kw):
    """The Soil of ``soil_table(**kw)`` (the block's model)."""
    _, model, _ = model_from(block_text(soil_table(**kw)))
    return model.environment.seabed.soil


def soil_history(soil, zs, step=1e-5):
    """States (q, z_m, u_m, s) and acting resistance along the path through ``zs`` in
    steps of ``step`` D by the simulator's soil_rates (Heun in z), from an untouched
    soil."""
    d = jnp.asarray([0.2])
    path = jnp.asarray(cycle(zs, step))

    def step(state, pair):
        z0, z1 = pair
        dz = z1 - z0
        f0 = soil_rates(soil, z0[None], dz[None], state, d)
        f1 = soil_rates(soil, z1[None], dz[None], state + f0, d)
        new = state + 0.5 * (f0 + f1)
        return new, new[0]

    _, states = jax.lax.scan(step, jnp.zeros((1, 4)), (path[:-1], path[1:]))
    states = np.concatenate([np.zeros((1, 4)), np.asarray(states)])
    r = np.asarray(acting_resistance(soil, jnp.asarray(states), 0.2))
    return np.asarray(path), states, r


def turning_points(zs):
    """Indices of the turning points ``zs[1:]`` on the path ``cycle(zs)``."""
    return [len(cycle(zs[: j + 2])) - 1 for j in range(len(zs) - 1)]


def test_soil_cycle_suction_cap_hysteresis_and_independent_equations():
    d = 0.2
    zs = [0.0, 0.05, 0.01, 0.04, 0.02, 0.05, 0.06]
    z, st, r = soil_history(soil_of(), zs)
    q = st[:, 0]
    scale = np_backbone(0.06, d, **SOIL)
    # the virgin leg follows the backbone (Heun in z, steps of 1e-5 D)
    first = np.arange(z.size) <= np.argmax(z >= 0.05)
    np.testing.assert_allclose(
        q[first], np_backbone(z[first], d, **SOIL), rtol=0, atol=1e-4 * scale
    )
    # numpy: the same equations, integrated by RK4 in penetration z (steps of 5e-5 D: the
    # gates' kinks are 1e-4 D wide) along each later leg from the backbone at z = 0.05,
    # compared at the turning points
    y, ref = np.array([np_backbone(0.05, d, **SOIL), 0.05, 0.0, 0.0]), []
    for z0, z1 in zip(zs[1:-1], zs[2:], strict=True):
        sgn, steps = np.sign(z1 - z0), int(round(abs(z1 - z0) / (5e-5 * d)))
        h = (z1 - z0) / steps

        def rate(zz, yy, sgn=sgn):
            return np_soil_rate(zz, sgn, yy, d, **SOIL) * sgn

        for i in range(steps):
            zz = z0 + i * h
            k1 = rate(zz, y)
            k2 = rate(zz + h / 2, y + h / 2 * k1)
            k3 = rate(zz + h / 2, y + h / 2 * k2)
            k4 = rate(zz + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ref.append(y)
    turning = turning_points(zs)[1:]
    ref = np.array(ref)
    np.testing.assert_allclose(q[turning], ref[:, 0], rtol=0, atol=1e-4 * scale)
    np.testing.assert_allclose(st[turning, 1:], ref[:, 1:], rtol=0, atol=2e-4 * d)
    np.testing.assert_allclose(r[turning], np_acting(ref, d), rtol=0, atol=1e-4 * scale)
    # suction: reached on the uplift to 0.01, capped by f_suc P_b(z), decaying past its peak
    assert r.min() < 0 and st[turning[0], 3] > 0
    assert np.all(r >= -SOIL["f_suc"] * np_backbone(z, d, **SOIL) - 1e-9 * scale)
    # the whole path does net work on the soil
    work = np.sum(0.5 * (r[1:] + r[:-1]) * np.diff(z))  # work done on the soil
    assert work > 0
    # the reload loop 0.04 -> 0.02 -> 0.04 (closed in z) dissipates energy
    i0, i2 = turning[1], turning[2]
    i1 = i2 + int(np.argmin(np.abs(z[i2 : turning[3]] - 0.04)))
    assert z[i1] == pytest.approx(z[i0], abs=1e-9)
    loop = np.sum(0.5 * (r[i0 + 1 : i1 + 1] + r[i0:i1]) * np.diff(z[i0 : i1 + 1]))
    assert loop > 0
    assert r[i1] != pytest.approx(r[i0], rel=1e-3)  # hysteresis: not the same force back


@pytest.mark.parametrize("lam", [0.2, 0.35])
def test_suction_decays_to_zero_lambda_suc_diameters_beyond_its_peak(lam):
    """Uplift from z_m = D / 2 to the mudline: the acting resistance equals q up to the
    suction peak, then a q with a = 1 - (z_peak - z) / (lambda_suc D) falling linearly
    to zero at lambda_suc D beyond the peak, and no suction after (docs/seabed.md). The
    gate opens within a few 1e-4 D of the peak (its ramps): the tolerance, 5e-4 D."""
    d, tol = 0.2, 5e-4 * 0.2
    z, st, r = soil_history(soil_of(lam_suc=lam), [0.0, 0.1, 0.0])
    up = z.size // 2 + 1  # the uplift leg
    z, q, r = z[up:], st[up:, 0], r[up:]
    peak = int(np.argmin(r))
    zero = peak + int(np.argmax(r[peak:] >= 0))
    assert z[peak] - z[zero] == pytest.approx(lam * d, abs=tol)
    np.testing.assert_array_equal(r[: peak - 50], q[: peak - 50])  # no decay before
    mid = slice(peak + 100, zero - 100)  # the decay, linear in the uplift
    a = 1 - (z[peak] - z[mid]) / (lam * d)
    np.testing.assert_allclose(r[mid] / q[mid], a, rtol=0, atol=tol / (lam * d))
    assert np.all(r[zero:] >= 0)
    # the peak: where the undecayed suction q stops growing (its own minimum)
    assert z[int(np.argmin(q))] == pytest.approx(z[peak], abs=tol)


@pytest.mark.parametrize("f_suc", [0.0, 0.7])
def test_repenetration_follows_the_backbone_shifted_by_lambda_rep(f_suc):
    """Virgin to z_1, uplift to z_2, re-penetration past z_1: the upper bound is the
    backbone shifted by lambda_rep (z_1 - z_2). Without suction (f_suc = 0) the band
    below z_1 is the constant U = P_b(z_1 - lambda_rep (z_1 - z_2)) and re-penetration
    from (z_2, q_2) is the exact hyperbola U - w_0 / (1 + K_max (z - z_2) w_0 / (D U)),
    w_0 = U - q_2; past z_1 q rejoins the shifted backbone: 0 <= P_b(z - off) - q <=
    Delta / (K_max (z - z_1) / D), Delta = P_b(z - off) + f_suc P_b(z) (the hyperbola's
    bound), and at z = D farther below P_b(z) than that."""
    d, lam, z1, z2, z3 = 0.2, 0.3, 0.05, 0.02, 0.2
    p = {**SOIL, "f_suc": f_suc}
    zs = [0.0, z1, z2, z1, z3]
    z, st, _ = soil_history(soil_of(f_suc=f_suc), zs)
    q = st[:, 0]
    turn = turning_points(zs)
    k = SOIL["k_max"] / d
    np.testing.assert_allclose(st[-1, 2], z1 - z2, rtol=0, atol=1e-5 * d)  # u_m
    off = lam * (z1 - z2)
    if f_suc == 0.0:
        upper = np_backbone(z1 - off, d, **p)
        w0 = upper - q[turn[1]]
        i = turn[2] - 20  # 2e-4 D above z_1, below the virgin ramp
        hyperbola = upper - w0 / (1 + k * (z[i] - z2) * w0 / upper)
        assert q[i] == pytest.approx(hyperbola, rel=1e-5)
        unshifted = np_backbone(z1, d, **p)
        w1 = unshifted - q[turn[1]]
        assert q[i] < unshifted - w1 / (1 + k * (z[i] - z2) * w1 / unshifted) - 1e-2 * upper
    for zz in (0.1, 0.15, 0.2):
        i = turn[2] + int(np.argmin(np.abs(z[turn[2] :] - zz)))
        shifted, plain = np_backbone(zz - off, d, **p), np_backbone(zz, d, **p)
        bound = (shifted + f_suc * plain) / (k * (zz - z1))
        assert 0 <= shifted - q[i] <= bound
    assert plain - q[-1] > 1.5 * bound  # at z_3 = 0.2: not the unshifted backbone


def test_soil_cycles_dissipate_energy():
    """The work done on the soil around a closed cycle in z, the integral of the acting
    resistance r dz, is positive: a small unload-reload cycle, and deep uplifts that
    mobilise and decay the suction, repeated."""
    d = 0.2
    for zs in ([0.0, 0.05, 0.045, 0.05], [0.0, 0.1, 0.03, 0.1, 0.03, 0.1]):
        z, _, r = soil_history(soil_of(lam_suc=0.2), zs, step=1e-4)
        turn = [len(cycle(zs[: j + 2], 1e-4)) - 1 for j in range(len(zs) - 1)]
        for i0, i1 in zip(turn[:-2:2], turn[2::2], strict=True):
            assert z[i1] == pytest.approx(z[i0], abs=1e-12)
            work = np.sum(0.5 * (r[i0 + 1 : i1 + 1] + r[i0:i1]) * np.diff(z[i0 : i1 + 1]))
            assert work > 1e-3 * np_backbone(zs[1], d, **SOIL) * (zs[1] - zs[2])


def test_soil_rates_are_rate_independent():
    """soil_rates is positively homogeneous of degree one in z': the path, not its speed,
    sets the states (random states in and out of the band, both directions)."""
    soil, d = soil_of(), jnp.full(64, 0.2)
    rng = np.random.default_rng(3)
    z = jnp.asarray(rng.uniform(-0.01, 0.1, 64))
    scale = np_backbone(0.1, 0.2, **SOIL)
    state = jnp.asarray(
        np.stack(
            [
                rng.uniform(-scale, scale, 64),
                rng.uniform(0, 0.1, 64),
                rng.uniform(0, 0.05, 64),
                rng.uniform(0, 0.15, 64),
            ],
            axis=-1,
        )
    )
    v = jnp.asarray(rng.normal(size=64))
    f1 = np.asarray(soil_rates(soil, z, v, state, d))
    for c in (1e-3, 7.0):
        np.testing.assert_allclose(
            np.asarray(soil_rates(soil, z, c * v, state, d)), c * f1, rtol=1e-12, atol=0
        )


def test_gradient_of_a_soil_cycle_wrt_shear_strength():
    """Reverse-mode derivatives (jax.grad's) of the work, the final resistance and the
    final decay distance s of a prescribed path that mobilises and decays suction,
    re-penetrates past z_m and uplifts into a second decay (Heun in z, steps of 5e-4 D)
    with respect to s_u0 are finite and agree with central finite differences."""
    soil, d = soil_of(lam_suc=0.2), jnp.asarray([0.2])
    path = jnp.asarray(cycle([0.0, 0.08, 0.01, 0.1, 0.06], step=5e-4))

    def run(s_u0):
        s = eqx.tree_at(lambda s: s.shear_strength, soil, s_u0)

        def step(carry, pair):
            state, work = carry
            z0, z1 = pair
            dz = z1 - z0
            f0 = soil_rates(s, z0[None], dz[None], state, d)
            f1 = soil_rates(s, z1[None], dz[None], state + f0, d)
            new = state + 0.5 * (f0 + f1)
            r0, r1 = acting_resistance(s, state, d)[0], acting_resistance(s, new, d)[0]
            return (new, work + 0.5 * (r0 + r1) * dz), None

        (state, work), _ = jax.lax.scan(step, (jnp.zeros((1, 4)), 0.0), (path[:-1], path[1:]))
        return jnp.stack([work, acting_resistance(s, state, d)[0], state[0, 3]])

    s0 = jnp.asarray(SOIL["s_u0"])
    grad = np.asarray(jax.jit(jax.jacrev(run))(s0))  # reverse mode, as jax.grad
    run = jax.jit(run)
    h = 1e-5 * float(s0)  # small enough not to straddle the gates' kinks
    fd = np.asarray((run(s0 + h) - run(s0 - h)) / (2 * h))
    assert np.all(np.isfinite(grad))
    np.testing.assert_allclose(grad[:2], fd[:2], rtol=1e-6)
    assert abs(fd[2]) > 0 and grad[2] == pytest.approx(fd[2], rel=1e-4)  # decay distance


def test_soil_dynamics_holds_a_pull_by_suction():
    """A block on soil with an upward pull above its weight: it rises a little and
    hangs on the soil's suction, q = (W - F) / l < 0 with |q| < f_suc P_b (force balance)."""
    d, mass = 0.2, 200.0
    w = mass * G * LENGTH / 2
    zs = brentq(lambda zz: np_backbone(zz, d, **SOIL) * LENGTH / 2 - w, 1e-12, d)
    pull = w + 0.3 * SOIL["f_suc"] * np_backbone(zs, d, **SOIL) * LENGTH / 2
    text = block_text(soil_table(), loads=(0.0, 0.0, pull), mass=mass).replace(
        "damping = 0.0", "damping = 2.0e4"
    )
    cfg = parse_config(text)
    _, model, _ = model_from(text)
    r0 = np.array([cfg.data["riser"]["bottom"]["position"], cfg.data["riser"]["top"]["position"]])
    r0[:, 2] = -DEPTH - zs
    y0 = initial_state(model, jnp.asarray(r0))
    ts = jnp.linspace(0.25, 1.0, 4)
    sol = eqx.filter_jit(solve_dynamics)(
        model, y0, 0.0, 1.0, ts, solver="verlet", dt0=1e-4, max_steps=200_000
    )
    q = np.asarray(sol.ys.soil[-1, :, 0])
    np.testing.assert_allclose(q, (w - pull) / (LENGTH / 2), rtol=1e-4)
    z = np.asarray(penetration(model, sol.ys.position[-1]))
    assert np.all(z > 0) and np.all(z < zs)
    assert np.all(np.abs(sol.ys.velocity[-1]) < 1e-4)


def test_gradient_of_static_penetration_wrt_shear_strength():
    model = soil_model()
    w = M * G * LENGTH / 2

    def depth(s_u0):
        m = eqx.tree_at(lambda m: m.environment.seabed.soil.shear_strength, model, s_u0)
        r = m.boundary.anchor

        def residual(u, _):  # in u = log z: Newton stays in contact
            rr = r.at[:, 2].set(-DEPTH - jnp.exp(u))
            return seabed_forces(m, rr, jnp.zeros_like(rr))[:, 2] / w - 1.0

        solver = optx.Newton(rtol=1e-10, atol=1e-10)
        sol = optx.root_find(residual, solver, jnp.full(2, jnp.log(1e-3)), max_steps=256)
        return jnp.exp(sol.value[0])

    s0 = jnp.asarray(SOIL["s_u0"])
    g = float(jax.grad(depth)(s0))
    h = 1e-4 * float(s0)
    fd = float((depth(s0 + h) - depth(s0 - h)) / (2 * h))
    assert g == pytest.approx(fd, rel=1e-6)
    # and the implicit derivative of the numpy backbone: dz/ds = -(dP/ds) / (dP/dz)
    d, z = 0.2, float(depth(s0))
    e = 1e-6
    dpds = (
        np_backbone(z, d, **{**SOIL, "s_u0": SOIL["s_u0"] * (1 + e)})
        - np_backbone(z, d, **{**SOIL, "s_u0": SOIL["s_u0"] * (1 - e)})
    ) / (2 * e * SOIL["s_u0"])
    dpdz = (np_backbone(z * (1 + e), d, **SOIL) - np_backbone(z * (1 - e), d, **SOIL)) / (2 * e * z)
    assert g == pytest.approx(-dpds / dpdz, rel=1e-5)
    assert g < 0  # stronger soil, shallower embedment


def test_linear_flat_seabed_is_unchanged():
    """Without the new keys the seabed is the flat, linear, isotropic one: the pytree's
    optional parts stay None, and the forces are those of the spring-damper law."""
    _, model, _ = model_from(block_text("friction = 0.4"))  # damping = 0
    sb = model.environment.seabed
    assert sb.soil is None and sb.normal is None and sb.friction_axial is None
    r = jnp.array([[0.0, 0.0, -DEPTH - 1e-3], [1.0, 0.0, -DEPTH + 1e-3]])
    v = jnp.array([[0.3, -0.4, -0.1], [0.0, 0.0, 0.0]])
    f = np.asarray(seabed_forces(model, r, v))
    normal = 0.5 * K * 1e-3
    np.testing.assert_allclose(
        f[0],
        [
            -0.4 * normal * 0.3 / np.hypot(0.5, V_EPS),
            0.4 * normal * 0.4 / np.hypot(0.5, V_EPS),
            normal,
        ],
        rtol=1e-9,
    )
    np.testing.assert_array_equal(f[1], 0.0)


@pytest.mark.parametrize(
    "extra,slope,needle",
    [
        ('model = "soil"', 0.0, "environment.seabed.soil.shear_strength: required when"),
        ("", 50.0, "environment.seabed.slope_deg"),
        ('model = "clay"', 0.0, "environment.seabed.model"),
        ("friction_axial = -0.1", 0.0, "environment.seabed.friction_axial"),
        (
            'model = "soil"\n[environment.seabed.soil]\nshear_strength = 1e3\nsuction_decay = 0',
            0.0,
            "environment.seabed.soil.suction_decay",
        ),
        (
            'model = "soil"\n[environment.seabed.soil]\nshear_strength = 1e3\n'
            "repenetration_offset = 1.5",
            0.0,
            "environment.seabed.soil.repenetration_offset",
        ),
        (
            'model = "soil"\n[environment.seabed.soil]\nshear_strength = 1e3\nsuction_ratio = 2.0',
            0.0,
            "environment.seabed.soil.suction_ratio",
        ),
    ],
)
def test_bad_seabed_input_is_one_line(extra, slope, needle):
    with pytest.raises(ConfigError) as err:
        parse_config(block_text(extra, slope=slope))
    msg = str(err.value)
    assert needle in msg and "\n" not in msg.strip()


@pytest.mark.slow
def test_interrupted_soil_run_resumes_to_the_same_file(tmp_path):
    """The soil states travel in the run's checkpoint: a run stopped after one chunk and
    resumed writes the uninterrupted run's file (a pipe on soil, pinned at both ends, in
    a current ramped in across it)."""
    import h5py

    from vivjax import _pipeline as pipeline
    from vivjax._io.config import parse_config

    text = f"""
[environment]
water_depth = 100.0
[environment.seabed]
{soil_table()}
[riser]
length = 20.0
segments = 6
outer_diameter = 0.3
inner_diameter = 0.25
bending_stiffness = 1.0e4
[riser.bottom]
position = [0.0, 0.0, -100.0]
[riser.top]
position = [20.0, 0.0, -100.0]
[environment.current]
profile = "uniform"
surface_speed = 2.0
heading_deg = 90.0
ramp = 0.1
[simulation]
solver = "verlet"
duration = 0.6
output_interval = 0.1
chunk_outputs = 2
"""
    config = parse_config(text)
    whole = tmp_path / "whole.h5"
    pipeline.run_dynamics(config, whole, progress=False)
    cut = tmp_path / "cut.h5"
    calls = {"n": 0}

    def stop_after_one():
        calls["n"] += 1
        return calls["n"] == 1

    with pytest.raises(pipeline.RunInterrupted):
        pipeline.run_dynamics(config, cut, progress=False, stop=stop_after_one)
    pipeline.run_dynamics(config, cut, progress=False, resume=True)
    with h5py.File(whole) as a, h5py.File(cut) as b:
        assert a["checkpoint/soil"].attrs["units"] == "N/m, m, m, m"
        np.testing.assert_array_equal(a["checkpoint/soil"][...], b["checkpoint/soil"][...])
        np.testing.assert_array_equal(a["nodes/position"][...], b["nodes/position"][...])
        moved = a["nodes/position"][-1, 3] - a["nodes/position"][0, 3]
        assert abs(moved[1]) > 1e-6  # the current drags the pipe: the soil states matter
