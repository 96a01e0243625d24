"""Forced -> free: the free-vibration response curve predicted from the forced campaign's
fitted tables, against the one from the truth tables.

    python calibration/rigid_cylinder/predict_free.py [--fitted FILE] [--step 0.25] [--out DIR]

The spring-mounted cylinder of :func:`vivjax.calibration._prediction.free_response_curve`
(D = 0.325 m as in the forced campaign, m* = 2.5, zeta = 0.005, f_n = 0.5 Hz in still
water at Ca = 1, CD = 1.2, CL = 0.3, St = 0.2 as the campaign knew them) is run from rest
at each reduced velocity U_r = 3 to 12 three times:

- ``truth``: the campaign's truth, the built-in ``synthetic`` Ce and truth_ca_response.h5;
- ``fitted``: Ce and Ca of the forced fit on its 4 x 7 grid: ``--fitted``, by default
  reference_fit_forced_response.h5 (the output of ``run_campaign.py --case
  forced_response``, kept in the repository; that command writes fitted_forced_response.h5);
- ``truth on the grid``: the truth sampled at the nodes of that grid and interpolated as
  the fitted tables are: the best any fit on that grid can do.

First it prints the error of each fitted grid value against the truth, in % of the truth,
with its standard deviation from the fit's covariance (rows A/D, columns f D / U). Then
the peak A/D, its U_r, f / f_n there and the lock-in range (A/D at least half its peak) of
each prediction, and their differences from the truth's; it writes
``free_prediction.png`` (A/D and f / f_n against U_r) to ``--out`` (the figure of the
README and docs/calibration.md is ``--out calibration/rigid_cylinder/figures``).
"""

import argparse
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from vivjax import CoefficientTable, excitation_table, load_table, save_tables  # noqa: E402
from vivjax.calibration import free_response_curve, lock_in_range  # noqa: E402

HERE = Path(__file__).resolve().parent
REFERENCE_FIT = HERE / "reference_fit_forced_response.h5"


def truth_on_grid(fitted_file: Path, path: Path) -> Path:
    """The truth Ce and Ca sampled at the nodes of the tables of ``fitted_file``, written to
    ``path``."""
    fitted = load_table(fitted_file, "lift")
    re, amp, freq = (np.asarray(g) for g in fitted.grids)
    a, f = np.meshgrid(amp, freq, indexing="ij")
    at_re = np.full_like(a, re[0])
    ce = np.asarray(excitation_table("synthetic")(at_re, amplitude_ratio=a, frequency_ratio=f))
    ca_truth = load_table(HERE / "truth_ca_response.h5", "added_mass_normal")
    ca = np.asarray(ca_truth(at_re, amplitude_ratio=a, frequency_ratio=f))
    axes = ("reynolds", "amplitude_ratio", "frequency_ratio")
    source = f"the truth tables sampled at the nodes of {fitted_file.name}"
    tables = {
        "lift": CoefficientTable(axes, (re, amp, freq), ce[None], source, "lift"),
        "added_mass_normal": CoefficientTable(
            axes, (re, amp, freq), ca[None], source, "added_mass_normal"
        ),
    }
    save_tables(path, tables)
    return path


def fit_errors(fitted_file: Path) -> None:
    """The fitted Ce and Ca against the truth at each grid point (module docstring)."""
    import h5py

    for key, label in (("lift", "Ce"), ("added_mass_normal", "Ca")):
        fitted = load_table(fitted_file, key)
        re, amp, freq = (np.asarray(g) for g in fitted.grids)
        a, f = np.meshgrid(amp, freq, indexing="ij")
        at = dict(amplitude_ratio=a, frequency_ratio=f)
        if key == "lift":
            truth = np.asarray(excitation_table("synthetic")(np.full_like(a, re[0]), **at))
        else:
            table = load_table(HERE / "truth_ca_response.h5", key)
            truth = np.asarray(table(np.full_like(a, re[0]), **at))
        with h5py.File(fitted_file, "r") as h:
            sd = np.sqrt(np.diag(h[f"{key}/covariance"][()])).reshape(a.shape)
        err = 100 * np.abs(np.asarray(fitted.values)[0] - truth) / np.abs(truth)
        print(f"| {label} | " + " | ".join(f"{x:.2f}" for x in freq) + " |")
        print("|---" * (len(freq) + 1) + "|")
        for i, row in enumerate(amp):
            cells = [
                f"{e:.2f} ({100 * s / abs(t):.2g})"
                for e, s, t in zip(err[i], sd[i], truth[i], strict=True)
            ]
            print(f"| {row:g} | " + " | ".join(cells) + " |")
        print()


