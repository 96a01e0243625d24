"""The rules of the towing-tank record format (:mod:`vivjax._io.records`): its name and
version, the record kinds and rigid-cylinder dofs, the attribute schemas of the root,
``/model``, ``/environment`` and each run (:data:`ROOT_ATTRS`, :data:`MODEL_ATTRS`,
:data:`ENVIRONMENT_ATTRS`, :data:`RUN_ATTRS`: :class:`vivjax._io.schema.Key` objects), which
attributes a kind and dof require, and the measured and model datasets with their units.

Imports the config engine :mod:`vivjax._io.schema`.
"""

from __future__ import annotations

from vivjax._io.schema import REQUIRED, Key, interval, positive

_SCHEMA = "vivjax.record"
_SCHEMA_VERSION = 1
_RIGID = "rigid_cylinder"
_FLEX = "flexible_riser"
_KINDS = (_RIGID, _FLEX)
_BOTH = frozenset(_KINDS)
_DOFS = ("fixed", "cf", "cf_il", "forced_cf")
_PROFILE_UNITS = "m, m/s"

#: The root attributes (``schema`` and ``schema_version`` are checked against this
#: reader's format and version).
ROOT_ATTRS: dict[str, Key] = {
    "schema": Key("str", REQUIRED, "", "the format", choices=(_SCHEMA,)),
    "schema_version": Key("int", REQUIRED, "", "the version of the format"),
    "kind": Key("str", REQUIRED, "", "what was tested", choices=_KINDS),
    "facility": Key("str", REQUIRED, "", "where it was tested (may be empty)"),
    "description": Key("str", REQUIRED, "", "what was tested (may be empty)"),
}

#: The attributes of ``/model``; which of them are required is a rule of the kind and dof.
MODEL_ATTRS: dict[str, Key] = {
    "diameter": positive("diameter", "m"),
    "length": positive("length", "m"),
    "mass": positive("the moving mass", "kg", None),
    "mass_per_length": positive("mass per length", "kg/m", None),
    "dof": Key("str", None, "", "rigid cylinders: the degrees of freedom", choices=_DOFS),
    "stiffness_cf": positive("cross-flow spring stiffness", "N/m", None),
    "stiffness_il": positive("in-line spring stiffness", "N/m", None),
    "damping_ratio_cf": positive("cross-flow structural damping ratio", "1", None, False),
    "damping_ratio_il": positive("in-line structural damping ratio", "1", None, False),
    "bending_stiffness": positive("bending stiffness EI", "N m2", None),
    "axial_stiffness": positive("axial stiffness EA", "N", None),
    "top_tension": positive("effective tension at the top end", "N", None),
    "pretension": positive("pretension", "N", None),
    "roughness_kd": positive("relative roughness k/D", "1", None, False),
    "turbulence_intensity": positive("turbulence intensity", "1", None, False),
}

#: The record kinds each ``/model`` attribute belongs to.
_MODEL_KINDS: dict[str, frozenset[str]] = {
    name: frozenset({_RIGID})
    if name in ("dof", "stiffness_cf", "stiffness_il", "damping_ratio_cf", "damping_ratio_il")
    else frozenset({_FLEX})
    if name in ("bending_stiffness", "axial_stiffness", "top_tension", "pretension")
    else _BOTH
    for name in MODEL_ATTRS
}

#: The attributes of ``/environment``, both required.
ENVIRONMENT_ATTRS: dict[str, Key] = {
    "water_density": positive("water density", "kg/m3"),
    "kinematic_viscosity": positive("kinematic viscosity", "m2/s"),
}

#: The attributes of a run group (besides ``provenance_*``): ``tow_speed`` or a dataset
#: ``current_profile``, and the optional window calibration fits.
RUN_ATTRS: dict[str, Key] = {
    "tow_speed": positive("tow speed", "m/s", None, False),
    "window": interval("the span of the run that calibration fits, record time"),
    "inclination_deg": Key(
        "float",
        None,
        "deg",
        "rigid cylinders: angle of the cylinder axis from normal to the flow, in the plane of "
        "the axis and the tow direction (0: normal flow)",
        minimum=0.0,
        maximum=90.0,
        exclusive_maximum=True,
    ),
}

# Spring and damping attributes that a free direction of motion needs.
_DOF_REQUIRED = {
    "fixed": (),
    "forced_cf": (),
    "cf": ("stiffness_cf", "damping_ratio_cf"),
    "cf_il": ("stiffness_cf", "stiffness_il", "damping_ratio_cf", "damping_ratio_il"),
}
_ENV_ATTRS = tuple(ENVIRONMENT_ATTRS)
_ROOT_ATTRS = tuple(ROOT_ATTRS)

# Measured run datasets: name -> (units, per, kinds, long_name); per is "" (one value per
# sample), "sensor" (one column per accelerometer) or "gauge" (one per strain gauge).
_MEASURED: dict[str, tuple[str, str, frozenset[str], str]] = {
    "displacement_cf": ("m", "", frozenset({_RIGID}), "cross-flow displacement"),
    "displacement_il": ("m", "", frozenset({_RIGID}), "in-line displacement"),
    "force_drag": ("N", "", frozenset({_RIGID}), "hydrodynamic drag force"),
    "force_lift": ("N", "", frozenset({_RIGID}), "hydrodynamic lift force"),
    "forced_motion_cf": ("m", "", frozenset({_RIGID}), "imposed cross-flow motion"),
    "acceleration_cf": ("m/s2", "sensor", frozenset({_FLEX}), "cross-flow acceleration"),
    "acceleration_il": ("m/s2", "sensor", frozenset({_FLEX}), "in-line acceleration"),
    "axial_tension": ("N", "", frozenset({_FLEX}), "axial tension"),
    "strain": ("1", "gauge", frozenset({_FLEX}), "bending strain at the gauges"),
    "tracking_cf": ("m", "target", frozenset({_FLEX}), "cross-flow displacement of the targets"),
    "tracking_il": ("m", "target", frozenset({_FLEX}), "in-line displacement of the targets"),
}
# Strain-gauge datasets of /model (flexible risers): name -> (units, rule, long_name).
_GAUGE_DATASETS: dict[str, tuple[str, str, str]] = {
    "gauge_arc_length": ("m", "arc", "strain gauge arc length from the bottom end"),
    "gauge_radius": ("m", "positive", "strain gauge distance from the riser axis"),
    "gauge_angle": ("rad", "finite", "strain gauge angle from in-line towards cross-flow"),
}
_MODEL_DATASETS = ("sensor_arc_length", *_GAUGE_DATASETS, "tracking_arc_length")
_RUN_DATASETS = ("time", "current_profile", *_MEASURED)
_LONG_NAMES = {
    "time": "time",
    "current_profile": "current profile: depth below the surface, speed",
    "sensor_arc_length": "sensor arc length from the bottom end",
    **{name: spec[3] for name, spec in _MEASURED.items()},
    **{name: spec[2] for name, spec in _GAUGE_DATASETS.items()},
    "tracking_arc_length": "optical tracking target arc length from the bottom end",
}
