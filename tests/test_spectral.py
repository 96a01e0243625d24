"""Differentiable spectral fatigue against scipy's Welch PSD and rainflow + Miner
(vivjax.post._spectral)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal

from vivjax.post import _fatigue as fa
from vivjax.post import _spectral as sp

jax.config.update("jax_enable_x64", True)

DT = 0.05  # s


def band_history(lo, hi, sigma, duration, seed):
    """Gaussian stress (Pa) of standard deviation ``sigma``: equal sinusoids with random
    phases on every frequency k / duration in [lo, hi] Hz (an inverse FFT of their sum)."""
    rng = np.random.default_rng(seed)
    n = int(round(duration / DT))
    f = np.fft.rfftfreq(n, DT)
    band = (f >= lo) & (f <= hi)
    amp = sigma * math.sqrt(2.0 / band.sum())  # of each cosine
    spec = np.where(band, 0.5 * n * amp * np.exp(2j * np.pi * rng.uniform(size=f.size)), 0.0)
    return np.fft.irfft(spec, n)


@pytest.fixture(scope="module")
def narrow_band():
    return band_history(0.9, 1.1, 20.0e6, 3000.0, seed=0)


@pytest.mark.parametrize(
    ("nperseg", "shape"), [(256, (2000,)), (255, (1500, 3)), (64, (300, 2, 2))]
)
def test_welch_matches_scipy(nperseg, shape):
    x = np.random.default_rng(5).normal(size=shape) + 0.3
    f, g = sp.psd_welch(x, DT, nperseg)
    f_ref, g_ref = scipy.signal.welch(x, fs=1 / DT, nperseg=nperseg, axis=0)
    np.testing.assert_allclose(f, f_ref, rtol=1e-12)
    np.testing.assert_allclose(g, g_ref, rtol=1e-10, atol=1e-14)


def test_moments_of_a_sine():
    """m0 = A^2 / 2 (Parseval) and nu_0 = nu_p = f for a sine on a bin of the PSD."""
    nperseg = 1024
    f0 = 40 / (nperseg * DT)
    t = DT * np.arange(16 * nperseg)
    x = 3.0 * np.sin(2 * np.pi * f0 * t)
    mom = sp.spectral_moments(*sp.psd_welch(x, DT, nperseg))
    # the Hann window spreads the line over 3 bins; m0 keeps the power
    assert float(mom.m0) == pytest.approx(4.5, rel=1e-9)
    assert float(mom.zero_crossing_rate) == pytest.approx(f0, rel=1e-3)
    assert float(mom.peak_rate) == pytest.approx(f0, rel=2e-3)


def test_narrow_band_and_dirlik_match_rainflow(narrow_band):
    """Within 10 % of rainflow + Miner on a 3000 s narrow-band Gaussian history, m = 3."""
    curve = fa.sn_curve("D", "free_corrosion")
    d_rainflow = fa.history_damage(narrow_band, curve)
    kw = dict(m=curve.m1, log_a=curve.log_a1, nperseg=4096)
    d_nb = float(sp.spectral_damage(narrow_band, DT, method="narrow_band", **kw))
    d_dk = float(sp.spectral_damage(narrow_band, DT, method="dirlik", **kw))
    assert d_nb == pytest.approx(d_rainflow, rel=0.10)
    assert d_dk == pytest.approx(d_rainflow, rel=0.10)
    # a narrow band: Dirlik's density is nearly Rayleigh
    mom = sp.spectral_moments(*sp.psd_welch(narrow_band, DT, 4096))
    assert float(mom.irregularity) > 0.99
    assert d_dk == pytest.approx(d_nb, rel=0.02)


def test_dirlik_two_slope_matches_rainflow(narrow_band):
    """The two-slope air D curve by numerical integration of Dirlik's density."""
    curve = fa.sn_curve("D", "air")
    d_rainflow = fa.history_damage(narrow_band, curve)
    mom = sp.spectral_moments(*sp.psd_welch(narrow_band, DT, 4096))
    d_dk = float(sp.dirlik_damage_rate_sn(mom, curve)) * 3000.0
    assert d_dk == pytest.approx(d_rainflow, rel=0.10)


def test_dirlik_on_a_wide_band_history():
    """Two bands, gamma ~ 0.3: Dirlik within 10 % of rainflow, narrow band far above it."""
    x = band_history(0.08, 0.12, 20e6, 6000.0, seed=1)
    x = x + band_history(0.9, 1.1, 5e6, 6000.0, seed=2)
    curve = fa.sn_curve("D", "free_corrosion")
    d_rainflow = fa.history_damage(x, curve)
    mom = sp.spectral_moments(*sp.psd_welch(x, DT, 8192))
    assert float(mom.irregularity) < 0.5
    duration = x.size * DT
    d_dirlik = float(sp.dirlik_damage_rate(mom, 3.0, curve.log_a1)) * duration
    d_nb = float(sp.narrow_band_damage_rate(mom, 3.0, curve.log_a1)) * duration
    assert d_dirlik == pytest.approx(d_rainflow, rel=0.10)
    assert d_nb > 1.3 * d_rainflow


def test_dirlik_density_and_closed_form():
    """p(S) integrates to 1; the closed form equals the integral for a one-slope curve."""
    mom = sp.SpectralMoments(*(jnp.asarray(v) for v in (4e14, 3e14, 3.5e14, 9e14)))
    params = sp.dirlik_parameters(mom)
    assert float(sum(params[:3])) == pytest.approx(1.0)
    s = jnp.linspace(0.0, 40.0 * math.sqrt(4e14), 200001)
    assert float(jnp.trapezoid(sp.dirlik_pdf(s, mom), s)) == pytest.approx(1.0, rel=1e-8)
    for curve in (fa.sn_curve("E", "free_corrosion"), fa.SNCurve("m5", "test", 5.0, 15.0)):
        closed = float(sp.dirlik_damage_rate(mom, curve.m1, curve.log_a1))
        numeric = float(sp.dirlik_damage_rate_sn(mom, curve, n_grid=20001))
        assert numeric == pytest.approx(closed, rel=1e-6)


@pytest.mark.parametrize("method", ["narrow_band", "dirlik"])
def test_gradient_with_respect_to_a_scale(narrow_band, method):
    """dD/dc against central differences; D(c) = c^m D(1) for a one-slope curve."""
    curve = fa.sn_curve("D", "free_corrosion")
    x = jnp.asarray(narrow_band[:20000])

    @jax.jit
    def damage(c):
        return sp.spectral_damage(c * x, DT, curve.m1, curve.log_a1, 2048, method=method)

    c0, h = 1.3, 1e-4
    grad = float(jax.grad(damage)(c0))
    fd = float((damage(c0 + h) - damage(c0 - h)) / (2 * h))
    assert grad == pytest.approx(fd, rel=1e-7)
    assert grad == pytest.approx(3.0 * float(damage(c0)) / c0, rel=1e-10)
    assert float(damage(2.0 * c0) / damage(c0)) == pytest.approx(8.0, rel=1e-12)
