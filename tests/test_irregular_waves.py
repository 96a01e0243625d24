"""Tests of vivjax._physics.irregular_waves: spectra, discretisation, stretched kinematics.

References: DNV-RP-C205 3.5.5 (JONSWAP, Pierson-Moskowitz) and 3.5.8 (cos^n spreading),
Wheeler (1970) stretching, linear (Airy) kinematics (docs/references.md#irregular-seas).
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.signal import welch

from vivjax._io.build import build_model
from vivjax._io.config import ConfigError, parse_config
from vivjax._physics.irregular_waves import (
    FREQUENCY_BAND,
    IrregularWaves,
    dnv_peak_enhancement,
    jonswap_spectrum,
    make_irregular_waves,
    pierson_moskowitz_spectrum,
    spreading_function,
)
from vivjax._solvers.simulate import initial_state, solve_dynamics

from cases import forced_riser
from support import straight

G = 9.81
HS, TP, GAMMA = 4.0, 10.0, 3.3
WP = 2.0 * math.pi / TP
DEPTH = 80.0

# DNV-RP-C205's normalisation A_gamma = 1 - 0.287 ln(gamma) is an approximation: the area
# of the spectrum is Hs^2 / 16 within 0.25 % for gamma <= 5 (quadrature); 1 % is the bound
# the normalisation is meant to meet.
M0_NORMALISATION_RTOL = 1e-2
# Bin areas by 4-point Gauss-Legendre against adaptive quadrature of the band.
BIN_AREA_RTOL = 1e-7
# m2 of the components: each bin's energy at a random frequency in the bin, a randomised
# midpoint rule (0.3 % on these seeds with 200 bins).
DISCRETE_M2_RTOL = 1e-2
# One 3-hour record: over seeds 0-11 the variance was within 0.9 % and the zero-crossing
# period within 2.5 % of the band's m0 and 2 pi sqrt(m0 / m2).
RECORD_VARIANCE_RTOL = 0.03
RECORD_TZ_RTOL = 0.04
# Closed forms: float64 evaluations of the same expressions (wavenumbers by brentq).
CLOSED_FORM_RTOL = 1e-9
FD_ACCELERATION_RTOL = 1e-6
GRADIENT_FD_RTOL = 1e-6


@eqx.filter_jit
def _evaluate(waves, what, t, x):
    return getattr(waves, what)(t, x)


# Jitted evaluations; t goes in as an array so that each time does not compile anew.
def elevation(waves, t, x):
    return _evaluate(waves, "elevation", jnp.asarray(t, jnp.float64), x)


def velocity(waves, t, x):
    return _evaluate(waves, "velocity", jnp.asarray(t, jnp.float64), x)


def acceleration(waves, t, x):
    return _evaluate(waves, "acceleration", jnp.asarray(t, jnp.float64), x)


def np_wavenumber(omega, depth, gravity=G):
    """Root of omega^2 = g k tanh(k d) by bracketing (SciPy brentq)."""
    k_deep, k_shallow = omega**2 / gravity, omega / math.sqrt(gravity * depth)
    return brentq(
        lambda k: gravity * k * math.tanh(k * depth) - omega**2,
        0.5 * min(k_deep, k_shallow),
        2.0 * max(k_deep, k_shallow),
        xtol=1e-15,
        rtol=1e-15,
        maxiter=500,
    )


def band_moment(n, gamma=GAMMA, hs=HS, tp=TP, band=FREQUENCY_BAND):
    wp = 2.0 * math.pi / tp

    def f(w):
        return w**n * float(jonswap_spectrum(w, hs, tp, gamma))

    return quad(f, band[0] * wp, band[1] * wp, points=[wp], limit=400, epsabs=0.0)[0]


def sea(**kw):
    args = dict(gamma=GAMMA, seed=0)
    args.update(kw)
    depth = args.pop("depth", DEPTH)
    return make_irregular_waves("jonswap", HS, TP, 20.0, depth, G, **args)


def np_stretched(waves, t, points):
    """Elevation, velocity and acceleration in NumPy from the components' frequencies,
    amplitudes, directions and phases (wavenumbers by brentq): linear (Airy) theory at the
    Wheeler height z' = (z - eta) d / (d + eta), the acceleration d/dt at fixed x."""
    c = waves.components()
    om, amp, beta, ph = (np.asarray(v) for v in (c.omega, c.amplitude, c.direction, c.phase))
    d = float(waves.depth)
    k = np.array([np_wavenumber(w, d) for w in om])
    out = []
    for x, y, z in np.asarray(points):
        psi = k * (x * np.cos(beta) + y * np.sin(beta)) - om * t + ph
        eta = np.sum(amp * np.cos(psi))
        eta_t = np.sum(amp * om * np.sin(psi))
        zs = (z - eta) * d / (d + eta)
        dzs = -eta_t * d * (z + d) / (d + eta) ** 2
        # deep water (k d > 40): the ratios are e^{k z'} to 1e-34; cosh and sinh overflow
        deep = k * d > 40.0
        kd = np.where(deep, 1.0, k * d)
        ks = np.where(deep, 1.0, k * (zs + d))
        ch = np.where(deep, np.exp(k * zs), np.cosh(ks) / np.sinh(kd))
        sh = np.where(deep, np.exp(k * zs), np.sinh(ks) / np.sinh(kd))
        uh, w = amp * om * ch * np.cos(psi), amp * om * sh * np.sin(psi)
        ah = amp * om**2 * ch * np.sin(psi) + dzs * k * amp * om * sh * np.cos(psi)
        aw = -amp * om**2 * sh * np.cos(psi) + dzs * k * amp * om * ch * np.sin(psi)

        def vec(h, v):
            return np.array([np.sum(h * np.cos(beta)), np.sum(h * np.sin(beta)), np.sum(v)])

        out.append((eta, vec(uh, w), vec(ah, aw)))
    return out


