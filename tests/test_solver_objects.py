"""Solvers by name or by object: ``resolve_solver`` turns a ``simulation.solver`` name into
its solver object once, and a run given the object is the run given its name (the same
arithmetic, bit for bit). The time integration as one value, ``Integration``: a run, a
``vivjax run`` result file, a sweep plan and a calibration solve given it are those given
the keywords it stands for, bit for bit; it and ``SolveSettings`` are hashable and static
under jit; giving both it and its keywords is one clear error."""

import dataclasses
import pickle
import sys
from pathlib import Path

import diffrax
import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax import Integration
from vivjax._io.config import parse_config
from vivjax._pipeline import run_dynamics
from vivjax._solvers.imex import IMEXNewmark
from vivjax._solvers.simulate import (
    CONSTANT_STEP_SOLVERS,
    SOLVERS,
    initial_state,
    is_constant_step,
    resolve_solver,
    simulate,
    solve_dynamics,
    solver_name,
)
from vivjax._solvers.verlet import VelocityVerlet
from vivjax.calibration import SolveSettings, total_loss
from vivjax.calibration._solves import solve_states
from vivjax.sweep._chunks import Plan

from cases import SHORT, forced_riser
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


# --- the time integration as one value: Integration ----------------------------------

KEYWORDS = {
    "dopri5": dict(solver="dopri5", rtol=1e-5, atol=1e-7),
    "verlet": dict(solver="verlet"),
    "imex": dict(solver="imex", max_steps=50),
}


@pytest.mark.parametrize("name", list(KEYWORDS))
def test_an_integration_runs_as_its_keywords(riser, name):
    """simulate(integration=Integration(...)) is simulate(solver=..., rtol=...) bit for bit:
    adaptive dopri5 (its step sequence included), and the constant-step solvers."""
    model, y0 = riser
    kw = dict(chunk_outputs=2, progress=False)
    by_keywords = simulate(model, y0, 0.2, 0.1, **KEYWORDS[name], **kw)
    integration = Integration(**KEYWORDS[name])
    by_object = simulate(model, y0, 0.2, 0.1, integration=integration, **kw)
    assert integration.name == name and integration.constant_step == (name != "dopri5")
    assert np.isfinite(by_keywords.position).all() and by_keywords.steps > 0
    for field in ("time", "position", "velocity", "lift"):
        assert np.array_equal(getattr(by_keywords, field), getattr(by_object, field)), field
    assert by_keywords.steps == by_object.steps


def test_solve_dynamics_takes_an_integration_with_its_constant_step(riser):
    """integration.time_step is solve_dynamics' dt0 at a constant step (tsit5 at 0.01 s
    takes exactly 20 steps over 0.2 s); the tolerances of an adaptive one are its own."""
    model, y0 = riser
    ts = jnp.asarray([0.1, 0.2])
    solve = eqx.filter_jit(solve_dynamics)
    fixed = solve(model, y0, 0.0, 0.2, ts, integration=Integration("tsit5", time_step=0.01))
    keywords = solve(model, y0, 0.0, 0.2, ts, solver="tsit5", dt0=0.01, constant_step=True)
    assert int(fixed.stats["num_steps"]) == 20
    assert np.array_equal(fixed.ys.position, keywords.ys.position)
    adaptive = solve(model, y0, 0.0, 0.2, ts, integration=Integration(rtol=1e-5, atol=1e-7))
    keywords = solve(model, y0, 0.0, 0.2, ts, rtol=1e-5, atol=1e-7)
    assert np.array_equal(adaptive.ys.position, keywords.ys.position)
    assert int(adaptive.stats["num_steps"]) == int(keywords.stats["num_steps"])


def test_both_the_integration_and_its_keywords_is_one_clear_error(riser):
    model, y0 = riser
    both = r"give either integration= or the keywords .*not both \(given: integration, rtol\)"
    with pytest.raises(TypeError, match=r"^simulate: " + both):
        simulate(model, y0, 0.2, 0.1, integration=Integration(), rtol=1e-6, progress=False)
    with pytest.raises(TypeError, match=r"^solve_dynamics: " + both):
        solve_dynamics(model, y0, 0.0, 0.1, jnp.asarray([0.1]), integration=Integration(), rtol=1.0)
    with pytest.raises(TypeError, match=r"^SolveSettings: " + both):
        SolveSettings(Integration(), rtol=1e-6)
    with pytest.raises(TypeError, match="allowed is a vivjax.Integration"):
        simulate(model, y0, 0.2, 0.1, integration="verlet", progress=False)


