"""What the CLI verbs do, as functions: config -> model -> statics / modes / dynamics -> HDF5.

Each returns plain NumPy results and a short human summary, so notebooks and scripts can
call them as well as the ``vivjax`` command.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from vivjax._interrupts import Interrupted
from vivjax._io.build import SimulationSettings, build_model, initial_positions, input_files
from vivjax._io.config import Config
from vivjax._io.files import file_digests
from vivjax._io.results import read_result
from vivjax._io.results_file import ResultWriter, write_static_file
from vivjax._model import Model
from vivjax._physics.dynamics import State
from vivjax._physics.structure import joint_arc_length
from vivjax._precision import require_x64
from vivjax._solvers.modes import Modes, solve_modes, with_lift_modes, with_structural_damping
from vivjax._solvers.simulate import SimulationError, initial_state, simulate
from vivjax._solvers.statics import StaticSolution, solve_statics
from vivjax.post._quantities import batched_dynamic_results, static_results


@dataclass
class StaticsOutcome:
    model: Model
    settings: SimulationSettings
    solution: StaticSolution
    results: dict
    arc: dict


def arc_lengths(model) -> dict:
    s = np.asarray(model.arc_length)
    return {
        "nodes": s,
        "segments": 0.5 * (s[1:] + s[:-1]),
        "joints": np.asarray(joint_arc_length(model)),
    }


def run_statics(config: Config) -> StaticsOutcome:
    require_x64()
    model, settings = build_model(config)
    sol = solve_statics(
        model,
        initial_positions(config),
        tolerance=settings.statics_tolerance,
        max_iterations=settings.statics_max_iterations,
        load_steps=settings.statics_load_steps,
    )
    res = {k: np.asarray(v) for k, v in static_results(model, jnp.asarray(sol.position)).items()}
    return StaticsOutcome(model, settings, sol, res, arc_lengths(model))


def statics_summary(out: StaticsOutcome) -> str:
    r = out.results
    top = r["reaction_top"]
    bot = r["reaction_bottom"]
    te = r["effective_tension"]
    lines = [
        f"static equilibrium: residual {out.solution.residual:.2e} of the force scale after "
        f"{out.solution.iterations} Newton iterations ({out.solution.load_steps} load step(s))",
        f"top reaction [N]: ({top[0]:.6g}, {top[1]:.6g}, {top[2]:.6g}), |F| = "
        f"{np.linalg.norm(top):.6g}",
        f"bottom reaction [N]: ({bot[0]:.6g}, {bot[1]:.6g}, {bot[2]:.6g})",
        f"effective tension [N]: top segment {te[-1]:.6g}, min {te.min():.6g}, max {te.max():.6g}",
        f"max bending moment {r['bending_moment'].max(initial=0.0):.4g} N m, max tensile stress "
        f"{r['max_tensile_stress'].max() / 1e6:.4g} MPa",
    ]
    return "\n".join(lines)


def write_statics(config: Config, path, out: StaticsOutcome, modes: Modes | None = None):
    write_static_file(path, config.text, out.arc, out.results, modes, config_format=config.format)


def run_modes(config: Config, count: int) -> tuple[StaticsOutcome, Modes]:
    out = run_statics(config)
    return out, solve_modes(out.model, out.solution.position, count)


def modes_summary(modes: Modes) -> str:
    f = ", ".join(f"{x:.5g}" for x in modes.frequency)
    z = ", ".join(f"{x:.3g}" for x in modes.damping_ratio)
    return f"natural frequencies [Hz]: {f}\nstructural damping ratios [fraction of critical]: {z}"


class _ChunkWriter:
    """Runs each chunk's post-processing and write on one worker thread, in order, while
    the main thread computes the next chunks; at most ``depth`` writes are queued (one: a
    killed run loses at most the chunk being written and the one being computed).
    :meth:`submit` raises what a finished write raised; :meth:`wait` returns when every
    write is done and raises the first failure."""

    def __init__(self, depth: int = 1):
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="vivjax-writer")
        self._pending: list[Future] = []
        self._depth = depth
        self._failed = False

    def submit(self, fn, *args):
        while self._pending and (self._pending[0].done() or len(self._pending) >= self._depth):
            self._pending.pop(0).result()
        self._pending.append(self._pool.submit(self._run, fn, *args))

    def _run(self, fn, *args):
        # after a failed write no later chunk is written: chunk files are numbered by
        # the writer's count, so one written past a gap would take the failed one's place
        if self._failed:
            return None
        try:
            return fn(*args)
        except BaseException:
            self._failed = True
            raise

    def wait(self):
        while self._pending:
            self._pending.pop(0).result()

    def close(self):
        """Let the writes queued finish (a chunk file is whole or absent either way)."""
        self._pool.shutdown(wait=True)


#: A run stopped on request (Ctrl-C, SIGTERM) after a chunk was written:
#: :class:`vivjax._interrupts.Interrupted` (``time``, ``partial``).
RunInterrupted = Interrupted


def _soil_columns(soil) -> jnp.ndarray:
    """A checkpoint's soil states (nodes, 4); a checkpoint with the two columns (q, z_m)
    only resumes with no uplift and no suction decay recorded (u_m = s = 0)."""
    soil = np.asarray(soil, dtype=np.float64)
    if soil.shape[1] < 4:
        soil = np.concatenate([soil, np.zeros((soil.shape[0], 4 - soil.shape[1]))], axis=1)
    return jnp.asarray(soil)


def run_dynamics(
    config: Config,
    path,
    progress=None,
    resume: bool = False,
    *,
    on_statics: Callable[[StaticsOutcome], None] | None = None,
    stop: Callable[[], bool] | None = None,
):
    """Statics, then the time integration streamed to ``path``; returns (statics, summary).

    With ``resume=True`` an interrupted (or killed) run continues after the last verified
    chunk in ``path.partial.d`` (checked before the statics): the chunks after it are
    those of an uninterrupted run, so the file ends up the same. ``on_statics(outcome)``
    is called when the statics are done. Each chunk is post-processed and written on a
    worker thread while the next one is computed. ``stop()`` is asked after each chunk;
    when it returns True the run waits for that chunk's write and ends with
    :class:`RunInterrupted`, leaving a resumable partial folder. A time integration that
    fails keeps the outputs written so far under ``path``, marked ``incomplete``, and
    raises :class:`vivjax._solvers.simulate.SimulationError`.
    """
    path = Path(path)
    inputs = file_digests(input_files(config))
    ck = None
    if resume:
        writer, ck = ResultWriter.resume(path, config.text, inputs)
    out = run_statics(config)
    out.model = with_structural_damping(out.model, out.solution.position)
    out.model = with_lift_modes(out.model, out.solution.position)
    if on_statics is not None:
        on_statics(out)
    model, st = out.model, out.settings
    y0 = initial_state(model, jnp.asarray(out.solution.position))
    done, steps0 = 0, 0
    if ck is not None:
        y0 = State(
            position=jnp.asarray(ck["position"]),
            velocity=jnp.asarray(ck["velocity"]),
            lift=jnp.asarray(ck["lift"]),
            soil=None if ck.get("soil") is None else _soil_columns(ck["soil"]),
            inline=None if ck.get("inline") is None else jnp.asarray(ck["inline"]),
        )
        done = ck["outputs"]
        steps0 = ck["solver_steps"]
    n_total = int(round(st.duration / st.output_interval))
    if not resume:
        writer = ResultWriter(
            path,
            config.text,
            out.arc,
            out.results,
            inputs=inputs,
            total_outputs=n_total,
            config_format=config.format,
        )
    count = {"steps": steps0, "outputs": done}
    background = _ChunkWriter()

    def write(times, states, steps):
        q = batched_dynamic_results(
            model,
            jnp.asarray(times),
            jnp.asarray(states.position),
            jnp.asarray(states.velocity),
            jnp.asarray(states.lift),
            None if states.inline is None else jnp.asarray(states.inline),
        )
        q = {k: np.asarray(v) for k, v in q.items()}
        writer.append(
            times,
            q,
            (
                states.position[-1],
                states.velocity[-1],
                states.lift[-1],
                None if states.soil is None else states.soil[-1],
                None if states.inline is None else states.inline[-1],
            ),
            attrs={"solver_steps": steps},
        )

    def on_chunk(times, states, nsteps=0):
        # the chunk is post-processed and written while the next one is computed (a
        # failed write is raised at the next chunk or at the end)
        count["steps"] += int(nsteps)
        count["outputs"] += len(times)
        background.submit(write, times, states, count["steps"])
        if stop is not None and stop() and count["outputs"] < n_total:
            background.wait()
            raise RunInterrupted.of_run(float(times[-1]), writer.partial)

    try:
        if done < n_total:
            try:
                simulate(
                    model,
                    y0,
                    (n_total - done) * st.output_interval,
                    st.output_interval,
                    solver=st.solver,
                    rtol=st.rtol,
                    atol=st.atol,
                    max_steps=st.max_steps,
                    time_step=st.time_step,
                    step_position=out.solution.position,
                    chunk_outputs=st.chunk_outputs,
                    start_index=done,
                    on_chunk=on_chunk,
                    progress=progress,
                )
            except SimulationError:
                background.wait()
                if writer.outputs > 0:
                    writer.mark_incomplete("the time integration failed; see the message")
                raise
        background.wait()
    finally:
        background.close()
    writer.close()
    resumed = f" (resumed at t = {done * st.output_interval:g} s)" if done else ""
    return out, dynamics_summary(path, resumed)


def dynamics_summary(path, note: str = "") -> str:
    """The summary of a whole dynamic result file (also after a resumed run)."""
    r = read_result(path, ("reaction_top", "max_tensile_stress", "bending_moment"), check=False)
    t, q = r.time, r.dynamic
    assert q is not None and t is not None  # read_result gives the quantities asked for
    assert q.reaction_top is not None and q.max_tensile_stress is not None
    assert q.bending_moment is not None
    top = np.linalg.norm(q.reaction_top, axis=-1).max()
    stress = q.max_tensile_stress.max()
    moment = q.bending_moment.max(initial=0.0)  # no joint: one segment
    steps = r.checkpoint.solver_steps if r.checkpoint is not None else 0
    return (
        f"dynamics: {t[-1]:g} s simulated{note}, {t.size} outputs, {steps} solver steps\n"
        f"max top reaction {top:.6g} N, max tensile stress {stress / 1e6:.4g} MPa, "
        f"max bending moment {moment:.4g} N m"
    )
