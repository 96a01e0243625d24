"""Seabed contact: a plane with a linear or non-linear (soil) normal law and friction.

See docs/seabed.md for the equations and their sources. In short, per node i in contact
(contact length l_i = half the adjacent segments, n the plane's upward unit normal):

- penetration delta = (p_0 - r) . n, p_0 = (0, 0, -water_depth) on the plane, and its
  rate delta' = -v . n;
- normal force (l_i q - l_i c (v . n)) n for delta > 0, q = k delta (linear seabed) or the
  soil resistance per unit length (:func:`soil_resistance`);
- friction in the plane, regularised Coulomb with an axial and a lateral coefficient:
  -l_i q+ (mu_l v_t + (mu_a - mu_l)(v_t . e_a) e_a) / sqrt(|v_t|^2 + v_eps^2), v_t the
  velocity in the plane and e_a the riser's tangent projected on it.

The soil (Randolph and Quiggin 2009, hyperbolic model) has the backbone
P_b(z) = P_u(z) zeta / (1 + zeta), zeta = K_max z / D, P_u = N_c(z / D) s_u(z) D; under
cyclic motion its resistance q is a state per node, carried with the maximum
penetration z_m, the largest uplift u_m and the uplift s past the suction peak in
``State.soil`` (nodes, 4) and integrated with the motion (:func:`soil_rates`): suction
decays over lambda_suc D beyond its peak, and re-penetration follows the backbone shifted
by lambda_rep u_m; statics and any evaluation without a soil state use the backbone.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._model import Model, Seabed, Soil
from vivjax._physics.stencils import to_nodes

# width (fraction of D) below z_m over which the backbone's slope term ramps out
VIRGIN_RAMP = 1e-4
# width (fraction of f_suc P_b') over which the suction decay's gate opens past the peak
SUCTION_GATE = 0.01
# width (fraction of D) over which the decay distance's latch and its end ramp
DECAY_RAMP = 1e-4


def plane_normal(seabed: Seabed) -> Float[Array, " 3"]:
    """Upward unit normal of the seabed plane (+z for a flat seabed)."""
    if seabed.normal is None:
        return jnp.array([0.0, 0.0, 1.0])
    return seabed.normal


def slope_normal(slope, direction) -> Float[Array, " 3"]:
    """Upward unit normal of a plane rising at angle ``slope`` (rad) towards the horizontal
    direction ``direction`` (rad from +x towards +y): z_seabed(x, y) = -d + tan(slope)
    (x cos(direction) + y sin(direction))."""
    s, c = jnp.sin(slope), jnp.cos(slope)
    return jnp.stack([-s * jnp.cos(direction), -s * jnp.sin(direction), c])


def seabed_height(model: Model, x, y) -> Array:
    """z of the seabed plane below (x, y) (m)."""
    env = model.environment
    n = plane_normal(env.seabed)
    return -env.water_depth - (n[0] * x + n[1] * y) / n[2]


def penetration(model: Model, r) -> Float[Array, " nodes"]:
    """Depth of each node below the seabed plane, normal to it (m; negative above)."""
    env = model.environment
    n = plane_normal(env.seabed)
    if env.seabed.normal is None:
        return -env.water_depth - r[:, 2]
    return -env.water_depth * n[2] - r @ n


def contact_diameter(model: Model) -> Float[Array, " nodes"]:
    """Outer diameter at each node: the length-weighted mean of the adjacent segments."""
    sec = model.section
    return to_nodes(sec.outer_diameter * sec.length) / to_nodes(sec.length)


def _safe(z, d):
    """z / D where z > 0, and 1 elsewhere (keeps the power law's derivatives finite)."""
    return jnp.where(z > 0, z / d, 1.0)


def ultimate_resistance(soil: Soil, z, d) -> Array:
    """P_u(z) = N_c(z / D) s_u(z) D with N_c = a (z / D)^b, s_u = s_u0 + rho z (N/m);
    zero for z <= 0."""
    x = _safe(z, d)
    pu = soil.bearing_a * x**soil.bearing_b * (soil.shear_strength + soil.strength_gradient * z) * d
    return jnp.where(z > 0, pu, 0.0)


def backbone(soil: Soil, z, d) -> Array:
    """Monotonic penetration resistance P_b(z) = P_u(z) zeta / (1 + zeta),
    zeta = K_max z / D (N/m): hyperbolic from zero with the secant stiffness
    P_b / z -> K_max P_u / D, tending to P_u at depth; zero for z <= 0."""
    zeta = soil.max_stiffness * jnp.where(z > 0, z, 0.0) / d
    return ultimate_resistance(soil, z, d) * zeta / (1.0 + zeta)


def backbone_slope(soil: Soil, z, d) -> Array:
    """dP_b/dz (N/m/m), exact (forward mode)."""
    return jax.jvp(lambda zz: backbone(soil, zz, d), (z,), (jnp.ones_like(z),))[1]


def soil_stiffness_bound(soil: Soil, d) -> Array:
    """Tangent stiffness per unit length (N/m/m) the soil reaches at most down to a
    penetration of one diameter: K_max (1 + f_suc) P_u(D) / D, the initial stiffness of an
    uplift from z = D (:func:`soil_rates`). The step bounds use it as the seabed's
    stiffness."""
    return soil.max_stiffness * (1.0 + soil.suction_ratio) * ultimate_resistance(soil, d, d) / d


def soil_bounds(soil: Soil, z, z_max, d, uplift=0.0) -> tuple[Array, Array, Array]:
    """(U, L, Delta): the upper bound U = P_b(max(z, z_m) - lambda_rep u_m) (the backbone
    shifted by the re-penetration offset, ``uplift`` = u_m the largest uplift below z_m),
    the suction bound L = -f_suc P_b(z) and the band Delta = U - L (kept above a tiny
    floor)."""
    shift = soil.repenetration_offset * uplift
    upper = backbone(soil, jnp.maximum(z, z_max) - shift, d)
    lower = -soil.suction_ratio * backbone(soil, z, d)
    floor = 1e-12 * soil.bearing_a * (soil.shear_strength + soil.strength_gradient * d) * d
    return upper, lower, jnp.maximum(upper - lower, floor)


def suction_factor(soil: Soil, decay, d) -> Array:
    """a = clip(1 - s / (lambda_suc D), 0, 1): the share of the mobilised suction that
    acts after an uplift of s beyond the suction peak."""
    return jnp.clip(1.0 - decay / (soil.suction_decay * d), 0.0, 1.0)


def soil_rates(soil: Soil, z, z_rate, state, d) -> Array:
    """d(state)/dt of the soil state (nodes, 4) = (q, z_m, u_m, s) for penetration z and
    its rate z' (docs/seabed.md): q the mobilised resistance per unit length (N/m), z_m the
    largest penetration (m), u_m the largest uplift below z_m (m) and s the uplift beyond
    the suction peak (m):

        q'  = z'+ [K_max/D w_U |w_U| / Delta + R U_z] + z'- r,
        r   = -K_max/D w_L |w_L| / Delta + f_suc P_b'(z) clip(1 - w_L / Delta, 0, 1),
        z_m' = z'+ [z >= z_m],   u_m' = z'- [z_m - z >= u_m],
        s'  = z'- G clip((lambda_suc D + e D - s) / (e D), 0, 1)
              - z'+ clip(s / (e D), 0, 1),

    U, L, Delta of :func:`soil_bounds`, w_U = U - q, w_L = q - L (clipped to the band),
    U_z = P_b'(max(z, z_m) - lambda_rep u_m) and R a ramp from 1 at z >= z_m to 0 at
    z = z_m - 1e-4 D (the virgin curve), r = dq/d(uplift); the decay's gate
    G = max(clip(r / (0.01 f_suc P_b'(z)), 0, 1) clip(-q / (0.01 f_suc P_b(z)), 0, 1),
    clip(s / (e D) - 1, 0, 1)) opens past the peak of the suction (r > 0, q < 0) and
    stays open while s > 2 e D, e = 1e-4; z'+ = max(z', 0), z'- = max(-z', 0). Out of
    contact (z <= 0) the state is frozen."""
    q, z_max, u_max, decay = state[:, 0], state[:, 1], state[:, 2], state[:, 3]
    upper, lower, band = soil_bounds(soil, z, z_max, d, u_max)
    slope = backbone_slope(soil, z, d)
    slope_up = backbone_slope(soil, z - soil.repenetration_offset * u_max, d)
    virgin = z >= z_max
    # the backbone's slope acts on the virgin curve, ramped in over 1e-4 D below z_m so
    # that a z_m a step ahead of z (time discretisation) does not drop it
    on_backbone = jnp.clip((z - z_max) / (VIRGIN_RAMP * d) + 1.0, 0.0, 1.0)
    k = soil.max_stiffness / d
    # distances to the bounds, kept within the band (the rates stay bounded where the
    # band is thin: at first contact)
    w_u = jnp.clip(upper - q, -band, band)
    w_l = jnp.clip(q - lower, -band, band)
    down = jnp.maximum(z_rate, 0.0)
    up = jnp.maximum(-z_rate, 0.0)
    cap_slope = soil.suction_ratio * slope
    # dq per unit uplift: the hyperbola towards the suction cap and the cap's own motion
    lift = -k * w_l * jnp.abs(w_l) / band + cap_slope * jnp.clip(1 - w_l / band, 0.0, 1.0)
    q_rate = down * (k * w_u * jnp.abs(w_u) / band + on_backbone * slope_up) + up * lift
    # suction decay: its gate opens past the suction peak (q < 0 and its magnitude
    # falling with uplift) and stays open once s > 2 e D; s stops at lambda_suc D (+ e D)
    tiny = 1e-12 * soil.bearing_a * (soil.shear_strength + soil.strength_gradient * d)
    width = DECAY_RAMP * d
    past_peak = jnp.clip(lift / (SUCTION_GATE * cap_slope + tiny), 0.0, 1.0)
    in_suction = jnp.clip(
        -q / (SUCTION_GATE * soil.suction_ratio * backbone(soil, z, d) + tiny * d), 0.0, 1.0
    )
    # the latch opens from s = e D to 2 e D: below, a remnant of s (its recovery's tail)
    # does not seed an exponential growth
    gate = jnp.maximum(past_peak * in_suction, jnp.clip(decay / width - 1.0, 0.0, 1.0))
    room = jnp.clip((soil.suction_decay * d + width - decay) / width, 0.0, 1.0)
    decay_rate = up * gate * room - down * jnp.clip(decay / width, 0.0, 1.0)
    u_rate = jnp.where(z_max - z >= u_max, up, 0.0)
    touching = z > 0
    return jnp.stack(
        [
            jnp.where(touching, q_rate, 0.0),
            jnp.where(touching & virgin, down, 0.0),
            jnp.where(touching, u_rate, 0.0),
            jnp.where(touching, decay_rate, 0.0),
        ],
        axis=-1,
    )


def soil_resistance(model: Model, z, state=None) -> Array:
    """Soil resistance per unit length (N/m): from the state, max(q, 0) + a min(q, 0)
    (the mobilised suction times the share :func:`suction_factor` left after its decay),
    or without a state the backbone P_b(z); zero out of contact."""
    soil = model.environment.seabed.soil
    assert soil is not None, "soil_resistance needs a soil seabed"
    d = contact_diameter(model)
    if state is None:
        return backbone(soil, z, d)
    return jnp.where(z > 0, acting_resistance(soil, state, d), 0.0)


def acting_resistance(soil: Soil, state, d) -> Array:
    """max(q, 0) + a min(q, 0) of the soil state (nodes, 4) (N/m)."""
    q = state[:, 0]
    return jnp.maximum(q, 0.0) + suction_factor(soil, state[:, 3], d) * jnp.minimum(q, 0.0)


def initial_soil_state(model: Model, r) -> Array | None:
    """Soil state (nodes, 4) of a riser pressed monotonically to ``r`` (statics): q on the
    backbone, z_m the penetration, no uplift and no suction decay; None without a soil
    model."""
    soil = model.environment.seabed.soil
    if soil is None:
        return None
    z = jnp.maximum(penetration(model, r), 0.0)
    zero = jnp.zeros_like(z)
    return jnp.stack([backbone(soil, z, contact_diameter(model)), z, zero, zero], axis=-1)


def soil_state_rate(model: Model, r, v, state) -> Array | None:
    """d(State.soil)/dt at positions r and velocities v (None without a soil model)."""
    soil = model.environment.seabed.soil
    if soil is None or state is None:
        return None
    n = plane_normal(model.environment.seabed)
    z = penetration(model, r)
    return soil_rates(soil, z, -(v @ n), state, contact_diameter(model))


def _axial_direction(r, n):
    """Unit tangent of the riser at each node (central differences, one-sided at the
    ends) projected on the seabed plane; near zero where the riser is normal to it."""
    t = jnp.concatenate([r[1:2] - r[0:1], r[2:] - r[:-2], r[-1:] - r[-2:-1]], axis=0)
    t = t - (t @ n)[:, None] * n
    scale = jnp.sqrt(jnp.sum(t * t, axis=-1) + 1e-30)
    return t / scale[:, None]


def seabed_forces(model: Model, r, v, soil_state=None) -> Float[Array, "nodes 3"]:
    """Normal reaction and friction of the seabed on each node (N), see the module doc.

    ``soil_state`` (nodes, 4) is ``State.soil`` for a soil seabed; without it the soil
    resistance is the backbone (statics). A flat, isotropic, linear seabed computes exactly
    the spring-damper and friction of the original flat seabed."""
    env = model.environment
    sb = env.seabed
    contact = to_nodes(model.section.length)
    delta = penetration(model, r)
    touching = delta > 0
    if sb.soil is None:
        normal = contact * sb.stiffness * jnp.maximum(delta, 0.0)
    else:
        normal = contact * soil_resistance(model, delta, soil_state)
    if sb.normal is None:
        v_n = v[:, 2]
    else:
        n = sb.normal
        v_n = v @ n
    fn = normal - jnp.where(touching, contact * sb.damping * v_n, 0.0)
    grip = jnp.maximum(normal, 0.0) if sb.soil is not None else normal
    if sb.normal is None and sb.friction_axial is None:
        vh = v[:, :2]
        reg = jnp.sqrt(jnp.sum(vh * vh, axis=-1) + sb.friction_velocity**2)
        fh = -(sb.friction * grip / reg)[:, None] * vh
        return jnp.concatenate([fh, fn[:, None]], axis=-1)
    n = plane_normal(sb)
    vt = v - v_n[:, None] * n
    reg = jnp.sqrt(jnp.sum(vt * vt, axis=-1) + sb.friction_velocity**2)
    slip = sb.friction * vt
    if sb.friction_axial is not None:
        e_a = _axial_direction(r, n)
        slip = (
            slip + ((sb.friction_axial - sb.friction) * jnp.sum(vt * e_a, axis=-1))[:, None] * e_a
        )
    return fn[:, None] * n - (grip / reg)[:, None] * slip
