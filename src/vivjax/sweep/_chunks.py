"""One chunk of a sweep: the plan, the cases' models and one compiled vmapped function.

:func:`make_plan` builds every case's model (``config_from_dict`` + ``build_model``; a sweep
of :data:`PLAN_PROGRESS_CASES` cases or more reports it as progress lines), sets
the static force switches from all of them (``damped``, ``flowing``, modal and Rayleigh
``structural_damping``: on if any case needs them; a switch that is on where the forces
vanish adds exact zeros) and checks that the
cases differ only in array values of equal shapes, naming the swept key that changes a
static part otherwise. It fixes what every chunk shares: the solver, the constant step of
``verlet`` / ``imex`` (``simulation.time_step``, else the smallest default step over the
cases, so a case's result does not depend on its chunk), the step cap and the window.

:func:`run_chunk` solves the statics of each case of a chunk (a plain loop), stacks the
case models into one batched pytree and calls one ``eqx.filter_jit(eqx.filter_vmap(...))``
that integrates from the static state (diffrax's ``solve_dynamics`` from t = 0 to the end
of the window, or the constant-step loop over the run keeping the window's outputs) and
reduces the window's states to responses (:func:`vivjax.sweep._responses.case_responses`) inside the
compiled code, so only responses leave it. Every chunk has ``chunk_cases`` cases (the last
padded by repeating a case, the padding dropped), so one compiled function serves all
chunks. With several local devices the chunk's case axis is split over them
(``NamedSharding`` over a 1-D mesh of the devices; padded to a multiple of their number).
A case whose statics or dynamics fail gets NaN responses and ``ok = False``.

This module is what a Dask task runs (:mod:`vivjax.sweep._distributed`) and what the driver
(:mod:`vivjax.sweep._run`) runs in its own process; it imports neither of them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar, cast

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax._io.build import SimulationSettings, build_model, initial_positions
from vivjax._io.config import Config, ConfigError, config_from_dict
from vivjax._model import Model, with_switches
from vivjax._physics.dynamics import State
from vivjax._physics.structure import joint_arc_length
from vivjax._precision import require_x64
from vivjax._progress import progress_bar
from vivjax._solvers.fixed_step import FIXED_STEP_SOLVERS, rhs_term
from vivjax._solvers.imex import default_time_step as imex_time_step
from vivjax._solvers.simulate import (
    CONSTANT_STEP_SOLVERS,
    default_max_steps,
    initial_state,
    solve_dynamics,
)
from vivjax._solvers.statics import StaticsError, solve_statics
from vivjax._solvers.verlet import stable_time_step
from vivjax.sweep._config import Sweep, apply_values
from vivjax.sweep._responses import case_responses

_Tree = TypeVar("_Tree")


@dataclass(frozen=True)
class Plan:
    """What every chunk of a sweep shares (plain data, so it travels to Dask workers)."""

    damped: bool
    flowing: bool
    solver: str
    rtol: float
    atol: float
    dt: float | None  # constant step (None: adaptive)
    per_output: int | None  # steps per output of verlet / imex
    max_steps: int
    first: int  # the window's outputs: k * output_interval, k = first .. first + count - 1
    count: int
    output_interval: float
    chunk_cases: int
    keep: tuple[str, ...]
    time_series: bool
    structural_damping: bool = False  # modal or Rayleigh damping in some case

    @property
    def times(self) -> np.ndarray:
        return (self.first + np.arange(self.count)) * self.output_interval

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _signature(model):
    leaves, treedef = jax.tree_util.tree_flatten(model)
    return treedef, tuple((np.shape(x), np.asarray(x).dtype.str) for x in leaves)


def _difference(a, b) -> str:
    """Where two case models differ in structure or array shapes, in words."""
    la, ta = jax.tree_util.tree_flatten_with_path(a)
    lb, tb = jax.tree_util.tree_flatten_with_path(b)
    # cast: mypy cannot resolve jaxlib's PyTreeDef (no stub), which compares by structure
    if cast(object, ta) != tb:
        return "the model's static structure (segment count, end conditions or model kinds)"
    for (path, x), (_, y) in zip(la, lb, strict=True):
        if np.shape(x) != np.shape(y):
            return (
                f"model{jax.tree_util.keystr(path)} has shape {np.shape(x)} in one case and "
                f"{np.shape(y)} in the other"
            )
    return "the model's static structure"


def build_case(sweep: Sweep, c: int) -> tuple[Config, Model, SimulationSettings]:
    """(config, model, settings) of flat case ``c``; a build error names the case."""
    cfg = sweep.case_config(c)
    try:
        model, settings = build_model(cfg)
    except ConfigError as err:
        raise ConfigError(
            [f"sweep case {c} ({sweep.describe(c)}): {line}" for line in err.problems], sweep.source
        ) from None
    return cfg, model, settings


def _static_change(sweep: Sweep, c: int, switched) -> str:
    """The error line when case ``c`` does not batch with case 0."""
    base_values = sweep.case_values(0)
    values = sweep.case_values(c)
    differing = [i for i, (u, v) in enumerate(zip(base_values, values, strict=True)) if u != v]
    what = _difference(switched[0], switched[c])
    culprit = differing
    if len(differing) > 1:  # try each changed value alone on case 0
        culprit = []
        for i in differing:
            trial = list(base_values)
            trial[i] = values[i]
            raw = apply_values(sweep.base_raw, sweep.base.data, sweep.parameters, trial)
            m, _ = build_model(config_from_dict(raw, sweep.base.base_dir))
            m = with_switches(
                m,
                damped=switched[0].section.damped,
                flowing=switched[0].fluid.flowing,
                structural_damping=switched[0].structural_damping is not None,
            )
            if _signature(m) != _signature(switched[0]):
                culprit.append(i)
        culprit = culprit or differing
    names = " and ".join(f"sweep.parameters.{i} ({sweep.parameters[i].name})" for i in culprit)
    return (
        f"{names}: changes a static part of the model between case 0 and case {c} "
        f"({what}); the cases of a sweep run as one batch and need the same array "
        "shapes and static fields, so keys such as riser.segments cannot be swept"
    )


#: sweeps of at least this many cases report the building of their cases (the set-up
#: before the first chunk) as progress lines
PLAN_PROGRESS_CASES = 64


def make_plan(sweep: Sweep, progress: bool | None = False) -> tuple[Plan, list]:
    """The plan and every case's (config, switched model, settings); ``progress`` reports
    the cases built (:func:`vivjax._progress.progress_bar`, ``sweep set-up``)."""
    require_x64()
    bar = progress_bar(sweep.n_cases, "sweep set-up", "case", progress)
    built = []
    try:
        for c in range(sweep.n_cases):
            built.append(build_case(sweep, c))
            bar.update(1)
    finally:
        bar.close()
    damped = any(m.section.damped for _, m, _ in built)
    flowing = any(m.fluid.flowing for _, m, _ in built)
    structural = any(m.structural_damping is not None for _, m, _ in built)
    switches = dict(damped=damped, flowing=flowing, structural_damping=structural)
    built = [(cfg, with_switches(m, **switches), st) for cfg, m, st in built]
    switched = [m for _, m, _ in built]
    sig = _signature(switched[0])
    for c in range(1, sweep.n_cases):
        if _signature(switched[c]) != sig:
            raise ConfigError(_static_change(sweep, c, switched), sweep.source)
    st = built[0][2]
    first, count = sweep.window_outputs()
    interval = sweep.output_interval
    t_end = (first + count - 1) * interval
    dt, per_output = st.time_step, None
    if st.solver == "verlet" and dt is not None:
        limits = [float(stable_time_step(m, safety=1.0)) for m in switched]
        c = int(np.argmin(limits))
        if dt > limits[c]:
            raise ConfigError(
                f"simulation.time_step = {dt:.6g} s: above velocity Verlet's stability limit "
                f"2 / omega_max = {limits[c]:.6g} s of sweep case {c} ({sweep.describe(c)}); "
                f"use at most {limits[c]:.6g} s, or solver = 'imex' for larger steps",
                sweep.source,
            )
    if st.solver in CONSTANT_STEP_SOLVERS:
        if dt is None:
            if st.solver == "verlet":
                dt = min(float(stable_time_step(m)) for m in switched)
            else:
                dt = min(
                    float(imex_time_step(m, jnp.asarray(_statics(cfg, m, st)[0]), 0.0))
                    for cfg, m, st in built
                )
        per_output = int(np.ceil(interval / dt * (1 - 1e-12)))
        dt = interval / per_output
    if st.max_steps is not None:
        n_out = int(round(sweep.duration / interval))
        max_steps = st.max_steps * math.ceil(min(n_out, first + count - 1) / st.chunk_outputs)
    else:
        max_steps = max(default_max_steps(m, t_end) for m in switched)
    if dt is not None:
        max_steps = max(max_steps, int(np.ceil(t_end / dt)) + 10)
    plan = Plan(
        damped=damped,
        flowing=flowing,
        solver=st.solver,
        rtol=st.rtol,
        atol=st.atol,
        dt=None if dt is None else float(dt),
        per_output=per_output,
        max_steps=int(max_steps),
        first=first,
        count=count,
        output_interval=interval,
        chunk_cases=sweep.chunk_cases,
        keep=sweep.keep,
        time_series=sweep.save_time_series,
        structural_damping=structural,
    )
    return plan, built


def _statics(cfg, model, st):
    """(static positions, converged) of one case; the stress-free shape if it fails."""
    r0 = initial_positions(cfg)
    try:
        sol = solve_statics(
            model,
            r0,
            tolerance=st.statics_tolerance,
            max_iterations=st.statics_max_iterations,
            load_steps=st.statics_load_steps,
        )
    except StaticsError:
        return np.asarray(r0), False
    return np.asarray(sol.position), True


def _fixed_step_window(model, y0: State, plan: Plan) -> State:
    """The constant-step loop of :func:`vivjax._solvers.fixed_step.integrate_fixed_step`
    over the whole run without a restart (step i from i dt to (i + 1) dt, the solver's
    rates carried across), keeping only the window's outputs: the states of
    ``integrate_fixed_step(model, y0, 0, dt, first - 1 + count, per_output)[first - 1:]``
    without storing the transient's."""
    term, method = rhs_term(), FIXED_STEP_SOLVERS[plan.solver]()
    # cast: only a fixed-step plan, which has per_output, comes here (see _dynamics)
    t0, dt, k = jnp.asarray(0.0), jnp.asarray(plan.dt), cast(int, plan.per_output)

    def one_step(carry, i):
        y, rates = carry
        y1, _, _, rates1, _ = method.step(
            term, t0 + i * dt, t0 + (i + 1.0) * dt, y, model, rates, False
        )
        return (y1, rates1), None

    carry = (y0, method.init(term, t0, t0 + dt, y0, model))
    skip = (plan.first - 1) * k
    if skip:
        carry, _ = jax.lax.scan(one_step, carry, jnp.arange(skip, dtype=float))

    def one_output(carry, j):
        carry, _ = jax.lax.scan(one_step, carry, skip + j * k + jnp.arange(k, dtype=float))
        return carry, carry[0]

    _, ys = jax.lax.scan(one_output, carry, jnp.arange(plan.count, dtype=float))
    return ys


