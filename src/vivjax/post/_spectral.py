"""Differentiable spectral fatigue: Welch PSD, spectral moments, narrow-band and Dirlik damage.

What lives here, all in jax.numpy so that ``jax.grad`` of a damage with respect to the
stress history (and so to anything the history was computed from) works end to end:

- :func:`psd_welch`: one-sided power spectral density by Welch's method (Hann window,
  mean removed per segment), the same estimate as ``scipy.signal.welch`` with its defaults;
- :func:`spectral_moments`: m_n = int_0^inf f^n G(f) df, n = 0, 1, 2, 4 (f in Hz);
- :func:`narrow_band_damage_rate`: the narrow-band (Rayleigh) damage rate;
- :func:`dirlik_pdf`, :func:`dirlik_damage_rate`: Dirlik's (1985) rainflow range density
  and the damage rate from it, closed form for a one-slope curve;
- :func:`dirlik_damage_rate_sn`: Dirlik with a one- or two-slope :class:`SNCurve`, by
  numerical integration of the density over a stress grid;
- :func:`spectral_damage`: damage of a history over its duration, in one call.

The closed forms take a one-slope S-N curve N = a S^-m with log10 a for S in MPa (as in
DNV-RP-C203); stresses and PSDs are in Pa and Pa^2/Hz, converted at the boundary. Gaussian,
stationary stress is assumed; mean stress has no effect (as in the S-N curves used).

This module imports only jax and :mod:`vivjax.post._fatigue` (the S-N curve type).
"""

from __future__ import annotations

import math
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import Array
from jax.scipy.special import gammaln

from vivjax.post._fatigue import PA_PER_MPA, SNCurve

_LN10 = math.log(10.0)
_LN2 = math.log(2.0)


@partial(jax.jit, static_argnames=("nperseg", "overlap", "time_axis"))
def psd_welch(
    x, dt: float, nperseg: int, overlap: float = 0.5, time_axis: int = 0
) -> tuple[Array, Array]:
    """One-sided PSD G(f) (units of x squared per Hz) by Welch's method; returns (f, G).

    Segments of ``nperseg`` samples overlapping by ``floor(overlap nperseg)``, each with its
    mean removed and a periodic Hann window w; per segment
    G = c |rfft(w x)|^2 / (f_s sum w^2), c = 2 except at f = 0 and at the Nyquist frequency
    (c = 1), averaged over the segments (Welch 1967). ``f`` (nf,) in Hz, ``G`` (nf, ...)
    with the frequency on axis 0 and the other axes of ``x`` after it.
    """
    x = jnp.moveaxis(jnp.asarray(x), time_axis, 0)
    n = x.shape[0]
    if not 2 <= nperseg <= n:
        raise ValueError(f"psd_welch: nperseg = {nperseg} for {n} samples")
    step = nperseg - int(math.floor(overlap * nperseg))
    if step < 1:
        raise ValueError(f"psd_welch: overlap = {overlap} leaves no step")
    n_seg = 1 + (n - nperseg) // step
    idx = step * jnp.arange(n_seg)[:, None] + jnp.arange(nperseg)[None, :]
    seg = x[idx]  # (n_seg, nperseg, ...)
    seg = seg - jnp.mean(seg, axis=1, keepdims=True)
    w = 0.5 - 0.5 * jnp.cos(2.0 * jnp.pi * jnp.arange(nperseg, dtype=x.dtype) / nperseg)
    w = w.reshape((1, nperseg) + (1,) * (x.ndim - 1))
    spec = jnp.fft.rfft(seg * w, axis=1)
    power = jnp.real(spec) ** 2 + jnp.imag(spec) ** 2
    nf = nperseg // 2 + 1
    c = jnp.full(nf, 2.0, dtype=x.dtype).at[0].set(1.0)
    if nperseg % 2 == 0:
        c = c.at[-1].set(1.0)
    c = c.reshape((nf,) + (1,) * (x.ndim - 1))
    g = c * jnp.mean(power, axis=0) * dt / jnp.sum(w**2)
    f = jnp.arange(nf, dtype=x.dtype) / (nperseg * dt)
    return f, g


