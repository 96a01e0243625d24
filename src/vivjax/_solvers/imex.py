"""IMEX Newmark: the stiff axial springs implicit, every other force explicit.

Explicit schemes on a long riser are held to omega_max dt < 2 by the axial wave
(omega_max = 2 sqrt(EA / m) / l0, ~1.6 ms at 400 segments on the 3000 m seed riser), while
the motion of interest is transverse and slow. This solver splits the node acceleration

    a_i = a_i^ax + a_i^o,   a_i^ax = G_i (T_i t_i - T_{i-1} t_{i-1}),   a^o = the rest

with T_j = EA_j eps_j + C_j d(eps_j)/dt the wall tension of segment j (the axial spring
and, for a damped section, its axial dashpot), t_j its unit tangent and
G_i = M_i^-1 restricted to the free DOFs of node i (zero on prescribed DOFs, whose
acceleration is the prescribed one and sits in a^o). a^o holds everything else: bending
and its damping, drag, added mass and Froude-Krylov, gravity and buoyancy, pressure
terms, internal flow, seabed, supports, point loads and lift. It is the full acceleration
of :func:`vivjax._physics.dynamics.accelerations` minus a^ax, so the physics is the dynamics
module's, unchanged.

One step from t_n to t_{n+1} = t_n + h is a force-partitioned Newmark scheme: average
acceleration (trapezoidal, beta = 1/4, gamma = 1/2) on a^ax, velocity Verlet (beta = 0,
gamma = 1/2) on a^o:

    r_{n+1} = r_n + h v_n + h^2/2 a^o_n + h^2 ((1/2 - beta) a^ax_n + beta a^ax_{n+1})
    v_{n+1} = v_n + h/2 (a^o_n + a^o_{n+1}) + h ((1 - gamma) a^ax_n + gamma a^ax_{n+1})

The implicit part: within the step the geometry is frozen at t_n (tangents t_j, G_i with
the added mass at t_n), so a^ax_{n+1} = G (A^T T^{n+1}), and the new tensions follow the
strain and strain rate at the END of the step, linearised along t_j:

    T_j^{n+1} = EA_j / l0_j (t_j . d_j^{n+1} - l0_j) + C_j / l0_j t_j . (v_{j+1} - v_j)^{n+1}

with d_j = r_{j+1} - r_j. Both r^{n+1} and v^{n+1} are affine in T^{n+1}, and
t_j . (G a)_{j+1} - t_j . (G a)_j couples segment j to j - 1 and j + 1 only, so
T^{n+1} solves one scalar tridiagonal system (``jax.lax.linalg.tridiagonal_solve``, O(N)):

    T_j - alpha_j [T_{j+1} t_j.G_{j+1}t_{j+1} - T_j (t_j.G_{j+1}t_j + t_j.G_j t_j)
                   + T_{j-1} t_j.G_j t_{j-1}] = EA_j / l0_j (t_j . d*_j - l0_j) + C_j / l0_j nu*_j,
    alpha_j = (beta h^2 EA_j + gamma h C_j) / l0_j

(d*, nu* from the explicit part of the updates; prescribed DOFs at their values at t_{n+1}).
The matrix is K^-1-scaled (I + alpha S), S = A G A^T positive semi-definite: it is solvable
for any h. Then r_{n+1} follows; the forces are evaluated ONCE per step, at
(t_{n+1}, r_{n+1}, v~) with v~ the velocity update with a^o_{n+1} replaced by a^o_n (the
same predictor as :class:`vivjax._solvers.verlet.VelocityVerlet`, here with the implicit a^ax_{n+1}
in it, so no stiff acceleration times h enters the drag or the damping). That evaluation
gives the exact a^ax_{n+1} (the tension of the new strain, the new tangents and masses)
and a^o_{n+1}, used in the velocity update and kept for the next step (first same as last).
The lift states (State.lift) are integrated as in Verlet (Heun, predictor w_n + h g_n;
a lift model's stiff part implicitly, :func:`vivjax._physics.lift.lift_corrector`).

Properties. On a linear axial spring alone this is the trapezoidal rule: unconditionally
stable, no amplitude error (unresolved axial modes keep their amplitude and get a phase
error). On the rest it is velocity Verlet, so the step is bounded by the transverse
dynamics (string and bending stencils, seabed, supports), see :func:`default_time_step`.
Second order for smooth solutions. Cost per step: one force evaluation, two node mass
solves for the coefficients and one for a^ax, and a tridiagonal solve.

Not handled: tension-only sections (the tension is not smooth at slack; rejected with a
``ValueError``). The solver reads the model from diffrax's ``args`` (as
:func:`vivjax._solvers.simulate.solve_dynamics` passes it); the term is not called. Like the other
solvers it leaves the prescribed entries of the state at their initial values (they are
imposed from the end motion wherever the state is used).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._physics.damping import structural_rate_bound
from vivjax._physics.dynamics import State, accelerations, apply_constraints, prescribed_motion, rhs
from vivjax._physics.lift import lift_corrector, lift_predictor
from vivjax._physics.node_mass import NodeMass
from vivjax._physics.stencils import differences, midpoints
from vivjax._physics.structure import axial_pair_forces, pressure_tension, segment_geometry
from vivjax._solvers.verlet import frequency_bound, highest_frequency_bound, stable_step_limit

# diffrax.RESULTS.successful: an equinox Enumeration member, which the checker sees as a str
_Result = Any


class _Rates(eqx.Module):
    """One force evaluation: constrained state, full and axial accelerations, lift rates,
    and the frozen geometry of the next step (free-DOF mass matrices, tangents)."""

    position: Float[Array, "nodes 3"]
    velocity: Float[Array, "nodes 3"]
    acceleration: Float[Array, "nodes 3"]
    axial: Float[Array, "nodes 3"]
    lift: Float[Array, "segments n"]
    mass: NodeMass
    tangent: Float[Array, "segments 3"]
    lift_stiffness: Float[Array, "segments n n"] | None


def _check(model: Model):
    if model.environment.seabed.soil is not None:
        raise ValueError(
            "the IMEX solver does not carry the soil states of a soil seabed "
            "(environment.seabed.model = 'soil'): use solver='verlet' or 'dopri5'"
        )
    if model.inline is not None:
        raise ValueError(
            "the IMEX solver does not carry the in-line VIV states "
            "(hydrodynamics.inline): use solver='verlet' or 'dopri5'"
        )
    if model.section.tension_only:
        raise ValueError(
            "the IMEX solver does not handle tension-only sections "
            "(section.tension_only): use solver='verlet' or 'dopri5'"
        )


def axial_tension(model: Model, r, v) -> tuple[Array, Array]:
    """Wall tension EA eps + C d(eps)/dt per segment (N); the dashpot only for a damped
    section (as :func:`vivjax._physics.dynamics.internal_forces` includes the damping
    forces)."""
    sec = model.section
    _, length, t = segment_geometry(r)
    tension = sec.axial_stiffness * (length / sec.length - 1.0)
    if sec.damped:
        rate = jnp.sum(t * differences(v), axis=-1) / sec.length
        tension = tension + sec.axial_damping * rate
    return tension, t


def _free_solve(fixed, mass: NodeMass, x):
    """G x: M^-1 x on the free nodes, zero on the prescribed ones."""
    return jnp.where(fixed, 0.0, mass.solve(x))


def _evaluate(model: Model, t, r, v, w) -> _Rates:
    prescribed = prescribed_motion(model, t)
    r, v = apply_constraints(model, t, r, v, prescribed)
    acc, _, mass, flow = accelerations(model, t, r, v, w, prescribed)
    lift_rate = model.lift_model.state_rate(w, flow, midpoints(acc))
    tension, tan = axial_tension(model, r, v)
    axial = _free_solve(model.boundary.fixed, mass, axial_pair_forces(tension, tan))
    return _Rates(
        position=r,
        velocity=v,
        acceleration=acc,
        axial=axial,
        lift=lift_rate,
        mass=mass,
        tangent=tan,
        lift_stiffness=model.lift_model.stiff_part(w, flow),
    )


def _tension_system(model: Model, rates: _Rates, alpha):
    """Tridiagonal (lower, diagonal, upper) of T - alpha S T with S = A G A^T."""
    fixed, m, t = model.boundary.fixed, rates.mass, rates.tangent
    zero_row = jnp.zeros_like(t[:1])
    u = _free_solve(fixed, m, jnp.concatenate([t, zero_row]))[:-1]  # G_j t_j, j = 0..N-1
    w = _free_solve(fixed, m, jnp.concatenate([zero_row, t]))[1:]  # G_{j+1} t_j
    diag = 1.0 + alpha * (jnp.sum(t * u, axis=-1) + jnp.sum(t * w, axis=-1))
    zero = jnp.zeros(1, dtype=t.dtype)
    upper = jnp.concatenate([-alpha[:-1] * jnp.sum(t[:-1] * u[1:], axis=-1), zero])
    lower = jnp.concatenate([zero, -alpha[1:] * jnp.sum(t[1:] * w[:-1], axis=-1)])
    return lower, diag, upper


class IMEXNewmark(diffrax.AbstractSolver):
    """Force-partitioned Newmark: trapezoidal (``beta``, ``gamma``) on the axial springs
    solved as a tridiagonal system in the segment tensions, velocity Verlet on every
    other force (see the module docstring). Constant step, no error estimate: use it with
    ``diffrax.ConstantStepSize`` and ``args`` = the :class:`vivjax._model.Model`.

    ``beta = 1/4, gamma = 1/2`` (default) is second order and non-dissipative; gamma > 1/2
    with beta = (gamma + 1/2)^2 / 4 damps unresolved axial modes at first order."""

    beta: float = 0.25
    gamma: float = 0.5

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar[Callable[..., diffrax.AbstractLocalInterpolation]] = (
        diffrax.ThirdOrderHermitePolynomialInterpolation
    )

    def order(self, terms) -> int:
        return 2 if self.gamma == 0.5 else 1

    def init(self, terms, t0, t1, y0: State, args) -> _Rates:
        _check(args)
        return _evaluate(args, t0, y0.position, y0.velocity, y0.lift)

    def step(
        self, terms, t0, t1, y0: State, args, solver_state: _Rates, made_jump
    ) -> tuple[State, None, dict[str, Any], _Rates, _Result]:
        model: Model = args
        _check(model)
        f0 = solver_state
        if made_jump is not False:  # a discontinuity at t0: the stored rates are stale
            fresh = _evaluate(model, t0, y0.position, y0.velocity, y0.lift)
            f0 = jax.tree_util.tree_map(lambda a, b: jnp.where(made_jump, a, b), fresh, f0)
        h = t1 - t0
        beta, gamma = self.beta, self.gamma
        sec, fixed = model.section, model.boundary.fixed
        rp, vp, _ = prescribed_motion(model, t1)
        r0, v0, ax0 = f0.position, f0.velocity, f0.axial
        other0 = f0.acceleration - ax0
        # explicit parts of the updates (prescribed DOFs at their values at t1)
        r_exp = jnp.where(fixed, rp, r0 + h * v0 + h**2 * (0.5 * other0 + (0.5 - beta) * ax0))
        v_exp = jnp.where(fixed, vp, v0 + h * other0 + h * (1.0 - gamma) * ax0)
        # implicit tensions at t1, geometry frozen at t0
        t = f0.tangent
        c = sec.axial_damping if sec.damped else jnp.zeros_like(sec.axial_damping)
        alpha = (beta * h**2 * sec.axial_stiffness + gamma * h * c) / sec.length
        strain = jnp.sum(t * differences(r_exp), axis=-1) / sec.length - 1.0
        rate = jnp.sum(t * differences(v_exp), axis=-1) / sec.length
        lower, diag, upper = _tension_system(model, f0, alpha)
        tension = jax.lax.linalg.tridiagonal_solve(
            lower, diag, upper, (sec.axial_stiffness * strain + c * rate)[:, None]
        )[:, 0]
        ax1 = _free_solve(fixed, f0.mass, axial_pair_forces(tension, t))
        r1 = r_exp + beta * h**2 * ax1  # zero on prescribed DOFs
        v_pred = v_exp + gamma * h * ax1
        w_pred = lift_predictor(y0.lift, f0.lift, f0.lift_stiffness, h)
        # barriers: the evaluation runs as one block, not fused into (and duplicated
        # across) the update kernels (as solve_dynamics does for the right-hand side)
        barrier = jax.lax.optimization_barrier
        f1 = barrier(_evaluate(model, t1, *barrier((r1, v_pred, w_pred))))
        other1 = f1.acceleration - f1.axial
        v1 = v0 + 0.5 * h * (other0 + other1) + h * ((1.0 - gamma) * ax0 + gamma * f1.axial)
        v1 = jnp.where(fixed, vp, v1)
        f1 = eqx.tree_at(lambda f: f.velocity, f1, v1)
        free = ~fixed
        y1 = State(
            position=jnp.where(free, r1, y0.position),
            velocity=jnp.where(free, v1, y0.velocity),
            lift=lift_corrector(y0.lift, w_pred, f0.lift, f1.lift, f1.lift_stiffness, h),
        )
        k0 = State(
            position=jnp.where(free, h * v0, 0.0),
            velocity=jnp.where(free, h * f0.acceleration, 0.0),
            lift=h * f0.lift,
        )
        k1 = State(
            position=jnp.where(free, h * v1, 0.0),
            velocity=jnp.where(free, h * f1.acceleration, 0.0),
            lift=h * f1.lift,
        )
        dense_info = dict(y0=y0, y1=y1, k0=k0, k1=k1)
        return y1, None, dense_info, f1, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args) -> State:
        return rhs(t0, y0, args)


def transverse_frequency_bound(model: Model, position, tension_factor: float = 1.5, t=0.0) -> Array:
    """Upper bound (rad/s) on the highest natural frequency without the axial springs.

    What :class:`IMEXNewmark` treats explicitly, by Gershgorin per node as in
    :func:`vivjax._solvers.verlet.highest_frequency_bound` (structure and contents mass only):
    the string stencil 4 T / l0 with T = ``tension_factor`` x the largest |effective
    tension| at ``position`` (the dynamic tension exceeds the static one), the bending
    stencil 16 k_j / l0^2, the seabed and the elastic supports."""
    r = jnp.asarray(position)
    r, _ = apply_constraints(model, t, r, jnp.zeros_like(r))  # the ends where they are at t
    tension, _ = axial_tension(model, r, jnp.zeros_like(r))
    tmax = tension_factor * jnp.max(jnp.abs(tension + pressure_tension(model, r)))
    return frequency_bound(model, tmax / model.section.length)


def default_time_step(
    model: Model,
    position,
    t=0.0,
    safety: float = 0.9,
    tension_factor: float = 1.5,
    max_step: float = 0.05,
) -> Array:
    """Default constant step of :class:`IMEXNewmark` (s, traceable).

    ``min(safety x 2 / omega_t, max_step)`` with omega_t from
    :func:`transverse_frequency_bound` at ``position`` (the state the run starts from, with
    the prescribed DOFs at their values at ``t``):
    velocity Verlet's stability limit for the explicitly treated (transverse) dynamics,
    not the axial wave. ``max_step`` (50 ms, 400 steps per 20 s wave or vessel period)
    bounds the step for accuracy on short, stiffly-bent or lightly tensioned lines whose
    transverse bound alone would allow long steps.

    Modal and Rayleigh damping (``model.structural_damping``) is explicit here, also on
    the axial modes, whose stiffness is implicit: on x'' + gamma x' + omega^2 x = 0 with
    omega^2 trapezoidal and gamma explicit the scheme is stable for gamma h < 1 whatever
    omega h. The limit is then 2 / (sqrt(omega_t^2 + gamma^2) + gamma) (below 1 / gamma)
    with gamma from :func:`vivjax._physics.damping.structural_rate_bound` at the axial
    bound :func:`vivjax._solvers.verlet.highest_frequency_bound`: a stiffness-proportional
    beta damps the axial modes at beta omega^2 and shortens the step accordingly."""
    omega_t = transverse_frequency_bound(model, position, tension_factor, t)
    if model.structural_damping is None:
        bound = safety * 2.0 / omega_t
    else:
        gamma = structural_rate_bound(model, highest_frequency_bound(model))
        bound = safety * stable_step_limit(omega_t, gamma)
    return jnp.minimum(bound, max_step)
