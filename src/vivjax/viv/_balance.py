"""The power balance of one cross-flow mode, solved for its amplitude (pure jax).

For mode n with angular frequency omega, modal amplitude A (m, the largest cross-flow
displacement along the riser) and cross-flow shape |phi(s)| (largest value 1), the local
amplitude is y(s) = A |phi(s)|, the velocity amplitude V(s) = omega A |phi(s)| and
a(s) = A / D = A |phi(s)| / D(s). Cycle-averaged powers per unit length (W/m), with a force
in phase with the velocity of amplitude (1/2) rho D U^2 Ce (the convention of Ce maps from
forced tests and of :class:`vivjax._physics.lift.ResponseLift`):

    p_Ce(s)  = (1/2) (1/2) rho D U^2 Ce(a(s), f_hat(s)) V(s),   f_hat = f D / U
    p_sw(s)  = (1/2) r_sw V^2,   r_sw = (omega pi rho D^2 / 2) (2 sqrt(2) / sqrt(Re_w)
               + C_sw a^2),   Re_w = omega D^2 / nu,  C_sw = 0.25     (still water)
    p_f(s)   = p_Ce      where U > 0: input where Ce > 0 (the excitation zone), the
                         fluid damping of the motion where Ce < 0
             = -p_sw     where U = 0 (still water; the fluid damping counted once), and
                         on a segment the flow cannot excite (a strake zone) where Ce > 0
    P_s      = zeta omega^3 A^2 M_n      (structural damping, modal ratio zeta)

and the balance is G(A) = (sum_j p_f,j l_j - P_s) / A = 0 (l_j the wetted unstretched
length of segment j). M_n = sum_j (m_j + Ca_j m_a,j) w_j is the cross-flow modal mass,
w_j the mean of phi^2 at segment j's end nodes. The frequency follows the added mass by the
Rayleigh quotient at the fixed shape, omega^2 = K_n / M_n(Ca), K_n = omega_0^2 M_n(Ca_0)
(omega_0 the mode's frequency with the at-rest Ca_0 of the modes): iterated
``ca_iterations`` times at the amplitude (Ca(a, f_hat) tables), once otherwise.

The root is bracketed in (0, A_max], A_max the amplitude where the largest a(s) reaches the
top of the Ce table's amplitude grid: no response when G(0+) <= 0, A_max ("capped") when
G(A_max) > 0, else ``bisection_steps`` bisection steps. The result is the bisection's value
plus the implicit-function correction d - stop_gradient(d), d = -G / (dG/dA): the value
is unchanged and its derivative is dA/dtheta = -(dG/dtheta) / (dG/dA) with respect to every
table entry, the damping ratio and the current scale.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._physics.coefficients import AbstractCoefficient

#: Venugopal's still-water drag coefficient C_sw of the amplitude term of r_sw
STILL_WATER_DRAG = 0.25


class Segments(eqx.Module):
    """Per-segment inputs at the static state (each (segments,)), concrete arrays.

    ``speed`` U (m/s) is the incoming normal current speed at full current; ``length`` the
    wetted unstretched length (m); ``mass`` the structure and contents (kg per segment),
    ``added_mass_unit`` rho A_o l0 f (kg per segment and unit Ca); ``ca_rest`` Ca_0;
    ``excited`` 1 where the flow can excite the segment, 0 on a strake zone's
    (``Model.lift_excitation``).
    """

    speed: Float[Array, " segments"]
    diameter: Float[Array, " segments"]
    length: Float[Array, " segments"]
    mass: Float[Array, " segments"]
    added_mass_unit: Float[Array, " segments"]
    ca_rest: Float[Array, " segments"]
    inclination_deg: Float[Array, " segments"]
    water_density: Float[Array, ""]
    viscosity: Float[Array, ""]
    roughness: Float[Array, ""]
    turbulence_intensity: Float[Array, ""]
    excited: Float[Array, " segments"] | None = None


class ModeShapes(eqx.Module):
    """Cross-flow mode data (modes, ...): ``omega0`` (rad/s), ``phi`` |phi| at segment
    midpoints, ``phi2`` the mean of phi^2 at each segment's end nodes (both scaled to a
    largest |phi| of 1 over the midpoints), ``stiffness`` K_n = omega0^2 M_n(Ca_0)."""

    omega0: Float[Array, " modes"]
    phi: Float[Array, "modes segments"]
    phi2: Float[Array, "modes segments"]
    stiffness: Float[Array, " modes"]


class Coefficients(eqx.Module):
    """What the balance is differentiated in: the Ce and Ca coefficients, the modal
    structural damping ratio and a factor on the current speed (1: as given)."""

    excitation: AbstractCoefficient
    added_mass: AbstractCoefficient
    damping_ratio: Float[Array, ""]
    speed_scale: Float[Array, ""]


def _safe(x, ok, fill=1.0):
    return jnp.where(ok, x, fill)


def excitation_coefficient(coef: Coefficients, ad, fhat) -> Array:
    """Ce(A/D, f_hat); Re-independent (queried at the first point of its Re grid)."""
    return coef.excitation(jnp.zeros_like(ad), amplitude_ratio=ad, frequency_ratio=fhat)


def added_mass_coefficient(coef: Coefficients, seg: Segments, ad, fhat) -> Array:
    """Ca of the model's ``added_mass_normal`` at the response (A/D, f_hat), Re = U D / nu."""
    u = coef.speed_scale * seg.speed
    return coef.added_mass(
        u * seg.diameter / seg.viscosity,
        roughness=seg.roughness,
        turbulence_intensity=seg.turbulence_intensity,
        inclination_deg=seg.inclination_deg,
        amplitude_ratio=ad,
        frequency_ratio=fhat,
    )


