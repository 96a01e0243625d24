"""Figures of ``vivjax post``: range graphs of the envelopes and the fatigue life along the
riser, drawn with ``matplotlib.figure.Figure`` (pyplot's state is not touched) into
``OUTPUT stem + _plots/``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vivjax.post._post_file import ENVELOPES

#: range graphs: (file stem, coordinate, panels); in_line and cross_flow are the RMS A/D
PLOTS = (
    ("tension", "segments", ("effective_tension",)),
    (
        "bending_and_stress",
        "joints",
        ("bending_moment", "curvature", "von_mises_stress", "longitudinal_stress", "hoop_stress"),
    ),
    ("motion", "nodes", ("displacement", "cross_flow", "in_line")),
)


def write_figures(folder: Path, content: dict, title: str) -> list[Path]:
    from matplotlib.figure import Figure

    from vivjax.post._envelopes import plot_range_graph

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    coords, env = content["coords"], content["envelopes"]

    def panel(key):
        _, _, _, label, unit, scale = ENVELOPES[key]
        return dict(label=label, unit=unit, scale=scale, **env[key])

    for name, coord, panels in PLOTS:
        path = folder / f"{name}.png"
        items = [
            panel(k)
            if k in ENVELOPES
            else dict(label=f"RMS {k.replace('_', '-')} A/D", unit="1", mean=env["ad"][k])
            for k in panels
        ]
        plot_range_graph(coords[coord], items, path, title=title)
        written.append(path)
    fat = content.get("fatigue")
    if fat is not None:
        fig = Figure(figsize=(7.0, 3.6), layout="constrained")
        ax = fig.subplots()
        s = coords["joints"]
        lines = [(fat["method"], fat["out"]["life"], "C0")]
        if "dirlik" in fat:
            lines.append(("dirlik", fat["dirlik"]["life"], "C1"))
        for label, life, color in lines:
            ok = np.isfinite(life)
            if ok.any():
                ax.semilogy(s[ok], life[ok], marker=".", color=color, label=label)
        crit = fat["critical"]
        if math.isfinite(crit["life"]):
            ax.semilogy(
                [crit["arc_length"]],
                [crit["life"]],
                "v",
                color="C3",
                label=f"critical: {crit['life']:.3g} years at s = {crit['arc_length']:.4g} m",
            )
        else:
            ax.text(
                0.5, 0.5, "no fatigue damage in the window", transform=ax.transAxes, ha="center"
            )
        ax.set_xlabel("Arc length from the bottom (m)")
        ax.set_ylabel(f"Fatigue life, DFF {fat['out']['dff']:g} (years)")
        ax.grid(True, which="both", linewidth=0.4, alpha=0.6)
        if ax.lines:
            ax.legend(loc="best", fontsize="small")
        ax.set_title(
            f"{title}: curve {fat['out']['sn_curve'].decode()} "
            f"({fat['out']['sn_environment'].decode()})",
            fontsize="medium",
        )
        path = folder / "fatigue_life.png"
        fig.savefig(path, format="png", dpi=120)
        written.append(path)
    return written
