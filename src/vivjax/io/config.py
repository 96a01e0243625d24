"""Configuration: schema, validation with clear errors, defaults, loading from TOML or YAML.

A config file (TOML, or the same schema in YAML) is read into a plain dict, checked
against :data:`SCHEMA` (unknown keys, types, ranges, cross-field rules) and turned into a
:class:`vivjax.model.Model` plus the run settings. Every error is a :class:`ConfigError`
whose message names the key, the value and what is allowed, so the CLI can print one line.
The reference of every key, with unit and default, is ``docs/config.md`` (generated from
this schema by :func:`schema_markdown`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from vivjax.io.schema import REQUIRED, ConfigError, Key, parse_text, read_config_file, validate
from vivjax.io.schema import positive as _pos
from vivjax.io.schema import schema_markdown as _schema_markdown
from vivjax.physics.irregular_waves import (
    DEFAULT_COMPONENTS,
    GAMMA_RANGE,
    MAX_COMPONENTS,
    MAX_SPREADING_EXPONENT,
)
from vivjax.physics.irregular_waves import SPECTRA as IRREGULAR_THEORIES

__all__ = [
    "SCHEMA",
    "Config",
    "ConfigError",
    "config_warnings",
    "default_config_path",
    "load_config",
    "parse_config",
    "schema_markdown",
]

#: the axial strain above which a riser shorter than the distance between its ends is
#: reported (a pretensioned line is stretched less than this).
STRETCH_WARNING_STRAIN = 1.0e-3

#: the axial strain above which a riser shorter than the distance between its ends is
#: refused: the section is linear elastic (constant EA), and at 1 % a steel pipe has long
#: yielded (X65: 450 MPa / 207 GPa = 0.22 %) and a fibre rope is far from linear, so the
#: model gives no result there.
MAX_STRETCH_STRAIN = 1.0e-2

#: the largest riser.segments accepted: beyond it the model outgrows memory and time.
MAX_SEGMENTS = 20_000

#: the most saved states of a run (simulation.duration / simulation.output_interval): ten
#: million states of a riser of 100 nodes are already 24 GB per stored quantity.
MAX_OUTPUTS = 10_000_000

END_SCHEMA = {
    "position": Key("vec3", REQUIRED, "m", "position of the end"),
    "condition": Key(
        "str", "pinned", "", "boundary condition", choices=("pinned", "clamped", "free")
    ),
    "direction": Key("vec3", None, "", "clamped: unit tangent leaving the end into the riser"),
    "motion": {
        "amplitude": Key("vec3", None, "m", "harmonic amplitude per axis"),
        "period": _pos("harmonic period", "s", None),
        "phase_deg": Key("vec3", [0.0, 0.0, 0.0], "deg", "harmonic phase per axis"),
        "ramp": _pos("duration of the smooth start-up ramp", "s", 0.0, False),
        "table": Key(
            "str",
            None,
            "",
            "CSV file with columns t, x, y, z: displacement from `position` against time",
        ),
        "raos": Key(
            "str",
            None,
            "",
            "top end: CSV file of the vessel's displacement RAOs (docs/vessel.md); the "
            "vessel moves in environment.waves and carries the end",
        ),
        "heading_deg": Key(
            "float",
            None,
            "deg",
            "vessel: heading of the vessel's x axis, from +x towards +y (default 0)",
        ),
        "hang_off": Key(
            "vec3",
            None,
            "m",
            "vessel: the end from the vessel reference point, in vessel axes (default 0)",
        ),
        "offset": Key(
            "vec3", None, "m", "vessel: mean offset of the vessel, global axes (default 0)"
        ),
    },
}


#: the tolerance of a zone boundary on a node, as a fraction of the segment length
ZONE_NODE_TOLERANCE = 1.0e-6

ZONE_SCHEMA = {
    "name": Key("str", "", "", "label of the zone in messages"),
    "start": _pos(
        "lower end of the zone: unstretched arc length from the bottom end (node 0); on a node",
        "m",
        REQUIRED,
        False,
    ),
    "end": _pos("upper end of the zone (arc length from the bottom end); on a node", "m"),
    "outer_diameter": _pos("outer diameter of the pipe (default: the riser's)", "m", None),
    "inner_diameter": _pos("inner diameter (default: the riser's)", "m", None, False),
    "hydrodynamic_diameter": _pos(
        "diameter the water sees (drag, added mass, buoyancy, external pressure): buoyancy "
        "modules or strakes around the pipe (default: the zone's outer_diameter)",
        "m",
        None,
    ),
    "youngs_modulus": _pos("Young's modulus of the wall (default: the riser's)", "Pa", None),
    "density": _pos("density of the wall material (default: the riser's)", "kg/m3", None, False),
    "mass_per_length": _pos(
        "structural mass per length, buoyancy modules included (default: the riser's if the "
        "zone keeps its outer_diameter, inner_diameter and density, else density times the "
        "zone's wall area)",
        "kg/m",
        None,
    ),
    "axial_stiffness": _pos(
        "EA (default: the riser's if the zone keeps its outer_diameter, inner_diameter and "
        "youngs_modulus, else from the zone's wall)",
        "N",
        None,
    ),
    "bending_stiffness": _pos(
        "EI (default: as axial_stiffness)",
        "N m2",
        None,
        False,
    ),
    "contents_density": _pos(
        "density of the contents (default: riser.internal_fluid.density)", "kg/m3", None, False
    ),
    "drag_normal": Key("coefficient", None, "", "CD in the zone (default: the riser's)"),
    "drag_tangential": Key("coefficient", None, "", "tangential drag coefficient in the zone"),
    "added_mass_normal": Key("coefficient", None, "", "CM in the zone"),
    "lift": Key("coefficient", None, "", "RMS lift coefficient CL in the zone"),
    "fluctuating_drag": Key("coefficient", None, "", "RMS fluctuating drag CD' in the zone"),
    "strouhal": Key("coefficient", None, "", "Strouhal number in the zone"),
    "lift_model": Key(
        "str",
        "riser",
        "",
        "`riser`: the lift model of hydrodynamics.lift_model acts on the zone's segments; "
        "`none`: no lift or fluctuating-drag excitation there (strakes)",
        choices=("riser", "none"),
    ),
}


SCHEMA: dict = {
    "description": Key("str", "", "", "a one-line description of the model (figure titles)"),
    "environment": {
        "water_depth": _pos(
            "depth of the seabed below the mean surface (at x = y = 0)", "m", 2500.0
        ),
        "water_density": _pos("sea water density; 0 puts the riser in air", "kg/m3", 1025.0, False),
        "kinematic_viscosity": _pos("kinematic viscosity of the water", "m2/s", 1.0e-6),
        "gravity": _pos("acceleration of gravity", "m/s2", 9.81, False),
        "current": {
            "profile": Key(
                "str", "none", "", "current profile", choices=("none", "uniform", "linear", "table")
            ),
            "surface_speed": _pos("speed at the surface (uniform: everywhere)", "m/s", 0.0, False),
            "zero_depth": _pos("depth where the linear profile reaches zero", "m", 1000.0),
            "heading_deg": Key(
                "float", 0.0, "deg", "direction the current flows towards, from +x towards +y"
            ),
            "depths": Key("floats", None, "m", "table: depths below the surface, increasing"),
            "speeds": Key("floats", None, "m/s", "table: speeds at the depths"),
            "headings_deg": Key(
                "floats",
                None,
                "deg",
                "table: headings at the depths (default: heading_deg everywhere)",
            ),
            "ramp": _pos("duration of the smooth start-up ramp (0: none)", "s", 0.0, False),
        },
        "seabed": {
            "stiffness": _pos("normal stiffness per unit contact length", "N/m/m", 1.0e5, False),
            "damping": _pos("normal damping per unit contact length", "N s/m/m", 1.0e3, False),
            "model": Key(
                "str",
                "linear",
                "",
                "normal law: `linear` (spring k delta) or `soil` (the non-linear hysteretic "
                "soil of [environment.seabed.soil])",
                choices=("linear", "soil"),
            ),
            "friction": _pos("Coulomb friction coefficient", "", 0.0, False),
            "friction_axial": _pos(
                "friction coefficient along the riser (default: friction)", "", None, False
            ),
            "friction_lateral": _pos(
                "friction coefficient across the riser (default: friction)", "", None, False
            ),
            "friction_velocity": _pos("speed below which friction is smoothed", "m/s", 0.01),
            "slope_deg": Key(
                "float",
                0.0,
                "deg",
                "slope of the seabed plane (0: flat); the plane passes through "
                "(0, 0, -water_depth)",
                minimum=0.0,
                maximum=45.0,
                exclusive_maximum=True,
            ),
            "slope_direction_deg": Key(
                "float",
                0.0,
                "deg",
                "horizontal direction the seabed rises towards, from +x towards +y",
            ),
            "soil": {
                "shear_strength": _pos(
                    "undrained shear strength s_u0 at the mudline (required for model = 'soil')",
                    "Pa",
                    None,
                ),
                "strength_gradient": _pos(
                    "increase rho of the shear strength with penetration", "Pa/m", 0.0, False
                ),
                "max_stiffness": _pos("normalised maximum stiffness K_max", "", 200.0),
                "bearing_a": _pos("bearing factor power law N_c = a (z/D)^b: a", "", 6.0),
                "bearing_b": Key(
                    "float",
                    0.25,
                    "",
                    "bearing factor power law N_c = a (z/D)^b: b",
                    minimum=0.0,
                    maximum=1.0,
                ),
                "suction_ratio": Key(
                    "float",
                    0.7,
                    "",
                    "f_suc: largest suction over the penetration resistance",
                    minimum=0.0,
                    maximum=1.0,
                ),
            },
        },
        "waves": {
            "theory": Key(
                "str",
                "none",
                "",
                "wave theory: regular (`airy`, `stokes2`) or an irregular sea of random-phase "
                "linear components from a spectrum (`jonswap`, `pierson_moskowitz`; "
                "docs/waves.md#irregular-seas)",
                choices=("none", "airy", "stokes2", *IRREGULAR_THEORIES),
            ),
            "height": _pos("regular: wave height, crest to trough", "m", 0.0, False),
            "period": _pos("regular: wave period", "s", 10.0),
            "heading_deg": Key(
                "float", 0.0, "deg", "direction the waves travel towards (irregular: the mean)"
            ),
            "significant_height": _pos(
                "irregular: significant wave height Hs = 4 sqrt(m0)", "m", None
            ),
            "peak_period": _pos("irregular: spectral peak period Tp", "s", None),
            "gamma": Key(
                "float",
                None,
                "",
                "jonswap: peak enhancement factor, 1 to 7 (default: DNV-RP-C205's rule "
                "from Tp / sqrt(Hs), 1 to 5; pierson_moskowitz is gamma = 1)",
                minimum=GAMMA_RANGE[0],
                maximum=GAMMA_RANGE[1],
            ),
            "spreading_exponent": Key(
                "float",
                None,
                "",
                "irregular: exponent n of the cos^n directional spreading about heading_deg, "
                "0 < n <= 1000 (default: long-crested)",
                minimum=0.0,
                exclusive_minimum=True,
                maximum=MAX_SPREADING_EXPONENT,
            ),
            "components": Key(
                "int",
                DEFAULT_COMPONENTS,
                "",
                "irregular: number of wave components (1 to 10000), in equal frequency bins "
                "over 0.5 to 5 times the peak frequency, each at a random place in its bin",
                minimum=1,
                maximum=MAX_COMPONENTS,
            ),
            "seed": Key(
                "int",
                0,
                "",
                "irregular: PRNG seed of the components' phases, frequencies and directions",
                minimum=0,
            ),
            "ramp": _pos(
                "duration of the smooth start-up ramp of the wave kinematics (0: "
                "none; the statics at t = 0 then see the waves' kinematics at t = 0)",
                "s",
                0.0,
                False,
            ),
        },
    },
    "riser": {
        "length": _pos("unstretched length", "m"),
        "segments": Key(
            "int", REQUIRED, "", "number of segments N", minimum=1, maximum=MAX_SEGMENTS
        ),
        "outer_diameter": _pos("outer (hydrodynamic) diameter", "m"),
        "inner_diameter": _pos("inner diameter; 0 for a solid section", "m", 0.0, False),
        "youngs_modulus": _pos("Young's modulus of the wall", "Pa", 2.0e11),
        "density": _pos("density of the wall material", "kg/m3", 7850.0, False),
        "tension_only": Key("bool", False, "", "segments carry no compression (chains, cables)"),
        "axial_damping_ratio": _pos(
            "fraction of critical damping of one segment's axial mode", "", 0.0, False
        ),
        "bending_damping_ratio": _pos(
            "fraction of critical damping of one joint's bending mode", "", 0.0, False
        ),
        "damping": {
            "modal": Key(
                "float",
                0.0,
                "",
                "damping ratio (fraction of critical, 0 <= zeta < 1) of every mode about "
                "the static state; adds to the element ratios and Rayleigh "
                "(docs/theory.md#structural-damping)",
                minimum=0.0,
                maximum=1.0,
                exclusive_maximum=True,
            ),
            "alpha": _pos(
                "Rayleigh damping C = alpha M + beta K about the static state: the mass "
                "coefficient (vivjax.rayleigh_coefficients gives a ratio at two frequencies)",
                "1/s",
                0.0,
                False,
            ),
            "beta": _pos("Rayleigh damping: the stiffness coefficient", "s", 0.0, False),
        },
        "mass_per_length": _pos("override: structural mass per length", "kg/m", None),
        "axial_stiffness": _pos("override: axial stiffness EA", "N", None),
        "bending_stiffness": _pos(
            "override: bending stiffness EI (0 for a cable)", "N m2", None, False
        ),
        "bottom": END_SCHEMA,
        "top": END_SCHEMA,
        "internal_fluid": {
            "density": _pos("density of the contents", "kg/m3", 0.0, False),
            "flow_rate": Key("float", 0.0, "m3/s", "volume flow rate, bottom to top"),
            "pressure_bottom": Key("float", 0.0, "Pa", "internal pressure at the bottom end"),
            "pressure_top": Key("float", 0.0, "Pa", "internal pressure at the top end"),
        },
        "point_loads": [
            {
                "node": Key("node", REQUIRED, "", '"top", "bottom" or a node index 0..N'),
                "force": Key("vec3", REQUIRED, "N", "force on the node"),
            }
        ],
        "supports": [
            {
                "node": Key("node", REQUIRED, "", '"top", "bottom" or a node index 0..N'),
                "stiffness": Key(
                    "vec3", [0.0, 0.0, 0.0], "N/m", "spring stiffness per axis", minimum=0.0
                ),
                "damping": Key("vec3", [0.0, 0.0, 0.0], "N s/m", "damper per axis", minimum=0.0),
                "anchor": Key(
                    "vec3",
                    None,
                    "m",
                    "fixed point of the springs (default: the node's initial position)",
                ),
            }
        ],
        "zones": [ZONE_SCHEMA],
    },
    "hydrodynamics": {
        "drag_normal": Key(
            "coefficient", 1.0, "", "mean drag coefficient CD: number, table name or table file"
        ),
        "drag_tangential": Key("coefficient", 0.0, "", "tangential drag coefficient (on pi D)"),
        "added_mass_normal": Key("coefficient", 1.0, "", "added mass coefficient CM"),
        "lift": Key("coefficient", 0.0, "", "RMS lift coefficient CL"),
        "fluctuating_drag": Key("coefficient", 0.0, "", "RMS fluctuating drag coefficient CD'"),
        "strouhal": Key("coefficient", 0.2, "", "Strouhal number St"),
        "roughness": _pos("relative roughness k/D (for tables with that axis)", "", 0.0, False),
        "turbulence_intensity": _pos(
            "turbulence intensity of the incoming flow (for tables with that axis)", "", 0.0, False
        ),
        "aspect_ratio": Key(
            "str",
            "none",
            "",
            "drag reduction factor of a finite cylinder "
            "(DNV-RP-C205, docs/references.md#finite-length-drag-factor) "
            "at L/D = riser.length / riser.outer_diameter",
            choices=("none", "subcritical", "supercritical"),
        ),
        "lift_model": {
            "model": Key(
                "str",
                "none",
                "",
                "lift model",
                choices=(
                    "none",
                    "strouhal",
                    "wake_oscillator",
                    "synchronisation",
                    "response",
                    "record",
                ),
            ),
            "seed": Key(
                "int",
                0,
                "",
                "PRNG seed of the initial shedding phases (record: of the time shifts)",
                minimum=0,
            ),
            "phases": Key(
                "str",
                "random",
                "",
                "initial phases (record: random or zero time shifts)",
                choices=("random", "correlated"),
            ),
            "a": _pos("wake oscillator: coupling A", "", 12.0),
            "epsilon": _pos("wake oscillator: van der Pol epsilon", "", 0.3),
            "cl0": _pos("wake oscillator: fixed-cylinder lift amplitude CL0", "", 0.3),
            "cf": _pos("synchronisation: centre frequency", "", 0.18),
            "df": _pos("synchronisation: frequency band", "", 0.08, False),
            "cl": _pos("synchronisation: lift coefficient", "", 0.7, False),
            "excitation": Key(
                "str",
                "synthetic",
                "",
                "response: excitation coefficient "
                "Ce(A/D, f D / U), a built-in name (`synthetic`, a labelled "
                "synthetic curve family sampled as a table; `synthetic_curve`, the same "
                "family in closed form) or a table file with axes reynolds "
                "(one point), amplitude_ratio, frequency_ratio",
            ),
            "filter_cycles": _pos(
                "response: time constant of the A/D and frequency estimator "
                "in local Strouhal periods D / (St U)",
                "",
                5.0,
            ),
            "strouhal_blend_amplitude": _pos(
                "response: A/D scale a_b of the blend weight "
                "exp(-(A/D / a_b)^2) of the Strouhal lift",
                "",
                0.05,
            ),
            "components": Key(
                "str",
                "single",
                "",
                "response: `single` (one A/D and frequency estimate per segment, the "
                "excitation in phase with the whole cross-flow velocity) or `modes` (a bank "
                "of band-pass components per segment, each excited with the Ce of its own "
                "frequency; docs/lift_models.md)",
                choices=("single", "modes"),
            ),
            "modes": Key(
                "int",
                4,
                "",
                "response, components = `modes`: number K of components, tuned at the K "
                "lowest cross-flow wet natural frequencies at the static state",
                minimum=1,
            ),
            "frequencies": Key(
                "floats",
                None,
                "Hz",
                "response, components = `modes`: the component frequencies, instead of the "
                "natural frequencies (then `modes` is not used)",
                minimum=0.0,
                exclusive_minimum=True,
            ),
            "seed_amplitude": _pos(
                "response, components = `modes`: A/D of each component at the start, with "
                "a random phase per segment and component from `seed` (breaks a symmetric "
                "start)",
                "",
                1.0e-3,
                False,
            ),
            "record": Key(
                "path",
                None,
                "",
                "record: CSV file (relative to the config's folder) with header t,cl: time "
                "(s) and lift coefficient, at least 4 rows, t strictly increasing; applied "
                "periodically at every segment (docs/lift_models.md)",
            ),
        },
        "inline": {
            "model": Key(
                "str",
                "none",
                "",
                "in-line VIV excitation: `none`, or `response` (a force Ce_IL(A/D, f D / U) "
                "in phase with the in-line velocity, docs/lift_models.md#in-line-viv)",
                choices=("none", "response"),
            ),
            "excitation": Key(
                "str",
                "dnv_f105",
                "",
                "response: in-line excitation coefficient Ce_IL(A/D, f D / U), a built-in "
                "name (`dnv_f105`, a construction from the DNV-RP-F105 in-line response "
                "curve) or a table file with axes reynolds (one point), amplitude_ratio, "
                "frequency_ratio",
            ),
            "filter_cycles": _pos(
                "time constant of the in-line and cross-flow amplitude estimators, in "
                "periods D / (2 St U) (in-line) and D / (St U) (cross-flow)",
                "",
                5.0,
            ),
            "drag_amplification": Key(
                "str",
                "none",
                "",
                "normal drag times G(A_CF/D) from the cross-flow amplitude: `vandiver` "
                "1 + 1.043 (2 A_rms/D)^0.65, `blevins` 1 + 2.1 A/D",
                choices=("none", "vandiver", "blevins"),
            ),
        },
    },
    "simulation": {
        "duration": _pos("simulated time", "s", 300.0),
        "output_interval": _pos("time between saved states", "s", 0.5),
        "solver": Key(
            "str",
            "dopri5",
            "",
            "time integrator: diffrax's adaptive Runge-Kutta "
            "solvers; `verlet` (velocity Verlet, one force evaluation per step, "
            "constant step under the axial stability limit); `imex` (axial springs "
            "implicit, the rest Verlet: steps far above the axial limit on long "
            "risers); see docs/theory.md",
            choices=("dopri5", "tsit5", "dopri8", "heun", "bosh3", "kvaerno5", "verlet", "imex"),
        ),
        "rtol": _pos("relative tolerance of the step controller", "", 1.0e-6),
        "atol": _pos("absolute tolerance of the step controller", "", 1.0e-8),
        "time_step": _pos(
            "constant time step; default for `verlet` 0.9 of its stability "
            "limit (2 / omega_max undamped, less with damping; estimated from the "
            "section), for `imex` 0.9 of "
            "the transverse limit (at most 0.05 s), for the other solvers the "
            "adaptive step",
            "s",
            None,
        ),
        "max_steps": Key(
            "int",
            None,
            "",
            "cap on solver steps per chunk (default: scales with "
            "the chunk duration and the axial wave time step)",
            minimum=1,
        ),
        "chunk_outputs": Key(
            "int",
            50,
            "",
            "saved states per compiled chunk (progress and checkpoint granularity)",
            minimum=1,
        ),
    },
    "viv": {
        "profiles": [
            {
                "name": Key("str", "", "", "label of the current profile (summary, output)"),
                "probability": Key(
                    "float",
                    REQUIRED,
                    "",
                    "probability of the profile; the probabilities of all profiles sum to 1",
                    minimum=0.0,
                    maximum=1.0,
                ),
                "scale": Key(
                    "float",
                    None,
                    "",
                    "factor on the speeds of environment.current (or give depths and speeds)",
                    minimum=0.0,
                ),
                "depths": Key(
                    "floats", None, "m", "depths below the surface, increasing (with speeds)"
                ),
                "speeds": Key(
                    "floats",
                    None,
                    "m/s",
                    "speeds at the depths, towards environment.current.heading_deg",
                    minimum=0.0,
                ),
            }
        ],
    },
    "statics": {
        "tolerance": _pos("residual force relative to the force scale", "", 1.0e-8),
        "max_iterations": Key("int", 200, "", "Newton iterations per load step", minimum=1),
        "load_steps": Key("int", 1, "", "load increments (more if the first try fails)", minimum=1),
    },
}


def _cross_checks(cfg: dict, add) -> None:
    """Rules between keys; each broken rule is one line passed to ``add``."""
    env, riser = cfg["environment"], cfg["riser"]
    if riser["inner_diameter"] >= riser["outer_diameter"]:
        add(
            f"riser.inner_diameter = {riser['inner_diameter']!r}: must be less than "
            f"riser.outer_diameter = {riser['outer_diameter']!r}"
        )
    sb = env["seabed"]
    rise = np.tan(np.radians(sb["slope_deg"]))
    heading = np.radians(sb["slope_direction_deg"])

    def seabed_at(p):
        return -env["water_depth"] + rise * (p[0] * np.cos(heading) + p[1] * np.sin(heading))

    if sb["model"] == "soil" and sb["soil"]["shear_strength"] is None:
        add(
            "environment.seabed.soil.shear_strength: required when environment.seabed.model "
            "= 'soil'"
        )
    tol = 1e-9 * max(env["water_depth"], 1.0)
    for end in ("bottom", "top"):
        e = riser[end]
        seabed = seabed_at(e["position"])
        if e["position"][2] < seabed - tol:
            where = (
                "z = -environment.water_depth"
                if sb["slope_deg"] == 0
                else "the sloping seabed's z below it"
            )
            add(
                f"riser.{end}.position = {e['position']}: z = {e['position'][2]:g} is below the "
                f"seabed at {where} = {seabed:g}"
            )
        if e["condition"] == "clamped":
            if e["direction"] is None:
                add(f"riser.{end}.direction: required when condition = 'clamped'")
            elif np.linalg.norm(e["direction"]) == 0:
                add(f"riser.{end}.direction = {e['direction']}: must not be zero")
        m = e["motion"]
        harmonic = m["amplitude"] is not None or m["period"] is not None
        if harmonic and m["table"] is not None:
            add(f"riser.{end}.motion: give either amplitude and period or table")
        incomplete = m["amplitude"] is None or m["period"] is None
        if harmonic and incomplete and m["raos"] is None:
            add(f"riser.{end}.motion: harmonic motion needs amplitude and period")
        vessel = m["raos"] is not None
        if vessel and (harmonic or m["table"] is not None):
            add(f"riser.{end}.motion: give one of amplitude and period, table or raos")
        if not vessel:
            for key in ("heading_deg", "hang_off", "offset"):
                if m[key] is not None:
                    add(f"riser.{end}.motion.{key}: only for vessel motion (with raos)")
        if vessel and end == "bottom":
            add("riser.bottom.motion.raos: vessel motion is for the top end only")
        if vessel and cfg["environment"]["waves"]["theory"] == "none":
            add(
                f"riser.{end}.motion.raos: vessel motion needs a sea: set "
                "environment.waves.theory (airy, stokes2, jonswap, pierson_moskowitz)"
            )
        if (harmonic or m["table"] is not None or vessel) and e["condition"] == "free":
            add(f"riser.{end}.motion: a free end cannot have prescribed motion")
    bottom, top = np.asarray(riser["bottom"]["position"]), np.asarray(riser["top"]["position"])
    free_end = "free" in (riser["bottom"]["condition"], riser["top"]["condition"])
    if not free_end and np.linalg.norm(top - bottom) <= 1e-9 * riser["length"]:
        add(
            f"riser.top.position = {riser['top']['position']}: the same point as "
            "riser.bottom.position; the ends of a riser must be apart"
        )
    below = [
        e
        for e in ("bottom", "top")
        if riser[e]["position"][2] < seabed_at(riser[e]["position"]) - tol
    ]
    strain = None if below else _chord_strain(riser)  # an end refused above: one line
    # the limit itself is allowed: a length written as chord / 1.01 rounds to just above it
    if strain is not None and strain > MAX_STRETCH_STRAIN * (1.0 + 1e-9):
        add(
            f"riser.length = {riser['length']:g}: shorter than the distance between "
            "riser.bottom.position and riser.top.position "
            f"({riser['length'] * (1.0 + strain):g} m), an axial strain of at least "
            f"{strain:.3g} ({_percent(strain)} %); allowed at most {MAX_STRETCH_STRAIN:g} "
            f"({100 * MAX_STRETCH_STRAIN:g} %), the range of the linear-elastic section"
        )
    n = riser["segments"]
    for group in ("point_loads", "supports"):
        for i, item in enumerate(riser[group]):
            node = item["node"]
            if isinstance(node, int) and not 0 <= node <= n:
                add(f"riser.{group}.{i}.node = {node}: must be between 0 and riser.segments = {n}")
    _zone_checks(riser, add)
    _viv_profile_checks(cfg["viv"]["profiles"], add)
    cur = env["current"]
    if cur["profile"] == "table":
        missing = [k for k in ("depths", "speeds") if cur[k] is None]
        for k in missing:
            add(f"environment.current.{k}: required when profile = 'table'")
        if not missing:
            d = np.asarray(cur["depths"])
            if len(cur["speeds"]) != d.size or (
                cur["headings_deg"] is not None and len(cur["headings_deg"]) != d.size
            ):
                add(
                    "environment.current.speeds: must have as many entries as "
                    f"environment.current.depths ({d.size})"
                )
            if np.any(np.diff(d) <= 0):
                add(f"environment.current.depths = {cur['depths']}: must be strictly increasing")
            if np.any(d < 0):
                add(
                    f"environment.current.depths = {cur['depths']}: depths are >= 0 below the "
                    "surface"
                )
    lift = cfg["hydrodynamics"]["lift_model"]
    if lift["model"] == "record" and lift["record"] is None:
        add("hydrodynamics.lift_model.record: required when model = 'record'")
    _wave_checks(env["waves"], add)
    sim = cfg["simulation"]
    if sim["output_interval"] > sim["duration"]:
        add(
            f"simulation.output_interval = {sim['output_interval']!r}: must not exceed "
            f"simulation.duration = {sim['duration']!r}"
        )
    elif (outputs := sim["duration"] / sim["output_interval"]) > MAX_OUTPUTS:
        add(
            f"simulation.duration = {sim['duration']!r}: {outputs:.3g} saved states at "
            f"simulation.output_interval = {sim['output_interval']!r}; allowed at most "
            f"{MAX_OUTPUTS} (a longer output_interval or a shorter duration)"
        )


#: the probabilities of [[viv.profiles]] must sum to 1 within this
PROBABILITY_SUM_TOLERANCE = 1e-6


def _viv_profile_checks(profiles: list, add) -> None:
    """[[viv.profiles]]: scale or depths and speeds, probabilities summing to 1."""
    for i, p in enumerate(profiles):
        label = f"viv.profiles.{i}"
        table = p["depths"] is not None or p["speeds"] is not None
        if (p["scale"] is not None) == table:
            add(f"{label}: give either scale or depths and speeds")
            continue
        if not table:
            continue
        if p["depths"] is None or p["speeds"] is None:
            add(f"{label}: give both depths and speeds")
            continue
        d = np.asarray(p["depths"], dtype=float)
        if len(p["speeds"]) != d.size or d.size == 0:
            add(f"{label}.speeds: must have as many entries as {label}.depths ({d.size})")
        elif np.any(np.diff(d) <= 0) or d[0] < 0:
            add(f"{label}.depths = {p['depths']}: must be >= 0 and strictly increasing")
    if profiles:
        total = math.fsum(p["probability"] for p in profiles)
        if abs(total - 1.0) > PROBABILITY_SUM_TOLERANCE:
            add(
                f"viv.profiles.probability: the probabilities of the {len(profiles)} "
                f"profile(s) sum to {total:.10g}; they must sum to 1 within "
                f"{PROBABILITY_SUM_TOLERANCE:g}"
            )


def zone_label(zones: list, i: int) -> str:
    """``riser.zones.<i>``, with the zone's name where it has one."""
    name = zones[i]["name"]
    return f"riser.zones.{i}" + (f" ({name!r})" if name else "")


