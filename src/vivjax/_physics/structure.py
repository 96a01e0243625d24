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

Forces are F = -dU/dr - dR/dv, written out in closed form in :func:`structural_forces`
(checked against jax.grad of U and R, where d kappa_b/dt is a jax.jvp along v).

Tensions (docs/references.md#effective-tension): wall tension T_w = EA eps + C d(eps)/dt
(the axial force in the wall); effective tension T_e = T_w - p_i A_i + p_o A_o. The
pressure terms enter the dynamics as an axial force per segment (see
:func:`pressure_forces`), not through U, because p_o moves with the segment.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._physics.stencils import differences, midpoints, node_differences


def cross(a: Float[Array, "... 3"], b: Float[Array, "... 3"]) -> Float[Array, "... 3"]:
    """a x b over the last axis, with the components stacked on that axis.

    ``jnp.cross`` (jax 0.10) stacks them on a new first axis and then moves that axis last.
    In reverse mode the move becomes a layout transpose in every step. With this form, the
    batched reverse pass takes 0.91-0.94 x its time with ``jnp.cross``, and the whole table
    gradient of docs/benchmarks.md 0.96-0.98 x (paired rounds). The hydrodynamic lift
    direction keeps ``jnp.cross``: there this form makes the forward step 1.6 x slower.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return jnp.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def safe_norm(x: Float[Array, "... 3"], axis: int = -1) -> Float[Array, ...]:
    """Euclidean norm with a zero (not NaN) gradient at the zero vector (double where)."""
    sq = jnp.sum(x * x, axis=axis)
    ok = sq > 0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, sq, 1.0)), 0.0)


def segment_geometry(r: Float[Array, "nodes 3"]) -> tuple[Array, Array, Array]:
    """Segment vectors d (S, 3), stretched lengths (S,) and unit tangents t (S, 3)."""
    d = differences(r)
    length = safe_norm(d)
    t = d / jnp.where(length > 0, length, 1.0)[:, None]
    return d, length, t


def axial_strain(model: Model, r: Float[Array, "nodes 3"]) -> Float[Array, " segments"]:
    """Engineering strain of each segment."""
    _, length, _ = segment_geometry(r)
    return length / model.section.length - 1.0


def axial_strain_rate(model: Model, r, v) -> Float[Array, " segments"]:
    """d(eps)/dt = t . (v_{j+1} - v_j) / l0_j."""
    _, _, t = segment_geometry(r)
    return jnp.sum(t * differences(v), axis=-1) / model.section.length


def joint_tangents(model: Model, r: Float[Array, "nodes 3"]) -> tuple[Array, Array]:
    """Incoming and outgoing unit tangents (J, 3) of each joint, in arc-length order.

    A clamped bottom end is a joint between its clamp direction and segment 0; a clamped
    top end is a joint between segment N - 1 and minus its clamp direction (the direction
    leaves the end into the riser, so the riser arrives along its opposite).
    """
    return _joints_of(model, segment_geometry(r)[2])


def _joints_of(model: Model, t: Float[Array, "segments 3"]):
    """:func:`joint_tangents` from the segment tangents."""
    a, b = t[:-1], t[1:]
    bnd = model.boundary
    if bnd.bottom_clamped:
        a = jnp.concatenate([bnd.bottom_clamp_direction[None], a])
        b = jnp.concatenate([t[:1], b])
    if bnd.top_clamped:
        a = jnp.concatenate([a, t[-1:]])
        b = jnp.concatenate([b, -bnd.top_clamp_direction[None]])
    return a, b


def curvature_binormal(model: Model, r: Float[Array, "nodes 3"]) -> Float[Array, "joints 3"]:
    """kappa_b = 2 (a x b) / (1 + a . b) per joint (dimensionless).

    Joints without bending stiffness (cables) may fold back (a . b = -1); their kappa_b is
    set to zero there instead of dividing by zero.
    """
    a, b = joint_tangents(model, r)
    denom = 1.0 + jnp.sum(a * b, axis=-1)
    ok = (denom > 0) | (joint_stiffness(model) > 0)
    kb = 2.0 * cross(a, b) / jnp.where(ok, denom, 1.0)[:, None]
    return jnp.where(ok[:, None], kb, 0.0)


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


def strain_energy(model: Model, r: Float[Array, "nodes 3"]) -> Float[Array, ""]:
    """U = axial + bending strain energy (J)."""
    sec = model.section
    eps = axial_strain(model, r)
    if sec.tension_only:
        eps = jnp.maximum(eps, 0.0)
    axial = 0.5 * jnp.sum(sec.axial_stiffness * sec.length * eps**2)
    kb = curvature_binormal(model, r)
    bend = 0.5 * jnp.sum(joint_stiffness(model) * jnp.sum(kb * kb, axis=-1))
    return axial + bend


def dissipation(model: Model, r, v) -> Float[Array, ""]:
    """Rayleigh dissipation function R (W), quadratic in v."""
    sec = model.section
    eps_rate = axial_strain_rate(model, r, v)
    if sec.tension_only:
        eps_rate = jnp.where(axial_strain(model, r) > 0, eps_rate, 0.0)
    axial = 0.5 * jnp.sum(sec.axial_damping * sec.length * eps_rate**2)
    kb_rate = jax.jvp(lambda rr: curvature_binormal(model, rr), (r,), (v,))[1]
    bend = 0.5 * jnp.sum(sec.bending_damping * jnp.sum(kb_rate * kb_rate, axis=-1))
    return axial + bend


def _joint_cotangent(model: Model, g_a, g_b) -> Float[Array, "segments 3"]:
    """Transpose of :func:`joint_tangents` (the clamp directions are constants): the
    cotangent of the segment tangents from those of the joints' a and b."""
    bnd = model.boundary
    if bnd.bottom_clamped:
        g_a, g_b0, g_b = g_a[1:], g_b[:1], g_b[1:]
    if bnd.top_clamped:
        g_a, g_a_end, g_b = g_a[:-1], g_a[-1:], g_b[:-1]
    zero = jnp.zeros((1,) + g_a.shape[1:], dtype=g_a.dtype)  # (a single segment: no joint)
    g_t = jnp.concatenate([g_a, zero]) + jnp.concatenate([zero, g_b])
    if bnd.bottom_clamped:
        g_t = g_t.at[:1].add(g_b0)
    if bnd.top_clamped:
        g_t = g_t.at[-1:].add(g_a_end)
    return g_t


def _tangent_tangent(t, length, d_dot):
    """dt/dtime = (I - t t^T) d_dot / |d| (the time derivative of the unit tangent)."""
    return (d_dot - jnp.sum(t * d_dot, axis=-1, keepdims=True) * t) / length[:, None]


def structural_forces(model: Model, r, v=None) -> Float[Array, "nodes 3"]:
    """-dU/dr - dR/dv (N) per node in closed form; without ``v``, -dU/dr only:
    :func:`vivjax._physics.stencils.node_differences` of :func:`structural_pulls`."""
    return node_differences(structural_pulls(model, r, v))


def structural_pulls(model: Model, r, v=None) -> Float[Array, "segments 3"]:
    """The pull p_j of each segment on its ends (N): node j gets +p_j, node j + 1 gets
    -p_j, and their sum is -dU/dr - dR/dv (without ``v``, -dU/dr only).

    The same forces as ``-jax.grad`` of :func:`strain_energy` and :func:`dissipation`
    (tests/test_structure.py checks them against it), written out so that the right-hand
    side holds no nested derivative and its own derivative stays first order:

    - axial: segment j pulls its ends with T_j t_j, T_j = EA eps_j + C d(eps_j)/dt
      (energy-consistent tension-only: EA max(eps, 0) + C d(eps)/dt [eps > 0]);
    - bending: with chi = 1 + a . b, kappa_b = 2 (a x b) / chi and the joint moment
      m = k kappa_b + c d(kappa_b)/dt, the generalised force on the tangents is
      dU/da = (2 / chi) b x m - (m . kappa_b / chi) b and dU/db = (2 / chi) m x a -
      (m . kappa_b / chi) a, taken to the segment vectors by (I - t t^T) / |d|;
      d(kappa_b)/dt is the same formula's directional derivative along
      dt/dtime = (I - t t^T)(v_{j+1} - v_j) / |d|.
    """
    sec = model.section
    _, length, t = segment_geometry(r)
    safe_length = jnp.where(length > 0, length, 1.0)
    eps = length / sec.length - 1.0
    d_dot = None if v is None else differences(v)
    stretch = jnp.maximum(eps, 0.0) if sec.tension_only else eps
    tension = sec.axial_stiffness * stretch
    if d_dot is not None:
        eps_rate = jnp.sum(t * d_dot, axis=-1) / sec.length
        if sec.tension_only:
            eps_rate = jnp.where(eps > 0, eps_rate, 0.0)
        tension = tension + sec.axial_damping * eps_rate
    # bending at the joints
    a, b = _joints_of(model, t)
    chi = 1.0 + jnp.sum(a * b, axis=-1)
    ok = (chi > 0) | (joint_stiffness(model) > 0)
    inv_chi = jnp.where(ok, 1.0 / jnp.where(ok, chi, 1.0), 0.0)[:, None]
    kb = 2.0 * cross(a, b) * inv_chi
    moment = joint_stiffness(model)[:, None] * kb
    if d_dot is not None:
        a_dot, b_dot = _joints_of(model, _tangent_tangent(t, safe_length, d_dot))
        bnd = model.boundary  # the clamp directions do not move
        if bnd.bottom_clamped:
            a_dot = a_dot.at[0].set(0.0)
        if bnd.top_clamped:
            b_dot = b_dot.at[-1].set(0.0)
        chi_dot = jnp.sum(a_dot * b + a * b_dot, axis=-1, keepdims=True)
        kb_rate = (2.0 * (cross(a_dot, b) + cross(a, b_dot)) - kb * chi_dot) * inv_chi
        moment = moment + sec.bending_damping[:, None] * kb_rate
    mk = jnp.sum(moment * kb, axis=-1, keepdims=True)
    g_a = (2.0 * cross(b, moment) - mk * b) * inv_chi
    g_b = (2.0 * cross(moment, a) - mk * a) * inv_chi
    g_t = _joint_cotangent(model, g_a, g_b)
    g_d = (g_t - jnp.sum(t * g_t, axis=-1, keepdims=True) * t) / safe_length[:, None]
    return tension[:, None] * t + g_d


def elastic_forces(model: Model, r) -> Float[Array, "nodes 3"]:
    """-dU/dr (N) per node (:func:`structural_forces` without velocities)."""
    return structural_forces(model, r)


def damping_forces(model: Model, r, v) -> Float[Array, "nodes 3"]:
    """-dR/dv (N) per node, by ``jax.grad`` of :func:`dissipation` (a reference; the
    dynamics take it from :func:`structural_forces`)."""
    return -jax.grad(dissipation, argnums=2)(model, r, v)


def internal_pressure(model: Model) -> Float[Array, " segments"]:
    """Internal pressure at segment midpoints (Pa), linear in arc length bottom to top."""
    s = model.arc_length
    mid = 0.5 * (s[1:] + s[:-1])
    frac = mid / s[-1]
    fl = model.fluid
    return fl.pressure_bottom + (fl.pressure_top - fl.pressure_bottom) * frac


def external_pressure(model: Model, r) -> Float[Array, " segments"]:
    """Hydrostatic pressure at segment midpoints (Pa): rho_w g max(-z, 0)."""
    env = model.environment
    zmid = midpoints(r[:, 2])
    return env.water_density * env.gravity * jnp.maximum(-zmid, 0.0)


def pressure_tension(model: Model, r) -> Float[Array, " segments"]:
    """T_e - T_w = -p_i A_i + p_o A_o (N)."""
    sec = model.section
    return -internal_pressure(model) * sec.inner_area + external_pressure(model, r) * sec.outer_area


def axial_pair_forces(axial_force, t) -> Float[Array, "nodes 3"]:
    """Node forces of an axial force per segment (positive = tension pulls the ends in)."""
    return node_differences(axial_force[:, None] * t)


def pressure_pulls(model: Model, r) -> Float[Array, "segments 3"]:
    """Segment pulls (as :func:`structural_pulls`) of the pressure part of the effective
    tension: (T_e - T_w) t_j (N)."""
    _, _, t = segment_geometry(r)
    return pressure_tension(model, r)[:, None] * t


def pressure_forces(model: Model, r) -> Float[Array, "nodes 3"]:
    """Node forces of the pressure part of the effective tension."""
    return node_differences(pressure_pulls(model, r))
