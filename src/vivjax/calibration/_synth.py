"""Synthetic records: simulate a test campaign with known coefficients and add noise.

For twin experiments, tests and tutorials: :func:`synthesize_record` models each run of a
synth config exactly as calibration does (:mod:`vivjax.calibration._setups`), simulates the
sensors with the *true* coefficients of ``[synth.hydrodynamics]`` and adds Gaussian noise of
standard deviation ``noise`` times the RMS of each channel, drawn from an explicit seed
(NumPy ``default_rng(seed)``), so the same config and seed give the same file. The noise's
standard deviation is stored as each dataset's ``noise_std`` attribute (per sensor for
accelerometers) when ``noise > 0``.

Synth config (TOML or YAML; :data:`SCHEMA` is the reference of every key)::

    [synth]
    kind = "rigid_cylinder"          # or "flexible_riser"
    facility = "synthetic"           # optional
    description = "..."              # optional
    seed = 0                         # noise seed (PRNG)
    noise = 0.02                     # std / RMS of each channel
    duration = 4.0                   # s, per run unless the run says otherwise
    sample_interval = 0.02           # s
    channels = ["force_drag", "force_lift"]   # default by dof (see below)
    [synth.model]                    # the record's /model attributes
    diameter = 0.325
    length = 6.3
    mass = 700.0
    dof = "forced_cf"
    [synth.environment]              # optional: water_density, kinematic_viscosity
    [synth.hydrodynamics]            # the truth, like [hydrodynamics] of a model config;
    drag_normal = {reynolds = [1e5, 1e6], values = [1.2, 0.3]}   # or an inline table
    added_mass_normal = 1.0
    [[synth.runs]]
    name = "u1.0"
    tow_speed = 1.0                  # or a current profile instead:
    # current = {profile = "linear", surface_speed = 1.0, zero_depth = 8.0}
    # current = {profile = "table", depths = [0, 4, 4.01, 10], speeds = [1, 1, 0, 0]}
    amplitude = 0.1                  # forced_cf: y = A sin(2 pi t / T + phase)
    period = 1.5
    phase_deg = 0.0
    inclination_deg = 0.0            # rigid cylinders: axis inclined from normal flow

``[synth.model]`` is checked key by key (:data:`MODEL_SCHEMA`) and by kind: a rigid
cylinder needs ``dof`` and the springs and damping its free directions use; a flexible riser
(``kind = "flexible_riser"``) needs ``mass_per_length`` (or ``mass``),
``bending_stiffness``, ``axial_stiffness``, ``top_tension`` or ``pretension`` and
``sensor_arc_length`` (m from the bottom end), and takes ``segments`` (default 12) and
``orientation`` (``"vertical"`` or ``"horizontal"``) from ``[synth]``. ``[synth.hydrodynamics]``
is checked with the model config's schema, a coefficient may also be an inline table
``{reynolds, values}``. The step budget ``max_steps`` defaults, as for calibration, to
:func:`vivjax._solvers.simulate.default_max_steps` of the model and the run's duration.

Default channels: fixed and forced_cf: ``force_drag``, ``force_lift``; cf:
``displacement_cf``, ``force_drag``, ``force_lift``; cf_il: all four; flexible risers:
``acceleration_cf``, ``acceleration_il``, ``axial_tension``. A forced record also stores
the (noise-free) imposed ``forced_motion_cf``.

Imports :mod:`vivjax._io`, :mod:`vivjax._solvers.simulate` and, of the calibration package,
setups, losses and config.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import cast

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax._io.config import MAX_SEGMENTS, solver_keys
from vivjax._io.config import SCHEMA as MODEL_CONFIG_SCHEMA
from vivjax._io.files import claim_output, named_files
from vivjax._io.records import ModelInfo, Record, Run, write_record
from vivjax._io.schema import (
    ANY_TABLE,
    REQUIRED,
    ConfigError,
    Key,
    OneOf,
    interval,
    read_config_file,
    validate,
)
from vivjax._io.schema import positive as _pos
from vivjax._io.tables import resolve_coefficient
from vivjax._physics.coefficients import COEFFICIENT_KEYS, CoefficientTable
from vivjax._precision import require_x64
from vivjax._solvers.simulate import SimulationError, default_max_steps, initial_state
from vivjax.calibration._config import CalibrationConfigError
from vivjax.calibration._losses import (
    SolveSettings,
    make_run_data,
    simulate_observations,
    solve_states,
    solve_status,
)
from vivjax.calibration._setups import (
    CHANNELS,
    FLEXIBLE_CHANNELS,
    ORIENTATIONS,
    flexible_riser_model,
    gauge_operator,
    interpolation_matrix,
    observe_flexible,
    rigid_cylinder_model,
    set_lift_modes,
)

__all__ = [
    "DEFAULT_CHANNELS",
    "MODEL_SCHEMA",
    "SCHEMA",
    "current_profile",
    "load_synth_config",
    "synthesize_record",
    "validate_synth_table",
    "write_synthetic_record",
]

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


def _rules(base_dir: Path):
    def rules(s: dict, add) -> None:
        model, kind = s["model"], s["kind"]
        rigid = kind == "rigid_cylinder"
        for key in _FLEXIBLE_ONLY if rigid else _RIGID_ONLY:
            if model[key] is not None:
                other = "flexible_riser" if rigid else "rigid_cylinder"
                add(f"synth.model.{key} = {model[key]!r}: only for synth.kind = {other!r}")
        if model["mass"] is None and model["mass_per_length"] is None:
            add("synth.model.mass: give mass (kg) or mass_per_length (kg/m)")
        dof = model["dof"]
        if rigid:
            if dof is None:
                add(
                    "synth.model.dof: missing required key for a rigid cylinder (one of "
                    f"{', '.join(map(repr, DEFAULT_CHANNELS))})"
                )
            for key in _DOF_NEEDS.get(dof, ()):
                if model[key] is None:
                    add(
                        f"synth.model.{key}: missing; dof = {dof!r} needs "
                        f"{', '.join(_DOF_NEEDS[dof])}"
                    )
        else:
            for key in ("bending_stiffness", "axial_stiffness", "sensor_arc_length"):
                if model[key] is None:
                    add(f"synth.model.{key}: missing required key for a flexible riser")
            if model["top_tension"] is None and model["pretension"] is None:
                add("synth.model.top_tension: give top_tension or pretension (N)")
            sensors = model["sensor_arc_length"]
            if sensors is not None and max(sensors) > model["length"]:
                add(
                    f"synth.model.sensor_arc_length = {sensors!r}: every sensor lies within "
                    f"synth.model.length = {model['length']!r}"
                )
            gauges = [model[k] for k in ("gauge_arc_length", "gauge_angle", "gauge_radius")]
            given = [g for g in gauges[:2] if g is not None]
            sizes = {len(g) for g in gauges if g is not None}
            if (given and len(given) < 2) or (gauges[2] is not None and not given):
                add(
                    "synth.model.gauge_arc_length: strain gauges need gauge_arc_length and "
                    "gauge_angle (gauge_radius optional)"
                )
            elif len(sizes) > 1:
                add(
                    "synth.model.gauge_angle: gauge_arc_length, gauge_angle and gauge_radius "
                    f"must have one entry per gauge, got lengths {sorted(sizes)}"
                )
        allowed = CHANNELS if rigid else FLEXIBLE_CHANNELS
        tracking = {"tracking_cf", "tracking_il"} & set(s["channels"] or ())
        if not rigid and tracking and model["tracking_arc_length"] is None:
            add(
                f"synth.channels = {s['channels']!r}: {sorted(tracking)[0]!r} needs tracking "
                "targets (synth.model.tracking_arc_length)"
            )
        if not rigid and "strain" in (s["channels"] or ()) and model["gauge_arc_length"] is None:
            add(
                f"synth.channels = {s['channels']!r}: 'strain' needs strain gauges "
                "(synth.model.gauge_arc_length and gauge_angle)"
            )
        for ch in s["channels"] or ():
            if ch not in allowed:
                add(
                    f"synth.channels = {s['channels']!r}: {ch!r} is not measured on a "
                    f"{kind}; allowed values are {', '.join(map(repr, allowed))}"
                )
        if not s["runs"]:
            add("synth.runs: add at least one [[synth.runs]] with name and tow_speed")
        seen = set()
        for i, run in enumerate(s["runs"]):
            where = f"synth.runs.{i}"
            _current_checks(run, where, add)
            if run["name"] in seen:
                add(f"{where}.name = {run['name']!r}: another run has this name")
            seen.add(run["name"])
            if not rigid and run["inclination_deg"] is not None:
                add(
                    f"{where}.inclination_deg = {run['inclination_deg']!r}: only for "
                    "synth.kind = 'rigid_cylinder'"
                )
            forced = dof == "forced_cf"
            for key in ("amplitude", "period"):
                if forced and run[key] is None:
                    add(f"{where}.{key}: missing; dof 'forced_cf' needs amplitude and period")
                elif not forced and run[key] is not None:
                    add(f"{where}.{key} = {run[key]!r}: only for dof = 'forced_cf'")
            duration = run["duration"] or s["duration"]
            samples = int(round(duration / s["sample_interval"])) + 1
            if samples < 4:
                add(
                    f"{where}: duration {duration:g} s gives {samples} samples at "
                    f"synth.sample_interval = {s['sample_interval']:g} s; at least 4"
                )
        for key in COEFFICIENT_KEYS:
            value = s["hydrodynamics"][key]
            if isinstance(value, dict):
                re, values = value["reynolds"], value["values"]
                if len(re) != len(values):
                    add(
                        f"synth.hydrodynamics.{key}.values: {len(values)} values for "
                        f"{len(re)} reynolds points"
                    )
                if any(b <= a for a, b in zip(re, re[1:], strict=False)):
                    add(f"synth.hydrodynamics.{key}.reynolds = {re!r}: must be strictly increasing")
            elif isinstance(value, str):
                try:
                    resolve_coefficient(value, key, base_dir)
                except ValueError as err:
                    add(f"synth.{err}")

    return rules


_CURRENT_NEEDS = {
    "uniform": ("surface_speed",),
    "linear": ("surface_speed", "zero_depth"),
    "table": ("depths", "speeds"),
}


def _current_checks(run: dict, where: str, add) -> None:
    """Exactly one of tow_speed and current.profile; the keys the profile needs."""
    cur = run["current"]
    profile = cur["profile"]
    if (run["tow_speed"] is None) == (profile is None):
        given = "both tow_speed and" if profile is not None else "neither tow_speed nor"
        add(
            f"{where}: {given} current.profile given; give exactly one (a tow speed in m/s "
            "or a current profile)"
        )
    present = [k for k in ("surface_speed", "zero_depth", "depths", "speeds") if cur[k] is not None]
    if profile is None:
        for k in present:
            add(f"{where}.current.{k} = {cur[k]!r}: needs current.profile")
        return
    needs = _CURRENT_NEEDS[profile]
    for k in needs:
        if cur[k] is None:
            add(f"{where}.current.{k}: required when profile = {profile!r}")
    for k in present:
        if k not in needs:
            add(f"{where}.current.{k} = {cur[k]!r}: not used by profile = {profile!r}")
    if profile == "table" and cur["depths"] is not None and cur["speeds"] is not None:
        d = np.asarray(cur["depths"])
        if len(cur["speeds"]) != d.size:
            add(
                f"{where}.current.speeds: {len(cur['speeds'])} speeds for {d.size} depths "
                "(one per depth)"
            )
        if np.any(np.diff(d) <= 0):
            add(f"{where}.current.depths = {cur['depths']!r}: must be strictly increasing")


def current_profile(current: dict) -> np.ndarray | None:
    """The (n, 2) ``current_profile`` of a record run (depth m, speed m/s) from a checked
    ``[synth.runs.current]`` table; None when it gives no profile."""
    profile = current["profile"]
    if profile is None:
        return None
    if profile == "uniform":
        return np.array([[0.0, current["surface_speed"]]])
    if profile == "linear":
        return np.array([[0.0, current["surface_speed"]], [current["zero_depth"], 0.0]])
    return np.column_stack([current["depths"], current["speeds"]]).astype(np.float64)


def validate_synth_table(
    synth, base_dir: str | os.PathLike = ".", source: str = "the synth config"
) -> dict:
    """Check a ``[synth]`` table given as plain data; defaults filled in.

    **Raises:** :class:`~vivjax.calibration._config.CalibrationConfigError` listing every
    problem, each naming its key (``synth.model.diameter``, ...).
    """
    try:
        return validate(
            TABLE_SCHEMA, synth, _rules(Path(base_dir)), prefix=("synth",), source=source
        )
    except ConfigError as err:
        raise CalibrationConfigError(err.problems, source) from None


def load_synth_config(path: str | os.PathLike) -> tuple[dict, Path]:
    """Read and check a synth config file (TOML or YAML): ``(the [synth] table as written,
    its folder)``. **Raises:** :class:`~vivjax.calibration._config.CalibrationConfigError`
    listing every problem."""
    path = Path(path)
    try:
        raw, _, _ = read_config_file(path, "synth config")
    except ConfigError as err:
        raise CalibrationConfigError(err.problems, str(path)) from None
    problems = []
    try:
        validate({"synth": ANY_TABLE}, raw, source=str(path))
    except ConfigError as err:
        problems += err.problems
    table = raw.get("synth") if isinstance(raw, dict) else None
    if isinstance(raw, dict) and table is None:
        problems.append("synth: missing table [synth] (kind, model, hydrodynamics, runs)")
    if isinstance(table, dict):
        try:
            validate_synth_table(table, path.parent, str(path))
        except CalibrationConfigError as err:
            problems += err.problems
    if problems:
        raise CalibrationConfigError(problems, str(path))
    return cast(dict, table), path.parent  # without problems, [synth] is a table


def _overrides(seed, noise) -> list[str]:
    problems = []
    if seed is not None and (not isinstance(seed, int) or seed < 0):
        problems.append(f"seed = {seed!r}: must be an integer >= 0")
    if noise is not None and not (math.isfinite(noise) and noise >= 0):
        problems.append(f"noise = {noise!r}: must be a finite number >= 0")
    return problems


def synthesize_record(
    synth: dict,
    base_dir: str | os.PathLike = ".",
    *,
    seed: int | None = None,
    noise: float | None = None,
) -> Record:
    """Simulate the runs of a ``[synth]`` table and return the noisy :class:`Record`.

    ``seed`` and ``noise`` override the table's values.

    **Raises:** :class:`~vivjax.calibration._config.CalibrationConfigError` listing every
    problem of the table; :class:`~vivjax._solvers.simulate.SimulationError` naming the run
    whose solve ran out of its step budget (``synth.max_steps``) or failed.
    """
    require_x64()
    problems = _overrides(seed, noise)
    if problems:
        raise CalibrationConfigError(problems, "the synth options")
    s = validate_synth_table(synth, base_dir)
    seed = s["seed"] if seed is None else seed
    noise = s["noise"] if noise is None else float(noise)
    info = ModelInfo(**s["model"])
    dt = s["sample_interval"]
    runs = []
    for spec in s["runs"]:
        duration = spec["duration"] or s["duration"]
        t = np.arange(int(round(duration / dt)) + 1) * dt
        forced = None
        if info.dof == "forced_cf":
            omega = 2.0 * math.pi / spec["period"]
            forced = spec["amplitude"] * np.sin(omega * t + math.radians(spec["phase_deg"]))
        runs.append(
            Run(
                name=spec["name"],
                time=t,
                tow_speed=spec["tow_speed"],
                current_profile=current_profile(spec["current"]),
                window=spec["window"],
                forced_motion_cf=forced,
                inclination_deg=spec["inclination_deg"],
            )
        )
    env = s["environment"]
    record = Record(
        s["kind"],
        s["facility"],
        s["description"],
        info,
        env["water_density"],
        env["kinematic_viscosity"],
        tuple(runs),
    )
    hydro, inline = _split_inline_tables(s["hydrodynamics"])
    rng = np.random.default_rng(seed)
    if record.kind == "flexible_riser":
        models, _ = flexible_riser_model(
            record,
            runs,
            hydro,
            base_dir=base_dir,
            segments=s["segments"],
            orientation=s["orientation"],
            lift_modes=False,
        )
        models = set_lift_modes(_coefficient_models(models, inline))
        out = _simulate_flexible(s, record, models, noise, rng)
    else:
        models, _ = rigid_cylinder_model(record, runs, hydro, base_dir=base_dir, lift_modes=False)
        models = set_lift_modes(_coefficient_models(models, inline), info.dof)
        out = _simulate_rigid(s, record, models, noise, rng)
    return Record(
        record.kind,
        record.facility,
        record.description,
        info,
        record.water_density,
        record.kinematic_viscosity,
        tuple(out),
    )


def write_synthetic_record(
    config_path: str | os.PathLike,
    output: str | os.PathLike,
    *,
    seed: int | None = None,
    noise: float | None = None,
) -> Record:
    """Read a synth config, synthesise the record and write it to ``output`` (HDF5), which
    :func:`vivjax._io.files.claim_output` checks first (not the config or a table it names).
    """
    synth, base_dir = load_synth_config(config_path)
    inputs = [config_path, *named_files(synth.get("hydrodynamics"), base_dir)]
    with claim_output(output, inputs) as output:
        record = synthesize_record(synth, base_dir, seed=seed, noise=noise)
        write_record(output, record)
    return record


def _split_inline_tables(hydro: dict) -> tuple[dict, dict]:
    """The hydrodynamics table without its inline ``{reynolds, values}`` tables, and those
    tables by key (the blocks ``lift_model`` and ``inline``, in-line VIV, are not tables)."""
    blocks = ("lift_model", "inline")
    inline = {k: v for k, v in hydro.items() if isinstance(v, dict) and k not in blocks}
    return {k: v for k, v in hydro.items() if k not in inline}, inline


def _coefficient_models(models, hydro_inline):
    """Models with the inline tables placed on their hydrodynamics."""
    for key, table in hydro_inline.items():
        coefficient = CoefficientTable(
            ("reynolds",),
            (np.asarray(table["reynolds"], float),),
            np.asarray(table["values"], float),
            "vivjax synth: inline table",
            key,
        )
        models = [
            eqx.tree_at(lambda m, key=key: getattr(m.hydrodynamics, key), m, coefficient)
            for m in models
        ]
    return models


def _settings(s: dict, model, duration: float, kinematic: bool = False) -> SolveSettings:
    budget = s["max_steps"] or default_max_steps(model, duration)
    return SolveSettings(rtol=s["rtol"], atol=s["atol"], max_steps=budget, kinematic=kinematic)


def _check_solve(s: dict, index: int, run: Run, model, t0, ts, settings, simulated) -> None:
    """Raise :class:`SimulationError` naming the run when its simulation is not finite."""
    if np.all(np.isfinite(simulated)):
        return
    out, _ = solve_status(model, jnp.asarray(t0), jnp.asarray(ts), settings)
    where = f"synth.runs.{index} ({run.name!r})"
    if bool(out):
        raise SimulationError(
            f"{where}: the solver ran out of its step budget "
            f"({settings.max_steps} steps); raise synth.max_steps"
        )
    raise SimulationError(
        f"{where}: the simulation is not finite; lower synth.rtol and synth.atol or check the model"
    )


def _noisy(x, noise, rng, axis=None):
    """``(x + noise, its standard deviation)``: Gaussian of ``noise`` times the RMS of x
    (per column with ``axis = 0``)."""
    std = noise * np.sqrt(np.mean(x**2, axis=axis))
    return x + std * rng.standard_normal(x.shape), std


def _noise_std(noisy: dict, noise: float) -> dict | None:
    """The ``noise_std`` of a run's channels (None without noise: nothing to state)."""
    return {name: std for name, (_, std) in noisy.items()} if noise > 0 else None