def _zone_checks(riser: dict, add) -> None:
    """Zones: start < end, inside the riser, on nodes, not overlapping; the zone's inner
    diameter below its outer diameter."""
    zones, length, n = riser["zones"], riser["length"], riser["segments"]
    l0 = length / n
    tol = ZONE_NODE_TOLERANCE * l0
    placed = []
    for i, z in enumerate(zones):
        label = zone_label(zones, i)
        if z["end"] <= z["start"]:
            add(f"{label}.end = {z['end']:g} m: must be greater than start = {z['start']:g} m")
            continue
        outside = [k for k in ("start", "end") if z[k] > length + tol]
        for k in outside:
            add(
                f"{label}.{k} = {z[k]:g} m: outside the riser, whose arc length runs from 0 "
                f"to riser.length = {length:g} m"
            )
        off = False
        for k in ("start", "end"):
            if k in outside:
                continue
            x = z[k] / l0
            if abs(x - round(x)) * l0 > tol:
                j = math.floor(x)
                add(
                    f"{label}.{k} = {z[k]:g} m: inside segment {j}, between the nodes at "
                    f"{j * l0:g} m (node {j}) and {(j + 1) * l0:g} m (node {j + 1}); zone "
                    f"ends must be on nodes (multiples of riser.length / riser.segments = "
                    f"{l0:g} m)"
                )
                off = True
        od = z["outer_diameter"] if z["outer_diameter"] is not None else riser["outer_diameter"]
        idm = z["inner_diameter"] if z["inner_diameter"] is not None else riser["inner_diameter"]
        if idm >= od:
            add(
                f"{label}.inner_diameter = {idm!r}: must be less than the zone's "
                f"outer_diameter = {od!r}"
            )
        if not outside and not off:
            placed.append((z["start"], z["end"], i))
    placed.sort()
    for (s0, e0, i0), (s1, _, i1) in zip(placed, placed[1:], strict=False):
        if s1 < e0 - tol:
            add(
                f"{zone_label(zones, i1)}.start = {s1:g} m: overlaps "
                f"{zone_label(zones, i0)} ({s0:g} m to {e0:g} m); zones must not overlap"
            )


