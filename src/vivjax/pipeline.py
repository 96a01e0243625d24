"""What the CLI verbs do, as functions: config -> model -> statics / modes / dynamics -> HDF5.

Each returns plain NumPy results and a short human summary, so notebooks and scripts can
call them as well as the ``vivjax`` command.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from ._precision import require_x64
from .build import build_model, initial_positions
from .config import Config
from .dynamics import State
from .io import ResultWriter, write_static_file
from .modes import Modes, solve_modes
from .results import batched_dynamic_results, static_results
from .simulate import initial_state, simulate
from .statics import StaticSolution, solve_statics
from .structure import joint_arc_length


@dataclass
class StaticsOutcome:
    model: object
    settings: object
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
        f"max bending moment {r['bending_moment'].max():.4g} N m, max tensile stress "
        f"{r['max_tensile_stress'].max() / 1e6:.4g} MPa",
    ]
    return "\n".join(lines)


def write_statics(config: Config, path, out: StaticsOutcome, modes: Modes | None = None):
    write_static_file(path, config.text, out.arc, out.results, modes)


def run_modes(config: Config, count: int) -> tuple[StaticsOutcome, Modes]:
    out = run_statics(config)
    return out, solve_modes(out.model, out.solution.position, count)


def modes_summary(modes: Modes) -> str:
    f = ", ".join(f"{x:.5g}" for x in modes.frequency)
    return f"natural frequencies [Hz]: {f}"


def run_dynamics(config: Config, path, progress=None, resume: bool = False):
    """Statics, then the time integration streamed to ``path``; returns (statics, summary).

    With ``resume=True`` an interrupted run continues from the checkpoint in
    ``path.partial``: the chunks after it are the same as in an uninterrupted run, so the
    file ends up the same.
    """
    out = run_statics(config)
    model, st = out.model, out.settings
    y0 = initial_state(model, jnp.asarray(out.solution.position))
    done = 0
    if resume:
        writer, ck = ResultWriter.resume(path, config.text)
        if ck is not None:
            y0 = State(position=jnp.asarray(ck["position"]), velocity=jnp.asarray(ck["velocity"]),
                       lift=jnp.asarray(ck["lift"]))
            done = ck["outputs"]
    else:
        writer = ResultWriter(path, config.text, out.arc, out.results)
    n_total = int(round(st.duration / st.output_interval))
    stats = {"max_top": 0.0, "max_stress": 0.0, "max_moment": 0.0, "n": 0}

    with writer:

        def on_chunk(times, states):
            q = batched_dynamic_results(
                model, jnp.asarray(times), jnp.asarray(states.position),
                jnp.asarray(states.velocity), jnp.asarray(states.lift),
            )
            q = {k: np.asarray(v) for k, v in q.items()}
            writer.append(times, q)
            writer.checkpoint(times[-1], states.position[-1], states.velocity[-1],
                              states.lift[-1])
            stats["max_top"] = max(stats["max_top"], float(np.linalg.norm(q["reaction_top"],
                                                                          axis=-1).max()))
            stats["max_stress"] = max(stats["max_stress"], float(q["max_tensile_stress"].max()))
            stats["max_moment"] = max(stats["max_moment"], float(q["bending_moment"].max()))
            stats["n"] += len(times)

        steps = 0
        if done < n_total:
            traj = simulate(
                model, y0, (n_total - done) * st.output_interval, st.output_interval,
                solver=st.solver, rtol=st.rtol, atol=st.atol, max_steps=st.max_steps,
                time_step=st.time_step, step_position=out.solution.position,
                chunk_outputs=st.chunk_outputs, start_index=done,
                on_chunk=on_chunk, progress=progress,
            )
            steps = traj.steps
    resumed = f" (resumed at t = {done * st.output_interval:g} s)" if done else ""
    summary = (
        f"{statics_summary(out)}\n"
        f"dynamics: {st.duration:g} s simulated{resumed}, {stats['n']} outputs, "
        f"{steps} solver steps\n"
        f"max top reaction {stats['max_top']:.6g} N, max tensile stress "
        f"{stats['max_stress'] / 1e6:.4g} MPa, max bending moment {stats['max_moment']:.4g} N m"
    )
    return out, summary
