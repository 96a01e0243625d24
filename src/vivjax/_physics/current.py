"""Ocean currents as functions of time and position.

A current is any :class:`AbstractCurrent`: ``velocity(t, x)`` gives the fluid velocity
(m/s) at points x of shape (..., 3) and time t (s). Built in:

- :class:`DepthProfileCurrent`: horizontal speed and heading interpolated linearly
  against depth below the mean surface, constant beyond the table ends; the config's
  ``uniform`` (one depth), ``linear`` (surface speed to zero at ``zero_depth``, zero below)
  and ``table`` profiles are all of this kind.
- :class:`FieldCurrent`: any JAX function ``u(t, x) -> (..., 3)`` (ocean-model output, a
  towing carriage's speed history, a 3D field).

Every current can carry a smooth start-up ramp r(t) = (1 - cos(pi t / T)) / 2 for t < T,
1 after (C1 at both ends). Points above the surface (z > 0) get the speed at z = 0; the
load
code zeroes fluid loads on the dry part of a segment.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float


def ramp_factor(t: Float[Array, ""], ramp: Float[Array, ""]) -> Float[Array, ""]:
    """Smooth 0-to-1 ramp over ``ramp`` seconds; 1 at once when ``ramp <= 0``."""
    safe = jnp.where(ramp > 0, ramp, 1.0)
    x = jnp.clip(t / safe, 0.0, 1.0)
    return jnp.where(ramp > 0, 0.5 * (1.0 - jnp.cos(jnp.pi * x)), 1.0)


class AbstractCurrent(eqx.Module):
    """A fluid velocity field u(t, x)."""

    def velocity(self, t, x: Float[Array, "... 3"]) -> Float[Array, "... 3"]:
        raise NotImplementedError

    def acceleration(self, t, x: Float[Array, "... 3"]) -> Float[Array, "... 3"]:
        """Local acceleration du/dt (m/s2), by forward-mode differentiation in time."""
        t = jnp.asarray(t, dtype=x.dtype)
        return jax.jvp(lambda tt: self.velocity(tt, x), (t,), (jnp.ones_like(t),))[1]


class NoCurrent(AbstractCurrent):
    """Still water."""

    def velocity(self, t, x) -> Array:
        return jnp.zeros_like(x)


class DepthProfileCurrent(AbstractCurrent):
    """Horizontal current against depth (positive down from the mean surface).

    ``depths`` (K,) strictly increasing, ``speeds`` (K,) m/s, ``headings`` (K,) rad from +x
    towards +y; piecewise-linear in depth, constant beyond the ends; times a start-up ramp.
    """

    depths: Float[Array, " levels"]
    speeds: Float[Array, " levels"]
    headings: Float[Array, " levels"]
    ramp: Float[Array, ""]

    def velocity(self, t, x) -> Array:
        depth = jnp.maximum(-x[..., 2], 0.0)
        speed = jnp.interp(depth, self.depths, self.speeds)
        heading = jnp.interp(depth, self.depths, self.headings)
        speed = speed * ramp_factor(jnp.asarray(t, dtype=x.dtype), self.ramp)
        return jnp.stack(
            [speed * jnp.cos(heading), speed * jnp.sin(heading), jnp.zeros_like(speed)], axis=-1
        )


class FieldCurrent(AbstractCurrent):
    """A user's current field: ``fn(t, x)`` with x of shape (..., 3) returns (..., 3) m/s.

    ``fn`` must be written in JAX (it is traced); its parameters, if it is an equinox
    module, are leaves of the model and can be differentiated or vmapped.
    """

    fn: Callable
    ramp: Float[Array, ""]

    def velocity(self, t, x) -> Array:
        u = jnp.broadcast_to(self.fn(t, x), x.shape)
        return u * ramp_factor(jnp.asarray(t, dtype=x.dtype), self.ramp)
