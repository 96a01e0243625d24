"""Hydrodynamic coefficient tables: differentiable functions of the Reynolds number.

The fluid loads on a riser segment use five coefficients of a circular cylinder: the mean
drag CD (normal and tangential), the added mass CM, the RMS lift CL, the RMS fluctuating
drag CD' and the Strouhal number St. Each one is an :class:`AbstractCoefficient`: a
function of the per-segment Reynolds number ``Re = |u_n| D / nu``, optionally also of the
roughness k/D, the turbulence intensity, the amplitude ratio A/D, the frequency ratio and
the inclination (degrees). The frequency ratio is the non-dimensional vibration frequency
f_hat = f D / U (the response lift model supplies it with A/D). Two concrete kinds exist:

- :class:`ConstantCoefficient`: one number (a JAX scalar, calibratable).
- :class:`ZonedCoefficient`: one coefficient per zone of the riser (config
  ``riser.zones``), each segment evaluating its zone's.
- :class:`CoefficientTable`: values on a tensor grid of axes; ``values`` is the
  calibratable array, the grids are fixed. Between grid points the table is interpolated
  with a monotone piecewise-cubic Hermite interpolant (PCHIP, Fritsch and Carlson, SIAM J.
  Numer. Anal. 17, 1980) with zero end slopes (``interpax`` slopes of method
  ``"monotonic-0"``) along every axis, one axis after the other: first in log10(Re), then
  in each further axis in its linear coordinate. Queries beyond a grid end are clamped
  (constant extrapolation). The result is exact at grid points, C1 in every axis (the
  zero end slopes match the constant extrapolation; see ``docs/tables.md`` for the ties
  and turns of the data where the slopes have kinks as functions of the values), adds no
  extrema along an axis (no overshoot through the drag crisis) and is differentiable in
  both the values and the query point without NaN gradients; see ``docs/tables.md`` for
  why this scheme was chosen.

The reynolds grid is stored as plain Re (what the files hold); log10 is taken on the fly.

Built-in tables (``builtin_table(key, name)``), each citing its source in ``source``:

- ``drag_normal`` / ``"dnv_smooth"``: DNV-RP-C205 (2025 edition) mean drag of a smooth
  long cylinder against Re, as digitised in the MSS toolbox (``HYDRO/cylinderDrag.m``).
- ``drag_normal`` / ``"dnv_rough"``: post-critical drag against roughness k/D from the
  DNV-RP-C205 formula 0.65 (k/D < 1e-4), (29 + 4 log10(k/D)) / 20, 1.05 (k/D > 1e-2).
  UNVERIFIED (recalled, not read in the standard) and Re-independent (one Re grid point).
- ``lift`` / ``"default"``: the CICIND chimney design curve of RMS lift, 0.7 up to
  Re = 2e5, 0.2 from 5e5, log-linear between.
- ``fluctuating_drag`` / ``"default"``: RMS fluctuating drag, 0.1 times the CICIND lift
  curve (0.07 up to Re = 2e5, 0.02 from 5e5); the ratio is a vivjax modelling choice.
- ``strouhal`` / ``"default"``: 0.2 subcritical, 0.27 transcritical from Re = 3.5e6
  (Roshko, J. Fluid Mech. 10, 1961); the smooth transition between is a vivjax modelling
  choice, not a measurement.

:func:`aspect_ratio_factor` gives the drag reduction factor for a finite cylinder of
length-to-diameter ratio L/D (DNV-RP-C205, as digitised in the MSS toolbox,
``HYDRO/cylinderDrag.m``; ``docs/references.md#finite-length-drag-factor``), an option to
scale the drag of short cylinders.

File formats (HDF5 and long-format CSV) are described in ``docs/tables.md``.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any, final

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from vivjax._physics.interpolation import _evaluate, _interp_log_pchip

__all__ = [
    "AXIS_NAMES",
    "COEFFICIENT_KEYS",
    "AbstractCoefficient",
    "CoefficientTable",
    "ConstantCoefficient",
    "ZonedCoefficient",
    "aspect_ratio_factor",
]

#: Coefficient keys, used as config keys (``hydrodynamics.<key>``) and HDF5 group names.
COEFFICIENT_KEYS: tuple[str, ...] = (
    "drag_normal",
    "drag_tangential",
    "added_mass_normal",
    "lift",
    "fluctuating_drag",
    "strouhal",
)

#: Axis names a table may have; ``reynolds`` is always the first axis of a table.
AXIS_NAMES: tuple[str, ...] = (
    "reynolds",
    "roughness",
    "turbulence_intensity",
    "amplitude_ratio",
    "frequency_ratio",
    "inclination_deg",
)

AXIS_UNITS = {name: "1" for name in AXIS_NAMES} | {"inclination_deg": "deg"}
AXIS_LONG_NAMES = {
    "reynolds": "Reynolds number based on the normal relative velocity and outer diameter",
    "roughness": "relative surface roughness k/D",
    "turbulence_intensity": "turbulence intensity of the incoming flow",
    "amplitude_ratio": "vibration amplitude over diameter A/D",
    "frequency_ratio": "non-dimensional vibration frequency f D / U",
    "inclination_deg": (
        "inclination of the cylinder axis from normal to the flow (0 in normal flow)"
    ),
}
COEFFICIENT_LONG_NAMES = {
    "drag_normal": "mean drag coefficient, normal flow",
    "drag_tangential": "drag coefficient, tangential flow",
    "added_mass_normal": "added mass coefficient, normal",
    "lift": "RMS lift coefficient",
    "fluctuating_drag": "RMS fluctuating drag coefficient",
    "strouhal": "Strouhal number",
}
CONFIG_SECTION = "hydrodynamics"


def _float_dtype() -> np.dtype:
    # float64 when jax_enable_x64 is on, float32 otherwise; never changes the config.
    return jax.dtypes.canonicalize_dtype(np.float64)


def _concrete(x: ArrayLike) -> np.ndarray | None:
    """A NumPy copy of ``x``, or None when ``x`` is a tracer (checks then skip)."""
    try:
        return np.asarray(x)
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        return None


# --------------------------------------------------------------------------------------
# Coefficients
# --------------------------------------------------------------------------------------


class AbstractCoefficient(eqx.Module):
    """A hydrodynamic coefficient as a function of the per-segment Reynolds number."""

    @abc.abstractmethod
    def __call__(
        self,
        reynolds: Float[ArrayLike, "*shape"],
        *,
        roughness: Float[ArrayLike, "*#shape"] | None = None,
        turbulence_intensity: Float[ArrayLike, "*#shape"] | None = None,
        amplitude_ratio: Float[ArrayLike, "*#shape"] | None = None,
        frequency_ratio: Float[ArrayLike, "*#shape"] | None = None,
        inclination_deg: Float[ArrayLike, "*#shape"] | None = None,
    ) -> Float[Array, "*shape"]:
        """Evaluate the coefficient (dimensionless).

        **Arguments:**

        - `reynolds`: Reynolds numbers, any shape (typically `[segments]`).
        - `roughness`, `turbulence_intensity`, `amplitude_ratio`, `frequency_ratio`,
          `inclination_deg` (degrees): the extra axes, broadcastable to the shape of
          `reynolds`. A coefficient needs those of its own axes and ignores the others,
          so callers may pass everything they know to every coefficient.

        **Returns:** the coefficient, shape of `reynolds`.
        """


@final
class ConstantCoefficient(AbstractCoefficient):
    """A coefficient independent of the flow; `value` is a calibratable JAX scalar."""

    value: Float[Array, ""]

    def __init__(self, value: Float[ArrayLike, ""]) -> None:
        """**Arguments:** `value`, a finite scalar (dimensionless).

        **Raises:** `ValueError` if `value` is not a scalar or not finite.
        """
        value = jnp.asarray(value, dtype=_float_dtype())
        if value.ndim != 0:
            raise ValueError(
                f"ConstantCoefficient: value must be a scalar, got shape {value.shape}"
            )
        concrete = _concrete(value)
        if concrete is not None and not np.isfinite(concrete):
            raise ValueError(f"ConstantCoefficient: value must be finite, got {concrete}")
        self.value = value

    def __call__(
        self,
        reynolds: Float[ArrayLike, "*shape"],
        *,
        roughness: Float[ArrayLike, "*#shape"] | None = None,
        turbulence_intensity: Float[ArrayLike, "*#shape"] | None = None,
        amplitude_ratio: Float[ArrayLike, "*#shape"] | None = None,
        frequency_ratio: Float[ArrayLike, "*#shape"] | None = None,
        inclination_deg: Float[ArrayLike, "*#shape"] | None = None,
    ) -> Float[Array, "*shape"]:
        """`value` broadcast to the shape of `reynolds`; the extra axes are ignored."""
        return jnp.broadcast_to(self.value, jnp.shape(reynolds))


@final
class CoefficientTable(AbstractCoefficient):
    """A coefficient tabulated on a tensor grid, interpolated smoothly between points.

    **Fields:**

    - `axes`: axis names (static), `"reynolds"` first, then any of the other names in
      `AXIS_NAMES`, each at most once.
    - `grids`: one strictly increasing 1-D grid per axis. The reynolds grid holds plain Re
      (positive); log10 is taken on the fly. Inclination is in degrees.
    - `values`: shape `tuple(len(g) for g in grids)`, the calibratable parameters.
    - `source`: where the numbers come from (static).
    - `name`: the coefficient this table gives, e.g. `"drag_normal"`, used in messages.

    Interpolation: PCHIP with zero end slopes along every axis, one after the other,
    in log10(Re) and in the linear coordinate of each further axis; constant beyond every
    grid end. A one-point axis is constant along it.
    """

    axes: tuple[str, ...] = eqx.field(static=True)
    grids: tuple[Float[Array, " points"], ...]
    values: Float[Array, ...]
    source: str = eqx.field(static=True)
    name: str = eqx.field(static=True)

    def __init__(
        self,
        axes: Sequence[str],
        grids: Sequence[Float[ArrayLike, " points"] | Sequence[float]],
        values: Float[ArrayLike, ...] | Sequence[Any],
        source: str,
        name: str,
    ) -> None:
        """Validate and store a table (checks of numbers skip traced inputs).

        **Raises:** `ValueError` naming the coefficient, the axis and the problem: unknown
        or repeated axis names, reynolds not first, a grid not 1-D, empty, not finite or
        not strictly increasing, a non-positive Re, `values` of the wrong shape or not
        finite.
        """
        if not isinstance(name, str) or not name:
            raise ValueError(f"CoefficientTable: name must be a non-empty string, got {name!r}")
        where = f"coefficient table {name!r}"
        if not isinstance(source, str):
            raise ValueError(f"{where}: source must be a string, got {type(source).__name__}")
        if isinstance(axes, str):
            raise ValueError(f"{where}: axes must be a sequence of names, got the string {axes!r}")
        axes = tuple(axes)
        for axis in axes:
            if axis not in AXIS_NAMES:
                raise ValueError(f"{where}: unknown axis {axis!r}; allowed axes: {AXIS_NAMES}")
        if not axes or axes[0] != "reynolds":
            raise ValueError(f"{where}: the first axis must be 'reynolds', got axes {axes}")
        if len(set(axes)) != len(axes):
            raise ValueError(f"{where}: repeated axis names in {axes}")
        grids = tuple(grids)
        if len(grids) != len(axes):
            raise ValueError(f"{where}: {len(axes)} axes {axes} but {len(grids)} grids")
        dtype = _float_dtype()
        checked = []
        for axis, grid in zip(axes, grids, strict=True):
            grid = jnp.asarray(grid, dtype=dtype)
            if grid.ndim != 1 or grid.shape[0] == 0:
                raise ValueError(
                    f"{where}: axis {axis!r}: grid must be 1-D with at least one point, "
                    f"got shape {grid.shape}"
                )
            _check_grid(where, axis, _concrete(grid))
            checked.append(grid)
        values = jnp.asarray(values, dtype=dtype)
        expected = tuple(g.shape[0] for g in checked)
        if values.shape != expected:
            raise ValueError(
                f"{where}: values have shape {values.shape}, but the grids of axes {axes} "
                f"give {expected}"
            )
        concrete = _concrete(values)
        if concrete is not None and not np.all(np.isfinite(concrete)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(concrete))[0])
            raise ValueError(f"{where}: values must be finite, values[{bad}] = {concrete[bad]}")
        self.axes = axes
        self.grids = tuple(checked)
        self.values = values
        self.source = source
        self.name = name

    def __call__(
        self,
        reynolds: Float[ArrayLike, "*shape"],
        *,
        roughness: Float[ArrayLike, "*#shape"] | None = None,
        turbulence_intensity: Float[ArrayLike, "*#shape"] | None = None,
        amplitude_ratio: Float[ArrayLike, "*#shape"] | None = None,
        frequency_ratio: Float[ArrayLike, "*#shape"] | None = None,
        inclination_deg: Float[ArrayLike, "*#shape"] | None = None,
    ) -> Float[Array, "*shape"]:
        """Interpolate the table; see :meth:`AbstractCoefficient.__call__`.

        Queries are cast to the dtype of `values`. **Raises:** `ValueError` (at trace
        time) if one of the table's extra axes is not given or does not broadcast.
        """
        given = {
            "roughness": roughness,
            "turbulence_intensity": turbulence_intensity,
            "amplitude_ratio": amplitude_ratio,
            "frequency_ratio": frequency_ratio,
            "inclination_deg": inclination_deg,
        }
        dtype = self.values.dtype
        re = jnp.asarray(reynolds).astype(dtype)
        shape = re.shape
        queries = []
        for axis in self.axes[1:]:
            if given[axis] is None:
                raise ValueError(
                    f"coefficient table {self.name!r} has axis {axis!r}: pass {axis}=... "
                    f"(broadcastable to the reynolds shape {shape})"
                )
            q = jnp.asarray(given[axis]).astype(dtype)
            try:
                q = jnp.broadcast_to(q, shape)
            except ValueError as err:
                raise ValueError(
                    f"coefficient table {self.name!r}: {axis} of shape {q.shape} does not "
                    f"broadcast to the reynolds shape {shape}"
                ) from err
            queries.append(q.reshape(-1))
        return _evaluate(self.grids, self.values, re.reshape(-1), tuple(queries)).reshape(shape)


@final
class ZonedCoefficient(AbstractCoefficient):
    """A coefficient that differs between zones of the riser: segment j evaluates
    ``parts[segment_part[j]]`` (config ``riser.zones``, docs/config.md).

    **Fields:**

    - `parts`: the coefficients (constants or tables), part 0 the riser's own.
    - `segment_part`: the part of each segment (static: a tuple of ints, one per segment).

    Called with per-segment queries whose last axis is the segment axis; every part is
    evaluated on all segments and each segment takes its own part's value (a selection,
    so derivatives reach each part's leaves from its own segments only).
    """

    parts: tuple[AbstractCoefficient, ...]
    segment_part: tuple[int, ...] = eqx.field(static=True)

    def __init__(self, parts: Sequence[AbstractCoefficient], segment_part: Sequence[int]) -> None:
        """**Raises:** `ValueError` when `segment_part` names a part that does not exist."""
        parts = tuple(parts)
        segment_part = tuple(int(k) for k in segment_part)
        bad = [k for k in segment_part if not 0 <= k < len(parts)]
        if not parts or bad:
            raise ValueError(
                f"ZonedCoefficient: segment_part entries must be in 0..{len(parts) - 1}, "
                f"got {sorted(set(bad))}"
            )
        self.parts = parts
        self.segment_part = segment_part

    @property
    def axes(self) -> tuple[str, ...]:
        """The axes of all parts (reynolds first), each once."""
        names = [a for p in self.parts for a in getattr(p, "axes", ("reynolds",))]
        return tuple(a for a in AXIS_NAMES if a in names)

    def __call__(
        self,
        reynolds: Float[ArrayLike, "*shape"],
        *,
        roughness: Float[ArrayLike, "*#shape"] | None = None,
        turbulence_intensity: Float[ArrayLike, "*#shape"] | None = None,
        amplitude_ratio: Float[ArrayLike, "*#shape"] | None = None,
        frequency_ratio: Float[ArrayLike, "*#shape"] | None = None,
        inclination_deg: Float[ArrayLike, "*#shape"] | None = None,
    ) -> Float[Array, "*shape"]:
        """Each segment's part evaluated on the queries (last axis: the segments).

        **Raises:** `ValueError` (at trace time) when the last axis of `reynolds` is not
        the segment axis."""
        re = jnp.asarray(reynolds)
        n = len(self.segment_part)
        if re.shape[-1:] != (n,):
            raise ValueError(
                f"ZonedCoefficient: reynolds must have the {n} segments on its last axis, "
                f"got shape {re.shape}"
            )
        kw = dict(
            roughness=roughness,
            turbulence_intensity=turbulence_intensity,
            amplitude_ratio=amplitude_ratio,
            frequency_ratio=frequency_ratio,
            inclination_deg=inclination_deg,
        )
        index = np.asarray(self.segment_part)
        out = self.parts[0](re, **kw)
        for k in range(1, len(self.parts)):
            out = jnp.where(index == k, self.parts[k](re, **kw), out)
        return out


def _check_grid(where: str, axis: str, grid: np.ndarray | None) -> None:
    if grid is None:
        return
    if not np.all(np.isfinite(grid)):
        i = int(np.argmax(~np.isfinite(grid)))
        raise ValueError(f"{where}: axis {axis!r}: grid must be finite, grid[{i}] = {grid[i]}")
    steps = np.diff(grid)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise ValueError(
            f"{where}: axis {axis!r}: grid must be strictly increasing, but "
            f"grid[{i + 1}] = {grid[i + 1]:g} <= grid[{i}] = {grid[i]:g}"
        )
    if axis == "reynolds" and grid[0] <= 0:
        raise ValueError(
            f"{where}: axis 'reynolds': Reynolds numbers must be positive, grid[0] = {grid[0]:g}"
        )


# --------------------------------------------------------------------------------------
# Aspect ratio (DNV-RP-C205 via MSS cylinderDrag.m; docs/references.md#finite-length-drag-factor)
# --------------------------------------------------------------------------------------

_FINITE_LENGTH_OVER_DIAMETER = (2.0, 5.0, 10.0, 20.0, 40.0, 50.0, 100.0)
_FINITE_LENGTH_FACTOR = {
    "subcritical": (0.58, 0.62, 0.68, 0.74, 0.82, 0.87, 0.98),
    "supercritical": (0.80, 0.80, 0.82, 0.90, 0.98, 0.99, 1.00),
}


def aspect_ratio_factor(
    length_over_diameter: Float[ArrayLike, "*shape"], regime: str
) -> Float[Array, "*shape"]:
    """Drag reduction factor of a finite cylinder (DNV-RP-C205, as digitised in the MSS
    toolbox ``HYDRO/cylinderDrag.m``; ``docs/references.md#finite-length-drag-factor``).

    Multiply the long-cylinder drag by this factor to model a short cylinder with free
    ends, e.g. a rigid test section; not meant for long risers. Tabulated at L/D = 2, 5,
    10, 20, 40, 50, 100, interpolated like a table (PCHIP in log10(L/D), C1, exact at the
    points), clamped beyond them: below 2 the L/D = 2 value, above 100 the L/D = 100
    value (0.98 subcritical, 1.00 supercritical).

    **Arguments:** `length_over_diameter` (any shape, dimensionless, positive);
    `regime`: `"subcritical"` or `"supercritical"` flow.

    **Returns:** the factor, shape of `length_over_diameter`.

    **Raises:** `ValueError` for an unknown regime or a concrete L/D that is not positive.
    """
    if regime not in _FINITE_LENGTH_FACTOR:
        raise ValueError(
            "aspect_ratio_factor: regime must be one of "
            f"{tuple(_FINITE_LENGTH_FACTOR)}, got {regime!r}"
        )
    dtype = _float_dtype()
    ratio = jnp.asarray(length_over_diameter).astype(dtype)
    concrete = _concrete(ratio)
    if concrete is not None and np.any(~(concrete > 0)):
        raise ValueError(
            f"aspect_ratio_factor: length_over_diameter must be positive, got {concrete}"
        )
    grid = jnp.asarray(_FINITE_LENGTH_OVER_DIAMETER, dtype=dtype)
    values = jnp.asarray(_FINITE_LENGTH_FACTOR[regime], dtype=dtype)
    return _interp_log_pchip(ratio.reshape(-1), grid, values).reshape(ratio.shape)
