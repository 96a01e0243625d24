"""Time integration with diffrax, in compiled chunks driven from Python.

:func:`solve_dynamics` is the pure, jittable, differentiable core: one ``diffeqsolve``
from a state at ``t0`` with outputs at the times ``ts``. :func:`simulate` drives a long run
as a sequence of chunks of ``chunk_outputs`` saved states each: one compiled function
serves every chunk (times are arguments, shapes fixed), a progress bar and the HDF5 file
are updated between chunks, and no host callback sits inside the compiled code, so JAX's
persistent compilation cache applies (docs/theory.md, "Time integration"). The default
step cap per chunk scales with the chunk's duration over the axial wave time step
l0 sqrt(m / EA), so a long run of a stiff line does not stop at an arbitrary cap. The
constant-step solvers (``verlet``, ``imex``) run each chunk through
:func:`vivjax._solvers.fixed_step.integrate_fixed_step`, the same solvers' steps in a lean
scan without diffrax's controller and save bookkeeping.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax._errors import RunError, UserError
from vivjax._model import Model, check_switches
from vivjax._physics.dynamics import State
from vivjax._physics.seabed import initial_soil_state
from vivjax._precision import require_x64
from vivjax._progress import progress_bar
from vivjax._solvers.fixed_step import FIXED_STEP_SOLVERS, integrate_fixed_step, rhs_term
from vivjax._solvers.imex import IMEXNewmark
from vivjax._solvers.imex import default_time_step as imex_time_step
from vivjax._solvers.verlet import VelocityVerlet, stable_time_step

CONSTANT_STEP_SOLVERS = tuple(FIXED_STEP_SOLVERS)  # ("verlet", "imex")
#: The solver types that always run at a constant step (the lean loop of
#: :mod:`vivjax._solvers.fixed_step`).
CONSTANT_STEP_TYPES = (VelocityVerlet, IMEXNewmark)

#: Solver names (the ``simulation.solver`` values) and their classes.
SOLVERS: dict[str, type[diffrax.AbstractSolver]] = {
    "verlet": VelocityVerlet,
    "imex": IMEXNewmark,
    "dopri5": diffrax.Dopri5,
    "tsit5": diffrax.Tsit5,
    "dopri8": diffrax.Dopri8,
    "heun": diffrax.Heun,
    "bosh3": diffrax.Bosh3,
    "kvaerno5": diffrax.Kvaerno5,
}


def resolve_solver(solver: str | diffrax.AbstractSolver) -> diffrax.AbstractSolver:
    """The solver object of ``solver``: a name of :data:`SOLVERS` gives a new instance of
    its class, a diffrax solver object is returned as it is. Raises ``ValueError`` naming
    the allowed names for another string."""
    if isinstance(solver, diffrax.AbstractSolver):
        return solver
    if solver not in SOLVERS:
        raise ValueError(f"solver = {solver!r}: allowed are {', '.join(SOLVERS)}")
    return SOLVERS[solver]()


def solver_name(solver: str | diffrax.AbstractSolver) -> str:
    """The name of a solver in :data:`SOLVERS` (for messages and the fixed-step loop): the
    name itself, or the name of a solver object's class (or of the class it derives
    from); the class name for a solver object of another class."""
    if isinstance(solver, str):
        return solver
    for name, cls in SOLVERS.items():
        if type(solver) is cls:
            return name
    for name, cls in SOLVERS.items():
        if isinstance(solver, cls):
            return name
    return type(solver).__name__


def is_constant_step(solver: str | diffrax.AbstractSolver) -> bool:
    """Whether ``solver`` always runs at a constant step (:data:`CONSTANT_STEP_TYPES`)."""
    return isinstance(resolve_solver(solver), CONSTANT_STEP_TYPES)


class StepSizeError(UserError, ValueError):
    """A constant time step the chosen solver cannot run stably."""


class SimulationError(RunError, RuntimeError):
    """The time integration failed (step cap reached, non-finite state, ...); ``time`` is
    the last simulated time whose state is kept."""

    def __init__(self, message: str, time: float | None = None):
        super().__init__(message)
        self.time = time


def _finite_prefix(ys: State, take: int) -> int:
    """How many of the first ``take`` saved states are finite throughout."""
    finite = np.all(np.isfinite(np.asarray(ys.position)[:take]), axis=(1, 2))
    finite &= np.all(np.isfinite(np.asarray(ys.velocity)[:take]), axis=(1, 2))
    bad = np.flatnonzero(~finite)
    return int(bad[0]) if bad.size else take


def _failure_message(model, ys, n_good, ts, t0, solver, nsteps, max_steps, step) -> str:
    """Where and when the integration failed, and the likely causes."""
    t_from = float(t0 if n_good == 0 else ts[n_good - 1])
    position = np.asarray(ys.position)
    where = ""
    if n_good < position.shape[0] and not np.all(np.isfinite(position[n_good])):
        node = int(np.flatnonzero(~np.all(np.isfinite(position[n_good]), axis=-1))[0])
        s = float(np.asarray(model.arc_length)[node])
        where = f" first at node {node} (arc length {s:.4g} m)"
        t_to = float(ts[n_good])
    else:
        t_to = float(ts[-1])
    causes = []
    if step is not None:
        causes.append(
            f"the constant step {step:.4g} s is too large for the axial stiffness "
            "(lower simulation.time_step)"
        )
    else:
        causes.append(
            f"the step budget ran out after {int(nsteps)} steps (raise "
            f"simulation.max_steps = {max_steps}, or loosen rtol/atol)"
        )
    if model.section.tension_only:
        causes.append("compression of a tension-only segment")
    causes.append("a seabed too stiff for the step")
    return (
        f"time integration failed between t = {t_from:g} s and {t_to:g} s{where} "
        f"({solver}); likely causes: " + "; ".join(causes) + ". The outputs up to "
        f"t = {t_from:g} s are kept."
    )


def initial_state(model: Model, position) -> State:
    """A state at rest at ``position`` (nodes, 3) with the lift model's initial states
    and, for a soil seabed, the soil states of a monotonic penetration to ``position``
    (:func:`vivjax._physics.seabed.initial_soil_state`), and for an in-line VIV model its
    states at rest (:meth:`vivjax._physics.inline.InlineVIV.initial_state`)."""
    position = jnp.asarray(position)
    return State(
        position=position,
        velocity=jnp.zeros_like(position),
        lift=model.lift_model.initial_state(model.n_segments),
        soil=initial_soil_state(model, position),
        inline=None if model.inline is None else model.inline.initial_state(model.n_segments),
    )


def axial_time_step(model: Model) -> float:
    """l0 sqrt(m / EA) of the stiffest segment (s): the explicit-step scale."""
    sec = model.section
    m = sec.mass_per_length + model.fluid.density * sec.inner_area
    return float(jnp.min(sec.length * jnp.sqrt(m / sec.axial_stiffness)))


def default_max_steps(model: Model, duration: float) -> int:
    return int(20.0 * duration / axial_time_step(model)) + 1000


def solve_dynamics(
    model: Model,
    y0: State,
    t0,
    t1,
    ts,
    *,
    solver: str | diffrax.AbstractSolver = "dopri5",
    rtol: float = 1e-6,
    atol: float = 1e-8,
    max_steps: int = 100_000,
    dt0=None,
    constant_step: bool = False,
    adjoint: diffrax.AbstractAdjoint | None = None,
    throw: bool = True,
) -> diffrax.Solution:
    """Integrate from ``y0`` at ``t0`` to ``t1``, saving at ``ts``. Jittable and
    differentiable (``RecursiveCheckpointAdjoint`` by default, memory bounded by
    ``max_steps``). ``solver`` is a diffrax solver or its name (see :data:`SOLVERS`,
    :func:`resolve_solver`); implicit solvers (``kvaerno5``) use a PID controller too.
    ``constant_step`` (or ``rtol = 0``) with ``dt0`` gives a constant step ``dt0``.
    ``verlet`` and ``imex`` always run at a constant step: ``dt0``, by default
    :func:`vivjax._solvers.verlet.stable_time_step` and
    :func:`vivjax._solvers.imex.default_time_step` (rtol and atol unused)."""
    term = rhs_term()
    method = resolve_solver(solver)
    controller: diffrax.AbstractStepSizeController
    if isinstance(method, CONSTANT_STEP_TYPES):
        controller = diffrax.ConstantStepSize()
        if dt0 is None:
            dt0 = (
                stable_time_step(model)
                if isinstance(method, VelocityVerlet)
                else imex_time_step(model, y0.position, t0)
            )
    elif (constant_step or rtol == 0) and dt0 is not None:
        controller = diffrax.ConstantStepSize()
    else:
        controller = diffrax.PIDController(rtol=rtol, atol=atol)
    return diffrax.diffeqsolve(
        term,
        method,
        t0=t0,
        t1=t1,
        dt0=dt0,
        y0=y0,
        args=model,
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=controller,
        max_steps=max_steps,
        adjoint=adjoint if adjoint is not None else diffrax.RecursiveCheckpointAdjoint(),
        throw=throw,
    )


@eqx.filter_jit
def _chunk(model, y0, t0, t1, ts, solver: diffrax.AbstractSolver, rtol, atol, max_steps, dt0):
    sol = solve_dynamics(
        model,
        y0,
        t0,
        t1,
        ts,
        solver=solver,
        rtol=rtol,
        atol=atol,
        max_steps=max_steps,
        dt0=dt0,
        constant_step=dt0 is not None,
        throw=False,
    )
    return sol.ys, sol.result == diffrax.RESULTS.successful, sol.stats["num_steps"]


@eqx.filter_jit
def _fixed_chunk(model, y0, t0, dt, n_outputs, steps_per_output, solver: str):
    ys = integrate_fixed_step(model, y0, t0, dt, n_outputs, steps_per_output, solver)
    return ys, jnp.all(jnp.isfinite(ys.position), axis=(1, 2))


# the default steps as one compiled program each (traced, not op by op: one dispatch,
# and a program the persistent compilation cache keeps)
_stable_time_step = eqx.filter_jit(stable_time_step)
_imex_time_step = eqx.filter_jit(imex_time_step)


@dataclass
class Trajectory:
    time: np.ndarray  # (nt,)
    position: np.ndarray  # (nt, nodes, 3)
    velocity: np.ndarray
    lift: np.ndarray  # (nt, segments, n)
    steps: int


def simulate(
    model: Model,
    y0: State,
    duration: float,
    output_interval: float,
    *,
    solver: str | diffrax.AbstractSolver = "dopri5",
    rtol: float = 1e-6,
    atol: float = 1e-8,
    max_steps: int | None = None,
    time_step: float | None = None,
    step_position=None,
    chunk_outputs: int = 50,
    t_start: float = 0.0,
    start_index: int = 0,
    on_chunk: Callable | None = None,
    progress: bool | None = None,
) -> Trajectory:
    """Run from ``y0`` for ``duration`` seconds, saving every ``output_interval``;
    ``on_chunk(times, states, steps)`` is called after each chunk (to stream results to a
    file) with the chunk's solver steps.

    Output k (1-based) is at ``t_start + (start_index + k) * output_interval``, and the state
    ``y0`` is the one at output ``start_index``: a resumed run passes the index of its
    checkpoint, so its times and chunk boundaries are bit-for-bit those of an uninterrupted
    run. ``solver`` is a name of :data:`SOLVERS` or a solver object (:func:`resolve_solver`).
    ``time_step`` runs the solver at that constant step; ``verlet`` and ``imex`` always
    run at a constant step, by default :func:`vivjax._solvers.verlet.stable_time_step` or
    :func:`vivjax._solvers.imex.default_time_step`, rounded down so that a whole number of
    steps fits in ``output_interval`` (outputs fall on step ends); ``imex``'s is computed at
    ``step_position`` (default ``y0.position``) with the ends at ``t_start``, so a resumed
    run that passes the run's initial position takes the same step. Raises
    :class:`SimulationError` if a chunk fails."""
    require_x64()
    check_switches(model)
    method = resolve_solver(solver)
    name = solver_name(method)
    constant = isinstance(method, CONSTANT_STEP_TYPES)
    n_out = int(round(duration / output_interval))
    if n_out < 1:
        raise ValueError("duration must be at least one output_interval")
    # chunks are counted from output 0 of the whole run, so a resumed run has the same
    # chunk boundaries (and compiled shapes) as an uninterrupted one
    chunk = min(chunk_outputs, start_index + n_out)
    t_end = t_start + (start_index + n_out) * output_interval
    dt0 = None
    if constant or time_step is not None:
        if time_step is not None:
            step = float(time_step)
            if isinstance(method, VelocityVerlet):
                limit = float(_stable_time_step(model, safety=1.0))
                if step > limit:
                    raise StepSizeError(
                        f"simulation.time_step = {step:.6g} s: above velocity Verlet's "
                        f"stability limit 2 / omega_max = {limit:.6g} s for this riser; use "
                        f"at most {limit:.6g} s (the default is 0.9 of it), or solver = "
                        "'imex' for larger steps"
                    )
        elif isinstance(method, VelocityVerlet):
            step = float(_stable_time_step(model))
        else:
            at = y0.position if step_position is None else step_position
            step = float(_imex_time_step(model, jnp.asarray(at), jnp.asarray(t_start)))
        if constant:
            per_output = int(np.ceil(output_interval / step * (1 - 1e-12)))
            step = output_interval / per_output
        dt0 = jnp.asarray(step)
    if max_steps is None:
        max_steps = default_max_steps(model, chunk * output_interval)
        if dt0 is not None:  # a constant step takes exactly this many
            max_steps = max(max_steps, int(np.ceil(chunk * output_interval / step)) + 10)
    times, pos, vel, lift = [], [], [], []
    steps = 0
    y = y0
    done = 0
    bar = progress_bar(
        start_index + n_out,
        "simulate",
        "outputs",
        progress,
        seconds_per_unit=output_interval,
        initial=start_index,
    )
    while done < n_out:
        first = start_index + done
        t0 = t_start + first * output_interval
        k = np.arange(1, chunk + 1)
        ts_np = np.minimum(t_start + (first + k) * output_interval, t_end)
        t1 = float(ts_np[-1])
        # the chunk ends on a multiple of `chunk` outputs of the whole run
        take = min(chunk - first % chunk, n_out - done)
        if constant:
            # the lean loop (vivjax._solvers.fixed_step); a last, shorter chunk runs the full chunk
            # (one compiled function) and keeps its first outputs
            ys, finite = _fixed_chunk(model, y, jnp.asarray(t0), dt0, chunk, per_output, name)
            ok = bool(jnp.all(finite[:take]))
            nsteps = take * per_output
        else:
            ys, ok, nsteps = _chunk(
                model,
                y,
                jnp.asarray(t0),
                jnp.asarray(t1),
                jnp.asarray(ts_np),
                method,
                rtol,
                atol,
                max_steps,
                dt0,
            )
            ok = bool(ok) and bool(jnp.all(jnp.isfinite(ys.position)))
        if not ok:
            n_good = _finite_prefix(ys, take)
            if n_good and on_chunk is not None:
                on_chunk(
                    ts_np[:n_good],
                    jax.tree_util.tree_map(lambda a, n=n_good: np.asarray(a)[:n], ys),
                    int(nsteps),
                )
            raise SimulationError(
                _failure_message(
                    model,
                    ys,
                    n_good,
                    ts_np,
                    t0,
                    name,
                    nsteps,
                    max_steps,
                    step if dt0 is not None else None,
                ),
                time=float(t0 if not n_good else ts_np[n_good - 1]),
            )
        steps += int(nsteps)
        chunk_states = jax.tree_util.tree_map(lambda a, n=take: np.asarray(a)[:n], ys)
        if on_chunk is not None:
            on_chunk(ts_np[:take], chunk_states, int(nsteps))
        times.append(ts_np[:take])
        pos.append(chunk_states.position)
        vel.append(chunk_states.velocity)
        lift.append(chunk_states.lift)
        y = jax.tree_util.tree_map(lambda a, n=take: a[n - 1], ys)
        done += take
        bar.update(take)
    bar.close()
    return Trajectory(
        time=np.concatenate(times),
        position=np.concatenate(pos),
        velocity=np.concatenate(vel),
        lift=np.concatenate(lift),
        steps=steps,
    )