class SpectralMoments(NamedTuple):
    """m_n = int f^n G(f) df (f in Hz), each of shape (...); a pytree."""

    m0: jnp.ndarray
    m1: jnp.ndarray
    m2: jnp.ndarray
    m4: jnp.ndarray

    @property
    def zero_crossing_rate(self) -> Array:
        """nu_0 = sqrt(m2 / m0) (1/s), mean up-crossings per second."""
        return jnp.sqrt(self.m2 / self.m0)

    @property
    def peak_rate(self) -> Array:
        """nu_p = sqrt(m4 / m2) (1/s), peaks per second."""
        return jnp.sqrt(self.m4 / self.m2)

    @property
    def irregularity(self) -> Array:
        """gamma = m2 / sqrt(m0 m4), 1 for a narrow band."""
        return self.m2 / jnp.sqrt(self.m0 * self.m4)


def spectral_moments(f, g) -> SpectralMoments:
    """Moments of a one-sided PSD ``g`` (nf, ...) at frequencies ``f`` (nf,) Hz (trapezoid)."""
    f = jnp.asarray(f)
    fb = f.reshape(f.shape + (1,) * (jnp.ndim(g) - 1))

    def moment(n):
        return jnp.trapezoid(fb**n * g, f, axis=0)

    return SpectralMoments(moment(0), moment(1), moment(2), moment(4))


def _log_range_scale(m0, m):
    """m ln(2 sqrt(m0) / 1e6): (2 sqrt(m0))^m in MPa^m, as a natural log."""
    return m * (jnp.log(2.0 / PA_PER_MPA) + 0.5 * jnp.log(m0))


def narrow_band_damage_rate(moments: SpectralMoments, m: float, log_a: float) -> Array:
    """Damage per second, narrow band: nu_0 (2 sqrt(2 m0))^m Gamma(1 + m / 2) / a.

    Rayleigh-distributed amplitudes of a narrow-band Gaussian stress (standard deviation
    sqrt(m0)), one range per mean up-crossing (Bendat 1964, NASA CR-33). m0 in Pa^2,
    log_a = log10 a for S in MPa.
    """
    log_d = (
        _log_range_scale(moments.m0, m) + 0.5 * m * _LN2 + gammaln(1.0 + 0.5 * m)
    ) - log_a * _LN10
    return moments.zero_crossing_rate * jnp.exp(log_d)


class DirlikParameters(NamedTuple):
    """Dirlik's weights D1, D2, D3 and shapes Q, R (dimensionless)."""

    d1: jnp.ndarray
    d2: jnp.ndarray
    d3: jnp.ndarray
    q: jnp.ndarray
    r: jnp.ndarray


def dirlik_parameters(moments: SpectralMoments) -> DirlikParameters:
    """x_m = (m1 / m0) sqrt(m2 / m4), gamma = m2 / sqrt(m0 m4) and (Dirlik 1985)

    D1 = 2 (x_m - gamma^2) / (1 + gamma^2),  R = (gamma - x_m - D1^2) / (1 - gamma - D1 + D1^2),
    D2 = (1 - gamma - D1 + D1^2) / (1 - R),  D3 = 1 - D1 - D2,
    Q = 1.25 (gamma - D3 - D2 R) / D1.
    """
    m0, m1, m2, m4 = moments
    xm = (m1 / m0) * jnp.sqrt(m2 / m4)
    gam = m2 / jnp.sqrt(m0 * m4)
    d1 = 2.0 * (xm - gam**2) / (1.0 + gam**2)
    r = (gam - xm - d1**2) / (1.0 - gam - d1 + d1**2)
    d2 = (1.0 - gam - d1 + d1**2) / (1.0 - r)
    d3 = 1.0 - d1 - d2
    q = 1.25 * (gam - d3 - d2 * r) / d1
    return DirlikParameters(d1, d2, d3, q, r)


def dirlik_pdf(stress_range, moments: SpectralMoments) -> Array:
    """Dirlik's density p(S) (1/Pa) of rainflow ranges S (Pa); Z = S / (2 sqrt(m0)):

        p(S) = [D1 / Q e^{-Z/Q} + D2 Z / R^2 e^{-Z^2 / (2 R^2)} + D3 Z e^{-Z^2/2}] / (2 sqrt(m0)).

    ``stress_range`` broadcasts with the moments.
    """
    d1, d2, d3, q, r = dirlik_parameters(moments)
    scale = 2.0 * jnp.sqrt(moments.m0)
    z = stress_range / scale
    p = (
        d1 / q * jnp.exp(-z / q)
        + d2 * z / r**2 * jnp.exp(-0.5 * z**2 / r**2)
        + d3 * z * jnp.exp(-0.5 * z**2)
    )
    return p / scale


