"""The hydrodynamics and the lift models of a validated model config: the force
coefficients (numbers, built-in or file tables, per zone), the axes a coefficient table may
have, the excitation tables Ce(A/D, f D / U), the lift model of
``hydrodynamics.lift_model``, the in-line VIV model of ``hydrodynamics.inline`` and the
segments the lift excites.
"""

from __future__ import annotations

from pathlib import Path

import jax.numpy as jnp
import numpy as np

from vivjax._io.config import ConfigError, zone_label
from vivjax._io.config import as_array as _f
from vivjax._io.inputs import read_time_table, resolve_path
from vivjax._io.tables import load_table, resolve_coefficient
from vivjax._model import Hydrodynamics
from vivjax._physics.builtin_tables import (
    ExcitationCurve,
    excitation_curve_module,
    excitation_table,
)
from vivjax._physics.coefficients import CoefficientTable, ZonedCoefficient, aspect_ratio_factor
from vivjax._physics.inline import InlineVIV, inline_excitation_table
from vivjax._physics.lift import (
    AbstractLiftModel,
    ModalResponseLift,
    NoLift,
    RecordLift,
    ResponseLift,
    StrouhalLift,
    SynchronisationLift,
    WakeOscillatorLift,
    component_seed_phases,
    initial_phases,
    record_shifts,
)

__all__ = [
    "RESPONSE_AXES",
    "RESPONSE_COEFFICIENTS",
    "SIMULATED_AXES",
    "build_hydrodynamics",
    "inline_viv",
    "lift_excitation",
    "lift_model",
    "unsupplied_axes",
]


#: table axes the simulator supplies to every coefficient
SIMULATED_AXES = ("reynolds", "roughness", "turbulence_intensity", "inclination_deg")

#: table axes the ``response`` lift model supplies (A/D, f D / U), to these coefficients
RESPONSE_AXES = ("amplitude_ratio", "frequency_ratio")


RESPONSE_COEFFICIENTS = ("drag_normal", "added_mass_normal")


def unsupplied_axes(key: str, axes, lift_model: str, lift_key: str = "") -> str | None:
    """What is wrong with a ``key`` coefficient table of these ``axes`` under the lift model
    named ``lift_model`` (None: every axis is supplied). ``lift_key`` is the dotted key of
    the lift model named in the message."""
    extra = set(axes) - set(SIMULATED_AXES)
    if key in RESPONSE_COEFFICIENTS and lift_model == "response":
        extra -= set(RESPONSE_AXES)
    if not extra:
        return None
    hint = ""
    if extra & set(RESPONSE_AXES):
        where = lift_key or "hydrodynamics.lift_model.model"
        hint = (
            "; amplitude_ratio and frequency_ratio are supplied for drag_normal and "
            f"added_mass_normal by the lift model 'response' ({where} = \"response\", it "
            f"is {lift_model!r})"
        )
    return (
        f"the table has axes {sorted(extra)}, which the simulator does not supply "
        f"(allowed: {', '.join(SIMULATED_AXES)}){hint}"
    )


def _response_excitation(spec: str, base_dir: Path) -> CoefficientTable | ExcitationCurve:
    """The response lift model's excitation at ``hydrodynamics.lift_model.excitation``: a
    table (:func:`_excitation`), or ``"synthetic_curve"``, the family of ``"synthetic"`` in
    closed form (:class:`~vivjax._physics.builtin_tables.ExcitationCurve` at its
    defaults)."""
    if spec == "synthetic_curve":
        return excitation_curve_module()
    return _excitation(spec, base_dir)