# ---------------------------------------------------------------------------------------
# Spectra
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0])
def test_spectrum_area_is_hs_squared_over_16(gamma):
    m0 = band_moment(0, gamma, band=(0.05, 100.0))
    assert m0 == pytest.approx(HS**2 / 16, rel=M0_NORMALISATION_RTOL)


def test_spectrum_peaks_at_one_over_tp():
    w = np.linspace(0.3 * WP, 3.0 * WP, 200_001)
    for gamma in (1.0, 3.3, 7.0):
        s = np.asarray(jonswap_spectrum(w, HS, TP, gamma))
        assert abs(w[np.argmax(s)] - WP) <= w[1] - w[0]


def test_pierson_moskowitz_and_jonswap():
    w = np.linspace(0.2, 3.0, 501)
    pm = np.asarray(pierson_moskowitz_spectrum(w, HS, TP))
    # Pierson-Moskowitz in Phillips' form alpha g^2 w^-5 exp(-5/4 (wp/w)^4), whose area is
    # alpha g^2 / (5 wp^4): the same spectrum for alpha = (5/16) Hs^2 wp^4 / g^2.
    alpha = 5.0 / 16.0 * HS**2 * WP**4 / G**2
    phillips = alpha * G**2 * w**-5 * np.exp(-1.25 * (WP / w) ** 4)
    np.testing.assert_allclose(pm, phillips, rtol=1e-13)
    assert alpha * G**2 / (5 * WP**4) == pytest.approx(HS**2 / 16, rel=1e-14)
    np.testing.assert_array_equal(np.asarray(jonswap_spectrum(w, HS, TP, 1.0)), pm)
    # JONSWAP / PM = A_gamma gamma^r: A_gamma gamma at the peak, A_gamma far from it
    a_gamma = 1.0 - 0.287 * math.log(GAMMA)

    def ratio(om):
        return float(jonswap_spectrum(om, HS, TP, GAMMA) / pierson_moskowitz_spectrum(om, HS, TP))

    assert ratio(WP) == pytest.approx(a_gamma * GAMMA, rel=1e-13)
    assert ratio(2.5 * WP) == pytest.approx(a_gamma, rel=1e-13)
    sigma = 0.09  # above the peak
    r = math.exp(-0.5 * (0.1 / sigma) ** 2)
    assert ratio(1.1 * WP) == pytest.approx(a_gamma * GAMMA**r, rel=1e-12)


def test_dnv_peak_enhancement_rule():
    # gamma = 5 below Tp / sqrt(Hs) = 3.6, exp(5.75 - 1.15 phi) between, 1 from 5 on
    assert float(dnv_peak_enhancement(4.0, 6.0)) == 5.0
    assert float(dnv_peak_enhancement(4.0, 8.4)) == pytest.approx(math.exp(5.75 - 1.15 * 4.2))
    assert float(dnv_peak_enhancement(4.0, 12.0)) == 1.0
    w = make_irregular_waves("jonswap", 4.0, 8.4, 0.0, DEPTH, G)
    assert float(w.gamma) == pytest.approx(math.exp(5.75 - 1.15 * 4.2))


