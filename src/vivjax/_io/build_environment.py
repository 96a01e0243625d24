"""The environment and the end motions of a validated model config: the current
profile, the waves (regular or an irregular sea), the seabed (linear or soil, flat or
sloping, friction), the prescribed motions of the ends (harmonic, a time table, a vessel's
RAOs) and the :class:`vivjax._model.Environment` that holds them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vivjax._io.config import ConfigError
from vivjax._io.config import as_array as _f
from vivjax._io.inputs import read_time_table, resolve_path
from vivjax._model import Environment, Seabed, Soil
from vivjax._physics.current import AbstractCurrent, DepthProfileCurrent, NoCurrent
from vivjax._physics.irregular_waves import SPECTRA as IRREGULAR_SPECTRA
from vivjax._physics.irregular_waves import make_irregular_waves
from vivjax._physics.motion import AbstractMotion, HarmonicMotion, NoMotion, TableMotion
from vivjax._physics.seabed import slope_normal, soil_stiffness_bound
from vivjax._physics.vessel import VesselMotion, load_raos
from vivjax._physics.waves import AbstractWaves, NoWaves, make_waves

__all__ = ["build_environment", "build_seabed", "build_waves", "current_profile", "end_motion"]


def build_seabed(sb: dict, diameter: float) -> Seabed:
    """The seabed of the config table ``environment.seabed`` (docs/seabed.md): the
    optional parts (axial friction, slope, soil) stay None where they are off, so that a
    flat, linear, isotropic seabed computes what it always did."""
    lateral = sb["friction"] if sb["friction_lateral"] is None else sb["friction_lateral"]
    axial = sb["friction"] if sb["friction_axial"] is None else sb["friction_axial"]
    normal = None
    if sb["slope_deg"] != 0.0:
        normal = slope_normal(
            _f(np.radians(sb["slope_deg"])), _f(np.radians(sb["slope_direction_deg"]))
        )
    soil, stiffness = None, sb["stiffness"]
    if sb["model"] == "soil":
        c = sb["soil"]
        soil = Soil(
            shear_strength=_f(c["shear_strength"]),
            strength_gradient=_f(c["strength_gradient"]),
            max_stiffness=_f(c["max_stiffness"]),
            bearing_a=_f(c["bearing_a"]),
            bearing_b=_f(c["bearing_b"]),
            suction_ratio=_f(c["suction_ratio"]),
            suction_decay=_f(c["suction_decay"]),
            repenetration_offset=_f(c["repenetration_offset"]),
        )
        stiffness = float(soil_stiffness_bound(soil, diameter))
    return Seabed(
        stiffness=_f(stiffness),
        damping=_f(sb["damping"]),
        friction=_f(lateral),
        friction_velocity=_f(sb["friction_velocity"]),
        friction_axial=None if axial == lateral else _f(axial),
        normal=normal,
        soil=soil,
    )


def _vessel_motion(m: dict, key: str, base_dir: Path, position, waves) -> VesselMotion:
    """The vessel motion of an end (docs/vessel.md): the RAO file, the vessel's heading,
    the hang-off lever arm and mean offset; the reference point is placed so that the
    hang-off point in the mean position is the end's ``position`` plus the offset."""
    try:
        raos = load_raos(resolve_path(m["raos"], base_dir))
    except ValueError as err:
        raise ConfigError(f"{key}.motion.raos = {m['raos']!r}: {err}") from None
    heading = np.deg2rad(m["heading_deg"] or 0.0)
    hang_off = np.asarray(m["hang_off"] if m["hang_off"] is not None else [0.0, 0.0, 0.0])
    offset = np.asarray(m["offset"] if m["offset"] is not None else [0.0, 0.0, 0.0])
    c, s = np.cos(heading), np.sin(heading)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    reference = np.asarray(position, dtype=float) + offset - rz @ hang_off
    return VesselMotion(
        raos=raos,
        waves=waves,
        reference=_f(reference),
        heading=_f(heading),
        hang_off=_f(hang_off),
        offset=_f(offset),
        ramp=_f(m["ramp"]),
    )


