"""PNG response curves of a finished sweep file, with ``matplotlib.figure.Figure`` only.

For each swept key, ``<key>.png``: the responses against the key's values (the largest
over the riser of each per-node, per-segment or per-joint response; the force coefficients
at the segment of the fastest normal current, their mean where the file lacks
``normal_current_speed``), one line per combination of the other keys' values in a product
sweep (at most six, evenly picked).
When the key is a current speed (``environment.current.surface_speed`` or an entry of
``environment.current.speeds``), also ``<key>_reduced_velocity.png``: A/D and f / f_n
against the reduced velocity U_r = U / (f_n D) (U the swept speed, D the base case's
outer diameter, f_n the file's ``natural_frequency_cf``), with the Reynolds number
Re = U D / nu on the top axis and the Strouhal line f / f_n = St U_r where St is a number.

Reads the file through :func:`vivjax.sweep._output.read_sweep`. May import :mod:`vivjax._io`.
"""

from __future__ import annotations

import itertools
import re
import warnings
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from vivjax.sweep._output import read_sweep

CURRENT_KEYS = ("environment.current.surface_speed", "environment.current.speeds")

PANELS = (
    ("A/D cross-flow", (("rms_ad_cf", "RMS"), ("max_ad_cf", "max")), 1.0),
    ("A/D in-line", (("rms_ad_il", "RMS"), ("max_ad_il", "max")), 1.0),
    ("dominant frequency (Hz)", (("dominant_frequency", ""),), 1.0),
    ("force coefficients, fastest current", (("mean_cd", "mean C_D"), ("rms_cl", "RMS C_L")), 1.0),
    ("max effective tension (kN)", (("max_effective_tension", ""),), 1e-3),
    ("max tensile stress (MPa)", (("max_tensile_stress", ""),), 1e-6),
    ("max bending moment (kN m)", (("max_bending_moment", ""),), 1e-3),
)


def _scalar(name: str, data: np.ndarray, n_case_dims: int, speed=None) -> np.ndarray:
    """One number per case: a force coefficient at the segment of the fastest normal
    current (``speed``; the mean over the riser without it), anything else its largest
    value along the riser."""
    axes = tuple(range(n_case_dims, data.ndim))
    if not axes:
        return data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows stay NaN
        if name.startswith(("mean_c", "rms_c")):
            if speed is not None:
                k = np.argmax(np.nan_to_num(speed, nan=-1.0), axis=-1)[..., None]
                return np.take_along_axis(data, k, axis=-1)[..., 0]
            return np.nanmean(data, axis=axes)
        return np.nanmax(data, axis=axes)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def _lines(shape, axis: int, limit: int = 6):
    """Index tuples (with a slice on ``axis``) for at most ``limit`` curves."""
    others = [range(n) if i != axis else [slice(None)] for i, n in enumerate(shape)]
    combos = list(itertools.product(*others))
    if len(combos) > limit:
        pick = np.unique(np.linspace(0, len(combos) - 1, limit).round().astype(int))
        combos = [combos[i] for i in pick]
    return combos