def reduced_frequency(seg: Segments, coef: Coefficients, omega, fhat_still) -> Array:
    """f_hat = f D / U; ``fhat_still`` where U = 0 (there p_Ce vanishes with U^2)."""
    u = coef.speed_scale * seg.speed
    moving = u > 0
    return jnp.where(moving, omega / (2 * jnp.pi) * seg.diameter / _safe(u, moving), fhat_still)


def modal_mass(seg: Segments, phi2, ca) -> Array:
    """M_n = sum_j (m_j + Ca_j m_a,j) w_j (kg)."""
    return jnp.sum((seg.mass + ca * seg.added_mass_unit) * phi2)


def mode_frequency(
    seg, phi, phi2, stiffness, omega0, coef, amplitude, iterations, fhat_still
) -> Array:
    """omega at the amplitude: the Rayleigh quotient K_n / M_n(Ca(a, f_hat(omega)))
    iterated from omega0 (``iterations`` >= 1)."""
    ad = amplitude * phi / seg.diameter

    def step(omega, _):
        fhat = reduced_frequency(seg, coef, omega, fhat_still)
        ca = added_mass_coefficient(coef, seg, ad, fhat)
        return jnp.sqrt(stiffness / modal_mass(seg, phi2, ca)), None

    omega, _ = jax.lax.scan(step, omega0, None, length=iterations)
    return omega


def powers(
    seg: Segments, phi, phi2, stiffness, omega0, coef, amplitude, settings
) -> dict[str, Array]:
    """Per-segment fluid power p_f l (W), its excitation part, the zone mask, the
    structural power P_s (W), omega and the local A/D at ``amplitude`` (m)."""
    iterations, fhat_still = settings
    omega = mode_frequency(
        seg, phi, phi2, stiffness, omega0, coef, amplitude, iterations, fhat_still
    )
    u = coef.speed_scale * seg.speed
    rho, d = seg.water_density, seg.diameter
    ad = amplitude * phi / d
    fhat = reduced_frequency(seg, coef, omega, fhat_still)
    ce = excitation_coefficient(coef, ad, fhat)
    v = omega * amplitude * phi
    p_ce = 0.25 * rho * d * u**2 * ce * v * seg.length
    re_w = omega * d**2 / seg.viscosity
    r_sw = (
        0.5
        * omega
        * jnp.pi
        * rho
        * d**2
        * (2.0 * jnp.sqrt(2.0) / jnp.sqrt(re_w) + STILL_WATER_DRAG * ad**2)
    )
    p_sw = 0.5 * r_sw * v**2 * seg.length
    moving = u > 0
    excited = True if seg.excited is None else seg.excited > 0
    zone = moving & (ce > 0) & excited
    # a strake zone has no power in: where Ce > 0 its motion is damped as in still water
    p_f = jnp.where(moving & (zone | (ce <= 0)), p_ce, -p_sw)
    ca = added_mass_coefficient(coef, seg, ad, fhat)
    p_s = coef.damping_ratio * omega**3 * amplitude**2 * modal_mass(seg, phi2, ca)
    return dict(
        fluid=p_f,
        excitation=jnp.where(zone, p_ce, 0.0),
        zone=zone,
        structural=p_s,
        omega=omega,
        ad=ad,
        fhat=fhat,
        ce=ce,
    )


def balance(seg, phi, phi2, stiffness, omega0, coef, amplitude, settings) -> Array:
    """G(A) = (P_fluid - P_s) / A (W/m)."""
    p = powers(seg, phi, phi2, stiffness, omega0, coef, amplitude, settings)
    return (jnp.sum(p["fluid"]) - p["structural"]) / amplitude


def solve_amplitude(
    seg, phi, phi2, stiffness, omega0, coef, a_max_ratio, settings, steps=64
) -> tuple[Array, Array]:
    """(A, status) of one mode: status 0 no response, 1 solved, 2 capped at A_max.

    ``a_max_ratio`` is the top of Ce's amplitude grid; A_max = a_max_ratio / max(phi / D).
    """
    a_max = a_max_ratio / jnp.max(phi / seg.diameter)
    frozen = jax.lax.stop_gradient(coef)

    def g(a, c):
        return balance(seg, phi, phi2, stiffness, omega0, c, a, settings)

    a_low = 1e-9 * a_max
    g_low, g_high = g(a_low, frozen), g(a_max, frozen)

    def bisect(_, bracket):
        lo, hi = bracket
        mid = 0.5 * (lo + hi)
        up = g(mid, frozen) > 0
        return jnp.where(up, mid, lo), jnp.where(up, hi, mid)

    lo, hi = jax.lax.fori_loop(0, steps, bisect, (a_low, a_max))
    root = jax.lax.stop_gradient(0.5 * (lo + hi))
    slope = jax.lax.stop_gradient(jax.grad(g)(root, frozen))
    slope = jnp.where(slope < 0, slope, -1.0)  # a falling G at a root the bisection found
    delta = -g(root, coef) / slope
    solved = root + (delta - jax.lax.stop_gradient(delta))
    respond = g_low > 0
    capped = respond & (g_high > 0)
    amplitude = jnp.where(respond, jnp.where(capped, a_max, solved), 0.0)
    status = jnp.where(respond, jnp.where(capped, 2, 1), 0)
    return amplitude, status
