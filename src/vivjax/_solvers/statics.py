"""Static equilibrium: F(r) = 0 on the free degrees of freedom, at rest, at time t = 0.

Method (docs/theory.md, "Statics"; Newton from a straight chord can diverge, hence the
catenary start):

1. Start from an inextensible catenary in the vertical plane through the two ends,
   with a grounded part on the seabed when the lower end lies on it
   (:func:`catenary_guess`); a taut, weightless or free-ended line starts straight. A
   cable (tension-only, or no bending stiffness) starts from the discrete elastic
   catenary instead (:func:`_funicular`), whose segments are all taut: on the continuous
   curve every chord is shorter than its segment, so every tension-only segment would
   start slack (and any other in compression).
2. Newton's method with the Jacobian by forward-mode autodiff (dense, the system is small)
   and damping by Deuflhard's natural monotonicity test, inside one jitted
   ``lax.while_loop``. In the Jacobian only, a slack tension-only segment is given the
   stiffness of a segment at a tension of the order of the line's weight
   (:func:`_slack_springs`), so that a slack start does not make the system singular.
3. If that does not converge, continuation: the external loads (gravity, buoyancy,
   current drag, point loads) are stepped up in 8 and 32 increments, each solved by
   Newton from the previous equilibrium; then the same with a damped Newton.

Convergence: max |F_free| <= tolerance * force scale, the scale being the largest node
load or segment tension. A solve that fails raises :class:`StaticsError` with the residual.
The current is evaluated at t = 0, so a ramped current starts from the still-water state.
Seabed friction does not act at rest (the regularised law gives zero friction at zero
velocity): the grounded part is in frictionless equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array
from scipy.optimize import brentq, fsolve

from vivjax._errors import RunError
from vivjax._model import Model, check_switches
from vivjax._physics.dynamics import (
    apply_constraints,
    external_forces,
    internal_forces,
    node_forces,
)
from vivjax._physics.lift import NoLift
from vivjax._physics.stencils import differences, node_differences
from vivjax._physics.structure import axial_strain, pressure_tension, wall_tension
from vivjax._precision import require_x64


class StaticsError(RunError, RuntimeError):
    """The static solver did not converge."""


@dataclass(frozen=True)
class StaticSolution:
    position: np.ndarray  # (nodes, 3)
    residual: float  # max |F_free| / force scale
    iterations: int
    load_steps: int


def _still_model(model: Model) -> Model:
    return eqx.tree_at(lambda m: m.lift_model, model, NoLift())


def _apparent_weight(model: Model) -> float:
    sec, fl, env = model.section, model.fluid, model.environment
    mass = np.asarray(sec.mass_per_length + fl.density * sec.inner_area)
    disp = float(env.water_density) * np.asarray(sec.outer_area)
    return float(np.mean(mass - disp)) * float(env.gravity)


def _catenary_profile(span, rise, length, on_seabed):
    """Inextensible catenary from (0, 0) to (span, rise), rise >= 0, sagging downwards.

    Returns a function s -> (x, z) of arc length from the lower end, or None if the line
    is taut or the geometry is degenerate.
    """
    chord = np.hypot(span, rise)
    if span <= 1e-9 * length or chord >= length * (1.0 - 1e-9):
        return None
    k = np.sqrt(length**2 - rise**2)

    def f(a):
        return 2.0 * a * np.sinh(span / (2.0 * a)) - k

    lo, hi = span * 1e-3, span * 1e6
    while f(lo) == np.inf or np.isnan(f(lo)):
        lo *= 2.0
    a = brentq(f, lo, hi, xtol=1e-12 * span)
    xv = span / 2.0 - a * np.arctanh(rise / length)
    if on_seabed and xv > 0:
        # grounded part from the anchor, then a catenary with zero slope at touchdown
        def g(aa):
            ls = np.sqrt(rise**2 + 2.0 * aa * rise)
            return length - ls + aa * np.arccosh(1.0 + rise / aa) - span

        lo, hi = 1e-9 * length, 1e9 * length
        if g(lo) < 0 < g(hi):
            a = brentq(g, lo, hi, xtol=1e-12 * length)
            grounded = length - np.sqrt(rise**2 + 2.0 * a * rise)

            def shape(s):
                x = np.where(s < grounded, s, 0.0)
                ss = np.maximum(s - grounded, 0.0)
                xs = a * np.arcsinh(ss / a)
                return np.where(s < grounded, x, grounded + xs), a * (np.cosh(xs / a) - 1.0)

            return shape
    s0 = a * np.sinh(-xv / a)

    def shape(s):
        x = xv + a * np.arcsinh(s / a + s0 / a)
        return x, a * np.cosh((x - xv) / a) - a * np.cosh(xv / a)

    return shape


@eqx.filter_jit
def _loads_at_rest(model: Model, r):
    """External node loads at rest and t = 0 (N) and the pressure part T_e - T_w (N)."""
    ls = model.lift_model.initial_state(model.n_segments)
    ext, _, _ = external_forces(model, 0.0, r, jnp.zeros_like(r), ls)
    return ext, pressure_tension(model, r)


def _funicular(model: Model, r_shape: np.ndarray, ground: int) -> np.ndarray | None:
    """Discrete elastic catenary (funicular polygon) between the fixed ends of ``r_shape``.

    The exact equilibrium of a chain of straight elastic segments without bending under
    the node loads f_i of :func:`external_forces` evaluated on ``r_shape``: segment j pulls
    node j with P_j = P_0 - sum_{i=1..j} f_i, has the effective tension T_j = |P_j|, the
    wall strain eps_j = (T_j - (T_e - T_w)_j) / EA_j and the vector
    l0_j (1 + eps_j) P_j / T_j. ``ground`` = +1 (-1) puts a frictionless grounded part at
    the bottom (top) end: P_j,z = max(P_j,z, 0) (min), so the seabed carries the weight of
    the flat part. P_0 is solved for so that the segments reach the other end. Every
    segment is taut, so the Newton system starts with the axial and geometric stiffness of
    every segment. Returns None if no P_0 is found.
    """
    ext, tp = _loads_at_rest(model, jnp.asarray(r_shape))
    ext = np.asarray(ext, dtype=float)
    tp = np.broadcast_to(np.asarray(tp, dtype=float), (model.n_segments,))
    sec = model.section
    l0 = np.broadcast_to(np.asarray(sec.length, dtype=float), (model.n_segments,))
    ea = np.broadcast_to(np.asarray(sec.axial_stiffness, dtype=float), (model.n_segments,))
    r = np.asarray(r_shape, dtype=float)
    cum = np.concatenate([np.zeros((1, 3)), np.cumsum(ext[1:-1], axis=0)])
    chord = r[-1] - r[0]
    length = float(np.sum(l0))
    load = max(float(np.sum(np.linalg.norm(ext[1:-1], axis=-1))), 1e-300)

    def vectors(p0):
        pull = p0 * load - cum
        if ground > 0:
            pull[:, 2] = np.maximum(pull[:, 2], 0.0)
        elif ground < 0:
            pull[:, 2] = np.minimum(pull[:, 2], 0.0)
        tension = np.maximum(np.linalg.norm(pull, axis=-1), 1e-300)
        stretch = 1.0 + (tension - tp) / ea
        return (l0 * stretch / tension)[:, None] * pull, tension

    def misfit(p0):
        d, _ = vectors(p0)
        return (np.sum(d, axis=0) - chord) / length

    d0 = r[1] - r[0]
    t0 = d0 / max(float(np.linalg.norm(d0)), 1e-300)
    for scale in (1.0, 0.3, 3.0, 0.1, 10.0, 0.03, 30.0):
        p0, _, ok, _ = fsolve(misfit, scale * t0, xtol=1e-13, full_output=True)
        # round-off out of the plane of loads and chord stays out of the guess
        p0 = np.where(np.abs(p0) <= 1e-14 * np.max(np.abs(p0)), 0.0, p0)
        if ok == 1 and np.max(np.abs(misfit(p0))) <= 1e-12:
            d, tension = vectors(p0)
            if np.all(tension > 0):
                out = r.copy()
                out[1:] = r[0] + np.cumsum(d, axis=0)
                out[-1] = r[-1]
                return out
    return None


def catenary_guess(model: Model, r0: np.ndarray) -> np.ndarray:
    """Initial shape for the Newton solve (see the module docstring)."""
    r0 = np.asarray(r0, dtype=float)
    fixed = np.asarray(model.boundary.fixed)
    if not (fixed[0].all() and fixed[-1].all()):
        return r0
    w = _apparent_weight(model)
    if w == 0.0:
        return r0
    s = np.asarray(model.arc_length)
    length = s[-1]
    a, b = r0[0], r0[-1]
    sign = 1.0 if w > 0 else -1.0  # buoyant lines sag upwards: mirror z
    za, zb = sign * a[2], sign * b[2]
    low, high, s_low = (a, b, s) if za <= zb else (b, a, length - s)
    horiz = high[:2] - low[:2]
    span = float(np.linalg.norm(horiz))
    rise = abs(zb - za)
    depth = float(model.environment.water_depth)
    on_seabed = w > 0 and abs(low[2] + depth) <= 1e-6 * max(depth, 1.0)
    shape = _catenary_profile(span, rise, length, on_seabed)
    if shape is None:
        return r0
    e = horiz / span
    x, z = shape(s_low)
    out = np.empty_like(r0)
    out[:, :2] = low[:2] + x[:, None] * e
    out[:, 2] = low[2] + sign * z
    sec = model.section
    if sec.tension_only or not np.any(np.asarray(sec.bending_stiffness) > 0):
        # a cable: its nodes on the continuous curve make every chord shorter than its
        # segment, hence slack (tension-only) or compressed; start from the discrete
        # equilibrium instead, loads taken on the curve
        ground = (1 if za <= zb else -1) if on_seabed else 0
        polygon = _funicular(model, out, ground)
        if polygon is not None:
            return polygon
    return out


def _free_index(model: Model):
    return np.flatnonzero(~np.asarray(model.boundary.fixed).reshape(-1))


def _force_scale(model: Model, r):
    z = jnp.zeros_like(r)
    ls = model.lift_model.initial_state(model.n_segments)
    ext, _, _ = external_forces(model, 0.0, r, z, ls)
    tension = wall_tension(model, r, z) + pressure_tension(model, r)
    scale = jnp.maximum(jnp.max(jnp.abs(ext)), jnp.max(jnp.abs(tension)))
    return jnp.maximum(scale, 1e-12)


_LINE_SEARCH = 2.0 ** -np.arange(8)  # step fractions tried at once (vmapped)
_STEP_TOL = 1e-11  # a Newton step below this fraction of the riser length is round-off
_STALL_RATIO = 1e-4  # ... and counts as converged when the residual ratio is below this


#: the weak diagonal spring of the Newton system, relative to its largest stiffness
_JACOBIAN_SHIFT = 1.0e-10


def _slack_springs(model: Model, r_start, load_factor):
    """The Jacobian's stand-in for slack tension-only segments, or None for other sections.

    A slack segment (eps <= 0) carries nothing and has no stiffness, so a line that starts
    slack (chords shorter than their segments) has a singular Newton system and a step that
    throws its nodes far away. Each slack segment is given, in the Jacobian only, a spring
    of zero rest length between its nodes, p_j = k_j (r_{j+1} - r_j) with k_j = T_s / l0_j:
    the stiffness of a segment at the tension T_s, along and across it. T_s is the sum of
    the magnitudes of the external loads on the free nodes (load factor included), the
    order of the tension that a hanging line carries. The residual is the true one, so the
    equilibrium is unchanged, and the last iterations, with every segment taut, are
    Newton's method on the exact Jacobian.
    """
    if not model.section.tension_only:
        return None
    ext, _ = _loads_at_rest(model, r_start)
    free_node = ~jnp.all(jnp.asarray(model.boundary.fixed), axis=-1)
    t_s = load_factor * jnp.sum(jnp.where(free_node, jnp.linalg.norm(ext, axis=-1), 0.0))

    def springs(r):
        slack = jax.lax.stop_gradient(axial_strain(model, r)) <= 0
        k = jnp.where(slack, t_s / model.section.length, 0.0)
        return node_differences(k[:, None] * differences(r))

    return springs


@eqx.filter_jit
def _newton(model: Model, r_start, free, load_factor, tol, max_iter, damped: bool):
    """Newton's method on the free DOFs. Returns (r, residual ratio, iterations, converged).

    Undamped (``damped=False``), the full step is taken unless it gives a non-finite
    residual (then it is halved). That is what a bending problem needs: the linear step of
    a straight cantilever over-stretches its stiff axial springs, and only the next
    iterations, with the geometric stiffness of that tension, bring it back; any
    monotonicity test refuses that path. Damped, a step fraction a is accepted when the
    simplified Newton correction |J^-1 F(x + a dx)| is at most (1 - a / 2) |dx|
    (Deuflhard's natural monotonicity test, Newton Methods for Nonlinear Problems, 2004,
    sect. 3.3), which measures progress in displacements, not in forces. Trial fractions
    are evaluated at once (vmapped) so the residual is traced only twice.

    Convergence: max |F| <= tol * force scale, or a step below ``_STEP_TOL`` of the length
    with the residual ratio under ``_STALL_RATIO`` (the round-off floor of stiff springs:
    about eps * EA / l0 * |r| in force).
    """
    lift_state = model.lift_model.initial_state(model.n_segments)
    zero = jnp.zeros_like(r_start)
    length = jnp.sum(model.section.length)

    def full(x):
        return r_start.reshape(-1).at[free].set(x).reshape(r_start.shape)

    def residual(x):
        r, v = apply_constraints(model, 0.0, full(x), zero)
        f, _, _ = node_forces(model, 0.0, r, v, lift_state, load_factor, at_rest=True)
        return f.reshape(-1)[free]

    slack_spring = _slack_springs(model, r_start, load_factor)

    def with_aux(x):
        f = residual(x)
        if slack_spring is None:
            return f, f
        # the springs' forces cancel in the value and stay in the derivative
        g = slack_spring(full(x)).reshape(-1)[free]
        return f + (g - jax.lax.stop_gradient(g)), f

    alphas = jnp.asarray(_LINE_SEARCH)

    def converged(rat, step):
        return (rat <= tol) | ((step <= _STEP_TOL * length) & (rat <= _STALL_RATIO))

    def cond(c):
        x, it, rat, step = c
        return ~converged(rat, step) & (it < max_iter) & jnp.all(jnp.isfinite(x))

    def body(c):
        x, it, _, _ = c
        jac, f = jax.jacfwd(with_aux, has_aux=True)(x)
        # a weak spring to the current position on every free DOF (Levenberg-Marquardt
        # style): where the stiffness vanishes (a cable without tension on a frictionless
        # seabed, EI = 0) the system stays regular; the step is changed by a
        # relative 1e-10, the equilibrium not at all
        shift = _JACOBIAN_SHIFT * jnp.max(jnp.abs(jnp.diagonal(jac)))
        lu = jax.scipy.linalg.lu_factor(jac - shift * jnp.eye(jac.shape[0], dtype=jac.dtype))
        dx = -jax.scipy.linalg.lu_solve(lu, f)
        size = jnp.sqrt(jnp.sum(dx * dx))

        def trial(a):
            ft = residual(x + a * dx)
            ok = jnp.all(jnp.isfinite(ft))
            if damped:
                corr = jax.scipy.linalg.lu_solve(lu, ft)
                level = jnp.sqrt(jnp.sum(corr * corr))
                ok = ok & (level <= (1.0 - 0.5 * a) * size)
            return ok, ft

        good, ftrial = jax.vmap(trial)(alphas)
        k = jnp.where(jnp.any(good), jnp.argmax(good), alphas.shape[0] - 1)
        step = alphas[k] * dx
        xn = x + step
        rat = jnp.max(jnp.abs(ftrial[k])) / _force_scale(model, full(xn))
        return xn, it + 1, rat, jnp.max(jnp.abs(step))

    x0 = r_start.reshape(-1)[free]
    init = (x0, jnp.asarray(0), jnp.asarray(jnp.inf), jnp.asarray(jnp.inf))
    x, it, rat, step = jax.lax.while_loop(cond, body, init)
    return full(x), rat, it, converged(rat, step) & jnp.all(jnp.isfinite(x))


def solve_statics(
    model: Model,
    r_initial,
    *,
    tolerance: float = 1e-8,
    max_iterations: int = 200,
    load_steps: int = 1,
    use_catenary_guess: bool = True,
) -> StaticSolution:
    """Static equilibrium of ``model`` starting near ``r_initial`` (nodes, 3).

    Raises :class:`StaticsError` when no load stepping converges.
    """
    require_x64()
    check_switches(model)
    model = _still_model(model)
    free = jnp.asarray(_free_index(model))
    r_initial = np.asarray(r_initial, dtype=float)
    guess = catenary_guess(model, r_initial) if use_catenary_guess else r_initial
    r_fixed, _ = apply_constraints(model, 0.0, jnp.asarray(guess), jnp.zeros_like(guess))
    if free.size == 0:  # every coordinate prescribed (one segment between held ends)
        return StaticSolution(np.asarray(r_fixed), 0.0, 0, 0)
    tol = jnp.asarray(tolerance)
    max_iter = jnp.asarray(max_iterations)
    tried = []
    plans = [
        (load_steps, False),
        (max(load_steps, 8), False),
        (max(load_steps, 32), False),
        (load_steps, True),
        (max(load_steps, 16), True),
        (max(load_steps, 64), True),
    ]
    for steps, damped in dict.fromkeys(plans):
        r = r_fixed
        total = 0
        for k in range(1, steps + 1):
            r, rat, it, ok = _newton(model, r, free, jnp.asarray(k / steps), tol, max_iter, damped)
            total += int(it)
            if not bool(ok):
                break
        rat = float(rat)
        tried.append((steps, damped, rat))
        if bool(ok):
            return StaticSolution(np.asarray(r), rat, total, steps)
    detail = "; ".join(
        f"{s} load step(s){' damped' if d else ''}: residual {r:.3g}" for s, d, r in tried
    )
    raise StaticsError(
        f"static equilibrium not found (tolerance {tolerance:g} of the force scale; {detail}). "
        "Check that the ends can carry the loads (a free end needs bending stiffness or a "
        "support), or raise statics.load_steps / statics.max_iterations."
    )


def static_forces(model: Model, r) -> Array:
    """Node forces at rest (for reactions), with lift switched off."""
    model = _still_model(model)
    z = jnp.zeros_like(r)
    ls = model.lift_model.initial_state(model.n_segments)
    ext, _, _ = external_forces(model, 0.0, r, z, ls)
    return ext + internal_forces(model, r, z, at_rest=True)