def _wave_checks(waves: dict, add) -> None:
    """The keys each wave theory needs and the keys it does not take."""
    theory = waves["theory"]
    irregular_keys = ("significant_height", "peak_period", "gamma", "spreading_exponent")
    if theory in ("airy", "stokes2") and waves["height"] <= 0:
        add(f"environment.waves.height = {waves['height']!r}: must be > 0 for theory = {theory!r}")
    if theory in IRREGULAR_THEORIES:
        for key in ("significant_height", "peak_period"):
            if waves[key] is None:
                add(f"environment.waves.{key}: required when theory = {theory!r}")
        if waves["height"] != 0.0:
            add(
                f"environment.waves.height = {waves['height']!r}: not used by theory = "
                f"{theory!r}; give significant_height (and peak_period) instead"
            )
        if theory == "pierson_moskowitz" and waves["gamma"] not in (None, 1.0):
            add(
                f"environment.waves.gamma = {waves['gamma']!r}: pierson_moskowitz has gamma = 1; "
                "use theory = 'jonswap' for another gamma"
            )
    elif theory != "none":
        for key in irregular_keys:
            if waves[key] is not None:
                add(
                    f"environment.waves.{key} = {waves[key]!r}: only for theory = 'jonswap' or "
                    f"'pierson_moskowitz', not {theory!r}"
                )


