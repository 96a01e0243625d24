"""Equations of motion: node forces, node mass matrices and the right-hand side.

Kane's method with the node velocities as generalised speeds is Newton's law per node:

    M_i(r) dv_i/dt = F_i(t, r, v, w),      dr_i/dt = v_i,      dw/dt = lift-model rates

M_i = m_i I + (half the added-mass matrices of the adjacent segments), m_i half of the
adjacent segments' structure and contents mass. F_i adds up (see docs/theory.md):
elastic -dU/dr and damping -dR/dv (:mod:`vivjax._physics.structure`), modal and Rayleigh
damping -C v (:mod:`vivjax._physics.damping`), the pressure part
of the effective tension, gravity and buoyancy, Morison drag and Froude-Krylov
(:mod:`vivjax._physics.hydrodynamics`), lift (:mod:`vivjax._physics.lift`), internal flow
(:mod:`vivjax._physics.internal_flow`), seabed contact, elastic supports and point loads.

Prescribed nodes (``boundary.fixed``, all three axes of a node) take their position,
velocity and acceleration from the anchor and the end motions; the free nodes'
accelerations are M_i^-1 F_i, one closed-form solve per node
(:class:`vivjax._physics.node_mass.NodeMass`; the nodes are not coupled through M). The support
reaction on a prescribed node is M a - F.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._physics.damping import structural_damping_forces
from vivjax._physics.hydrodynamics import (
    added_mass_coefficient,
    lift_forces,
    morison_forces,
    segment_flow,
)
from vivjax._physics.internal_flow import internal_flow_parts
from vivjax._physics.lift import SegmentFlow
from vivjax._physics.node_mass import NodeMass
from vivjax._physics.seabed import seabed_forces, soil_state_rate
from vivjax._physics.stencils import midpoints, node_differences, to_nodes
from vivjax._physics.structure import pressure_pulls, strain_energy, structural_pulls


class State(eqx.Module):
    """What diffrax integrates: node positions (m), velocities (m/s), lift states, the
    soil states of a soil seabed (:mod:`vivjax._physics.seabed`; None otherwise) and the
    in-line VIV states (:mod:`vivjax._physics.inline`; None without ``model.inline``)."""

    position: Float[Array, "nodes 3"]
    velocity: Float[Array, "nodes 3"]
    lift: Float[Array, "segments n"]
    soil: Float[Array, "nodes 4"] | None = None
    inline: Float[Array, "segments 8"] | None = None


def prescribed_motion(model: Model, t) -> tuple[Array, Array, Array]:
    """Positions, velocities and accelerations (nodes, 3) that prescribed DOFs follow.

    The end kinematics (3-vectors) sit behind ``lax.optimization_barrier`` before they are
    placed on the end nodes: without it XLA fuses the motion's sines into every per-node
    kernel and recomputes them element by element, several times slower
    (experiments/bench/profile_rhs.py measures it).
    """
    bnd = model.boundary
    ends = jax.lax.optimization_barrier(
        (bnd.bottom_motion.kinematics(t), bnd.top_motion.kinematics(t))
    )
    (db, vb, ab), (dt_, vt, at) = ends
    zero = jnp.zeros_like(bnd.anchor)

    def place(base, bottom, top) -> Array:
        return base.at[0].add(bottom).at[-1].add(top)

    return place(bnd.anchor, db, dt_), place(zero, vb, vt), place(zero, ab, at)


def apply_constraints(model: Model, t, r, v, prescribed=None) -> tuple[Array, Array]:
    """Replace the prescribed entries of r and v by their prescribed values."""
    rp, vp, _ = prescribed_motion(model, t) if prescribed is None else prescribed
    fixed = model.boundary.fixed
    return jnp.where(fixed, rp, r), jnp.where(fixed, vp, v)


def gravity_buoyancy(model: Model, wet) -> Float[Array, "segments 3"]:
    """Weight of structure and contents and buoyancy of the wet part, per segment (N)."""
    sec, env, fl = model.section, model.environment, model.fluid
    mass = (sec.mass_per_length + fl.density * sec.inner_area) * sec.length
    displaced = env.water_density * sec.outer_area * sec.length * wet
    fz = (displaced - mass) * env.gravity
    return jnp.stack([jnp.zeros_like(fz), jnp.zeros_like(fz), fz], axis=-1)


def support_forces(model: Model, r, v) -> Float[Array, "nodes 3"]:
    """Linear springs and dampers per axis to fixed points (N)."""
    bnd = model.boundary
    return -bnd.support_stiffness * (r - bnd.support_anchor) - bnd.support_damping * v


def inline_parts(model: Model, inline_state, flow, extras) -> tuple[Array, dict[str, Array]]:
    """The in-line VIV model's excitation per segment (N) and ``extras`` with its drag
    amplification applied to the normal drag coefficient (:mod:`vivjax._physics.inline`);
    ``inline_state`` None: at rest (no excitation, no amplification)."""
    il = model.inline
    assert il is not None, "inline_parts needs a model with an in-line VIV model"
    if il.drag_amplification != "none":
        factor = il.drag_factor(inline_state, flow)
        extras = dict(extras, drag_normal=extras["drag_normal"] * factor)
    force = il.force(inline_state, flow)
    if model.lift_excitation is not None:
        force = model.lift_excitation[:, None] * force
    return force, extras


def external_loads(
    model: Model, t, r, v, lift_state, inline_state=None
) -> tuple[Array, NodeMass, SegmentFlow]:
    """Per-segment loads that scale with the load factor in statics (segments, 3; N):
    gravity, buoyancy and fluid loads, half on each end node; with the node masses
    (:class:`vivjax._physics.node_mass.NodeMass`) and the segment flow. ``inline_state``:
    ``State.inline`` of an in-line VIV model (None: at rest)."""
    flow, extras = segment_flow(model, t, r, v, lift_state)
    inline_force = None
    if model.inline is not None:
        inline_force, extras = inline_parts(model, inline_state, flow, extras)
    seg = gravity_buoyancy(model, extras["wet"]) + morison_forces(model, flow, extras)
    seg = seg + lift_forces(model, lift_state, flow)
    if inline_force is not None:
        seg = seg + inline_force
    sec, fl = model.section, model.fluid
    added = added_mass_coefficient(model, extras)
    mass = NodeMass(
        scalar=to_nodes((sec.mass_per_length + fl.density * sec.inner_area) * sec.length + added),
        coefficient=0.5 * added,
        tangent=flow.tangent,
    )
    return seg, mass, flow


def external_forces(model: Model, t, r, v, lift_state) -> tuple[Array, NodeMass, SegmentFlow]:
    """Loads that scale with the load factor in statics: gravity, buoyancy, fluid loads,
    point loads. Returns (node forces, node masses
    (:class:`vivjax._physics.node_mass.NodeMass`),
    segment flow)."""
    seg, mass, flow = external_loads(model, t, r, v, lift_state)
    return to_nodes(seg) + model.boundary.point_loads, mass, flow


def internal_parts(
    model: Model, r, v, at_rest: bool = False, soil=None
) -> tuple[Array, Array, Array]:
    """:func:`internal_forces` by stencil: (segment pulls, segment loads, node forces), the
    node force being ``node_differences(pulls) + to_nodes(loads) + node forces``
    (:mod:`vivjax._physics.stencils`). The pulls add up the structure's, the pressure's and the
    internal flow's, so that the right-hand side applies one stencil to all of them.
    ``soil``: the soil states (``State.soil``) of a soil seabed; None: its backbone."""
    damped = not at_rest and model.section.damped
    pulls = structural_pulls(model, r, v if damped else None) + pressure_pulls(model, r)
    nodes = seabed_forces(model, r, v, soil) + support_forces(model, r, v)
    if not at_rest and model.structural_damping is not None:
        nodes = nodes + structural_damping_forces(model, v)
    loads = jnp.zeros_like(pulls)
    if model.fluid.flowing:
        flow_pulls, loads, flow_ends = internal_flow_parts(model, r, v)
        pulls, nodes = pulls + flow_pulls, nodes + flow_ends
    return pulls, loads, nodes


def internal_forces(model: Model, r, v, at_rest: bool = False) -> Array:
    """Structure, pressure, internal flow, seabed and supports (N).

    ``at_rest=True`` (statics, modes) leaves out the damping forces, which vanish at v = 0,
    to keep the compiled statics small; so does an undamped section (``section.damped``
    false), where they are identically zero, and a model without modal or Rayleigh
    damping (``structural_damping`` None). A model without internal flow
    (``fluid.flowing`` false) leaves out the internal-flow forces.
    """
    pulls, loads, nodes = internal_parts(model, r, v, at_rest)
    return node_differences(pulls) + to_nodes(loads) + nodes


def node_forces(
    model: Model,
    t,
    r,
    v,
    lift_state,
    load_factor=1.0,
    at_rest: bool = False,
    soil=None,
    inline=None,
) -> tuple[Array, NodeMass, SegmentFlow]:
    """Total node forces (nodes, 3), node masses (:class:`vivjax._physics.node_mass.NodeMass`)
    and the segment flow: ``load_factor`` x :func:`external_forces` + :func:`internal_forces`,
    with the segment loads of both taken to the nodes in one stencil and all segment pulls
    in another (each stencil is a kernel of its own in the compiled step, and its
    transpose another in reverse mode). ``soil``: as in :func:`internal_parts`; ``inline``:
    the in-line VIV states (``State.inline``)."""
    seg, mass_matrix, flow = external_loads(model, t, r, v, lift_state, inline)
    pulls, loads, nodes = internal_parts(model, r, v, at_rest, soil)
    forces = (
        to_nodes(load_factor * seg + loads)
        + node_differences(pulls)
        + load_factor * model.boundary.point_loads
        + nodes
    )
    return forces, mass_matrix, flow


def accelerations(
    model: Model, t, r, v, lift_state, prescribed=None, soil=None, inline=None
) -> tuple[Array, Array, NodeMass, SegmentFlow]:
    """Node accelerations with the prescribed ones imposed, plus forces, mass and flow.

    ``prescribed`` is the output of :func:`prescribed_motion` at t, if already computed;
    ``soil`` the soil states (``State.soil``) of a soil seabed; ``inline`` the in-line VIV
    states (``State.inline``).
    """
    forces, mass, flow = node_forces(model, t, r, v, lift_state, soil=soil, inline=inline)
    _, _, ap = prescribed_motion(model, t) if prescribed is None else prescribed
    return jnp.where(model.boundary.fixed, ap, mass.solve(forces)), forces, mass, flow


def reactions(model: Model, acc, forces, mass: NodeMass) -> Float[Array, "nodes 3"]:
    """Force each support exerts on the riser on its prescribed DOFs (N), zero elsewhere."""
    inertia = mass.matvec(acc)
    return jnp.where(model.boundary.fixed, inertia - forces, 0.0)


def rates_and_flow(t, y: State, model: Model) -> tuple[State, SegmentFlow]:
    """d(State)/dt and the segment flow it was computed with."""
    prescribed = prescribed_motion(model, t)
    r, v = apply_constraints(model, t, y.position, y.velocity, prescribed)
    acc, _, _, flow = accelerations(model, t, r, v, y.lift, prescribed, y.soil, y.inline)
    free = ~model.boundary.fixed
    vmid_acc = midpoints(acc)
    inline_rate = None
    if y.inline is not None:
        assert model.inline is not None, "an in-line VIV state needs an in-line VIV model"
        inline_rate = model.inline.state_rate(y.inline, flow, vmid_acc)
    rates = State(
        position=jnp.where(free, v, 0.0),
        velocity=jnp.where(free, acc, 0.0),
        lift=model.lift_model.state_rate(y.lift, flow, vmid_acc),
        soil=soil_state_rate(model, r, v, y.soil),
        inline=inline_rate,
    )
    return rates, flow


def rhs(t, y: State, model: Model) -> State:
    """Right-hand side for diffrax: d(State)/dt."""
    return rates_and_flow(t, y, model)[0]


def rates_and_lift_stiffness(t, y: State, model: Model) -> tuple[State, Array | None]:
    """d(State)/dt and the lift model's stiff part J at y
    (:meth:`vivjax._physics.lift.AbstractLiftModel.stiff_part`; None for models without one), from
    one evaluation of the flow."""
    rates, flow = rates_and_flow(t, y, model)
    return rates, model.lift_model.stiff_part(y.lift, flow)


def mechanical_energy(model: Model, r, v) -> Float[Array, ""]:
    """Kinetic + strain + gravitational + support-spring energy (J): the conserved quantity
    of a riser in air without damping, fluid or point loads."""
    lift_state = model.lift_model.initial_state(model.n_segments)
    _, node_mass, _ = external_forces(model, 0.0, r, v, lift_state)
    kinetic = 0.5 * jnp.sum(v * node_mass.matvec(v))
    sec, fl, env, bnd = model.section, model.fluid, model.environment, model.boundary
    mass = to_nodes((sec.mass_per_length + fl.density * sec.inner_area) * sec.length)
    potential = env.gravity * jnp.sum(mass * r[:, 2])
    springs = 0.5 * jnp.sum(bnd.support_stiffness * (r - bnd.support_anchor) ** 2)
    return kinetic + strain_energy(model, r) + potential + springs