def _dynamics(model, y0: State, plan: Plan):
    """States at the window's outputs and whether the integration succeeded."""
    ts = (plan.first + jnp.arange(plan.count, dtype=float)) * plan.output_interval
    if plan.per_output is not None:
        ys = _fixed_step_window(model, y0, plan)
        ok = jnp.all(jnp.isfinite(ys.position))
    else:
        sol = solve_dynamics(
            model,
            y0,
            0.0,
            ts[-1],
            ts,
            solver=plan.solver,
            rtol=plan.rtol,
            atol=plan.atol,
            max_steps=plan.max_steps,
            dt0=plan.dt,
            constant_step=plan.dt is not None,
            throw=False,
        )
        ys = cast(State, sol.ys)  # saved at ts, so never None
        ok = (sol.result == diffrax.RESULTS.successful) & jnp.all(jnp.isfinite(ys.position))
    return ts, ys, ok


@eqx.filter_jit
def _chunk_function(models, y0s, plan: Plan):
    def one(model, y0):
        ts, ys, ok = _dynamics(model, y0, plan)
        return case_responses(model, ts, ys, plan.keep, plan.time_series), ok

    return eqx.filter_vmap(one)(models, y0s)


def stack(trees: Sequence[_Tree]) -> _Tree:
    """One batched pytree from pytrees of one structure (array leaves stacked on axis 0)."""
    arrays = [eqx.filter(t, eqx.is_array) for t in trees]
    static = eqx.partition(trees[0], eqx.is_array)[1]
    stacked = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *arrays)
    return eqx.combine(stacked, static)


