"""Natural frequencies and mode shapes about a static equilibrium.

Linearising M(r) dv/dt = F(r, v) about the equilibrium r* at rest gives
M* d2x/dt2 + C dx/dt + K x = 0 with the stiffness K = -dF/dr (forward-mode autodiff, all
load terms included: geometric stiffness from the tension, seabed springs, current drag's
dependence on position) and M* the node mass matrices with added mass. The undamped
modes solve K phi = omega^2 M* phi; K is symmetrised (it is symmetric for conservative
loads; current drag and follower terms make it slightly not). Damping and the gyroscopic
(Coriolis) term of internal flow are left out of the modes: they do not move the
divergence point (omega -> 0) of a pipe conveying fluid, where the centrifugal term in K
lowers the stiffness (Paidoussis, Fluid-Structure Interactions, vol. 1, ch. 3).

Each mode's structural damping ratio is zeta_n = phi_n^T C phi_n / (2 omega_n) with phi_n
M*-orthonormal and C the linearised structural damping at the equilibrium: the element
dampers and the elastic supports' dampers (C = -dF/dv by forward-mode autodiff at v = 0)
plus the modal and Rayleigh damping matrix (:mod:`vivjax._physics.damping`). Fluid damping
(drag) and the seabed's damper are not counted. :func:`with_structural_damping` assembles
that matrix from the same K and M* for the dynamics.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg

from vivjax._errors import UserError
from vivjax._model import Model, check_switches
from vivjax._physics.coefficients import AbstractCoefficient
from vivjax._physics.damping import damping_matrix, embed
from vivjax._physics.dynamics import apply_constraints, external_forces, node_forces
from vivjax._physics.hydrodynamics import segment_flow
from vivjax._physics.stencils import node_differences
from vivjax._physics.structure import structural_pulls
from vivjax._physics.waves import NoWaves
from vivjax._precision import require_x64
from vivjax._solvers.statics import _free_index, _still_model


@dataclass(frozen=True)
class Modes:
    frequency: np.ndarray  # (K,) Hz, ascending
    shape: np.ndarray  # (K, nodes, 3), each scaled to a largest displacement of 1
    asymmetry: float  # |K - K^T| / |K|, a check on the symmetrisation
    damping_ratio: np.ndarray  # (K,) structural damping ratio of each mode (module docstring)


@eqx.filter_jit
def _stiffness_mass(model, r, free):
    lift_state = model.lift_model.initial_state(model.n_segments)
    zero = jnp.zeros_like(r)

    def residual(x):
        rr = r.reshape(-1).at[free].set(x).reshape(r.shape)
        rr, vv = apply_constraints(model, 0.0, rr, zero)
        f, _, _ = node_forces(model, 0.0, rr, vv, lift_state, at_rest=True)
        return f.reshape(-1)[free]

    k = -jax.jacfwd(residual)(r.reshape(-1)[free])
    _, mass, _ = external_forces(model, 0.0, r, zero, lift_state)
    n = r.shape[0]
    blocks = jnp.einsum("nm,nab->namb", jnp.eye(n), mass.dense()).reshape(3 * n, 3 * n)
    return k, blocks[free][:, free]


@eqx.filter_jit
def _structural_matrix(k, m, sd, free, size: int):
    return embed(damping_matrix(k, m, sd.modal, sd.alpha, sd.beta), free, size)


def with_structural_damping(model: Model, r_static) -> Model:
    """``model`` with its modal and Rayleigh damping matrix
    (:class:`vivjax._model.StructuralDamping`) assembled at the equilibrium ``r_static``
    (nodes, 3), from the stiffness and mass that :func:`solve_modes` uses; unchanged
    without ``model.structural_damping``. Call it between the statics and the dynamics."""
    sd = model.structural_damping
    if sd is None:
        return model
    require_x64()
    still = _still_model(model)
    free = jnp.asarray(_free_index(model))
    k, m = _stiffness_mass(still, jnp.asarray(r_static), free)
    c = _structural_matrix(k, m, sd, free, 3 * model.n_nodes)
    return dataclasses.replace(model, structural_damping=dataclasses.replace(sd, matrix=c))


@eqx.filter_jit
def _element_damping(model, r, free):
    """C = -dF/dv (free DOFs) of the element dampers and the supports' dampers at r."""
    sec = model.section

    def force(x):
        v = jnp.zeros_like(r).reshape(-1).at[free].set(x).reshape(r.shape)
        f = -model.boundary.support_damping * v
        if sec.damped:
            f = f + node_differences(structural_pulls(model, r, v) - structural_pulls(model, r))
        return f.reshape(-1)[free]

    return -jax.jacfwd(force)(jnp.zeros(free.shape[0], dtype=r.dtype))


