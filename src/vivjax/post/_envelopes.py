"""Envelopes along the riser over a time window, RMS A/D of the motion, range graphs.

What lives here:

- :func:`time_window`: the samples of a time window;
- :func:`envelope`: minimum, mean, maximum and RMS of the fluctuation over time of any
  (nt, n_along, ...) array (tensions, stresses, curvatures, positions);
- :func:`node_tangents`, :func:`motion_ad`: RMS in-line and cross-flow amplitude over
  diameter per node from node positions and the flow direction;
- :func:`plot_range_graph`: range graphs (min / mean / max against arc length) drawn on a
  :class:`matplotlib.figure.Figure` and saved as PNG; pyplot and its global state are not
  used.

Time is axis 0 of every array. The numerical functions are jax.numpy (differentiable,
numpy arrays accepted); the window selection needs concrete times. SI units.

This module imports only numpy, jax, matplotlib and :mod:`vivjax._physics.structure`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import jax.numpy as jnp
import numpy as np
from jax import Array
from matplotlib.figure import Figure

from vivjax._physics.structure import cross, safe_norm


def time_window(values, times=None, t_start=None, t_end=None) -> Array:
    """``values`` restricted to the samples with t_start <= t <= t_end (all when no times)."""
    values = jnp.asarray(values)
    if times is None:
        if t_start is not None or t_end is not None:
            raise ValueError("time_window: t_start / t_end need the sample times")
        return values
    t = np.asarray(times, dtype=float)
    if t.shape != values.shape[:1]:
        raise ValueError(f"time_window: {t.shape[0]} times for {values.shape[0]} samples")
    keep = np.ones(t.shape, dtype=bool)
    if t_start is not None:
        keep &= t >= t_start
    if t_end is not None:
        keep &= t <= t_end
    if not keep.any():
        raise ValueError(f"time_window: no sample in [{t_start}, {t_end}]")
    return values[np.flatnonzero(keep)]


def envelope(values, times=None, t_start=None, t_end=None) -> dict:
    """``min``, ``mean``, ``max`` and ``rms`` over time (axis 0) of ``values`` (nt, ...).

    ``rms`` is that of the fluctuation, sqrt(mean((x - mean x)^2)) (the standard deviation
    over the window). Each result has the shape of one sample, (n_along, ...).
    """
    x = time_window(values, times, t_start, t_end)
    mean = jnp.mean(x, axis=0)
    return dict(
        min=jnp.min(x, axis=0),
        mean=mean,
        max=jnp.max(x, axis=0),
        rms=jnp.sqrt(jnp.mean((x - mean) ** 2, axis=0)),
    )


def _unit(v):
    n = safe_norm(v)
    return v / jnp.where(n > 0, n, 1.0)[..., None]


def node_tangents(r) -> Array:
    """Unit tangent at each node of a line of nodes ``r`` (..., n_nodes, 3).

    Central difference (r_{i+1} - r_{i-1}) at interior nodes, one-sided at the two ends.
    """
    r = jnp.asarray(r)
    d = jnp.concatenate(
        [
            r[..., 1:2, :] - r[..., 0:1, :],
            r[..., 2:, :] - r[..., :-2, :],
            r[..., -1:, :] - r[..., -2:-1, :],
        ],
        axis=-2,
    )
    return _unit(d)


def motion_ad(r, flow_direction, outer_diameter, times=None, t_start=None, t_end=None) -> dict:
    """RMS in-line and cross-flow amplitude over diameter per node from positions (nt, n, 3).

    Over the window: the mean position r_bar of each node is removed; t is the tangent of
    the mean shape (:func:`node_tangents`); the in-line direction e_IL is the flow
    direction (global, (3,) or (n, 3) per node) projected normal to t and normalised, the
    cross-flow direction e_CF = t x e_IL. Then

        A_IL / D = sqrt(mean(((r - r_bar) . e_IL)^2)) / D,  A_CF / D likewise with e_CF,

    with D the outer diameter (scalar or (n,)). A harmonic motion of amplitude A gives
    A / (sqrt(2) D). Nodes where the flow runs along the tangent get NaN. Returns a dict
    with ``in_line``, ``cross_flow`` (n,), ``mean_position`` (n, 3) and the directions
    ``in_line_direction``, ``cross_flow_direction`` (n, 3).
    """
    x = time_window(r, times, t_start, t_end)
    mean = jnp.mean(x, axis=0)
    t = node_tangents(mean)
    u = jnp.broadcast_to(jnp.asarray(flow_direction, dtype=x.dtype), t.shape)
    u_n = u - jnp.sum(u * t, axis=-1)[..., None] * t
    ok = safe_norm(u_n) > 1e-9 * safe_norm(u)
    e_il = _unit(u_n)
    e_cf = cross(t, e_il)
    dx = x - mean
    diameter = jnp.asarray(outer_diameter, dtype=x.dtype)

    def rms_ad(e):
        a = jnp.sqrt(jnp.mean(jnp.sum(dx * e, axis=-1) ** 2, axis=0)) / diameter
        return jnp.where(ok, a, jnp.nan)

    return dict(
        in_line=rms_ad(e_il),
        cross_flow=rms_ad(e_cf),
        mean_position=mean,
        in_line_direction=e_il,
        cross_flow_direction=e_cf,
    )


def plot_range_graph(
    arc_length,
    panels: Sequence[Mapping],
    path=None,
    *,
    xlabel: str = "Arc length from the bottom (m)",
    title: str | None = None,
    dpi: int = 120,
) -> Figure:
    """Range graphs: one panel per quantity, its min, mean and max against arc length.

    Each panel is a mapping with ``label`` (the quantity), ``unit`` (as plotted), ``mean``
    and optionally ``min`` and ``max`` (arrays of the arc length's shape, e.g. from
    :func:`envelope`) and ``scale`` (a factor from SI to ``unit``, default 1). The band
    between min and max is shaded. The y label reads "label (unit)". The figure is a
    :class:`matplotlib.figure.Figure` (no pyplot), saved as PNG at ``path`` when given, and
    returned.
    """
    if not panels:
        raise ValueError("plot_range_graph: no panels")
    s = np.asarray(arc_length, dtype=float)
    fig = Figure(figsize=(7.0, 2.4 * len(panels) + 0.6), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, panel in zip(axes, panels, strict=True):
        scale = float(panel.get("scale", 1.0))

        def get(key, scale=scale, panel=panel):
            return None if key not in panel else np.asarray(panel[key], dtype=float) * scale

        lo, mid, hi = get("min"), get("mean"), get("max")
        if lo is not None and hi is not None:
            ax.fill_between(s, lo, hi, color="C0", alpha=0.2, linewidth=0)
        if lo is not None:
            ax.plot(s, lo, color="C0", linewidth=1.0, linestyle="--", label="min")
        if hi is not None:
            ax.plot(s, hi, color="C3", linewidth=1.0, linestyle="--", label="max")
        ax.plot(s, mid, color="k", linewidth=1.2, label="mean")
        ax.set_ylabel(f"{panel['label']} ({panel['unit']})")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel(xlabel)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, format="png", dpi=dpi)
    return fig
