"""The simulated runs of a synthetic record (:mod:`vivjax.calibration._synth`), one function
per record kind: the set-ups' models (:mod:`vivjax.calibration._setups`) with the inline
coefficient tables of ``[synth.hydrodynamics]`` placed on them, every run simulated with
the true coefficients at the config's tolerances and step budget (a solve that is not finite
raises :class:`~vivjax._solvers.simulate.SimulationError` naming its run), and the noisy
channels the sensors measure (:mod:`vivjax.calibration._synth_noise`).

Imports :mod:`vivjax._io.records`, :mod:`vivjax._physics.coefficients`,
:mod:`vivjax._solvers.simulate` and, of the calibration package, losses and setups.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax._io.records import Run
from vivjax._physics.coefficients import CoefficientTable
from vivjax._solvers.simulate import SimulationError, default_max_steps, initial_state
from vivjax.calibration._losses import (
    SolveSettings,
    make_run_data,
    simulate_observations,
    solve_states,
    solve_status,
)
from vivjax.calibration._setups import (
    CHANNELS,
    FLEXIBLE_CHANNELS,
    gauge_operator,
    interpolation_matrix,
    observe_flexible,
)
from vivjax.calibration._synth_noise import _noisy, _noisy_run
from vivjax.calibration._synth_schema import DEFAULT_CHANNELS


def _split_inline_tables(hydro: dict) -> tuple[dict, dict]:
    """The hydrodynamics table without its inline ``{reynolds, values}`` tables, and those
    tables by key (the blocks ``lift_model`` and ``inline``, in-line VIV, are not tables)."""
    blocks = ("lift_model", "inline")
    inline = {k: v for k, v in hydro.items() if isinstance(v, dict) and k not in blocks}
    return {k: v for k, v in hydro.items() if k not in inline}, inline


def _coefficient_models(models, hydro_inline):
    """Models with the inline tables placed on their hydrodynamics."""
    for key, table in hydro_inline.items():
        coefficient = CoefficientTable(
            ("reynolds",),
            (np.asarray(table["reynolds"], float),),
            np.asarray(table["values"], float),
            "vivjax synth: inline table",
            key,
        )
        models = [
            eqx.tree_at(lambda m, key=key: getattr(m.hydrodynamics, key), m, coefficient)
            for m in models
        ]
    return models


def _settings(s: dict, model, duration: float, kinematic: bool = False) -> SolveSettings:
    budget = s["max_steps"] or default_max_steps(model, duration)
    return SolveSettings(rtol=s["rtol"], atol=s["atol"], max_steps=budget, kinematic=kinematic)


def _check_solve(s: dict, index: int, run: Run, model, t0, ts, settings, simulated) -> None:
    """Raise :class:`SimulationError` naming the run when its simulation is not finite."""
    if np.all(np.isfinite(simulated)):
        return
    out, _ = solve_status(model, jnp.asarray(t0), jnp.asarray(ts), settings)
    where = f"synth.runs.{index} ({run.name!r})"
    if bool(out):
        raise SimulationError(
            f"{where}: the solver ran out of its step budget "
            f"({settings.max_steps} steps); raise synth.max_steps"
        )
    raise SimulationError(
        f"{where}: the simulation is not finite; lower synth.rtol and synth.atol or check the model"
    )


def _simulate_rigid(s, record, models, noise, rng) -> list[Run]:
    kinematic = bool(np.all(np.asarray(models[0].boundary.fixed))) and (
        models[0].lift_model.n_states == 0
    )
    channels = s["channels"] or DEFAULT_CHANNELS[record.model.dof]
    simulate = eqx.filter_jit(simulate_observations)
    out = []
    for i, (run, model) in enumerate(zip(record.runs, models, strict=True)):
        data = make_run_data(run, max_samples=None)
        settings = _settings(s, model, float(run.time[-1] - run.time[0]), kinematic)
        sim = np.asarray(simulate(model, data, settings))
        _check_solve(s, i, run, model, data.t0, data.ts, settings, sim)
        noisy = {name: _noisy(sim[CHANNELS.index(name)], noise, rng) for name in channels}
        kept = {"forced_motion_cf": run.forced_motion_cf, "inclination_deg": run.inclination_deg}
        out.append(_noisy_run(run, noisy, noise, **kept))
    return out


def _simulate_flexible(s, record, models, noise, rng) -> list[Run]:
    info = record.model
    gauges = None
    if info.gauge_arc_length is not None:
        gauges = gauge_operator(
            models[0], info.gauge_arc_length, info.gauge_angle, info.gauge_radii()
        )
    targets = None
    if info.tracking_arc_length is not None:
        targets = jnp.asarray(
            interpolation_matrix(np.asarray(models[0].arc_length), info.tracking_arc_length)
        )
    have = {"strain": gauges is not None, "tracking_cf": targets is not None}
    have["tracking_il"] = have["tracking_cf"]
    channels = s["channels"] or tuple(c for c in FLEXIBLE_CHANNELS if have.get(c, True))
    weights = jnp.asarray(
        interpolation_matrix(np.asarray(models[0].arc_length), record.model.sensor_arc_length)
    )

    @eqx.filter_jit
    def simulate(model, ts, settings):
        y0 = initial_state(model, model.boundary.anchor)
        states = solve_states(model, y0, ts[0], ts, settings)
        return observe_flexible(model, ts, states, weights, gauges, targets)

    out = []
    for i, (run, model) in enumerate(zip(record.runs, models, strict=True)):
        settings = _settings(s, model, float(run.time[-1] - run.time[0]))
        ts = jnp.asarray(run.time)
        obs = jax.tree.map(np.asarray, simulate(model, ts, settings))
        _check_solve(
            s,
            i,
            run,
            model,
            ts[0],
            ts,
            settings,
            np.concatenate([np.ravel(v) for v in obs.values()]),
        )
        noisy = {name: _noisy(obs[name], noise, rng, axis=0) for name in channels}
        out.append(_noisy_run(run, noisy, noise))
    return out