def _noisy_run(run: Run, noisy: dict, noise: float, **kept) -> Run:
    """The run ``run`` with the simulated noisy channels ``noisy`` (name -> (data, std)) as
    its measurements: its name, times, flow and window, the channels' ``noise_std`` and the
    other fields ``kept`` (name -> value) carried over."""
    return Run(
        name=run.name,
        time=run.time,
        tow_speed=run.tow_speed,
        current_profile=run.current_profile,
        window=run.window,
        noise_std=_noise_std(noisy, noise),
        **kept,
        **{name: x for name, (x, _) in noisy.items()},
    )


def _simulate_rigid(s, record, models, noise, rng) -> list[Run]:
    kinematic = bool(np.all(np.asarray(models[0].boundary.fixed))) and (
        models[0].lift_model.n_states == 0
    )
    channels = s["channels"] or DEFAULT_CHANNELS[record.model.dof]
    simulate = eqx.filter_jit(simulate_observations)
    out = []
    for i, (run, model) in enumerate(zip(record.runs, models, strict=True)):
        data = make_run_data(run, max_samples=None)
        settings = _settings(s, model, float(run.time[-1] - run.time[0]), kinematic)
        sim = np.asarray(simulate(model, data, settings))
        _check_solve(s, i, run, model, data.t0, data.ts, settings, sim)
        noisy = {name: _noisy(sim[CHANNELS.index(name)], noise, rng) for name in channels}
        kept = {"forced_motion_cf": run.forced_motion_cf, "inclination_deg": run.inclination_deg}
        out.append(_noisy_run(run, noisy, noise, **kept))
    return out


