"""Build a :class:`vivjax._model.Model` and its run settings from a validated config.

Section properties of a hollow circular pipe (unless overridden in the config):
A_w = pi/4 (D_o^2 - D_i^2), I = pi/64 (D_o^4 - D_i^4), m = rho_s A_w, EA = E A_w, EI = E I.

Damping ratios (fractions of critical) become coefficients per segment and joint:
axial C = zeta_a l0 sqrt(EA m_t) (N s), critical for the axial mode of one segment between
two half masses (spring EA / l0, reduced mass m_t l0 / 4); bending
c_b = 2 zeta_b sqrt(k I_r) (N m s) with I_r = m_t l0^3 / 6 the reduced rotational inertia of
two segments turning about their joint (m_t: structure + contents per length).
``riser.damping`` (modal ratio, Rayleigh alpha and beta) becomes
:class:`vivjax._model.StructuralDamping` without its matrix, which needs the static state
(:func:`vivjax._solvers.modes.with_structural_damping`).

Zones (``[[riser.zones]]``) fill the per-segment arrays over their arc-length ranges with
their own section, contents, coefficients and lift excitation (:func:`segment_properties`);
the segments outside every zone keep the riser's own. A model without zones, or whose
zones repeat the riser's properties, is the same pytree with the same arrays as before.

The stress-free reference shape, which statics starts from, is the straight line between
the two end positions with equal segments.

The parts are built by their own modules, whose names are importable from here too: the
section per segment (:mod:`vivjax._io.build_sections`), the environment and the end motions
(:mod:`vivjax._io.build_environment`), the hydrodynamics and the lift models
(:mod:`vivjax._io.build_hydrodynamics`) and the files a config names
(:mod:`vivjax._io.inputs`).
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from vivjax._io.build_environment import build_environment, build_waves, end_motion
from vivjax._io.build_hydrodynamics import RESPONSE_AXES as RESPONSE_AXES
from vivjax._io.build_hydrodynamics import RESPONSE_COEFFICIENTS as RESPONSE_COEFFICIENTS
from vivjax._io.build_hydrodynamics import SIMULATED_AXES as SIMULATED_AXES
from vivjax._io.build_hydrodynamics import (
    build_hydrodynamics,
    inline_viv,
    lift_excitation,
    lift_model,
)
from vivjax._io.build_hydrodynamics import unsupplied_axes as unsupplied_axes
from vivjax._io.build_sections import SegmentProperties as SegmentProperties
from vivjax._io.build_sections import joint_mean, node_index, segment_properties, zones_give
from vivjax._io.config import Config, ConfigError
from vivjax._io.config import as_array as _f
from vivjax._io.inputs import MAX_TABLE_BYTES as MAX_TABLE_BYTES
from vivjax._io.inputs import input_files as input_files
from vivjax._model import Boundary, InternalFluid, Model, Section, StructuralDamping
from vivjax._physics.structure import joint_stiffness

__all__ = [
    "SimulationSettings",
    "build_model",
    "initial_positions",
    "input_files",
    "node_index",
    "segment_properties",
    "unsupplied_axes",
]


@dataclass(frozen=True)
class SimulationSettings:
    """Run settings of the ``[simulation]`` and ``[statics]`` tables (plain Python)."""

    duration: float
    output_interval: float
    solver: str
    rtol: float
    atol: float
    max_steps: int | None
    chunk_outputs: int
    time_step: float | None
    statics_tolerance: float
    statics_max_iterations: int
    statics_load_steps: int


def initial_positions(config: Config) -> np.ndarray:
    """The stress-free reference shape: equal segments on the line between the ends."""
    riser = config.data["riser"]
    a = np.asarray(riser["bottom"]["position"])
    b = np.asarray(riser["top"]["position"])
    s = np.linspace(0.0, 1.0, riser["segments"] + 1)[:, None]
    return a + s * (b - a)


def build_model(config: Config) -> tuple[Model, SimulationSettings]:
    """Turn a validated config into a model and run settings."""
    c = config.data
    env_c, riser, hyd_c = c["environment"], c["riser"], c["hydrodynamics"]
    n = riser["segments"]
    props = segment_properties(riser)
    od, idm = props.outer_diameter, props.inner_diameter
    e, m_s = props.youngs_modulus, props.mass_per_length
    ea, ei = props.axial_stiffness, props.bending_stiffness
    l0 = riser["length"] / n
    fluid_c = riser["internal_fluid"]
    m_t = m_s + props.contents_density * 0.25 * np.pi * idm**2
    ones = np.ones(n)

    bottom, top = riser["bottom"], riser["top"]
    bottom_clamped = bottom["condition"] == "clamped"
    top_clamped = top["condition"] == "clamped"
    n_joints = n - 1 + int(bottom_clamped) + int(top_clamped)
    axial_damping = riser["axial_damping_ratio"] * l0 * np.sqrt(ea * m_t)
    hydro_d = props.hydrodynamic_diameter
    contents = props.contents_density

    section = Section(
        length=_f(l0 * ones),
        outer_diameter=_f(hydro_d),
        inner_diameter=_f(idm),
        mass_per_length=_f(m_s),
        axial_stiffness=_f(ea),
        bending_stiffness=_f(ei),
        youngs_modulus=_f(e),
        axial_damping=_f(axial_damping),
        bending_damping=_f(np.zeros(n_joints)),  # set below from the joint stiffness
        pipe_diameter=_f(od) if zones_give(riser, "hydrodynamic_diameter") else None,
        tension_only=riser["tension_only"],
        damped=riser["axial_damping_ratio"] > 0 or riser["bending_damping_ratio"] > 0,
    )
    fluid = InternalFluid(
        density=_f(contents if zones_give(riser, "contents_density") else fluid_c["density"]),
        flow_rate=_f(fluid_c["flow_rate"]),
        pressure_bottom=_f(fluid_c["pressure_bottom"]),
        pressure_top=_f(fluid_c["pressure_top"]),
        flowing=float(fluid_c["flow_rate"]) != 0.0,
    )

    r0 = initial_positions(config)
    fixed = np.zeros((n + 1, 3), dtype=bool)
    if bottom["condition"] != "free":
        fixed[0] = True
    if top["condition"] != "free":
        fixed[n] = True

    def direction(end):
        if end["direction"] is None:
            return np.array([0.0, 0.0, 1.0])
        d = np.asarray(end["direction"])
        return d / np.linalg.norm(d)

    k_sup = np.zeros((n + 1, 3))
    c_sup = np.zeros((n + 1, 3))
    anchor_sup = r0.copy()
    for item in riser["supports"]:
        i = node_index(item["node"], n)
        k_sup[i] += item["stiffness"]
        c_sup[i] += item["damping"]
        if item["anchor"] is not None:
            anchor_sup[i] = item["anchor"]
    loads = np.zeros((n + 1, 3))
    for item in riser["point_loads"]:
        loads[node_index(item["node"], n)] += item["force"]

    waves = build_waves(env_c)
    boundary = Boundary(
        fixed=jnp.asarray(fixed),
        anchor=_f(r0),
        bottom_motion=end_motion(bottom, "riser.bottom", config.base_dir),
        top_motion=end_motion(top, "riser.top", config.base_dir, waves),
        bottom_clamp_direction=_f(direction(bottom)),
        top_clamp_direction=_f(direction(top)),
        support_stiffness=_f(k_sup),
        support_damping=_f(c_sup),
        support_anchor=_f(anchor_sup),
        point_loads=_f(loads),
        bottom_clamped=bottom_clamped,
        top_clamped=top_clamped,
    )

    environment = build_environment(env_c, waves, float(np.max(np.asarray(section.outer_diameter))))
    hydro = build_hydrodynamics(hyd_c, riser, props.zone, config.base_dir)
    damping_c = riser["damping"]
    structural = None
    if any(damping_c[key] > 0 for key in ("modal", "alpha", "beta")):
        structural = StructuralDamping(
            modal=_f(damping_c["modal"]), alpha=_f(damping_c["alpha"]), beta=_f(damping_c["beta"])
        )
    model = Model(
        section=section,
        fluid=fluid,
        boundary=boundary,
        environment=environment,
        hydrodynamics=hydro,
        lift_model=lift_model(hyd_c["lift_model"], n, config.base_dir, hydro_d),
        structural_damping=structural,
        lift_excitation=lift_excitation(riser, props.zone),
        inline=inline_viv(hyd_c["inline"], config.base_dir),
    )
    zeta_b = riser["bending_damping_ratio"]
    if zeta_b > 0:
        k_joint = joint_stiffness(model)
        m_joint = m_t[0] if np.all(m_t == m_t[0]) else joint_mean(m_t, bottom_clamped, top_clamped)
        model = eqx.tree_at(
            lambda m: m.section.bending_damping,
            model,
            2.0 * zeta_b * jnp.sqrt(k_joint * m_joint * l0**3 / 6.0),
        )
    sim, st = c["simulation"], c["statics"]
    if sim["solver"] == "imex" and riser["tension_only"]:
        raise ConfigError(
            "simulation.solver = 'imex': not available with riser.tension_only "
            "= true (the implicit tension is not smooth at slack); use 'verlet' "
            "or 'dopri5'"
        )
    settings = SimulationSettings(
        duration=sim["duration"],
        output_interval=sim["output_interval"],
        solver=sim["solver"],
        rtol=sim["rtol"],
        atol=sim["atol"],
        max_steps=sim["max_steps"],
        chunk_outputs=sim["chunk_outputs"],
        time_step=sim["time_step"],
        statics_tolerance=st["tolerance"],
        statics_max_iterations=st["max_iterations"],
        statics_load_steps=st["load_steps"],
    )
    return model, settings