def dirlik_damage_rate(moments: SpectralMoments, m: float, log_a: float) -> Array:
    """Damage per second with Dirlik's density and a one-slope curve (closed form):

        D / T = nu_p (2 sqrt(m0))^m B / a,
        B = D1 Q^m Gamma(1 + m) + 2^{m/2} Gamma(1 + m/2) (D2 |R|^m + D3),

    the integral of nu_p S^m p(S) / a over S (Dirlik 1985; Halfpenny 1999). m0 in Pa^2,
    log_a = log10 a for S in MPa.
    """
    d1, d2, d3, q, r = dirlik_parameters(moments)
    bracket = d1 * q**m * jnp.exp(gammaln(1.0 + m)) + 2.0 ** (0.5 * m) * jnp.exp(
        gammaln(1.0 + 0.5 * m)
    ) * (d2 * jnp.abs(r) ** m + d3)
    log_scale = _log_range_scale(moments.m0, m) - log_a * _LN10
    return moments.peak_rate * jnp.exp(log_scale) * bracket


@partial(jax.jit, static_argnames=("curve", "thickness", "n_grid"))
def dirlik_damage_rate_sn(
    moments: SpectralMoments, curve: SNCurve, thickness=None, n_grid: int = 4001
) -> Array:
    """Damage per second nu_p int p(S) / N(S) dS with Dirlik's density and ``curve``.

    For one- and two-slope curves (the slope changes at the curve's switch stress), with
    the thickness correction. Trapezoid rule on ``n_grid`` points of Z = S / (2 sqrt(m0))
    from 0 to 30 max(1, Q, |R|); beyond it the exponential term leaves
    Gamma(1 + m, 30) / Gamma(1 + m) < 1e-7 of its damage for m <= 5. Differentiable in the
    moments.
    """
    d1, d2, d3, q, r = dirlik_parameters(moments)
    scale = 2.0 * jnp.sqrt(moments.m0)
    z_max = 30.0 * jnp.maximum(jnp.maximum(1.0, q), jnp.abs(r))
    u = jnp.linspace(0.0, 1.0, n_grid).reshape((n_grid,) + (1,) * jnp.ndim(scale))
    z = u * z_max
    s = z * scale
    p = dirlik_pdf(s, moments) * scale  # density of Z
    s_mpa = s * (curve.thickness_factor(thickness) / PA_PER_MPA)
    inv_n = jnp.exp(curve.m1 * jnp.log(jnp.where(s_mpa > 0, s_mpa, 1.0)) - curve.log_a1 * _LN10)
    if curve.two_slope:
        m2, log_a2 = curve.m2, curve.log_a2
        assert m2 is not None and log_a2 is not None, "a two-slope curve has m2 and log_a2"
        inv_n2 = jnp.exp(m2 * jnp.log(jnp.where(s_mpa > 0, s_mpa, 1.0)) - log_a2 * _LN10)
        inv_n = jnp.where(s_mpa * PA_PER_MPA >= curve.switch_stress, inv_n, inv_n2)
    inv_n = jnp.where(s_mpa > 0, inv_n, 0.0)
    return moments.peak_rate * jnp.trapezoid(p * inv_n, z, axis=0)


@partial(jax.jit, static_argnames=("nperseg", "method", "overlap", "time_axis"))
def spectral_damage(
    history,
    dt: float,
    m: float,
    log_a: float,
    nperseg: int,
    method: str = "dirlik",
    overlap: float = 0.5,
    time_axis: int = 0,
) -> Array:
    """Damage over the history's duration T = nt dt from its Welch PSD (one-slope curve).

    ``method``: ``"dirlik"`` or ``"narrow_band"``. Shape: the history's other axes.
    """
    x = jnp.asarray(history)
    duration = x.shape[time_axis] * dt
    f, g = psd_welch(x, dt, nperseg, overlap, time_axis)
    mom = spectral_moments(f, g)
    if method == "dirlik":
        rate = dirlik_damage_rate(mom, m, log_a)
    elif method == "narrow_band":
        rate = narrow_band_damage_rate(mom, m, log_a)
    else:
        raise ValueError(f"method = {method!r}: choose 'dirlik' or 'narrow_band'")
    return rate * duration
