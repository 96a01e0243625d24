"""What a flexible riser's sensors measure (:mod:`vivjax.calibration._setups`): the
accelerations at the accelerometers and the top effective tension (:func:`top_tension`), the
bending strain at strain gauges (:class:`GaugeOperator`, :func:`gauge_operator`,
:func:`bending_strain`; sign convention in docs/records.md) and the displacements of
optical-tracking targets (:func:`observe_flexible`), node values interpolated along the arc
length (:func:`interpolation_matrix`); the channels :data:`FLEXIBLE_CHANNELS`.

Imports :mod:`vivjax._model`, :mod:`vivjax._physics` (dynamics, structure) and
:mod:`vivjax.post._stresses` (the joint curvature).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._physics.dynamics import State, accelerations, apply_constraints
from vivjax._physics.structure import pressure_tension, wall_tension
from vivjax.post._stresses import joint_bending

#: Flexible-riser observables (``acceleration_*`` per sensor, ``axial_tension`` one value).
FLEXIBLE_CHANNELS: tuple[str, ...] = (
    "acceleration_cf",
    "acceleration_il",
    "axial_tension",
    "strain",
    "tracking_cf",
    "tracking_il",
)


def interpolation_matrix(arc_length: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(points, nodes) weights of linear interpolation along arc length (NumPy)."""
    s = np.asarray(arc_length, dtype=np.float64)
    p = np.clip(np.asarray(points, dtype=np.float64), s[0], s[-1])
    j = np.clip(np.searchsorted(s, p, side="right") - 1, 0, s.size - 2)
    w = (p - s[j]) / (s[j + 1] - s[j])
    out = np.zeros((p.size, s.size))
    out[np.arange(p.size), j] = 1.0 - w
    out[np.arange(p.size), j + 1] += w
    return out


def top_tension(model: Model, r, v) -> Float[Array, ""]:
    """Effective tension at the top end (N): the top segment's T_w + pressure part, plus the
    submerged weight of its upper half (zero for a horizontal riser)."""
    sec, env = model.section, model.environment
    t_e = wall_tension(model, r, v)[-1] + pressure_tension(model, r)[-1]
    weight = (sec.mass_per_length[-1] - env.water_density * sec.outer_area[-1]) * env.gravity
    return t_e + 0.5 * sec.length[-1] * weight


class GaugeOperator(eqx.Module):
    """How strain gauges see a riser: ``weights`` (gauges, nodes) linear interpolation of
    node curvatures to the gauge arc lengths, ``lever`` (gauges, 2) the strain per unit
    curvature on the section axes (e1, e2), ``r_g (sin theta, -cos theta)`` (m)."""

    weights: Float[Array, "gauges nodes"]
    lever: Float[Array, "gauges 2"]


def gauge_operator(model: Model, arc_length, angle, radius) -> GaugeOperator:
    """The :class:`GaugeOperator` of gauges at ``arc_length`` (m from the bottom end),
    ``angle`` theta (rad, from in-line +x towards cross-flow +y) and ``radius`` r_g (m),
    each (gauges,), on a flexible-riser model of :func:`flexible_riser_model`.

    :func:`bending_strain` gives ``eps = kappa_1 l_1 + kappa_2 l_2`` with ``l`` the lever:
    ``eps(theta) = r_g (kappa_1 sin theta - kappa_2 cos theta)``, the Euler-Bernoulli
    strain ``p . (t x kappa_b)`` of the fibre at ``p = r_g (cos theta e1 + sin theta e2)``
    (tension on the outside of the bend), as :mod:`vivjax.post._stresses` takes the bending
    stress (there with the moment).
    """
    arc = np.asarray(arc_length, dtype=np.float64)
    theta = np.asarray(angle, dtype=np.float64)
    r_g = np.broadcast_to(np.asarray(radius, dtype=np.float64), arc.shape)
    weights = interpolation_matrix(np.asarray(model.arc_length), arc)
    lever = np.stack([r_g * np.sin(theta), -r_g * np.cos(theta)], axis=-1)
    return GaugeOperator(jnp.asarray(weights), jnp.asarray(lever))


def bending_strain(model: Model, r, gauges: GaugeOperator) -> Float[Array, " gauges"]:
    """Bending strain (1, tension positive) at the gauges from node positions ``r``.

    The curvature vector on the section frame fixed to the wall comes from
    :func:`vivjax.post._stresses.joint_bending` at the interior joints (the discrete
    curvature ``2 (t1 x t2) / (1 + t1 . t2) / l``, frame (e1, e2) carried from the straight
    rest shape, where e1 = +x in-line and e2 = +y cross-flow, by parallel transport); the
    pinned ends carry no moment, so their curvature is zero. Node values are interpolated
    linearly along the arc length to the gauges (``gauges.weights``) and dotted with
    ``gauges.lever`` (:func:`gauge_operator`).
    """
    bend = joint_bending(r, model.section.length, static=model.boundary.anchor)
    k = bend.curvature_section
    zero = jnp.zeros((1, 2), dtype=k.dtype)
    at_nodes = jnp.concatenate([zero, k, zero], axis=0)
    return jnp.sum((gauges.weights @ at_nodes) * gauges.lever, axis=-1)


def observe_flexible(
    model: Model,
    ts: Float[Array, " time"],
    states: State,
    sensor_weights: Float[Array, "sensors nodes"],
    gauges: GaugeOperator | None = None,
    target_weights: Float[Array, "targets nodes"] | None = None,
) -> dict[str, Array]:
    """What a flexible riser's sensors measure at the times ``ts`` from saved states.

    ``sensor_weights`` (sensors, nodes) interpolates node quantities to the sensors
    (:func:`interpolation_matrix` of the model's arc length and the sensor arc lengths).
    Returns ``acceleration_cf`` (time, sensors) = y, ``acceleration_il`` (time, sensors) = x
    acceleration (m/s2) and ``axial_tension`` (time,) the top effective tension (N); with
    ``gauges`` (:func:`gauge_operator`) also ``strain`` (time, gauges), the bending strain
    at the strain gauges (:func:`bending_strain`); with ``target_weights`` (targets, nodes;
    :func:`interpolation_matrix` at the optical-tracking targets) also ``tracking_cf`` /
    ``tracking_il`` (time, targets), the y / x displacement from the rest shape (m).
    """

    def one(t, state):
        r, v = apply_constraints(model, t, state.position, state.velocity)
        acc = accelerations(model, t, r, v, state.lift, inline=state.inline)[0]
        at_sensors = sensor_weights @ acc
        eps = bending_strain(model, r, gauges) if gauges is not None else jnp.zeros(0)
        if target_weights is not None:
            moved = target_weights @ (r - model.boundary.anchor)
        else:
            moved = jnp.zeros((0, 3))
        return at_sensors[:, 1], at_sensors[:, 0], top_tension(model, r, v), eps, moved

    cf, il, tension, eps, moved = jax.vmap(one)(ts, states)
    out = {"acceleration_cf": cf, "acceleration_il": il, "axial_tension": tension}
    if gauges is not None:
        out["strain"] = eps
    if target_weights is not None:
        out["tracking_cf"] = moved[..., 1]
        out["tracking_il"] = moved[..., 0]
    return out