def _percent(x: float) -> str:
    return f"{100 * x:.3g}" if x < 10 else f"{100 * x:.0f}"


def _chord_strain(riser: dict) -> float | None:
    """The least axial strain of a riser held at both ends, chord / length - 1 (None with a
    free end)."""
    ends = [riser[e] for e in ("bottom", "top")]
    if any(e["condition"] == "free" for e in ends):
        return None
    chord = float(np.linalg.norm(np.subtract(ends[1]["position"], ends[0]["position"])))
    return chord / riser["length"] - 1.0


def config_warnings(cfg: dict) -> list[str]:
    """Valid but unusual settings a user should hear about, one line each."""
    riser = cfg["riser"]
    lines = []
    strain = _chord_strain(riser)
    if strain is not None and strain > STRETCH_WARNING_STRAIN:
        chord = riser["length"] * (1.0 + strain)
        lines.append(
            f"riser.length = {riser['length']:g} m is shorter than the distance between "
            f"its ends ({chord:g} m): the riser is stretched to an axial strain of at "
            f"least {strain:.3g}"
        )
    return lines


@dataclass(frozen=True)
class Config:
    """A validated config: the nested dict with defaults filled in, its source text and the
    folder relative paths are resolved against."""

    data: dict
    text: str
    base_dir: Path
    source: str = "<config>"


