"""Residuals of flexible-riser runs: the measured side of a run and its residual vector.

A flexible-riser run is measured by accelerometers along the riser (cross-flow and
in-line), the top tension and, where the record has them, strain gauges and optical
tracking targets. Its residual vector holds one part per term of :data:`FLEXIBLE_TERMS`
(see :func:`flexible_run_residuals`): phase-free statistics (RMS profiles, the dominant
frequency, modal amplitudes, a power spectrum, means), since the response of a free
riser is not reproducible sample by sample. NaN samples are missing and enter no term.

Imports :mod:`vivjax.calibration._modal`, :mod:`vivjax.calibration._samples`,
:mod:`vivjax.calibration._setups`, :mod:`vivjax.calibration._solves`, :mod:`vivjax._model`
and :mod:`vivjax._solvers.simulate`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from vivjax._model import Model
from vivjax._solvers.simulate import initial_state
from vivjax.calibration._modal import modal_amplitudes
from vivjax.calibration._samples import padded_times, spectral_peak, window_samples
from vivjax.calibration._setups import GaugeOperator, observe_flexible
from vivjax.calibration._solves import SolveSettings, solve_states

__all__ = [
    "FLEXIBLE_TERMS",
    "FlexibleRunData",
    "flexible_observation_residuals",
    "flexible_run_residuals",
    "flexible_statistics",
    "make_flexible_run_data",
    "no_gauges",
    "simulate_flexible_channels",
    "simulate_flexible_observations",
    "strain_statistics",
    "tracking_statistics",
    "with_flexible_measured",
]

#: Loss terms of flexible-riser runs, in the order of their weights.
FLEXIBLE_TERMS: tuple[str, ...] = (
    "rms_amplitude",
    "frequency",
    "modal_amplitude",
    "psd",
    "mean_tension",
    "rms_strain",
    "rms_displacement",
    "mean_deflection",
)
_N_PSD = 64


def no_gauges(nodes: int) -> GaugeOperator:
    """A stand-in for a riser without strain gauges: one gauge that sees nothing."""
    return GaugeOperator(jnp.zeros((1, nodes)), jnp.zeros((1, 2)))


class FlexibleRunData(eqx.Module):
    """The measured side of one flexible-riser run, padded to ``nt`` samples (stackable).

    ``ts``, ``t0``, ``mask`` as :class:`RunData`; ``measured_cf`` / ``measured_il`` (nt,
    sensors) m/s2, ``measured_tension`` (nt,) N; ``sensor_weights`` (sensors, nodes)
    interpolation to the sensors; ``projector`` (modes, sensors) modal projection;
    ``weights`` (terms,) per :data:`FLEXIBLE_TERMS`; ``rms`` (sensors,) measured CF RMS;
    ``frequency`` () dominant CF frequency; ``modal`` (modes,) modal amplitudes; ``psd``
    (64,) sensor-mean CF power on ``psd_grid``; ``mean_tension`` (); ``freq_grid`` (64,)
    band of the frequency estimate; ``dt`` () sample step; ``f_low`` () Hz cut-off of the
    double integration, or 0 when modal amplitudes are of accelerations.

    ``valid_cf`` (nt, sensors) is 1 for a cross-flow sample that enters the loss and 0 for
    a missing one (NaN in the record, stored as 0) or one of an excluded sensor;
    ``sensor_on`` (sensors,) 0 for an excluded sensor. Strain gauges: ``gauges`` (a
    :class:`~vivjax.calibration._setups.GaugeOperator`; one blind gauge without gauges),
    ``measured_strain`` (nt, gauges), ``valid_strain`` (nt, gauges) as ``valid_cf``,
    ``rms_strain`` (gauges,) the measured RMS strain. Optical tracking: ``target_weights``
    (targets, nodes) interpolation to the targets (one blind target without targets),
    ``measured_track_cf`` / ``measured_track_il`` (nt, targets) m, ``valid_track_cf`` /
    ``valid_track_il`` as ``valid_cf``, ``rms_track`` (targets,) the measured cross-flow
    RMS, ``mean_track`` (targets,) the measured mean in-line displacement.
    """

    ts: Float[Array, " time"]
    t0: Float[Array, ""]
    mask: Float[Array, " time"]
    measured_cf: Float[Array, "time sensors"]
    measured_il: Float[Array, "time sensors"]
    measured_tension: Float[Array, " time"]
    sensor_weights: Float[Array, "sensors nodes"]
    projector: Float[Array, "modes sensors"]
    weights: Float[Array, " terms"]
    rms: Float[Array, " sensors"]
    frequency: Float[Array, ""]
    modal: Float[Array, " modes"]
    psd: Float[Array, " psd"]
    mean_tension: Float[Array, ""]
    freq_grid: Float[Array, " frequencies"]
    psd_grid: Float[Array, " psd"]
    dt: Float[Array, ""]
    f_low: Float[Array, ""]
    valid_cf: Float[Array, "time sensors"]
    sensor_on: Float[Array, " sensors"]
    gauges: GaugeOperator
    measured_strain: Float[Array, "time gauges"]
    valid_strain: Float[Array, "time gauges"]
    rms_strain: Float[Array, " gauges"]
    target_weights: Float[Array, "targets nodes"]
    measured_track_cf: Float[Array, "time targets"]
    measured_track_il: Float[Array, "time targets"]
    valid_track_cf: Float[Array, "time targets"]
    valid_track_il: Float[Array, "time targets"]
    rms_track: Float[Array, " targets"]
    mean_track: Float[Array, " targets"]


def _power(x, mask, ts, grid):
    """Hann-windowed periodogram (grid,) of each column of x (time, points), averaged over
    the columns that have samples. ``mask`` (time, points): 1 for a sample that counts; each
    column's Hann window spans its own samples."""
    n = jnp.sum(mask, axis=0)
    safe_n = jnp.maximum(n, 1.0)
    idx = jnp.cumsum(mask, axis=0) - 1.0
    window = mask * 0.5 * (1.0 - jnp.cos(2.0 * jnp.pi * idx / jnp.maximum(n - 1.0, 1.0)))
    mean = jnp.sum(x * mask, axis=0) / safe_n
    xw = jnp.where(mask > 0, x - mean, 0.0) * window
    phase = 2.0 * jnp.pi * grid[:, None] * ts[None, :]
    re = jnp.cos(phase) @ xw
    im = jnp.sin(phase) @ xw
    columns = jnp.maximum(jnp.sum((n > 0).astype(x.dtype)), 1.0)
    return jnp.sum((re**2 + im**2) / safe_n, axis=-1) / columns


