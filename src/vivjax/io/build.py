"""Build a :class:`vivjax.model.Model` and its run settings from a validated config.

Section properties of a hollow circular pipe (unless overridden in the config):
A_w = pi/4 (D_o^2 - D_i^2), I = pi/64 (D_o^4 - D_i^4), m = rho_s A_w, EA = E A_w, EI = E I.

Damping ratios (fractions of critical) become coefficients per segment and joint:
axial C = zeta_a l0 sqrt(EA m_t) (N s), critical for the axial mode of one segment between
two half masses (spring EA / l0, reduced mass m_t l0 / 4); bending
c_b = 2 zeta_b sqrt(k I_r) (N m s) with I_r = m_t l0^3 / 6 the reduced rotational inertia of
two segments turning about their joint (m_t: structure + contents per length).
``riser.damping`` (modal ratio, Rayleigh alpha and beta) becomes
:class:`vivjax.model.StructuralDamping` without its matrix, which needs the static state
(:func:`vivjax.solvers.modes.with_structural_damping`).

Zones (``[[riser.zones]]``) fill the per-segment arrays over their arc-length ranges with
their own section, contents, coefficients and lift excitation (:func:`segment_properties`);
the segments outside every zone keep the riser's own. A model without zones, or whose
zones repeat the riser's properties, is the same pytree with the same arrays as before.

The stress-free reference shape, which statics starts from, is the straight line between
the two end positions with equal segments.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from vivjax.io.config import Config, ConfigError, zone_label
from vivjax.io.tables import load_table, resolve_coefficient
from vivjax.model import (
    Boundary,
    Environment,
    Hydrodynamics,
    InternalFluid,
    Model,
    Seabed,
    Section,
    Soil,
    StructuralDamping,
)
from vivjax.physics.builtin_tables import (
    builtin_table_names,
    excitation_curve_module,
    excitation_table,
)
from vivjax.physics.coefficients import (
    COEFFICIENT_KEYS,
    CoefficientTable,
    ZonedCoefficient,
    aspect_ratio_factor,
)
from vivjax.physics.current import DepthProfileCurrent, NoCurrent
from vivjax.physics.inline import InlineVIV, inline_excitation_table
from vivjax.physics.irregular_waves import SPECTRA as IRREGULAR_SPECTRA
from vivjax.physics.irregular_waves import make_irregular_waves
from vivjax.physics.lift import (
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
from vivjax.physics.motion import HarmonicMotion, NoMotion, TableMotion
from vivjax.physics.seabed import slope_normal, soil_stiffness_bound
from vivjax.physics.structure import joint_stiffness
from vivjax.physics.vessel import VesselMotion, load_raos
from vivjax.physics.waves import NoWaves, make_waves


@dataclass(frozen=True)
class SimulationSettings:
    """Run settings of the ``[simulation]`` and ``[statics]`` tables (plain Python)."""

    duration: float
    output_interval: float
    solver: str
    rtol: float
    atol: float
    max_steps: int | None
    chunk_outputs: int
    time_step: float | None
    statics_tolerance: float
    statics_max_iterations: int
    statics_load_steps: int


def _f(x):
    return jnp.asarray(x, dtype=jnp.float64)


def node_index(spec, n_segments: int) -> int:
    if spec == "top":
        return n_segments
    if spec == "bottom":
        return 0
    return int(spec)


#: the largest motion or lift-record table read (bytes)
MAX_TABLE_BYTES = 64 * 1024 * 1024


def _read_motion_table(
    path: Path, key: str, columns: tuple = ("x", "y", "z")
) -> tuple[np.ndarray, np.ndarray]:
    """A CSV table with header t,<columns>: t (rows,) and the columns (rows, columns).

    **Raises:** :class:`ConfigError`, one line naming ``key`` and the file: not found, not
    UTF-8 text, another header, a row of another cell count or a cell that is no number
    (with its line), fewer than 4 rows, non-finite values or t not strictly increasing.
    """
    name = f"{key} = {str(path)!r}"
    if not path.is_file():
        raise ConfigError(f"{name}: file not found")
    if path.stat().st_size > MAX_TABLE_BYTES:
        raise ConfigError(f"{name}: larger than {MAX_TABLE_BYTES} bytes")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = None
    if text is None or "\x00" in text:
        raise ConfigError(f"{name}: not a CSV text file (UTF-8)")
    expected = ",".join(("t", *columns))
    rows = [(i + 1, row) for i, row in enumerate(csv.reader(text.splitlines())) if row]
    header = [h.strip() for h in rows[0][1]] if rows else []
    if header != ["t", *columns]:
        raise ConfigError(f"{name}: the header must be {expected}, got {header}")
    values = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise ConfigError(
                f"{name}: line {line} has {len(row)} cells, the header {expected} has {len(header)}"
            )
        try:
            values.append([float(x) for x in row])
        except ValueError:
            raise ConfigError(f"{name}: line {line}: {row!r} is not a row of numbers") from None
    data = np.array(values, dtype=float).reshape(-1, len(header))
    if data.shape[0] < 4:
        raise ConfigError(f"{name}: {data.shape[0]} data rows after the header; needs at least 4")
    if not np.all(np.isfinite(data)):
        raise ConfigError(f"{name}: every value must be a finite number")
    steps = np.flatnonzero(np.diff(data[:, 0]) <= 0)
    if steps.size:
        line = rows[1 + steps[0] + 1][0]
        raise ConfigError(f"{name}: line {line}: t must be strictly increasing")
    return data[:, 0], data[:, 1:]


def _seabed(sb: dict, diameter: float) -> Seabed:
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
        raos = load_raos(_resolve(m["raos"], base_dir))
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


def _motion(end_cfg, key, base_dir: Path, waves=None):
    m = end_cfg["motion"]
    if m["raos"] is not None:
        return _vessel_motion(m, key, base_dir, end_cfg["position"], waves)
    if m["table"] is not None:
        t, xyz = _read_motion_table(base_dir / m["table"], f"{key}.motion.table")
        return TableMotion(times=_f(t), values=_f(xyz))
    if m["amplitude"] is not None:
        return HarmonicMotion(
            amplitude=_f(m["amplitude"]),
            period=_f(m["period"]),
            phase=_f(np.deg2rad(m["phase_deg"])),
            ramp=_f(m["ramp"]),
        )
    return NoMotion()


def _current(cur):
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


def _excitation(
    spec: str, base_dir: Path, key="hydrodynamics.lift_model.excitation", builtin=excitation_table
) -> CoefficientTable:
    """An excitation table Ce(A/D, f D / U) at ``key``: the response model's (``builtin``
    :func:`excitation_table`) or the in-line VIV model's (:func:`inline_excitation_table`);
    a built-in name or a table file (CSV, or HDF5 with the table in group ``lift``) with
    axes reynolds (one point), amplitude_ratio, frequency_ratio. The response model also
    takes ``"synthetic_curve"``: the family of ``"synthetic"`` in closed form
    (:class:`~vivjax.physics.builtin_tables.ExcitationCurve` at its defaults)."""
    if spec == "synthetic_curve" and builtin is excitation_table:
        return excitation_curve_module()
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


def _inline(cfg_inline, base_dir: Path) -> InlineVIV | None:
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


def _resolve(spec: str, base_dir: Path) -> Path:
    """A file named in the config: absolute, or relative to the config's folder."""
    path = Path(spec).expanduser()
    return path if path.is_absolute() else base_dir / path


