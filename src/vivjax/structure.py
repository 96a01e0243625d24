"""Structural forces of the lumped-mass riser from a strain energy and a dissipation function.

Axial springs (segment j, unstretched length l0_j, strain eps_j = |r_{j+1} - r_j| / l0_j - 1):

    U_axial = sum_j 0.5 EA_j l0_j eps_j^2          (eps_j -> max(eps_j, 0) when tension-only)

Bending (joint i between unit tangents a and b): the curvature binormal of discrete elastic
rods (Bergou et al., "Discrete elastic rods", SIGGRAPH 2008),

    kappa_b = 2 (a x b) / (1 + a . b),   |kappa_b| = 2 tan(theta / 2),
    U_bend  = sum_i 0.5 k_i |kappa_b,i|^2,   k_i = 1 / (l0_{i-1} / (2 EI_{i-1}) + l0_i / (2 EI_i))

so k_i = EI / (mean length of the two segments) for a uniform riser (linear beam theory:
two half segments of compliance l / (2 EI) in series). A clamped end adds a joint between
the clamp direction and the end segment with a ghost segment of zero length,
k = 2 EI / l0, which makes each segment's direction the exact tangent at its midpoint
under uniform curvature (second-order accurate). The energy is smooth at zero angle
(no atan2, no norm of a zero vector).

Dissipation (Rayleigh), quadratic in the velocities:

    R = sum_j 0.5 C_j l0_j (d eps_j/dt)^2 + sum_i 0.5 c_i |d kappa_b,i / dt|^2

Forces are F = -dU/dr - dR/dv, both by jax.grad; d kappa_b/dt is a jax.jvp along v.
U and R depend on the nodes only through the segment vectors d_j = r_{j+1} - r_j and their
rates v_{j+1} - v_j, so both are written per segment (:class:`Segments`) and each gradient is
taken with respect to d (P_j = dU/dd_j, a pair of opposite forces +P_j on node j and -P_j on
node j + 1, :func:`pair_forces`). The dynamics builds :class:`Segments` once per force
evaluation and assembles the node forces once (:func:`ends_to_nodes`); both maps between
nodes and segments are two-tap convolutions, so that XLA computes each segment's terms once
instead of once per node it touches (docs/benchmarks.md).

Tensions (DESIGN.md): wall tension T_w = EA eps + C d(eps)/dt (the axial force in the wall);
effective tension T_e = T_w - p_i A_i + p_o A_o. The pressure terms enter the dynamics as
an axial force per segment (see :func:`pressure_forces`), not through U, because p_o moves
with the segment.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .model import Model


def safe_norm(x: Float[Array, "... 3"], axis: int = -1) -> Float[Array, ...]:
    """Euclidean norm with a zero (not NaN) gradient at the zero vector (double where)."""
    sq = jnp.sum(x * x, axis=axis)
    ok = sq > 0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, sq, 1.0)), 0.0)


class Segments(eqx.Module):
    """Per-segment geometry and kinematics of the nodes (r, v): segment vectors
    d_j = r_{j+1} - r_j (m), stretched lengths |d_j| (m), unit tangents, midpoints (m), rates
    of the segment vectors v_{j+1} - v_j and midpoint velocities (m/s)."""

    vector: Float[Array, "segments 3"]
    length: Float[Array, " segments"]
    tangent: Float[Array, "segments 3"]
    midpoint: Float[Array, "segments 3"]
    rate: Float[Array, "segments 3"]
    mid_velocity: Float[Array, "segments 3"]


def _unit(d):
    length = safe_norm(d)
    return length, d / jnp.where(length > 0, length, 1.0)[:, None]


def segments(r: Float[Array, "nodes 3"], v: Float[Array, "nodes 3"]) -> Segments:
    """:class:`Segments` of node positions r and velocities v.

    The differences and midpoints come from one two-tap convolution (see
    :func:`ends_to_nodes`): its reverse pass, the map of every term's cotangent back onto
    the nodes, is then one convolution too, not a fusion of padded copies."""
    w = np.zeros((2, 6, 12))
    for block in (0, 1):  # r -> (d, midpoint), v -> (rate, mid velocity)
        rows = slice(3 * block, 3 * block + 3)
        for k, (left, right) in enumerate(((-1.0, 1.0), (0.5, 0.5))):
            cols = slice(6 * block + 3 * k, 6 * block + 3 * k + 3)
            w[0, rows, cols] = left * np.eye(3)
            w[1, rows, cols] = right * np.eye(3)
    out = _two_taps(jnp.concatenate([r, v], axis=1), w, 0)
    d = out[:, 0:3]
    length, t = _unit(d)
    return Segments(vector=d, length=length, tangent=t, midpoint=out[:, 3:6],
                    rate=out[:, 6:9], mid_velocity=out[:, 9:12])


def segment_geometry(r: Float[Array, "nodes 3"]):
    """Segment vectors d (S, 3), stretched lengths (S,) and unit tangents t (S, 3)."""
    d = r[1:] - r[:-1]
    length, t = _unit(d)
    return d, length, t


def _two_taps(x: Float[Array, "n c"], w, pad: int) -> Float[Array, "m k"]:
    """y_i = x_{i-pad} w[0] + x_{i-pad+1} w[1] along the leading axis, zero beyond the
    ends (``w`` a (2, c, k) NumPy array): a convolution with two taps."""
    return jax.lax.conv_general_dilated(x[None], jnp.asarray(w, dtype=x.dtype), (1,),
                                        [(pad, pad)], dimension_numbers=("NWC", "WIO", "NWC"))[0]


def ends_to_nodes(start: Float[Array, "segments ..."], end: Float[Array, "segments ..."]):
    """Node values from what each segment puts on its start node (j) and end node (j + 1):
    node_i = start_i + end_{i-1}.

    A two-tap convolution rather than two padded copies added: XLA's CPU backend fuses a
    concatenation with everything that computes its operands, and then evaluates every
    per-segment term once per node, per side and per component (a loop fusion of about 380
    operations per node element in the riser's force assembly). A convolution takes its
    operands computed, so each segment's terms are evaluated once. Measured on the
    benchmark riser: forward 0.83 x and reverse gradient 0.80 x the time of the concatenated
    form (docs/benchmarks.md)."""
    n, tail = start.shape[0], start.shape[1:]
    c = math.prod(tail)
    w = np.zeros((2, 2 * c, c))
    w[0, :c] = np.eye(c)  # end of segment i - 1
    w[1, c:] = np.eye(c)  # start of segment i
    both = jnp.concatenate([end.reshape(n, c), start.reshape(n, c)], axis=1)
    return _two_taps(both, w, 1).reshape((n + 1,) + tail)


def pair_forces(pair: Float[Array, "segments 3"]) -> Float[Array, "nodes 3"]:
    """Node forces of opposite forces +P_j on node j and -P_j on node j + 1 (N)."""
    return ends_to_nodes(pair, -pair)


def axial_strain(model: Model, r: Float[Array, "nodes 3"]) -> Float[Array, " segments"]:
    """Engineering strain of each segment."""
    _, length, _ = segment_geometry(r)
    return length / model.section.length - 1.0


def axial_strain_rate(model: Model, r, v) -> Float[Array, " segments"]:
    """d(eps)/dt = t . (v_{j+1} - v_j) / l0_j."""
    _, _, t = segment_geometry(r)
    return jnp.sum(t * (v[1:] - v[:-1]), axis=-1) / model.section.length


def _joints(model: Model, t: Float[Array, "segments 3"]):
    """Incoming and outgoing unit tangents of each joint from the segment tangents."""
    a, b = t[:-1], t[1:]
    bnd = model.boundary
    if bnd.bottom_clamped:
        a = jnp.concatenate([bnd.bottom_clamp_direction[None], a])
        b = jnp.concatenate([t[:1], b])
    if bnd.top_clamped:
        a = jnp.concatenate([a, t[-1:]])
        b = jnp.concatenate([b, -bnd.top_clamp_direction[None]])
    return a, b


def joint_tangents(model: Model, r: Float[Array, "nodes 3"]):
    """Incoming and outgoing unit tangents (J, 3) of each joint, in arc-length order.

    A clamped bottom end is a joint between its clamp direction and segment 0; a clamped
    top end is a joint between segment N - 1 and minus its clamp direction (the direction
    leaves the end into the riser, so the riser arrives along its opposite).
    """
    _, _, t = segment_geometry(r)
    return _joints(model, t)


def _curvature(model: Model, d: Float[Array, "segments 3"]) -> Float[Array, "joints 3"]:
    """kappa_b per joint from the segment vectors (see :func:`curvature_binormal`)."""
    a, b = _joints(model, _unit(d)[1])
    denom = 1.0 + jnp.sum(a * b, axis=-1)
    ok = (denom > 0) | (joint_stiffness(model) > 0)
    kb = 2.0 * jnp.cross(a, b) / jnp.where(ok, denom, 1.0)[:, None]
    return jnp.where(ok[:, None], kb, 0.0)


def curvature_binormal(model: Model, r: Float[Array, "nodes 3"]) -> Float[Array, "joints 3"]:
    """kappa_b = 2 (a x b) / (1 + a . b) per joint (dimensionless).

    Joints without bending stiffness (cables) may fold back (a . b = -1); their kappa_b is
    set to zero there instead of dividing by zero.
    """
    return _curvature(model, r[1:] - r[:-1])


def _joint_halves(model: Model, per_segment):
    """Values of the segments before and after each joint (ghost: None marks length 0)."""
    before, after = per_segment[:-1], per_segment[1:]
    bnd = model.boundary
    zero = jnp.zeros(1, dtype=per_segment.dtype)
    if bnd.bottom_clamped:
        before = jnp.concatenate([zero, before])
        after = jnp.concatenate([per_segment[:1], after])
    if bnd.top_clamped:
        before = jnp.concatenate([before, per_segment[-1:]])
        after = jnp.concatenate([after, zero])
    return before, after


def joint_stiffness(model: Model) -> Float[Array, " joints"]:
    """Rotational stiffness (N m) of each joint: two half segments in series."""
    sec = model.section
    ei = sec.bending_stiffness
    has = ei > 0
    compliance = jnp.where(has, 0.5 * sec.length / jnp.where(has, ei, 1.0), jnp.inf)
    before, after = _joint_halves(model, compliance)
    return 1.0 / (before + after)


def joint_length(model: Model) -> Float[Array, " joints"]:
    """Length (m) over which a joint's curvature is spread: half of each adjacent segment."""
    before, after = _joint_halves(model, 0.5 * model.section.length)
    return before + after


def joint_arc_length(model: Model) -> Float[Array, " joints"]:
    """Unstretched arc length of each joint (m)."""
    s = model.arc_length
    parts = []
    if model.boundary.bottom_clamped:
        parts.append(s[:1])
    parts.append(s[1:-1])
    if model.boundary.top_clamped:
        parts.append(s[-1:])
    return jnp.concatenate(parts)


def wall_tension(model: Model, r, v) -> Float[Array, " segments"]:
    """Axial force in the wall T_w = EA eps + C d(eps)/dt (N); zero when a tension-only
    segment is slack."""
    sec = model.section
    eps = axial_strain(model, r)
    tension = sec.axial_stiffness * eps + sec.axial_damping * axial_strain_rate(model, r, v)
    if sec.tension_only:
        tension = jnp.where(eps > 0, jnp.maximum(tension, 0.0), 0.0)
    return tension


def segment_strain_energy(model: Model, d: Float[Array, "segments 3"]) -> Float[Array, ""]:
    """U = axial + bending strain energy (J) of the segment vectors d."""
    sec = model.section
    eps = safe_norm(d) / sec.length - 1.0
    if sec.tension_only:
        eps = jnp.maximum(eps, 0.0)
    axial = 0.5 * jnp.sum(sec.axial_stiffness * sec.length * eps**2)
    kb = _curvature(model, d)
    bend = 0.5 * jnp.sum(joint_stiffness(model) * jnp.sum(kb * kb, axis=-1))
    return axial + bend


def strain_energy(model: Model, r: Float[Array, "nodes 3"]) -> Float[Array, ""]:
    """U = axial + bending strain energy (J)."""
    return segment_strain_energy(model, r[1:] - r[:-1])


def segment_dissipation(model: Model, d, rate) -> Float[Array, ""]:
    """Rayleigh dissipation function R (W) of segment vectors d moving at ``rate``."""
    sec = model.section
    length, t = _unit(d)
    eps_rate = jnp.sum(t * rate, axis=-1) / sec.length
    if sec.tension_only:
        eps_rate = jnp.where(length > sec.length, eps_rate, 0.0)
    axial = 0.5 * jnp.sum(sec.axial_damping * sec.length * eps_rate**2)
    kb_rate = jax.jvp(lambda dd: _curvature(model, dd), (d,), (rate,))[1]
    bend = 0.5 * jnp.sum(sec.bending_damping * jnp.sum(kb_rate * kb_rate, axis=-1))
    return axial + bend


def dissipation(model: Model, r, v) -> Float[Array, ""]:
    """Rayleigh dissipation function R (W), quadratic in v."""
    return segment_dissipation(model, r[1:] - r[:-1], v[1:] - v[:-1])


def elastic_pairs(model: Model, d) -> Float[Array, "segments 3"]:
    """P_j = dU/dd_j (N): the elastic forces as opposite pairs (:func:`pair_forces`)."""
    return jax.grad(segment_strain_energy, argnums=1)(model, d)


def damping_pairs(model: Model, d, rate) -> Float[Array, "segments 3"]:
    """P_j = dR/d(rate_j) (N): the damping forces as opposite pairs."""
    return jax.grad(segment_dissipation, argnums=2)(model, d, rate)


def elastic_forces(model: Model, r) -> Float[Array, "nodes 3"]:
    """-dU/dr (N) per node."""
    return pair_forces(elastic_pairs(model, r[1:] - r[:-1]))


def damping_forces(model: Model, r, v) -> Float[Array, "nodes 3"]:
    """-dR/dv (N) per node."""
    return pair_forces(damping_pairs(model, r[1:] - r[:-1], v[1:] - v[:-1]))


def internal_pressure(model: Model) -> Float[Array, " segments"]:
    """Internal pressure at segment midpoints (Pa), linear in arc length bottom to top."""
    s = model.arc_length
    mid = 0.5 * (s[1:] + s[:-1])
    frac = mid / s[-1]
    fl = model.fluid
    return fl.pressure_bottom + (fl.pressure_top - fl.pressure_bottom) * frac


def external_pressure(model: Model, r) -> Float[Array, " segments"]:
    """Hydrostatic pressure at segment midpoints (Pa): rho_w g max(-z, 0)."""
    return _external_pressure(model, 0.5 * (r[1:, 2] + r[:-1, 2]))


def _external_pressure(model: Model, zmid):
    env = model.environment
    return env.water_density * env.gravity * jnp.maximum(-zmid, 0.0)


def pressure_tension(model: Model, r) -> Float[Array, " segments"]:
    """T_e - T_w = -p_i A_i + p_o A_o (N)."""
    return _pressure_tension(model, 0.5 * (r[1:, 2] + r[:-1, 2]))


def _pressure_tension(model: Model, zmid):
    sec = model.section
    return (-internal_pressure(model) * sec.inner_area
            + _external_pressure(model, zmid) * sec.outer_area)


def axial_pair_forces(axial_force, t) -> Float[Array, "nodes 3"]:
    """Node forces of an axial force per segment (positive = tension pulls the ends in)."""
    return pair_forces(axial_force[:, None] * t)


def pressure_pairs(model: Model, seg: Segments) -> Float[Array, "segments 3"]:
    """The pressure part of the effective tension as opposite pairs (N)."""
    return _pressure_tension(model, seg.midpoint[:, 2])[:, None] * seg.tangent


def pressure_forces(model: Model, r) -> Float[Array, "nodes 3"]:
    """Node forces of the pressure part of the effective tension."""
    _, _, t = segment_geometry(r)
    return axial_pair_forces(pressure_tension(model, r), t)