def plot_sweep(path: str | Path, folder: str | Path) -> list[Path]:
    """Write the response curves of the sweep file ``path`` into ``folder``; their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    result = read_sweep(path)
    combine, base, ok = result.combine, result.base_data(), result.case_ok
    responses = {n: result.responses[n] for n, _, _ in _panel_names() if n in result.responses}
    speed = result.responses.get("normal_current_speed")
    names, coords = list(result.parameters), result.parameters
    f_n = result.natural_frequency_cf
    n_dims = ok.ndim
    scalars = {}
    for name, data in responses.items():
        s = _scalar(name, data, n_dims, speed)
        scalars[name] = np.where(ok == 1, s, np.nan)
    diameter = float(base["riser"]["outer_diameter"])
    viscosity = float(base["environment"]["kinematic_viscosity"])
    strouhal = base["hydrodynamics"]["strouhal"]
    for axis, name in enumerate(names):
        x = coords[name]
        curves = _curves(x, axis, combine, ok.shape, names, coords)
        written.append(_figure(folder / f"{_safe(name)}.png", name, curves, scalars))
        key = name.split("[")[0]
        if key in CURRENT_KEYS and np.isfinite(f_n) and f_n > 0:
            ur = 1.0 / (f_n * diameter)
            written.append(
                _reduced_velocity(
                    folder / f"{_safe(name)}_reduced_velocity.png",
                    curves,
                    scalars,
                    ur,
                    f_n,
                    diameter,
                    viscosity,
                    strouhal,
                )
            )
    return written


def _panel_names():
    for title, items, scale in PANELS:
        for name, _ in items:
            yield name, title, scale


def _curves(x, axis, combine, shape, names, coords):
    """(label, x values, index) per curve; the index selects cases in responses."""
    if combine == "zip":
        order = np.argsort(x, kind="stable")
        return [("", x[order], (order,))]
    out = []
    for idx in _lines(shape, axis):
        label = ", ".join(
            f"{names[i]} = {coords[names[i]][j]:g}" for i, j in enumerate(idx) if i != axis
        )
        out.append((label, x, idx))
    return out


def _figure(path: Path, name: str, curves, scalars) -> Path:
    panels = [(t, [(n, lab) for n, lab in items if n in scalars], s) for t, items, s in PANELS]
    panels = [p for p in panels if p[1]]
    cols = min(4, len(panels))
    rows = -(-len(panels) // cols)
    fig = Figure(figsize=(4.0 * cols, 3.2 * rows), layout="constrained")
    for k, (title, items, unit) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1)
        for c, (label, x, idx) in enumerate(curves):
            for style, (resp, what) in zip(("-o", "--s"), items, strict=False):
                y = scalars[resp][idx] * unit
                text = ", ".join(t for t in (what, label) if t)
                ax.plot(x, y, style, ms=3, color=f"C{c}", label=text or None)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(name, fontsize=8)
        ax.grid(alpha=0.3)
        if k == 0 and (len(curves) > 1 or len(items) > 1):
            ax.legend(fontsize=6)
    fig.savefig(path, dpi=110)
    return path


def _reduced_velocity(path, curves, scalars, ur, f_n, diameter, viscosity, strouhal) -> Path:
    fig = Figure(figsize=(9.0, 3.6), layout="constrained")
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for c, (label, x, idx) in enumerate(curves):
        u_r = x * ur
        for resp, style, what in (("rms_ad_cf", "-o", "RMS"), ("max_ad_cf", "--s", "max")):
            if resp in scalars:
                text = ", ".join(t for t in (what, label) if t)
                ax1.plot(u_r, scalars[resp][idx], style, ms=3, color=f"C{c}", label=text)
        if "dominant_frequency" in scalars:
            ax2.plot(
                u_r,
                scalars["dominant_frequency"][idx] / f_n,
                "-o",
                ms=3,
                color=f"C{c}",
                label=label or None,
            )
    if isinstance(strouhal, float):
        lim = np.array(ax2.get_xlim())
        ax2.plot(lim, strouhal * lim, ":", color="0.4", label=f"St U_r (St = {strouhal:g})")
    ax1.set_ylabel("A/D cross-flow")
    ax2.set_ylabel("f / f_n")
    for ax in (ax1, ax2):
        ax.set_xlabel(f"U_r = U / (f_n D)   (f_n = {f_n:.4g} Hz, D = {diameter:g} m)")
        ax.grid(alpha=0.3)
        top = ax.secondary_xaxis(
            "top",
            functions=(
                lambda u: u * f_n * diameter**2 / viscosity,
                lambda re: re * viscosity / (f_n * diameter**2),
            ),
        )
        top.set_xlabel("Re = U D / nu", fontsize=8)
        if ax.get_legend_handles_labels()[1]:
            ax.legend(fontsize=6)
    fig.savefig(path, dpi=110)
    return path
