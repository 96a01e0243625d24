"""Helpers for the tests: build models and statics from config text, and the
top-tension loss and central-difference check shared by the gradient tests."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import fsolve

from vivjax._io.build import build_model, initial_positions
from vivjax._io.config import parse_config
from vivjax._pipeline import run_statics
from vivjax.post._quantities import dynamic_results


def model_from(text: str):
    cfg = parse_config(text)
    model, settings = build_model(cfg)
    return cfg, model, settings


def statics_from(text: str):
    return run_statics(parse_config(text))


def straight(text: str):
    cfg = parse_config(text)
    return jnp.asarray(initial_positions(cfg))


def seabed_catenary_shape(s, h, grounded, w, ea):
    """Irvine's elastic catenary with a grounded, frictionless part
    (docs/references.md#seabed-catenary), anchor at the origin on the seabed: x(s), z(s) at
    the unstretched arc length s for the horizontal tension H and the grounded length L_B.
    The grounded part is stretched by H / EA; the suspended part leaves the seabed
    horizontally at s = L_B."""
    s = np.asarray(s, dtype=float)
    ss = np.maximum(s - grounded, 0.0)
    flat = np.minimum(s, grounded) * (1 + h / ea)
    x = flat + h / w * np.arcsinh(w * ss / h) + h * ss / ea
    z = h / w * (np.sqrt(1 + (w * ss / h) ** 2) - 1) + w * ss**2 / (2 * ea)
    return x, z


def seabed_catenary_solution(span, rise, length, w, ea, guess):
    """(H, L_B) of :func:`seabed_catenary_shape` with the top end at (span, rise)."""

    def eqs(p):
        x, z = seabed_catenary_shape(length, *p, w, ea)
        return [x - span, z - rise]

    h, grounded = fsolve(eqs, guess, xtol=1e-13)
    assert np.allclose(eqs([h, grounded]), 0.0, rtol=0, atol=1e-10 * length)
    return h, grounded


def seabed_catenary(span, rise, length, w, ea, guess=(2e6, 400.0)):
    """Irvine's elastic catenary with a grounded, frictionless part: the suspended length
    leaves the seabed horizontally at the touchdown point. Returns (H, top tension)."""
    h, grounded = seabed_catenary_solution(span, rise, length, w, ea, guess)
    return h, np.hypot(h, w * (length - grounded))


def with_cd_cm(model, p):
    """The model with constant CD = p[0] and CM = p[1]."""
    return eqx.tree_at(
        lambda m: (m.hydrodynamics.drag_normal.value, m.hydrodynamics.added_mass_normal.value),
        model,
        (p[0], p[1]),
    )


def mean_top_tension(model, ts, ys):
    """Mean magnitude of the top support force (N) over the saved states ``ys`` at ``ts``."""
    res = jax.vmap(dynamic_results, in_axes=(None, 0, 0, 0, 0))(
        model, ts, ys.position, ys.velocity, ys.lift
    )
    return jnp.mean(jnp.linalg.norm(res["reaction_top"], axis=-1))


def assert_gradient_matches_central_differences(
    loss, p, rel=1e-6, step=1e-5, reverse=None, extrapolate=False
):
    """Reverse-mode gradient of ``loss`` at ``p`` (or the given ``reverse``) against central
    differences with a relative step ``step``, entry by entry; every entry must be
    non-zero. ``extrapolate``: Richardson's extrapolation of the central differences at
    h and 2h, (4 D(h) - D(2h)) / 3, which removes their O(h^2) error: for a loss on which
    a step small enough for the truncation error is already on the rounding floor.
    Returns it."""
    grad = eqx.filter_jit(jax.grad(loss))(p) if reverse is None else jnp.asarray(reverse)
    f = eqx.filter_jit(loss)

    def central(i, h):
        e = jnp.zeros_like(p).at[i].set(h)
        return float((f(p + e) - f(p - e)) / (2 * h))

    for i in range(p.shape[0]):
        h = step * float(p[i])
        fd = (4.0 * central(i, h) - central(i, 2 * h)) / 3.0 if extrapolate else central(i, h)
        print(f"parameter {i}: reverse {float(grad[i]):.8g}, central differences {fd:.8g}")
        assert float(grad[i]) == pytest.approx(fd, rel=rel), i
    assert float(jnp.min(jnp.abs(grad))) > 0
    return grad
