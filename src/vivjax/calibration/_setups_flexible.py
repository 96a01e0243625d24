"""The flexible-riser set-up (:mod:`vivjax.calibration._setups`): a tensioned riser pinned at
both ends, vertical or horizontal, its node spacing set by the tension profile, its axial
degrees of freedom held, one model per run in the run's flow
(:func:`flexible_riser_model`).

Imports :mod:`vivjax._io` (records, config, build), :mod:`vivjax._model` and the shared
parts (:mod:`vivjax.calibration._setups_shared`).
"""

from __future__ import annotations

import math
from typing import cast

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from vivjax._io.build import build_model
from vivjax._io.config import config_from_dict
from vivjax._io.records import ModelInfo, Record, Run
from vivjax._model import Model
from vivjax.calibration._setups_shared import (
    SetupError,
    _flow_levels,
    _flow_note,
    _record_hydrodynamics,
    _with_flow,
    run_flow,
    set_lift_modes,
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
