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

The parts live in their own modules and are importable from here: what both set-ups share
(:mod:`~vivjax.calibration._setups_shared`: :class:`SetupError`, the run's flow, the record's
hydrodynamics, the lift modes), the rigid-cylinder set-up
(:mod:`~vivjax.calibration._setups_rigid`) and its sensors
(:mod:`~vivjax.calibration._setups_rigid_sensors`), the flexible-riser set-up
(:mod:`~vivjax.calibration._setups_flexible`) and its sensors
(:mod:`~vivjax.calibration._setups_flexible_sensors`).

Imports :mod:`vivjax._io` (records, config, build), :mod:`vivjax._model`,
:mod:`vivjax._physics`, :mod:`vivjax.post._stresses` (the joint curvature) and
:mod:`vivjax._solvers.modes` (through its parts); nothing from the rest of
:mod:`vivjax.calibration`.
"""

from __future__ import annotations

from vivjax.calibration._setups_flexible import ORIENTATIONS as ORIENTATIONS
from vivjax.calibration._setups_flexible import flexible_riser_model as flexible_riser_model
from vivjax.calibration._setups_flexible_sensors import FLEXIBLE_CHANNELS as FLEXIBLE_CHANNELS
from vivjax.calibration._setups_flexible_sensors import GaugeOperator as GaugeOperator
from vivjax.calibration._setups_flexible_sensors import bending_strain as bending_strain
from vivjax.calibration._setups_flexible_sensors import gauge_operator as gauge_operator
from vivjax.calibration._setups_flexible_sensors import interpolation_matrix as interpolation_matrix
from vivjax.calibration._setups_flexible_sensors import observe_flexible as observe_flexible
from vivjax.calibration._setups_flexible_sensors import top_tension as top_tension
from vivjax.calibration._setups_rigid import fit_harmonic as fit_harmonic
from vivjax.calibration._setups_rigid import inclined as inclined
from vivjax.calibration._setups_rigid import rigid_cylinder_model as rigid_cylinder_model
from vivjax.calibration._setups_rigid_sensors import CHANNELS as CHANNELS
from vivjax.calibration._setups_rigid_sensors import hydrodynamic_force as hydrodynamic_force
from vivjax.calibration._setups_rigid_sensors import observe as observe
from vivjax.calibration._setups_shared import SetupError as SetupError
from vivjax.calibration._setups_shared import needs_lift_modes as needs_lift_modes
from vivjax.calibration._setups_shared import run_flow as run_flow
from vivjax.calibration._setups_shared import set_lift_modes as set_lift_modes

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
