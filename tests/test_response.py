"""The A/D and frequency estimator (vivjax._physics.response) on prescribed motions."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.response import N_ESTIMATOR_STATES, estimate, estimator_rates, filter_rate

D, U, ST = 0.1, 0.5, 0.2  # Strouhal frequency St U / D = 1 Hz
STEPS_PER_CYCLE = 200  # RK4 steps per Strouhal period: integration error far below 1e-4
CYCLES = 40
FILTER_CYCLES = 5.0
TOL = 0.01  # the estimator's accuracy after convergence
CONVERGED_BY = 20  # cycles after which the harmonic estimate stays within TOL


def run(velocity, filter_cycles=FILTER_CYCLES, cycles=CYCLES):
    """Integrate the estimator of one segment over `cycles` Strouhal periods with RK4;
    returns times and (A/D, f_hat) at every step."""
    dt = 1.0 / STEPS_PER_CYCLE
    n = int(cycles * STEPS_PER_CYCLE)
    d, u, st = jnp.array([D]), jnp.array([U]), jnp.array([ST])
    rate = filter_rate(filter_cycles, d, u, st)

    def f(t, s):
        return estimator_rates(s, jnp.atleast_1d(velocity(t)), rate)

    def step(s, k):
        t = k * dt
        k1 = f(t, s)
        k2 = f(t + dt / 2, s + dt / 2 * k1)
        k3 = f(t + dt / 2, s + dt / 2 * k2)
        k4 = f(t + dt, s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        a, fh, _ = estimate(s, d, u, st)
        return s, (a[0], fh[0])

    s0 = jnp.zeros((1, N_ESTIMATOR_STATES))
    _, (a, fh) = jax.lax.scan(step, s0, jnp.arange(n, dtype=jnp.float64))
    return (np.arange(n) + 1) * dt, a, fh


def settled_after(ts, err):
    """First time after which |err| stays below TOL."""
    bad = np.flatnonzero(np.abs(err) >= TOL)
    return ts[bad[-1] + 1] if bad.size else 0.0


@pytest.mark.parametrize("amp, freq, phase", [(0.5, 1.0, 0.0), (0.9, 0.8, 1.0), (0.1, 1.3, 2.0)])
def test_harmonic_motion_converges(amp, freq, phase):
    """y = A sin(omega t + phase): A/D and f D / U within 1 % after CONVERGED_BY cycles."""
    w = 2 * np.pi * freq

    ts, a, fh = jax.jit(lambda: run(lambda t: amp * D * w * jnp.cos(w * t + phase)))()
    a, fh = np.asarray(a), np.asarray(fh)
    f_true = freq * D / U
    t_a = settled_after(ts, a / amp - 1)
    t_f = settled_after(ts, fh / f_true - 1)
    print(f"A/D {amp} f_hat {f_true}: within 1 % after {t_a:.1f} s (A) and {t_f:.1f} s (f)")
    assert max(t_a, t_f) <= CONVERGED_BY
    assert a[-1] == pytest.approx(amp, rel=2e-3)
    assert fh[-1] == pytest.approx(f_true, rel=2e-3)


def test_two_frequency_motion_gives_rms_equivalents():
    """y = a1 sin(w1 t) + a2 sin(w2 t): A = sqrt(a1^2 + a2^2) (sqrt 2 RMS), and
    f^2 = (a1^2 f1^2 + a2^2 f2^2) / (a1^2 + a2^2), as docs/theory.md states; beats at
    f2 - f1 = 0.7 Hz remain as a ripple, below 1 % with n_c = 10."""
    a1, f1, a2, f2 = 0.4, 1.0, 0.2, 1.7
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2

    def vel(t):
        return D * (a1 * w1 * jnp.cos(w1 * t) + a2 * w2 * jnp.cos(w2 * t))

    ts, a, fh = jax.jit(lambda: run(vel, filter_cycles=10.0, cycles=80))()
    late = ts > 50
    amp = np.hypot(a1, a2)
    f_rms = np.sqrt((a1**2 * f1**2 + a2**2 * f2**2) / (a1**2 + a2**2)) * D / U
    err_a = np.max(np.abs(np.asarray(a)[late] / amp - 1))
    err_f = np.max(np.abs(np.asarray(fh)[late] / f_rms - 1))
    print(f"two frequencies: max error over 50-80 s A {err_a:.4f}, f {err_f:.4f}")
    assert err_a < TOL and err_f < TOL


@pytest.mark.slow
def test_at_rest_and_derivatives_finite():
    s = jnp.zeros((3, N_ESTIMATOR_STATES))
    d = jnp.full(3, D)
    u = jnp.array([0.0, U, U])
    st = jnp.full(3, ST)
    a, fh, va = estimate(s, d, u, st)
    np.testing.assert_allclose(a, 0.0)
    np.testing.assert_allclose(fh, ST)
    np.testing.assert_allclose(va, 0.0)
    g = jax.grad(lambda s, u: jnp.sum(sum(estimate(s, d, u, st))), argnums=(0, 1))(s, u)
    assert all(np.all(np.isfinite(x)) for x in g)
    r = jax.jacfwd(lambda s: estimator_rates(s, jnp.zeros(3), filter_rate(5.0, d, u, st)))(s)
    assert np.all(np.isfinite(r))

    def final(params):
        amp, freq = params
        w = 2 * jnp.pi * freq
        _, a, fh = run(lambda t: amp * D * w * jnp.cos(w * t), cycles=25)
        return a[-1] + fh[-1]

    grad = jax.jit(jax.grad(final))(jnp.array([0.5, 1.0]))
    assert np.all(np.isfinite(grad))
    # A/D tracks the motion amplitude one for one; f_hat the frequency as D / U
    np.testing.assert_allclose(grad, [1.0, D / U], rtol=0.02)
