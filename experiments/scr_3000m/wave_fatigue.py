"""Wave fatigue of the sea-state example over its scatter diagram, and the figure.

    python experiments/scr_3000m/wave_fatigue.py [--out experiments/scr_3000m/out] [--run]

With ``--run`` it runs, in ``--out``: ``vivjax sweep sweep_waves.toml`` (one run of
``riser_waves.toml`` per cell of ``scatter.csv``, each result in ``waves.sweep_cases/``),
``vivjax post`` with ``fatigue_waves.toml`` (the cells weighted by their probabilities),
and the same model in a calm sea (Hs = 0.01 m, so that the vessel barely moves: the current's
VIV alone) post-processed with the same S-N settings. Without ``--run`` it reads the files
already there. It prints the critical locations and lives and draws
``figures/wave_fatigue_life.png``: the life along the riser from the scatter diagram, from
each cell as if it acted all year, and from the calm sea.
"""

import argparse
import subprocess
import sys
import tomllib
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent


def vivjax(*args: str) -> str:
    p = subprocess.run(
        [sys.executable, "-c", "import sys; from vivjax.cli import main; sys.exit(main())", *args],
        capture_output=True,
        text=True,
    )
    if p.returncode != 0:
        sys.exit(p.stderr)
    return p.stdout


def run(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    print(
        vivjax(
            "sweep",
            str(HERE / "sweep_waves.toml"),
            "-o",
            str(out / "waves.sweep.h5"),
            "--no-progress",
            "--no-plots",
        )
    )
    cases = out / "waves.sweep_cases"
    fatigue = (HERE / "fatigue_waves.toml").read_text()
    fatigue = fatigue.replace('scatter = "scatter.csv"', f'scatter = "{HERE / "scatter.csv"}"')
    fatigue = fatigue.replace(
        'scatter_results = "out/waves.sweep_cases"', f'scatter_results = "{cases}"'
    )
    (out / "fatigue_waves.toml").write_text(fatigue)
    print(
        vivjax(
            "post",
            str(cases / "case_0000.h5"),
            "--fatigue",
            str(out / "fatigue_waves.toml"),
            "-o",
            str(out / "waves.post.h5"),
            "--no-plots",
        )
    )
    calm = (HERE / "riser_waves.toml").read_text()
    calm = calm.replace("significant_height = 2.5 ", "significant_height = 0.01 ")
    calm = calm.replace('"vessel_raos.csv"', f'"{HERE / "vessel_raos.csv"}"')
    (out / "calm.toml").write_text(calm)
    print(vivjax("run", str(out / "calm.toml"), "-o", str(out / "calm.h5"), "--no-progress"))
    lines = [x for x in fatigue.splitlines() if not x.startswith("scatter")]
    (out / "calm_fatigue.toml").write_text("\n".join(lines) + "\n")
    print(
        vivjax(
            "post",
            str(out / "calm.h5"),
            "--fatigue",
            str(out / "calm_fatigue.toml"),
            "-o",
            str(out / "calm.post.h5"),
            "--no-plots",
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default=str(HERE / "out"))
    parser.add_argument("--run", action="store_true")
    args = parser.parse_args()
    out = Path(args.out)
    if args.run:
        run(out)
    dff = tomllib.loads((HERE / "fatigue_waves.toml").read_text())["fatigue"][
        "design_fatigue_factor"
    ]
    with h5py.File(out / "waves.post.h5", "r") as f:
        s = f["fatigue/arc_length"][...]
        life = f["fatigue/life"][...]
        cell = f["fatigue/case_damage_per_year"][...]  # (cells, joints, points)
        prob = f["load_cases/probability"][...]
        names = [str(x) for x in np.atleast_1d(f["load_cases"].attrs["name"])]
        crit = (float(f["fatigue/critical_arc_length"][()]), float(f["fatigue/critical_life"][()]))
    with h5py.File(out / "calm.post.h5", "r") as f:
        calm = f["fatigue/life"][...]
        calm_crit = (
            float(f["fatigue/critical_arc_length"][()]),
            float(f["fatigue/critical_life"][()]),
        )
    cell_life = 1.0 / (dff * cell.max(axis=-1))
    print(
        f"scatter diagram: critical joint {crit[0]:g} m from the bottom, life {crit[1]:.4g} years"
    )
    for k, name in enumerate(names):
        j = int(np.argmin(cell_life[k]))
        share = prob[k] * cell[k].max(-1)[j] / (prob * cell.max(-1)[:, j]).sum()
        print(
            f"  cell {k} ({name}, P = {prob[k]:g}): life all year {cell_life[k].min():.4g} "
            f"years at {s[j]:g} m; share of the damage at the first joint {share:.3g}"
        )
    print(
        f"first joint (touchdown end, {s[0]:g} m): scatter life {life[0]:.4g} years, "
        f"calm sea {calm[0]:.4g} years"
    )
    print(f"calm sea: critical joint {calm_crit[0]:g} m, life {calm_crit[1]:.4g} years")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.semilogy(s, life, "k-o", ms=3, lw=2, label="scatter diagram (probability-weighted)")
    for k, name in enumerate(names):
        ax.semilogy(s, cell_life[k], lw=1, alpha=0.8, label=f"{name} all year (P = {prob[k]:g})")
    ax.semilogy(s, calm, "b--", lw=1.5, label="calm sea: the current's VIV alone")
    ax.set_xlabel("arc length from the bottom (m)")
    ax.set_ylabel(f"fatigue life, DFF {dff:g} (years)")
    ax.set_title("Sea-state example: 60 s windows, 30 segments (not a design life)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = HERE / "figures" / "wave_fatigue_life.png"
    fig.savefig(path, dpi=120)
    print(f"figure written to {path}")


if __name__ == "__main__":
    main()
