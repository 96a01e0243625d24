# ruff: noqa: E501
"""Accuracy parity of vivjax against MoorDyn (and MoorPy for statics) on the benchmark riser.

Statics: the support force at the top (vivjax ``reaction_top``, MoorDyn minus the coupled
point's force, MoorPy minus the line's end force ``fB``) and the node positions.
Dynamics: the top reaction under the ramped harmonic surge (10 m, 20 s), sampled every
0.1 s, MoorDyn's end force corrected by the end node's inertia (see :mod:`moordyn_case`).
"""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from common import line_properties, vivjax_model
from moordyn_case import MoorDynCase, write_input

from vivjax import (
    batched_dynamic_results,
    initial_state,
    solve_dynamics,
    solve_statics,
    static_results,
)


def vivjax_statics(n_segments: int):
    cfg, model, settings, r0 = vivjax_model(n_segments=n_segments)
    t = time.perf_counter()
    st = solve_statics(model, r0, tolerance=1e-10)
    wall = time.perf_counter() - t
    res = static_results(model, jnp.asarray(st.position))
    return cfg, model, st.position, np.asarray(res["reaction_top"]), wall


def moorpy_statics(data: dict, workdir):
    """MoorPy's quasi-static catenary from the same MoorDyn input file (no bending)."""
    try:
        import moorpy as mp
    except ImportError:
        return None
    from pathlib import Path

    path = write_input(Path(workdir) / "moorpy_riser.dat", line_properties(data), 0.01)
    ms = mp.System(file=str(path))
    ms.initialize()
    ms.solveEquilibrium()
    line = ms.lineList[0]
    xs, ys, zs, _ = line.getLineCoords(0.0)
    return dict(reaction_top=-np.asarray(line.fB), position=np.stack([xs, ys, zs], axis=-1))


def statics_parity(n_segments: int = 50, moorpy: bool = True) -> dict:
    cfg, model, r_vj, react_vj, wall_vj = vivjax_statics(n_segments)
    md = MoorDynCase(n_segments, tscheme="RK4")
    r_md = md.node_positions()
    react_md = md.top_reaction([0.0, 0.0, 0.0])
    fairten = md.fair_tension()
    out = dict(
        segments=n_segments,
        vivjax_reaction_top=react_vj.tolist(),
        moordyn_reaction_top=react_md.tolist(),
        moordyn_fairten=fairten,
        rel_diff_tension_vs_moordyn=float(np.linalg.norm(react_vj) / np.linalg.norm(react_md) - 1),
        rel_diff_horizontal_vs_moordyn=float(react_vj[0] / react_md[0] - 1),
        rel_diff_vertical_vs_moordyn=float(react_vj[2] / react_md[2] - 1),
        fairten_deficit=float(fairten / np.linalg.norm(react_md) - 1),
        max_node_distance_vs_moordyn=float(np.max(np.linalg.norm(r_vj - r_md, axis=-1))),
        vivjax_statics_time=wall_vj,
        moordyn_statics_time=md.statics_time,
    )
    md.close()
    if moorpy:
        mp_res = moorpy_statics(bench_data_for(n_segments), md.workdir)
        if mp_res is not None:
            rm = mp_res["reaction_top"]
            out["moorpy_reaction_top"] = rm.tolist()
            out["rel_diff_tension_vs_moorpy"] = float(
                np.linalg.norm(react_vj) / np.linalg.norm(rm) - 1
            )
            out["rel_diff_tension_moordyn_vs_moorpy"] = float(
                np.linalg.norm(react_md) / np.linalg.norm(rm) - 1
            )
            if mp_res["position"].shape == r_vj.shape:
                out["max_node_distance_vs_moorpy"] = float(
                    np.max(np.linalg.norm(r_vj - mp_res["position"], axis=-1))
                )
                out["max_node_distance_moordyn_vs_moorpy"] = float(
                    np.max(np.linalg.norm(r_md - mp_res["position"], axis=-1))
                )
    return out


def bench_data_for(n_segments):
    from common import bench_config

    return bench_config(n_segments=n_segments).data


def vivjax_surge(model, r_static, duration, output_interval, rtol=1e-6, atol=1e-8):
    ts = jnp.asarray(np.arange(1, int(round(duration / output_interval)) + 1) * output_interval)
    y0 = initial_state(model, jnp.asarray(r_static))

    @eqx.filter_jit
    def run(model, y0, ts):
        sol = solve_dynamics(
            model, y0, 0.0, ts[-1], ts, rtol=rtol, atol=atol, max_steps=1_000_000, throw=False
        )
        return sol.ys, sol.stats["num_steps"]

    ys, steps = jax.block_until_ready(run(model, y0, ts))
    res = batched_dynamic_results(model, ts, ys.position, ys.velocity, ys.lift)
    return np.asarray(ts), np.asarray(res["reaction_top"]), int(steps)


def dynamic_parity(
    n_segments: int = 50, duration: float = 60.0, output_interval: float = 0.1, rtol: float = 1e-6
) -> dict:
    """Top reaction time series under surge; the window after the ramp is compared."""
    cfg, model, r_vj, _, _ = vivjax_statics(n_segments)
    ts, react_vj, steps = vivjax_surge(model, r_vj, duration, output_interval, rtol=rtol)
    out = dict(segments=n_segments, duration=duration, vivjax_steps=steps, vivjax_rtol=rtol)
    for label, sub in [("moordyn", 1), ("moordyn_fine", 4)]:
        k = int(np.ceil(output_interval / (12.9e-3 * 50 / n_segments))) * sub
        md = MoorDynCase(n_segments, dtm=output_interval / k, tscheme="RK4")
        t_md, react_md, _, _ = md.run(duration, output_interval)
        md.close()
        m = min(len(t_md), len(ts))
        assert np.allclose(t_md[:m], ts[:m], atol=1e-6), "sample times differ"
        window = ts[:m] >= 20.0  # after the ramp
        tv = np.linalg.norm(react_vj[:m], axis=-1)[window]
        tm = np.linalg.norm(react_md[:m], axis=-1)[window]
        amp_v = 0.5 * (tv.max() - tv.min())
        amp_m = 0.5 * (tm.max() - tm.min())
        out[label] = dict(
            dtm=output_interval / k,
            mean_tension_rel_diff=float(tv.mean() / tm.mean() - 1),
            amplitude_vivjax=float(amp_v),
            amplitude_moordyn=float(amp_m),
            amplitude_rel_diff=float(amp_v / amp_m - 1),
            max_abs_diff_over_amplitude=float(np.max(np.abs(tv - tm)) / amp_m),
            rms_diff_over_amplitude=float(np.sqrt(np.mean((tv - tm) ** 2)) / amp_m),
        )
        if label == "moordyn":
            out["series"] = dict(
                t=ts[:m].tolist(),
                vivjax=np.linalg.norm(react_vj[:m], axis=-1).tolist(),
                moordyn=np.linalg.norm(react_md[:m], axis=-1).tolist(),
            )
    return out


if __name__ == "__main__":
    import json

    s = statics_parity(50)
    print(json.dumps(s, indent=1))
    d = dynamic_parity(50, 60.0)
    d.pop("series")
    print(json.dumps(d, indent=1))