def validate_config(raw, source: str = "the config") -> dict:
    """Check a model config given as plain data (dict); defaults filled in.

    **Raises:** :class:`~vivjax.io.schema.ConfigError` listing every problem.
    """
    return validate(SCHEMA, raw, _cross_checks, source=source)


def parse_config(text: str, fmt: str = "toml", base_dir: Path | str = ".") -> Config:
    """Parse and validate config text (``fmt`` "toml" or "yaml")."""
    data = validate_config(parse_text(text, fmt))
    return Config(data=data, text=text, base_dir=Path(base_dir))


def config_from_dict(raw: dict, base_dir: Path | str = ".", text: str | None = None) -> Config:
    """A validated :class:`Config` from plain data; ``text`` defaults to its TOML form."""
    data = validate_config(raw)
    if text is None:
        text = dict_to_toml(raw)
    return Config(data=data, text=text, base_dir=Path(base_dir))


def load_config(path: str | Path) -> Config:
    """Read and validate a TOML (``.toml``) or YAML (``.yml``, ``.yaml``) config file."""
    raw, text, _ = read_config_file(path)
    data = validate_config(raw, str(path))
    return Config(data=data, text=text, base_dir=Path(path).parent, source=str(path))


def default_config_path() -> Path:
    """The built-in seed example (the 3000 m steel catenary riser)."""
    return Path(__file__).resolve().parents[1] / "examples" / "scr_3000m.toml"


def schema_markdown() -> str:
    """The model config reference as a Markdown table (key, type, unit, default, meaning)."""
    return _schema_markdown(SCHEMA)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, np.generic):
        return _toml_value(v.item())
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def dict_to_toml(data: dict, prefix: str = "") -> str:
    """Plain data (tables of keys, arrays of tables, numbers, strings, lists) as TOML text."""
    lines, tables, arrays = [], [], []
    for k, v in data.items():
        if v is None:
            continue
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    out = "\n".join(lines)
    for k, v in tables:
        name = f"{prefix}{k}"
        body = dict_to_toml(v, name + ".")
        out += f"\n\n[{name}]\n{body}" if body.strip() else ""
    for k, items in arrays:
        name = f"{prefix}{k}"
        for item in items:
            out += f"\n\n[[{name}]]\n" + dict_to_toml(item, name + ".")
    return out.strip("\n") + "\n" if prefix == "" else out


def as_array(x) -> jnp.ndarray:
    return jnp.asarray(x, dtype=jnp.float64)