def solve_modes(model, r_static, count: int = 10) -> Modes:
    """The ``count`` lowest modes about the equilibrium ``r_static`` (nodes, 3), with their
    structural damping ratios (module docstring)."""
    require_x64()
    check_switches(model)
    sd = model.structural_damping
    model = _still_model(model)
    free = _free_index(model)
    if len(free) == 0:
        raise UserError(
            f"riser.segments = {model.n_segments}: both ends are held and no node is free, "
            "so the riser has no modes; use at least 2 segments or a free end"
        )
    r = jnp.asarray(r_static)
    k, m = _stiffness_mass(model, r, jnp.asarray(free))
    c = _element_damping(model, r, jnp.asarray(free))
    if sd is not None:
        full = sd.matrix
        if full is None:
            full = _structural_matrix(k, m, sd, jnp.asarray(free), 3 * model.n_nodes)
        c = c + full[jnp.asarray(free)][:, jnp.asarray(free)]
    k, m, c = np.asarray(k), np.asarray(m), np.asarray(c)
    asym = float(np.linalg.norm(k - k.T) / max(float(np.linalg.norm(k)), 1e-300))
    ks = 0.5 * (k + k.T)
    count = min(count, len(free))
    w2, vec = scipy.linalg.eigh(ks, m, subset_by_index=[0, count - 1])
    freq = np.sqrt(np.maximum(w2, 0.0)) / (2.0 * np.pi)
    omega = 2.0 * np.pi * freq
    modal_c = np.einsum("in,ij,jn->n", vec, c, vec)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(omega > 0, modal_c / (2.0 * omega), np.nan)
    n = r.shape[0]
    shapes: np.ndarray = np.zeros((count, 3 * n))
    shapes[:, free] = vec.T
    shapes = shapes.reshape(count, n, 3)
    peak = np.max(np.abs(shapes), axis=(1, 2), keepdims=True)
    idx = np.argmax(np.abs(shapes.reshape(count, -1)), axis=1)
    sign = np.sign(shapes.reshape(count, -1)[np.arange(count), idx])[:, None, None]
    return Modes(frequency=freq, shape=shapes / peak * sign, asymmetry=asym, damping_ratio=ratio)


#: a mode is cross-flow when this share of its modal mass moves cross-flow
LIFT_CROSS_FLOW_SHARE = 0.4


class _AtRest(AbstractCoefficient):
    """A Ca table with response axes evaluated at rest (A/D = 0, f_hat = St) where the
    caller passes no response: what the response lift model gives at rest, for
    :func:`solve_modes`, which takes the lift model out."""

    table: AbstractCoefficient
    strouhal: AbstractCoefficient

    def __call__(self, reynolds, *, amplitude_ratio=None, frequency_ratio=None, **axes):
        if frequency_ratio is None:
            frequency_ratio = self.strouhal(reynolds, **axes)
        if amplitude_ratio is None:
            amplitude_ratio = jnp.zeros_like(frequency_ratio)
        return self.table(
            reynolds, amplitude_ratio=amplitude_ratio, frequency_ratio=frequency_ratio, **axes
        )


def _modes_model(model):
    """The model for :func:`solve_modes`: a Ca table with response axes at rest."""
    hyd = model.hydrodynamics
    axes = getattr(hyd.added_mass_normal, "axes", ())
    if "amplitude_ratio" not in axes and "frequency_ratio" not in axes:
        return model
    at_rest = _AtRest(hyd.added_mass_normal, hyd.strouhal)
    return eqx.tree_at(lambda m: m.hydrodynamics.added_mass_normal, model, at_rest)