def _masked_rms(x, mask):
    """RMS about the mean of each column of x (time, points) over its mask (time, points);
    0 for a column without samples. Masked samples (NaN stored as 0) never enter."""
    n = jnp.maximum(jnp.sum(mask, axis=0), 1.0)
    mean = jnp.sum(jnp.where(mask > 0, x, 0.0), axis=0) / n
    ms = jnp.sum(jnp.where(mask > 0, x - mean, 0.0) ** 2, axis=0) / n
    return jnp.where(ms > 0, jnp.sqrt(jnp.where(ms > 0, ms, 1.0)), 0.0)


def strain_statistics(strain, data: FlexibleRunData) -> Float[Array, " gauges"]:
    """RMS (gauges,) about the mean of a strain record (time, gauges) over its samples."""
    return _masked_rms(strain, data.mask[:, None] * data.valid_strain)


def tracking_statistics(
    track_cf, track_il, data: FlexibleRunData
) -> tuple[Float[Array, " targets"], Float[Array, " targets"]]:
    """``(rms (targets,), mean (targets,))``: the RMS about the mean of the cross-flow and
    the mean of the in-line displacement (time, targets) of the tracking targets, each
    over its valid samples."""
    mask = data.mask[:, None]
    rms = _masked_rms(track_cf, mask * data.valid_track_cf)
    valid = mask * data.valid_track_il
    n = jnp.maximum(jnp.sum(valid, axis=0), 1.0)
    mean = jnp.sum(jnp.where(valid > 0, track_il, 0.0), axis=0) / n
    return rms, mean


