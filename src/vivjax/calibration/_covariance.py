"""The Gauss-Newton uncertainty of fitted coefficient values.

At the optimum, with J the Jacobian of the residual vector r with respect to the p free
values (forward mode through the solver, ``diffrax.ForwardMode``) and n the residuals
that carry data, :func:`gauss_newton_uncertainty` gives

- the degrees of freedom ``n - p`` and the residual variance ``s^2 = sum r^2 / (n - p)``
  (NaN when ``n - p <= 0``: the error bars are then not defined);
- the singular values of the column-scaled Jacobian ``J D^-1``, ``D = diag(|J_j|)``,
  over the nonzero columns, so they do not depend on the entries' units;
- ``identified`` per free entry: a direction whose singular value is below
  ``rtol s_max``, ``rtol = sqrt(eps) max(n, p)``, is not determined
  by the data; an entry whose unit vector has a component of norm at least 0.01 in the
  span of those directions, or whose Jacobian column is zero, is not identified; each
  such direction v is written as the combination ``D^-1 v`` normalised, e.g.
  ``0.71 CD[2] - 0.71 CD[3]``;
- the covariance ``s^2 (J^T J)^+`` over the identified directions, with NaN in the rows
  and columns of entries that are not identified (for an identified entry it is the
  variance of an estimable function, the same for every generalised inverse).

The error bars describe measurement noise only, and only when the model explains the
data (residuals that are noise). :func:`gauss_newton_covariance` evaluates J and returns
the covariance per key; :func:`fit_uncertainty` returns the whole :class:`Uncertainty`.

Imports :mod:`vivjax.calibration._problem`.
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax.calibration._problem import (
    CalibrationProblem,
    compiled,
    residual_vector,
    with_adjoint,
)

__all__ = [
    "Uncertainty",
    "fit_uncertainty",
    "gauss_newton_covariance",
    "gauss_newton_uncertainty",
    "per_key",
]

#: smallest component (of a unit vector) that makes an entry part of a direction
COMPONENT_TOL = 0.01


@dataclass(frozen=True)
class Uncertainty:
    """The Gauss-Newton uncertainty of p free values (module docstring).

    ``names`` (p,) of the entries, ``covariance`` (p, p) (NaN rows and columns for
    entries not identified, all NaN when ``degrees_of_freedom <= 0``),
    ``residual_variance`` s^2 (NaN when ``degrees_of_freedom <= 0``), ``n_data``,
    ``degrees_of_freedom`` n - p, ``singular_values`` of the column-scaled Jacobian
    (descending), ``rtol``, ``identified`` (p,) bool, ``combinations`` (one text per
    direction not determined by the data), ``warnings`` (one line each)."""

    names: tuple[str, ...]
    covariance: np.ndarray
    residual_variance: float
    n_data: int
    degrees_of_freedom: int
    singular_values: np.ndarray
    rtol: float
    identified: np.ndarray
    combinations: tuple[str, ...]
    warnings: tuple[str, ...]

    @property
    def standard_deviations(self) -> np.ndarray:
        """``sqrt(diag(covariance))`` (NaN where not defined)."""
        return np.sqrt(np.diag(self.covariance))


def _combination(vector: np.ndarray, names) -> str:
    """``0.71 a - 0.71 b``: the unit ``vector``'s components of at least COMPONENT_TOL,
    in entry order, the first positive."""
    vector = vector / np.linalg.norm(vector)
    big = np.flatnonzero(np.abs(vector) >= COMPONENT_TOL)
    vector = vector * np.sign(vector[big[0]])
    terms = [f"{abs(vector[j]):.2g} {names[j]}" for j in big]
    signs = [" - " if vector[j] < 0 else " + " for j in big[1:]]
    return terms[0] + "".join(s + t for s, t in zip(signs, terms[1:], strict=True))


def gauss_newton_uncertainty(residuals, jacobian, n_data: int, names) -> Uncertainty:
    """The :class:`Uncertainty` of the least-squares fit with ``residuals`` (m,) and
    ``jacobian`` (m, p) at its optimum, ``n_data`` residuals carrying data and entry
    ``names`` (p,); the rules are in the module docstring."""
    r = np.asarray(residuals, dtype=float)
    J = np.asarray(jacobian, dtype=float).reshape(r.size, -1)
    names = tuple(names)
    p = J.shape[1]
    if len(names) != p:
        raise ValueError(f"{len(names)} names for {p} Jacobian columns")
    dof = int(n_data) - p
    if not (np.isfinite(r).all() and np.isfinite(J).all()):
        return Uncertainty(
            names, np.full((p, p), np.nan), float("nan"), int(n_data), dof,
            np.full(p, np.nan), float("nan"), np.zeros(p, bool), (),
            ("the residuals or their Jacobian are not finite: no error bars",),
        )  # fmt: skip
    s2 = float(np.sum(r**2) / dof) if dof > 0 else float("nan")
    norms = np.linalg.norm(J, axis=0)
    live = np.flatnonzero(norms > 0)  # zero columns: no residual depends on the entry
    Js = J[:, live] / norms[live]
    _, sv, vt = np.linalg.svd(Js, full_matrices=True)
    sv = np.concatenate([sv, np.zeros(live.size - sv.size)])  # more values than residuals
    rtol = float(np.sqrt(np.finfo(float).eps) * max(int(n_data), p, 1))
    s_max = float(sv[0]) if sv.size else 0.0
    null = sv <= rtol * s_max
    good = ~null
    identified = np.zeros(p, bool)
    identified[live] = np.sum(vt[null] ** 2, axis=0) < COMPONENT_TOL**2
    inv = (vt[good].T / sv[good] ** 2) @ vt[good]  # (J_s^T J_s)^+ over the kept directions
    cov = np.full((p, p), np.nan)
    cov[np.ix_(live, live)] = s2 * inv / np.outer(norms[live], norms[live])
    cov[~identified, :] = np.nan
    cov[:, ~identified] = np.nan
    unit = np.zeros(p)
    combos, warnings = [], []
    if dof <= 0:
        warnings.append(
            f"the error bars are not defined: {int(n_data)} residuals for {p} values "
            f"({dof} degrees of freedom)"
        )
    for j in np.flatnonzero(norms == 0):
        unit[:] = 0.0
        unit[j] = 1.0
        combos.append(_combination(unit, names))
        warnings.append(f"not identified: {names[j]} (no residual depends on it)")
    for v in vt[null]:
        unit[:] = 0.0
        unit[live] = v / norms[live]
        combos.append(_combination(unit, names))
        warnings.append(f"not identified: {combos[-1]} (the data do not determine it)")
    return Uncertainty(
        names=names,
        covariance=cov,
        residual_variance=s2,
        n_data=int(n_data),
        degrees_of_freedom=dof,
        singular_values=sv,
        rtol=rtol,
        identified=identified,
        combinations=tuple(combos),
        warnings=tuple(warnings),
    )


def _entry_names(params) -> list[str]:
    """``key[i, j]`` per free entry (its grid index: Reynolds, then the further axes),
    ``key`` for a one-entry key."""
    names = []
    for spec in params.specs:
        for i in np.flatnonzero(spec.free):
            if spec.size == 1:
                names.append(spec.key)
            else:
                index = ", ".join(str(int(k)) for k in np.unravel_index(i, spec.shape))
                names.append(f"{spec.key}[{index}]")
    return names


def fit_uncertainty(problem: CalibrationProblem, values: dict) -> Uncertainty:
    """The :class:`Uncertainty` of the free values at ``values``: J by forward mode
    through the solver, n = ``problem.n_residuals``."""
    params = problem.parameters
    batches = with_adjoint(problem.batches, "forward")
    base = {k: jnp.asarray(v) for k, v in values.items()}

    def make():
        @eqx.filter_jit
        def jac(free, base, hydro, batches):
            def r(f):
                return residual_vector(params, params.place_free(f, base), hydro, batches)

            return r(free), jax.jacfwd(r)(free)

        return jac

    jac = compiled(problem, "jacobian", make)
    res, J = jac(params.free_values(base), base, problem.base_hydrodynamics, batches)
    return gauss_newton_uncertainty(res, J, problem.n_residuals, _entry_names(params))


def per_key(problem: CalibrationProblem, free: np.ndarray, fill) -> dict:
    """Per key, the (size,) entries of ``free`` (p,) (``fill`` for fixed entries), or for
    ``free`` (p, p) the (size, size) blocks (``fill`` in the rows of fixed entries)."""
    params = problem.parameters
    out, start = {}, 0
    for spec, size in zip(params.specs, params.sizes, strict=True):
        idx = np.flatnonzero(spec.free)
        block = slice(start, start + size)
        if free.ndim == 1:
            full = np.full(spec.size, fill, dtype=free.dtype)
            full[idx] = free[block]
        else:
            full = np.full((spec.size, spec.size), fill, dtype=free.dtype)
            full[np.ix_(idx, idx)] = free[block, block]
        out[spec.key] = full
        start += size
    return out


def gauss_newton_covariance(problem: CalibrationProblem, values: dict) -> tuple[dict, float]:
    """Gauss-Newton covariance of the free values at ``values``: ``s^2 (J^T J)^+``.

    Returns ``(covariance per key (size, size) with zero rows for fixed entries, s^2)``;
    NaN rows and columns for entries the data do not identify, and NaN throughout (s^2
    too) when there are no more residuals than free values (:func:`fit_uncertainty`)."""
    u = fit_uncertainty(problem, values)
    return per_key(problem, u.covariance, 0.0), u.residual_variance
