"""Residuals of rigid-cylinder runs: the measured side of a run and its residual vector.

A run's residual vector has a fixed length (``n_channels * nt + n_statistics``; padded
samples and missing channels are zero), so runs of a record stack into one batch.
Terms (each normalised so runs of different size weigh fairly):

- ``time_series``: for each measured channel c of :data:`vivjax.calibration._setups.CHANNELS`,
  ``(sim - meas) / (RMS(meas) sqrt(n))`` over the n samples in the window: the mean squared
  error relative to the mean square of the measurement. For forced and fixed tests, whose
  response is deterministic.
- ``mean_drag``: ``(mean F_sim - mean F_meas) / |mean F_meas|`` of ``force_drag``.
- ``rms_amplitude``: relative error of the RMS (about the mean) of ``displacement_cf``.
- ``rms_lift``: relative error of the RMS (about the mean) of ``force_lift``.
- ``frequency``: relative error of the dominant frequency of ``displacement_cf`` (or of
  ``force_lift`` when no displacement was measured): the centroid of the squared
  periodogram (Hann window) on a band of +-50 % around the measured peak, a smooth,
  phase-free and differentiable estimate.

Statistics are what free-vibration tests can be fitted to (phases are not reproducible);
see docs/theory.md on gradients through long oscillatory runs.

Imports :mod:`vivjax.calibration._samples`, :mod:`vivjax.calibration._setups`,
:mod:`vivjax.calibration._solves`, :mod:`vivjax._model`, :mod:`vivjax._physics.dynamics` and
:mod:`vivjax._solvers.simulate`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._physics.dynamics import State
from vivjax._solvers.simulate import initial_state
from vivjax.calibration._samples import padded_times, spectral_peak, window_samples
from vivjax.calibration._setups import CHANNELS, observe
from vivjax.calibration._solves import SolveSettings, solve_states

__all__ = [
    "STATISTICS",
    "TERMS",
    "RunData",
    "make_run_data",
    "observation_residuals",
    "run_residuals",
    "simulate_observations",
    "statistics",
    "with_measured",
]

#: Statistics terms, in the order of the statistics part of a run's residual vector.
STATISTICS: tuple[str, ...] = ("mean_drag", "rms_amplitude", "rms_lift", "frequency")
#: All loss terms.
TERMS: tuple[str, ...] = ("time_series", *STATISTICS)
_CH = {name: i for i, name in enumerate(CHANNELS)}


class RunData(eqx.Module):
    """The measured side of one run, padded to ``nt`` samples (arrays; stackable).

    ``ts`` (nt,) s sample times (padding continues the last step), ``t0`` start of the
    simulation (s), ``mask`` (nt,) 1 inside the fitting window, ``measured`` (channels, nt),
    ``present`` (channels,) 1 where the channel was measured, ``scale`` (channels,) RMS of
    the measurement, ``weights`` (terms,) of each term for this run (0 where the data it
    needs are missing), ``stats`` (statistics,) the measured statistics, ``stat_scale``
    (statistics,) their normalisation, ``freq_grid`` (64,) Hz band of the frequency
    estimate, ``freq_onehot`` (channels,) the channel it uses.
    """

    ts: Float[Array, " time"]
    t0: Float[Array, ""]
    mask: Float[Array, " time"]
    measured: Float[Array, "channels time"]
    present: Float[Array, " channels"]
    scale: Float[Array, " channels"]
    weights: Float[Array, " terms"]
    stats: Float[Array, " statistics"]
    stat_scale: Float[Array, " statistics"]
    freq_grid: Float[Array, " frequencies"]
    freq_onehot: Float[Array, " channels"]


def statistics(
    series, mask, ts, freq_grid, freq_onehot
) -> tuple[Float[Array, " channels"], Float[Array, " channels"], Float[Array, ""]]:
    """Mean, RMS about the mean and dominant frequency of each channel over the window.

    ``series`` (channels, nt). Returns ``(mean (channels,), rms (channels,), frequency ())``.
    """
    n = jnp.sum(mask)
    mean = jnp.sum(series * mask, axis=-1) / n
    dev = (series - mean[:, None]) * mask
    ms = jnp.sum(dev**2, axis=-1) / n
    # double where: no NaN gradients for a channel that is identically zero
    rms = jnp.where(ms > 0, jnp.sqrt(jnp.where(ms > 0, ms, 1.0)), 0.0)
    x = jnp.sum(freq_onehot[:, None] * dev, axis=0)
    # Hann window over the masked span (its position in samples).
    idx = jnp.cumsum(mask) - 1.0
    window = mask * 0.5 * (1.0 - jnp.cos(2.0 * jnp.pi * idx / jnp.maximum(n - 1.0, 1.0)))
    phase = 2.0 * jnp.pi * freq_grid[:, None] * ts[None, :]
    re = jnp.sum(window * x * jnp.cos(phase), axis=-1)
    im = jnp.sum(window * x * jnp.sin(phase), axis=-1)
    power = (re**2 + im**2) ** 2
    peak = jax.lax.stop_gradient(jnp.max(power))
    power = power / jnp.where(peak > 0, peak, 1.0)
    total = jnp.sum(power)
    safe_total = jnp.where(total > 0, total, 1.0)
    freq = jnp.where(total > 0, jnp.sum(freq_grid * power) / safe_total, jnp.mean(freq_grid))
    return mean, rms, freq


def make_run_data(
    run,
    *,
    window: tuple[float, float] | None = None,
    max_samples: int | None = None,
    warmup: float = 0.0,
    nt: int | None = None,
    weights: dict[str, float] | None = None,
    channels: tuple[str, ...] | None = None,
    window_key: str = "calibration.data.window",
) -> RunData:
    """The measured side of a run, in the window ``[t_start, t_end]`` (record time, s).

    Samples are thinned to at most ``max_samples`` (every k-th), padded to ``nt``; the
    simulation starts ``warmup`` seconds before the first sample. ``weights`` maps term
    names to weights (missing terms weigh 0); ``channels`` limits the time-series term
    (default every measured channel). Raises ``ValueError`` for a window with < 4 samples
    (naming ``window_key``, where the window came from).
    """
    weights = dict(weights or {"time_series": 1.0})
    index, ts, nt, mask = window_samples(run, window, max_samples, nt, window_key)
    ts_pad = padded_times(ts, nt, ts[-1] - ts[-2])
    measured = np.zeros((len(CHANNELS), nt))
    present = np.zeros(len(CHANNELS))
    for i, name in enumerate(CHANNELS):
        data = getattr(run, name)
        if data is not None:
            measured[i, : index.size] = np.asarray(data)[index]
            present[i] = 1.0
    scale = np.sqrt(np.sum(measured**2 * mask, axis=-1) / index.size)
    present = np.where(scale > 0, present, 0.0)
    scale = np.where(scale > 0, scale, 1.0)
    if channels is not None:
        present_ts = present * np.array([c in channels for c in CHANNELS], dtype=float)
    else:
        present_ts = present

    # The frequency estimate: displacement_cf, else force_lift; band around the peak.
    f_channel = "displacement_cf" if present[_CH["displacement_cf"]] else "force_lift"
    onehot = np.array([c == f_channel for c in CHANNELS], dtype=float)
    x = measured[_CH[f_channel], : index.size]
    x = x - x.mean()
    _, freq_grid, has_power = spectral_peak(x, ts)

    mean, rms, freq = (
        np.asarray(a)
        for a in statistics(
            jnp.asarray(measured),
            jnp.asarray(mask),
            jnp.asarray(ts_pad),
            jnp.asarray(freq_grid),
            jnp.asarray(onehot),
        )
    )
    stats = np.array(
        [mean[_CH["force_drag"]], rms[_CH["displacement_cf"]], rms[_CH["force_lift"]], freq]
    )
    needs = {
        "mean_drag": present[_CH["force_drag"]] * (abs(stats[0]) > 0),
        "rms_amplitude": present[_CH["displacement_cf"]] * (stats[1] > 0),
        "rms_lift": present[_CH["force_lift"]] * (stats[2] > 0),
        "frequency": float(present[_CH[f_channel]] and has_power),
        "time_series": float(np.any(present_ts)),
    }
    w = np.array([weights.get(term, 0.0) * needs[term] for term in TERMS])
    stat_scale = np.where(np.abs(stats) > 0, np.abs(stats), 1.0)
    return RunData(
        ts=jnp.asarray(ts_pad),
        t0=jnp.asarray(ts[0] - warmup),
        mask=jnp.asarray(mask),
        measured=jnp.asarray(measured),
        present=jnp.asarray(present_ts),
        scale=jnp.asarray(scale),
        weights=jnp.asarray(w),
        stats=jnp.asarray(stats),
        stat_scale=jnp.asarray(stat_scale),
        freq_grid=jnp.asarray(freq_grid),
        freq_onehot=jnp.asarray(onehot),
    )


def simulate_observations(
    model: Model, data: RunData, settings: SolveSettings
) -> Float[Array, "channels time"]:
    """Simulate one run and return its observations (channels, nt)."""
    y0 = initial_state(model, model.boundary.anchor)
    nt = data.ts.shape[0]
    if settings.kinematic:
        states = State(
            position=jnp.broadcast_to(y0.position, (nt, *y0.position.shape)),
            velocity=jnp.zeros((nt, *y0.velocity.shape)),
            lift=jnp.broadcast_to(y0.lift, (nt, *y0.lift.shape)),
            inline=None
            if y0.inline is None
            else jnp.broadcast_to(y0.inline, (nt, *y0.inline.shape)),
        )
    else:
        states = solve_states(model, y0, data.t0, data.ts, settings)
    obs = observe(model, data.ts, states)
    return jnp.stack([obs[c] for c in CHANNELS])


def observation_residuals(
    sim, data: RunData, reference: RunData | None = None
) -> Float[Array, " residuals"]:
    """The residual vector of one run from its simulated observations ``sim`` (channels,
    nt): the measurements and measured statistics of ``reference`` (default ``data``),
    the window, weights and normalisation of ``data``."""
    ref = data if reference is None else reference
    n = jnp.sum(data.mask)
    w = jnp.sqrt(data.weights)
    ts_res = (sim - ref.measured) * data.mask / (data.scale[:, None] * jnp.sqrt(n))
    ts_res = w[0] * data.present[:, None] * ts_res
    mean, rms, freq = statistics(sim, data.mask, data.ts, data.freq_grid, data.freq_onehot)
    sim_stats = jnp.stack(
        [mean[_CH["force_drag"]], rms[_CH["displacement_cf"]], rms[_CH["force_lift"]], freq]
    )
    stat_res = w[1:] * (sim_stats - ref.stats) / data.stat_scale
    return jnp.concatenate([ts_res.reshape(-1), stat_res])


def with_measured(data: RunData, measured) -> RunData:
    """``data`` with other measurements ``measured`` (channels, nt) and the measured
    statistics recomputed from them (window, weights and normalisation kept)."""
    mean, rms, freq = statistics(measured, data.mask, data.ts, data.freq_grid, data.freq_onehot)
    stats = jnp.stack(
        [mean[_CH["force_drag"]], rms[_CH["displacement_cf"]], rms[_CH["force_lift"]], freq]
    )
    return eqx.tree_at(lambda d: (d.measured, d.stats), data, (measured, stats))


def run_residuals(
    model: Model, data: RunData, settings: SolveSettings
) -> Float[Array, " residuals"]:
    """The residual vector of one run (length channels * nt + statistics)."""
    return observation_residuals(simulate_observations(model, data, settings), data)
