"""Predictions from coefficient tables: the free-vibration response curve of a
spring-mounted rigid cylinder, and the RMS strain profile of flexible-riser runs.

A forced-oscillation campaign gives the excitation Ce(A/D, f D / U) and the added mass
Ca(A/D, f D / U); :func:`free_response_curve` carries them to the free vibration of an
elastically mounted cylinder, the test that checks them. The cylinder is one segment of
unit length across the flow, free only cross-flow, on a spring k and a damper c per unit
length (the two halves at its two nodes), with the ``response`` lift model: the
cross-flow force Ce (1/2) rho D U^2 in phase with the cross-flow velocity, the added mass
Ca rho pi D^2 / 4 and the Morison drag CD on the relative velocity (its fluid damping), A/D
and f D / U from the estimator carried in the lift state (docs/lift_models.md). With the
mass ratio m* = m / (rho pi D^2 / 4) and the still-water natural frequency f_n at Ca = 1,

    k = (2 pi f_n)^2 (m* + 1) rho pi D^2 / 4,   c = 2 zeta sqrt(k (m* + 1) rho pi D^2 / 4),

so with another Ca the cylinder vibrates at f_n sqrt((m* + 1) / (m* + Ca)). Each flow speed
U = U_r f_n D is one case of a vmapped Dopri5 solve from rest; over the window the
amplitude is A/D = sqrt(2) RMS(y) / D and the frequency that of the upward mean
crossings. :func:`lock_in_range` gives the reduced-velocity range around the peak where
A/D is at least half its peak.

Imports :mod:`vivjax._io` and :mod:`vivjax._solvers`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax._io.build import build_model, initial_positions
from vivjax._io.config import parse_config
from vivjax._precision import require_x64
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax.calibration._losses import (
    FlexibleRunData,
    flexible_statistics,
    simulate_flexible_channels,
    strain_statistics,
    with_coefficients,
)

__all__ = [
    "FreeResponseCurve",
    "StrainPrediction",
    "flexible_strain_prediction",
    "free_response_curve",
    "lock_in_range",
]


@dataclass
class FreeResponseCurve:
    """A response curve: ``reduced_velocity`` U / (f_n D), ``amplitude_ratio`` A/D,
    ``frequency_ratio`` f / f_n (NaN where the cylinder does not oscillate), ``ok`` (the
    solve finished), each (n_speeds,); ``natural_frequency`` f_n (Hz) at Ca = 1."""

    reduced_velocity: np.ndarray
    amplitude_ratio: np.ndarray
    frequency_ratio: np.ndarray
    ok: np.ndarray
    natural_frequency: float


def _toml_value(value) -> str:
    return f'"{value}"' if isinstance(value, str) else repr(float(value))


def _cylinder_text(
    *,
    diameter,
    mass_ratio,
    damping_ratio,
    natural_frequency,
    water_density,
    excitation,
    added_mass,
    drag,
    lift,
    strouhal,
    filter_cycles,
) -> str:
    displaced = water_density * math.pi * diameter**2 / 4.0
    mass = mass_ratio * displaced
    k = (2.0 * math.pi * natural_frequency) ** 2 * (mass + displaced)
    c = 2.0 * damping_ratio * math.sqrt(k * (mass + displaced))
    return f"""