def _shard(tree):
    devices = jax.local_devices()
    if len(devices) < 2:
        return tree
    mesh = jax.sharding.Mesh(np.array(devices), ("case",))
    sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("case"))
    return jax.tree_util.tree_map(
        lambda x: jax.device_put(x, sharding) if eqx.is_array(x) else x, tree
    )


def chunk_size(sweep: Sweep) -> int:
    """Cases per compiled call: chunk_cases, rounded up to a multiple of the local devices
    when the chunk is sharded."""
    n = sweep.chunk_cases
    devices = len(jax.local_devices()) if sweep.shard else 1
    return -(-n // devices) * devices if devices > 1 else n


def run_chunk(sweep: Sweep, index: int, plan: Plan, built: list | None = None) -> dict:
    """Responses of chunk ``index`` as NumPy arrays (leading axis: its cases), with
    ``cases`` (flat indices) and ``ok``. ``built`` is :func:`make_plan`'s list (else each
    case is built again, as on a worker)."""
    from vivjax._solvers.modes import with_lift_modes, with_structural_damping

    require_x64()
    cases = list(sweep.chunk(index))
    models, y0s, ok_statics = [], [], []
    for c in cases:
        if built is not None:
            cfg, model, st = built[c]
        else:
            cfg, model, st = build_case(sweep, c)
            model = with_switches(
                model,
                damped=plan.damped,
                flowing=plan.flowing,
                structural_damping=plan.structural_damping,
            )
        position, ok = _statics(cfg, model, st)
        model = with_lift_modes(with_structural_damping(model, position), position)
        models.append(model)
        y0s.append(initial_state(model, jnp.asarray(position)))
        ok_statics.append(ok)
    size = chunk_size(sweep)
    pad = size - len(cases)
    models += [models[-1]] * pad
    y0s += [y0s[-1]] * pad
    batch_models, batch_y0 = stack(models), stack(y0s)
    if sweep.shard:
        batch_models, batch_y0 = _shard((batch_models, batch_y0))
    responses, ok = _chunk_function(batch_models, batch_y0, plan)
    n = len(cases)
    ok = np.asarray(ok)[:n] & np.asarray(ok_statics, dtype=bool)
    out = {}
    for name, value in responses.items():
        value = np.array(value[:n], dtype=np.float64)
        value[~ok] = np.nan
        out[name] = value
    out["cases"] = np.asarray(cases, dtype=np.int64)
    out["ok"] = ok
    return out


def base_geometry(sweep: Sweep) -> dict:
    """Arc lengths (m) of the base case's nodes, segments and joints."""
    model, _ = build_model(sweep.base)
    s = np.asarray(model.arc_length)
    return {
        "node": s,
        "segment": 0.5 * (s[1:] + s[:-1]),
        "joint": np.asarray(joint_arc_length(model)),
    }


def cross_flow_frequency(sweep: Sweep, count: int = 12) -> float:
    """The base case's lowest natural frequency (Hz, added mass included) whose mode shape
    is mostly cross-flow (more than half of its squared displacement along the cross-flow
    direction t x e_flow, e_flow the current heading projected normal to the tangent); NaN
    where the statics fail or no mode is."""
    from vivjax._solvers.modes import solve_modes
    from vivjax.sweep._responses import flow_axes, node_tangents

    model, st = build_model(sweep.base)
    position, ok = _statics(sweep.base, model, st)
    if not ok:
        return float("nan")
    modes = solve_modes(model, position, count)
    cur = sweep.base.data["environment"]["current"]
    heading = np.deg2rad(cur["headings_deg"][0] if cur.get("headings_deg") else cur["heading_deg"])
    tangent, _ = node_tangents(jnp.asarray(position))
    flow = jnp.broadcast_to(jnp.array([np.cos(heading), np.sin(heading), 0.0]), tangent.shape)
    _, cf = flow_axes(tangent, flow)
    cf = np.asarray(cf)
    for f, shape in zip(modes.frequency, modes.shape, strict=True):
        total = float(np.sum(shape**2))
        if total > 0 and float(np.sum(np.sum(shape * cf, axis=-1) ** 2)) > 0.5 * total:
            return float(f)
    return float("nan")
