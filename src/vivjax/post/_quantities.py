"""Result quantities from states: tensions, curvature, bending moments, stresses, reactions.

Per segment: wall tension T_w, effective tension T_e = T_w - p_i A_i + p_o A_o, axial stress
T_w / A_w, bending stress E kappa D_o / 2 with kappa the larger curvature at the segment's two
ends, maximum tensile stress = axial + bending (the outer fibre on the tension side; hoop and
radial stresses are not included). Per joint: curvature kappa = |kappa_b| / l_j (l_j the
joint length, half of each adjacent segment) and bending moment M = k |kappa_b| = EI kappa.
Reactions: the force each end support exerts on the riser, (M a - F) on its prescribed
rows; in statics simply -F. They include the end node's own half-segment loads.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array

from vivjax._model import Model
from vivjax._physics.dynamics import accelerations, apply_constraints, reactions
from vivjax._physics.structure import (
    curvature_binormal,
    joint_length,
    joint_stiffness,
    pressure_tension,
    safe_norm,
    wall_tension,
)
from vivjax._solvers.statics import static_forces


def _node_curvature(model: Model, kappa):
    """Curvature per node from the joints (zero at an unclamped end)."""
    parts = []
    zero = jnp.zeros(1, dtype=kappa.dtype)
    bnd = model.boundary
    parts.append(kappa[:1] if bnd.bottom_clamped else zero)
    start = 1 if bnd.bottom_clamped else 0
    stop = kappa.shape[0] - (1 if bnd.top_clamped else 0)
    parts.append(kappa[start:stop])
    parts.append(kappa[-1:] if bnd.top_clamped else zero)
    return jnp.concatenate(parts)


def section_results(model: Model, r, v, reaction_nodes) -> dict[str, Array]:
    """Tensions, curvature, moments and stresses for one state; reactions given per node."""
    sec = model.section
    tw = wall_tension(model, r, v)
    te = tw + pressure_tension(model, r)
    kb = curvature_binormal(model, r)
    kb_mag = safe_norm(kb)
    curvature = kb_mag / joint_length(model)
    moment = joint_stiffness(model) * kb_mag
    kn = _node_curvature(model, curvature)
    kseg = jnp.maximum(kn[1:], kn[:-1])
    axial = tw / sec.wall_area
    bending = sec.youngs_modulus * kseg * 0.5 * sec.wall_diameter
    return dict(
        position=r,
        velocity=v,
        effective_tension=te,
        wall_tension=tw,
        axial_stress=axial,
        bending_stress=bending,
        max_tensile_stress=axial + bending,
        curvature=curvature,
        bending_moment=moment,
        reaction_bottom=reaction_nodes[0],
        reaction_top=reaction_nodes[-1],
    )


def dynamic_results(model: Model, t, r, v, lift_state, inline_state=None) -> dict[str, Array]:
    """All result quantities for one saved state of a dynamic run (``inline_state``: the
    in-line VIV states, ``State.inline``, of a model with ``inline``)."""
    r, v = apply_constraints(model, t, r, v)
    acc, forces, mass, _ = accelerations(model, t, r, v, lift_state, inline=inline_state)
    return section_results(model, r, v, reactions(model, acc, forces, mass))


@eqx.filter_jit
def static_results(model: Model, r) -> dict[str, Array]:
    """Result quantities of a static equilibrium (reactions = -F on the prescribed DOFs)."""
    z = jnp.zeros_like(r)
    f = static_forces(model, r)
    react = jnp.where(model.boundary.fixed, -f, 0.0)
    return section_results(model, r, z, react)


_batched_dynamic_results = eqx.filter_jit(
    eqx.filter_vmap(dynamic_results, in_axes=(None, 0, 0, 0, 0, 0))
)


def batched_dynamic_results(
    model: Model, t, r, v, lift_state, inline_state=None
) -> dict[str, Array]:
    """:func:`dynamic_results` over a leading axis of saved states (t, r, v, lift and
    in-line states batched, the model shared), compiled once per shape."""
    return _batched_dynamic_results(model, t, r, v, lift_state, inline_state)