def _excitation(
    spec: str, base_dir: Path, key="hydrodynamics.lift_model.excitation", builtin=excitation_table
) -> CoefficientTable:
    """An excitation table Ce(A/D, f D / U) at ``key``: the response model's (``builtin``
    :func:`excitation_table`) or the in-line VIV model's (:func:`inline_excitation_table`);
    a built-in name or a table file (CSV, or HDF5 with the table in group ``lift``) with
    axes reynolds (one point), amplitude_ratio, frequency_ratio."""
    path = Path(spec).expanduser()
    if path.suffix.lower() in (".csv", ".h5", ".hdf5"):
        try:
            table = load_table(path if path.is_absolute() else base_dir / path, "lift")
        except (OSError, ValueError) as err:
            raise ConfigError(f"{key} = {spec!r}: {err}") from None
    else:
        try:
            table = builtin(spec)
        except ValueError as err:
            raise ConfigError(f"{key} = {spec!r}: {err}; or a .csv/.h5 table file") from None
    axes = ("reynolds", "amplitude_ratio", "frequency_ratio")
    if tuple(table.axes) != axes or table.grids[0].shape[0] != 1:
        raise ConfigError(
            f"{key} = {spec!r}: the table must have axes {axes} with one "
            f"reynolds point, got axes {tuple(table.axes)}"
        )
    return table


def inline_viv(cfg_inline, base_dir: Path) -> InlineVIV | None:
    """The in-line VIV model of ``hydrodynamics.inline``; None when it neither excites nor
    amplifies the drag (the model then computes exactly what it does without it)."""
    excite = cfg_inline["model"] == "response"
    law = cfg_inline["drag_amplification"]
    if not excite and law == "none":
        return None
    return InlineVIV(
        excitation=(
            _excitation(
                cfg_inline["excitation"],
                base_dir,
                "hydrodynamics.inline.excitation",
                inline_excitation_table,
            )
            if excite
            else None
        ),
        filter_cycles=_f(cfg_inline["filter_cycles"]),
        excite=excite,
        drag_amplification=law,
    )


def lift_model(
    cfg_lift: dict, n_segments: int, base_dir: Path = Path("."), diameter=1.0
) -> AbstractLiftModel:
    """The lift model of ``hydrodynamics.lift_model`` on ``n_segments`` segments (a lift
    record relative to ``base_dir``; ``diameter`` scales the modal components' seed)."""
    name = cfg_lift["model"]
    if name == "none":
        return NoLift()
    phases = initial_phases(n_segments, cfg_lift["seed"], cfg_lift["phases"])
    if name == "strouhal":
        return StrouhalLift(initial_phase=phases)
    if name == "record":
        t, cl = read_time_table(
            resolve_path(cfg_lift["record"], base_dir), "hydrodynamics.lift_model.record", ("cl",)
        )
        period = (t[-1] - t[0]) * t.size / (t.size - 1)
        shift = record_shifts(n_segments, period, cfg_lift["seed"], cfg_lift["phases"])
        return RecordLift(times=_f(t), cl=_f(cl[:, 0]), shift=shift)
    if name == "response" and cfg_lift["components"] == "modes":
        freq = cfg_lift["frequencies"]
        k = len(freq) if freq is not None else cfg_lift["modes"]
        return ModalResponseLift(
            excitation=_response_excitation(cfg_lift["excitation"], base_dir),
            filter_cycles=_f(cfg_lift["filter_cycles"]),
            blend_amplitude=_f(cfg_lift["strouhal_blend_amplitude"]),
            initial_phase=phases,
            # NaN until vivjax.with_lift_modes sets the natural frequencies
            frequencies=_f(freq if freq is not None else np.full(k, np.nan)),
            seed_phase=component_seed_phases(n_segments, k, cfg_lift["seed"]),
            seed_displacement=_f(cfg_lift["seed_amplitude"] * np.asarray(diameter)),
        )
    if name == "response":
        return ResponseLift(
            excitation=_response_excitation(cfg_lift["excitation"], base_dir),
            filter_cycles=_f(cfg_lift["filter_cycles"]),
            blend_amplitude=_f(cfg_lift["strouhal_blend_amplitude"]),
            initial_phase=phases,
        )
    if name == "wake_oscillator":
        return WakeOscillatorLift(
            a=_f(cfg_lift["a"]),
            epsilon=_f(cfg_lift["epsilon"]),
            cl0=_f(cfg_lift["cl0"]),
            initial_phase=phases,
        )
    return SynchronisationLift(
        cf=_f(cfg_lift["cf"]),
        df=_f(cfg_lift["df"]),
        cl=_f(cfg_lift["cl"]),
        initial_phase=phases,
    )


