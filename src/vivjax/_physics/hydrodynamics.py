"""Hydrodynamic loads per segment from the relative motion of fluid and structure.

At each segment midpoint, with unit tangent t, fluid velocity u_f (current + waves),
fluid acceleration a_f, structure velocity v (mean of the two nodes) and relative velocity
u = u_f - v split into u_t = (t . u) t and u_n = u - u_t (Morison, O'Brien, Johnson and
Schaaf 1950; normal-flow independence principle):

    drag normal      F_dn = 0.5 rho CD  D  l |u_n| u_n
    drag tangential  F_dt = 0.5 rho CDt pi D l |u_t| u_t     (wetted perimeter, as MoorDyn)
    Froude-Krylov    F_fk = rho A_o l0 (1 + CM) (a_f)_n
    added mass       M_a  = rho CM A_o l0 (I - t t^T)        (on the left-hand side)

l is the stretched length (projected area), l0 the unstretched length (volume). Every term
is multiplied by the submerged fraction f of the segment, and the Reynolds number is
Re = |u_n| D / nu. Tables may also depend on k/D, the turbulence intensity and the
inclination atan2(|u_t|, |u_n|) (the angle of the segment axis from normal to the relative
flow, 0 deg in normal flow, 90 along the axis).
Each segment's loads and added mass go half to each end node.

Submerged fraction: f = clip(1/2 - z_mid / h, 0, 1) with h = sqrt(dz^2 + D^2), the vertical
extent of the segment including its diameter, so a vertical segment is wet below the mean
surface in proportion and a horizontal one at the surface is half wet; f is continuous in
the node positions.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._physics.lift import SegmentFlow
from vivjax._physics.stencils import differences, midpoints
from vivjax._physics.structure import safe_norm, segment_geometry


def submerged_fraction(model: Model, r) -> Float[Array, " segments"]:
    """Wet fraction of each segment (see the module docstring)."""
    dz = differences(r[:, 2])
    zmid = midpoints(r[:, 2])
    h = jnp.sqrt(dz**2 + model.section.outer_diameter**2)
    return jnp.clip(0.5 - zmid / h, 0.0, 1.0)


def fluid_kinematics(model: Model, t, points) -> tuple[Array, Array]:
    """Fluid velocity and local acceleration (current + waves) at points (P, 3)."""
    env = model.environment
    u = env.current.velocity(t, points) + env.waves.velocity(t, points)
    a = env.current.acceleration(t, points) + env.waves.acceleration(t, points)
    return u, a


def normal_part(t, x) -> Array:
    """(I - t t^T) x per segment."""
    return x - jnp.sum(t * x, axis=-1, keepdims=True) * t


def flow_inclination(normal_speed, tangential_speed) -> Array:
    """Inclination of the segment axis from normal to the relative flow (deg),
    atan2(|u_t|, |u_n|) of the speeds |u_n| and |u_t|: 0 in normal flow, 90 along the axis;
    0 where there is no flow (no NaN gradient there). A cylinder inclined by theta from
    normal to a uniform flow reads theta (King 1977; Ramberg 1983: the yaw angle)."""
    moving = normal_speed + tangential_speed > 0
    angle = jnp.arctan2(
        jnp.where(moving, tangential_speed, 0.0), jnp.where(moving, normal_speed, 1.0)
    )
    return jnp.degrees(angle)


def segment_flow(model: Model, t, r, v, lift_state=None) -> tuple[SegmentFlow, dict[str, Array]]:
    """Relative flow at the segment midpoints and the interpolated coefficients.

    A lift model that estimates the response (``supplies_response``, the ``response``
    model) passes its A/D and f D / U, from ``lift_state``, to the tables' amplitude_ratio
    and frequency_ratio axes; without ``lift_state``, or with any other lift model (statics
    switches the lift off), they take their at-rest values (A/D = 0, f D / U = St). The
    Strouhal number is evaluated first, without them.

    Returns ``(flow, extras)`` with ``flow`` a :class:`SegmentFlow` and ``extras`` a dict
    of what the Morison terms need (fluid acceleration, tangential velocity, Re, CD, CDt,
    CM, submerged fraction).
    """
    env = model.environment
    sec = model.section
    hyd = model.hydrodynamics
    _, length, tan = segment_geometry(r)
    mid, vmid = midpoints(r), midpoints(v)
    uf, af = fluid_kinematics(model, t, mid)
    u = uf - vmid
    un = normal_part(tan, u)
    ut = u - un
    speed = safe_norm(un)
    nz = speed > 0
    inv = jnp.where(nz, 1.0 / jnp.where(nz, speed, 1.0), 0.0)
    drag_dir = un * inv[:, None]
    lift_dir = jnp.cross(tan, drag_dir)  # not structure.cross: see its docstring
    reynolds = speed * sec.outer_diameter / env.kinematic_viscosity
    wet = submerged_fraction(model, r)
    inclination = flow_inclination(speed, safe_norm(ut))

    def coef(c, **response) -> Array:
        return c(
            reynolds,
            roughness=hyd.roughness,
            turbulence_intensity=hyd.turbulence_intensity,
            inclination_deg=inclination,
            **response,
        )

    strouhal = coef(hyd.strouhal)
    # without a response estimate (another lift model, or the lift switched off for
    # statics) a table on A/D and f_hat is read at rest: A/D = 0, f_hat = St
    response = dict(amplitude_ratio=jnp.zeros_like(speed), frequency_ratio=strouhal)
    if getattr(model.lift_model, "supplies_response", False):
        incoming = safe_norm(normal_part(tan, uf))  # the fluid's, as the estimator's U
        response = model.lift_model.response_axes(
            lift_state, sec.outer_diameter, incoming, strouhal
        )

    flow = SegmentFlow(
        tangent=tan,
        normal_velocity=un,
        normal_speed=speed,
        lift_direction=lift_dir,
        drag_direction=drag_dir,
        diameter=sec.outer_diameter,
        wetted_length=length * wet,
        water_density=env.water_density,
        lift=coef(hyd.lift),
        fluctuating_drag=coef(hyd.fluctuating_drag),
        strouhal=strouhal,
        structure_velocity=vmid,
    )
    extras = dict(
        fluid_acceleration=af,
        tangential_velocity=ut,
        reynolds=reynolds,
        drag_normal=hyd.drag_factor * coef(hyd.drag_normal, **response),
        drag_tangential=coef(hyd.drag_tangential),
        added_mass_normal=coef(hyd.added_mass_normal, **response),
        wet=wet,
    )
    return flow, extras


def morison_forces(model: Model, flow: SegmentFlow, extras) -> Float[Array, "segments 3"]:
    """Drag (normal and tangential) and Froude-Krylov force per segment (N)."""
    rho = model.environment.water_density
    sec = model.section
    d = sec.outer_diameter
    drag_n = (0.5 * rho * extras["drag_normal"] * d * flow.wetted_length * flow.normal_speed)[
        :, None
    ] * flow.normal_velocity
    ut = extras["tangential_velocity"]
    ut_mag = safe_norm(ut)
    drag_t = (0.5 * rho * extras["drag_tangential"] * jnp.pi * d * flow.wetted_length * ut_mag)[
        :, None
    ] * ut
    volume = sec.outer_area * sec.length * extras["wet"]
    fk = (rho * volume * (1.0 + extras["added_mass_normal"]))[:, None] * normal_part(
        flow.tangent, extras["fluid_acceleration"]
    )
    return drag_n + drag_t + fk


def lift_forces(model: Model, lift_state, flow: SegmentFlow) -> Float[Array, "segments 3"]:
    """The lift model's force per segment (N), times ``model.lift_excitation`` where the
    model has one (zero in the zones without excitation, config ``riser.zones``)."""
    force = model.lift_model.force(lift_state, flow)
    if model.lift_excitation is None:
        return force
    return model.lift_excitation[:, None] * force


def added_mass_coefficient(model: Model, extras) -> Float[Array, " segments"]:
    """Normal added mass per segment: ma = rho CM A_o l0 f (kg); the matrix is
    ma (I - t t^T)."""
    sec = model.section
    ma = model.environment.water_density * extras["added_mass_normal"] * sec.outer_area
    return ma * sec.length * extras["wet"]


def added_mass(model: Model, flow: SegmentFlow, extras) -> Float[Array, "segments 3 3"]:
    """Added-mass matrix per segment: rho CM A_o l0 f (I - t t^T) (kg)."""
    ma = added_mass_coefficient(model, extras)
    t = flow.tangent
    proj = jnp.eye(3) - t[:, :, None] * t[:, None, :]
    return ma[:, None, None] * proj
