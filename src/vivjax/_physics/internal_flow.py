"""Forces of a steady internal flow on the pipe, from a momentum balance per node.

Contents of density rho_i flow from node 0 to node N at the volume rate Q, so the mass
flux m' = rho_i Q is the same in every segment and the speed in segment j is
U_j = Q / A_i,j. Where zones hold contents of other densities (config ``riser.zones``),
each segment's flux is m'_j = rho_i,j Q; the feed at node 0 and the outlet at node N take
the flux of their end segment. Around node i take a control volume containing half of each adjacent
segment (Reynolds transport theorem). The fluid there has velocity v + U t; the part
m l0 dv/dt is the contents' own inertia, already in the node mass. What is left is the
force of the fluid on the pipe:

    F_i = -[ m' (v_out + U_out t_out) - m' (v_in + U_in t_in) ]      (momentum fluxes)
          - m' sum_adjacent (l0_j / 2) dt_j/dt                        (turning flow in the CV)

with v_in, t_in the midpoint velocity and tangent of the segment that feeds node i (at
node 0 the feed is the node's own velocity along t_0, at node N the outlet likewise),
and dt_j/dt = (I - t_j t_j^T)(v_{j+1} - v_j) / |r_{j+1} - r_j|. For a straight pipe the
first bracket is the centrifugal force -m' U (t_out - t_in) (the effective tension lowered by
rho_i A_i U^2), and the two velocity terms together give the Coriolis force
-2 rho_i A_i U dv/ds per unit length (Paidoussis, Fluid-Structure Interactions, vol. 1,
eq. 3.38). Pressure enters through the effective tension (see :mod:`vivjax._physics.structure`).
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._physics.stencils import differences, midpoints, node_differences, to_nodes
from vivjax._physics.structure import segment_geometry


def internal_flow_parts(model: Model, r, v) -> tuple[Array, Array, Array]:
    """The internal-flow force split by stencil (N): (segment pulls, segment loads, end
    terms), so that the force on the nodes is

        node_differences(pulls) + to_nodes(loads) + ends

    (:mod:`vivjax._physics.stencils`), and the right-hand side adds the pulls and loads to the
    structure's and the fluid's before one stencil each. With the segment flux
    f_j = v_mid,j + U_j t_j the momentum fluxes are -m' (f_out - f_in): the pull -m' f_j,
    plus m' (v_0 + U_0 t_0) at node 0 and -m' (v_N + U_{N-1} t_{N-1}) at node N (the feed
    and the outlet); the turning flow is a load -m' l0_j dt_j/dt per segment, half on
    each end node."""
    sec = model.section
    fl = model.fluid
    mdot = fl.density * fl.flow_rate  # a scalar, or per segment with zoned contents
    area = jnp.where(sec.inner_area > 0, sec.inner_area, 1.0)
    speed = jnp.where(sec.inner_area > 0, fl.flow_rate / area, 0.0)
    _, length, t = segment_geometry(r)
    dv = differences(v)
    flux = midpoints(v) + speed[:, None] * t  # fluid velocity in each segment
    tdot = (dv - jnp.sum(t * dv, axis=-1, keepdims=True) * t) / length[:, None]
    feed = v[:1] + speed[:1, None] * t[:1]
    outlet = v[-1:] + speed[-1:, None] * t[-1:]
    inner = jnp.zeros((v.shape[0] - 2, 3), dtype=v.dtype)
    if jnp.ndim(mdot) == 0:
        ends = mdot * jnp.concatenate([feed, inner, -outlet])
        return -mdot * flux, -mdot * sec.length[:, None] * tdot, ends
    ends = jnp.concatenate([mdot[0] * feed, inner, -mdot[-1] * outlet])
    mdot = mdot[:, None]
    return -mdot * flux, -mdot * sec.length[:, None] * tdot, ends


def internal_flow_forces(model: Model, r, v) -> Float[Array, "nodes 3"]:
    """Force of the conveyed fluid on each node (N)."""
    pulls, loads, ends = internal_flow_parts(model, r, v)
    return node_differences(pulls) + to_nodes(loads) + ends