def _simulate_flexible(s, record, models, noise, rng) -> list[Run]:
    info = record.model
    gauges = None
    if info.gauge_arc_length is not None:
        gauges = gauge_operator(
            models[0], info.gauge_arc_length, info.gauge_angle, info.gauge_radii()
        )
    targets = None
    if info.tracking_arc_length is not None:
        targets = jnp.asarray(
            interpolation_matrix(np.asarray(models[0].arc_length), info.tracking_arc_length)
        )
    have = {"strain": gauges is not None, "tracking_cf": targets is not None}
    have["tracking_il"] = have["tracking_cf"]
    channels = s["channels"] or tuple(c for c in FLEXIBLE_CHANNELS if have.get(c, True))
    weights = jnp.asarray(
        interpolation_matrix(np.asarray(models[0].arc_length), record.model.sensor_arc_length)
    )

    @eqx.filter_jit
    def simulate(model, ts, settings):
        y0 = initial_state(model, model.boundary.anchor)
        states = solve_states(model, y0, ts[0], ts, settings)
        return observe_flexible(model, ts, states, weights, gauges, targets)

    out = []
    for i, (run, model) in enumerate(zip(record.runs, models, strict=True)):
        settings = _settings(s, model, float(run.time[-1] - run.time[0]))
        ts = jnp.asarray(run.time)
        obs = jax.tree.map(np.asarray, simulate(model, ts, settings))
        _check_solve(
            s,
            i,
            run,
            model,
            ts[0],
            ts,
            settings,
            np.concatenate([np.ravel(v) for v in obs.values()]),
        )
        noisy = {name: _noisy(obs[name], noise, rng, axis=0) for name in channels}
        out.append(_noisy_run(run, noisy, noise))
    return out
