"""How calibration runs are simulated: the solve settings and the solves of one run.

:class:`SolveSettings` holds the time integration of a batch's runs (static under jit);
:func:`solve_states` gives the states of a run at its sample times, optionally with the
warm-up solved apart and outside the gradient (docs/theory.md, gradients through long
oscillatory runs). :func:`solve_status` tells, per run, whether a solve ran out of its
step budget (``SolveSettings.max_steps``) or failed otherwise: the solves run with
``throw=False``, so a failed run shows up as a non-finite loss, and this names the cause.

Imports :mod:`vivjax._model`, :mod:`vivjax._physics.dynamics` and
:mod:`vivjax._solvers.simulate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import diffrax
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool

from vivjax._model import Model
from vivjax._physics.dynamics import State
from vivjax._solvers.simulate import initial_state, solve_dynamics

__all__ = ["SolveSettings", "solve_states", "solve_status"]


@dataclass(frozen=True)
class SolveSettings:
    """How runs are simulated (hashable, static under jit).

    ``kinematic = True`` skips the ODE solve: valid when every degree of freedom is
    prescribed and the lift model has no states (fixed and forced tests without a lift
    model), where the states at each time are known in closed form. ``adjoint`` is
    ``"checkpoint"`` (reverse mode, for gradients) or ``"forward"`` (for Jacobians).
    ``detach_warmup = True`` integrates the warm-up (from ``t0`` to the first sample) in a
    solve of its own and stops the gradient at its end state, so derivatives cover the
    measurement window only (docs/theory.md, gradients through long oscillatory runs).
    """

    solver: str = "dopri5"
    rtol: float = 1e-7
    atol: float = 1e-9
    max_steps: int = 4096
    kinematic: bool = False
    adjoint: str = "checkpoint"
    detach_warmup: bool = False


def _solutions(
    model: Model, y0: State, t0, ts, settings: SolveSettings
) -> tuple[diffrax.Solution, ...]:
    """The diffrax solutions of a run: one, or the warm-up and the window (see
    :func:`solve_states`)."""
    adjoint = (
        diffrax.ForwardMode()
        if settings.adjoint == "forward"
        else diffrax.RecursiveCheckpointAdjoint()
    )

    def solve(y, start, stop, at):
        return solve_dynamics(
            model,
            y,
            start,
            stop,
            at,
            solver=settings.solver,
            rtol=settings.rtol,
            atol=settings.atol,
            max_steps=settings.max_steps,
            adjoint=adjoint,
            throw=False,
        )

    if not settings.detach_warmup:
        return (solve(y0, t0, ts[-1], ts),)
    warm = solve(y0, t0, ts[0], ts[:1])
    y1 = jax.lax.stop_gradient(jax.tree.map(lambda a: a[0], warm.ys))
    return warm, solve(y1, ts[0], ts[-1], ts)


def solve_states(model: Model, y0: State, t0, ts, settings: SolveSettings) -> State:
    """States at ``ts`` from ``y0`` at ``t0`` (a solve; with ``settings.detach_warmup`` the
    span ``[t0, ts[0]]`` is a separate solve whose end state carries no gradient). A solve
    that fails (step budget, step size) gives non-finite states from there on."""
    ys = _solutions(model, y0, t0, ts, settings)[-1].ys
    assert ys is not None  # every solve saves at ts
    return ys


def solve_status(
    model: Model, t0, ts, settings: SolveSettings
) -> tuple[Bool[Array, ""], Bool[Array, ""]]:
    """``(out_of_steps, failed)`` booleans of the solves of a run from rest at ``t0`` with
    outputs at ``ts`` (as
    :func:`vivjax.calibration._rigid_residuals.simulate_observations` solves it): a solve stopped at
    ``settings.max_steps``, or stopped for another reason. Both False for the kinematic
    shortcut."""
    if settings.kinematic:
        return jnp.zeros((), bool), jnp.zeros((), bool)
    y0 = initial_state(model, model.boundary.anchor)
    sols = _solutions(model, y0, t0, ts, settings)
    out = jnp.any(jnp.stack([s.result == diffrax.RESULTS.max_steps_reached for s in sols]))
    failed = jnp.any(jnp.stack([s.result != diffrax.RESULTS.successful for s in sols]))
    return out, failed
