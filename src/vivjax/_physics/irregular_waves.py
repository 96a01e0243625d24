r"""Irregular seas: JONSWAP and Pierson-Moskowitz spectra, random-phase linear waves.

Sources: docs/references.md#irregular-seas. Conventions as :mod:`vivjax._physics.waves`:
SI units, z up, z = 0 the mean water surface, seabed at z = -d, headings in rad from +x
towards +y (the direction the waves travel to).

Spectra
-------
DNV-RP-C205 (2010), *Environmental conditions and environmental loads*, sec. 3.5.5, with
omega_p = 2 pi / T_p:

    S_PM(omega) = (5/16) H_s^2 omega_p^4 omega^-5 exp(-(5/4) (omega / omega_p)^-4)     (1)

    S_J(omega)  = A_gamma S_PM(omega) gamma^r,
    r = exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2)),                             (2)

sigma = 0.07 for omega <= omega_p and 0.09 above, A_gamma = 1 - 0.287 ln(gamma) (an
approximate normalisation: the area of (2) is H_s^2 / 16 within 0.3 % for 1 <= gamma <= 5,
1.8 % low at gamma = 7). Pierson-Moskowitz is JONSWAP with gamma = 1. Without a given
gamma, DNV-RP-C205 3.5.5.5 sets it from phi = T_p / sqrt(H_s) (T_p in s, H_s in m):
gamma = 5 for phi <= 3.6, exp(5.75 - 1.15 phi) for 3.6 < phi < 5, 1 for phi >= 5
(:func:`dnv_peak_enhancement`).

Directional spreading (DNV-RP-C205 3.5.8), about the mean heading beta, n > 0:

    D(theta) = Gamma(1 + n/2) / (sqrt(pi) Gamma(1/2 + n/2)) cos^n(theta),  |theta| <= pi/2.

Discretisation
--------------
N components in N bins of equal width over the band [0.5, 5] omega_p
(:data:`FREQUENCY_BAND`, the bin width d_omega = 4.5 omega_p / N). Component i has

- the frequency omega_i = omega_p (0.5 + (i + u_i) d_x), d_x = 4.5 / N, with u_i uniform
  in [0, 1): a random offset within the bin, so the frequencies are not multiples of
  d_omega and the sea does not repeat with the period 2 pi / d_omega of equal spacing;
- the amplitude a_i = sqrt(2 E_i), E_i the area of the spectrum over the bin (four-point
  Gauss-Legendre quadrature on each side of omega_p, where sigma changes), so
  sum a_i^2 / 2 is the variance of the band;
- the phase phi_i uniform in [0, 2 pi);
- the direction beta_i = beta + theta_i, theta_i = F^-1(v_i) with F the distribution of
  D and v_i = (p_i + w_i) / N, p a random permutation of 0 .. N-1 and w_i uniform in
  [0, 1): one direction per frequency ("single summation"), stratified over D and in a
  random order. Without spreading every beta_i is beta (a long-crested sea).

u, phi, p and w come from ``jax.random.PRNGKey(seed)``; the spreading is sampled when the
model is built (n is not a differentiable field; the heading, H_s, T_p, gamma, depth and
gravity are). The wavenumber of each component solves the linear dispersion relation
omega^2 = g k tanh(k d) (:func:`vivjax._physics.waves.wavenumber`).

The band leaves out less than 1e-8 of the variance below 0.5 omega_p; above 5 omega_p it
leaves out 0.2 % of m0 for Pierson-Moskowitz (less for gamma > 1) and 3 to 5 % of the
second moment m2, so the zero-crossing period 2 pi sqrt(m0 / m2) of the simulated sea is
1.5 to 2.5 % longer than that of the unbounded spectrum. The discarded waves are shorter
than L_p / 25 and decay within that length below the surface.

Kinematics
----------
With psi_i = k_i (x cos beta_i + y sin beta_i) - omega_i t + phi_i,

    eta = sum_i a_i cos(psi_i).

Below the surface the linear (Airy) velocity of each component is evaluated at the
stretched height (Wheeler 1970, "Method for calculating forces produced by irregular waves",
J. Petroleum Technology 22(3), 359-367)

    z' = (z - eta) d / (d + eta),                                                        (3)

which maps the instantaneous surface to z' = 0 and the seabed to itself:

    u_h,i = a_i omega_i cosh(k_i (z' + d)) / sinh(k_i d) cos(psi_i)   (along beta_i)
    w_i   = a_i omega_i sinh(k_i (z' + d)) / sinh(k_i d) sin(psi_i).

The acceleration is the local du/dt at fixed x of this field: the linear component
accelerations a_i omega_i^2 (cosh ... sin psi_i, -sinh ... cos psi_i) at z' plus
du/dz' dz'/dt with dz'/dt = -eta_t d (z + d) / (d + eta)^2, eta_t = sum a_i omega_i
sin(psi_i). Above the surface (z > eta) velocity and acceleration are zero; below the
seabed the seabed values are used. The hyperbolic ratios are written with exponentials of
non-positive arguments (as for regular waves), so deep water neither overflows nor gives
NaN in values or gradients.

The kinematics are multiplied by the smooth start-up ramp of the current
(:func:`vivjax._physics.current.ramp_factor`, 0 at t = 0 to 1 at t = ``ramp``; the
acceleration is d/dt of the ramped velocity); the elevation is not ramped.

Validity: linear superposition over a flat bed, no current, no wave-wave interaction; the
sea is Gaussian. Nothing checks the steepness of the sea state.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from vivjax._physics.waves import (
    AbstractWaves,
    Points,
    Time,
    _as_float,
    _check_points,
    _check_positive_number,
    _linear_ratios,
    _ramp_and_rate,
    wavenumber,
)

__all__ = [
    "FREQUENCY_BAND",
    "SPECTRA",
    "IrregularWaves",
    "WaveComponents",
    "dnv_peak_enhancement",
    "jonswap_spectrum",
    "make_irregular_waves",
    "pierson_moskowitz_spectrum",
    "spreading_function",
]

#: the frequency band of the components, in multiples of the peak frequency omega_p
FREQUENCY_BAND = (0.5, 5.0)
#: the spectra :func:`make_irregular_waves` builds
SPECTRA = ("jonswap", "pierson_moskowitz")
#: the default number of components
DEFAULT_COMPONENTS = 200
#: the most components :func:`make_irregular_waves` accepts (the kinematics cost grows with
#: points times components)
MAX_COMPONENTS = 10_000
#: the largest spreading exponent n accepted: the spread of cos^n about the heading is then
#: 0.03 rad (standard deviation about 1 / sqrt(n)), still resolved by the sampling grid
#: (:data:`_SPREAD_GRID` points over pi)
MAX_SPREADING_EXPONENT = 1000.0
#: gamma's range accepted, the range usually quoted for JONSWAP seas (docs/references.md)
GAMMA_RANGE = (1.0, 7.0)

_SIGMA_BELOW, _SIGMA_ABOVE = 0.07, 0.09
_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(4)
_SPREAD_GRID = 20_001


def _jonswap_shape(x: Array, gamma: Array) -> Array:
    """S_J(omega) omega_p / H_s^2 at x = omega / omega_p (eq. (2) of the module docstring)."""
    sigma = jnp.where(x <= 1.0, _SIGMA_BELOW, _SIGMA_ABOVE)
    r = jnp.exp(-0.5 * ((x - 1.0) / sigma) ** 2)
    a_gamma = 1.0 - 0.287 * jnp.log(gamma)
    return a_gamma * (5.0 / 16.0) * x**-5 * jnp.exp(-1.25 * x**-4) * jnp.exp(r * jnp.log(gamma))


def jonswap_spectrum(
    omega: Float[ArrayLike, "*batch"],
    significant_height: Float[ArrayLike, ""],
    peak_period: Float[ArrayLike, ""],
    gamma: Float[ArrayLike, ""],
) -> Float[Array, "*batch"]:
    """JONSWAP spectral density S(omega) (m^2 s / rad), DNV-RP-C205 3.5.5 (eq. (2) of the
    module docstring); ``gamma = 1`` is Pierson-Moskowitz. omega > 0 (rad/s)."""
    omega = _as_float(omega)
    hs, tp, gamma = (
        jnp.asarray(v, dtype=omega.dtype) for v in (significant_height, peak_period, gamma)
    )
    omega_p = 2.0 * jnp.pi / tp
    return hs**2 / omega_p * _jonswap_shape(omega / omega_p, gamma)


def pierson_moskowitz_spectrum(
    omega: Float[ArrayLike, "*batch"],
    significant_height: Float[ArrayLike, ""],
    peak_period: Float[ArrayLike, ""],
) -> Float[Array, "*batch"]:
    """Pierson-Moskowitz spectral density (m^2 s / rad), eq. (1): JONSWAP with gamma = 1."""
    return jonswap_spectrum(omega, significant_height, peak_period, 1.0)


def dnv_peak_enhancement(
    significant_height: Float[ArrayLike, ""], peak_period: Float[ArrayLike, ""]
) -> Float[Array, ""]:
    """DNV-RP-C205 3.5.5.5's gamma when none is given: from phi = T_p / sqrt(H_s) (s, m),
    5 for phi <= 3.6, exp(5.75 - 1.15 phi) for 3.6 < phi < 5, 1 for phi >= 5."""
    tp = _as_float(peak_period)
    phi = tp / jnp.sqrt(jnp.asarray(significant_height, dtype=tp.dtype))
    return jnp.clip(jnp.exp(5.75 - 1.15 * phi), 1.0, 5.0)


def spreading_function(
    theta: Float[ArrayLike, "*batch"], exponent: float
) -> Float[Array, "*batch"]:
    """cos^n directional spreading D(theta) (1/rad) about the mean heading, DNV-RP-C205
    3.5.8: Gamma(1 + n/2) / (sqrt(pi) Gamma(1/2 + n/2)) cos^n(theta) for |theta| <= pi/2,
    0 beyond; its integral over theta is 1."""
    theta = _as_float(theta)
    n = jnp.asarray(exponent, dtype=theta.dtype)
    log_c = jax.scipy.special.gammaln(1.0 + n / 2) - jax.scipy.special.gammaln(0.5 + n / 2)
    c = jnp.exp(log_c) / jnp.sqrt(jnp.pi)
    inside = jnp.abs(theta) <= 0.5 * jnp.pi
    cos_t = jnp.where(inside, jnp.cos(theta), 0.0)
    return jnp.where(inside, c * jnp.maximum(cos_t, 0.0) ** n, 0.0)


class WaveComponents(NamedTuple):
    """The linear components of an irregular sea, each of shape (N,)."""

    omega: Array  # angular frequency (rad/s)
    wavenumber: Array  # k (rad/m)
    amplitude: Array  # a = sqrt(2 E) (m)
    direction: Array  # the heading of the component (rad)
    phase: Array  # phi (rad)


class IrregularWaves(AbstractWaves):
    """A random-phase linear sea from a JONSWAP spectrum, with Wheeler stretching (module
    docstring).

    Fields: ``significant_height`` H_s (m), ``peak_period`` T_p (s), ``gamma`` (peak
    enhancement, 1 for Pierson-Moskowitz), ``heading`` (mean heading, rad), ``depth`` (m),
    ``gravity`` (m/s^2), the per-component draws ``offsets`` (u_i in [0, 1), the frequency's
    place in its bin), ``phases`` (rad) and ``spread`` (theta_i, rad, relative to the
    heading), all (N,), and ``ramp`` (s, default 0: none). :func:`make_irregular_waves`
    draws them from a seed. Every float field is differentiable; jit and vmap work over
    fields, points and time as for the regular waves.
    """

    significant_height: Float[Array, ""] = eqx.field(converter=_as_float)
    peak_period: Float[Array, ""] = eqx.field(converter=_as_float)
    gamma: Float[Array, ""] = eqx.field(converter=_as_float)
    heading: Float[Array, ""] = eqx.field(converter=_as_float)
    depth: Float[Array, ""] = eqx.field(converter=_as_float)
    gravity: Float[Array, ""] = eqx.field(converter=_as_float)
    offsets: Float[Array, " components"] = eqx.field(converter=_as_float)
    phases: Float[Array, " components"] = eqx.field(converter=_as_float)
    spread: Float[Array, " components"] = eqx.field(converter=_as_float)
    ramp: Float[Array, ""] = eqx.field(default=0.0, converter=_as_float)

    def components(self) -> WaveComponents:
        """Frequencies, wavenumbers, amplitudes, directions and phases of the N components."""
        n = self.offsets.shape[-1]
        lo, hi = FREQUENCY_BAND
        dx = (hi - lo) / n
        left = lo + dx * jnp.arange(n, dtype=self.offsets.dtype)
        omega_p = 2.0 * jnp.pi / self.peak_period
        omega = omega_p * (left + self.offsets * dx)
        # Bin areas E_i / H_s^2 = int S_J(x) / H_s^2 dx over bin i, by Gauss-Legendre on
        # either side of the peak x = 1, where sigma jumps (S_J is only C1 there).
        gauss_x = jnp.asarray(_GAUSS_NODES, dtype=left.dtype)
        gauss_w = jnp.asarray(_GAUSS_WEIGHTS, dtype=left.dtype)
        split = jnp.clip(1.0, left, left + dx)
        area = jnp.zeros_like(left)
        for a, b in ((left, split), (split, left + dx)):
            nodes = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * gauss_x
            area = area + 0.5 * (b - a) * (_jonswap_shape(nodes, self.gamma) @ gauss_w)
        amplitude = self.significant_height * jnp.sqrt(2.0 * area)
        k = wavenumber(omega, self.depth, self.gravity)
        return WaveComponents(omega, k, amplitude, self.heading + self.spread, self.phases)

    def _phases(self, t: Time, x: Points):
        x = _as_float(x)
        _check_points(x)
        t = jnp.asarray(t, dtype=x.dtype)
        c = self.components()
        cos_b, sin_b = jnp.cos(c.direction), jnp.sin(c.direction)
        psi = c.wavenumber * (x[..., 0, None] * cos_b + x[..., 1, None] * sin_b)
        psi = psi - c.omega * t + c.phase
        return x, t, c, cos_b, sin_b, jnp.cos(psi), jnp.sin(psi)

    def elevation(self, t: Time, x: Points) -> Float[Array, "*points"]:
        _, _, c, _, _, cos_psi, _ = self._phases(t, x)
        return jnp.sum(c.amplitude * cos_psi, axis=-1)

    def _kinematics(self, t: Time, x: Points) -> tuple[Array, Array]:
        """Unramped velocity and local acceleration, (..., 3) each, zero above eta."""
        x, t, c, cos_b, sin_b, cos_psi, sin_psi = self._phases(t, x)
        d = self.depth
        av = c.amplitude * c.omega
        eta = jnp.sum(c.amplitude * cos_psi, axis=-1)
        eta_t = jnp.sum(av * sin_psi, axis=-1)
        z = x[..., 2]
        wet = z <= eta
        # Clip before stretching: dry points stay finite (no NaN through the where) and
        # points under the seabed see the seabed values (dz'/dt = 0 there).
        z_c = jnp.minimum(jnp.maximum(z, -d), eta)
        column = jnp.maximum(d + eta, 1e-6 * d)  # d + eta; a trough below the bed is nonsense
        z_s = jnp.clip((z_c - eta) * d / column, -d, 0.0)
        dzs_dt = -eta_t * d * (z_c + d) / column**2
        ch, sh = _linear_ratios(c.wavenumber, d, z_s[..., None])
        u_h = av * ch * cos_psi
        u_z = av * sh * sin_psi
        a_h = c.omega * av * ch * sin_psi + dzs_dt[..., None] * c.wavenumber * av * sh * cos_psi
        a_z = -c.omega * av * sh * cos_psi + dzs_dt[..., None] * c.wavenumber * av * ch * sin_psi

        def vector(h, v):
            out = jnp.stack(
                [jnp.sum(h * cos_b, -1), jnp.sum(h * sin_b, -1), jnp.sum(v, -1)], axis=-1
            )
            return jnp.where(wet[..., None], out, jnp.zeros_like(out))

        return vector(u_h, u_z), vector(a_h, a_z)

    def _ramp(self, t: Time, x: Points) -> tuple[Array, Array]:
        return _ramp_and_rate(self.ramp, t, x)

    def velocity(self, t: Time, x: Points) -> Points:
        return self._ramp(t, x)[0] * self._kinematics(t, x)[0]

    def acceleration(self, t: Time, x: Points) -> Points:
        """d/dt of the ramped velocity at fixed x: f(t) a + f'(t) u."""
        f, df = self._ramp(t, x)
        u, a = self._kinematics(t, x)
        return f * a + df * u