def flexible_statistics(
    cf, tension, data: FlexibleRunData
) -> tuple[Array, Array, Array, Array, Array]:
    """(rms (sensors,), frequency (), modal (modes,), psd (64,), mean tension ()) of a
    cross-flow acceleration record cf (time, sensors) and tension (time,).

    Each sensor's RMS and spectrum use its own valid samples (``data.valid_cf``); the
    modal projection, which needs every sensor at once, uses the samples at which every
    sensor that is not excluded has one."""
    mask, n = data.mask, jnp.sum(data.mask)
    valid = mask[:, None] * data.valid_cf
    rms = _masked_rms(cf, valid)
    power = _power(cf, valid, data.ts, data.freq_grid) ** 2
    peak = jax.lax.stop_gradient(jnp.max(power))
    power = power / jnp.where(peak > 0, peak, 1.0)
    total = jnp.sum(power)
    freq = jnp.where(
        total > 0,
        jnp.sum(data.freq_grid * power) / jnp.where(total > 0, total, 1.0),
        jnp.mean(data.freq_grid),
    )
    integrate = data.f_low > 0
    row = mask * jnp.prod(jnp.where(data.sensor_on > 0, data.valid_cf, 1.0), axis=1)
    cf_rows = jnp.where(valid > 0, cf, 0.0)
    modal_acc = modal_amplitudes(cf_rows, data.projector, row)
    modal_disp = modal_amplitudes(
        cf_rows, data.projector, row, data.dt, jnp.where(integrate, data.f_low, 1.0)
    )
    modal = jnp.where(integrate, modal_disp, modal_acc)
    psd = _power(cf, valid, data.ts, data.psd_grid)
    mean_tension = jnp.sum(tension * mask) / n
    return rms, freq, modal, psd, mean_tension


