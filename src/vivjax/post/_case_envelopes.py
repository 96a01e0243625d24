"""Envelopes of ``vivjax post``: per load case and load cases combined.

:func:`case_envelopes`: minimum, mean and maximum over a load case's window along the arc
length of the effective tension (segments), the bending moment and curvature (joints, as
the result file holds them), the von Mises stress (the largest around the section, both
surfaces), the longitudinal stress (the largest around the section, outer surface), the
Lame hoop stress at the bore, and the displacement from the static shape (nodes); the RMS
in-line and cross-flow A/D (:func:`vivjax.post._envelopes.motion_ad`, in-line along the
config's current heading at each node's depth). :func:`combine_envelopes`: the minimum of
the minima, the probability-weighted mean of the means and the maximum of the maxima; A/D
is sqrt(sum_c P_c (A/D)_c^2).
"""

from __future__ import annotations

from typing import Any

import jax
import numpy as np

from vivjax.post._hot_spots import reference_shape
from vivjax.post._load_cases import CaseWindow
from vivjax.post._post_file import ENVELOPES


def flow_directions(case: CaseWindow, mean_position: np.ndarray) -> np.ndarray:
    """Unit flow direction (n, 3) at each node: the config's current heading, at the
    node's mean depth for a table of headings."""
    cur = case.config.data["environment"]["current"]
    depth = np.maximum(-mean_position[:, 2], 0.0)
    if cur["profile"] == "table" and cur["headings_deg"] is not None:
        heading = np.deg2rad(np.interp(depth, cur["depths"], cur["headings_deg"]))
    else:
        heading = np.full(depth.shape, np.deg2rad(cur["heading_deg"]))
    return np.stack([np.cos(heading), np.sin(heading), np.zeros_like(heading)], axis=-1)


def case_envelopes(case: CaseWindow, hot: dict) -> dict:
    from vivjax.post._envelopes import motion_ad

    r = case.data["position"]
    ref = reference_shape(case)
    series = {
        "effective_tension": case.data["effective_tension"],
        "bending_moment": case.data["bending_moment"],
        "curvature": case.data["curvature"],
        "von_mises_stress": hot["von_mises"],
        "longitudinal_stress": hot["longitudinal"],
        "hoop_stress": hot["hoop"],
        "displacement": np.linalg.norm(r - ref, axis=-1),
    }
    # per quantity its min/mean/max, plus "_vm_max": (value, arc length, time)
    env: dict[str, Any] = {
        k: dict(min=x.min(axis=0), mean=x.mean(axis=0), max=x.max(axis=0))
        for k, x in series.items()
    }
    mean_r = r.mean(axis=0)
    od = np.asarray(case.model.section.outer_diameter, dtype=float)
    od_node = np.concatenate([od[:1], 0.5 * (od[1:] + od[:-1]), od[-1:]])
    ad = jax.jit(motion_ad)(r, flow_directions(case, mean_r), od_node)
    env["ad"] = {k: np.asarray(ad[k]) for k in ("in_line", "cross_flow")}
    # where each maximum is, for the summary
    vm = hot["von_mises"]
    it, j = np.unravel_index(int(np.argmax(vm)), vm.shape)
    env["_vm_max"] = (float(vm[it, j]), float(hot["arc"][j]), float(case.time[it]))
    return env


def combine_envelopes(per_case: list[dict], probs: list[float]) -> dict:
    out = {}
    for key in ENVELOPES:
        out[key] = {
            "min": np.min([e[key]["min"] for e in per_case], axis=0),
            "mean": sum(p * e[key]["mean"] for e, p in zip(per_case, probs, strict=True)),
            "max": np.max([e[key]["max"] for e in per_case], axis=0),
        }
    out["ad"] = {
        k: np.sqrt(sum(p * e["ad"][k] ** 2 for e, p in zip(per_case, probs, strict=True)))
        for k in ("in_line", "cross_flow")
    }
    return out
