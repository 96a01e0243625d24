"""Structural damping as engineers give it: a ratio per mode, or Rayleigh coefficients.

With the undamped modes about the static state, K phi_n = w_n^2 M phi_n, Phi^T M Phi = I
(K and M over the free DOFs, as :func:`vivjax._solvers.modes.solve_modes` forms them),
Chopra (Dynamics of Structures, 4th ed., sections 11.4 and 11.5) gives

- modal damping, the ratio zeta in every mode:

      C_modal = M Phi diag(2 zeta w_n) Phi^T M = 2 zeta M^1/2 (M^-1/2 K M^-1/2)^1/2 M^1/2

- Rayleigh damping C = alpha M + beta K, which gives mode n the ratio

      zeta_n = alpha / (2 w_n) + beta w_n / 2

  (:func:`rayleigh_coefficients` picks alpha and beta for a ratio at two frequencies).

Both are assembled once, at the static state, into one dense matrix over the node DOFs
(:class:`vivjax._model.StructuralDamping`); the dynamics add the force -C v beside the
element dampers of :mod:`vivjax._physics.structure`. Cost: one dense matrix-vector product,
(3 (N + 1))^2 multiply-adds per right-hand side (23 409 at 50 segments, 1.45e6 at 400),
and as many again in each reverse-mode step; C takes (3 (N + 1))^2 x 8 bytes (11.6 MB at
400 segments).

The force acts on the absolute velocities of the free DOFs (the prescribed ones have zero
rows and columns): under a prescribed end motion it also damps the riser's quasi-static
following of the end, at the same ratio.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np
from jaxtyping import Array, Float

from vivjax._model import Model


def rayleigh_coefficients(ratio: float, f1: float, f2: float) -> tuple[float, float]:
    """(alpha (1/s), beta (s)) of C = alpha M + beta K that give the damping ratio
    ``ratio`` at the frequencies ``f1`` and ``f2`` (Hz); between them the ratio is lower,
    outside higher (Chopra, Dynamics of Structures, section 11.4.1, with equal ratios):
    alpha = 2 zeta w_1 w_2 / (w_1 + w_2), beta = 2 zeta / (w_1 + w_2)."""
    ratio, f1, f2 = float(ratio), float(f1), float(f2)
    if not (math.isfinite(ratio) and ratio >= 0):
        raise ValueError(f"ratio = {ratio!r}: must be a finite number >= 0")
    for name, f in (("f1", f1), ("f2", f2)):
        if not (math.isfinite(f) and f > 0):
            raise ValueError(f"{name} = {f!r} Hz: must be a finite number > 0")
    w1, w2 = 2.0 * math.pi * f1, 2.0 * math.pi * f2
    return 2.0 * ratio * w1 * w2 / (w1 + w2), 2.0 * ratio / (w1 + w2)


def damping_matrix(stiffness, mass, modal, alpha, beta) -> Float[Array, "dofs dofs"]:
    """C = M Phi diag(2 modal w_n) Phi^T M + alpha M + beta K (module docstring) from the
    symmetric stiffness and the mass matrix over the free DOFs. With M = L L^T (Cholesky)
    and L^-1 K L^-T = U diag(w_n^2) U^T, Phi = L^-T U, so M Phi = L U. Modes with
    w_n^2 < 0 (an unstable equilibrium) get w_n = 0."""
    k = 0.5 * (stiffness + stiffness.T)
    chol = jsl.cholesky(mass, lower=True)
    a = jsl.solve_triangular(chol, jsl.solve_triangular(chol, k, lower=True).T, lower=True)
    w2, u = jnp.linalg.eigh(0.5 * (a + a.T))
    mphi = chol @ u
    modal_part = (mphi * (2.0 * modal * jnp.sqrt(jnp.maximum(w2, 0.0)))) @ mphi.T
    return modal_part + alpha * mass + beta * k


def embed(matrix, free, size: int) -> Array:
    """``matrix`` over the free DOFs ``free`` (indices into the flattened node DOFs) as a
    ``size`` square matrix, zero on the other DOFs."""
    free = jnp.asarray(free)
    return jnp.zeros((size, size), dtype=matrix.dtype).at[free[:, None], free[None, :]].set(matrix)


def _describe(sd) -> str:
    parts = []
    for name in ("modal", "alpha", "beta"):
        try:
            parts.append(f"{name} = {float(np.asarray(getattr(sd, name))):.6g}")
        except (TypeError, ValueError):  # traced
            parts.append(name)
    return ", ".join(parts)


def structural_damping_forces(model: Model, v) -> Float[Array, "nodes 3"]:
    """-C v (N) per node with the assembled matrix of ``model.structural_damping``.

    **Raises:** ``ValueError`` when the matrix has not been assembled (modal or Rayleigh
    damping needs the static state: :func:`vivjax._solvers.modes.with_structural_damping`)."""
    sd = model.structural_damping
    assert sd is not None, "structural_damping_forces needs model.structural_damping"
    if sd.matrix is None:
        raise ValueError(
            f"riser.damping ({_describe(sd)}) asks for modal or Rayleigh damping, whose "
            "matrix is assembled at the static state: pass the model through "
            "vivjax.with_structural_damping(model, r_static) before the dynamics"
        )
    return -(sd.matrix @ v.reshape(-1)).reshape(v.shape)


def structural_rate_bound(model: Model, omega_max) -> Float[Array, ""]:
    """Upper bound (1/s) on the damping rates of M^-1 C of the modal and Rayleigh
    damping: mode n decays at alpha + 2 zeta w_n + beta w_n^2, so with ``omega_max`` an
    upper bound on the highest w_n, alpha + 2 zeta omega_max + beta omega_max^2 (zero
    without ``model.structural_damping``). Needs no assembled matrix."""
    sd = model.structural_damping
    if sd is None:
        return jnp.zeros(())
    return sd.alpha + 2.0 * sd.modal * omega_max + sd.beta * omega_max**2
