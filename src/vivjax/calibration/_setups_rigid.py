"""The rigid-cylinder set-up (:mod:`vivjax.calibration._setups`, which describes it):
:func:`rigid_cylinder_model`, one segment on springs and dampers held as the record's
``dof`` says (fixed, free cross-flow, free cross-flow and in-line, or driven in forced
cross-flow motion: a harmonic fitted to the measured motion, :func:`fit_harmonic`, or the
samples through a C2 spline), its axis inclined by the run's ``inclination_deg``
(:func:`inclined`).

Imports :mod:`vivjax._io` (records, config, build), :mod:`vivjax._model`,
:mod:`vivjax._physics.motion` and the shared parts
(:mod:`vivjax.calibration._setups_shared`).
"""

from __future__ import annotations

import math
from typing import cast

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import scipy.optimize

from vivjax._io.build import build_model
from vivjax._io.config import config_from_dict
from vivjax._io.records import ModelInfo, Record, Run
from vivjax._model import Model
from vivjax._physics.motion import AbstractMotion, HarmonicMotion, TableMotion
from vivjax.calibration._setups_shared import (
    SetupError,
    _flow_levels,
    _flow_note,
    _record_hydrodynamics,
    _with_flow,
    set_lift_modes,
)

_TOP_DEPTH = 1.0  # m of water above the cylinder's top end


_AXIAL_STIFFNESS_FACTOR = 1.0e6  # EA = factor * (total spring stiffness) * length


def fit_harmonic(time: np.ndarray, signal: np.ndarray) -> tuple[float, float, float, float]:
    """Least-squares fit of ``c + A sin(w t + phase)`` to a sampled signal.

    The frequency starts from the peak of a zero-padded periodogram and is refined with the
    amplitude and phase (SciPy ``least_squares``). Returns ``(A, period, phase, relative
    residual)``, the residual being RMS(misfit) / RMS(signal - mean).
    """
    t = np.asarray(time, dtype=np.float64)
    y = np.asarray(signal, dtype=np.float64) - np.mean(signal)
    dt = float(np.median(np.diff(t)))
    n = 8 * int(2 ** math.ceil(math.log2(t.size)))
    spectrum = np.abs(np.fft.rfft(y * np.hanning(t.size), n))
    freqs = np.fft.rfftfreq(n, dt)
    spectrum[0] = 0.0
    f0 = freqs[int(np.argmax(spectrum))]
    w0 = 2.0 * np.pi * max(f0, 1.0 / (t[-1] - t[0]))

    def misfit(p):
        a, b, c, w = p
        return a * np.sin(w * t) + b * np.cos(w * t) + c - y

    basis = np.stack([np.sin(w0 * t), np.cos(w0 * t), np.ones_like(t)], axis=1)
    a, b, c = np.linalg.lstsq(basis, y, rcond=None)[0]
    sol = scipy.optimize.least_squares(misfit, [a, b, c, w0], x_scale="jac")
    a, b, c, w = sol.x
    rms = float(np.sqrt(np.mean(y**2)))
    residual = float(np.sqrt(np.mean(sol.fun**2))) / rms if rms > 0 else 0.0
    amplitude = float(np.hypot(a, b))
    return amplitude, float(2.0 * np.pi / abs(w)), float(np.arctan2(b, a) * np.sign(w)), residual


def _moving_mass(info: ModelInfo) -> float:
    # a valid record gives mass or mass_per_length (the record check requires one)
    if info.mass is not None:
        return info.mass
    return cast(float, info.mass_per_length) * info.length


