"""The solver keys every config shares: the model config's ``[simulation]``, the
calibration's ``[calibration.simulation]`` and ``[synth]`` take ``solver``, ``rtol``,
``atol`` and ``max_steps`` from :func:`solver_keys`, each with its own defaults."""

from __future__ import annotations

from vivjax._io.schema import Key
from vivjax._io.schema import positive as _pos

__all__ = ["SOLVER_DOC", "SOLVER_NAMES", "solver_keys"]

#: the time integrators of ``simulation.solver`` (:data:`vivjax._solvers.simulate.SOLVERS`).
SOLVER_NAMES = ("dopri5", "tsit5", "dopri8", "heun", "bosh3", "kvaerno5", "verlet", "imex")

#: what ``simulation.solver`` of a model config means.
SOLVER_DOC = (
    "time integrator: diffrax's adaptive Runge-Kutta "
    "solvers; `verlet` (velocity Verlet, one force evaluation per step, "
    "constant step under the axial stability limit); `imex` (axial springs "
    "implicit, the rest Verlet: steps far above the axial limit on long "
    "risers); see docs/theory.md"
)


def solver_keys(
    rtol: float, atol: float, max_steps_doc: str, solver_doc: str | None = SOLVER_DOC
) -> dict:
    """The solver keys every config shares (model ``[simulation]``, calibration
    ``[calibration.simulation]``, ``[synth]``): ``solver`` (left out where ``solver_doc``
    is None), ``rtol``, ``atol`` and ``max_steps``, each config with its own defaults."""
    keys = {}
    if solver_doc is not None:
        keys["solver"] = Key("str", "dopri5", "", solver_doc, choices=SOLVER_NAMES)
    keys["rtol"] = _pos("relative tolerance of the step controller", "", rtol)
    keys["atol"] = _pos("absolute tolerance of the step controller", "", atol)
    keys["max_steps"] = Key("int", None, "", max_steps_doc, minimum=1)
    return keys
