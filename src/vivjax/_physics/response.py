"""Per-segment estimator of the cross-flow amplitude A/D and response frequency f D / U.

Carried as ODE state (five variables per segment) and driven by the segment midpoint's
cross-flow velocity v_y = v . e_L (e_L the lift direction of the segment flow). With the
filter rate r = 1 / tau, tau = n_c D / (St U) (n_c cycles of the local Strouhal period):

    y'   = v_y - r y                       (leaky integral: displacement, mean removed)
    p1'  = 2 r (y^2   - p1),   p2' = 2 r (p1 - p2)     (two-stage low pass of y^2)
    q1'  = 2 r (v_y^2 - q1),   q2' = 2 r (q1 - q2)     (two-stage low pass of v_y^2)

    A     = sqrt(2 p2)                     (double-where: A = 0 at p2 = 0)
    omega = sqrt((q2 + eps omega_St^2) / (p2 + eps)),   eps = (delta D)^2, delta = 1e-3
    A/D,  f_hat = omega D / (2 pi U)

Each stage has time constant tau / 2, so the cascade's mean delay is tau and the ripple
at twice the response frequency is attenuated by (omega tau)^2. eps sets the frequency
to the Strouhal one (f_hat = St) when the segment is at rest and biases it by about
eps / p2 (4e-6 at A/D = 0.5). For harmonic motion y = A sin(omega t) the estimate
converges as exp(-2 t / tau) (1 + 2 t / tau); for a sum of harmonics it gives the
RMS-equivalent amplitude A = sqrt(2) RMS(y) = sqrt(sum A_k^2) and the RMS frequency
weighted by displacement variance, omega^2 = sum A_k^2 omega_k^2 / sum A_k^2
(docs/theory.md, "Response estimator"). At U = 0 the filters freeze (r = 0).
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

__all__ = ["N_ESTIMATOR_STATES", "REGULARISATION", "estimate", "estimator_rates", "filter_rate"]

#: state variables per segment: y, p1, p2, q1, q2
N_ESTIMATOR_STATES = 5
#: delta: the amplitude (in diameters) below which the frequency tends to the Strouhal one
REGULARISATION = 1e-3


def filter_rate(filter_cycles, diameter, speed, strouhal) -> Float[Array, " segments"]:
    """r = 1 / tau = St U / (n_c D) (1/s); zero at rest."""
    return strouhal * speed / (filter_cycles * diameter)


def estimator_rates(
    state: Float[Array, "segments 5"], cross_velocity: Float[Array, " segments"], rate
) -> Float[Array, "segments 5"]:
    """d(state)/dt of the estimator (module docstring) for the cross-flow velocity v_y (m/s)
    and the filter rate r (1/s)."""
    y, p1, p2, q1, q2 = (state[:, k] for k in range(N_ESTIMATOR_STATES))
    two_r = 2.0 * rate
    return jnp.stack(
        [
            cross_velocity - rate * y,
            two_r * (y * y - p1),
            two_r * (p1 - p2),
            two_r * (cross_velocity**2 - q1),
            two_r * (q1 - q2),
        ],
        axis=-1,
    )


def estimate(
    state: Float[Array, "segments 5"], diameter, speed, strouhal
) -> tuple[Array, Array, Array]:
    """(A/D, f_hat = f D / U, velocity amplitude sqrt(2 <v_y^2>) in m/s) per segment.

    No NaN value or gradient at rest (p2 = 0, U = 0): A/D is 0 there, f_hat the Strouhal
    number and the velocity amplitude 0.
    """
    p2, q2 = state[:, 2], state[:, 4]
    moving = p2 > 0
    amplitude = jnp.where(moving, jnp.sqrt(2.0 * jnp.where(moving, p2, 1.0)), 0.0)
    eps = (REGULARISATION * diameter) ** 2
    flowing = speed > 0
    u = jnp.where(flowing, speed, 1.0)
    omega_st = 2.0 * jnp.pi * strouhal * u / diameter
    omega = jnp.sqrt((jnp.maximum(q2, 0.0) + eps * omega_st**2) / (jnp.maximum(p2, 0.0) + eps))
    f_hat = jnp.where(flowing, omega * diameter / (2.0 * jnp.pi * u), strouhal)
    q_pos = q2 > 0
    velocity_amplitude = jnp.where(q_pos, jnp.sqrt(2.0 * jnp.where(q_pos, q2, 1.0)), 0.0)
    return amplitude / diameter, f_hat, velocity_amplitude