def lift_excitation(riser: dict, zone: np.ndarray) -> jnp.ndarray | None:
    """1 per excited segment, 0 in the zones with ``lift_model = "none"``; None when every
    segment is excited."""
    off = [k for k, z in enumerate(riser["zones"]) if z["lift_model"] == "none"]
    return _f((~np.isin(zone, off)).astype(float)) if off else None


def _zoned_coefficient(riser: dict, key: str, own, resolve, zone: np.ndarray):
    """The riser's coefficient ``own`` where no zone gives ``key``, else a
    :class:`ZonedCoefficient`: part 0 the riser's, then one part per zone that gives it.
    The structure depends on which zones give the key, not on the values, so that the cases
    of a sweep over a zone's value batch together."""
    parts, segment_part = [own], np.zeros(zone.size, dtype=int)
    for k, z in enumerate(riser["zones"]):
        if z[key] is not None:
            segment_part[zone == k] = len(parts)
            parts.append(resolve(z[key], k))
    if len(parts) == 1:
        return own
    return ZonedCoefficient(parts, segment_part.tolist())


def build_hydrodynamics(
    hyd_c: dict, riser: dict, zone: np.ndarray, base_dir: Path
) -> Hydrodynamics:
    """The :class:`vivjax._model.Hydrodynamics` of the ``hydrodynamics`` table: each force
    coefficient resolved (a number, a built-in table or a table file relative to
    ``base_dir``), per zone where ``riser``'s zones give it (``zone``: the zone of each
    segment, -1 outside every zone), with the finite-length drag factor.

    **Raises:** :class:`ConfigError` naming the key of a table that cannot be read or has
    axes the simulator does not supply.
    """

    def coefficient(key):
        try:
            return resolve_coefficient(hyd_c[key], key, base_dir=base_dir)
        except ValueError as err:
            msg = str(err)
            if f"hydrodynamics.{key}" not in msg:
                msg = f"hydrodynamics.{key} = {hyd_c[key]!r}: {msg}"
            raise ConfigError(msg) from None

    lift_name = hyd_c["lift_model"]["model"]

    def coefficient_checked(key):
        coef = coefficient(key)
        problem = unsupplied_axes(key, getattr(coef, "axes", ()), lift_name)
        if problem:
            raise ConfigError(f"hydrodynamics.{key} = {hyd_c[key]!r}: {problem}")
        return coef

    def zone_coefficient(key, spec, k):
        name = f"{zone_label(riser['zones'], k)}.{key}"
        try:
            coef = resolve_coefficient(spec, key, base_dir=base_dir)
        except ValueError as err:
            msg = str(err).replace(f"hydrodynamics.{key} = {spec!r}: ", "")
            raise ConfigError(f"{name} = {spec!r}: {msg}") from None
        problem = unsupplied_axes(key, getattr(coef, "axes", ()), lift_name)
        if problem:
            raise ConfigError(f"{name} = {spec!r}: {problem}")
        return coef

    def zoned(key):
        return _zoned_coefficient(
            riser,
            key,
            coefficient_checked(key),
            lambda spec, k: zone_coefficient(key, spec, k),
            zone,
        )

    aspect = hyd_c["aspect_ratio"]
    drag_factor = (
        1.0
        if aspect == "none"
        else float(aspect_ratio_factor(riser["length"] / riser["outer_diameter"], aspect))
    )
    return Hydrodynamics(
        drag_normal=zoned("drag_normal"),
        drag_tangential=zoned("drag_tangential"),
        added_mass_normal=zoned("added_mass_normal"),
        lift=zoned("lift"),
        fluctuating_drag=zoned("fluctuating_drag"),
        strouhal=zoned("strouhal"),
        roughness=_f(hyd_c["roughness"]),
        turbulence_intensity=_f(hyd_c["turbulence_intensity"]),
        drag_factor=_f(drag_factor),
    )