def summary(curve) -> dict:
    a = curve.amplitude_ratio
    k = int(np.nanargmax(a))
    start, end = lock_in_range(curve)
    return {
        "peak": float(a[k]),
        "at": float(curve.reduced_velocity[k]),
        "f_ratio": float(curve.frequency_ratio[k]),
        "start": start,
        "end": end,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--fitted", default=str(REFERENCE_FIT), help="fitted-table file of the forced fit"
    )
    p.add_argument("--step", type=float, default=0.25, help="U_r step (default 0.25)")
    p.add_argument("--out", default="predict_free", help="folder of the figure (created)")
    args = p.parse_args()
    fitted_file = Path(args.fitted).resolve()
    fit_errors(fitted_file)
    ur = np.round(np.arange(3.0, 12.0 + 1e-9, args.step), 10)
    with tempfile.TemporaryDirectory() as tmp:
        grid = truth_on_grid(fitted_file, Path(tmp) / "truth_on_grid.h5")
        sets = {
            "truth": dict(excitation="synthetic", added_mass="truth_ca_response.h5"),
            "fitted": dict(excitation=str(fitted_file), added_mass=str(fitted_file)),
            "truth on the grid": dict(excitation=str(grid), added_mass=str(grid)),
        }
        curves = {}
        for name, tables in sets.items():
            start = time.perf_counter()
            curves[name] = free_response_curve(ur, base_dir=HERE, **tables)
            print(f"{name}: {len(ur)} cases in {time.perf_counter() - start:.1f} s")
    rows = {name: summary(c) for name, c in curves.items()}
    truth = rows["truth"]
    print(f"{'tables':18s} {'peak A/D':>9s} {'at U_r':>7s} {'f/f_n':>6s} {'lock-in U_r':>14s}")
    for name, r in rows.items():
        print(
            f"{name:18s} {r['peak']:9.4f} {r['at']:7.2f} {r['f_ratio']:6.3f} "
            f"{r['start']:6.3f}-{r['end']:6.3f}"
        )
    for name in ("fitted", "truth on the grid"):
        r = rows[name]
        diffs = [100 * (r[k] / truth[k] - 1) for k in ("peak", "start", "end")]
        print(
            f"{name} against truth: peak A/D {diffs[0]:+.2f} %, lock-in start "
            f"{diffs[1]:+.2f} %, end {diffs[2]:+.2f} %"
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(curves, out / "free_prediction.png")
    print(f"figure written to {out / 'free_prediction.png'}")
    return 0


def plot(curves: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    styles = {
        "truth": ("k", "-", "o"),
        "fitted": ("C0", "--", "s"),
        "truth on the grid": ("C1", ":", "^"),
    }
    for name, c in curves.items():
        color, ls, marker = styles[name]
        style = dict(ls=ls, marker=marker, ms=3, color=color, label=name)
        ax1.plot(c.reduced_velocity, c.amplitude_ratio, **style)
        ax2.plot(c.reduced_velocity, c.frequency_ratio, **style)
    ax1.set_ylabel("A/D = sqrt(2) RMS(y) / D")
    ax2.set_ylabel("f / f_n")
    ax2.set_xlabel("U_r = U / (f_n D)")
    ax1.legend()
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle("Spring-mounted cylinder (m* = 2.5, zeta = 0.005): forced-campaign tables")
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    raise SystemExit(main())
