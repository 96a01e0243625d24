"""The schema of a synth config (:mod:`vivjax.calibration._synth`): the ``[synth]`` table
(:data:`TABLE_SCHEMA`), its ``[synth.model]`` (:data:`MODEL_SCHEMA`), one ``[[synth.runs]]``
entry (:data:`RUN_SCHEMA`) and ``[synth.hydrodynamics]`` (:data:`HYDRODYNAMICS_SCHEMA`: the
model config's ``[hydrodynamics]``, a coefficient also an inline table
:data:`INLINE_TABLE_SCHEMA`); the default channels of each dof (:data:`DEFAULT_CHANNELS`) and
the ``[synth.model]`` keys that only one kind, or a dof, uses.

Imports the config engine :mod:`vivjax._io.schema`, the model config's schema
(:mod:`vivjax._io.config`) and the channels and orientations of the set-ups
(:mod:`vivjax.calibration._setups`).
"""

from __future__ import annotations

from vivjax._io.config import MAX_SEGMENTS, solver_keys
from vivjax._io.config import SCHEMA as MODEL_CONFIG_SCHEMA
from vivjax._io.schema import REQUIRED, Key, OneOf, interval
from vivjax._io.schema import positive as _pos
from vivjax._physics.coefficients import COEFFICIENT_KEYS
from vivjax.calibration._setups import CHANNELS, FLEXIBLE_CHANNELS, ORIENTATIONS

DEFAULT_CHANNELS = {
    "fixed": ("force_drag", "force_lift"),
    "forced_cf": ("force_drag", "force_lift"),
    "cf": ("displacement_cf", "force_drag", "force_lift"),
    "cf_il": CHANNELS,
}


KINDS = ("rigid_cylinder", "flexible_riser")


_RIGID_ONLY = ("dof", "stiffness_cf", "stiffness_il", "damping_ratio_cf", "damping_ratio_il")


_FLEXIBLE_ONLY = (
    "bending_stiffness",
    "axial_stiffness",
    "top_tension",
    "pretension",
    "sensor_arc_length",
    "gauge_arc_length",
    "gauge_angle",
    "gauge_radius",
    "tracking_arc_length",
)


_DOF_NEEDS = {
    "fixed": (),
    "forced_cf": (),
    "cf": ("stiffness_cf", "damping_ratio_cf"),
    "cf_il": ("stiffness_cf", "stiffness_il", "damping_ratio_cf", "damping_ratio_il"),
}

#: ``[synth.model]``: the record's ``/model`` attributes (SI units).
MODEL_SCHEMA: dict = {
    "diameter": _pos("diameter", "m"),
    "length": _pos("length", "m"),
    "mass": _pos("moving mass", "kg", None),
    "mass_per_length": _pos("mass per length", "kg/m", None),
    "dof": Key(
        "str", None, "", "rigid cylinders: the degrees of freedom", choices=tuple(DEFAULT_CHANNELS)
    ),
    "stiffness_cf": _pos("rigid cylinders: cross-flow spring stiffness", "N/m", None),
    "stiffness_il": _pos("rigid cylinders: in-line spring stiffness", "N/m", None),
    "damping_ratio_cf": _pos(
        "rigid cylinders: cross-flow structural damping ratio", "", None, False
    ),
    "damping_ratio_il": _pos("rigid cylinders: in-line structural damping ratio", "", None, False),
    "bending_stiffness": _pos("flexible risers: bending stiffness EI", "N m2", None),
    "axial_stiffness": _pos("flexible risers: axial stiffness EA", "N", None),
    "top_tension": _pos("flexible risers: effective tension at the top end", "N", None),
    "pretension": _pos("flexible risers: pretension", "N", None),
    "sensor_arc_length": Key(
        "floats", None, "m", "flexible risers: sensor positions from the bottom end", minimum=0.0
    ),
    "gauge_arc_length": Key(
        "floats",
        None,
        "m",
        "flexible risers: strain gauge positions from the bottom end",
        minimum=0.0,
    ),
    "gauge_angle": Key(
        "floats", None, "rad", "flexible risers: strain gauge angles, from in-line to cross-flow"
    ),
    "gauge_radius": Key(
        "floats",
        None,
        "m",
        "flexible risers: strain gauge distances from the axis (default diameter / 2)",
        minimum=0.0,
    ),
    "tracking_arc_length": Key(
        "floats",
        None,
        "m",
        "flexible risers: optical tracking target positions from the bottom end",
        minimum=0.0,
    ),
    "roughness_kd": _pos("relative roughness k/D", "", None, False),
    "turbulence_intensity": _pos("turbulence intensity", "", None, False),
}

