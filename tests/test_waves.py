"""Tests of vivjax._physics.waves: dispersion, Airy and Stokes second-order kinematics."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

from vivjax._physics.waves import (
    AbstractWaves,
    AiryWaves,
    NoWaves,
    Stokes2Waves,
    make_waves,
    wavenumber,
)

G = 9.81
# Residual of the dispersion relation: the library promises rounding level, 1e-12 leaves
# a factor of about 1e3 over float64 rounding of omega^2.
DISPERSION_RESIDUAL_RTOL = 1e-12
# Against a SciPy root (brentq xtol 1e-15): looser than the residual by the condition of
# the root in shallow water.
DISPERSION_ROOT_RTOL = 1e-10
# Closed-form comparisons: both sides are float64 evaluations of the same expressions.
CLOSED_FORM_RTOL = 1e-11
# Divergence and curl from jacfwd, relative to k |u|: rounding only.
POTENTIAL_FLOW_RTOL = 1e-10
# Central difference in time with dt = 1e-4 T: truncation (2 omega dt)^2 / 6 ~ 3e-8 for the
# second harmonic, so 1e-6 is a factor of 30 looser.
FD_TIME_STEP_FRACTION = 1e-4
FD_ACCELERATION_RTOL = 1e-6
# Stokes minus Airy is exactly the second-order term (proportional to H^2), so the relative
# difference over H / L is constant up to rounding.
STEEPNESS_SCALING_RTOL = 1e-8
# Gradient against central differences in height (step 1e-6 H).
GRADIENT_FD_RTOL = 1e-6

DEPTH = 50.0
PERIOD = 8.0
HEIGHT = 4.0
HEADING = math.radians(30.0)
PHASE = 0.3


# ---------------------------------------------------------------------------------------
# Independent NumPy reference (Dean and Dalrymple 1991, ch. 11, in the L, T, C form).
# ---------------------------------------------------------------------------------------
def np_wavenumber(omega, depth, gravity=G):
    """Root of omega^2 = g k tanh(k d) by bracketing (SciPy brentq)."""

    def f(k):
        return gravity * k * np.tanh(k * depth) - omega**2

    k_deep = omega**2 / gravity
    k_shallow = omega / np.sqrt(gravity * depth)
    return brentq(
        f,
        0.5 * min(k_deep, k_shallow),
        2.0 * max(k_deep, k_shallow),
        xtol=1e-15,
        rtol=1e-15,
        maxiter=500,
    )


def np_stokes2(height, period, heading, depth, phase, t, points, order=2):
    """Elevation, velocity and local acceleration of Stokes waves (order 1 or 2) in NumPy.

    eta = H/2 cos th + (pi H^2 / 8L) cosh kh (2 + cosh 2kh) / sinh^3 kh cos 2th
    u   = (H/2)(gT/L) cosh k(h+z)/cosh kh cos th + (3/4)(pi H/L)^2 C cosh 2k(h+z)/sinh^4 kh cos 2th
    w   = (H/2)(gT/L) sinh k(h+z)/cosh kh sin th + (3/4)(pi H/L)^2 C sinh 2k(h+z)/sinh^4 kh sin 2th
    du/dt = (g pi H/L) cosh/cosh sin th + (3 pi^3 H^2/(L T^2)) cosh 2k(h+z)/sinh^4 kh sin 2th
    dw/dt = -(g pi H/L) sinh/cosh cos th - (3 pi^3 H^2/(L T^2)) sinh 2k(h+z)/sinh^4 kh cos 2th
    with th = k (x cos b + y sin b) - sigma t + phase, zero above eta.
    """
    p = np.asarray(points, dtype=float)
    sigma = 2.0 * np.pi / period
    k = np_wavenumber(sigma, depth)
    wavelength = 2.0 * np.pi / k
    celerity = wavelength / period
    kh = k * depth
    th = k * (p[:, 0] * np.cos(heading) + p[:, 1] * np.sin(heading)) - sigma * t + phase
    z = p[:, 2]
    s = z + depth
    second = 1.0 if order == 2 else 0.0
    eta = height / 2 * np.cos(th) + second * (np.pi * height**2 / (8 * wavelength)) * np.cosh(
        kh
    ) * (2 + np.cosh(2 * kh)) / np.sinh(kh) ** 3 * np.cos(2 * th)
    a_first = height / 2 * G * period / wavelength
    a_second = second * 0.75 * (np.pi * height / wavelength) ** 2 * celerity
    u = a_first * np.cosh(k * s) / np.cosh(kh) * np.cos(th) + a_second * np.cosh(
        2 * k * s
    ) / np.sinh(kh) ** 4 * np.cos(2 * th)
    w = a_first * np.sinh(k * s) / np.cosh(kh) * np.sin(th) + a_second * np.sinh(
        2 * k * s
    ) / np.sinh(kh) ** 4 * np.sin(2 * th)
    b_first = G * np.pi * height / wavelength
    b_second = second * 3 * np.pi**3 * height**2 / (wavelength * period**2)
    ut = b_first * np.cosh(k * s) / np.cosh(kh) * np.sin(th) + b_second * np.cosh(
        2 * k * s
    ) / np.sinh(kh) ** 4 * np.sin(2 * th)
    wt = -b_first * np.sinh(k * s) / np.cosh(kh) * np.cos(th) - b_second * np.sinh(
        2 * k * s
    ) / np.sinh(kh) ** 4 * np.cos(2 * th)
    wet = z <= eta
    vel = np.stack([u * np.cos(heading), u * np.sin(heading), w], axis=-1) * wet[:, None]
    acc = np.stack([ut * np.cos(heading), ut * np.sin(heading), wt], axis=-1) * wet[:, None]
    return eta, vel, acc


def _stokes(height=HEIGHT, period=PERIOD, depth=DEPTH, heading=HEADING, phase=PHASE):
    return Stokes2Waves(height, period, heading, depth, G, phase)


def _airy(height=HEIGHT, period=PERIOD, depth=DEPTH, heading=HEADING, phase=PHASE):
    return AiryWaves(height, period, heading, depth, G, phase)


def _sample_points():
    """Submerged points, one just under a crest, two above the surface, one at the bed."""
    return np.array(
        [
            [0.0, 0.0, -1.0],
            [12.0, -7.0, -10.0],
            [-30.0, 40.0, -35.0],
            [5.0, 5.0, -DEPTH],
            [20.0, 3.0, -0.2],
            [0.0, 0.0, 1.5],
            [7.0, 2.0, 30.0],
        ]
    )


# ---------------------------------------------------------------------------------------
# Dispersion
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "period, depth",
    [(20.0, 1.0), (60.0, 5.0), (8.0, 50.0), (12.0, 100.0), (5.0, 3000.0), (2.0, 1.0e4)],
    ids=["shallow", "very-shallow", "intermediate", "intermediate-2", "deep", "very-deep"],
)
def test_dispersion_relation(period, depth):
    omega = 2.0 * np.pi / period
    k = float(wavenumber(omega, depth, G))
    residual = abs(omega**2 - G * k * math.tanh(k * depth)) / omega**2
    assert residual < DISPERSION_RESIDUAL_RTOL
    k_ref = np_wavenumber(omega, depth)
    assert abs(k - k_ref) / k_ref < DISPERSION_ROOT_RTOL


def test_dispersion_vectorised_and_group_velocity():
    periods = jnp.array([3.0, 8.0, 15.0, 40.0])
    omega = 2.0 * jnp.pi / periods
    k = jax.jit(wavenumber)(omega, DEPTH, G)
    assert k.shape == (4,)
    assert np.all(
        np.abs(omega**2 - G * k * jnp.tanh(k * DEPTH)) / omega**2 < DISPERSION_RESIDUAL_RTOL
    )
    # dk/domega = 1 / c_g, c_g = (omega / 2k)(1 + 2kd / sinh 2kd).
    dk = jax.vmap(jax.grad(wavenumber), in_axes=(0, None, None))(omega, DEPTH, G)
    cg = omega / (2 * k) * (1 + 2 * k * DEPTH / jnp.sinh(2 * k * DEPTH))
    np.testing.assert_allclose(dk, 1 / cg, rtol=DISPERSION_ROOT_RTOL)


# ---------------------------------------------------------------------------------------
# Closed forms
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("t", [0.0, 1.7, 5.3])
def test_kinematics_match_closed_form(order, t):
    waves = _stokes() if order == 2 else _airy()
    points = _sample_points()
    eta_ref, vel_ref, acc_ref = np_stokes2(HEIGHT, PERIOD, HEADING, DEPTH, PHASE, t, points, order)
    x = jnp.asarray(points)
    eta = waves.elevation(t, x)
    vel = waves.velocity(t, x)
    acc = waves.acceleration(t, x)
    np.testing.assert_allclose(eta, eta_ref, rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_RTOL * HEIGHT)
    vel_scale = np.max(np.abs(vel_ref))
    acc_scale = np.max(np.abs(acc_ref))
    np.testing.assert_allclose(
        vel, vel_ref, rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_RTOL * vel_scale
    )
    np.testing.assert_allclose(
        acc, acc_ref, rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_RTOL * acc_scale
    )


def test_crest_point_between_mean_level_and_crest_is_wet():
    # At t = 0, x = 0 with phase 0 the crest (eta > H/2 at second order) is at the origin.
    waves = Stokes2Waves(HEIGHT, PERIOD, 0.0, DEPTH, G)
    eta = float(waves.elevation(0.0, jnp.zeros(3)))
    assert eta > HEIGHT / 2
    _, vel_ref, _ = np_stokes2(
        HEIGHT, PERIOD, 0.0, DEPTH, 0.0, 0.0, np.array([[0.0, 0.0, 0.5 * eta]])
    )
    vel = waves.velocity(0.0, jnp.array([0.0, 0.0, 0.5 * eta]))
    assert vel[0] > 0
    np.testing.assert_allclose(vel, vel_ref[0], rtol=CLOSED_FORM_RTOL, atol=1e-14)


def test_deep_water_no_overflow_matches_exponential_profile():
    # k d ~ 2200: cosh(k d) overflows float64; the formulas must not.
    depth, period, height = 5000.0, 3.0, 0.5
    omega = 2 * np.pi / period
    k = omega**2 / G
    waves = Stokes2Waves(height, period, 0.0, depth, G)
    z = jnp.array([-0.1, -2.0, -10.0, -depth, -depth - 5.0])
    x = jnp.stack([jnp.full_like(z, 0.4), jnp.zeros_like(z), z], axis=-1)
    t = 0.2
    vel = waves.velocity(t, x)
    acc = waves.acceleration(t, x)
    assert np.all(np.isfinite(vel)) and np.all(np.isfinite(acc))
    theta = k * 0.4 - omega * t
    # Deep water: second-order velocity vanishes, first order is a omega e^{kz}.
    u_ref = 0.5 * height * omega * np.exp(k * np.asarray(z))
    np.testing.assert_allclose(vel[:, 0], u_ref * np.cos(theta), rtol=CLOSED_FORM_RTOL, atol=1e-300)
    np.testing.assert_allclose(vel[:, 2], u_ref * np.sin(theta), rtol=CLOSED_FORM_RTOL, atol=1e-300)
    eta = waves.elevation(t, x[0])
    np.testing.assert_allclose(
        eta,
        0.5 * height * np.cos(theta) + k * height**2 / 8 * np.cos(2 * theta),
        rtol=CLOSED_FORM_RTOL,
    )
    grad = jax.jit(
        jax.grad(lambda h: jnp.sum(Stokes2Waves(h, period, 0.0, depth, G).velocity(t, x)))
    )(height)
    assert np.isfinite(grad)


def test_stokes_reduces_to_airy_with_steepness():
    t = jnp.linspace(0.0, PERIOD, 64)
    point = jnp.array([3.0, -2.0, -8.0])
    wavelength = 2 * np.pi / np_wavenumber(2 * np.pi / PERIOD, DEPTH)
    ratios = []
    rel_diffs = []

    @eqx.filter_jit
    def series(w):
        return jax.vmap(lambda tt: (w.velocity(tt, point), w.elevation(tt, point)))(t)

    for height in [1.0, 0.1, 0.01, 0.001]:
        us, es = series(_stokes(height=height))
        ua, ea = series(_airy(height=height))
        rel_u = float(jnp.max(jnp.abs(us - ua)) / jnp.max(jnp.abs(ua)))
        rel_e = float(jnp.max(jnp.abs(es - ea)) / jnp.max(jnp.abs(ea)))
        steepness = height / wavelength
        ratios.append((rel_u / steepness, rel_e / steepness))
        rel_diffs.append(rel_u)
    ratios = np.array(ratios)
    np.testing.assert_allclose(
        ratios, np.broadcast_to(ratios[0], ratios.shape), rtol=STEEPNESS_SCALING_RTOL
    )
    assert rel_diffs[-1] < 1e-3


# ---------------------------------------------------------------------------------------
# Surface, potential flow, time derivative
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("make", [_airy, _stokes])
def test_zero_above_surface(make):
    waves = make()
    xy = jnp.array([[0.0, 0.0], [13.0, 4.0], [-20.0, 9.0], [33.0, -1.0]])
    t = 1.1
    eta = waves.elevation(t, jnp.concatenate([xy, jnp.zeros((4, 1))], axis=-1))
    above = jnp.concatenate([xy, (eta + 1e-9)[:, None]], axis=-1)
    far = jnp.concatenate([xy, jnp.full((4, 1), 1.0e3)], axis=-1)
    below = jnp.concatenate([xy, (eta - 1e-9)[:, None]], axis=-1)
    for x in (above, far):
        assert np.all(waves.velocity(t, x) == 0.0)
        assert np.all(waves.acceleration(t, x) == 0.0)
    assert np.all(jnp.linalg.norm(waves.velocity(t, below), axis=-1) > 0.0)
    # Gradient with respect to the point and the height is finite (and zero) up there.
    g_x = jax.jit(jax.grad(lambda p: jnp.sum(waves.velocity(t, p))))(far[0])
    assert np.all(g_x == 0.0)


@pytest.mark.parametrize("make", [_airy, _stokes])
def test_below_seabed_sees_seabed_values(make):
    waves = make()
    t = 1.3
    bed = jnp.array([[4.0, -3.0, -DEPTH], [10.0, 2.0, -DEPTH]])
    under = bed.at[:, 2].add(jnp.array([-0.5, -20.0]))
    v_bed = waves.velocity(t, bed)
    np.testing.assert_allclose(v_bed[:, 2], 0.0, atol=1e-15)  # no flow through the bed
    np.testing.assert_array_equal(waves.velocity(t, under), v_bed)
    np.testing.assert_array_equal(waves.acceleration(t, under), waves.acceleration(t, bed))


@pytest.mark.parametrize("make", [_airy, _stokes])
def test_velocity_is_divergence_free_and_irrotational(make):
    waves = make()
    t = 2.3
    jacobian = jax.jit(jax.jacfwd(lambda q: waves.velocity(t, q)))
    for p in [[0.0, 0.0, -1.0], [11.0, -4.0, -17.0], [-6.0, 25.0, -45.0], [2.0, 1.0, -DEPTH + 0.5]]:
        p = jnp.asarray(p)
        jac = jacobian(p)
        scale = float(jnp.max(jnp.abs(jac)))  # ~ k |u|
        assert scale > 0.0
        assert abs(float(jnp.trace(jac))) < POTENTIAL_FLOW_RTOL * scale
        np.testing.assert_allclose(jac - jac.T, 0.0, atol=POTENTIAL_FLOW_RTOL * scale)


@pytest.mark.parametrize("make", [_airy, _stokes])
def test_acceleration_is_time_derivative_of_velocity(make):
    waves = make()
    x = jnp.asarray(_sample_points()[:5])  # submerged ones
    dt = FD_TIME_STEP_FRACTION * PERIOD
    for t in [0.0, 2.1, 6.7]:
        fd = (waves.velocity(t + dt, x) - waves.velocity(t - dt, x)) / (2 * dt)
        acc = waves.acceleration(t, x)
        scale = float(jnp.max(jnp.abs(acc)))
        np.testing.assert_allclose(acc, fd, atol=FD_ACCELERATION_RTOL * scale)
        # Also equals the forward-mode time derivative.
        jvp = jax.jvp(lambda tt: waves.velocity(tt, x), (jnp.asarray(t),), (jnp.asarray(1.0),))[1]
        np.testing.assert_allclose(acc, jvp, rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_RTOL * scale)


# ---------------------------------------------------------------------------------------
# Gradients, jit, vmap
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("cls", [AiryWaves, Stokes2Waves])
def test_gradient_with_respect_to_height_finite_and_matches_fd(cls):
    x = jnp.asarray(_sample_points())  # includes points above the surface and at the bed
    x = jnp.concatenate([x, jnp.array([[1.0, 1.0, -DEPTH - 3.0]])], axis=0)
    t = 0.9

    def loss(h):
        w = cls(h, PERIOD, HEADING, DEPTH, G, PHASE)
        return (
            jnp.sum(w.velocity(t, x) ** 2)
            + jnp.sum(w.acceleration(t, x))
            + jnp.sum(w.elevation(t, x))
        )

    loss_jit = jax.jit(loss)
    grad_loss = jax.jit(jax.grad(loss))
    for h in [HEIGHT, 0.0]:
        assert np.isfinite(grad_loss(jnp.asarray(h)))
    grad = grad_loss(jnp.asarray(HEIGHT))
    step = 1e-6 * HEIGHT
    fd = (loss_jit(HEIGHT + step) - loss_jit(HEIGHT - step)) / (2 * step)
    np.testing.assert_allclose(grad, fd, rtol=GRADIENT_FD_RTOL)
    # Period and depth enter through the dispersion relation.
    g_period, g_depth = jax.jit(
        jax.grad(lambda p, d: jnp.sum(cls(HEIGHT, p, HEADING, d, G).velocity(t, x)), argnums=(0, 1))
    )(PERIOD, DEPTH)
    assert np.isfinite(g_period) and np.isfinite(g_depth)


def test_jit_and_vmap_over_points_and_heights():
    waves = _stokes()
    x = jnp.asarray(_sample_points())
    t = 3.3
    ref = waves.velocity(t, x)

    @eqx.filter_jit
    def kinematics(w, tt, pts):
        return w.elevation(tt, pts), w.velocity(tt, pts), w.acceleration(tt, pts)

    eta_j, vel_j, acc_j = kinematics(waves, t, x)
    np.testing.assert_allclose(vel_j, ref, rtol=CLOSED_FORM_RTOL, atol=1e-14)
    np.testing.assert_allclose(acc_j, waves.acceleration(t, x), rtol=CLOSED_FORM_RTOL, atol=1e-14)
    vel_v = jax.jit(jax.vmap(lambda p: waves.velocity(t, p)))(x)
    np.testing.assert_allclose(vel_v, ref, rtol=CLOSED_FORM_RTOL, atol=1e-14)
    # Batched points of any leading shape.
    grid = x[:6].reshape(2, 3, 3)
    assert waves.velocity(t, grid).shape == (2, 3, 3)
    assert waves.elevation(t, grid).shape == (2, 3)
    # vmap over the model's fields (a sweep over heights) equals a loop.
    heights = jnp.array([0.5, 2.0, 4.0])
    swept = jax.jit(jax.vmap(lambda h: _stokes(height=h).velocity(t, x)))(heights)
    for i, h in enumerate(heights):
        np.testing.assert_allclose(
            swept[i], _stokes(height=h).velocity(t, x), rtol=CLOSED_FORM_RTOL, atol=1e-14
        )


def test_no_retrace_on_new_values():
    traces = []

    @eqx.filter_jit
    def vel(w, pts):
        traces.append(1)
        return w.velocity(0.5, pts)

    x = jnp.asarray(_sample_points())
    vel(_stokes(height=1.0), x)
    vel(_stokes(height=2.0, period=9.0), x)
    vel(_stokes(height=jnp.asarray(3.0), period=7), x)  # arrays and ints: same pytree type
    assert len(traces) == 1


def test_bad_point_shape_raises():
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        _airy().velocity(0.0, jnp.zeros((4, 2)))


def test_no_waves_is_zero():
    waves = NoWaves()
    x = jnp.asarray(_sample_points())
    assert waves.elevation(1.0, x).shape == (x.shape[0],)
    assert np.all(waves.elevation(1.0, x) == 0.0)
    assert np.all(waves.velocity(1.0, x) == 0.0)
    assert np.all(waves.acceleration(1.0, x) == 0.0)


# ---------------------------------------------------------------------------------------
# make_waves
# ---------------------------------------------------------------------------------------
def test_make_waves_builds_models():
    assert isinstance(make_waves("none", 0.0, 0.0, 0.0, DEPTH, G), NoWaves)
    airy = make_waves("airy", HEIGHT, PERIOD, 90.0, DEPTH, G)
    stokes = make_waves("stokes2", HEIGHT, PERIOD, 30.0, DEPTH, G)
    assert isinstance(airy, AiryWaves) and isinstance(stokes, Stokes2Waves)
    assert isinstance(stokes, AbstractWaves)
    np.testing.assert_allclose(airy.heading, np.pi / 2, rtol=1e-15)
    np.testing.assert_allclose(stokes.heading, HEADING, rtol=1e-15)
    # Heading 90 degrees: propagation along +y, no x velocity.
    v = airy.velocity(0.0, jnp.array([0.0, 0.0, -1.0]))
    assert abs(float(v[0])) < 1e-14 * abs(float(v[1]))


@pytest.mark.parametrize(
    "args, field",
    [
        (("cnoidal", HEIGHT, PERIOD, 0.0, DEPTH, G), "theory"),
        (("airy", 0.0, PERIOD, 0.0, DEPTH, G), "height"),
        (("stokes2", -1.0, PERIOD, 0.0, DEPTH, G), "height"),
        (("none", -1.0, PERIOD, 0.0, DEPTH, G), "height"),
        (("stokes2", HEIGHT, 0.0, 0.0, DEPTH, G), "period"),
        (("airy", HEIGHT, float("nan"), 0.0, DEPTH, G), "period"),
        (("airy", HEIGHT, PERIOD, 0.0, -10.0, G), "depth"),
        (("none", 0.0, PERIOD, 0.0, 0.0, G), "depth"),
    ],
)
def test_make_waves_rejects_bad_values(args, field):
    with pytest.raises(ValueError, match=field) as info:
        make_waves(*args)
    message = str(info.value)
    assert "allowed" in message
    if field == "theory":
        assert "'cnoidal'" in message and "stokes2" in message