_UNITS = {
    "significant_height": "m",
    "peak_period": "s",
    "depth": "m",
    "gravity": "m/s^2",
    "ramp": "s",
}


def _check_positive(field: str, value: ArrayLike, allow_zero: bool = False) -> None:
    """ValueError unless value > 0 (>= 0 with allow_zero); traced values pass unchecked."""
    _check_positive_number(field, value, _UNITS[field], allow_zero)


def _spread_draws(n: int, exponent: float | None, key: Array) -> np.ndarray:
    """theta_i = F^-1((p_i + w_i) / N) of the cos^n spreading, or zeros (long-crested)."""
    if exponent is None:
        return np.zeros(n)
    k_perm, k_jitter = jax.random.split(key)
    perm = np.asarray(jax.random.permutation(k_perm, n), dtype=float)
    jitter = np.asarray(jax.random.uniform(k_jitter, (n,), dtype=jnp.float64))
    quantile = (perm + jitter) / n
    theta = np.linspace(-0.5 * np.pi, 0.5 * np.pi, _SPREAD_GRID)
    pdf = np.cos(theta).clip(0.0) ** exponent
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(theta))])
    cdf /= cdf[-1]
    keep = np.concatenate([[True], np.diff(cdf) > 0])  # interp needs increasing abscissae
    return np.interp(quantile, cdf[keep], theta[keep])