def make_flexible_run_data(
    run,
    sensor_weights: np.ndarray,
    projector: np.ndarray,
    *,
    window: tuple[float, float] | None = None,
    max_samples: int | None = None,
    warmup: float = 0.0,
    nt: int | None = None,
    weights: dict[str, float] | None = None,
    f_low: float = 0.0,
    window_key: str = "calibration.data.window",
    gauges: GaugeOperator | None = None,
    sensor_on=None,
    gauge_on=None,
    target_weights: np.ndarray | None = None,
    target_on=None,
) -> FlexibleRunData:
    """The measured side of a flexible-riser run (see :func:`make_run_data` for `window`,
    `max_samples`, `warmup`, `nt`, `weights`). `f_low` > 0: modal amplitudes of
    displacement (double integration above `f_low` Hz); 0: of acceleration. `gauges`: the
    strain gauges of the record (:func:`~vivjax.calibration._setups.gauge_operator`), for
    ``strain``; `target_weights` (targets, nodes) interpolation to the optical-tracking
    targets, for ``tracking_cf`` / ``tracking_il``. `sensor_on` (sensors,) / `gauge_on`
    (gauges,) / `target_on` (targets,): 0 for a sensor / gauge / target left out of the
    loss (default: all in; the projector should not use a left-out sensor).
    NaN samples are missing: they enter no term. Raises ``ValueError`` for a window with
    < 4 samples or a run without ``acceleration_cf``."""
    weights = dict(weights or {"rms_amplitude": 1.0})
    if run.acceleration_cf is None:
        raise ValueError(
            f"run {run.name!r}: no acceleration_cf; the flexible-riser loss terms "
            "use the cross-flow accelerations"
        )
    index, ts, nt, mask = window_samples(run, window, max_samples, nt, window_key)
    dt = float(np.median(np.diff(ts)))
    ts_pad = padded_times(ts, nt, dt)
    ns = sensor_weights.shape[0]
    if gauges is None:
        gauges = no_gauges(sensor_weights.shape[1])
    ng = gauges.weights.shape[0]
    if target_weights is None:
        target_weights = np.zeros((1, sensor_weights.shape[1]))
    nk = target_weights.shape[0]

    def padded(x, shape):
        out = np.zeros(shape)
        if x is not None:
            out[: index.size] = np.asarray(x)[index]
        return out

    def validity(x, shape, on):
        """1 where a sample is there (not NaN, within the run, sensor not left out)."""
        out = np.zeros(shape)
        if x is not None:
            out[: index.size] = np.isfinite(np.asarray(x)[index])
        on = np.ones(shape[1]) if on is None else np.asarray(on, dtype=np.float64)
        return out * on[None, :]

    valid_cf = validity(run.acceleration_cf, (nt, ns), sensor_on)
    valid_strain = validity(run.strain, (nt, ng), gauge_on)
    cf = np.nan_to_num(padded(run.acceleration_cf, (nt, ns))) * valid_cf
    il = np.nan_to_num(padded(run.acceleration_il, (nt, ns)))
    tension = padded(run.axial_tension, (nt,))
    strain = np.nan_to_num(padded(run.strain, (nt, ng))) * valid_strain
    valid_tcf = validity(run.tracking_cf, (nt, nk), target_on)
    valid_til = validity(run.tracking_il, (nt, nk), target_on)
    track_cf = np.nan_to_num(padded(run.tracking_cf, (nt, nk))) * valid_tcf
    track_il = np.nan_to_num(padded(run.tracking_il, (nt, nk))) * valid_til
    # dominant frequency: peak of the sensor-summed spectrum; bands around it
    seen = valid_cf[: index.size]
    col_mean = np.sum(cf[: index.size], axis=0) / np.maximum(np.sum(seen, axis=0), 1.0)
    x = (cf[: index.size] - col_mean) * seen
    f_peak, freq_grid, has_power = spectral_peak(x, ts)
    psd_grid = np.linspace(0.1 * f_peak, min(3.0 * f_peak, 0.5 / dt), _N_PSD)
    data = FlexibleRunData(
        ts=jnp.asarray(ts_pad),
        t0=jnp.asarray(ts[0] - warmup),
        mask=jnp.asarray(mask),
        measured_cf=jnp.asarray(cf),
        measured_il=jnp.asarray(il),
        measured_tension=jnp.asarray(tension),
        sensor_weights=jnp.asarray(sensor_weights),
        projector=jnp.asarray(projector),
        weights=jnp.zeros(len(FLEXIBLE_TERMS)),
        rms=jnp.zeros(ns),
        frequency=jnp.zeros(()),
        modal=jnp.zeros(projector.shape[0]),
        psd=jnp.zeros(_N_PSD),
        mean_tension=jnp.zeros(()),
        freq_grid=jnp.asarray(freq_grid),
        psd_grid=jnp.asarray(psd_grid),
        dt=jnp.asarray(dt),
        f_low=jnp.asarray(float(f_low)),
        valid_cf=jnp.asarray(valid_cf),
        sensor_on=jnp.asarray(np.ones(ns) if sensor_on is None else sensor_on, dtype=float),
        gauges=gauges,
        measured_strain=jnp.asarray(strain),
        valid_strain=jnp.asarray(valid_strain),
        rms_strain=jnp.zeros(ng),
        target_weights=jnp.asarray(target_weights),
        measured_track_cf=jnp.asarray(track_cf),
        measured_track_il=jnp.asarray(track_il),
        valid_track_cf=jnp.asarray(valid_tcf),
        valid_track_il=jnp.asarray(valid_til),
        rms_track=jnp.zeros(nk),
        mean_track=jnp.zeros(nk),
    )
    rms, freq, modal, psd, mean_tension = (
        np.asarray(a) for a in flexible_statistics(data.measured_cf, data.measured_tension, data)
    )
    rms_strain = np.asarray(strain_statistics(data.measured_strain, data))
    rms_track, mean_track = (
        np.asarray(a)
        for a in tracking_statistics(data.measured_track_cf, data.measured_track_il, data)
    )
    needs = {
        "rms_amplitude": float(np.any(rms > 0)),
        "frequency": float(has_power),
        "modal_amplitude": float(np.any(modal > 0)),
        "psd": float(np.any(psd > 0)),
        "mean_tension": float(run.axial_tension is not None and abs(mean_tension) > 0),
        "rms_strain": float(np.any(rms_strain > 0)),
        "rms_displacement": float(np.any(rms_track > 0)),
        "mean_deflection": float(np.any(np.abs(mean_track) > 0)),
    }
    w = np.array([weights.get(term, 0.0) * needs[term] for term in FLEXIBLE_TERMS])
    values = (w, rms, freq, modal, psd, mean_tension, rms_strain, rms_track, mean_track)
    return eqx.tree_at(
        lambda d: (
            d.weights,
            d.rms,
            d.frequency,
            d.modal,
            d.psd,
            d.mean_tension,
            d.rms_strain,
            d.rms_track,
            d.mean_track,
        ),
        data,
        tuple(jnp.asarray(a) for a in values),
    )


