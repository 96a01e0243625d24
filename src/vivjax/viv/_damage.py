"""Narrow-band fatigue damage of a mode's stress at its frequency (pure jax).

A mode responding at frequency f with a stress of standard deviation sigma is taken as a
narrow-band Gaussian process: stress amplitudes Rayleigh-distributed, ranges S = 2 x
amplitude with density p(S) = S / (4 sigma^2) exp(-S^2 / (8 sigma^2)), f ranges per second
(Bendat 1964, as :func:`vivjax.post._spectral.narrow_band_damage_rate`). With the S-N curve
N(S) = a S^-m (S in MPa, thickness-corrected), the damage per second is

    one slope:  d = f (2 sqrt(2) sigma)^m Gamma(1 + m/2) / a
    two slopes: d = f [(2 sqrt(2) sigma)^m1 Gamma(1 + m1/2, x) / a1
                       + (2 sqrt(2) sigma)^m2 gamma(1 + m2/2, x) / a2],  x = S_sw^2 / (8 sigma^2)

(Gamma(s, x) and gamma(s, x) the upper and lower incomplete gamma functions; S_sw the range
at the slope change: slope m1 above it, m2 below). For a sinusoid of amplitude sigma_a,
sigma = sigma_a / sqrt(2).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax.scipy.special import gammainc, gammaincc, gammaln
from jaxtyping import Array

from vivjax.post._fatigue import PA_PER_MPA, SNCurve
from vivjax.post._spectral import SpectralMoments, narrow_band_damage_rate


def _log_scale(sigma_mpa, m):
    """ln (2 sqrt(2) sigma)^m, sigma in MPa (0 -> -inf handled by the caller)."""
    return m * jnp.log(2.0 * jnp.sqrt(2.0) * sigma_mpa)


def rayleigh_damage_rate(sigma, frequency, curve: SNCurve, thickness=None) -> Array:
    """Damage per second (1/s) at stress standard deviations ``sigma`` (Pa, any shape) and
    ``frequency`` (Hz, broadcast); zero where sigma = 0. One-slope curves go through
    :func:`vivjax.post._spectral.narrow_band_damage_rate`."""
    factor = float(curve.thickness_factor(thickness))
    sigma = jnp.asarray(sigma)
    live = sigma > 0
    s = jnp.where(live, sigma, 1.0)
    if not curve.two_slope:
        f = jnp.broadcast_to(jnp.asarray(frequency, dtype=s.dtype), s.shape)
        m0 = (s * factor) ** 2
        moments = SpectralMoments(m0, f * m0, f**2 * m0, f**4 * m0)
        rate = narrow_band_damage_rate(moments, curve.m1, curve.log_a1)
        return jnp.where(live, rate, 0.0)
    s_mpa = s * factor / PA_PER_MPA
    x = (curve.switch_stress / PA_PER_MPA) ** 2 / (8.0 * s_mpa**2)
    ln10 = math.log(10.0)
    m2, log_a2 = curve.m2, curve.log_a2
    assert m2 is not None and log_a2 is not None, "a two-slope curve has m2 and log_a2"
    terms: Array | float = 0.0
    for m, log_a, part in (
        (curve.m1, curve.log_a1, gammaincc),
        (m2, log_a2, gammainc),
    ):
        k = 1.0 + 0.5 * m
        terms = terms + jnp.exp(_log_scale(s_mpa, m) + gammaln(k) - log_a * ln10) * part(k, x)
    return jnp.where(live, frequency * terms, 0.0)
