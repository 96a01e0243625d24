"""Prescribed motion of a riser end (vessel motion at the top, a shaker, a carriage).

A motion is a displacement d(t) (m) added to the end's anchor position; its velocity and
acceleration follow by forward-mode differentiation in time, so any smooth motion written
in JAX gives consistent kinematics.

- :class:`HarmonicMotion`: d_k(t) = r(t) a_k sin(2 pi t / T + phase_k) per axis k, r the
  smooth ramp of :func:`vivjax._physics.current.ramp_factor`.
- :class:`TableMotion`: a time table of displacements, interpolated by a C2 natural cubic
  spline (interpax ``cubic2``), so accelerations are continuous; held at the end values
  outside the table.
"""

from __future__ import annotations

import equinox as eqx
import interpax
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._physics.current import ramp_factor


class AbstractMotion(eqx.Module):
    """Displacement of an end from its anchor as a function of time."""

    def displacement(self, t) -> Float[Array, 3]:
        raise NotImplementedError

    def kinematics(self, t) -> tuple[Array, Array, Array]:
        """Displacement, velocity and acceleration at time t, each of shape (3,)."""
        t = jnp.asarray(t, dtype=jnp.result_type(float))

        def vel(tt):
            return jax.jvp(self.displacement, (tt,), (jnp.ones_like(tt),))

        (d, v), (_, a) = jax.jvp(vel, (t,), (jnp.ones_like(t),))
        return d, v, a


class NoMotion(AbstractMotion):
    """A fixed end."""

    def displacement(self, t) -> Array:
        return jnp.zeros(3, dtype=jnp.result_type(float)) * t


class HarmonicMotion(AbstractMotion):
    """Harmonic motion per axis: amplitude (3,) m, period s, phase (3,) rad, ramp s."""

    amplitude: Float[Array, 3]
    period: Float[Array, ""]
    phase: Float[Array, 3]
    ramp: Float[Array, ""]

    def displacement(self, t) -> Array:
        omega = 2.0 * jnp.pi / self.period
        return ramp_factor(t, self.ramp) * self.amplitude * jnp.sin(omega * t + self.phase)


class TableMotion(AbstractMotion):
    """Tabulated displacement: times (K,) s strictly increasing, displacement (K, 3) m."""

    times: Float[Array, " samples"]
    values: Float[Array, "samples 3"]

    def displacement(self, t) -> Array:
        tc = jnp.clip(t, self.times[0], self.times[-1])
        # interpax mixes integer and float arrays internally
        with jax.numpy_dtype_promotion("standard"):
            return interpax.interp1d(tc, self.times, self.values, method="cubic2")