def make_irregular_waves(
    spectrum: str,
    significant_height: Float[ArrayLike, ""],
    peak_period: Float[ArrayLike, ""],
    heading_deg: Float[ArrayLike, ""],
    depth: Float[ArrayLike, ""],
    gravity: Float[ArrayLike, ""],
    *,
    gamma: Float[ArrayLike, ""] | None = None,
    spreading_exponent: float | None = None,
    components: int = DEFAULT_COMPONENTS,
    seed: int = 0,
    ramp: Float[ArrayLike, ""] = 0.0,
) -> IrregularWaves:
    """An irregular sea from config values (module docstring).

    Args:
        spectrum: "jonswap" or "pierson_moskowitz".
        significant_height: H_s = 4 sqrt(m0) (m), > 0.
        peak_period: T_p (s), > 0.
        heading_deg: mean direction of propagation (degrees from +x towards +y).
        depth: water depth (m), > 0; gravity: (m/s^2), > 0.
        gamma: JONSWAP peak enhancement in [1, 7]; None: :func:`dnv_peak_enhancement`
            (JONSWAP) or 1 (Pierson-Moskowitz, which refuses any other value).
        spreading_exponent: n of the cos^n spreading (0 < n <= 1000); None: long-crested.
        components: N, 1 to 10000.
        seed: PRNG seed (int >= 0) of the offsets, phases and directions.
        ramp: duration of the start-up ramp of the kinematics (s), >= 0.

    Raises:
        ValueError: one line naming the argument, the value and what is allowed (checked
        on concrete values; traced values pass unchecked).
    """
    if spectrum not in SPECTRA:
        raise ValueError(
            f"waves.theory = {spectrum!r} is not an irregular sea: choose one of "
            f"{', '.join(SPECTRA)}."
        )
    for field, value in (
        ("significant_height", significant_height),
        ("peak_period", peak_period),
        ("depth", depth),
        ("gravity", gravity),
    ):
        _check_positive(field, value)
    _check_positive("ramp", ramp, allow_zero=True)
    if isinstance(components, bool) or not isinstance(components, int | np.integer):
        raise ValueError(
            f"waves.components = {components!r} is not allowed: it must be an integer."
        )
    if not 1 <= components <= MAX_COMPONENTS:
        raise ValueError(
            f"waves.components = {components!r} is not allowed: it must be between 1 and "
            f"{MAX_COMPONENTS}."
        )
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"waves.seed = {seed!r} is not allowed: it must be an integer >= 0.")
    if spreading_exponent is not None and not (
        0.0 < float(spreading_exponent) <= MAX_SPREADING_EXPONENT
    ):
        raise ValueError(
            f"waves.spreading_exponent = {spreading_exponent!r} is not allowed: it must be "
            f"a number > 0 and <= {MAX_SPREADING_EXPONENT:g} (leave it out for a "
            "long-crested sea)."
        )
    if spectrum == "pierson_moskowitz":
        if gamma is not None and not (
            not isinstance(gamma, jax.core.Tracer) and np.all(np.asarray(gamma) == 1.0)
        ):
            raise ValueError(
                f"waves.gamma = {gamma!r} is not allowed for theory = 'pierson_moskowitz' "
                "(gamma = 1); use theory = 'jonswap' for another gamma."
            )
        gamma = 1.0
    elif gamma is None:
        gamma = dnv_peak_enhancement(significant_height, peak_period)
    elif not isinstance(gamma, jax.core.Tracer):
        g = np.asarray(gamma, dtype=float)
        if not np.all((g >= GAMMA_RANGE[0]) & (g <= GAMMA_RANGE[1])):
            raise ValueError(
                f"waves.gamma = {gamma!r} is not allowed: it must be a number between "
                f"{GAMMA_RANGE[0]:g} and {GAMMA_RANGE[1]:g}."
            )
    k_offsets, k_phases, k_spread = jax.random.split(jax.random.PRNGKey(int(seed)), 3)
    offsets = jax.random.uniform(k_offsets, (components,), dtype=jnp.float64)
    phases = jax.random.uniform(
        k_phases, (components,), dtype=jnp.float64, minval=0.0, maxval=2.0 * np.pi
    )
    spread = _spread_draws(components, spreading_exponent, k_spread)
    return IrregularWaves(
        significant_height=_as_float(significant_height),
        peak_period=_as_float(peak_period),
        gamma=_as_float(gamma),
        heading=jnp.deg2rad(_as_float(heading_deg)),
        depth=_as_float(depth),
        gravity=_as_float(gravity),
        offsets=offsets,
        phases=phases,
        spread=_as_float(spread),
        ramp=_as_float(ramp),
    )
