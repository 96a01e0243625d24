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

The module holds the entry points (:func:`synthesize_record`, :func:`write_synthetic_record`)
and re-exports its parts: the schema (:mod:`~vivjax.calibration._synth_schema`), the rules
between keys, the checks and the loader of a synth config
(:mod:`~vivjax.calibration._synth_config`), the noise (:mod:`~vivjax.calibration._synth_noise`)
and the simulated runs of each record kind (:mod:`~vivjax.calibration._synth_runs`).

Imports :mod:`vivjax._io`, :mod:`vivjax._solvers.simulate` and, of the calibration package,
setups, losses and config (through its parts).
"""

from __future__ import annotations

import math
import os

import numpy as np

from vivjax._io.files import claim_output, named_files
from vivjax._io.records import ModelInfo, Record, Run, write_record
from vivjax._precision import require_x64
from vivjax.calibration._config import CalibrationConfigError
from vivjax.calibration._setups import flexible_riser_model, rigid_cylinder_model, set_lift_modes
from vivjax.calibration._synth_config import current_profile as current_profile
from vivjax.calibration._synth_config import load_synth_config as load_synth_config
from vivjax.calibration._synth_config import validate_synth_table as validate_synth_table
from vivjax.calibration._synth_runs import (
    _coefficient_models,
    _simulate_flexible,
    _simulate_rigid,
    _split_inline_tables,
)
from vivjax.calibration._synth_schema import DEFAULT_CHANNELS as DEFAULT_CHANNELS
from vivjax.calibration._synth_schema import HYDRODYNAMICS_SCHEMA as HYDRODYNAMICS_SCHEMA
from vivjax.calibration._synth_schema import INLINE_TABLE_SCHEMA as INLINE_TABLE_SCHEMA
from vivjax.calibration._synth_schema import KINDS as KINDS
from vivjax.calibration._synth_schema import MODEL_SCHEMA as MODEL_SCHEMA
from vivjax.calibration._synth_schema import RUN_SCHEMA as RUN_SCHEMA
from vivjax.calibration._synth_schema import SCHEMA as SCHEMA
from vivjax.calibration._synth_schema import TABLE_SCHEMA as TABLE_SCHEMA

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
