"""The time integration settings as one value: :class:`Integration`.

A run's time integration is a solver object (a diffrax solver, :class:`VelocityVerlet` or
:class:`IMEXNewmark`), the step controller's tolerances, the step budget and an optional
constant step. :class:`Integration` holds them, resolved once (a name of :data:`SOLVERS`
becomes its solver object when the value is built); :meth:`Integration.from_keys` builds
it from a validated config's solver keys (:mod:`vivjax._io.solver_keys`). The value is
frozen and hashable, so it is a static argument under ``jax.jit`` / ``eqx.filter_jit``,
and it pickles by solver name (a process that receives it builds its own solver object,
whose defaults, such as an implicit solver's tolerances taken from the step controller,
are then that process's).

Imports the solver classes (:mod:`vivjax._solvers.verlet`, :mod:`vivjax._solvers.imex`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import diffrax

from vivjax._solvers.imex import IMEXNewmark
from vivjax._solvers.verlet import VelocityVerlet

__all__ = [
    "CONSTANT_STEP_TYPES",
    "SOLVERS",
    "Integration",
    "ReadsIntegration",
    "integration_of",
    "is_constant_step",
    "resolve_solver",
    "solver_name",
]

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


@dataclass(frozen=True, init=False)
class Integration:
    """The time integration of a run: ``solver`` (a solver object; a name of
    :data:`SOLVERS` is resolved to one when the value is built), ``rtol`` and ``atol`` of
    the adaptive step controller, ``max_steps`` (the step budget of one solve; None: the
    caller's default) and ``time_step`` (a constant step, s; None: adaptive, or the
    default step of ``verlet`` / ``imex``). ``name`` is the solver's name for messages and
    result files. Frozen and hashable: a static argument under ``jax.jit``."""

    solver: diffrax.AbstractSolver
    rtol: float
    atol: float
    max_steps: int | None
    time_step: float | None

    def __init__(
        self,
        solver: str | diffrax.AbstractSolver = "dopri5",
        *,
        rtol: float = 1e-6,
        atol: float = 1e-8,
        max_steps: int | None = None,
        time_step: float | None = None,
    ):
        if max_steps is not None and (isinstance(max_steps, bool) or max_steps < 1):
            raise ValueError(f"max_steps = {max_steps!r}: allowed are integers >= 1 or None")
        if time_step is not None and not time_step > 0:
            raise ValueError(f"time_step = {time_step!r}: allowed are numbers > 0 or None")
        object.__setattr__(self, "solver", resolve_solver(solver))
        object.__setattr__(self, "rtol", rtol)
        object.__setattr__(self, "atol", atol)
        object.__setattr__(self, "max_steps", max_steps)
        object.__setattr__(self, "time_step", time_step)

    @classmethod
    def from_keys(cls, keys: Mapping) -> Integration:
        """The integration of a validated config's solver keys (``solver``, ``rtol``,
        ``atol``, ``max_steps`` of :func:`vivjax._io.solver_keys.solver_keys`, and
        ``time_step`` where the config has it)."""
        return cls(
            keys.get("solver", "dopri5"),
            rtol=keys["rtol"],
            atol=keys["atol"],
            max_steps=keys["max_steps"],
            time_step=keys.get("time_step"),
        )

    @property
    def name(self) -> str:
        """The solver's name (:func:`solver_name`): a :data:`SOLVERS` key, or the class
        name of another solver object."""
        return solver_name(self.solver)

    @property
    def constant_step(self) -> bool:
        """Whether the solver always runs at a constant step (``verlet``, ``imex``)."""
        return isinstance(self.solver, CONSTANT_STEP_TYPES)

    def __reduce__(self):
        # a default instance of a named solver travels by its name (see the module's doc)
        name = self.name
        by_name = name in SOLVERS and type(self.solver) is SOLVERS[name]
        solver = name if by_name and bool(self.solver == SOLVERS[name]()) else self.solver
        return _rebuild, (solver, self.rtol, self.atol, self.max_steps, self.time_step)


def _rebuild(solver, rtol, atol, max_steps, time_step) -> Integration:
    return Integration(solver, rtol=rtol, atol=atol, max_steps=max_steps, time_step=time_step)


def integration_of(
    integration: Integration | None, where: str, defaults: Mapping | None = None, **given
) -> Integration:
    """``integration``, or the :class:`Integration` of the keywords ``given`` (those that
    are not None, the others from ``defaults``, then from :class:`Integration`'s own).
    Raises ``TypeError`` naming ``where`` when both are given."""
    named = [k for k, v in given.items() if v is not None]
    if integration is not None:
        if named:
            raise TypeError(
                f"{where}: give either integration= or the keywords "
                f"{', '.join(given)}, not both (given: integration, {', '.join(named)})"
            )
        if not isinstance(integration, Integration):
            raise TypeError(
                f"{where}: integration = {integration!r}: allowed is a vivjax.Integration"
            )
        return integration
    keys = dict(defaults or {})
    keys.update({k: given[k] for k in named})
    return Integration(**keys)


class ReadsIntegration:
    """Base of the settings objects that hold an ``integration``: its ``solver`` (as its
    name), ``rtol``, ``atol``, ``max_steps`` and ``time_step`` read as their own."""

    integration: Integration

    @property
    def solver(self) -> str:
        """The solver's name."""
        return self.integration.name

    @property
    def rtol(self) -> float:
        return self.integration.rtol

    @property
    def atol(self) -> float:
        return self.integration.atol

    @property
    def max_steps(self) -> int | None:
        return self.integration.max_steps

    @property
    def time_step(self) -> float | None:
        return self.integration.time_step
