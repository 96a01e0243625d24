"""What a rigid cylinder's sensors measure (:mod:`vivjax.calibration._setups`): the
displacement of the segment midpoint from its rest position and the hydrodynamic force as a
dynamometer measures it, its inertia removed (:func:`hydrodynamic_force`), in the order of
:data:`CHANNELS` (:func:`observe`).

Imports :mod:`vivjax._model` and :mod:`vivjax._physics` (dynamics, hydrodynamics).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._physics.dynamics import State, accelerations, apply_constraints, inline_parts
from vivjax._physics.hydrodynamics import added_mass, lift_forces, morison_forces, segment_flow

#: Rigid-cylinder observables, in the order used everywhere (residual vectors, plots).
CHANNELS: tuple[str, ...] = ("displacement_cf", "displacement_il", "force_drag", "force_lift")


def hydrodynamic_force(model: Model, t, state: State) -> Float[Array, 3]:
    """Hydrodynamic force on the whole cylinder at time ``t`` (N), its inertia removed.

    drag + Froude-Krylov + lift - (added mass matrix) (segment acceleration), summed over
    segments; buoyancy is left out. The coefficients are those of the dynamics: with the
    ``response`` lift model, tables with amplitude_ratio / frequency_ratio axes take the
    estimator's A/D and f D / U from ``state.lift``; with in-line VIV (``model.inline``)
    its excitation and drag amplification from ``state.inline`` are in it.
    """
    r, v = apply_constraints(model, t, state.position, state.velocity)
    acc = accelerations(model, t, r, v, state.lift, inline=state.inline)[0]
    flow, extras = segment_flow(model, t, r, v, state.lift)
    seg_acc = 0.5 * (acc[1:] + acc[:-1])
    inline_force: Array | float = 0.0
    if model.inline is not None:
        inline_force, extras = inline_parts(model, state.inline, flow, extras)
    force = morison_forces(model, flow, extras) + lift_forces(model, state.lift, flow)
    force = force + inline_force
    force = force - jnp.einsum("sij,sj->si", added_mass(model, flow, extras), seg_acc)
    return jnp.sum(force, axis=0)


def observe(model: Model, ts: Float[Array, " time"], states: State) -> dict[str, Array]:
    """What the rigid-cylinder sensors measure at the times ``ts`` from saved states.

    ``states`` has a leading time axis. Returns a dict channel -> (time,) array with the
    keys of :data:`CHANNELS` (m and N).
    """
    rest = 0.5 * (model.boundary.anchor[1:] + model.boundary.anchor[:-1])

    def one(t, state):
        r, _ = apply_constraints(model, t, state.position, state.velocity)
        mid = jnp.mean(0.5 * (r[1:] + r[:-1]) - rest, axis=0)
        force = hydrodynamic_force(model, t, state)
        return jnp.stack([mid[1], mid[0], force[0], force[1]])

    out = jax.vmap(one)(ts, states)
    return {name: out[:, i] for i, name in enumerate(CHANNELS)}