def _lift_model(cfg_lift, n_segments, base_dir: Path = Path("."), diameter=1.0):
    name = cfg_lift["model"]
    if name == "none":
        return NoLift()
    phases = initial_phases(n_segments, cfg_lift["seed"], cfg_lift["phases"])
    if name == "strouhal":
        return StrouhalLift(initial_phase=phases)
    if name == "record":
        t, cl = _read_motion_table(
            _resolve(cfg_lift["record"], base_dir), "hydrodynamics.lift_model.record", ("cl",)
        )
        period = (t[-1] - t[0]) * t.size / (t.size - 1)
        shift = record_shifts(n_segments, period, cfg_lift["seed"], cfg_lift["phases"])
        return RecordLift(times=_f(t), cl=_f(cl[:, 0]), shift=shift)
    if name == "response" and cfg_lift["components"] == "modes":
        freq = cfg_lift["frequencies"]
        k = len(freq) if freq is not None else cfg_lift["modes"]
        return ModalResponseLift(
            excitation=_excitation(cfg_lift["excitation"], base_dir),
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
            excitation=_excitation(cfg_lift["excitation"], base_dir),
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


@dataclass(frozen=True)
class SegmentProperties:
    """Per-segment section properties of a riser with its zones (NumPy arrays (segments,)):
    outer (hydrodynamic) and pipe diameters, inner diameter, Young's modulus, structural
    mass per length, EA, EI, contents density, and ``zone`` (-1 outside every zone, else
    the index in ``riser.zones``)."""

    hydrodynamic_diameter: np.ndarray
    outer_diameter: np.ndarray
    inner_diameter: np.ndarray
    youngs_modulus: np.ndarray
    mass_per_length: np.ndarray
    axial_stiffness: np.ndarray
    bending_stiffness: np.ndarray
    contents_density: np.ndarray
    zone: np.ndarray


def _pipe(od, idm, e, rho, m_s=None, ea=None, ei=None):
    """Mass per length, EA and EI of a hollow circular pipe, the given ones kept."""
    wall = 0.25 * np.pi * (od**2 - idm**2)
    inertia = np.pi / 64.0 * (od**4 - idm**4)
    return (
        rho * wall if m_s is None else m_s,
        e * wall if ea is None else ea,
        e * inertia if ei is None else ei,
    )


def segment_properties(riser: dict) -> SegmentProperties:
    """The per-segment properties of the validated ``riser`` table and its zones.

    A zone's outer and inner diameter, Young's modulus, wall density and contents default to
    the riser's. Its mass per length (EA, EI) is the zone's key where given; else the
    riser's own value where the zone keeps the inputs it is derived from (outer and inner
    diameter and density; for EA and EI the diameters and Young's modulus), else computed
    from the zone's pipe. The hydrodynamic diameter defaults to the zone's outer diameter.
    """
    n = riser["segments"]
    l0 = riser["length"] / n
    od, idm, e, rho = (
        riser[k] for k in ("outer_diameter", "inner_diameter", "youngs_modulus", "density")
    )
    m_s, ea, ei = _pipe(
        od,
        idm,
        e,
        rho,
        riser["mass_per_length"],
        riser["axial_stiffness"],
        riser["bending_stiffness"],
    )
    ones = np.ones(n)
    props = {
        "hydrodynamic_diameter": od * ones,
        "outer_diameter": od * ones,
        "inner_diameter": idm * ones,
        "youngs_modulus": e * ones,
        "mass_per_length": m_s * ones,
        "axial_stiffness": ea * ones,
        "bending_stiffness": ei * ones,
        "contents_density": riser["internal_fluid"]["density"] * ones,
    }
    zone = np.full(n, -1)
    for k, z in enumerate(riser["zones"]):
        first, last = round(z["start"] / l0), round(z["end"] / l0)

        def own(key, base, z=z):
            return base if z[key] is None else z[key]

        z_od, z_id = own("outer_diameter", od), own("inner_diameter", idm)
        z_e, z_rho = own("youngs_modulus", e), own("density", rho)
        geometry = z["outer_diameter"] is not None or z["inner_diameter"] is not None
        mass_kept = not geometry and z["density"] is None
        stiff_kept = not geometry and z["youngs_modulus"] is None
        z_m, z_ea, z_ei = _pipe(
            z_od,
            z_id,
            z_e,
            z_rho,
            z["mass_per_length"] if z["mass_per_length"] is not None or not mass_kept else m_s,
            z["axial_stiffness"] if z["axial_stiffness"] is not None or not stiff_kept else ea,
            z["bending_stiffness"] if z["bending_stiffness"] is not None or not stiff_kept else ei,
        )
        values = {
            "hydrodynamic_diameter": own("hydrodynamic_diameter", z_od),
            "outer_diameter": z_od,
            "inner_diameter": z_id,
            "youngs_modulus": z_e,
            "mass_per_length": z_m,
            "axial_stiffness": z_ea,
            "bending_stiffness": z_ei,
            "contents_density": own("contents_density", riser["internal_fluid"]["density"]),
        }
        for key, value in values.items():
            props[key][first:last] = value
        zone[first:last] = k
    return SegmentProperties(**props, zone=zone)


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


def initial_positions(config: Config) -> np.ndarray:
    """The stress-free reference shape: equal segments on the line between the ends."""
    riser = config.data["riser"]
    a = np.asarray(riser["bottom"]["position"])
    b = np.asarray(riser["top"]["position"])
    s = np.linspace(0.0, 1.0, riser["segments"] + 1)[:, None]
    return a + s * (b - a)


def build_model(config: Config) -> tuple[Model, SimulationSettings]:
    """Turn a validated config into a model and run settings."""
    c = config.data
    env_c, riser, hyd_c = c["environment"], c["riser"], c["hydrodynamics"]
    n = riser["segments"]
    props = segment_properties(riser)
    od, idm = props.outer_diameter, props.inner_diameter
    e, m_s = props.youngs_modulus, props.mass_per_length
    ea, ei = props.axial_stiffness, props.bending_stiffness
    l0 = riser["length"] / n
    fluid_c = riser["internal_fluid"]
    m_t = m_s + props.contents_density * 0.25 * np.pi * idm**2
    ones = np.ones(n)

    bottom, top = riser["bottom"], riser["top"]
    bottom_clamped = bottom["condition"] == "clamped"
    top_clamped = top["condition"] == "clamped"
    n_joints = n - 1 + int(bottom_clamped) + int(top_clamped)
    axial_damping = riser["axial_damping_ratio"] * l0 * np.sqrt(ea * m_t)
    hydro_d = props.hydrodynamic_diameter
    contents = props.contents_density

    section = Section(
        length=_f(l0 * ones),
        outer_diameter=_f(hydro_d),
        inner_diameter=_f(idm),
        mass_per_length=_f(m_s),
        axial_stiffness=_f(ea),
        bending_stiffness=_f(ei),
        youngs_modulus=_f(e),
        axial_damping=_f(axial_damping),
        bending_damping=_f(np.zeros(n_joints)),  # set below from the joint stiffness
        pipe_diameter=_f(od) if _zones_give(riser, "hydrodynamic_diameter") else None,
        tension_only=riser["tension_only"],
        damped=riser["axial_damping_ratio"] > 0 or riser["bending_damping_ratio"] > 0,
    )
    fluid = InternalFluid(
        density=_f(contents if _zones_give(riser, "contents_density") else fluid_c["density"]),
        flow_rate=_f(fluid_c["flow_rate"]),
        pressure_bottom=_f(fluid_c["pressure_bottom"]),
        pressure_top=_f(fluid_c["pressure_top"]),
        flowing=float(fluid_c["flow_rate"]) != 0.0,
    )

    r0 = initial_positions(config)
    fixed = np.zeros((n + 1, 3), dtype=bool)
    if bottom["condition"] != "free":
        fixed[0] = True
    if top["condition"] != "free":
        fixed[n] = True

    def direction(end):
        if end["direction"] is None:
            return np.array([0.0, 0.0, 1.0])
        d = np.asarray(end["direction"])
        return d / np.linalg.norm(d)

    k_sup = np.zeros((n + 1, 3))
    c_sup = np.zeros((n + 1, 3))
    anchor_sup = r0.copy()
    for item in riser["supports"]:
        i = node_index(item["node"], n)
        k_sup[i] += item["stiffness"]
        c_sup[i] += item["damping"]
        if item["anchor"] is not None:
            anchor_sup[i] = item["anchor"]
    loads = np.zeros((n + 1, 3))
    for item in riser["point_loads"]:
        loads[node_index(item["node"], n)] += item["force"]

    w = env_c["waves"]
    if w["theory"] == "none":
        waves = NoWaves()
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
    boundary = Boundary(
        fixed=jnp.asarray(fixed),
        anchor=_f(r0),
        bottom_motion=_motion(bottom, "riser.bottom", config.base_dir),
        top_motion=_motion(top, "riser.top", config.base_dir, waves),
        bottom_clamp_direction=_f(direction(bottom)),
        top_clamp_direction=_f(direction(top)),
        support_stiffness=_f(k_sup),
        support_damping=_f(c_sup),
        support_anchor=_f(anchor_sup),
        point_loads=_f(loads),
        bottom_clamped=bottom_clamped,
        top_clamped=top_clamped,
    )

    sb = env_c["seabed"]
    environment = Environment(
        water_depth=_f(env_c["water_depth"]),
        water_density=_f(env_c["water_density"]),
        kinematic_viscosity=_f(env_c["kinematic_viscosity"]),
        gravity=_f(env_c["gravity"]),
        current=_current(env_c["current"]),
        waves=waves,
        seabed=_seabed(sb, float(np.max(np.asarray(section.outer_diameter)))),
    )

    def coefficient(key):
        try:
            return resolve_coefficient(hyd_c[key], key, base_dir=config.base_dir)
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
            coef = resolve_coefficient(spec, key, base_dir=config.base_dir)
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
            props.zone,
        )

    aspect = hyd_c["aspect_ratio"]
    drag_factor = (
        1.0
        if aspect == "none"
        else float(aspect_ratio_factor(riser["length"] / riser["outer_diameter"], aspect))
    )
    hydro = Hydrodynamics(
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
    damping_c = riser["damping"]
    structural = None
    if any(damping_c[key] > 0 for key in ("modal", "alpha", "beta")):
        structural = StructuralDamping(
            modal=_f(damping_c["modal"]), alpha=_f(damping_c["alpha"]), beta=_f(damping_c["beta"])
        )
    model = Model(
        section=section,
        fluid=fluid,
        boundary=boundary,
        environment=environment,
        hydrodynamics=hydro,
        lift_model=_lift_model(hyd_c["lift_model"], n, config.base_dir, hydro_d),
        structural_damping=structural,
        lift_excitation=_lift_excitation(riser, props.zone),
        inline=_inline(hyd_c["inline"], config.base_dir),
    )
    zeta_b = riser["bending_damping_ratio"]
    if zeta_b > 0:
        k_joint = joint_stiffness(model)
        m_joint = m_t[0] if np.all(m_t == m_t[0]) else _joint_mean(m_t, bottom_clamped, top_clamped)
        model = eqx.tree_at(
            lambda m: m.section.bending_damping,
            model,
            2.0 * zeta_b * jnp.sqrt(k_joint * m_joint * l0**3 / 6.0),
        )
    sim, st = c["simulation"], c["statics"]
    if sim["solver"] == "imex" and riser["tension_only"]:
        raise ConfigError(
            "simulation.solver = 'imex': not available with riser.tension_only "
            "= true (the implicit tension is not smooth at slack); use 'verlet' "
            "or 'dopri5'"
        )
    settings = SimulationSettings(
        duration=sim["duration"],
        output_interval=sim["output_interval"],
        solver=sim["solver"],
        rtol=sim["rtol"],
        atol=sim["atol"],
        max_steps=sim["max_steps"],
        chunk_outputs=sim["chunk_outputs"],
        time_step=sim["time_step"],
        statics_tolerance=st["tolerance"],
        statics_max_iterations=st["max_iterations"],
        statics_load_steps=st["load_steps"],
    )
    return model, settings


def _zones_give(riser: dict, key: str) -> bool:
    """Whether a zone gives ``key``: the model then stores that property per segment (the
    structure follows the keys given, not their values)."""
    return any(z[key] is not None for z in riser["zones"])


def _lift_excitation(riser: dict, zone: np.ndarray):
    """1 per excited segment, 0 in the zones with ``lift_model = "none"``; None when every
    segment is excited."""
    off = [k for k, z in enumerate(riser["zones"]) if z["lift_model"] == "none"]
    return _f((~np.isin(zone, off)).astype(float)) if off else None


def _joint_mean(per_segment: np.ndarray, bottom_clamped: bool, top_clamped: bool):
    """The mean of the two segments at each joint (a clamped end: its end segment)."""
    inner = 0.5 * (per_segment[1:] + per_segment[:-1])
    parts = [per_segment[:1]] if bottom_clamped else []
    parts += [inner] + ([per_segment[-1:]] if top_clamped else [])
    return np.concatenate(parts)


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


def input_files(config: Config) -> list[Path]:
    """The files a config names (coefficient table files, motion tables), resolved.

    A result file stores their hashes with the config text, so a resumed run refuses a
    changed input.
    """
    files = []
    for key, spec in config.data["hydrodynamics"].items():
        named = isinstance(spec, str) and key in COEFFICIENT_KEYS
        if named and spec not in builtin_table_names(key):
            path = Path(spec).expanduser()
            files.append(path if path.is_absolute() else config.base_dir / path)
    for zone in config.data["riser"]["zones"]:
        for key in COEFFICIENT_KEYS:
            spec = zone[key]
            if isinstance(spec, str) and spec not in builtin_table_names(key):
                files.append(_resolve(spec, config.base_dir))
    lift = config.data["hydrodynamics"]["lift_model"]
    if lift["model"] == "response" and Path(lift["excitation"]).suffix.lower() in (
        ".csv",
        ".h5",
        ".hdf5",
    ):
        path = Path(lift["excitation"]).expanduser()
        files.append(path if path.is_absolute() else config.base_dir / path)
    if lift["model"] == "record":
        files.append(_resolve(lift["record"], config.base_dir))
    inline = config.data["hydrodynamics"]["inline"]
    if inline["model"] == "response" and Path(inline["excitation"]).suffix.lower() in (
        ".csv",
        ".h5",
        ".hdf5",
    ):
        files.append(_resolve(inline["excitation"], config.base_dir))
    for end in ("bottom", "top"):
        table = config.data["riser"][end]["motion"]["table"]
        if table is not None:
            files.append(config.base_dir / table)
        raos = config.data["riser"][end]["motion"]["raos"]
        if raos is not None:
            files.append(_resolve(raos, config.base_dir))
    return files
