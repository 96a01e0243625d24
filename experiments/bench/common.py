"""Shared set-up of the MoorDyn comparison: the benchmark riser and the vivjax side.

The benchmark line is the seed riser of ``experiments/scr_3000m/riser.toml`` with the
physics MoorDyn also has: axial stiffness, bending stiffness, normal drag and added mass,
gravity and buoyancy, a linear seabed spring-damper, no friction, and a top end that
surges harmonically. Switched off for parity: the current (MoorDyn's current input is a
grid file; both codes run in still water), internal pressure (MoorDyn's strain follows the
effective tension, vivjax's the wall tension) and the internal flow. The contents stay: their
mass is folded into MoorDyn's mass per length.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import yaml  # noqa: E402

from vivjax import build_model, initial_positions, parse_config  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SEED = ROOT / "experiments" / "scr_3000m" / "riser.toml"

SURGE_AMPLITUDE = 10.0  # m
SURGE_PERIOD = 20.0  # s
SURGE_RAMP = 20.0  # s


#: the element damping of the benchmark line; the damped deck (``damped.py``) sets
#: ``axial_damping_ratio = 1.0``, critical damping of the highest axial mode (MoorDyn's BA = -1)
AXIAL_DAMPING_RATIO = 0.15
DAMPED_AXIAL_DAMPING_RATIO = 1.0


def bench_data(
    n_segments: int = 50,
    current_speed: float = 0.0,
    cd: float | None = None,
    surge: bool = True,
    axial_damping_ratio: float = AXIAL_DAMPING_RATIO,
) -> dict:
    """The benchmark riser as a config dict (see the module docstring)."""
    data = tomllib.loads(SEED.read_text())
    data.pop("statics", None)
    data["riser"]["segments"] = int(n_segments)
    fl = data["riser"]["internal_fluid"]
    fl["flow_rate"] = 0.0
    fl["pressure_bottom"] = 0.0
    fl["pressure_top"] = 0.0
    cur = data["environment"]["current"]
    if current_speed == 0.0:
        data["environment"]["current"] = {"profile": "none"}
    else:
        cur.update(profile="uniform", surface_speed=float(current_speed))
        cur.pop("zero_depth", None)
    # the structural damping of the benchmark line: element dampers only (the seed's modal
    # damping matrix is left out: MoorDyn has none)
    data["riser"].pop("damping", None)
    data["riser"]["axial_damping_ratio"] = float(axial_damping_ratio)
    data["riser"]["bending_damping_ratio"] = 5.0e-4
    # the hydrodynamics are fixed here, not taken from the seed (which other work changes):
    # constant coefficients as in MoorDyn, no lift, no fluctuating drag
    data["hydrodynamics"] = {
        "drag_normal": 1.0 if cd is None else float(cd),
        "drag_tangential": 0.0,
        "added_mass_normal": 1.0,
        "lift": 0.0,
        "fluctuating_drag": 0.0,
        "lift_model": {"model": "none"},
    }
    if surge:
        data["riser"]["top"]["motion"] = {
            "amplitude": [SURGE_AMPLITUDE, 0.0, 0.0],
            "period": SURGE_PERIOD,
            "phase_deg": [0.0, 0.0, 0.0],
            "ramp": SURGE_RAMP,
        }
    return data


def bench_config(**kw):
    return parse_config(yaml.safe_dump(bench_data(**kw)), "yaml", base_dir=SEED.parent)


def line_properties(data: dict) -> dict:
    """What MoorDyn needs, computed as :mod:`vivjax._io.build` does, from a validated config's
    ``data`` (defaults filled in). MoorDyn's BA (N s) is vivjax's axial damping
    coefficient zeta l0 sqrt(EA m); MoorDyn has no bending damping."""
    import numpy as np

    r = data["riser"]
    env = data["environment"]
    hyd = data["hydrodynamics"]
    od, idm = r["outer_diameter"], r["inner_diameter"]
    wall = 0.25 * np.pi * (od**2 - idm**2)
    inertia = np.pi / 64.0 * (od**4 - idm**4)
    contents = r["internal_fluid"]["density"] * 0.25 * np.pi * idm**2
    sb = env["seabed"]
    out = dict(
        diameter=od,
        mass_per_length=r["density"] * wall + contents,
        ea=r["youngs_modulus"] * wall,
        ei=r["youngs_modulus"] * inertia,
        ba=r["axial_damping_ratio"]
        * (r["length"] / r["segments"])
        * np.sqrt(r["youngs_modulus"] * wall * (r["density"] * wall + contents)),
        bending_damping_ratio=r["bending_damping_ratio"],
        cd=float(hyd["drag_normal"]),
        ca=float(hyd["added_mass_normal"]),
        cdt=float(hyd["drag_tangential"]),
        length=r["length"],
        segments=r["segments"],
        bottom=list(r["bottom"]["position"]),
        top=list(r["top"]["position"]),
        depth=env["water_depth"],
        rho=env["water_density"],
        g=env["gravity"],
        # vivjax: N/m per m of contact length; MoorDyn: Pa/m times the diameter
        kbot=sb["stiffness"] / od,
        cbot=sb["damping"] / od,
    )
    return {k: float(v) if isinstance(v, float | np.floating) else v for k, v in out.items()}


def surge_kinematics(t):
    """Top surge displacement, velocity and acceleration (the vivjax HarmonicMotion law)."""
    import numpy as np

    t = np.asarray(t, dtype=float)
    w = 2.0 * np.pi / SURGE_PERIOD
    x = np.clip(t / SURGE_RAMP, 0.0, 1.0)
    ramp = 0.5 * (1.0 - np.cos(np.pi * x))
    inside = (t > 0) & (t < SURGE_RAMP)
    dramp = np.where(inside, 0.5 * np.pi / SURGE_RAMP * np.sin(np.pi * x), 0.0)
    ddramp = np.where(inside, 0.5 * (np.pi / SURGE_RAMP) ** 2 * np.cos(np.pi * x), 0.0)
    s, c = np.sin(w * t), np.cos(w * t)
    a = SURGE_AMPLITUDE
    d = a * ramp * s
    v = a * (dramp * s + ramp * w * c)
    acc = a * (ddramp * s + 2 * dramp * w * c - ramp * w * w * s)
    return d, v, acc


def vivjax_model(**kw):
    cfg = bench_config(**kw)
    model, settings = build_model(cfg)
    return cfg, model, settings, initial_positions(cfg)


def machine_load() -> list[float]:
    return list(os.getloadavg())
