"""Velocity Verlet for the lumped-mass state: one right-hand side per step.

The riser's equations are second order, dr/dt = v, M(r) dv/dt = F(t, r, v, w), plus the
lift models' first-order states dw/dt = g. Kick-drift-kick velocity Verlet (Swope et al.,
J. Chem. Phys. 76, 637, 1982) with the force evaluated once per step:

    v_h     = v_n + dt/2 a_n                      (kick)
    r_{n+1} = r_n + dt v_h                        (drift)
    a_{n+1}, g_{n+1} = f(t_{n+1}, r_{n+1}, v_n + dt a_n, w_n + dt g_n)
    v_{n+1} = v_h + dt/2 a_{n+1}                  (kick)
    w_{n+1} = w_n + dt/2 (g_n + g_{n+1})          (Heun)

The soil states of a soil seabed (``State.soil``) and the in-line VIV states
(``State.inline``) take the same Heun step.

A lift model with a stiff part J (the wake oscillator: its own frequency and its van der
Pol damping, which grows as q^2) has it taken implicitly in the lift update instead: the
predictor w_n + dt (I - dt J_n)^-1 g_n and the trapezoidal corrector of
:func:`vivjax._physics.lift.lift_corrector`, still one force evaluation per step.

The forces depend on v (drag, damping) and the end acceleration needs v_{n+1}, which is
only known after the evaluation: it is predicted as v_n + dt a_n, and the evaluation is
reused as a_{n+1} for the next step (first same as last). The prediction error is O(dt^2)
and enters the velocity multiplied by dt/2, so the scheme stays second order. Without
velocity-dependent forces it is exactly velocity Verlet: symplectic, time reversible, with
bounded energy error.

Stability (linear): undamped, omega_max dt < 2, where omega_max is the highest natural
frequency of the discretised riser. With a damping rate gamma (x'' + gamma x' + omega^2 x
= 0) the amplification matrix of the scheme on (x, v, a) has spectral radius at most 1
for dt <= 2 / (sqrt(omega^2 + gamma^2) + gamma): the predicted velocity v_n + dt a_n makes
the damping explicit, so it lowers the limit (to 0.83 / omega at gamma = omega, a damping
ratio of 0.5). :func:`stable_time_step` takes omega and gamma from upper bounds
(Gershgorin's theorem on M^-1 K and M^-1 C) of the section properties. Explicit
Runge-Kutta methods take 4 (RK4) to 6 (Dopri5) evaluations per step for a stability bound
of about 2.8-3.3 / omega_max, so Verlet needs 3-4 times fewer evaluations per simulated
second on a stability-bound riser.
Dense output between steps: cubic Hermite from the states and rates at the step ends.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import diffrax
import jax
import jax.numpy as jnp
from jaxtyping import Array

from vivjax._model import Model
from vivjax._physics.damping import structural_rate_bound
from vivjax._physics.dynamics import State, rates_and_lift_stiffness
from vivjax._physics.lift import lift_corrector, lift_predictor
from vivjax._physics.stencils import to_nodes
from vivjax._physics.structure import joint_stiffness

# diffrax.RESULTS.successful: an equinox Enumeration member, which the checker sees as a str
_Result = Any


def _axpy(a, x, y):
    return jax.tree_util.tree_map(lambda xi, yi: a * xi + yi, x, y)


class VelocityVerlet(diffrax.AbstractSolver):
    """Kick-drift-kick velocity Verlet for a :class:`vivjax._physics.dynamics.State`
    (constant step, no error estimate: use it with ``diffrax.ConstantStepSize``)."""

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar[Callable[..., diffrax.AbstractLocalInterpolation]] = (
        diffrax.ThirdOrderHermitePolynomialInterpolation
    )

    def order(self, terms) -> int:
        return 2

    def init(self, terms, t0, t1, y0: State, args) -> tuple[State, Array | None]:
        return _rates(terms, t0, y0, args)

    def step(
        self, terms, t0, t1, y0: State, args, solver_state, made_jump
    ) -> tuple[State, None, dict[str, Any], tuple[State, Array | None], _Result]:
        f0, j0 = solver_state
        if made_jump is not False:  # a discontinuity at t0: the stored rates are stale
            fresh = _rates(terms, t0, y0, args)
            f0, j0 = jax.tree_util.tree_map(
                lambda a, b: jnp.where(made_jump, a, b), fresh, (f0, j0)
            )
        dt = t1 - t0
        a0, g0 = f0.velocity, f0.lift
        v_half = y0.velocity + 0.5 * dt * a0
        r1 = y0.position + dt * v_half
        w_pred = lift_predictor(y0.lift, g0, j0, dt)
        # soil states (State.soil, None without a soil seabed): Heun, as the lift states
        s_pred = _axpy(dt, f0.soil, y0.soil)
        i_pred = _axpy(dt, f0.inline, y0.inline)  # in-line VIV states: Heun too
        predicted = State(
            position=r1, velocity=v_half + 0.5 * dt * a0, lift=w_pred, soil=s_pred, inline=i_pred
        )
        f1, j1 = _rates(terms, t1, predicted, args)
        y1 = State(
            position=r1,
            velocity=v_half + 0.5 * dt * f1.velocity,
            lift=lift_corrector(y0.lift, w_pred, g0, f1.lift, j1, dt),
            soil=_axpy(0.5 * dt, _axpy(1.0, f0.soil, f1.soil), y0.soil),
            inline=_axpy(0.5 * dt, _axpy(1.0, f0.inline, f1.inline), y0.inline),
        )
        k0 = State(
            position=dt * y0.velocity,
            velocity=dt * a0,
            lift=dt * g0,
            soil=None if f0.soil is None else dt * f0.soil,
            inline=None if f0.inline is None else dt * f0.inline,
        )
        k1 = State(
            position=dt * y1.velocity,
            velocity=dt * f1.velocity,
            lift=dt * f1.lift,
            soil=None if f1.soil is None else dt * f1.soil,
            inline=None if f1.inline is None else dt * f1.inline,
        )
        dense_info = dict(y0=y0, y1=y1, k0=k0, k1=k1)
        return y1, None, dense_info, (f1, j1), diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args) -> State:
        return terms.vf(t0, y0, args)


def _rates(terms, t, y: State, args):
    """The rates of y and the lift model's stiff part (None without one). For a lift model
    with a stiff part (``args`` the :class:`vivjax._model.Model`) both come from
    :func:`vivjax._physics.dynamics.rates_and_lift_stiffness`, one flow evaluation, behind
    the same barriers as :func:`vivjax._solvers.fixed_step.rhs_term`; otherwise from the
    term."""
    lift_model = getattr(args, "lift_model", None)
    if not getattr(lift_model, "has_stiff_part", False):
        return terms.vf(t, y, args), None
    barrier = jax.lax.optimization_barrier
    return barrier(rates_and_lift_stiffness(t, barrier(y), args))


def frequency_bound(model: Model, segment_stiffness) -> Array:
    """Gershgorin bound (rad/s) on the highest frequency of M^-1 K per node, with
    ``segment_stiffness`` (N/m per segment) acting between the two end nodes of each
    segment, plus bending, seabed and elastic supports (see
    :func:`highest_frequency_bound`); structure and contents mass only."""
    sec, fl = model.section, model.fluid
    l0 = sec.length
    mass = to_nodes((sec.mass_per_length + fl.density * sec.inner_area) * l0)
    # 2 (k_left + k_right): to_nodes halves, so 4 x
    k_node = 4.0 * to_nodes(segment_stiffness)
    k_bend = 16.0 * jnp.max(joint_stiffness(model), initial=0.0) / jnp.min(l0) ** 2
    k_sea = model.environment.seabed.stiffness * to_nodes(l0)
    k_sup = jnp.max(model.boundary.support_stiffness, axis=-1)
    return jnp.sqrt(jnp.max((k_node + k_bend + k_sea + k_sup) / mass))


def highest_frequency_bound(model: Model) -> Array:
    """Upper bound (rad/s) on the highest natural frequency of the discretised riser.

    Gershgorin's theorem on M^-1 K per node, with the structural and contents mass only
    (added mass lowers the transverse frequencies, so leaving it out keeps the bound):
    axial springs EA / l0 give 2 (k_left + k_right) / m_i, bending joints k_j = EI / l0
    give (1 + 2 + 1)^2 k_j / l0^2 = 16 k_j / l0^2 over the three joints a node touches
    (the -1 2 -1 curvature stencil applied twice), the seabed k_s (contact length) and
    the elastic supports their stiffness. A tension T adds 4 T / l0 per node (the string
    stencil) and is taken at the axial force of a 1% strain.
    """
    ea_over_l0 = model.section.axial_stiffness / model.section.length
    return frequency_bound(model, 1.01 * ea_over_l0)


def damping_rate_bound(model: Model) -> Array:
    """Upper bound (1/s) on the damping rates of M^-1 C per node (Gershgorin, structure and
    contents mass only, as :func:`highest_frequency_bound`): the axial dampers C / l0 (N s/m,
    C the coefficient of the strain rate) of the two adjacent segments
    2 (C_left + C_right) / (l0 m_i), the joints' rotational dampers
    c_j (N m s) 16 c_j / l0^2 and the supports' dampers; plus the modal and Rayleigh
    damping's alpha + 2 zeta omega + beta omega^2 at omega = :func:`highest_frequency_bound`
    (:func:`vivjax._physics.damping.structural_rate_bound`; the eigenvalues of M^-1 C of
    that part, which needs no assembled matrix). Zero for an undamped riser. The
    seabed's contact damper is left out: it acts only on the nodes in contact, and counting
    it everywhere would shorten the step of every light riser; a heavily damped stiff
    seabed may need a smaller ``simulation.time_step``."""
    sec, fl = model.section, model.fluid
    l0 = sec.length
    mass = to_nodes((sec.mass_per_length + fl.density * sec.inner_area) * l0)
    c_node = 4.0 * to_nodes(sec.axial_damping / l0)
    c_bend = 16.0 * jnp.max(sec.bending_damping, initial=0.0) / jnp.min(l0) ** 2
    c_sup = jnp.max(model.boundary.support_damping, axis=-1)
    element = jnp.max((c_node + c_bend + c_sup) / mass)
    if model.structural_damping is None:
        return element
    return element + structural_rate_bound(model, highest_frequency_bound(model))


def stable_step_limit(omega, gamma) -> Array:
    """The largest stable step 2 / (sqrt(omega^2 + gamma^2) + gamma) (s) of the scheme on
    x'' + gamma x' + omega^2 x = 0 (module docstring); 2 / omega undamped."""
    return 2.0 / (jnp.sqrt(omega**2 + gamma**2) + gamma)


def stable_time_step(model: Model, safety: float = 0.9) -> Array:
    """``safety`` x :func:`stable_step_limit` of :func:`highest_frequency_bound` and
    :func:`damping_rate_bound` (s, a traceable scalar): the step :class:`VelocityVerlet`
    runs at by default.

    On the seed riser at 50 segments without damping this is 0.9 x 12.8 ms."""
    return safety * stable_step_limit(highest_frequency_bound(model), damping_rate_bound(model))