@pytest.mark.parametrize("n", [2.0, 5.0, 20.0])
def test_spreading_function_is_a_density(n):
    area = quad(lambda th: float(spreading_function(th, n)), -math.pi / 2, math.pi / 2)[0]
    assert area == pytest.approx(1.0, rel=1e-10)
    assert float(spreading_function(0.6 * math.pi, n)) == 0.0


def test_sampled_directions_follow_cos_n():
    # E[cos theta] of cos^n over |theta| < pi/2 is the ratio of Wallis integrals; for
    # n = 2 it is (4/3) / (pi/2) = 8 / (3 pi).
    def wallis(p):
        return quad(lambda th: math.cos(th) ** p, -math.pi / 2, math.pi / 2)[0]

    for n, mean_cos in ((2.0, 8.0 / (3.0 * math.pi)), (6.0, wallis(7.0) / wallis(6.0))):
        w = sea(spreading_exponent=n, components=2000)
        spread = np.asarray(w.spread)
        assert np.all(np.abs(spread) <= math.pi / 2)
        assert np.mean(np.cos(spread)) == pytest.approx(mean_cos, rel=1e-3)
        assert abs(np.mean(spread)) < 0.01  # symmetric about the heading
    assert np.all(np.asarray(sea().spread) == 0.0)  # long-crested by default


# ---------------------------------------------------------------------------------------
# Discretisation and one long realisation
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("gamma", [1.0, GAMMA])
def test_discretised_moments(gamma):
    m0_band, m2_band = band_moment(0, gamma), band_moment(2, gamma)
    for seed in range(3):
        c = sea(gamma=gamma, seed=seed).components()
        var = np.asarray(c.amplitude) ** 2 / 2
        om = np.asarray(c.omega)
        assert np.sum(var) == pytest.approx(m0_band, rel=BIN_AREA_RTOL)
        assert np.sum(var) == pytest.approx(HS**2 / 16, rel=M0_NORMALISATION_RTOL)
        assert np.sum(var * om**2) == pytest.approx(m2_band, rel=DISCRETE_M2_RTOL)
        # one component per bin, at a random place in it: distinct, increasing frequencies
        edges = WP * np.linspace(*FREQUENCY_BAND, om.size + 1)
        assert np.all((om > edges[:-1]) & (om < edges[1:]))
        k = np.asarray(c.wavenumber)
        np.testing.assert_allclose(G * k * np.tanh(k * DEPTH), om**2, rtol=1e-12)


def test_long_record_variance_zero_crossing_period_and_peak():
    w = sea()
    dt, duration = 0.25, 3 * 3600.0
    ts = jnp.arange(0.0, duration, dt)
    x = jnp.zeros((1, 3))
    eta = np.asarray(jax.jit(jax.vmap(lambda t: w.elevation(t, x)[0]))(ts))
    m0, m2 = band_moment(0), band_moment(2)
    assert eta.var() == pytest.approx(m0, rel=RECORD_VARIANCE_RTOL)
    up = np.sum((eta[:-1] < 0.0) & (eta[1:] >= 0.0))
    assert duration / up == pytest.approx(2 * math.pi * math.sqrt(m0 / m2), rel=RECORD_TZ_RTOL)
    f, p = welch(eta, fs=1.0 / dt, nperseg=1024)
    assert abs(f[np.argmax(p)] - 1.0 / TP) < f[1]  # one of the two bins around 1 / Tp


