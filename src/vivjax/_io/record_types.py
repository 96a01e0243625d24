"""The in-memory types of a towing-tank record (:mod:`vivjax._io.records`): the
:class:`Record` of one test campaign, its :class:`ModelInfo` and :class:`Run` objects (arrays
float64 and read-only, equality comparing array values), and :class:`RecordError`, which
lists every problem of a record that breaks the schema.

Imports :mod:`vivjax._errors` and the format's rules :mod:`vivjax._io.record_rules`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from vivjax._errors import UserError
from vivjax._io.record_rules import _MEASURED, _MODEL_DATASETS, _RUN_DATASETS, MODEL_ATTRS


class RecordError(UserError, ValueError):
    """A record (HDF5 file, CSV set or in-memory ``Record``) breaks the schema.

    ``problems`` holds one message per problem; the exception message lists them all, one
    per line, after a header line naming the source.
    """

    def __init__(self, source: object, problems: Iterable[str]) -> None:
        self.source = str(source)
        self.problems = tuple(problems)
        count = len(self.problems)
        header = f"invalid record {self.source} ({count} problem{'s' * (count != 1)}):"
        super().__init__("\n".join((header, *self.problems)))


def _frozen_array(value: Any) -> np.ndarray:
    array = np.array(value, dtype=np.float64)
    array.flags.writeable = False
    return array


def _fields_equal(a: Any, b: Any) -> bool:
    if type(a) is not type(b):
        return NotImplemented
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not (isinstance(x, np.ndarray) and isinstance(y, np.ndarray)):
                return False
            if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                return False
        elif x != y:
            return False
    return True


@dataclass(frozen=True, eq=False)
class ModelInfo:
    """The test model. SI units; ``None`` where the attribute is absent.

    Common: ``diameter`` (m), ``length`` (m), ``mass`` (kg, the moving mass) and/or
    ``mass_per_length`` (kg/m), optional ``roughness_kd`` and ``turbulence_intensity`` (1).
    Rigid cylinder: ``dof`` ("fixed", "cf", "cf_il", "forced_cf"), ``stiffness_cf``,
    ``stiffness_il`` (N/m), ``damping_ratio_cf``, ``damping_ratio_il`` (1).
    Flexible riser: ``bending_stiffness`` (N m2), ``axial_stiffness`` (N), ``top_tension``
    and/or ``pretension`` (N), ``sensor_arc_length`` (n_sensors,) m from the bottom end;
    strain gauges, where the riser has them: ``gauge_arc_length`` (n_gauges,) m from the
    bottom end, ``gauge_angle`` (n_gauges,) rad around the section from in-line (+x, the
    tow direction) towards cross-flow (+y), ``gauge_radius`` (n_gauges,) m from the axis
    (``None``: the outer radius, ``diameter / 2``; see :meth:`gauge_radii`); optical
    tracking targets, where the riser has them: ``tracking_arc_length`` (n_targets,) m.
    Arrays are float64 and read-only; equality compares array values.
    """

    diameter: float
    length: float
    mass: float | None = None
    mass_per_length: float | None = None
    dof: str | None = None
    stiffness_cf: float | None = None
    stiffness_il: float | None = None
    damping_ratio_cf: float | None = None
    damping_ratio_il: float | None = None
    bending_stiffness: float | None = None
    axial_stiffness: float | None = None
    top_tension: float | None = None
    pretension: float | None = None
    sensor_arc_length: np.ndarray | None = None
    roughness_kd: float | None = None
    turbulence_intensity: float | None = None
    gauge_arc_length: np.ndarray | None = None
    gauge_angle: np.ndarray | None = None
    gauge_radius: np.ndarray | None = None
    tracking_arc_length: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name, key in MODEL_ATTRS.items():
            value = getattr(self, name)
            if value is not None and key.kind == "float":
                object.__setattr__(self, name, float(value))
        for name in _MODEL_DATASETS:
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen_array(getattr(self, name)))

    def gauge_radii(self) -> np.ndarray | None:
        """(n_gauges,) m: ``gauge_radius``, or the outer radius ``diameter / 2`` for every
        gauge when it is not given; ``None`` without gauges."""
        if self.gauge_arc_length is None:
            return None
        if self.gauge_radius is not None:
            return np.array(self.gauge_radius)
        return np.full(self.gauge_arc_length.shape, 0.5 * self.diameter)

    __eq__ = _fields_equal


@dataclass(frozen=True, eq=False)
class Run:
    """One tow: its name, the flow, the sample times and what was measured.

    The flow is ``tow_speed`` (m/s) or ``current_profile`` (n, 2): depth below the mean
    water surface (m, increasing) and speed along the tow direction (m/s). ``time`` is
    (nt,) s. Measured arrays, ``None`` when not measured: ``displacement_cf``,
    ``displacement_il`` (nt,) m; ``force_drag``, ``force_lift`` (nt,) N (hydrodynamic, the
    model's inertia removed); ``forced_motion_cf`` (nt,) m; ``acceleration_cf``,
    ``acceleration_il`` (nt, n_sensors) m/s2; ``axial_tension`` (nt,) N; ``strain`` (nt,
    n_gauges) bending strain at the strain gauges (1, tension positive). NaN samples of the
    per-sensor arrays (``acceleration_*``, ``strain``, ``tracking_*``) are missing samples;
    ``tracking_cf``, ``tracking_il`` (nt, n_targets) m the cross-flow (y) and in-line (x)
    displacement of optical tracking targets from their rest position. Arrays are float64
    and read-only; equality compares array values.

    ``window`` ``(t_start, t_end)`` s, optional: the span of the run that calibration fits
    (steady state, whole cycles); ``noise_std`` optional, measured dataset name -> standard
    deviation of its measurement noise in the dataset's units (a float, or a tuple of one
    per sensor for per-sensor datasets). ``inclination_deg`` optional, rigid cylinders: the
    angle of the cylinder axis from normal to the flow (deg, 0 <= theta < 90; None: 0).
    """

    name: str
    time: np.ndarray
    tow_speed: float | None = None
    current_profile: np.ndarray | None = None
    window: tuple[float, float] | None = None
    noise_std: dict | None = None
    displacement_cf: np.ndarray | None = None
    displacement_il: np.ndarray | None = None
    force_drag: np.ndarray | None = None
    force_lift: np.ndarray | None = None
    forced_motion_cf: np.ndarray | None = None
    acceleration_cf: np.ndarray | None = None
    acceleration_il: np.ndarray | None = None
    axial_tension: np.ndarray | None = None
    strain: np.ndarray | None = None
    tracking_cf: np.ndarray | None = None
    tracking_il: np.ndarray | None = None
    inclination_deg: float | None = None

    def __post_init__(self) -> None:
        for name in _RUN_DATASETS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _frozen_array(value))
        if self.tow_speed is not None:
            object.__setattr__(self, "tow_speed", float(self.tow_speed))
        if self.window is not None:
            object.__setattr__(self, "window", tuple(float(x) for x in self.window))
        if self.inclination_deg is not None:
            object.__setattr__(self, "inclination_deg", float(self.inclination_deg))
        if self.noise_std is not None:
            noise = {}
            for name, value in dict(self.noise_std).items():
                array = np.asarray(value, dtype=np.float64)
                noise[name] = float(array) if array.ndim == 0 else tuple(array.tolist())
            object.__setattr__(self, "noise_std", noise or None)

    @property
    def measured(self) -> dict[str, np.ndarray]:
        """The measured arrays that are present, by dataset name (time excluded)."""
        return {name: getattr(self, name) for name in _MEASURED if getattr(self, name) is not None}

    __eq__ = _fields_equal


@dataclass(frozen=True, eq=False)
class Record:
    """One test campaign on one model: what :func:`read_record` returns.

    ``kind`` is "rigid_cylinder" or "flexible_riser"; ``water_density`` kg/m3,
    ``kinematic_viscosity`` m2/s; ``runs`` in file order.
    """

    kind: str
    facility: str
    description: str
    model: ModelInfo
    water_density: float
    kinematic_viscosity: float
    runs: tuple[Run, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "runs", tuple(self.runs))
        object.__setattr__(self, "water_density", float(self.water_density))
        object.__setattr__(self, "kinematic_viscosity", float(self.kinematic_viscosity))
        if not isinstance(self.model, ModelInfo):
            raise TypeError(f"Record.model must be a ModelInfo, got {type(self.model).__name__}")
        for run in self.runs:
            if not isinstance(run, Run):
                raise TypeError(f"Record.runs must hold Run objects, got {type(run).__name__}")

    def run(self, name: str) -> Run:
        """The run called ``name``; ``KeyError`` listing the names if there is none."""
        for run in self.runs:
            if run.name == name:
                return run
        raise KeyError(f"no run {name!r}; runs: {', '.join(r.name for r in self.runs)}")

    __eq__ = _fields_equal
