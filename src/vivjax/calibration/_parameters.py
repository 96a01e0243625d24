"""The calibrated parameters: which coefficient entries are free, and their transforms.

A fit optimises one flat vector ``theta`` of unconstrained numbers, one per free table
entry. Each free entry maps to its coefficient value through a transform that keeps it
in range:

- ``"log"`` (default without bounds): ``value = exp(theta)``, positive; Adam steps are then
  relative changes of the value;
- ``"bounded"`` (default with ``bounds = [lo, hi]``): ``value = lo + (hi - lo) sigmoid(theta)``;
- ``"identity"``: ``value = theta``.

Entries that are not free keep their initial values. A coefficient is a
:class:`~vivjax._physics.coefficients.ConstantCoefficient` (no ``reynolds`` grid) or a
:class:`~vivjax._physics.coefficients.CoefficientTable` on a ``reynolds`` grid and
optionally further axes (``roughness``, ``amplitude_ratio``, ...; values flat in C order,
reynolds slowest);
the parameters are placed into a model's ``Hydrodynamics`` with ``eqx.tree_at``, so
gradients reach only them.

The wake-oscillator constants A, epsilon and CL0 (:data:`LIFT_CONSTANT_KEYS`) are
parameters too: constants placed into each model's
:class:`~vivjax._physics.lift.WakeOscillatorLift`; so is the excitation table
Ce(A/D, f D / U) of the :class:`~vivjax._physics.lift.ResponseLift` (:data:`LIFT_TABLE_KEYS`:
axes reynolds with one point, amplitude_ratio, frequency_ratio), and the parameters of
the excitation curve family (:data:`EXCITATION_CURVE_KEYS`, constants): with any of them
Ce is the :class:`~vivjax._physics.builtin_tables.ExcitationCurve` of their values (the
others at :data:`~vivjax._physics.builtin_tables.EXCITATION_CURVE_DEFAULTS`), evaluated in
closed form. All are
placed by :meth:`Parameters.lift_fields`.

Imports :mod:`vivjax._model` and :mod:`vivjax._physics` (coefficients, builtin_tables) only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from vivjax._model import Hydrodynamics
from vivjax._physics.builtin_tables import EXCITATION_CURVE_DEFAULTS, excitation_curve_module
from vivjax._physics.coefficients import (
    AXIS_NAMES,
    COEFFICIENT_KEYS,
    AbstractCoefficient,
    CoefficientTable,
    ConstantCoefficient,
)

__all__ = [
    "EXCITATION_CURVE_KEYS",
    "LIFT_CONSTANT_KEYS",
    "LIFT_TABLE_GROUPS",
    "LIFT_TABLE_KEYS",
    "TRANSFORMS",
    "ParameterSpec",
    "Parameters",
]

TRANSFORMS = ("log", "bounded", "identity")
#: Calibratable lift-model constants: parameter key -> field of the lift model. They are
#: constants (no ``reynolds`` grid) and need ``lift_model = {model = "wake_oscillator"}``.
LIFT_CONSTANT_KEYS = {
    "wake_oscillator_a": "a",
    "wake_oscillator_epsilon": "epsilon",
    "wake_oscillator_cl0": "cl0",
}
#: Calibratable lift-model tables: parameter key -> field of the lift model. They need
#: ``lift_model = {model = "response"}`` and the axes of :data:`LIFT_TABLE_AXES`.
LIFT_TABLE_KEYS = {"excitation": "excitation"}
#: The axes of a lift-model table: reynolds (one point: Re-independent), then these.
LIFT_TABLE_AXES = ("amplitude_ratio", "frequency_ratio")
#: The group of the fitted-table file a lift-model table is written to: the group that
#: ``hydrodynamics.lift_model.excitation = "<file>.h5"`` reads.
LIFT_TABLE_GROUPS = {"excitation": "lift"}
#: The parameters of the excitation curve family: parameter key -> argument of
#: :func:`~vivjax._physics.builtin_tables.excitation_curve`. Constants; they need
#: ``lift_model = {model = "response"}``; the curve sampled on the built-in grid replaces
#: the model's ``excitation`` and is written to group ``lift`` of the fitted-table file.
EXCITATION_CURVE_KEYS = {f"excitation_{name}": name for name in EXCITATION_CURVE_DEFAULTS}


@dataclass(frozen=True)
class ParameterSpec:
    """One calibrated coefficient.

    ``key`` a coefficient key (``drag_normal``, ...); ``reynolds`` the grid (None: a
    constant); ``initial`` the starting values (flat, one per grid point); ``free`` which
    entries are fitted; ``transform`` one of :data:`TRANSFORMS`; ``bounds`` (lo, hi) or None.
    """

    key: str
    reynolds: np.ndarray | None
    initial: np.ndarray
    free: np.ndarray
    transform: str
    bounds: tuple[float, float] | None
    axes: tuple[tuple[str, np.ndarray], ...] = ()

    @property
    def size(self) -> int:
        return int(self.initial.size)

    @property
    def shape(self) -> tuple[int, ...]:
        """Table shape: (reynolds points, then one length per further axis); () constant."""
        if self.reynolds is None:
            return ()
        return (int(self.reynolds.size), *(int(g.size) for _, g in self.axes))

    @property
    def axis_key(self) -> tuple:
        """Hashable form of :attr:`axes` (names and grid points)."""
        return tuple((name, tuple(float(x) for x in g)) for name, g in self.axes)

    def check(self) -> list[str]:
        """Problems with this spec, each naming its config key (empty when fine)."""
        where = f"calibration.parameters.{self.key}"
        out = []
        known = (*COEFFICIENT_KEYS, *LIFT_CONSTANT_KEYS, *LIFT_TABLE_KEYS, *EXCITATION_CURVE_KEYS)
        if self.key not in known:
            out.append(f"{where}: unknown coefficient key; allowed: {', '.join(known)}")
        if self.key in LIFT_CONSTANT_KEYS and self.reynolds is not None:
            out.append(f"{where}.reynolds: a lift-model constant has no Reynolds grid")
        if self.key in EXCITATION_CURVE_KEYS and self.reynolds is not None:
            out.append(
                f"{where}.reynolds: a parameter of the excitation curve is a constant "
                "(no Reynolds grid or further axes)"
            )
        if self.key in LIFT_TABLE_KEYS:
            names = tuple(name for name, _ in self.axes)
            if self.reynolds is None or self.reynolds.size != 1:
                got = None if self.reynolds is None else self.reynolds.tolist()
                out.append(
                    f"{where}.reynolds = {got!r}: the excitation table has one Reynolds "
                    "point (it is Re-independent), e.g. reynolds = [1.0e4]"
                )
            if names != LIFT_TABLE_AXES:
                out.append(
                    f"{where}: axes {list(names)}; the excitation table needs the grids "
                    f"{' and '.join(LIFT_TABLE_AXES)} (and no other)"
                )
        if self.transform not in TRANSFORMS:
            out.append(f"{where}.transform = {self.transform!r}: allowed are {TRANSFORMS}")
        if self.reynolds is not None:
            g = self.reynolds
            if g.ndim != 1 or g.size < 1 or np.any(g <= 0) or np.any(np.diff(g) <= 0):
                out.append(f"{where}.reynolds: must be positive and strictly increasing")
        for name, g in self.axes:
            if self.reynolds is None:
                out.append(f"{where}.{name}: a further axis needs a reynolds grid too")
            if name not in AXIS_NAMES[1:]:
                out.append(f"{where}.{name}: unknown axis; allowed: {AXIS_NAMES[1:]}")
            if g.ndim != 1 or g.size < 1 or np.any(np.diff(g) <= 0):
                out.append(f"{where}.{name}: grid must be strictly increasing")
        n_grid = int(np.prod(self.shape)) if self.shape else 1
        if self.initial.size != n_grid:
            out.append(
                f"{where}.initial: {self.initial.size} values, the grid has {n_grid} points"
                + (" (C order: reynolds slowest)" if self.axes else "")
            )
        if self.free.shape != self.initial.shape:
            out.append(f"{where}.free: {self.free.size} flags for {self.initial.size} values")
        if not np.all(np.isfinite(self.initial)):
            out.append(f"{where}.initial: values must be finite")
        if self.transform == "log" and np.any(self.initial <= 0):
            out.append(
                f"{where}.initial: the 'log' transform needs positive values, got "
                f"{self.initial.tolist()} (use transform = 'identity' or bounds)"
            )
        if self.bounds is not None:
            lo, hi = self.bounds
            if not (math.isfinite(lo) and math.isfinite(hi)):
                out.append(f"{where}.bounds = {[lo, hi]}: must be finite numbers")
            elif not lo < hi:
                out.append(f"{where}.bounds = {[lo, hi]}: needs lo < hi")
            elif self.transform != "bounded":
                out.append(
                    f"{where}.bounds = {[lo, hi]}: used by transform = 'bounded' only "
                    f"(the transform is {self.transform!r}); drop one of them"
                )
            elif np.any(self.initial <= lo) or np.any(self.initial >= hi):
                out.append(
                    f"{where}.initial = {self.initial.tolist()}: must lie strictly "
                    f"inside bounds = {[lo, hi]}"
                )
        elif self.transform == "bounded":
            out.append(f"{where}: transform 'bounded' needs bounds = [lo, hi]")
        return out


def _bounds(spec: ParameterSpec) -> tuple[float, float]:
    """(lo, hi) of a parameter with the "bounded" transform (its spec always has them)."""
    assert spec.bounds is not None, f"{spec.key}: the bounded transform needs bounds"
    return spec.bounds


class Parameters:
    """A set of :class:`ParameterSpec`, with the map theta <-> coefficient values."""

    def __init__(self, specs: list[ParameterSpec]) -> None:
        self.specs = tuple(specs)
        self.keys = tuple(s.key for s in specs)
        self.sizes = tuple(int(np.sum(s.free)) for s in specs)

    @property
    def n_free(self) -> int:
        return int(sum(self.sizes))

    def _forward(self, spec: ParameterSpec, theta):
        if spec.transform == "log":
            return jnp.exp(theta)
        if spec.transform == "bounded":
            lo, hi = _bounds(spec)
            return lo + (hi - lo) * jax.nn.sigmoid(theta)
        return theta

    def _inverse(self, spec: ParameterSpec, value: np.ndarray) -> np.ndarray:
        if spec.transform == "log":
            return np.log(value)
        if spec.transform == "bounded":
            lo, hi = _bounds(spec)
            u = (value - lo) / (hi - lo)
            return np.log(u) - np.log1p(-u)
        return np.asarray(value, dtype=np.float64)

    def initial_theta(self) -> np.ndarray:
        parts = [self._inverse(s, s.initial[s.free]) for s in self.specs]
        return np.concatenate(parts) if parts else np.zeros(0)

    def values(self, theta) -> dict:
        """Coefficient values (flat arrays, fixed entries at their initial values)."""
        out, start = {}, 0
        for spec, size in zip(self.specs, self.sizes, strict=True):
            free_values = self._forward(spec, theta[start : start + size])
            full = jnp.asarray(spec.initial)
            out[spec.key] = full.at[np.flatnonzero(spec.free)].set(free_values)
            start += size
        return out

    def free_values(self, values: dict) -> Array:
        """The flat vector of free entries of a values dict (inverse of :meth:`place_free`)."""
        return jnp.concatenate([values[s.key][np.flatnonzero(s.free)] for s in self.specs])

    def place_free(self, free, base_values: dict) -> dict:
        out, start = dict(base_values), 0
        for spec, size in zip(self.specs, self.sizes, strict=True):
            out[spec.key] = (
                jnp.asarray(base_values[spec.key])
                .at[np.flatnonzero(spec.free)]
                .set(free[start : start + size])
            )
            start += size
        return out

    def coefficient(
        self, spec: ParameterSpec, values, source: str = "vivjax calibrate"
    ) -> AbstractCoefficient:
        if spec.reynolds is None:
            return ConstantCoefficient(values.reshape(()))
        names = ("reynolds", *(name for name, _ in spec.axes))
        grids = (spec.reynolds, *(g for _, g in spec.axes))
        return CoefficientTable(names, grids, jnp.reshape(values, spec.shape), source, spec.key)

    @property
    def coefficient_specs(self) -> tuple[ParameterSpec, ...]:
        """The specs of hydrodynamic coefficients (not lift-model constants or tables)."""
        return tuple(s for s in self.specs if s.key in COEFFICIENT_KEYS)

    @property
    def table_specs(self) -> tuple[ParameterSpec, ...]:
        """The specs saved as tables: the hydrodynamic coefficients and the lift-model
        tables (:data:`LIFT_TABLE_KEYS`)."""
        scalars = (*LIFT_CONSTANT_KEYS, *EXCITATION_CURVE_KEYS)
        return tuple(s for s in self.specs if s.key not in scalars)

    @property
    def curve_specs(self) -> tuple[ParameterSpec, ...]:
        """The specs of the excitation curve's parameters (:data:`EXCITATION_CURVE_KEYS`)."""
        return tuple(s for s in self.specs if s.key in EXCITATION_CURVE_KEYS)

    def excitation_curve(self, values: dict):
        """The excitation curve family at ``values``, an
        :class:`~vivjax._physics.builtin_tables.ExcitationCurve` (the curve parameters that
        are not calibrated at their defaults); None without curve parameters."""
        specs = self.curve_specs
        if not specs:
            return None
        params = {EXCITATION_CURVE_KEYS[s.key]: jnp.reshape(values[s.key], ()) for s in specs}
        return excitation_curve_module(**params)

    def hydrodynamics(self, base: Hydrodynamics, values: dict) -> Hydrodynamics:
        """``base`` with each calibrated coefficient replaced by ``values``."""
        specs = self.coefficient_specs
        if not specs:
            return base
        coefficients = tuple(self.coefficient(s, values[s.key]) for s in specs)
        return eqx.tree_at(lambda h: tuple(getattr(h, s.key) for s in specs), base, coefficients)

    def lift_fields(self, values: dict) -> dict:
        """Lift-model field name -> its calibrated value: a scalar for each lift constant
        (:data:`LIFT_CONSTANT_KEYS`), a :class:`CoefficientTable` for each lift table
        (:data:`LIFT_TABLE_KEYS`) and, with curve parameters (:data:`EXCITATION_CURVE_KEYS`),
        ``excitation`` the curve (:meth:`excitation_curve`)."""
        out: dict[str, Array | AbstractCoefficient] = {}
        for s in self.specs:
            if s.key in LIFT_CONSTANT_KEYS:
                out[LIFT_CONSTANT_KEYS[s.key]] = jnp.reshape(values[s.key], ())
            elif s.key in LIFT_TABLE_KEYS:
                out[LIFT_TABLE_KEYS[s.key]] = self.coefficient(s, values[s.key])
        curve = self.excitation_curve(values)
        if curve is not None:
            out["excitation"] = curve
        return out

    def smoothness_residuals(self, values: dict) -> Array:
        """The changes of slope of every table along every axis (log10 Re along reynolds,
        the linear coordinate along the others) as one vector; :meth:`smoothness` is its
        sum of squares (empty without tables of 3 or more points along an axis)."""
        parts = [jnp.zeros((0,))]
        for spec in self.specs:
            if spec.reynolds is None:
                continue
            table = jnp.reshape(values[spec.key], spec.shape)
            coords = (np.log10(spec.reynolds), *(g for _, g in spec.axes))
            for axis, x in enumerate(coords):
                if x.size < 3:
                    continue
                step = np.diff(x).reshape([-1 if i == axis else 1 for i in range(table.ndim)])
                slope = jnp.diff(table, axis=axis) / step
                parts.append(jnp.diff(slope, axis=axis).reshape(-1))
        return jnp.concatenate(parts)

    def smoothness(self, values: dict) -> Array:
        """Sum over tables and over every axis of the squared change of slope along that
        axis (log10 Re along reynolds, the linear coordinate along the others)."""
        return jnp.sum(self.smoothness_residuals(values) ** 2)