def test_seed_reproducibility():
    a, b, c = sea(seed=7), sea(seed=7), sea(seed=8)
    for field in ("offsets", "phases", "spread"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.allclose(a.phases, c.phases)
    x = jnp.asarray([[3.0, 1.0, -4.0]])
    np.testing.assert_array_equal(velocity(a, 12.0, x), velocity(b, 12.0, x))
    assert not np.allclose(velocity(a, 12.0, x), velocity(c, 12.0, x))


# ---------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("depth", [DEPTH, 3000.0])
def test_kinematics_against_linear_closed_forms(depth):
    w = sea(depth=depth, components=12, spreading_exponent=4.0)
    pts = jnp.asarray([[0.0, 0.0, -3.0], [25.0, -10.0, -30.0], [-40.0, 7.0, -70.0]])
    for t in (0.0, 4.3, 17.9):
        ref = np_stretched(w, t, pts)
        eta = np.asarray(elevation(w, t, pts))
        u, a = np.asarray(velocity(w, t, pts)), np.asarray(acceleration(w, t, pts))
        for i, (eta_r, u_r, a_r) in enumerate(ref):
            assert eta[i] == pytest.approx(eta_r, rel=CLOSED_FORM_RTOL, abs=1e-12)
            np.testing.assert_allclose(u[i], u_r, rtol=CLOSED_FORM_RTOL, atol=1e-12)
            np.testing.assert_allclose(a[i], a_r, rtol=CLOSED_FORM_RTOL, atol=1e-12)


def test_single_component_deep_water_is_airy():
    # one component: at depth the stretching only shifts z by about eta (d >> eta)
    w = sea(components=1, depth=3000.0)
    c = w.components()
    a, om, k = float(c.amplitude[0]), float(c.omega[0]), float(c.wavenumber[0])
    x = jnp.asarray([[0.0, 0.0, -40.0]])
    t = 2.0
    psi = -om * t + float(c.phase[0])
    eta = a * math.cos(psi)
    zs = (-40.0 - eta) * 3000.0 / (3000.0 + eta)
    u = np.asarray(velocity(w, t, x))[0]
    beta = float(c.direction[0])
    speed = a * om * math.exp(k * zs)
    np.testing.assert_allclose(
        u, [speed * math.cos(psi) * math.cos(beta), speed * math.cos(psi) * math.sin(beta),
            speed * math.sin(psi)],
        rtol=CLOSED_FORM_RTOL,
    )  # fmt: skip


def test_wheeler_surface_is_linear_at_z0_and_dry_above():
    w = sea(components=30, spreading_exponent=2.0)
    c = w.components()
    for t in (1.0, 6.0, 13.0):
        xy = jnp.asarray([[5.0, -2.0, 0.0]])
        eta = float(elevation(w, t, xy)[0])
        on = jnp.asarray([[5.0, -2.0, eta - 1e-9]])  # on the surface, to rounding
        # linear kinematics at z = 0 (unstretched), in NumPy
        om, amp, beta, ph = (np.asarray(v) for v in (c.omega, c.amplitude, c.direction, c.phase))
        k = np.array([np_wavenumber(x, DEPTH) for x in om])
        psi = k * (5.0 * np.cos(beta) - 2.0 * np.sin(beta)) - om * t + ph
        coth = 1.0 / np.tanh(k * DEPTH)
        uh, wz = amp * om * coth * np.cos(psi), amp * om * np.sin(psi)
        expected = [np.sum(uh * np.cos(beta)), np.sum(uh * np.sin(beta)), np.sum(wz)]
        # 1e-9 m below eta: a change of about k_max |u| 1e-9 (k_max < 1 rad/m here)
        np.testing.assert_allclose(
            np.asarray(velocity(w, t, on))[0], expected, atol=1e-9 * np.linalg.norm(expected)
        )
        above = jnp.asarray([[5.0, -2.0, eta + 1e-6]])
        assert np.all(np.asarray(velocity(w, t, above)) == 0.0)
        assert np.all(np.asarray(acceleration(w, t, above)) == 0.0)
    # the seabed sees the linear seabed values, and below it the same
    bed, under = jnp.asarray([[0.0, 0.0, -DEPTH]]), jnp.asarray([[0.0, 0.0, -DEPTH - 5.0]])
    np.testing.assert_array_equal(velocity(w, 3.0, bed), velocity(w, 3.0, under))
    assert float(velocity(w, 3.0, bed)[0, 2]) == 0.0


def test_acceleration_is_the_time_derivative():
    w = sea(components=40, spreading_exponent=3.0, ramp=20.0)
    xy = jnp.asarray([[0.0, 0.0, 0.0], [10.0, 5.0, 0.0], [0.0, 3.0, 0.0]])
    h = 1e-4
    for t in (5.0, 12.0, 31.0):  # inside and after the ramp
        # 0.3 m under the surface (the stretching term matters most there), 12 m and 60 m
        eta = elevation(w, t, xy)
        pts = xy.at[:, 2].set(jnp.asarray([eta[0] - 0.3, -12.0, -60.0]))
        assert np.all(np.asarray(pts[:, 2]) < eta - 0.05)  # wet for the whole stencil
        fd = (velocity(w, t + h, pts) - velocity(w, t - h, pts)) / (2 * h)
        a = acceleration(w, t, pts)
        np.testing.assert_allclose(a, fd, rtol=FD_ACCELERATION_RTOL, atol=1e-9)
        jvp = jax.jvp(lambda tt, p=pts: velocity(w, tt, p), (jnp.asarray(t),), (jnp.asarray(1.0),))[
            1
        ]
        np.testing.assert_allclose(a, jvp, rtol=1e-10, atol=1e-13)


def test_start_ramp():
    ramp = 30.0
    ramped, full = sea(ramp=ramp), sea()
    x = jnp.asarray([[0.0, 0.0, -2.0], [4.0, 0.0, -20.0]])
    assert np.all(np.asarray(velocity(ramped, 0.0, x)) == 0.0)
    assert np.all(np.asarray(acceleration(ramped, 0.0, x)) == 0.0)  # f(0) = f'(0) = 0
    np.testing.assert_allclose(velocity(ramped, 15.0, x), 0.5 * velocity(full, 15.0, x))
    for t in (30.0, 41.0):
        np.testing.assert_array_equal(velocity(ramped, t, x), velocity(full, t, x))
        np.testing.assert_allclose(acceleration(ramped, t, x), acceleration(full, t, x))
    np.testing.assert_array_equal(ramped.elevation(3.0, x), full.elevation(3.0, x))


def test_gradients_match_finite_differences():
    w = sea(components=50, spreading_exponent=2.0)
    x = jnp.asarray([[2.0, 1.0, -0.5], [0.0, 0.0, -15.0]])

    @jax.jit
    def loads(p):  # p = (Hs, Tp, gamma)
        m = eqx.tree_at(lambda m: (m.significant_height, m.peak_period, m.gamma), w, tuple(p))
        return jnp.sum(m.velocity(7.0, x) ** 2) + jnp.sum(m.acceleration(7.0, x))

    p0 = jnp.asarray([HS, TP, GAMMA])
    grad = np.asarray(jax.jit(jax.grad(loads))(p0))
    for i, name in enumerate(("significant_height", "peak_period", "gamma")):
        h = 1e-6 * float(p0[i])
        fd = (float(loads(p0.at[i].add(h))) - float(loads(p0.at[i].add(-h)))) / (2 * h)
        assert grad[i] == pytest.approx(fd, rel=GRADIENT_FD_RTOL), name


def test_jit_vmap_and_finite_gradients_in_deep_water_and_dry_points():
    w = sea(depth=3000.0, components=20)
    x = jnp.asarray([[0.0, 0.0, 5.0], [0.0, 0.0, -1.0], [0.0, 0.0, -2900.0], [0.0, 0.0, -3010.0]])
    hs = jnp.asarray([1.0, 3.0, 6.0])

    def vel(h):
        return eqx.tree_at(lambda m: m.significant_height, w, h).velocity(4.0, x)

    batched = jax.jit(jax.vmap(vel))(hs)
    for i, h in enumerate(hs):
        m = eqx.tree_at(lambda m: m.significant_height, w, h)
        np.testing.assert_allclose(batched[i], velocity(m, 4.0, x), rtol=1e-13, atol=1e-16)
    grads = eqx.filter_jit(
        eqx.filter_grad(lambda m: jnp.sum(m.acceleration(4.0, x) + m.velocity(4.0, x)))
    )(w)
    leaves = jax.tree_util.tree_leaves(grads)
    assert all(np.all(np.isfinite(np.asarray(v))) for v in leaves)
    assert np.all(np.asarray(velocity(w, 4.0, x))[0] == 0.0)  # 5 m above the mean surface


# ---------------------------------------------------------------------------------------
# Config and a short run
# ---------------------------------------------------------------------------------------
def with_waves(body: str) -> str:
    return forced_riser() + "\n[environment.waves]\n" + body


def test_config_builds_an_irregular_sea():
    cfg = parse_config(
        with_waves(
            'theory = "jonswap"\nsignificant_height = 3.0\npeak_period = 8.0\ngamma = 2.0\n'
            "heading_deg = 90.0\nspreading_exponent = 4.0\ncomponents = 64\nseed = 3\n"
            "ramp = 16.0\n"
        )
    )
    model, _ = build_model(cfg)
    w = model.environment.waves
    assert isinstance(w, IrregularWaves)
    assert (float(w.significant_height), float(w.peak_period), float(w.gamma)) == (3.0, 8.0, 2.0)
    assert float(w.heading) == pytest.approx(math.pi / 2)
    assert w.offsets.shape == (64,) and float(w.ramp) == 16.0
    ref = make_irregular_waves(
        "jonswap", 3.0, 8.0, 90.0, 60.0, G, gamma=2.0, spreading_exponent=4.0,
        components=64, seed=3, ramp=16.0,
    )  # fmt: skip
    np.testing.assert_array_equal(w.phases, ref.phases)
    pm, _ = build_model(
        parse_config(
            with_waves('theory = "pierson_moskowitz"\nsignificant_height = 2.0\npeak_period = 9.0')
        )
    )
    assert float(pm.environment.waves.gamma) == 1.0


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('theory = "jonswap"\npeak_period = 8.0', "environment.waves.significant_height: required"),
        ('theory = "jonswap"\nsignificant_height = 3.0', "environment.waves.peak_period: required"),
        (
            'theory = "jonswap"\nsignificant_height = 3.0\npeak_period = 8.0\ngamma = 9.0',
            "environment.waves.gamma = 9.0: must be <= 7",
        ),
        (
            'theory = "pierson_moskowitz"\nsignificant_height = 3.0\npeak_period = 8.0\n'
            "gamma = 3.3",
            "environment.waves.gamma = 3.3: pierson_moskowitz has gamma = 1",
        ),
        (
            'theory = "jonswap"\nsignificant_height = 3.0\npeak_period = 8.0\n'
            "spreading_exponent = 0.0",
            "environment.waves.spreading_exponent = 0.0: must be > 0",
        ),
        (
            'theory = "jonswap"\nsignificant_height = 3.0\npeak_period = 8.0\ncomponents = 0',
            "environment.waves.components = 0: must be >= 1",
        ),
        (
            'theory = "jonswap"\nsignificant_height = -3.0\npeak_period = 8.0',
            "environment.waves.significant_height = -3.0: must be > 0",
        ),
        (
            'theory = "jonswap"\nsignificant_height = 3.0\npeak_period = 8.0\nheight = 2.0',
            "environment.waves.height = 2.0: not used by theory = 'jonswap'",
        ),
        (
            'theory = "airy"\nheight = 2.0\nsignificant_height = 3.0',
            "environment.waves.significant_height = 3.0: only for theory = 'jonswap'",
        ),
        ('theory = "jonswop"', "did you mean 'jonswap'?"),
    ],
)
def test_config_errors_are_one_line(body, message):
    with pytest.raises(ConfigError) as err:
        parse_config(with_waves(body))
    assert len(err.value.problems) == 1, err.value.problems
    assert message in err.value.problems[0]
    assert "\n" not in err.value.problems[0]


