"""The model config's schema: the tables of keys of a model config (:data:`SCHEMA`, with
the end and zone tables :data:`END_SCHEMA` and :data:`ZONE_SCHEMA`), each key with its
kind, default, unit, bounds and meaning, and the reference generated from them
(:func:`schema_markdown`, ``docs/config.md``). The rules between keys are in
:mod:`vivjax._io.model_checks`; loading a config is :mod:`vivjax._io.config`.
"""

from __future__ import annotations

from vivjax._io.schema import REQUIRED, Key
from vivjax._io.schema import positive as _pos
from vivjax._io.schema import schema_markdown as _schema_markdown
from vivjax._io.solver_keys import solver_keys
from vivjax._physics.irregular_waves import (
    DEFAULT_COMPONENTS,
    GAMMA_RANGE,
    MAX_COMPONENTS,
    MAX_SPREADING_EXPONENT,
)
from vivjax._physics.irregular_waves import SPECTRA as IRREGULAR_THEORIES

__all__ = ["END_SCHEMA", "MAX_SEGMENTS", "SCHEMA", "ZONE_SCHEMA", "schema_markdown"]

#: the largest riser.segments accepted: beyond it the model outgrows memory and time.
MAX_SEGMENTS = 20_000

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
                "suction_decay": _pos(
                    "lambda_suc: uplift distance beyond the suction peak over which the "
                    "suction decays to zero, in outer diameters",
                    "",
                    0.6,
                ),
                "repenetration_offset": Key(
                    "float",
                    0.3,
                    "",
                    "lambda_rep: the backbone's shift on re-penetration, a fraction of the "
                    "largest uplift below the largest penetration",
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
        **solver_keys(
            rtol=1.0e-6,
            atol=1.0e-8,
            max_steps_doc="cap on solver steps per chunk (default: scales with "
            "the chunk duration and the axial wave time step)",
        ),
        "time_step": _pos(
            "constant time step; default for `verlet` 0.9 of its stability "
            "limit (2 / omega_max undamped, less with damping; estimated from the "
            "section), for `imex` 0.9 of "
            "the transverse limit (at most 0.05 s), for the other solvers the "
            "adaptive step",
            "s",
            None,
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


def schema_markdown() -> str:
    """The model config reference as a Markdown table (key, type, unit, default, meaning)."""
    return _schema_markdown(SCHEMA)
