"""Solvers by name or by object: ``resolve_solver`` turns a ``simulation.solver`` name into
its solver object once, and a run given the object is the run given its name (the same
arithmetic, bit for bit)."""

import diffrax
import numpy as np
import pytest

from vivjax._solvers.imex import IMEXNewmark
from vivjax._solvers.simulate import (
    CONSTANT_STEP_SOLVERS,
    SOLVERS,
    initial_state,
    is_constant_step,
    resolve_solver,
    simulate,
    solver_name,
)
from vivjax._solvers.verlet import VelocityVerlet

from cases import forced_riser
from support import model_from, straight


def test_every_name_resolves_to_its_class_and_back():
    for name, cls in SOLVERS.items():
        method = resolve_solver(name)
        assert type(method) is cls
        assert solver_name(method) == name
        assert is_constant_step(method) == (name in CONSTANT_STEP_SOLVERS)
    method = diffrax.Tsit5()
    assert resolve_solver(method) is method
    assert solver_name(diffrax.Euler()) == "Euler"
    assert isinstance(resolve_solver("verlet"), VelocityVerlet)
    assert isinstance(resolve_solver("imex"), IMEXNewmark)


def test_unknown_name_is_one_line_naming_the_allowed():
    with pytest.raises(
        ValueError, match=r"solver = 'rk4': allowed are verlet, imex, dopri5, .*kvaerno5$"
    ):
        resolve_solver("rk4")


@pytest.fixture(scope="module")
def riser():
    text = forced_riser()
    _, model, _ = model_from(text)
    return model, initial_state(model, straight(text))


@pytest.mark.parametrize("name", ["verlet", "tsit5"])
def test_a_solver_object_runs_as_its_name(riser, name):
    model, y0 = riser
    kw = dict(chunk_outputs=2, progress=False)
    if name == "tsit5":
        kw["time_step"] = 0.01
    by_name = simulate(model, y0, 0.2, 0.1, solver=name, **kw)
    by_object = simulate(model, y0, 0.2, 0.1, solver=SOLVERS[name](), **kw)
    assert np.isfinite(by_name.position).all()
    assert np.array_equal(by_name.position, by_object.position)
    assert np.array_equal(by_name.velocity, by_object.velocity)
    assert by_name.steps == by_object.steps