#: One ``[[synth.runs]]`` entry.
RUN_SCHEMA: dict = {
    "name": Key("str", REQUIRED, "", "run name"),
    "tow_speed": _pos("tow speed (or give the run's current)", "m/s", None, False),
    "current": {
        "profile": Key(
            "str",
            None,
            "",
            "the run's current instead of a tow speed: uniform, linear (surface_speed to 0 at "
            "zero_depth, 0 below) or table (depths and speeds; a step is two close depths)",
            choices=("uniform", "linear", "table"),
        ),
        "surface_speed": Key("float", None, "m/s", "uniform and linear: speed at the surface"),
        "zero_depth": _pos("linear: depth where the speed reaches zero", "m", None),
        "depths": Key(
            "floats", None, "m", "table: depths below the surface, increasing", minimum=0.0
        ),
        "speeds": Key("floats", None, "m/s", "table: speeds at the depths"),
    },
    "duration": _pos("simulated time of this run (default synth.duration)", "s", None),
    "window": interval("[t_start, t_end] stored as the run's window attribute (optional)"),
    "amplitude": _pos("forced_cf: amplitude A of y = A sin(2 pi t / T + phase)", "m", None),
    "period": _pos("forced_cf: period T", "s", None),
    "phase_deg": Key("float", 0.0, "deg", "forced_cf: phase"),
    "inclination_deg": Key(
        "float",
        None,
        "deg",
        "rigid cylinders: angle of the cylinder axis from normal to the flow (0: normal)",
        minimum=0.0,
        maximum=90.0,
        exclusive_maximum=True,
    ),
}

#: An inline coefficient table of ``[synth.hydrodynamics]``.
INLINE_TABLE_SCHEMA: dict = {
    "reynolds": Key(
        "floats",
        REQUIRED,
        "",
        "Reynolds grid, strictly increasing",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    "values": Key("floats", REQUIRED, "", "coefficient at each grid point", minimum=0.0),
}

#: ``[synth.hydrodynamics]``: the model config's ``[hydrodynamics]``, a coefficient also an
#: inline table (:data:`INLINE_TABLE_SCHEMA`).
HYDRODYNAMICS_SCHEMA: dict = MODEL_CONFIG_SCHEMA["hydrodynamics"] | {
    key: OneOf(
        (MODEL_CONFIG_SCHEMA["hydrodynamics"][key], INLINE_TABLE_SCHEMA),
        MODEL_CONFIG_SCHEMA["hydrodynamics"][key].default,
        doc=MODEL_CONFIG_SCHEMA["hydrodynamics"][key].doc + ", or an inline {reynolds, values}",
    )
    for key in COEFFICIENT_KEYS
}

#: The ``[synth]`` table.
TABLE_SCHEMA: dict = {
    "kind": Key("str", "rigid_cylinder", "", "what was tested", choices=KINDS),
    "facility": Key("str", "synthetic (vivjax synth)", "", "facility attribute of the record"),
    "description": Key("str", "", "", "description attribute of the record"),
    "seed": Key("int", 0, "", "seed of the noise (NumPy default_rng)", minimum=0),
    "noise": _pos("noise standard deviation over the RMS of each channel", "", 0.0, False),
    "duration": _pos("simulated time of each run", "s", 4.0),
    "sample_interval": _pos("time between samples", "s", 0.02),
    "channels": Key(
        "strs",
        None,
        "",
        "measured channels (default by kind and dof)",
        choices=(*CHANNELS, *FLEXIBLE_CHANNELS),
    ),
    "segments": Key(
        "int", 12, "", "flexible risers: segments of the model", minimum=2, maximum=MAX_SEGMENTS
    ),
    "orientation": Key("str", "vertical", "", "flexible risers: orientation", choices=ORIENTATIONS),
    **solver_keys(
        rtol=1.0e-9,
        atol=1.0e-11,
        max_steps_doc="step budget of each solve (default: from the model and the run's duration)",
        solver_doc=None,
    ),
    "model": MODEL_SCHEMA,
    "environment": {
        "water_density": _pos("water density", "kg/m3", 1000.0),
        "kinematic_viscosity": _pos("kinematic viscosity", "m2/s", 1.0e-6),
    },
    "hydrodynamics": HYDRODYNAMICS_SCHEMA,
    "runs": [RUN_SCHEMA],
}

#: A synth config file: one table ``[synth]``.
SCHEMA: dict = {"synth": TABLE_SCHEMA}
