"""Free-vibration response curves of a spring-mounted rigid cylinder with the wake oscillator.

Runs the sweep of ``cylinder_wake_oscillator.toml`` (41 reduced velocities U_r = 2 .. 12)
for the mass ratios m* = 2, 10 and 250, rescaling mass, springs and dampers so that
f_n = 1 Hz in still water (added mass included) and the structural damping ratio stays
0.003 (the file's comments give the formulas). Writes ``out/cylinder_m*.sweep.h5``,
``figures/cylinder_response.png`` (largest A/D and f / f_n against U_r, f_n from the
sweep file's ``natural_frequency_cf``) and ``figures/cylinder_summary.json``.

    python experiments/sweeps/run_cylinder.py [--workers N] [--duration S]
"""

from __future__ import annotations

import argparse
import json
import math
import time
import tomllib
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import h5py  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from vivjax import dict_to_toml  # noqa: E402
from vivjax.sweep import parse_sweep, run_sweep  # noqa: E402

HERE = Path(__file__).resolve().parent
TEMPLATE = HERE / "cylinder_wake_oscillator.toml"
MASS_RATIOS = (2.0, 10.0, 250.0)
#: a finer grid over the lock-in of the highest mass ratio: U_r 4.7 .. 5.5 in steps of 0.025
FINE = {"label": "250 fine", "mass_ratio": 250.0, "speeds": (0.47, 0.55, 33)}
F_N = 1.0  # Hz, still water with added mass
ZETA = 0.003  # structural damping ratio (in vacuum)
STIFF = 100.0  # in-line and axial springs, in units of the cross-flow spring


def sweep_text(mass_ratio: float, duration: float | None = None, speeds=None) -> str:
    """The template sweep with the cylinder of mass ratio ``mass_ratio`` (and the current
    speeds ``speeds = (start, stop, num)`` instead of the template's)."""
    data = tomllib.loads(TEMPLATE.read_text())
    if speeds is not None:
        start, stop, num = speeds
        data["sweep"]["parameters"][0]["range"] = {"start": start, "stop": stop, "num": num}
    model = data["sweep"]["model"]
    riser = model["riser"]
    rho = model["environment"]["water_density"]
    d, length = riser["outer_diameter"], riser["length"]
    displaced = rho * math.pi * d**2 / 4.0  # kg/m
    m = mass_ratio * displaced
    added = model["hydrodynamics"]["added_mass_normal"] * displaced
    k = (2.0 * math.pi * F_N) ** 2 * (m + added) * length
    c = 2.0 * ZETA * math.sqrt(k * m * length)
    riser["mass_per_length"] = m
    riser["axial_stiffness"] = STIFF * k * length
    for support in riser["supports"]:
        support["stiffness"] = [0.5 * STIFF * k, 0.5 * k, 0.5 * STIFF * k]
        support["damping"] = [0.0, 0.5 * c, 0.0]
    if duration is not None:
        model["simulation"]["duration"] = duration
        data["sweep"]["responses"]["window"] = [2.0 * duration / 3.0, duration]
    return dict_to_toml(data)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=None, help="Dask worker processes")
    p.add_argument("--duration", type=float, default=None, help="override 300 s")
    args = p.parse_args()
    out, figures = HERE / "out", HERE / "figures"
    out.mkdir(exist_ok=True)
    figures.mkdir(exist_ok=True)
    curves, summary = {}, {"f_n_target_hz": F_N, "damping_ratio": ZETA, "cases": {}}
    runs = [(f"{ms:g}", ms, None) for ms in MASS_RATIOS]
    runs.append((FINE["label"], FINE["mass_ratio"], FINE["speeds"]))
    for label, ms, speeds in runs:
        text = sweep_text(ms, args.duration, speeds)
        sweep = parse_sweep(text, "toml", out, f"cylinder m* = {label}")
        path = out / f"cylinder_m{label.replace(' ', '_')}.sweep.h5"
        start = time.perf_counter()
        run_sweep(sweep, path, workers=args.workers)
        wall = time.perf_counter() - start
        with h5py.File(path, "r") as f:
            u = f["environment.current.surface_speed"][...]
            f_n = float(f["natural_frequency_cf"][()])
            max_ad = np.nanmax(f["max_ad_cf"][...], axis=-1)
            rms_ad = np.nanmax(f["rms_ad_cf"][...], axis=-1)
            freq = f["dominant_frequency"][...]
            ok = f["case_ok"][...]
        ur = u / (f_n * sweep.base.data["riser"]["outer_diameter"])
        ratio = freq / f_n
        locked = (np.abs(ratio - 1.0) < 0.05) & (max_ad > 0.2 * np.nanmax(max_ad))
        k = int(np.nanargmax(max_ad))
        curves[label] = (ur, max_ad, ratio)
        summary["cases"][label] = {
            "natural_frequency_cf_hz": f_n,
            "peak_max_ad": float(max_ad[k]),
            "peak_sqrt2_rms_ad": float(math.sqrt(2.0) * rms_ad[k]),
            "peak_reduced_velocity": float(ur[k]),
            "frequency_ratio_at_peak": float(ratio[k]),
            "lock_in_reduced_velocity": (
                [float(ur[locked].min()), float(ur[locked].max())] if locked.any() else None
            ),
            "failed_cases": int(np.sum(ok != 1)),
            "wall_s": wall,
        }
        lock = summary["cases"][label]["lock_in_reduced_velocity"]
        print(
            f"m* = {label}: f_n = {f_n:.4f} Hz, peak A/D {max_ad[k]:.4f} at U_r = "
            f"{ur[k]:.3f} (f/f_n {ratio[k]:.3f}), lock-in (|f/f_n - 1| < 0.05) U_r {lock}, "
            f"{wall:.0f} s",
            flush=True,
        )
    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for i, (label, (ur, ad, ratio)) in enumerate(curves.items()):
        style = (
            dict(ms=2, lw=0.8, color="C2") if label == FINE["label"] else dict(ms=3, color=f"C{i}")
        )
        ax1.plot(ur, ad, "-o", label=f"m* = {label}", **style)
        ax2.plot(ur, ratio, "-o", label=f"m* = {label}", **style)
    ur_all = np.concatenate([c[0] for c in curves.values()])
    line = np.array([ur_all.min(), ur_all.max()])
    ax2.plot(line, 0.2 * line, ":", color="0.4", label="St U_r (St = 0.2)")
    ax1.set_ylabel("largest cross-flow A/D over the window")
    ax2.set_ylabel("f / f_n")
    for ax in (ax1, ax2):
        ax.set_xlabel("U_r = U / (f_n D)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("spring-mounted cylinder, wake oscillator (A = 12, eps = 0.3, CL0 = 0.3)")
    fig.savefig(figures / "cylinder_response.png", dpi=120)
    (figures / "cylinder_summary.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
