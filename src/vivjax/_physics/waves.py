r"""Regular-wave kinematics: no waves, linear (Airy) and Stokes second-order theory.

Conventions
-----------
SI units, z up, z = 0 the mean water surface, seabed at z = -d (``depth``). A wave of height
H (m, crest to trough at first order), period T (s) and heading beta (rad, from +x towards
+y) travels towards (cos beta, sin beta, 0). With omega = 2 pi / T, the wavenumber k from
the linear dispersion relation

    omega^2 = g k tanh(k d)                                            (1)

(solved by :func:`wavenumber`), the phase at a point x = (x, y, z) and time t is

    theta = k (x cos beta + y sin beta) - omega t + phase.

A crest is at the origin at t = 0 when ``phase`` is 0. Let s = z + d (height above the
seabed) and u_h the horizontal velocity along the heading, so that the velocity vector is
(u_h cos beta, u_h sin beta, w).

Theory
------
Velocity potential and surface to second order: Dean and Dalrymple (1991), *Water Wave
Mechanics for Engineers and Scientists*, World Scientific, chapter 11 (Stokes second-order
theory), written here with u = +grad phi (they use u = -grad phi); the same result is
Fenton (1985),
"A fifth-order Stokes theory for steady waves", J. Waterway Port Coastal Ocean Eng. 111(2),
216-234, truncated at second order, with the Eulerian mean velocity zero:

    phi = (H g / (2 omega)) cosh(k s) / cosh(k d) sin(theta)
        + (3/32) H^2 omega cosh(2 k s) / sinh^4(k d) sin(2 theta)        (2)

    eta = (H/2) cos(theta)
        + (H^2 k / 16) cosh(k d) (2 + cosh(2 k d)) / sinh^3(k d) cos(2 theta)   (3)

hence, with g k / omega = omega / tanh(k d),

    u_h = (H omega / 2) cosh(k s) / sinh(k d) cos(theta)
        + (3/16) H^2 omega k cosh(2 k s) / sinh^4(k d) cos(2 theta)      (4)
    w   = (H omega / 2) sinh(k s) / sinh(k d) sin(theta)
        + (3/16) H^2 omega k sinh(2 k s) / sinh^4(k d) sin(2 theta)      (5)

and the local acceleration (the partial derivative in time at a fixed point, not the
convective du/dt + (u . grad) u), in closed form:

    du_h/dt = (H omega^2 / 2) cosh(k s) / sinh(k d) sin(theta)
            + (3/8) H^2 omega^2 k cosh(2 k s) / sinh^4(k d) sin(2 theta)
    dw/dt   = -(H omega^2 / 2) sinh(k s) / sinh(k d) cos(theta)
            - (3/8) H^2 omega^2 k sinh(2 k s) / sinh^4(k d) cos(2 theta).

Airy (linear) theory is the first line of each equation. The wavenumber is the linear one
(1): the second-order theory has no correction to the celerity.

Evaluation
----------
- Points above the instantaneous surface (z > eta(t, x, y)) get zero velocity and
  acceleration (the elevation depends on x, y and t only, never on z). Below it the
  formulas are evaluated as they are, up to z = eta: there is no Wheeler stretching or
  linear extrapolation, so the crest kinematics of (4)-(5) above z = 0 are the exponential
  continuation of the formulas (they overpredict somewhat in steep crests).
- Points below the seabed (z < -d) get the seabed values (the formulas at s = 0), which
  keeps the field continuous for nodes that penetrate the seabed.
- The hyperbolic ratios are written with exponentials of non-positive arguments
  (e.g. cosh(k s) / sinh(k d) = e^{k z} (1 + e^{-2 k s}) / (1 - e^{-2 k d})) and z is
  clipped to [-d, eta] before they are evaluated, so deep water (k d of thousands) neither
  overflows nor gives NaN in values or gradients; the masked branch is always finite, so
  the ``jnp.where`` does not leak NaN into gradients.

Validity
--------
Regular, non-breaking waves on a flat bed of constant depth, no current. Steepness H / L
(L = 2 pi / k) well below the breaking limit 0.142 tanh(k d) (Miche); second-order Stokes
theory is the usual choice for intermediate and deep water. In shallow water its second
harmonic grows like 1 / (k d)^3: the Ursell number Ur = H L^2 / d^3 should stay below
about 8 pi^2 / 3 = 26 (beyond it eq. (3) shows a spurious secondary crest in the trough;
use cnoidal or stream-function theory there). Airy theory needs H / L << 1 and Ur << 1 as
well. Nothing here checks these limits.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from vivjax._physics.current import ramp_factor

__all__ = [
    "AbstractWaves",
    "AiryWaves",
    "NoWaves",
    "Stokes2Waves",
    "make_waves",
    "wavenumber",
]

# Newton steps after the Fenton-McKee guess (error < 1.7 %): quadratic convergence reaches
# rounding level in three for kd from 1e-4 to 1e6; one more is a margin that costs little.
_NEWTON_STEPS = 4

THEORIES = ("none", "airy", "stokes2")

Time = Float[ArrayLike, ""]
Points = Float[Array, "*points 3"]


def _as_float(x: ArrayLike) -> Array:
    """A strongly typed float JAX array (the default float for ints and Python numbers).

    Strong typing keeps a model built from Python floats and one built from arrays the same
    pytree type, so a jitted function does not recompile between them.
    """
    x = jnp.asarray(x)
    dtype = x.dtype if jnp.issubdtype(x.dtype, jnp.floating) else jnp.result_type(float)
    return jnp.asarray(x, dtype=dtype)


def wavenumber(
    omega: Float[ArrayLike, "*batch"],
    depth: Float[ArrayLike, "*batch"],
    gravity: Float[ArrayLike, "*batch"],
) -> Float[Array, "*batch"]:
    """Wavenumber k (rad/m) of linear waves: the root of omega^2 = g k tanh(k d).

    Args:
        omega: angular frequency (rad/s), > 0.
        depth: water depth d (m), > 0.
        gravity: gravitational acceleration g (m/s^2), > 0.
        The three broadcast against each other.

    Returns:
        k with the broadcast shape. Solved for x = k d from y = omega^2 d / g with the
        Fenton and McKee (1990, Coastal Eng. 14, 499-513) guess x0 = y coth(y^{3/4})^{2/3}
        and four unrolled Newton steps, so it is jit-able, vmap-able and differentiable in
        all arguments (derivatives are taken through the converged iteration). The relative
        residual |omega^2 - g k tanh(k d)| / omega^2 is at rounding level in float64.
        No value checks: non-positive inputs give NaN or nonsense.
    """
    omega, depth, gravity = jnp.broadcast_arrays(
        _as_float(omega), _as_float(depth), _as_float(gravity)
    )
    y = omega**2 * depth / gravity
    x0 = y / jnp.tanh(y**0.75) ** (2.0 / 3.0)

    x = x0
    # A fixed, small number of steps, unrolled: cheap to trace and to run eagerly.
    for _ in range(_NEWTON_STEPS):
        tanh_x = jnp.tanh(x)
        # f'(x) with sech^2 = 1 - tanh^2, which cannot overflow (cosh(x)^2 would).
        slope = tanh_x + x * (1.0 - tanh_x**2)
        x = x - (x * tanh_x - y) / slope
    return x / depth


def _linear_ratios(k: Array, depth: Array, z: Array) -> tuple[Array, Array]:
    """cosh(ks)/sinh(kd) and sinh(ks)/sinh(kd), s = z + d, for -d <= z <= eta (small).

    Written with exponentials of arguments <= k eta, so nothing overflows in deep water;
    expm1 keeps shallow water (small k d, k s) accurate.
    """
    s = z + depth
    one_minus_q = -jnp.expm1(-2.0 * k * depth)  # 1 - e^{-2kd}
    e1 = jnp.exp(k * z)
    c1 = e1 * (1.0 + jnp.exp(-2.0 * k * s)) / one_minus_q
    s1 = e1 * -jnp.expm1(-2.0 * k * s) / one_minus_q
    return c1, s1


def _depth_ratios(k: Array, depth: Array, z: Array) -> tuple[Array, Array, Array, Array]:
    """cosh(ks)/sinh(kd), sinh(ks)/sinh(kd), cosh(2ks)/sinh^4(kd), sinh(2ks)/sinh^4(kd).

    s = z + d >= 0 and z <= eta, so every exponential below has an argument <= k eta (small)
    and nothing overflows; expm1 keeps shallow water (small k d, k s) accurate.
    """
    s = z + depth
    one_minus_q = -jnp.expm1(-2.0 * k * depth)  # 1 - e^{-2kd}
    c1, s1 = _linear_ratios(k, depth, z)
    e2 = 8.0 * jnp.exp(2.0 * k * (z - depth)) / one_minus_q**4
    c2 = e2 * (1.0 + jnp.exp(-4.0 * k * s))
    s2 = e2 * -jnp.expm1(-4.0 * k * s)
    return c1, s1, c2, s2


def _elevation_factor(k: Array, depth: Array) -> Array:
    """cosh(kd) (2 + cosh(2kd)) / sinh^3(kd) = coth(kd) (2 + 3 / sinh^2(kd)), overflow-free."""
    q = jnp.exp(-2.0 * k * depth)
    one_minus_q = -jnp.expm1(-2.0 * k * depth)
    coth = (1.0 + q) / one_minus_q
    inv_sinh2 = 4.0 * q / one_minus_q**2
    return coth * (2.0 + 3.0 * inv_sinh2)


def _check_points(x: Array) -> None:
    if x.ndim < 1 or x.shape[-1] != 3:
        raise ValueError(
            f"wave kinematics: points x must have shape (..., 3), got {x.shape}; "
            "pass positions as an array whose last axis is (x, y, z)."
        )


# Shared by the two final regular-wave classes; ``w`` is an AiryWaves or Stokes2Waves and
# ``order`` is 1 (Airy) or 2 (Stokes), a Python int, so each class traces only its terms.


def _phase(w, t, x):
    """Angular frequency, wavenumber and phase theta at points x (...,) and time t."""
    omega = 2.0 * jnp.pi / w.period
    k = wavenumber(omega, w.depth, w.gravity)
    horizontal = x[..., 0] * jnp.cos(w.heading) + x[..., 1] * jnp.sin(w.heading)
    theta = k * horizontal - omega * t + w.phase
    return omega, k, theta


def _elevation(w, order, k, theta):
    """Surface elevation (m) from the phase."""
    eta = 0.5 * w.height * jnp.cos(theta)
    if order == 2:
        eta = eta + w.height**2 * k / 16.0 * _elevation_factor(k, w.depth) * jnp.cos(2.0 * theta)
    return eta


def _kinematics(w, order, t, x, derivative):
    """Velocity (derivative=0) or local acceleration (derivative=1), masked above eta."""
    x = _as_float(x)
    _check_points(x)
    t = jnp.asarray(t, dtype=x.dtype)
    omega, k, theta = _phase(w, t, x)
    eta = _elevation(w, order, k, theta)
    z = x[..., 2]
    wet = z <= eta
    # Clip before the hyperbolic functions: the dry branch stays finite (no NaN in the
    # where's gradient) and points under the seabed see the seabed values.
    z_eval = jnp.minimum(jnp.maximum(z, -w.depth), eta)
    c1, s1, c2, s2 = _depth_ratios(k, w.depth, z_eval)
    a1 = 0.5 * w.height * omega
    cos1, sin1 = jnp.cos(theta), jnp.sin(theta)
    if derivative == 0:
        u_h = a1 * c1 * cos1
        u_z = a1 * s1 * sin1
    else:
        u_h = a1 * omega * c1 * sin1
        u_z = -a1 * omega * s1 * cos1
    if order == 2:
        a2 = 3.0 / 16.0 * w.height**2 * omega * k
        cos2, sin2 = jnp.cos(2.0 * theta), jnp.sin(2.0 * theta)
        if derivative == 0:
            u_h = u_h + a2 * c2 * cos2
            u_z = u_z + a2 * s2 * sin2
        else:
            u_h = u_h + 2.0 * omega * a2 * c2 * sin2
            u_z = u_z - 2.0 * omega * a2 * s2 * cos2
    u = jnp.stack([u_h * jnp.cos(w.heading), u_h * jnp.sin(w.heading), u_z], axis=-1)
    return jnp.where(wet[..., None], u, jnp.zeros_like(u))


def _ramp_and_rate(ramp: Array, t: Time, x: Points) -> tuple[Array, Array]:
    """The start-up ramp f(t) of the kinematics (as the current's) and df/dt, in the
    dtype of the points x."""
    t = jnp.asarray(t, dtype=_as_float(x).dtype)
    return jax.jvp(lambda tt: ramp_factor(tt, ramp), (t,), (jnp.ones_like(t),))


class AbstractWaves(eqx.Module):
    """A wave field: surface elevation, fluid velocity and local acceleration.

    All methods take a scalar time t (s) and points x of shape (..., 3) (m) and are pure
    JAX (jit, vmap and grad work over points, time and the module's fields). They raise
    ``ValueError`` at trace time when the last axis of x is not 3.
    """

    @abc.abstractmethod
    def elevation(self, t: Time, x: Points) -> Float[Array, "*points"]:
        """Surface elevation eta (m) above z = 0 at the horizontal position of x, (...)."""

    @abc.abstractmethod
    def velocity(self, t: Time, x: Points) -> Points:
        """Fluid velocity (m/s), (..., 3); zero above the instantaneous surface."""

    @abc.abstractmethod
    def acceleration(self, t: Time, x: Points) -> Points:
        """Local fluid acceleration du/dt at fixed x (m/s^2), (..., 3); zero above eta."""


class NoWaves(AbstractWaves):
    """Still water: zero elevation and kinematics."""

    def elevation(self, t: Time, x: Points) -> Float[Array, "*points"]:
        x = _as_float(x)
        _check_points(x)
        return jnp.zeros(x.shape[:-1], dtype=x.dtype)

    def velocity(self, t: Time, x: Points) -> Points:
        x = _as_float(x)
        _check_points(x)
        return jnp.zeros_like(x)

    def acceleration(self, t: Time, x: Points) -> Points:
        x = _as_float(x)
        _check_points(x)
        return jnp.zeros_like(x)


class AbstractRegularWaves(AbstractWaves):
    """Regular waves of one height, period and heading, to the order ``order`` of Stokes'
    expansion (eqs. (2)-(5) of the module docstring).

    Fields (scalars, or arrays of one shape to vmap over): ``height`` H (m), ``period`` T
    (s), ``heading`` (rad, from +x towards +y), ``depth`` d (m), ``gravity`` g (m/s^2),
    ``phase`` (rad, default 0: a crest at x = 0, t = 0), ``ramp`` (s, default 0: none): the
    velocity and acceleration are multiplied by the current's smooth start-up ramp
    (:func:`vivjax._physics.current.ramp_factor`), so the statics at t = 0 see still water
    when ``ramp > 0``; the elevation is not ramped.
    """

    height: Float[Array, ""] = eqx.field(converter=_as_float)
    period: Float[Array, ""] = eqx.field(converter=_as_float)
    heading: Float[Array, ""] = eqx.field(converter=_as_float)
    depth: Float[Array, ""] = eqx.field(converter=_as_float)
    gravity: Float[Array, ""] = eqx.field(converter=_as_float)
    phase: Float[Array, ""] = eqx.field(default=0.0, converter=_as_float)
    ramp: Float[Array, ""] = eqx.field(default=0.0, converter=_as_float)
    order: ClassVar[int]  # set by each concrete class

    def elevation(self, t: Time, x: Points) -> Float[Array, "*points"]:
        x = _as_float(x)
        _check_points(x)
        _, k, theta = _phase(self, jnp.asarray(t, dtype=x.dtype), x)
        return _elevation(self, self.order, k, theta)

    def velocity(self, t: Time, x: Points) -> Points:
        return self._ramp(t, x)[0] * _kinematics(self, self.order, t, x, derivative=0)

    def acceleration(self, t: Time, x: Points) -> Points:
        """d/dt of the ramped velocity: f(t) a + f'(t) u."""
        f, df = self._ramp(t, x)
        a = _kinematics(self, self.order, t, x, derivative=1)
        return f * a + df * _kinematics(self, self.order, t, x, derivative=0)

    def _ramp(self, t: Time, x: Points) -> tuple[Array, Array]:
        return _ramp_and_rate(self.ramp, t, x)


class AiryWaves(AbstractRegularWaves):
    """Linear (Airy) regular waves: the first order of the module docstring's equations."""

    order: ClassVar[int] = 1


class Stokes2Waves(AbstractRegularWaves):
    """Stokes second-order regular waves, eqs. (2)-(5) of the module docstring.

    Valid for moderate steepness and Ursell number H L^2 / d^3 below about 26 (see the
    module docstring).
    """

    order: ClassVar[int] = 2


_UNITS = {"height": "m", "period": "s", "depth": "m", "gravity": "m/s^2"}


def _check_positive_number(
    field: str, value: ArrayLike, unit: str, allow_zero: bool = False, hint: str = ""
) -> None:
    """ValueError naming ``waves.<field>`` unless value is > 0 (>= 0 with allow_zero);
    skipped for traced values."""
    if isinstance(value, jax.core.Tracer):
        return
    arr = np.asarray(value, dtype=float)
    ok = np.all(arr >= 0.0) if allow_zero else np.all(arr > 0.0)
    if not ok:  # also catches NaN
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(
            f"waves.{field} = {value!r} is not allowed: it must be a number {bound} "
            f"in {unit}{hint}."
        )


def _check_value(field: str, value: ArrayLike, allow_zero: bool) -> None:
    """ValueError unless value is > 0 (>= 0 with allow_zero); skipped for traced values."""
    hint = " (for still water use theory = 'none')" if field == "height" else ""
    _check_positive_number(field, value, _UNITS[field], allow_zero, hint)


def make_waves(
    theory: str,
    height: Float[ArrayLike, ""],
    period: Float[ArrayLike, ""],
    heading_deg: Float[ArrayLike, ""],
    depth: Float[ArrayLike, ""],
    gravity: Float[ArrayLike, ""],
    ramp: Float[ArrayLike, ""] = 0.0,
) -> AbstractWaves:
    """Build a wave model from config values.

    Args:
        theory: "none", "airy" or "stokes2".
        height: wave height H (m); > 0, or >= 0 for "none".
        period: wave period T (s); > 0 (not checked and not used for "none").
        heading_deg: direction of propagation (degrees from +x towards +y).
        depth: water depth (m), > 0.
        gravity: gravitational acceleration (m/s^2), > 0.
        ramp: duration of the smooth start-up ramp of the kinematics (s), >= 0.

    Returns:
        :class:`NoWaves`, :class:`AiryWaves` or :class:`Stokes2Waves` (heading in radians).

    Raises:
        ValueError: unknown theory, or a non-positive height, period, depth or gravity
        (checked on concrete values only; traced values pass unchecked).
    """
    if theory not in THEORIES:
        raise ValueError(
            f"waves.theory = {theory!r} is not allowed: choose one of {', '.join(THEORIES)}."
        )
    _check_value("height", height, allow_zero=theory == "none")
    if theory != "none":
        _check_value("period", period, allow_zero=False)
    _check_value("depth", depth, allow_zero=False)
    _check_value("gravity", gravity, allow_zero=False)
    if theory == "none":
        return NoWaves()
    cls = AiryWaves if theory == "airy" else Stokes2Waves
    return cls(
        height=_as_float(height),
        period=_as_float(period),
        heading=jnp.deg2rad(_as_float(heading_deg)),
        depth=_as_float(depth),
        gravity=_as_float(gravity),
        ramp=_as_float(ramp),
    )
