"""Do the residuals of a fit look like measurement noise? The check behind the error bars.

The Gauss-Newton error bars (:mod:`vivjax.calibration._covariance`) take the residual
variance as the noise variance. That holds only when the model explains the data: when the
residuals hold signal the model cannot produce, ``s^2`` is larger than the noise but the
curvature of the loss, and so the error bars, bound only how far the noise can move the
fit, not how wrong the model is. :func:`noise_check` compares the residuals at the fitted
values with what the measurement noise alone would leave:

1. The noise of each measured channel the loss uses (per sensor, gauge or target for
   the per-point channels): the record's ``noise_std`` attribute of the dataset where it
   has one, else :func:`estimate_noise_std` of the samples in the run's window (of a
   column with missing samples, NaN, its finite ones). Rigid-cylinder runs: the channels
   of :data:`~vivjax.calibration._setups.CHANNELS` they measure. Flexible-riser runs:
   :data:`FLEXIBLE_NOISE_CHANNELS`, the cross-flow accelerations, the tension, the
   bending strain and the cross-flow and in-line tracking (the in-line accelerations
   enter no flexible term).
2. The residuals the noise alone gives, by Monte Carlo: with the simulated observations
   held at the fitted values, the measured series are perturbed by independent Gaussian
   noise of those standard deviations (``draws`` draws, a fixed seed), the measured
   statistics recomputed, and the change of the residual vector taken:
   ``E_noise = mean_k sum (r(m + e_k) - r(m))^2``. Only samples that enter the loss are
   perturbed (padding, missing samples and left-out sensors stay masked). For the
   ``time_series`` term this is ``sum_c sigma_c^2 / RMS_c^2`` exactly in expectation.
   For a per-point RMS term (accelerations, strain, cross-flow tracking) each point of
   n valid samples contributes ``sigma^2 / n + (sigma^2 (n - 1) / n / (2 RMS))^2``
   (the scatter of the RMS and the square of its bias, to O(sigma^2 / RMS^2) relative)
   over the term's normalisation squared; for a mean (tension, in-line deflection)
   ``sigma^2 / n`` over it, exactly. For the other statistics (frequency, modal
   amplitudes, PSD) it is the scatter *and* the bias that noise of that level puts into
   each, with no closed form needed.
3. The ratio ``rho = sqrt(sum r^2 / E_noise)`` over all residuals that carry data. For a
   model that explains the data, ``sum r^2`` is itself one such noise draw (less the
   p fitted directions), so ``rho`` is about 1 (slightly below); for the time-series
   term it is RMS(simulated - measured) / sigma.

The model is taken not to explain the data when ``rho > NOISE_FACTOR = 1.5``: the
unexplained part of the residuals then carries at least 1.25 times the noise variance
(``rho^2 - 1 >= 1.25``). The margin covers the scatter of ``rho`` itself (about
``1 / sqrt(2 n)`` for n residuals), that of a noise level estimated from the record (the
median estimator over m spectral ordinates scatters by about ``1.4 / sqrt(m)`` in
variance, 15 % at m = 100) and the solver tolerance of the fit; a misfit below it is
within what the noise level is known to.

:func:`estimate_noise_std` is the fall-back noise level of a channel without
``noise_std``: the median of the Hann-windowed periodogram over the upper half of the
band (from half the Nyquist frequency up). For white noise of variance sigma^2 each
ordinate is ``sigma^2 sum w^2`` times an exponential variable of median ln 2, so
``sigma^2 = median |X_k|^2 / (ln 2 sum w^2)`` (docs/references.md, periodogram of white
noise: Priestley 1981, Percival & Walden 1993); the median ignores a few harmonics of the
signal in that band. It assumes the signal has (almost) no power above half the Nyquist
frequency: records sampled well above their highest response frequency.

Imports :mod:`vivjax.calibration._losses` and :mod:`vivjax.calibration._problem`.
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax.calibration._losses import (
    FlexibleRunData,
    flexible_observation_residuals,
    observation_residuals,
    simulate_flexible_channels,
    simulate_observations,
    with_coefficients,
    with_flexible_measured,
    with_measured,
)
from vivjax.calibration._problem import CalibrationProblem, run_window
from vivjax.calibration._setups import CHANNELS

__all__ = ["NOISE_FACTOR", "NoiseCheck", "estimate_noise_std", "noise_check"]

#: residual RMS over the noise's above which the model does not explain the data
NOISE_FACTOR = 1.5
#: the warning of a fit whose residuals are not noise
WARNING = "the model does not explain the data: the error bars bound only the noise"
_DRAWS = 16
#: the channels of a flexible-riser run that its loss terms use, in the order of the noise
#: levels of :func:`_run_sigmas` (``acceleration_il`` enters no flexible term)
FLEXIBLE_NOISE_CHANNELS: tuple[str, ...] = (
    "acceleration_cf",
    "axial_tension",
    "strain",
    "tracking_cf",
    "tracking_il",
)
#: ``fold_in`` datum of the key of the strain and tracking noise of a draw: the cross-flow
#: and tension noise keep the two keys ``split`` gives (the draws of records without strain
#: or tracking are those of the cross-flow and tension check alone)
_EXTRA_CHANNELS = 0x6E6F6973


def estimate_noise_std(signal) -> np.ndarray:
    """The standard deviation of white measurement noise in ``signal`` (nt,) or (nt,
    points) from the median of its Hann-windowed periodogram above half the Nyquist
    frequency (module docstring). Returns () or (points,) in the signal's units."""
    x = np.asarray(signal, dtype=np.float64)
    x = x - x.mean(axis=0)
    n = x.shape[0]
    w = np.hanning(n)
    spectrum = np.abs(np.fft.rfft(x * (w if x.ndim == 1 else w[:, None]), axis=0)) ** 2
    upper = spectrum[spectrum.shape[0] // 2 :]
    return np.sqrt(np.median(upper, axis=0) / (np.log(2.0) * np.sum(w**2)))


@dataclass(frozen=True)
class NoiseCheck:
    """The outcome of :func:`noise_check`: ``ratio`` rho (sqrt of the residual sum of
    squares over the noise's), ``factor`` the threshold, ``explained`` (rho <= factor),
    ``run_ratios`` per run (record path, run name) -> rho of that run, ``noise_sources``
    per run and channel: ``"record"`` (``noise_std``) or ``"estimated"``, ``message``
    (one line), ``residual_sum_squares`` (sum r^2) and ``noise_sum_squares`` (E_noise),
    over all runs, of which ``ratio`` is the square root of the quotient."""

    ratio: float
    factor: float
    explained: bool
    run_ratios: dict
    noise_sources: dict
    message: str
    residual_sum_squares: float = float("nan")
    noise_sum_squares: float = float("nan")


def _window_index(time: np.ndarray, window) -> np.ndarray:
    if window is None:
        return np.arange(time.size)
    return np.flatnonzero((time >= window[0] - 1e-12) & (time <= window[1] + 1e-12))


def _estimate(x) -> np.ndarray:
    """:func:`estimate_noise_std` of a channel (nt,) or (nt, points) that may have NaN
    samples (missing): a column with NaN from its finite samples, one with fewer than 4
    finite samples 0 (it enters no term)."""
    x = np.asarray(x, dtype=np.float64)
    finite = np.isfinite(x)
    if finite.all():
        return estimate_noise_std(x)
    if x.ndim == 1:
        kept = x[finite]
        return estimate_noise_std(kept) if kept.size >= 4 else np.zeros(())
    return np.array([float(_estimate(x[:, j])) for j in range(x.shape[1])])


def _sigma(run, name: str, index: np.ndarray, sources: dict):
    """The noise std of a channel of ``run`` (record attribute, else estimated)."""
    noise = run.noise_std or {}
    if name in noise:
        sources[name] = "record"
        return np.asarray(noise[name], dtype=np.float64)
    sources[name] = "estimated"
    return _estimate(np.asarray(getattr(run, name))[index])


def _points(run, name: str, index: np.ndarray, sources: dict, count: int) -> np.ndarray:
    """The noise std (count,) of a per-point channel of a flexible run; zeros when the run
    does not measure it (its samples are masked: nothing to perturb)."""
    if getattr(run, name) is None:
        return np.zeros(count)
    return np.broadcast_to(_sigma(run, name, index, sources), (count,)).astype(np.float64)


def _run_sigmas(problem: CalibrationProblem, record, names, flexible):
    """Per run: the noise std of each channel used by the loss, and the sources.
    ``flexible``: None for a rigid-cylinder batch, else the batch's FlexibleRunData (its
    sensor, gauge and target counts); a flexible run's levels are a tuple in the order of
    :data:`FLEXIBLE_NOISE_CHANNELS`."""
    sigmas: list = []
    sources: dict[str, dict] = {}
    runs = {r.name: r for r in record.runs}
    for name in names:
        run = runs[name]
        index = _window_index(np.asarray(run.time), run_window(problem.config, run)[0])
        src: dict = {}
        if flexible is not None:
            ns = run.acceleration_cf.shape[1]
            cf = _points(run, "acceleration_cf", index, src, ns)
            tension = (
                _sigma(run, "axial_tension", index, src)
                if run.axial_tension is not None
                else np.zeros(())
            )
            ng = flexible.measured_strain.shape[-1]
            nk = flexible.measured_track_cf.shape[-1]
            sigmas.append(
                (
                    cf,
                    np.asarray(tension).reshape(()),
                    _points(run, "strain", index, src, ng),
                    _points(run, "tracking_cf", index, src, nk),
                    _points(run, "tracking_il", index, src, nk),
                )
            )
        else:
            s = np.zeros(len(CHANNELS))
            for i, channel in enumerate(CHANNELS):
                if getattr(run, channel) is not None:
                    s[i] = float(np.asarray(_sigma(run, channel, index, src)).reshape(()))
            sigmas.append(s)
        sources[name] = src
    return sigmas, sources


def noise_check(
    problem: CalibrationProblem,
    values: dict,
    *,
    factor: float = NOISE_FACTOR,
    draws: int = _DRAWS,
    seed: int = 0,
) -> NoiseCheck:
    """Compare the residuals at the fitted ``values`` (per key, flat) with those that the
    channels' measurement noise alone gives (module docstring)."""
    params = problem.parameters
    vals = {k: jnp.asarray(v) for k, v in values.items()}
    hydro = params.hydrodynamics(problem.base_hydrodynamics, vals)
    lift = params.lift_fields(vals)
    key = jax.random.PRNGKey(seed)
    total_r2 = total_noise = 0.0
    run_ratios, noise_sources = {}, {}
    records = {str(p): rec for p, rec in zip(problem.config.records, problem.records, strict=True)}
    for batch, names, path in zip(
        problem.batches, problem.run_names, problem.batch_records, strict=True
    ):
        flexible = isinstance(batch.data, FlexibleRunData)
        sigmas, sources = _run_sigmas(
            problem, records[str(path)], names, batch.data if flexible else None
        )
        for name in names:
            noise_sources[(str(path), name)] = sources[name]
        key, sub = jax.random.split(key)
        if flexible:
            sig = tuple(
                jnp.asarray(np.stack([s[i] for s in sigmas]))
                for i in range(len(FLEXIBLE_NOISE_CHANNELS))
            )
            r0, dr = _flexible_draws(hydro, lift, batch, sig, sub, draws)
        else:
            r0, dr = _rigid_draws(hydro, lift, batch, jnp.asarray(np.stack(sigmas)), sub, draws)
        r2 = np.sum(np.asarray(r0) ** 2, axis=-1)  # (runs,)
        e2 = np.mean(np.sum(np.asarray(dr) ** 2, axis=-1), axis=0)  # (runs,)
        total_r2 += float(np.sum(r2))
        total_noise += float(np.sum(e2))
        for name, a, b in zip(names, r2, e2, strict=True):
            run_ratios[(str(path), name)] = float(np.sqrt(a / b)) if b > 0 else float("inf")
    ratio = float(np.sqrt(total_r2 / total_noise)) if total_noise > 0 else float("inf")
    explained = bool(ratio <= factor)
    message = f"residual RMS / noise RMS = {ratio:.3g} (threshold {factor:g}): " + (
        "the residuals are noise" if explained else WARNING
    )
    return NoiseCheck(
        ratio,
        float(factor),
        explained,
        run_ratios,
        noise_sources,
        message,
        residual_sum_squares=float(total_r2),
        noise_sum_squares=float(total_noise),
    )


@eqx.filter_jit
def _rigid_draws(hydro, lift, batch, sigma, key, draws: int):
    """Residuals at the fitted values (runs, m) and their changes under ``draws`` noise
    draws (draws, runs, m)."""

    def one(model, data, s, k):
        sim = simulate_observations(with_coefficients(model, hydro, lift), data, batch.settings)
        r0 = observation_residuals(sim, data)

        def change(kk):
            e = jax.random.normal(kk, data.measured.shape) * s[:, None] * data.mask
            return observation_residuals(sim, data, with_measured(data, data.measured + e)) - r0

        return r0, jax.vmap(change)(jax.random.split(k, draws))

    keys = jax.random.split(key, sigma.shape[0])
    r0, dr = jax.vmap(one)(batch.models, batch.data, sigma, keys)
    return r0, jnp.swapaxes(dr, 0, 1)


@eqx.filter_jit
def _flexible_draws(hydro, lift, batch, sigma, key, draws: int):
    """As :func:`_rigid_draws` for flexible-riser runs: ``sigma`` the noise levels of
    :data:`FLEXIBLE_NOISE_CHANNELS`, each (runs, ...); every measured channel perturbed
    (:func:`_flexible_changes`)."""

    def one(model, data, s, k):
        model = with_coefficients(model, hydro, lift)
        obs = simulate_flexible_channels(model, data, batch.settings)
        return _flexible_changes(obs, data, s, k, draws)

    keys = jax.random.split(key, sigma[0].shape[0])
    r0, dr = jax.vmap(one)(batch.models, batch.data, sigma, keys)
    return r0, jnp.swapaxes(dr, 0, 1)


def _flexible_changes(obs: dict, data: FlexibleRunData, sigma, key, draws: int):
    """The residuals (m,) of one flexible run at the simulated channels ``obs``
    (:func:`~vivjax.calibration._losses.simulate_flexible_channels`) and their changes
    (draws, m) when the measured cross-flow accelerations, tension, strain and tracking
    are perturbed by independent Gaussian noise of the levels ``sigma`` (a tuple in the
    order of :data:`FLEXIBLE_NOISE_CHANNELS`). Only samples that enter the loss are
    perturbed: masked ones (padding, NaN in the record, left-out sensors) stay as they
    are."""
    s_cf, s_t, s_strain, s_tcf, s_til = sigma
    cf, tension = obs["acceleration_cf"], obs["axial_tension"]
    strain, tracking = obs["strain"], (obs["tracking_cf"], obs["tracking_il"])
    r0 = flexible_observation_residuals(cf, tension, data, strain=strain, tracking=tracking)
    mask = data.mask[:, None]

    def change(kk):
        k1, k2 = jax.random.split(kk)
        k3, k4, k5 = jax.random.split(jax.random.fold_in(kk, _EXTRA_CHANNELS), 3)

        def noise(k, x, s, valid):
            return jax.random.normal(k, x.shape) * s * valid

        e_cf = noise(k1, data.measured_cf, s_cf, mask * data.valid_cf)
        e_t = noise(k2, data.measured_tension, s_t, data.mask)
        e_st = noise(k3, data.measured_strain, s_strain, mask * data.valid_strain)
        e_tcf = noise(k4, data.measured_track_cf, s_tcf, mask * data.valid_track_cf)
        e_til = noise(k5, data.measured_track_il, s_til, mask * data.valid_track_il)
        ref = with_flexible_measured(
            data,
            data.measured_cf + e_cf,
            data.measured_tension + e_t,
            strain=data.measured_strain + e_st,
            tracking=(data.measured_track_cf + e_tcf, data.measured_track_il + e_til),
        )
        r = flexible_observation_residuals(cf, tension, data, ref, strain=strain, tracking=tracking)
        return r - r0

    return r0, jax.vmap(change)(jax.random.split(key, draws))