def _base_config(record: Record, hydrodynamics: dict) -> dict:
    info = record.model
    length = info.length
    mass = _moving_mass(info)
    dof = info.dof
    k_cf = info.stiffness_cf or 0.0
    k_il = info.stiffness_il or 0.0
    c_cf = 2.0 * (info.damping_ratio_cf or 0.0) * math.sqrt(k_cf * mass)
    c_il = 2.0 * (info.damping_ratio_il or 0.0) * math.sqrt(k_il * mass)
    if dof != "cf_il":
        k_il = c_il = 0.0
    if dof in ("fixed", "forced_cf"):
        k_cf = c_cf = 0.0
    spring = max(k_cf + k_il, mass * (2.0 * math.pi) ** 2)  # a 1 Hz scale when no springs
    supports = [
        {
            "node": node,
            "stiffness": [0.5 * k_il, 0.5 * k_cf, 0.0],
            "damping": [0.5 * c_il, 0.5 * c_cf, 0.0],
        }
        for node in ("bottom", "top")
    ]
    return {
        "environment": {
            "water_depth": 10.0 * length + 100.0,
            "water_density": record.water_density,
            "kinematic_viscosity": record.kinematic_viscosity,
            "current": {"profile": "uniform", "surface_speed": 1.0, "heading_deg": 0.0},
        },
        "riser": {
            "length": length,
            "segments": 1,
            "outer_diameter": info.diameter,
            "mass_per_length": mass / length,
            "axial_stiffness": _AXIAL_STIFFNESS_FACTOR * spring * length,
            "bending_stiffness": 1.0,
            "bottom": {"position": [0.0, 0.0, -_TOP_DEPTH - length], "condition": "free"},
            "top": {"position": [0.0, 0.0, -_TOP_DEPTH], "condition": "free"},
            "supports": supports,
        },
        "hydrodynamics": _record_hydrodynamics(record, hydrodynamics),
        "simulation": {"duration": 1.0, "output_interval": 1.0},
    }


def inclined(model: Model, inclination_deg: float | None) -> Model:
    """A rigid-cylinder ``model`` with its axis inclined by ``inclination_deg`` theta from
    the vertical towards +x (the top end kept, the bottom end moved to ``top - L (sin
    theta, 0, cos theta)``; the springs' anchors follow); unchanged for None or 0."""
    if not inclination_deg:
        return model
    theta = math.radians(float(inclination_deg))
    anchor = np.asarray(model.boundary.anchor, dtype=np.float64)
    length = float(np.linalg.norm(anchor[-1] - anchor[0]))
    axis = np.array([math.sin(theta), 0.0, math.cos(theta)])
    s = np.linspace(-1.0, 0.0, anchor.shape[0])[:, None]
    rotated = jnp.asarray(anchor[-1] + s * length * axis)
    return eqx.tree_at(
        lambda m: (m.boundary.anchor, m.boundary.support_anchor), model, (rotated, rotated)
    )


def _fixed_mask(dof: str) -> np.ndarray:
    held = {"fixed": (1, 1, 1), "forced_cf": (1, 1, 1), "cf": (1, 0, 1), "cf_il": (0, 0, 1)}
    return np.tile(np.array(held[dof], dtype=bool), (2, 1))


