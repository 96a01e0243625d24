"""Responses of one case from its saved states over the window: pure, jittable, vmappable.

With r(t) the node positions over the window's outputs (prescribed entries imposed) and
r_bar their mean:

- Directions per node: the tangent t (the mean shape's adjacent segment directions,
  averaged and normalised), in-line e_il = the mean current over the window at r_bar,
  projected normal to t and normalised (where that is zero, the x axis projected normal to
  t, or the y axis where t is along x), cross-flow e_cf = t x e_il.
- ``rms_ad_cf``, ``max_ad_cf`` (and ``_il``): RMS and largest |(r - r_bar) . e| over the
  window, divided by the node's outer diameter (mean of its segments').
- ``dominant_frequency``: at the node with the largest RMS cross-flow displacement, the
  peak (DC excluded) of |FFT| of its cross-flow displacement with a Hann window, zero-padded
  to 8 times the next power of two, refined by a parabola through the peak bin and its
  neighbours (Hz). NaN where the riser does not move.
- Force coefficients per segment: F(t) the hydrodynamic force the model puts on the segment
  (Morison drag on the relative velocity, Froude-Krylov, lift model; not the added-mass
  inertia), e_il, e_cf as above at the segment (mean tangent, mean current at the mean
  midpoint), U the mean current speed normal to the mean tangent there, l0 the unstretched
  length: C_D(t) = F . e_il / (0.5 rho D l0 U^2), C_L(t) = F . e_cf / (0.5 rho D l0 U^2).
  ``mean_cd``, ``mean_cl`` are their means, ``rms_cd``, ``rms_cl`` their RMS about the
  mean; NaN where U = 0 (and large where U is small next to the structure's velocity).
  ``normal_current_speed`` is U.
- ``max_effective_tension``, ``min_effective_tension``, ``max_tensile_stress`` per segment,
  ``max_bending_moment`` per joint: extremes over the window
  (:func:`vivjax.post._quantities.section_results`).

May import :mod:`vivjax._model`, :mod:`vivjax._physics`, :mod:`vivjax.post`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from vivjax._model import Model
from vivjax._physics.dynamics import State, apply_constraints
from vivjax._physics.hydrodynamics import lift_forces, morison_forces, segment_flow
from vivjax.post._quantities import section_results


def _unit(x, eps: float = 1e-300):
    n = jnp.sqrt(jnp.sum(x * x, axis=-1, keepdims=True))
    ok = n > eps
    return jnp.where(ok, x / jnp.where(ok, n, 1.0), 0.0), ok[..., 0]


def _normal(t, x):
    return x - jnp.sum(t * x, axis=-1, keepdims=True) * t


def flow_axes(tangent, flow):
    """(in-line, cross-flow) unit vectors (..., 3) from unit tangents and flow vectors."""
    il, ok = _unit(_normal(tangent, flow))
    ex = jnp.broadcast_to(jnp.array([1.0, 0.0, 0.0]), tangent.shape)
    ey = jnp.broadcast_to(jnp.array([0.0, 1.0, 0.0]), tangent.shape)
    fx, okx = _unit(_normal(tangent, ex))
    fy, _ = _unit(_normal(tangent, ey))
    fallback = jnp.where(
        okx[..., None] & (jnp.abs(jnp.sum(tangent * ex, -1)) < 0.99)[..., None], fx, fy
    )
    il = jnp.where(ok[..., None], il, fallback)
    return il, jnp.cross(tangent, il)


def node_tangents(r_mean):
    """Unit tangents at the nodes of a shape (nodes, 3): adjacent segment directions
    averaged (one-sided at the ends)."""
    seg, _ = _unit(r_mean[1:] - r_mean[:-1])
    both = jnp.concatenate([seg[:1], seg[:-1] + seg[1:], seg[-1:]], axis=0)
    return _unit(both)[0], seg


def dominant_frequency(x, dt: float):
    """Peak frequency (Hz) of the signal ``x`` (time,) sampled at ``dt`` (module docstring)."""
    n = x.shape[0]
    pad = 8 * (1 << max(0, (n - 1).bit_length()))
    w = jnp.hanning(n) if n > 1 else jnp.ones(1)
    spec = jnp.abs(jnp.fft.rfft((x - jnp.mean(x)) * w, n=pad))
    spec = spec.at[0].set(0.0)
    k = jnp.argmax(spec)
    a = spec[jnp.maximum(k - 1, 0)]
    b = spec[k]
    c = spec[jnp.minimum(k + 1, spec.shape[0] - 1)]
    den = a - 2.0 * b + c
    delta = jnp.where(
        (den != 0) & (k > 0) & (k < spec.shape[0] - 1),
        0.5 * (a - c) / jnp.where(den != 0, den, 1.0),
        0.0,
    )
    f = (k.astype(spec.dtype) + delta) / (pad * dt)
    return jnp.where(b > 0, f, jnp.nan)


def case_responses(
    model: Model, ts, ys: State, keep: tuple[str, ...], time_series: bool = False
) -> dict:
    """The responses named in ``keep`` (and with ``time_series`` the window's time series)
    of one case from its states ``ys`` (leading axis: the window's outputs at ``ts``)."""
    r, v = jax.vmap(lambda t, x, u: apply_constraints(model, t, x, u))(ts, ys.position, ys.velocity)
    r_mean = jnp.mean(r, axis=0)
    t_node, t_seg = node_tangents(r_mean)
    current = model.environment.current
    u_node = jnp.mean(jax.vmap(lambda t: current.velocity(t, r_mean))(ts), axis=0)
    il, cf = flow_axes(t_node, u_node)
    d = r - r_mean
    d_il = jnp.sum(d * il, axis=-1)
    d_cf = jnp.sum(d * cf, axis=-1)
    od = model.section.outer_diameter
    d_node = jnp.concatenate([od[:1], 0.5 * (od[:-1] + od[1:]), od[-1:]])
    out = {}
    rms_cf = jnp.sqrt(jnp.mean(d_cf**2, axis=0))
    want = set(keep)
    if "rms_ad_cf" in want:
        out["rms_ad_cf"] = rms_cf / d_node
    if "max_ad_cf" in want:
        out["max_ad_cf"] = jnp.max(jnp.abs(d_cf), axis=0) / d_node
    if "rms_ad_il" in want:
        out["rms_ad_il"] = jnp.sqrt(jnp.mean(d_il**2, axis=0)) / d_node
    if "max_ad_il" in want:
        out["max_ad_il"] = jnp.max(jnp.abs(d_il), axis=0) / d_node
    if "dominant_frequency" in want:
        dt = ts[1] - ts[0]
        out["dominant_frequency"] = dominant_frequency(d_cf[:, jnp.argmax(rms_cf)], dt)
    if want & {"mean_cd", "rms_cd", "mean_cl", "rms_cl", "normal_current_speed"}:
        mid = 0.5 * (r_mean[1:] + r_mean[:-1])
        u_seg = jnp.mean(jax.vmap(lambda t: current.velocity(t, mid))(ts), axis=0)
        il_s, cf_s = flow_axes(t_seg, u_seg)
        speed = jnp.sqrt(jnp.sum(_normal(t_seg, u_seg) ** 2, axis=-1))
        if "normal_current_speed" in want:
            out["normal_current_speed"] = speed
        sec = model.section
        q = 0.5 * model.environment.water_density * sec.outer_diameter * sec.length * speed**2
        q = jnp.where(q > 0, q, jnp.nan)

        def force(t, x, u, w):
            flow, extras = segment_flow(model, t, x, u)
            return morison_forces(model, flow, extras) + lift_forces(model, w, flow)

        f = jax.vmap(force)(ts, r, v, ys.lift)
        cd = jnp.sum(f * il_s, axis=-1) / q
        cl = jnp.sum(f * cf_s, axis=-1) / q
        for name, series in (("cd", cd), ("cl", cl)):
            mean = jnp.mean(series, axis=0)
            if f"mean_{name}" in want:
                out[f"mean_{name}"] = mean
            if f"rms_{name}" in want:
                out[f"rms_{name}"] = jnp.sqrt(jnp.mean((series - mean) ** 2, axis=0))
    section_keys = {
        "max_effective_tension",
        "min_effective_tension",
        "max_bending_moment",
        "max_tensile_stress",
    }
    if want & section_keys or time_series:
        res = jax.vmap(lambda x, u: section_results(model, x, u, jnp.zeros_like(x)))(r, v)
        te = res["effective_tension"]
        extremes = {
            "max_effective_tension": lambda: jnp.max(te, axis=0),
            "min_effective_tension": lambda: jnp.min(te, axis=0),
            "max_bending_moment": lambda: jnp.max(res["bending_moment"], axis=0),
            "max_tensile_stress": lambda: jnp.max(res["max_tensile_stress"], axis=0),
        }
        for name, value in extremes.items():
            if name in want:
                out[name] = value()
        if time_series:
            out["time_series/effective_tension"] = te
    if time_series:
        out["time_series/displacement_cf"] = d_cf
        out["time_series/displacement_il"] = d_il
    return {k: out[k] for k in sorted(out)}
