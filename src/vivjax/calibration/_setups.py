"""Towing-tank set-ups as vivjax models, and the observation operators of their sensors.

Rigid cylinder: one segment of the record's diameter,
length and moving mass, hung vertically and fully submerged (top end 1 m below the mean
surface) in the run's flow along +x: a uniform current equal to the tow speed, or the run's
``current_profile`` (speed against depth below the mean surface, evaluated at the
segment midpoint; :func:`run_flow`). Runs of one record share one pytree structure: every
run's depth table is padded to the longest (below its last depth, with its last speed).
Gravity and buoyancy act along the (fixed) axis, so they never enter the observed forces.
The degrees of freedom follow ``/model`` ``dof``:

- ``fixed``: both nodes held in x, y and z;
- ``cf``: both nodes free in y (cross-flow), held in x and z;
- ``cf_il``: free in x and y, held in z;
- ``forced_cf``: held, with the measured ``forced_motion_cf`` imposed in y on both nodes,
  either as a harmonic ``A sin(w t + phase)`` fitted to the measured motion (``motion =
  "harmonic"``, robust to noise) or as the measured samples through a C2 spline
  (``motion = "table"``, any waveform).

A run's ``inclination_deg`` theta (record attribute, 0 <= theta < 90) inclines the
cylinder's axis from the vertical towards the tow direction, in the x-z plane: the top
end stays 1 m below the surface and the axis is ``t = (sin theta, 0, cos theta)``, so the
flow along +x meets it at theta from normal incidence, its normal component ``U cos
theta`` and its tangential one ``U sin theta`` (:func:`inclined`). Inclined runs are
modelled for ``fixed``, ``cf`` (y is normal to the plane of the axis and the flow) and
``forced_cf``; not for ``cf_il``, whose in-line motion would stretch the inclined axis
against its (very high) axial stiffness, a stiff mode the solvers would have to resolve.
The coefficients see the inclination through the segment's inclination ``atan2(|u_t|,
|u_n|) = theta`` deg (a table's ``inclination_deg`` axis, 0 in normal flow, the same
convention as the run attribute) and Re of ``|u_n|``.

The record's ``/model`` ``roughness_kd`` and ``turbulence_intensity``, where given, set
the model's ``hydrodynamics.roughness`` / ``turbulence_intensity`` (over the config's), for
tables with those axes; both set-ups do this.

Each node carries half of the record's spring ``stiffness_cf`` / ``stiffness_il`` and half
of the damper ``c = 2 zeta sqrt(k m)`` (``zeta`` the record's damping ratio, ``m`` the
moving mass: a structural damping ratio measured in air). With equal halves the cylinder
translates without rocking. The axial stiffness is set very high; it costs nothing because
z is held at both nodes.

Observation operators (:func:`observe`): ``displacement_cf`` / ``displacement_il`` are the
displacement of the segment midpoint from its rest position in y / x; ``force_drag`` /
``force_lift`` are the x / y components of the hydrodynamic force on the cylinder as a
dynamometer measures it (its inertia removed): drag + Froude-Krylov + lift -
(added-mass matrix) (segment acceleration), summed over segments. Buoyancy is not
hydrodynamic in this sense and is left out.

Each set-up is a model config built as a dict and validated by the model's config engine
(:func:`vivjax._io.config.config_from_dict`), then built by :func:`vivjax._io.build.build_model`.

Flexible risers: :func:`observe_flexible` also gives the bending strain at strain gauges
(:func:`gauge_operator`, :func:`bending_strain`; sign convention in docs/records.md).

Imports :mod:`vivjax._io` (records, config, build), :mod:`vivjax._model`,
:mod:`vivjax._physics`, :mod:`vivjax.post._stresses` (the joint curvature) and
:mod:`vivjax._solvers.modes`; nothing from the rest of :mod:`vivjax.calibration`.
"""

from __future__ import annotations

import math
from typing import Any, cast

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.optimize
from jaxtyping import Array, Float

from vivjax._errors import UserError
from vivjax._io.build import build_model
from vivjax._io.config import config_from_dict
from vivjax._io.records import ModelInfo, Record, Run
from vivjax._model import Model
from vivjax._physics.dynamics import State, accelerations, apply_constraints, inline_parts
from vivjax._physics.hydrodynamics import added_mass, lift_forces, morison_forces, segment_flow
from vivjax._physics.lift import ModalResponseLift
from vivjax._physics.motion import AbstractMotion, HarmonicMotion, TableMotion
from vivjax._physics.structure import pressure_tension, wall_tension
from vivjax._solvers.modes import with_lift_modes
from vivjax.post._stresses import joint_bending