def _cross_flow_directions(model, r) -> np.ndarray:
    """Unit cross-flow direction at each node (nodes, 3): the mean of the adjacent
    segments' lift directions at full current (no waves); where the flow is zero, the
    direction across the fastest segment's flow."""
    ramp = getattr(model.environment.current, "ramp", None)
    t_full = float(np.max(np.asarray(ramp))) if ramp is not None else 0.0
    still = eqx.tree_at(lambda m: m.environment.waves, model, NoWaves())
    flow, _ = segment_flow(still, t_full, r, jnp.zeros_like(r))
    t = np.asarray(flow.tangent)
    u = np.asarray(flow.normal_speed)
    un = np.asarray(flow.normal_velocity)
    ref = un[np.argmax(u)] if u.max() > 0 else np.array([1.0, 0.0, 0.0])
    across = np.cross(t, ref - np.sum(ref * t, axis=-1, keepdims=True) * t)
    e = np.where((u > 0)[:, None], np.asarray(flow.lift_direction), across)
    e_node = np.concatenate([e[:1], e[:-1] + e[1:], e[-1:]])
    return e_node / np.maximum(np.linalg.norm(e_node, axis=-1, keepdims=True), 1e-300)


def cross_flow_frequencies(model: Model, r_static, count: int) -> np.ndarray:
    """The ``count`` lowest natural frequencies (Hz) of cross-flow modes about the
    equilibrium ``r_static``: modes with at least :data:`LIFT_CROSS_FLOW_SHARE` of their
    squared node displacements along the cross-flow direction at full current
    (:func:`_cross_flow_directions`); of a pair of equal frequencies (the two planes of a
    symmetric riser) one is kept. Fewer when the riser has fewer."""
    r = jnp.asarray(r_static)
    e_node = _cross_flow_directions(model, r)
    n_free = len(_free_index(model))
    n_modes = min(n_free, 4 * count + 8)
    while True:
        modes = solve_modes(_modes_model(model), r, count=n_modes)
        shape = np.asarray(modes.shape)
        cross = np.sum(np.sum(shape * e_node, axis=-1) ** 2, axis=-1)
        share = cross / np.maximum(np.sum(shape**2, axis=(1, 2)), 1e-300)
        picked: list[float] = []
        for f, sh in zip(np.asarray(modes.frequency), share, strict=True):
            twin = any(abs(f / p - 1) < 1e-6 for p in picked)
            if sh >= LIFT_CROSS_FLOW_SHARE and f > 0 and not twin:
                picked.append(float(f))
        if len(picked) >= count or n_modes >= n_free:
            return np.asarray(picked[:count])
        n_modes = min(n_free, 2 * n_modes)


def with_lift_modes(model: Model, r_static) -> Model:
    """``model`` with the component frequencies of a mode-tuned response lift model
    (:class:`vivjax._physics.lift.ModalResponseLift`, ``lift_model.components = "modes"``)
    set to its K lowest cross-flow wet natural frequencies at the equilibrium
    ``r_static`` (:func:`cross_flow_frequencies`); unchanged for any other lift model or
    where the frequencies are given. Call it between the statics and the dynamics."""
    from vivjax._physics.lift import ModalResponseLift

    lift = model.lift_model
    if not isinstance(lift, ModalResponseLift) or not np.any(
        np.isnan(np.asarray(lift.frequencies))
    ):
        return model
    require_x64()
    k = lift.frequencies.shape[0]
    freq = cross_flow_frequencies(model, r_static, k)
    if freq.size < k:
        raise UserError(
            f"hydrodynamics.lift_model.modes = {k}: the riser has {freq.size} cross-flow "
            f"modes; allowed at most {freq.size}"
        )
    frequencies = jnp.asarray(freq, dtype=lift.frequencies.dtype)
    return eqx.tree_at(lambda m: m.lift_model.frequencies, model, frequencies)
