"""Forces of a steady internal flow on the pipe, from a momentum balance per node.

Contents of density rho_i flow from node 0 to node N at the volume rate Q, so the mass
flux m' = rho_i Q is the same in every segment and the speed in segment j is
U_j = Q / A_i,j. Around node i take a control volume containing half of each adjacent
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
eq. 3.38). Pressure enters through the effective tension (see :mod:`vivjax.structure`).
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from .model import Model
from .stencils import differences, midpoints, to_nodes
from .structure import segment_geometry


def internal_flow_forces(model: Model, r, v) -> Float[Array, "nodes 3"]:
    """Force of the conveyed fluid on each node (N)."""
    sec = model.section
    fl = model.fluid
    mdot = fl.density * fl.flow_rate
    area = jnp.where(sec.inner_area > 0, sec.inner_area, 1.0)
    speed = jnp.where(sec.inner_area > 0, fl.flow_rate / area, 0.0)
    _, length, t = segment_geometry(r)
    vmid = midpoints(v)
    flux = vmid + speed[:, None] * t  # fluid velocity in each segment
    flux_in = jnp.concatenate([v[:1] + speed[:1, None] * t[:1], flux])
    flux_out = jnp.concatenate([flux, v[-1:] + speed[-1:, None] * t[-1:]])
    dv = differences(v)
    tdot = (dv - jnp.sum(t * dv, axis=-1, keepdims=True) * t) / length[:, None]
    turning = 0.5 * sec.length[:, None] * tdot
    turning_nodes = 2.0 * to_nodes(turning)
    return -mdot * (flux_out - flux_in) - mdot * turning_nodes