[environment]
water_depth = 100.0
water_density = {float(water_density)!r}
gravity = 0.0
[environment.current]
profile = "uniform"
surface_speed = 1.0
[riser]
length = 1.0
segments = 1
outer_diameter = {float(diameter)!r}
mass_per_length = {float(mass)!r}
axial_stiffness = 1.0e8
bending_stiffness = 1.0
[riser.bottom]
position = [0.0, 0.0, -10.0]
condition = "free"
[riser.top]
position = [0.0, 1.0, -10.0]
condition = "free"
[[riser.supports]]
node = "bottom"
stiffness = [0.0, 0.0, {k / 2!r}]
damping = [0.0, 0.0, {c / 2!r}]
[[riser.supports]]
node = "top"
stiffness = [0.0, 0.0, {k / 2!r}]
damping = [0.0, 0.0, {c / 2!r}]
[hydrodynamics]
drag_normal = {_toml_value(drag)}
added_mass_normal = {_toml_value(added_mass)}
lift = {_toml_value(lift)}
strouhal = {_toml_value(strouhal)}
[hydrodynamics.lift_model]
model = "response"
excitation = {_toml_value(excitation)}
filter_cycles = {float(filter_cycles)!r}
phases = "correlated"
seed = 1
"""


def _oscillation(ts: np.ndarray, y: np.ndarray, diameter: float) -> tuple[float, float]:
    """``(A/D, f)`` of a window: sqrt(2) RMS / D and the rate of upward mean crossings."""
    amp = math.sqrt(2.0) * float(np.std(y)) / diameter
    up = np.flatnonzero(np.diff(np.sign(y - np.mean(y))) > 0)
    if len(up) < 3:
        return amp, float("nan")
    return amp, (len(up) - 1) / float(ts[up[-1]] - ts[up[0]])


def free_response_curve(
    reduced_velocity,
    *,
    excitation: str | Path = "synthetic",
    added_mass: str | Path | float = 1.0,
    drag: str | Path | float = 1.2,
    lift: str | Path | float = 0.3,
    strouhal: float = 0.2,
    diameter: float = 0.325,
    mass_ratio: float = 2.5,
    damping_ratio: float = 0.005,
    natural_frequency: float = 0.5,
    water_density: float = 1000.0,
    filter_cycles: float = 5.0,
    duration: float = 240.0,
    window: float = 80.0,
    samples: int = 4001,
    base_dir: str | Path = ".",
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> FreeResponseCurve:
    """The free cross-flow response of the spring-mounted cylinder (module docstring) at
    each reduced velocity U_r = U / (f_n D).

    **Arguments:** `excitation` Ce(A/D, f D / U) (a built-in name or a table file, as
    ``hydrodynamics.lift_model.excitation``); `added_mass`, `drag`, `lift` a constant or a
    table (file names relative to `base_dir`; a fitted-table file works for each);
    `strouhal` St; `mass_ratio` m*; `damping_ratio` zeta; `natural_frequency` f_n (Hz) in
    still water at Ca = 1; `duration` of each run from rest (s) and the `window` at its
    end (s) sampled at `samples` points; `rtol`, `atol` of Dopri5.
    """
    require_x64()
    ur = np.atleast_1d(np.asarray(reduced_velocity, dtype=np.float64))
    if window >= duration:
        raise ValueError(f"window = {window}: must be shorter than duration = {duration}")
    text = _cylinder_text(
        diameter=diameter,
        mass_ratio=mass_ratio,
        damping_ratio=damping_ratio,
        natural_frequency=natural_frequency,
        water_density=water_density,
        excitation=excitation,
        added_mass=added_mass,
        drag=drag,
        lift=lift,
        strouhal=strouhal,
        filter_cycles=filter_cycles,
    )
    config = parse_config(text, base_dir=base_dir)
    model, _ = build_model(config)
    fixed = model.boundary.fixed.at[:, :2].set(True)  # cross-flow (z) only
    model = eqx.tree_at(lambda m: m.boundary.fixed, model, fixed)
    y0 = initial_state(model, jnp.asarray(initial_positions(config)))
    ts = jnp.linspace(duration - window, duration, samples)
    z0 = float(initial_positions(config)[0, 2])

    def run(speed):
        m = eqx.tree_at(lambda m: m.environment.current.speeds, model, jnp.full((1,), speed))
        sol = solve_dynamics(
            m, y0, 0.0, duration, ts, rtol=rtol, atol=atol, max_steps=1_000_000, throw=False
        )
        return sol.ys.position[:, 0, 2] - z0, sol.result == diffrax.RESULTS.successful

    speeds = jnp.asarray(ur * natural_frequency * diameter)
    z, ok = eqx.filter_jit(jax.vmap(run))(speeds)
    z, ok, t = np.asarray(z), np.asarray(ok), np.asarray(ts)
    amp = np.full(ur.shape, np.nan)
    freq = np.full(ur.shape, np.nan)
    for i in range(len(ur)):
        if ok[i] and np.all(np.isfinite(z[i])):
            amp[i], f = _oscillation(t, z[i], diameter)
            freq[i] = f / natural_frequency
    return FreeResponseCurve(ur, amp, freq, ok, float(natural_frequency))


def lock_in_range(curve: FreeResponseCurve, fraction: float = 0.5) -> tuple[float, float]:
    """``(U_r start, U_r end)`` of the range of reduced velocity around the peak where A/D
    is at least ``fraction`` of its peak, each end interpolated linearly between the two
    cases that bracket the crossing (NaN for an end not bracketed: the range starts or ends
    outside the curve)."""
    ur, a = (
        curve.reduced_velocity,
        np.where(np.isfinite(curve.amplitude_ratio), curve.amplitude_ratio, 0.0),
    )
    k = int(np.argmax(a))
    level = fraction * a[k]
    i = k
    while i > 0 and a[i - 1] >= level:
        i -= 1
    j = k
    while j + 1 < len(a) and a[j + 1] >= level:
        j += 1

    def cross(k0, k1):
        return float(ur[k0] + (level - a[k0]) * (ur[k1] - ur[k0]) / (a[k1] - a[k0]))

    start = cross(i - 1, i) if i > 0 else float("nan")
    end = cross(j, j + 1) if j + 1 < len(a) else float("nan")
    return start, end


@dataclass
class StrainPrediction:
    """The RMS bending strain of one flexible-riser run over its window: ``run`` and
    ``record`` (names), ``gauge_arc_length`` (gauges,) m from the bottom end, ``measured``
    and ``predicted`` (gauges,) RMS about the mean (NaN at a gauge without samples or left
    out), ``measured_frequency`` and ``predicted_frequency`` (Hz) the dominant cross-flow
    frequency (the ``frequency`` statistic of the accelerometers; NaN without them)."""

    run: str
    record: str
    gauge_arc_length: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    measured_frequency: float
    predicted_frequency: float

    @property
    def relative_error(self) -> np.ndarray:
        """predicted / measured - 1 per gauge."""
        return self.predicted / self.measured - 1.0

    @property
    def profile_error(self) -> float:
        """|predicted - measured| / |measured| over the gauges (vector norms): the relative
        error of the RMS strain profile."""
        ok = np.isfinite(self.measured) & np.isfinite(self.predicted)
        diff = self.predicted[ok] - self.measured[ok]
        return float(np.linalg.norm(diff) / np.linalg.norm(self.measured[ok]))


def flexible_strain_prediction(problem, values: dict) -> list[StrainPrediction]:
    """Simulate every flexible-riser run of ``problem`` (a
    :class:`~vivjax.calibration._problem.CalibrationProblem`, built as for a fit, over each
    run's window and after its warm-up) with the coefficient ``values`` (a fit's
    ``result.values``, or the parameters' values by key) and compare the RMS strain at its
    gauges with the record's. Runs without strain gauges are skipped."""
    require_x64()
    values = {k: jnp.asarray(v) for k, v in values.items()}
    hydro = problem.parameters.hydrodynamics(problem.base_hydrodynamics, values)
    lift = problem.parameters.lift_fields(values)
    out = []
    for b, names, path in zip(
        problem.batches, problem.run_names, problem.batch_records, strict=True
    ):
        if not isinstance(b.data, FlexibleRunData):
            continue
        record = problem.records[list(problem.config.records).index(path)]
        gauges = record.model.gauge_arc_length
        if gauges is None:
            continue

        def one(model, data, b=b):
            obs = simulate_flexible_channels(
                with_coefficients(model, hydro, lift), data, b.settings
            )
            _, freq, *_ = flexible_statistics(obs["acceleration_cf"], obs["axial_tension"], data)
            return strain_statistics(obs["strain"], data), freq

        sim, freq = eqx.filter_jit(jax.vmap(one))(b.models, b.data)
        meas, meas_freq = np.asarray(b.data.rms_strain), np.asarray(b.data.frequency)
        on = np.asarray(jnp.sum(b.data.valid_strain, axis=1) > 0)
        has_cf = np.asarray(jnp.sum(b.data.valid_cf, axis=(1, 2)) > 0)
        for i, name in enumerate(names):
            n = len(gauges)
            out.append(
                StrainPrediction(
                    run=name,
                    record=Path(path).name,
                    gauge_arc_length=np.asarray(gauges, dtype=float),
                    measured=np.where(on[i, :n], np.asarray(meas)[i, :n], np.nan),
                    predicted=np.where(on[i, :n], np.asarray(sim)[i, :n], np.nan),
                    measured_frequency=float(meas_freq[i]) if has_cf[i] else math.nan,
                    predicted_frequency=float(freq[i]) if has_cf[i] else math.nan,
                )
            )
    return out