__all__ = [
    "CHANNELS",
    "SetupError",
    "fit_harmonic",
    "hydrodynamic_force",
    "inclined",
    "observe",
    "rigid_cylinder_model",
    "run_flow",
    "set_lift_modes",
]

#: Rigid-cylinder observables, in the order used everywhere (residual vectors, plots).
CHANNELS: tuple[str, ...] = ("displacement_cf", "displacement_il", "force_drag", "force_lift")

_TOP_DEPTH = 1.0  # m of water above the cylinder's top end
_AXIAL_STIFFNESS_FACTOR = 1.0e6  # EA = factor * (total spring stiffness) * length


class SetupError(UserError, ValueError):
    """A record or run cannot be turned into a model (unsupported kind, missing data)."""


def needs_lift_modes(model: Model) -> bool:
    """Whether ``model`` has a mode-tuned response lift model whose component frequencies
    are still to be set (``components = "modes"`` without ``frequencies``)."""
    lift = model.lift_model
    return isinstance(lift, ModalResponseLift) and bool(
        np.any(np.isnan(np.asarray(lift.frequencies)))
    )


def set_lift_modes(models: list[Model], dof: str | None = None) -> list[Model]:
    """The models with the component frequencies of a mode-tuned response lift model set to
    their cross-flow wet natural frequencies (:func:`vivjax._solvers.modes.with_lift_modes`)
    at the rest position ``boundary.anchor`` (the static state of the calibration set-ups,
    which start there); unchanged for any other lift model. The frequencies are those of
    the coefficients the models carry (the starting values of a calibration) and stay fixed
    while coefficients are fitted.

    **Raises:** :class:`SetupError` for a forced-motion set-up (``dof = "forced_cf"``), which
    has no natural modes to tune to."""
    if not any(needs_lift_modes(m) for m in models):
        return list(models)
    if dof == "forced_cf":
        raise SetupError(
            "hydrodynamics.lift_model.components = 'modes': a forced-motion record "
            "(dof 'forced_cf') has no natural modes; give hydrodynamics.lift_model.frequencies"
        )
    return [with_lift_modes(m, m.boundary.anchor) for m in models]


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