def test_bad_integration_values_are_one_line():
    with pytest.raises(ValueError, match=r"^solver = 'rk4': allowed are verlet, imex"):
        Integration("rk4")
    with pytest.raises(ValueError, match=r"^max_steps = 0: allowed are integers >= 1 or None$"):
        Integration(max_steps=0)
    with pytest.raises(ValueError, match=r"^time_step = -0.1: allowed are numbers > 0 or None$"):
        Integration("verlet", time_step=-0.1)


def test_integration_is_hashable_static_and_pickles_by_name():
    """Equal values built apart are equal and hash alike (one compile under jit); every
    named solver survives pickling, an implicit one with diffrax's "take it from the
    controller" tolerances, which are compared by identity."""
    for name in SOLVERS:
        a, b = Integration(name, rtol=1e-7), Integration(name, rtol=1e-7)
        assert a == b and hash(a) == hash(b) and a.name == name
        again = pickle.loads(pickle.dumps(a))
        assert again == a and hash(again) == hash(a)
    assert Integration("dopri5") != Integration("tsit5")
    assert Integration(rtol=1e-6) != Integration(rtol=1e-7)
    custom = Integration(diffrax.Tsit5(scan_kind="lax"))
    assert custom.name == "tsit5" and pickle.loads(pickle.dumps(custom)) == custom
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.rtol = 1.0  # type: ignore[misc]


def test_solve_settings_are_hashable_and_static_under_jit():
    """SolveSettings hold the Integration; built from keywords or from the object they are
    one value, so jax.jit (static argument) and eqx.filter_jit trace once for both."""
    by_keywords = SolveSettings(solver="dopri5", rtol=1e-7, atol=1e-9, max_steps=300)
    by_object = SolveSettings(Integration("dopri5", rtol=1e-7, atol=1e-9, max_steps=300))
    assert by_keywords == by_object and hash(by_keywords) == hash(by_object)
    assert (by_object.solver, by_object.rtol, by_object.atol, by_object.max_steps) == (
        "dopri5",
        1e-7,
        1e-9,
        300,
    )
    default = SolveSettings()
    assert (default.solver, default.rtol, default.atol, default.max_steps) == (
        "dopri5",
        1e-7,
        1e-9,
        4096,
    )
    assert dataclasses.replace(by_object, adjoint="forward").integration == by_object.integration
    traces = []

    def steps(x, settings):
        traces.append(settings)
        return x * settings.max_steps

    jitted = jax.jit(steps, static_argnums=1)
    filtered = eqx.filter_jit(steps)
    for settings in (by_keywords, by_object):
        assert float(jitted(jnp.asarray(2.0), settings)) == 600.0
        assert float(filtered(jnp.asarray(2.0), settings)) == 600.0
    assert len(traces) == 2  # one trace per jit wrapper, reused for the equal settings


def test_run_settings_carry_the_integration_of_the_config():
    text = forced_riser() + SHORT.replace('solver = "verlet"', 'solver = "imex"\ntime_step = 0.05')
    _, _, settings = model_from(text)
    assert settings.integration == Integration("imex", rtol=1e-6, atol=1e-8, time_step=0.05)
    assert isinstance(settings.integration.solver, IMEXNewmark)
    assert (settings.solver, settings.time_step, settings.max_steps) == ("imex", 0.05, None)
    assert hash(settings) == hash(model_from(text)[2])


@pytest.mark.slow
def test_a_run_result_file_is_the_keyword_run(tmp_path):
    """vivjax run (the pipeline passes its settings' Integration) writes the states of
    simulate with the config's keywords from the same static state, bit for bit."""
    text = forced_riser() + SHORT
    config = parse_config(text)
    out, _ = run_dynamics(config, tmp_path / "run.h5", progress=False)
    y0 = initial_state(out.model, jnp.asarray(out.solution.position))
    st = out.settings
    reference = simulate(
        out.model,
        y0,
        st.duration,
        st.output_interval,
        solver="verlet",
        rtol=st.rtol,
        atol=st.atol,
        max_steps=st.max_steps,
        time_step=st.time_step,
        step_position=out.solution.position,
        chunk_outputs=st.chunk_outputs,
        progress=False,
    )
    with h5py.File(tmp_path / "run.h5") as f:
        assert np.array_equal(f["nodes/time"][()], reference.time)
        # the free nodes (the ends' positions are the prescribed motion's in the file)
        free = slice(1, -1)
        assert np.array_equal(f["nodes/position"][:, free], reference.position[:, free])
        assert np.array_equal(f["nodes/velocity"][:, free], reference.velocity[:, free])
        assert np.array_equal(f["checkpoint/position"][()], reference.position[-1])
        assert np.array_equal(f["checkpoint/velocity"][()], reference.velocity[-1])
        assert int(f["checkpoint"].attrs["solver_steps"]) == reference.steps
        assert "solver" not in f.attrs  # the run's solver is in its stored config text