def end_motion(
    end_cfg: dict, key: str, base_dir: Path, waves: AbstractWaves | None = None
) -> AbstractMotion:
    """The prescribed motion of the end ``key`` (``riser.bottom``, ``riser.top``): a
    vessel's (RAOs, in ``waves``), a time table, harmonic or none."""
    m = end_cfg["motion"]
    if m["raos"] is not None:
        return _vessel_motion(m, key, base_dir, end_cfg["position"], waves)
    if m["table"] is not None:
        t, xyz = read_time_table(base_dir / m["table"], f"{key}.motion.table")
        return TableMotion(times=_f(t), values=_f(xyz))
    if m["amplitude"] is not None:
        return HarmonicMotion(
            amplitude=_f(m["amplitude"]),
            period=_f(m["period"]),
            phase=_f(np.deg2rad(m["phase_deg"])),
            ramp=_f(m["ramp"]),
        )
    return NoMotion()


def current_profile(cur: dict) -> AbstractCurrent:
    """The current of ``environment.current``: none, or a depth profile (uniform, linear
    to zero at ``zero_depth``, or a table of depths, speeds and headings)."""
    profile = cur["profile"]
    heading = np.deg2rad(cur["heading_deg"])
    if profile == "none":
        return NoCurrent()
    if profile == "uniform":
        depths, speeds, headings = [0.0], [cur["surface_speed"]], [heading]
    elif profile == "linear":
        depths, speeds = [0.0, cur["zero_depth"]], [cur["surface_speed"], 0.0]
        headings = [heading, heading]
    else:
        depths, speeds = cur["depths"], cur["speeds"]
        headings = (
            np.deg2rad(cur["headings_deg"])
            if cur["headings_deg"] is not None
            else [heading] * len(depths)
        )
    return DepthProfileCurrent(
        depths=_f(depths), speeds=_f(speeds), headings=_f(headings), ramp=_f(cur["ramp"])
    )


def build_waves(env_c: dict) -> AbstractWaves:
    """The waves of the ``environment`` table: none, regular (``airy``, ``stokes2``) or an
    irregular sea from a spectrum.

    **Raises:** :class:`ConfigError` naming ``environment.waves`` for waves the theory
    cannot describe.
    """
    w = env_c["waves"]
    if w["theory"] == "none":
        waves: AbstractWaves = NoWaves()
    else:
        try:
            if w["theory"] in IRREGULAR_SPECTRA:
                waves = make_irregular_waves(
                    w["theory"],
                    w["significant_height"],
                    w["peak_period"],
                    w["heading_deg"],
                    env_c["water_depth"],
                    env_c["gravity"],
                    gamma=w["gamma"],
                    spreading_exponent=w["spreading_exponent"],
                    components=w["components"],
                    seed=w["seed"],
                    ramp=w["ramp"],
                )
            else:
                waves = make_waves(
                    w["theory"],
                    w["height"],
                    w["period"],
                    w["heading_deg"],
                    env_c["water_depth"],
                    env_c["gravity"],
                    w["ramp"],
                )
        except ValueError as err:
            raise ConfigError(f"environment.waves: {err}") from None
    return waves


def build_environment(env_c: dict, waves: AbstractWaves, diameter: float) -> Environment:
    """The :class:`vivjax._model.Environment` of the ``environment`` table with its
    ``waves``; ``diameter`` is the largest outer diameter (the soil's stiffness bound)."""
    sb = env_c["seabed"]
    return Environment(
        water_depth=_f(env_c["water_depth"]),
        water_density=_f(env_c["water_density"]),
        kinematic_viscosity=_f(env_c["kinematic_viscosity"]),
        gravity=_f(env_c["gravity"]),
        current=current_profile(env_c["current"]),
        waves=waves,
        seabed=build_seabed(sb, diameter),
    )