def simulate_flexible_channels(
    model: Model, data: FlexibleRunData, settings: SolveSettings
) -> dict[str, Array]:
    """Simulate one flexible-riser run: :func:`~vivjax.calibration._setups.observe_flexible`
    at ``data.ts`` with the run's gauges and tracking targets (``acceleration_cf``,
    ``acceleration_il``, ``axial_tension``, ``strain``, ``tracking_cf``, ``tracking_il``)."""
    y0 = initial_state(model, model.boundary.anchor)
    states = solve_states(model, y0, data.t0, data.ts, settings)
    return observe_flexible(
        model, data.ts, states, data.sensor_weights, data.gauges, data.target_weights
    )


def simulate_flexible_observations(
    model: Model, data: FlexibleRunData, settings: SolveSettings
) -> tuple[Array, Array, Array]:
    """Simulate one flexible-riser run: ``(acceleration_cf (nt, sensors), acceleration_il
    (nt, sensors), axial_tension (nt,))``."""
    obs = simulate_flexible_channels(model, data, settings)
    return obs["acceleration_cf"], obs["acceleration_il"], obs["axial_tension"]


def flexible_run_residuals(
    model: Model, data: FlexibleRunData, settings: SolveSettings
) -> Float[Array, " residuals"]:
    """The residual vector of one flexible-riser run (sensors + 1 + modes + 64 + 1 +
    gauges).

    ``rms_amplitude``: per sensor ``(rms_sim - rms_meas) / (mean rms_meas sqrt(sensors))``
    (mean and count over the sensors that are not left out); ``frequency``: relative error;
    ``modal_amplitude``: ``(A_sim - A_meas) / |A_meas|`` (vector norm over modes); ``psd``:
    ``(P_sim - P_meas) / |P_meas|`` on the PSD grid (a normalised, phase-free spectral
    distance); ``mean_tension``: relative error; ``rms_strain``: per gauge as
    ``rms_amplitude``, of the bending strain; ``rms_displacement``: per tracking target as
    ``rms_amplitude``, of ``tracking_cf``; ``mean_deflection``: per target
    ``(mean_sim - mean_meas) / (mean |mean_meas| sqrt(targets))`` of ``tracking_il``.
    """
    obs = simulate_flexible_channels(model, data, settings)
    return flexible_observation_residuals(
        obs["acceleration_cf"],
        obs["axial_tension"],
        data,
        strain=obs["strain"],
        tracking=(obs["tracking_cf"], obs["tracking_il"]),
    )


def _per_point_scale(measured_rms, on):
    """mean RMS over the points in use times sqrt(their count), the normalisation that
    makes a per-point RMS term a relative error of the profile."""
    count = jnp.sum(on)
    mean = jnp.sum(measured_rms * on) / jnp.maximum(count, 1.0)
    return mean * jnp.sqrt(jnp.maximum(count, 1.0))