def test_make_irregular_waves_refuses_bad_values():
    for kwargs, text in (
        (dict(seed=-1), "waves.seed = -1"),
        (dict(components=0), "waves.components = 0"),
        (dict(gamma=0.5), "waves.gamma = 0.5"),
        (dict(spreading_exponent=-2.0), "waves.spreading_exponent = -2.0"),
    ):
        with pytest.raises(ValueError, match=text):
            make_irregular_waves("jonswap", HS, TP, 0.0, DEPTH, G, **kwargs)
    with pytest.raises(ValueError, match="waves.peak_period = 0.0"):
        make_irregular_waves("jonswap", HS, 0.0, 0.0, DEPTH, G)
    with pytest.raises(ValueError, match="not an irregular sea"):
        make_irregular_waves("airy", HS, TP, 0.0, DEPTH, G)


def test_short_run_in_an_irregular_sea():
    """The 6-segment riser of cases.forced_riser (top 10 m below the surface) in Hs 3 m,
    Tp 6 s, spread waves: 1.5 s of Verlet from the straight line, finite, and moved by
    the waves (against the same run with Hs 1e-9 m)."""
    text = with_waves(
        'theory = "jonswap"\nsignificant_height = 3.0\npeak_period = 6.0\n'
        "components = 16\nspreading_exponent = 2.0\nheading_deg = 30.0"
    )
    model, _ = build_model(parse_config(text))
    y0 = initial_state(model, straight(text))
    ts = jnp.linspace(0.5, 1.5, 3)

    @eqx.filter_jit
    def run(m):
        sol = solve_dynamics(m, y0, 0.0, 1.5, ts, solver="verlet")
        return sol.ys.position, sol.ys.velocity

    pos, vel = run(model)
    calm = eqx.tree_at(
        lambda m: m.environment.waves.significant_height, model, jnp.asarray(1e-9, jnp.float64)
    )
    calm_pos, _ = run(calm)
    assert np.all(np.isfinite(np.asarray(pos))) and np.all(np.isfinite(np.asarray(vel)))
    moved = np.max(np.abs(np.asarray(pos) - np.asarray(calm_pos)))
    assert 1e-4 < moved < 1.0