def rigid_cylinder_model(
    record: Record,
    runs: tuple[Run, ...] | list[Run],
    hydrodynamics: dict | None = None,
    *,
    motion: str = "harmonic",
    base_dir=".",
    table_samples: int | None = None,
    lift_modes: bool = True,
) -> tuple[list[Model], list[dict]]:
    """Models of a rigid-cylinder record's runs, one per run, all of one pytree structure.

    **Arguments:**

    - `record`: a rigid-cylinder :class:`Record`.
    - `runs`: the runs to model.
    - `hydrodynamics`: the ``[hydrodynamics]`` table of a vivjax config (coefficients,
      ``lift_model``), relative paths against `base_dir`; default the config defaults.
    - `motion`: for ``forced_cf``, ``"harmonic"`` (a sine fitted to ``forced_motion_cf``)
      or ``"table"`` (the samples through a C2 spline, padded to one length per record).
    - `table_samples`: length tables are padded to (default: the longest run).
    - `lift_modes`: set the component frequencies of a mode-tuned response lift model
      (:func:`set_lift_modes`); False leaves them to the caller (who changes coefficients
      first).

    **Returns:** ``(models, notes)``: per run a :class:`Model` and a dict of what was
    derived (``tow_speed`` (None for a current profile), ``current_profile`` (for a
    profile), ``speed_max`` the largest speed at a segment midpoint, ``reynolds`` of it, for
    forced runs ``amplitude``, ``period``, ``phase``, ``motion_residual``).

    **Raises:** :class:`SetupError` for a flexible-riser record, a forced run without
    ``forced_motion_cf``, an unknown ``motion``, an inclined run of a ``cf_il`` record.
    """
    if record.kind != "rigid_cylinder":
        raise SetupError(
            f"record kind {record.kind!r}: rigid_cylinder_model needs a "
            "'rigid_cylinder' record (use flexible_riser_model)"
        )
    if motion not in ("harmonic", "table"):
        raise SetupError(f"motion = {motion!r}: allowed are 'harmonic' and 'table'")
    dof = cast(str, record.model.dof)  # the record check requires dof of a rigid cylinder
    base, _ = build_model(config_from_dict(_base_config(record, hydrodynamics or {}), base_dir))
    fixed = jnp.asarray(_fixed_mask(dof))
    base = eqx.tree_at(lambda m: m.boundary.fixed, base, fixed)
    if table_samples is None:
        table_samples = max(run.time.size for run in runs)
    models, notes = [], []
    levels = _flow_levels(runs)
    for run in runs:
        if run.inclination_deg and dof == "cf_il":
            raise SetupError(
                f"run {run.name!r}: inclination_deg = {run.inclination_deg:g} with dof "
                "'cf_il' is not modelled (in-line motion of an inclined axis stretches it); "
                "inclined runs are modelled for dof 'fixed', 'cf' and 'forced_cf'"
            )
        model, at_segments = _with_flow(inclined(base, run.inclination_deg), run, levels)
        note = _flow_note(run, at_segments, record.model.diameter, record.kinematic_viscosity)
        if run.inclination_deg is not None:
            note["inclination_deg"] = run.inclination_deg
        if dof == "forced_cf":
            if run.forced_motion_cf is None:
                raise SetupError(f"run {run.name!r}: dof 'forced_cf' needs forced_motion_cf")
            if motion == "harmonic":
                amplitude, period, phase, residual = fit_harmonic(run.time, run.forced_motion_cf)
                note.update(
                    amplitude=amplitude, period=period, phase=phase, motion_residual=residual
                )
                end: AbstractMotion = HarmonicMotion(
                    amplitude=jnp.asarray([0.0, amplitude, 0.0]),
                    period=jnp.asarray(period),
                    phase=jnp.zeros(3) + phase,
                    ramp=jnp.asarray(0.0),
                )
            else:
                t = np.asarray(run.time)
                y = np.asarray(run.forced_motion_cf) - np.mean(run.forced_motion_cf)
                pad = table_samples - t.size
                if pad < 0:
                    raise SetupError(f"run {run.name!r}: more samples than table_samples")
                dt = t[-1] - t[-2]
                t = np.concatenate([t, t[-1] + dt * np.arange(1, pad + 1)])
                y = np.concatenate([y, np.full(pad, y[-1])])
                values = np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=1)
                end = TableMotion(times=jnp.asarray(t), values=jnp.asarray(values))
        else:
            end = HarmonicMotion(
                amplitude=jnp.zeros(3),
                period=jnp.asarray(1.0),
                phase=jnp.zeros(3),
                ramp=jnp.asarray(0.0),
            )
        model = eqx.tree_at(
            lambda m: (m.boundary.bottom_motion, m.boundary.top_motion), model, (end, end)
        )
        models.append(model)
        notes.append(note)
    return (set_lift_modes(models, dof) if lift_modes else models), notes
