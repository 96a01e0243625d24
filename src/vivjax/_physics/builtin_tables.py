"""Built-in coefficient tables, each with its published source.

- ``drag_normal`` / ``"dnv_smooth"``: DNV-RP-C205 mean drag of a smooth long cylinder
  against Re, as digitised in the MSS toolbox (``HYDRO/cylinderDrag.m``).
- ``drag_normal`` / ``"dnv_rough"``: post-critical drag against roughness k/D.
- ``lift`` / ``"default"``: the CICIND chimney design curve of RMS lift.
- ``fluctuating_drag`` / ``"default"``: RMS fluctuating drag CD'(Re), a tenth of the
  CICIND lift curve (a vivjax modelling choice).
- ``strouhal`` / ``"default"``: 0.2 subcritical, 0.27 transcritical (Roshko 1961).
- excitation Ce(A/D, f D / U) of the ``response`` lift model, ``"synthetic"``
  (:func:`excitation_table`): a SYNTHETIC curve family, not data; the family itself,
  :func:`excitation_curve`, with six parameters (:data:`EXCITATION_CURVE_DEFAULTS`, the
  values of ``"synthetic"``), sampled on the built-in grid by
  :func:`excitation_curve_table` (what calibration fits with the ``excitation_*`` keys).

Sources and values: ``docs/references.md``. Imports only :mod:`equinox`, :mod:`jax.numpy` and
:mod:`vivjax._physics.coefficients`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import jax.numpy as jnp

from vivjax._physics.coefficients import (
    COEFFICIENT_KEYS,
    CONFIG_SECTION,
    AbstractCoefficient,
    CoefficientTable,
)

# --------------------------------------------------------------------------------------
# Built-in tables
# --------------------------------------------------------------------------------------

# DNV-RP-C205 (2025 edition) smooth-cylinder mean drag, digitised in the MSS toolbox
# (HYDRO/cylinderDrag.m), as listed in docs/references.md#dnv-smooth-drag.
_DNV_SMOOTH_RE = (
    1.021e4, 2.443e4, 6.088e4, 1.181e5, 1.493e5, 2.147e5, 2.309e5,
    2.716e5, 2.971e5, 3.253e5, 3.619e5, 4.098e5, 4.753e5, 5.247e5, 5.789e5, 6.383e5,
    7.440e5, 8.532e5, 1.069e6, 1.393e6, 1.832e6, 2.258e6, 2.899e6, 3.663e6, 4.937e6,
)  # fmt: skip
_DNV_SMOOTH_CD = (
    1.208, 1.208, 1.211, 1.211, 1.211, 1.212, 1.201,
    1.169, 1.112, 1.009, 0.894, 0.709, 0.532, 0.408, 0.327, 0.284,
    0.297, 0.323, 0.389, 0.470, 0.539, 0.584, 0.629, 0.648, 0.678,
)  # fmt: skip
_DNV_SMOOTH_SOURCE = (
    "DNV-RP-C205 (2025 edition), mean drag of a smooth long circular cylinder in steady "
    "flow against Re, as digitised in the MSS toolbox (HYDRO/cylinderDrag.m); "
    "vivjax built-in 'dnv_smooth'"
)


def _dnv_smooth() -> CoefficientTable:
    return CoefficientTable(
        ("reynolds",), (_DNV_SMOOTH_RE,), _DNV_SMOOTH_CD, _DNV_SMOOTH_SOURCE, "drag_normal"
    )


# Post-critical drag with roughness, DNV-RP-C205 (recalled, not read: UNVERIFIED).
_DNV_ROUGH_RE = 1.0e6  # the single Re point: the formula is for post-critical flow
_DNV_ROUGH_SOURCE = (
    "UNVERIFIED: post-critical mean drag against relative roughness k/D, DNV-RP-C205 "
    "formula as recalled (0.65 for k/D < 1e-4, (29 + 4 log10(k/D)) / 20 up to 1e-2, 1.05 "
    "above), not checked against the standard; sampled at k/D = 0 and 1e-4 * 10**(0.2 i), "
    "i = 0..10, linear in k/D between. Re-independent (one Re point): valid in post-critical "
    "flow only, below the critical range use 'dnv_smooth'; vivjax built-in 'dnv_rough'"
)


def _dnv_rough_cd(k_over_d: float) -> float:
    if k_over_d < 1e-4:
        return 0.65
    if k_over_d > 1e-2:
        return 1.05
    return (29.0 + 4.0 * math.log10(k_over_d)) / 20.0


def _dnv_rough() -> CoefficientTable:
    # Points spaced by 10**0.2 keep linear interpolation within 0.0025 of the log formula.
    roughness = (0.0,) + tuple(1e-4 * 10.0 ** (0.2 * i) for i in range(11))
    values = [[_dnv_rough_cd(k) for k in roughness]]
    return CoefficientTable(
        ("reynolds", "roughness"),
        ((_DNV_ROUGH_RE,), roughness),
        values,
        _DNV_ROUGH_SOURCE,
        "drag_normal",
    )


# CICIND chimney design curve of RMS lift: 0.7 up to Re = 2e5, 0.2 from 5e5, log-linear
# between (docs/references.md#cicind-lift). Two extra points on the log-linear line at 10% and
# 90% of the way make PCHIP follow the line exactly between them; in the outer tenths it
# rounds the corners (within 0.008 of the line) so that the curve stays C1.
_CICIND_RE = (2e5, 2e5 * 2.5**0.1, 2e5 * 2.5**0.9, 5e5)
_CICIND_CL = (0.7, 0.65, 0.25, 0.2)
_CICIND_SOURCE = (
    "CICIND model code for steel chimneys, design RMS lift of a circular cylinder: 0.7 up "
    "to Re = 2e5, 0.2 from 5e5, log-linear in Re between (two extra points on that line, "
    "corners rounded by the C1 interpolation); vivjax built-in 'default'"
)


def _cicind_lift() -> CoefficientTable:
    return CoefficientTable(("reynolds",), (_CICIND_RE,), _CICIND_CL, _CICIND_SOURCE, "lift")


# RMS fluctuating drag: the CICIND lift curve scaled by 0.1, so 0.07 subcritically and 0.02
# post-critically, falling with the lift across the drag crisis. The ratio CD' / CL = 0.1
# is a vivjax modelling choice of the order of fixed-cylinder measurements, UNVERIFIED
# (docs/references.md#fluctuating-drag).
_FLUCTUATING_DRAG_RATIO = 0.1
_FLUCTUATING_DRAG_SOURCE = (
    "RMS fluctuating drag CD'(Re) = 0.1 times the CICIND design curve of RMS lift (0.07 "
    "up to Re = 2e5, 0.02 from 5e5, log-linear in Re between); the ratio 0.1 is a vivjax "
    "modelling choice, UNVERIFIED; vivjax built-in 'default'"
)


def _fluctuating_drag_default() -> CoefficientTable:
    values = tuple(_FLUCTUATING_DRAG_RATIO * c for c in _CICIND_CL)
    return CoefficientTable(
        ("reynolds",), (_CICIND_RE,), values, _FLUCTUATING_DRAG_SOURCE, "fluctuating_drag"
    )


# Strouhal number: 0.2 subcritical (1e3 to 2e5), 0.27 transcritical from Re = 3.5e6 with
# regular shedding (Roshko 1961). Between, shedding from a smooth cylinder is weak or
# absent; the monotone C1 transition is a modelling choice (unverified as a curve).
_STROUHAL_RE = (1e3, 2e5, 3.5e6)
_STROUHAL_ST = (0.2, 0.2, 0.27)
_STROUHAL_SOURCE = (
    "St = 0.2 subcritical (Re 1e3 to 2e5, textbook value) and 0.27 transcritical from "
    "Re = 3.5e6 (Roshko, J. Fluid Mech. 10, 1961); the monotone C1 transition between "
    "2e5 and 3.5e6, where a smooth cylinder sheds weakly, is a vivjax modelling choice, "
    "UNVERIFIED as a curve; vivjax built-in 'default'"
)


def _strouhal_default() -> CoefficientTable:
    return CoefficientTable(
        ("reynolds",), (_STROUHAL_RE,), _STROUHAL_ST, _STROUHAL_SOURCE, "strouhal"
    )


_BUILTIN_TABLES: dict[str, dict[str, Callable[[], CoefficientTable]]] = {
    "drag_normal": {"dnv_smooth": _dnv_smooth, "dnv_rough": _dnv_rough},
    "drag_tangential": {},
    "added_mass_normal": {},
    "lift": {"default": _cicind_lift},
    "fluctuating_drag": {"default": _fluctuating_drag_default},
    "strouhal": {"default": _strouhal_default},
}


# Excitation coefficient Ce(A/D, f_hat) of the response lift model: SYNTHETIC, a smooth
# curve family with the published shape of forced-vibration maps (largest near A/D 0.4,
# zero at A/D 0.9 at f_hat = 0.17, negative beyond and outside the band), not data.
_EXCITATION_AMPLITUDE = tuple(0.1 * k for k in range(15))  # A/D 0 to 1.4
_EXCITATION_FREQUENCY = tuple(0.08 + 0.02 * k for k in range(12))  # f D / U 0.08 to 0.30
_EXCITATION_SOURCE = (
    "SYNTHETIC (vivjax built-in 'synthetic'): Ce = b(f) 3.2 (A/D + 0.1)(0.9 - A/D) "
    "- (1 - b(f)) 0.5 A/D with b(f) = exp(-((f - 0.17) / 0.05)^2), f = f D / U; a curve "
    "family with the shape of published forced-vibration maps, not measured data"
)


def _synthetic_excitation() -> CoefficientTable:
    def ce(a: float, f: float) -> float:
        band = math.exp(-(((f - 0.17) / 0.05) ** 2))
        return band * 3.2 * (a + 0.1) * (0.9 - a) - (1.0 - band) * 0.5 * a

    values = [[[ce(a, f) for f in _EXCITATION_FREQUENCY] for a in _EXCITATION_AMPLITUDE]]
    return CoefficientTable(
        ("reynolds", "amplitude_ratio", "frequency_ratio"),
        ((1.0e4,), _EXCITATION_AMPLITUDE, _EXCITATION_FREQUENCY),
        values,
        _EXCITATION_SOURCE,
        "excitation",
    )


#: Parameters of the excitation curve family (:func:`excitation_curve`) and their values
#: in the built-in ``"synthetic"`` table: 3.2 (a + 0.1)(0.9 - a) = 0.8 (1 - ((a - 0.4) / 0.5)^2).
EXCITATION_CURVE_DEFAULTS: dict[str, float] = {
    "ce_max": 0.8,
    "amplitude_peak": 0.4,
    "amplitude_zero": 0.9,
    "frequency_centre": 0.17,
    "frequency_width": 0.05,
    "damping": 0.5,
}


def excitation_curve(
    amplitude_ratio,
    frequency_ratio,
    *,
    ce_max,
    amplitude_peak,
    amplitude_zero,
    frequency_centre,
    frequency_width,
    damping,
):
    """The excitation curve family (docs/calibration.md, "Excitation curve family"):

        Ce(a, f) = b(f) ce_max (1 - ((a - a_p) / (a_0 - a_p))^2) - (1 - b(f)) c_d a,
        b(f) = exp(-((f - f_c) / f_w)^2)

    a = A/D, f = f D / U; inside the band (b = 1) a parabola in A/D, largest (ce_max) at
    a_p = ``amplitude_peak`` and zero at a_0 = ``amplitude_zero``, positive at A/D = 0
    when a_0 > 2 a_p; outside it a damping -c_d A/D. Pure jnp, differentiable in every
    parameter; :data:`EXCITATION_CURVE_DEFAULTS` gives the built-in ``"synthetic"``."""
    a = jnp.asarray(amplitude_ratio)
    band = jnp.exp(-(((frequency_ratio - frequency_centre) / frequency_width) ** 2))
    shape = 1.0 - ((a - amplitude_peak) / (amplitude_zero - amplitude_peak)) ** 2
    return band * ce_max * shape - (1.0 - band) * damping * a


class ExcitationCurve(AbstractCoefficient):
    """:func:`excitation_curve` as a coefficient of the response lift model, evaluated in
    closed form (no table interpolation, so its derivatives with respect to the parameters
    are those of the formula) with A/D and f D / U clamped to the grid of the built-in
    ``"synthetic"`` table (A/D 0 to 1.4, f D / U 0.08 to 0.30), as that table is clamped
    beyond its ends. Called as a table: ``curve(reynolds, amplitude_ratio=...,
    frequency_ratio=...)`` (Re-independent). :meth:`table` samples it on that grid."""

    ce_max: jnp.ndarray
    amplitude_peak: jnp.ndarray
    amplitude_zero: jnp.ndarray
    frequency_centre: jnp.ndarray
    frequency_width: jnp.ndarray
    damping: jnp.ndarray

    @property
    def parameters(self) -> dict:
        return {name: getattr(self, name) for name in EXCITATION_CURVE_DEFAULTS}

    def __call__(
        self,
        reynolds,
        *,
        roughness=None,
        turbulence_intensity=None,
        amplitude_ratio=None,
        frequency_ratio=None,
        inclination_deg=None,
    ):
        """Ce at (A/D, f D / U); the other axes are ignored. **Raises:** `ValueError` when
        ``amplitude_ratio`` or ``frequency_ratio`` is not given."""
        if amplitude_ratio is None or frequency_ratio is None:
            raise ValueError(
                "excitation curve: needs amplitude_ratio and frequency_ratio (A/D, f D / U)"
            )
        a = jnp.clip(amplitude_ratio, _EXCITATION_AMPLITUDE[0], _EXCITATION_AMPLITUDE[-1])
        f = jnp.clip(frequency_ratio, _EXCITATION_FREQUENCY[0], _EXCITATION_FREQUENCY[-1])
        return excitation_curve(a, f, **self.parameters)

    def table(self, source: str | None = None) -> CoefficientTable:
        """The curve sampled on the grid of the built-in ``"synthetic"`` table."""
        return excitation_curve_table(source, **self.parameters)


def _curve_parameters(parameters: dict) -> dict:
    """``parameters`` of :func:`excitation_curve` with :data:`EXCITATION_CURVE_DEFAULTS`
    for the missing ones. **Raises:** `ValueError` naming an unknown parameter."""
    unknown = sorted(set(parameters) - set(EXCITATION_CURVE_DEFAULTS))
    if unknown:
        raise ValueError(
            f"excitation curve: unknown parameter(s) {unknown}; allowed: "
            + ", ".join(EXCITATION_CURVE_DEFAULTS)
        )
    return {**EXCITATION_CURVE_DEFAULTS, **parameters}


def excitation_curve_module(**parameters) -> ExcitationCurve:
    """An :class:`ExcitationCurve`; missing parameters take
    :data:`EXCITATION_CURVE_DEFAULTS`."""
    p = _curve_parameters(parameters)
    return ExcitationCurve(
        **{k: jnp.asarray(v, dtype=jnp.result_type(float)) for k, v in p.items()}
    )


def excitation_curve_table(source: str | None = None, **parameters) -> CoefficientTable:
    """:func:`excitation_curve` sampled on the grid of the built-in ``"synthetic"`` table
    (A/D 0 to 1.4 in steps of 0.1, f D / U 0.08 to 0.30 in steps of 0.02; one Reynolds
    point), interpolated as any table. Missing parameters take
    :data:`EXCITATION_CURVE_DEFAULTS`; values may be traced (a fit's parameters)."""
    p = _curve_parameters(parameters)
    a = jnp.asarray(_EXCITATION_AMPLITUDE, dtype=jnp.result_type(float))[:, None]
    f = jnp.asarray(_EXCITATION_FREQUENCY, dtype=a.dtype)[None, :]
    values = excitation_curve(a, f, **p)[None]
    if source is None:
        source = "excitation curve family (vivjax._physics.builtin_tables.excitation_curve)"
    return CoefficientTable(
        ("reynolds", "amplitude_ratio", "frequency_ratio"),
        ((1.0e4,), _EXCITATION_AMPLITUDE, _EXCITATION_FREQUENCY),
        values,
        source,
        "excitation",
    )


_EXCITATION_TABLES: dict[str, Callable[[], CoefficientTable]] = {"synthetic": _synthetic_excitation}


def excitation_table(name: str) -> CoefficientTable:
    """A built-in excitation coefficient table Ce(A/D, f D / U) of the `response` lift
    model (axes reynolds (one point), amplitude_ratio, frequency_ratio). Only
    ``"synthetic"`` exists: a labelled synthetic curve family (see its ``source``).

    **Raises:** `ValueError` for an unknown name.
    """
    if name not in _EXCITATION_TABLES:
        raise ValueError(
            f"unknown built-in excitation table {name!r}; built-in: "
            + ", ".join(repr(n) for n in _EXCITATION_TABLES)
        )
    return _EXCITATION_TABLES[name]()


def _check_key(key: str) -> str:
    if not isinstance(key, str):
        raise ValueError(f"coefficient key must be a string, got {key!r}")
    bare = key.removeprefix(CONFIG_SECTION + ".")
    if bare not in COEFFICIENT_KEYS:
        raise ValueError(
            f"unknown coefficient key {key!r}; allowed keys: {', '.join(COEFFICIENT_KEYS)}"
        )
    return bare


def builtin_table_names(coefficient_key: str) -> tuple[str, ...]:
    """Names of the built-in tables for a coefficient key (possibly empty)."""
    return tuple(_BUILTIN_TABLES[_check_key(coefficient_key)])


def builtin_table(coefficient_key: str, name: str) -> CoefficientTable:
    """A built-in table by coefficient key and name, e.g. `("drag_normal", "dnv_smooth")`.

    **Raises:** `ValueError` for an unknown key or name; the message lists the known names.
    """
    key = _check_key(coefficient_key)
    known = _BUILTIN_TABLES[key]
    if name not in known:
        listed = ", ".join(repr(n) for n in known) if known else "none"
        raise ValueError(
            f"{CONFIG_SECTION}.{key}: unknown built-in table {name!r}; "
            f"built-in tables for {key}: {listed}"
        )
    return known[name]()