def flexible_observation_residuals(
    cf,
    tension,
    data: FlexibleRunData,
    reference: FlexibleRunData | None = None,
    strain=None,
    tracking=None,
) -> Float[Array, " residuals"]:
    """The residual vector of one flexible-riser run from its simulated cross-flow
    accelerations ``cf`` (nt, sensors), tension (nt,) and bending strain ``strain`` (nt,
    gauges; None: the ``rms_strain`` part is zero) and tracking ``(cf, il)`` (each (nt,
    targets); None: the tracking parts are zero): the measured statistics of
    ``reference`` (default ``data``), the weights and normalisation of ``data``."""
    ref = data if reference is None else reference
    rms, freq, modal, psd, mean_tension = flexible_statistics(cf, tension, data)
    w = jnp.sqrt(data.weights)

    def scaled(x, ref, scale):
        return (x - ref) / jnp.where(scale > 0, scale, 1.0)

    gauge_on = (jnp.sum(data.valid_strain, axis=0) > 0).astype(data.rms_strain.dtype)
    if strain is None:
        strain_res = jnp.zeros_like(data.rms_strain)
    else:
        strain_res = w[5] * scaled(
            strain_statistics(strain, data),
            ref.rms_strain,
            _per_point_scale(data.rms_strain, gauge_on),
        )
    if tracking is None:
        track_rms_res = track_mean_res = jnp.zeros_like(data.rms_track)
    else:
        rms_t, mean_t = tracking_statistics(tracking[0], tracking[1], data)
        on_cf = (jnp.sum(data.valid_track_cf, axis=0) > 0).astype(rms_t.dtype)
        on_il = (jnp.sum(data.valid_track_il, axis=0) > 0).astype(rms_t.dtype)
        track_rms_res = w[6] * scaled(rms_t, ref.rms_track, _per_point_scale(data.rms_track, on_cf))
        track_mean_res = w[7] * scaled(
            mean_t, ref.mean_track, _per_point_scale(jnp.abs(data.mean_track), on_il)
        )
    parts = [
        w[0] * scaled(rms, ref.rms, _per_point_scale(data.rms, data.sensor_on)),
        w[1:2] * scaled(freq, ref.frequency, jnp.abs(data.frequency)),
        w[2] * scaled(modal, ref.modal, jnp.sqrt(jnp.sum(data.modal**2))),
        w[3] * scaled(psd, ref.psd, jnp.sqrt(jnp.sum(data.psd**2))),
        w[4:5] * scaled(mean_tension, ref.mean_tension, jnp.abs(data.mean_tension)),
        strain_res,
        track_rms_res,
        track_mean_res,
    ]
    return jnp.concatenate(parts)


def with_flexible_measured(
    data: FlexibleRunData, cf, tension, strain=None, tracking=None
) -> FlexibleRunData:
    """``data`` with other measured cross-flow accelerations ``cf`` (nt, sensors) and
    tension (nt,), and where given other measured bending strain ``strain`` (nt, gauges)
    and tracking ``(cf, il)`` (each (nt, targets)), and the measured statistics recomputed
    from them (over ``data``'s masks: masked samples stay out)."""
    rms, freq, modal, psd, mean_tension = flexible_statistics(cf, tension, data)
    out = eqx.tree_at(
        lambda d: (
            d.measured_cf,
            d.measured_tension,
            d.rms,
            d.frequency,
            d.modal,
            d.psd,
            d.mean_tension,
        ),
        data,
        (cf, tension, rms, freq, modal, psd, mean_tension),
    )
    if strain is not None:
        out = eqx.tree_at(
            lambda d: (d.measured_strain, d.rms_strain),
            out,
            (strain, strain_statistics(strain, data)),
        )
    if tracking is not None:
        rms_track, mean_track = tracking_statistics(tracking[0], tracking[1], data)
        out = eqx.tree_at(
            lambda d: (d.measured_track_cf, d.measured_track_il, d.rms_track, d.mean_track),
            out,
            (tracking[0], tracking[1], rms_track, mean_track),
        )
    return out