def _record_hydrodynamics(record: Record, hydrodynamics: dict | None) -> dict:
    """``hydrodynamics`` with the record's ``/model`` ``roughness_kd`` and
    ``turbulence_intensity``, where the record gives them, as ``roughness`` and
    ``turbulence_intensity`` (the record wins over the config: it is what was tested). Keys
    set to None (a default not given) are dropped, so a validated table validates again."""

    def given(d: dict) -> dict:
        return {k: given(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}

    out = given(dict(hydrodynamics or {}))
    if record.model.roughness_kd is not None:
        out["roughness"] = float(record.model.roughness_kd)
    if record.model.turbulence_intensity is not None:
        out["turbulence_intensity"] = float(record.model.turbulence_intensity)
    return out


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


def run_flow(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """``(depths (K,), speeds (K,))`` of a run's flow along +x: ``[0], [tow_speed]`` for a
    tow at one speed, the two columns of ``current_profile`` otherwise (depth below the
    mean surface, m; speed, m/s; piecewise linear in depth, constant beyond the ends)."""
    if run.current_profile is None:
        # a valid run gives tow_speed or current_profile (the record check requires one)
        return np.zeros(1), np.array([float(cast(float, run.tow_speed))])
    profile = np.asarray(run.current_profile, dtype=np.float64)
    return profile[:, 0].copy(), profile[:, 1].copy()


def _flow_levels(runs) -> int:
    """The depth levels every run's current table is padded to (one pytree structure)."""
    return max(run_flow(run)[0].size for run in runs)


def _with_flow(model: Model, run: Run, levels: int) -> tuple[Model, np.ndarray]:
    """``model`` in the run's current (a :class:`~vivjax._physics.current.DepthProfileCurrent`
    of ``levels`` depths along +x, the table padded below its last depth with its last
    speed, which the constant extrapolation gives anyway), and the speeds at the segment
    midpoints (m/s). A run with a tow speed and one level is the same pytree with the same
    arrays as the uniform current of the set-up's config."""
    depths, speeds = run_flow(run)
    pad = levels - depths.size
    depths = np.concatenate([depths, depths[-1] + np.arange(1, pad + 1)])
    speeds = np.concatenate([speeds, np.full(pad, speeds[-1])])
    model = eqx.tree_at(
        lambda m: (
            m.environment.current.depths,
            m.environment.current.speeds,
            m.environment.current.headings,
        ),
        model,
        (jnp.asarray(depths), jnp.asarray(speeds), jnp.zeros(levels)),
    )
    anchor = np.asarray(model.boundary.anchor)
    mid_depth = np.maximum(-0.5 * (anchor[1:, 2] + anchor[:-1, 2]), 0.0)
    return model, np.interp(mid_depth, depths, speeds)


def _flow_note(run: Run, at_segments: np.ndarray, diameter: float, nu: float) -> dict:
    """``tow_speed`` (None for a profile), ``current_profile`` (for a profile),
    ``speed_max`` the largest |speed| at a segment midpoint and ``reynolds`` from it."""
    speed_max = float(np.max(np.abs(at_segments)))
    note: dict[str, Any] = {"tow_speed": run.tow_speed, "speed_max": speed_max}
    if run.current_profile is not None:
        note["current_profile"] = np.asarray(run.current_profile)
    note["reynolds"] = speed_max * diameter / nu
    return note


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


def hydrodynamic_force(model: Model, t, state: State) -> Float[Array, 3]:
    """Hydrodynamic force on the whole cylinder at time ``t`` (N), its inertia removed.

    drag + Froude-Krylov + lift - (added mass matrix) (segment acceleration), summed over
    segments; buoyancy is left out. The coefficients are those of the dynamics: with the
    ``response`` lift model, tables with amplitude_ratio / frequency_ratio axes take the
    estimator's A/D and f D / U from ``state.lift``; with in-line VIV (``model.inline``)
    its excitation and drag amplification from ``state.inline`` are in it.
    """
    r, v = apply_constraints(model, t, state.position, state.velocity)
    acc = accelerations(model, t, r, v, state.lift, inline=state.inline)[0]
    flow, extras = segment_flow(model, t, r, v, state.lift)
    seg_acc = 0.5 * (acc[1:] + acc[:-1])
    inline_force: Array | float = 0.0
    if model.inline is not None:
        inline_force, extras = inline_parts(model, state.inline, flow, extras)
    force = morison_forces(model, flow, extras) + lift_forces(model, state.lift, flow)
    force = force + inline_force
    force = force - jnp.einsum("sij,sj->si", added_mass(model, flow, extras), seg_acc)
    return jnp.sum(force, axis=0)


def observe(model: Model, ts: Float[Array, " time"], states: State) -> dict[str, Array]:
    """What the rigid-cylinder sensors measure at the times ``ts`` from saved states.

    ``states`` has a leading time axis. Returns a dict channel -> (time,) array with the
    keys of :data:`CHANNELS` (m and N).
    """
    rest = 0.5 * (model.boundary.anchor[1:] + model.boundary.anchor[:-1])

    def one(t, state):
        r, _ = apply_constraints(model, t, state.position, state.velocity)
        mid = jnp.mean(0.5 * (r[1:] + r[:-1]) - rest, axis=0)
        force = hydrodynamic_force(model, t, state)
        return jnp.stack([mid[1], mid[0], force[0], force[1]])

    out = jax.vmap(one)(ts, states)
    return {name: out[:, i] for i, name in enumerate(CHANNELS)}


# --- Flexible riser ------------------------------------------------------------------------

#: Flexible-riser observables (``acceleration_*`` per sensor, ``axial_tension`` one value).
FLEXIBLE_CHANNELS: tuple[str, ...] = (
    "acceleration_cf",
    "acceleration_il",
    "axial_tension",
    "strain",
    "tracking_cf",
    "tracking_il",
)
ORIENTATIONS: tuple[str, ...] = ("vertical", "horizontal")
_FLEX_TOP_DEPTH = 1.0  # m of water above the top end of a vertical riser
_HORIZONTAL_DEPTH = 2.0  # m, depth of a horizontal riser's axis (no hydrostatics: g = 0)


def _flexible_tension(info: ModelInfo) -> float:
    # the record check requires top_tension or pretension of a flexible riser
    return float(cast(float, info.top_tension if info.top_tension is not None else info.pretension))


def flexible_riser_model(
    record: Record,
    runs: tuple[Run, ...] | list[Run],
    hydrodynamics: dict | None = None,
    *,
    segments: int = 12,
    orientation: str = "vertical",
    base_dir=".",
    lift_modes: bool = True,
) -> tuple[list[Model], list[dict]]:
    """Models of a flexible-riser record's runs, one per run, all of one pytree structure.

    The riser is pinned at both ends and lies along the model's z axis, in the run's flow
    along +x (a uniform current equal to the tow speed, or the run's ``current_profile``
    against depth below the mean surface): in-line is x, cross-flow is y. The axial
    degree of freedom of every node is held, so the segment strains (and the tension
    profile) are set by the node spacing and the explicit step is set by the lateral waves,
    not the much faster axial ones (a tensioned riser's axial motion is second order in its
    lateral amplitude; the tension still varies with the lateral motion through the strain).

    - ``orientation = "vertical"``: fully submerged, top end 1 m below the surface; the
      effective tension falls from ``top_tension`` (or ``pretension``) at the top by the
      submerged weight per length ``(m - rho A_o) g`` towards the bottom.
    - ``orientation = "horizontal"``: a horizontal tow-tank riser; uniform effective tension
      ``pretension`` (or ``top_tension``); gravity and hydrostatic pressure are left out (the
      static sag of a near neutrally buoyant model is neglected).

    **Arguments:** `record` a flexible-riser :class:`Record`; `runs` the runs to model;
    `hydrodynamics` the ``[hydrodynamics]`` table of a vivjax config; `segments` N (10 to 20
    keeps fits fast); `orientation` as above; `lift_modes` as in
    :func:`rigid_cylinder_model`.

    **Returns:** ``(models, notes)``; notes per run: ``tow_speed`` (None for a profile),
    ``current_profile``, ``speed_max``, ``reynolds`` (as :func:`rigid_cylinder_model`),
    ``sensor_arc_length`` (n_sensors,) m, ``top_tension`` (N), ``orientation``.

    **Raises:** :class:`SetupError` for another record kind, a depth-varying current
    profile along a horizontal riser, an unknown orientation, fewer than 2 segments, a
    tension that does not stay positive.
    """
    if record.kind != "flexible_riser":
        raise SetupError(
            f"record kind {record.kind!r}: flexible_riser_model needs a "
            "'flexible_riser' record (use rigid_cylinder_model)"
        )
    if orientation not in ORIENTATIONS:
        raise SetupError(f"orientation = {orientation!r}: allowed are {ORIENTATIONS}")
    if segments < 2:
        raise SetupError(f"segments = {segments}: a flexible riser needs at least 2")
    info = record.model
    length, diameter = info.length, info.diameter
    # the record check requires mass or mass_per_length
    m = (
        info.mass_per_length
        if info.mass_per_length is not None
        else cast(float, info.mass) / length
    )
    ea, ei = info.axial_stiffness, info.bending_stiffness
    t_top = _flexible_tension(info)
    rho = record.water_density
    area = 0.25 * math.pi * diameter**2
    vertical = orientation == "vertical"
    gravity = 9.80665 if vertical else 0.0
    top_z = -_FLEX_TOP_DEPTH if vertical else -_HORIZONTAL_DEPTH
    cfg = {
        "environment": {
            "water_depth": 10.0 * length + 100.0,
            "water_density": rho,
            "kinematic_viscosity": record.kinematic_viscosity,
            "gravity": gravity,
            "current": {"profile": "uniform", "surface_speed": 1.0, "heading_deg": 0.0},
        },
        "riser": {
            "length": length,
            "segments": int(segments),
            "outer_diameter": diameter,
            "mass_per_length": m,
            "axial_stiffness": ea,
            "bending_stiffness": ei,
            "bottom": {"position": [0.0, 0.0, top_z - length], "condition": "pinned"},
            "top": {"position": [0.0, 0.0, top_z], "condition": "pinned"},
        },
        "hydrodynamics": _record_hydrodynamics(record, hydrodynamics),
        "simulation": {"duration": 1.0, "output_interval": 1.0},
    }
    base, _ = build_model(config_from_dict(cfg, base_dir))
    # Node spacing from the tension profile: T_w = T_e - p_o A_o at each segment midpoint.
    n = int(segments)
    l0 = length / n
    s_mid = (np.arange(n) + 0.5) * l0
    weight = (m - rho * area) * gravity
    t_eff = t_top - weight * (length - s_mid)
    if np.any(t_eff <= 0):
        raise SetupError(
            f"/model top_tension {t_top:g} N is below the submerged weight of the "
            f"riser ({weight * length:g} N): the bottom would be in compression"
        )
    z = np.empty(n + 1)
    z[-1] = top_z
    # march down from the top: the midpoint depth of each segment sets its p_o.
    for j in range(n - 1, -1, -1):
        stretched = l0 * (1.0 + t_eff[j] / ea)
        for _ in range(3):  # p_o depends on the midpoint depth, which depends on the strain
            p_o = rho * gravity * max(-(z[j + 1] - 0.5 * stretched), 0.0)
            stretched = l0 * (1.0 + (t_eff[j] - p_o * area) / ea)
        z[j] = z[j + 1] - stretched
    anchor = np.zeros((n + 1, 3))
    anchor[:, 2] = z
    fixed = np.zeros((n + 1, 3), dtype=bool)
    fixed[:, 2] = True
    fixed[0] = fixed[-1] = True
    base = eqx.tree_at(
        lambda mm: (mm.boundary.anchor, mm.boundary.support_anchor, mm.boundary.fixed),
        base,
        (jnp.asarray(anchor), jnp.asarray(anchor), jnp.asarray(fixed)),
    )
    sensors = np.asarray(info.sensor_arc_length, dtype=np.float64)
    models, notes = [], []
    levels = _flow_levels(runs)
    for run in runs:
        speeds = run_flow(run)[1]
        if not vertical and np.ptp(speeds) > 0:
            raise SetupError(
                f"run {run.name!r}: a current profile that varies with depth along a "
                "horizontal riser (all of it lies at one depth); give a uniform profile "
                "or the tow speed, or orientation = 'vertical'"
            )
        model, at_segments = _with_flow(base, run, levels)
        models.append(model)
        note = _flow_note(run, at_segments, diameter, record.kinematic_viscosity)
        note.update(sensor_arc_length=sensors, top_tension=t_top, orientation=orientation)
        notes.append(note)
    return (set_lift_modes(models) if lift_modes else models), notes


def interpolation_matrix(arc_length: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(points, nodes) weights of linear interpolation along arc length (NumPy)."""
    s = np.asarray(arc_length, dtype=np.float64)
    p = np.clip(np.asarray(points, dtype=np.float64), s[0], s[-1])
    j = np.clip(np.searchsorted(s, p, side="right") - 1, 0, s.size - 2)
    w = (p - s[j]) / (s[j + 1] - s[j])
    out = np.zeros((p.size, s.size))
    out[np.arange(p.size), j] = 1.0 - w
    out[np.arange(p.size), j + 1] += w
    return out


def top_tension(model: Model, r, v) -> Float[Array, ""]:
    """Effective tension at the top end (N): the top segment's T_w + pressure part, plus the
    submerged weight of its upper half (zero for a horizontal riser)."""
    sec, env = model.section, model.environment
    t_e = wall_tension(model, r, v)[-1] + pressure_tension(model, r)[-1]
    weight = (sec.mass_per_length[-1] - env.water_density * sec.outer_area[-1]) * env.gravity
    return t_e + 0.5 * sec.length[-1] * weight


class GaugeOperator(eqx.Module):
    """How strain gauges see a riser: ``weights`` (gauges, nodes) linear interpolation of
    node curvatures to the gauge arc lengths, ``lever`` (gauges, 2) the strain per unit
    curvature on the section axes (e1, e2), ``r_g (sin theta, -cos theta)`` (m)."""

    weights: Float[Array, "gauges nodes"]
    lever: Float[Array, "gauges 2"]


def gauge_operator(model: Model, arc_length, angle, radius) -> GaugeOperator:
    """The :class:`GaugeOperator` of gauges at ``arc_length`` (m from the bottom end),
    ``angle`` theta (rad, from in-line +x towards cross-flow +y) and ``radius`` r_g (m),
    each (gauges,), on a flexible-riser model of :func:`flexible_riser_model`.

    :func:`bending_strain` gives ``eps = kappa_1 l_1 + kappa_2 l_2`` with ``l`` the lever:
    ``eps(theta) = r_g (kappa_1 sin theta - kappa_2 cos theta)``, the Euler-Bernoulli
    strain ``p . (t x kappa_b)`` of the fibre at ``p = r_g (cos theta e1 + sin theta e2)``
    (tension on the outside of the bend), as :mod:`vivjax.post._stresses` takes the bending
    stress (there with the moment).
    """
    arc = np.asarray(arc_length, dtype=np.float64)
    theta = np.asarray(angle, dtype=np.float64)
    r_g = np.broadcast_to(np.asarray(radius, dtype=np.float64), arc.shape)
    weights = interpolation_matrix(np.asarray(model.arc_length), arc)
    lever = np.stack([r_g * np.sin(theta), -r_g * np.cos(theta)], axis=-1)
    return GaugeOperator(jnp.asarray(weights), jnp.asarray(lever))


def bending_strain(model: Model, r, gauges: GaugeOperator) -> Float[Array, " gauges"]:
    """Bending strain (1, tension positive) at the gauges from node positions ``r``.

    The curvature vector on the section frame fixed to the wall comes from
    :func:`vivjax.post._stresses.joint_bending` at the interior joints (the discrete
    curvature ``2 (t1 x t2) / (1 + t1 . t2) / l``, frame (e1, e2) carried from the straight
    rest shape, where e1 = +x in-line and e2 = +y cross-flow, by parallel transport); the
    pinned ends carry no moment, so their curvature is zero. Node values are interpolated
    linearly along the arc length to the gauges (``gauges.weights``) and dotted with
    ``gauges.lever`` (:func:`gauge_operator`).
    """
    bend = joint_bending(r, model.section.length, static=model.boundary.anchor)
    k = bend.curvature_section
    zero = jnp.zeros((1, 2), dtype=k.dtype)
    at_nodes = jnp.concatenate([zero, k, zero], axis=0)
    return jnp.sum((gauges.weights @ at_nodes) * gauges.lever, axis=-1)


def observe_flexible(
    model: Model,
    ts: Float[Array, " time"],
    states: State,
    sensor_weights: Float[Array, "sensors nodes"],
    gauges: GaugeOperator | None = None,
    target_weights: Float[Array, "targets nodes"] | None = None,
) -> dict[str, Array]:
    """What a flexible riser's sensors measure at the times ``ts`` from saved states.

    ``sensor_weights`` (sensors, nodes) interpolates node quantities to the sensors
    (:func:`interpolation_matrix` of the model's arc length and the sensor arc lengths).
    Returns ``acceleration_cf`` (time, sensors) = y, ``acceleration_il`` (time, sensors) = x
    acceleration (m/s2) and ``axial_tension`` (time,) the top effective tension (N); with
    ``gauges`` (:func:`gauge_operator`) also ``strain`` (time, gauges), the bending strain
    at the strain gauges (:func:`bending_strain`); with ``target_weights`` (targets, nodes;
    :func:`interpolation_matrix` at the optical-tracking targets) also ``tracking_cf`` /
    ``tracking_il`` (time, targets), the y / x displacement from the rest shape (m).
    """

    def one(t, state):
        r, v = apply_constraints(model, t, state.position, state.velocity)
        acc = accelerations(model, t, r, v, state.lift, inline=state.inline)[0]
        at_sensors = sensor_weights @ acc
        eps = bending_strain(model, r, gauges) if gauges is not None else jnp.zeros(0)
        if target_weights is not None:
            moved = target_weights @ (r - model.boundary.anchor)
        else:
            moved = jnp.zeros((0, 3))
        return at_sensors[:, 1], at_sensors[:, 0], top_tension(model, r, v), eps, moved

    cf, il, tension, eps, moved = jax.vmap(one)(ts, states)
    out = {"acceleration_cf": cf, "acceleration_il": il, "axial_tension": tension}
    if gauges is not None:
        out["strain"] = eps
    if target_weights is not None:
        out["tracking_cf"] = moved[..., 1]
        out["tracking_il"] = moved[..., 0]
    return out


__all__ += [
    "FLEXIBLE_CHANNELS",
    "GaugeOperator",
    "ORIENTATIONS",
    "bending_strain",
    "flexible_riser_model",
    "gauge_operator",
    "interpolation_matrix",
    "observe_flexible",
    "top_tension",
]