def test_a_sweep_plan_keeps_its_integration_through_pickling(tmp_path):
    """The plan holds the Integration with the window's step cap and the constant step;
    the sweep file's solver attribute is its name; as_dict + pickle (what a Dask task
    receives) gives the same plan."""
    sys.path.insert(0, str(Path(__file__).parent))
    from test_sweep import MAIN, load

    from vivjax.sweep._run import make_plan

    plan, _ = make_plan(load(tmp_path, MAIN))
    assert isinstance(plan.integration.solver, VelocityVerlet)
    assert plan.solver == plan.integration.name == "verlet"
    assert plan.dt == plan.integration.time_step and plan.dt * plan.per_output == pytest.approx(
        plan.output_interval, rel=1e-14
    )
    assert plan.max_steps == plan.integration.max_steps >= plan.per_output * plan.count
    again = Plan(**pickle.loads(pickle.dumps(plan.as_dict())))
    assert again == plan and hash(again) == hash(plan)


@pytest.mark.slow
def test_a_calibration_solve_is_the_keyword_solve(tmp_path):
    """A forced-oscillation problem solved by the ODE solver (kinematic = "never"): the
    batch's SolveSettings hold the Integration of [calibration.simulation]; solve_states
    with them is solve_dynamics with the keywords bit for bit, and the problem's loss is
    the loss with settings built from the keywords."""
    from test_calibration import CD_TRUE, CM_TRUE, FORCED_BODY, problem_from, synth_table

    runs = [{"name": "u0.8", "tow_speed": 0.8, "amplitude": 0.15, "period": 1.5}]
    hydro = {"drag_normal": CD_TRUE, "added_mass_normal": CM_TRUE}
    synth = synth_table("forced_cf", hydro, runs, seed=4, duration=0.6)
    body = FORCED_BODY + '[calibration.simulation]\nkinematic = "never"\n'
    problem = problem_from(tmp_path, "forced", synth, body)
    (batch,) = problem.batches
    settings = batch.settings
    assert not settings.kinematic and settings.integration.name == problem.config.solver
    assert (settings.rtol, settings.atol) == (problem.config.rtol, problem.config.atol)
    model = jax.tree.map(lambda x: x[0], batch.models)
    data = jax.tree.map(lambda x: x[0], batch.data)
    y0 = initial_state(model, model.boundary.anchor)
    by_object = eqx.filter_jit(solve_states)(model, y0, data.t0, data.ts, settings)
    by_keywords = eqx.filter_jit(solve_dynamics)(
        model,
        y0,
        data.t0,
        data.ts[-1],
        data.ts,
        solver=problem.config.solver,
        rtol=problem.config.rtol,
        atol=problem.config.atol,
        max_steps=settings.max_steps,
        adjoint=diffrax.RecursiveCheckpointAdjoint(),
        throw=False,
    ).ys
    assert np.isfinite(by_object.position).all()
    assert np.array_equal(by_object.position, by_keywords.position)
    assert np.array_equal(by_object.velocity, by_keywords.velocity)
    keywords = SolveSettings(
        solver=problem.config.solver,
        rtol=problem.config.rtol,
        atol=problem.config.atol,
        max_steps=settings.max_steps,
        kinematic=False,
        detach_warmup=settings.detach_warmup,
    )
    assert keywords == settings
    theta = jnp.asarray(problem.parameters.initial_theta())
    loss = eqx.filter_jit(total_loss)
    other = (dataclasses.replace(batch, settings=keywords),)
    a = float(loss(theta, (problem.base_hydrodynamics, problem.batches), problem.parameters, 0.0))
    b = float(loss(theta, (problem.base_hydrodynamics, other), problem.parameters, 0.0))
    assert np.isfinite(a) and a > 0 and a == b
