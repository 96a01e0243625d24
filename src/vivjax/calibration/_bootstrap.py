"""Bootstrap error bars: refits over the runs resampled with replacement.

``[calibration.uncertainty] method = "bootstrap"``: for each of ``samples`` resamples, n
runs are drawn with replacement from the n runs of the problem (all records together; a
NumPy ``default_rng(seed)``), each run's residuals are weighted by the number of times it
was drawn (its loss terms' weights times the count, so a run drawn twice counts twice and
one not drawn not at all), and the least-squares problem (the residuals of
:func:`~vivjax.calibration._problem.theta_residuals`, the smoothness penalty included) is
solved again from the fitted values by Levenberg-Marquardt in the optimiser's
coordinates theta (Marquardt 1963, SIAM J. Appl. Math. 11: damping
``lambda diag(J^T J)``, lambda divided by 10 on an accepted step and multiplied by 10 on a
rejected one), until the loss changes by less than ``1e-10`` of itself (at most
``max_iterations``). The residuals and their Jacobian (forward mode through the solver)
are compiled once and reused by every refit: the resampling changes only the weights.
The covariance of the free entries over the refits is the
bootstrap covariance (Efron & Tibshirani 1993, "An Introduction to the Bootstrap", ch. 6;
resampling whole runs, the pairs/cases bootstrap, keeps each run's correlated samples
together).

Unlike Gauss-Newton it needs no linearisation and no assumption that the residuals are
independent noise of one variance; it does need enough runs for the resamples to differ
(with n runs there are C(2n - 1, n) distinct resamples: 10 for 3 runs), and it costs
``samples`` refits. Refits that fail (a non-finite loss) are left out and counted.

Imports :mod:`vivjax.calibration._parameters` and :mod:`vivjax.calibration._problem`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from vivjax.calibration._parameters import Parameters
from vivjax.calibration._problem import (
    CalibrationProblem,
    compiled,
    theta_residuals,
    with_adjoint,
)

__all__ = ["Bootstrap", "bootstrap_uncertainty", "resampled_problem"]


@dataclass(frozen=True)
class Bootstrap:
    """The bootstrap of a fit: ``values`` (samples, p) the free entries of each successful
    refit, ``covariance`` (p, p) their covariance, ``counts`` (samples, runs) how often
    each run was drawn, ``failed`` the refits left out."""

    values: np.ndarray
    covariance: np.ndarray
    counts: np.ndarray
    failed: int

    @property
    def standard_deviations(self) -> np.ndarray:
        return np.sqrt(np.diag(self.covariance))


def _start_at(parameters: Parameters, values: dict) -> Parameters:
    """``parameters`` whose free entries start at ``values`` (fixed entries unchanged)."""
    specs = []
    for spec in parameters.specs:
        initial = np.array(spec.initial, dtype=np.float64)
        initial[spec.free] = np.asarray(values[spec.key], dtype=np.float64)[spec.free]
        specs.append(dataclasses.replace(spec, initial=initial))
    return Parameters(specs)


def resampled_problem(problem: CalibrationProblem, counts, values: dict) -> CalibrationProblem:
    """``problem`` with each run's loss weights times its count in ``counts`` (runs, in
    batch order) and its parameters starting at ``values`` (for :func:`fit
    <vivjax.calibration._optimise.fit>` too). The config is unchanged, so the compiled
    functions of the problem are reused."""
    batches, start = [], 0
    for batch in problem.batches:
        n = int(batch.data.weights.shape[0])
        c = jnp.asarray(np.asarray(counts[start : start + n], dtype=np.float64))
        start += n
        data = eqx.tree_at(lambda d: d.weights, batch.data, batch.data.weights * c[:, None])
        batches.append(dataclasses.replace(batch, data=data))
    return dataclasses.replace(
        problem, batches=tuple(batches), parameters=_start_at(problem.parameters, values)
    )


def _functions(problem: CalibrationProblem):
    """Jitted ``(theta, arrays) -> r`` and ``-> (r, J)`` of the problem (compiled once)."""
    params, smooth = problem.parameters, problem.config.smoothness

    def make():
        def r(theta, arrays):
            return theta_residuals(theta, arrays, params, smooth)

        return eqx.filter_jit(r), eqx.filter_jit(lambda t, a: (r(t, a), jax.jacfwd(r)(t, a)))

    return compiled(problem, "bootstrap", make)


def refit(problem: CalibrationProblem, theta0, *, max_iterations: int = 50) -> tuple:
    """Levenberg-Marquardt from ``theta0`` (module docstring): ``(theta, loss)``; the loss
    is NaN when it is not finite."""
    residuals, jacobian = _functions(problem)
    arrays = (problem.base_hydrodynamics, with_adjoint(problem.batches, "forward"))
    theta = np.asarray(theta0, dtype=np.float64)
    r, J = (np.asarray(a) for a in jacobian(jnp.asarray(theta), arrays))
    loss, lam = float(r @ r), 1e-3
    for _ in range(max_iterations):
        if not np.isfinite(loss):
            return theta, float("nan")
        g, h = J.T @ r, J.T @ J
        step = np.linalg.lstsq(h + lam * np.diag(np.maximum(np.diag(h), 1e-300)), -g, rcond=None)
        trial = theta + step[0]
        r_new = np.asarray(residuals(jnp.asarray(trial), arrays))
        new = float(r_new @ r_new)
        if np.isfinite(new) and new <= loss:
            converged = loss - new <= 1e-10 * loss
            theta, loss, lam = trial, new, lam / 10.0
            if converged:
                break
            r, J = (np.asarray(a) for a in jacobian(jnp.asarray(theta), arrays))
        else:
            lam *= 10.0
            if lam > 1e12:
                break
    return theta, loss


def bootstrap_uncertainty(
    problem: CalibrationProblem, values: dict, *, samples: int = 100, seed: int = 0
) -> Bootstrap:
    """Refit ``problem`` ``samples`` times on runs resampled with replacement, each from the
    fitted ``values`` (module docstring); the covariance of the free entries."""
    n_runs = sum(len(names) for names in problem.run_names)
    rng = np.random.default_rng(seed)
    params = problem.parameters
    theta0 = _start_at(params, values).initial_theta()
    fitted, counts, failed = [], [], 0
    for _ in range(samples):
        count = np.bincount(rng.integers(0, n_runs, n_runs), minlength=n_runs)
        theta, loss = refit(resampled_problem(problem, count, values), theta0)
        counts.append(count)
        if not np.isfinite(loss):
            failed += 1
            continue
        fitted.append(params.free_values(params.values(jnp.asarray(theta))))
    values_b = np.asarray(fitted, dtype=np.float64).reshape(len(fitted), -1)
    p = values_b.shape[1]
    cov = (
        np.cov(values_b, rowvar=False).reshape(p, p) if len(fitted) > 1 else np.full((p, p), np.nan)
    )
    return Bootstrap(values_b, cov, np.asarray(counts), failed)
