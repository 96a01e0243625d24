"""The fit: optax and optimistix optimisers, the jitted step, checkpoints, and :func:`fit`.

:func:`fit` runs one jitted optimiser step per iteration and shows a progress bar: Adam, or
L-BFGS with a zoom line search (optax), each step one loss-and-gradient (reverse mode;
Adam: one ``vmap`` per batch of runs, the gradient per run; L-BFGS: one per record); or
Levenberg-Marquardt (``optimistix.LevenbergMarquardt``), each step the residual vector and
its Jacobian with respect to the parameters (forward mode through the solver,
``diffrax.ForwardMode``: one tangent per parameter), then the damped Gauss-Newton step
``(J^T J + lambda D) d = -J^T r`` of a trust region. The loss is a sum of
squares, so for a few parameters and many residuals Levenberg-Marquardt needs a few
iterations where Adam needs tens (docs/benchmarks.md). A checkpoint is written every few
iterations, whole and renamed, with its SHA-256: a resumed fit repeats the uninterrupted
one exactly (same compiled step, same state). A loss that is not finite stops the fit with
a message naming each run whose solve ran out of its step budget (and the config key that
raises it) or failed otherwise.

Adam and Levenberg-Marquardt evaluate the runs in chunks and groups
(:mod:`vivjax.calibration._groups`): in this process, or one Dask task per group
(:mod:`vivjax.calibration._distributed`); the sums over the runs and the stacking of the
residual blocks are this module's, in the order of the runs, so the fit is the same to the
last bit either way.

Imports :mod:`vivjax.calibration._problem`, :mod:`vivjax.calibration._config`,
:mod:`vivjax.calibration._groups`, :mod:`vivjax.calibration._distributed`,
:mod:`vivjax._workers` and :mod:`vivjax._io.files`.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import optax
import optimistix as optx

from vivjax._interrupts import Interrupted
from vivjax._io.files import array_digest, durable_write
from vivjax._progress import progress_bar
from vivjax._workers import dask_client
from vivjax.calibration._config import CalibrationConfig, CalibrationConfigError
from vivjax.calibration._distributed import DaskGroups, worker_count
from vivjax.calibration._groups import LocalGroups, make_chunks, make_groups, payload, run_counts
from vivjax.calibration._problem import (
    CalibrationProblem,
    compiled,
    solve_failures,
    theta_residuals,
    total_loss,
)

__all__ = [
    "LEAST_SQUARES_METHODS",
    "FitInterrupted",
    "FitResult",
    "fit",
    "load_checkpoint",
    "make_optimizer",
    "save_checkpoint",
]


@dataclass
class FitResult:
    """The outcome of :func:`fit`: ``theta`` and ``values`` (per key, flat) at the end,
    ``loss_history`` (iterations + 1,) from the initial loss on, ``iterations`` done,
    ``converged`` (tolerance met), ``failed`` (stopped on a non-finite loss or step; the
    last finite parameters are kept), ``message`` (one or more lines), ``covariance`` per
    key (n, n) or None."""

    theta: np.ndarray
    values: dict
    loss_history: np.ndarray
    iterations: int
    converged: bool
    message: str
    covariance: dict | None = None
    residual_variance: float | None = None
    failed: bool = False


#: A fit stopped on request (Ctrl-C, SIGTERM) after an iteration; its state is in the
#: checkpoint (when there is one), so ``resume`` continues it to the uninterrupted result:
#: :class:`vivjax._interrupts.Interrupted` (``checkpoint``, ``done``, ``total``).
FitInterrupted = Interrupted


#: Methods that minimise the sum of squares as such (optimistix), not through its gradient.
LEAST_SQUARES_METHODS = ("levenberg_marquardt",)
#: Methods whose evaluations can run on Dask workers (one evaluation per iteration).
DASK_METHODS = ("adam", "levenberg_marquardt")
#: Trial steps in a row that Levenberg-Marquardt's trust region rejects, after it has
#: lowered the loss once, at which the fit counts as converged: at the minimum, to
#: rounding, no step lowers the loss however short.
REJECTED_AT_MINIMUM = 5


def make_optimizer(config: CalibrationConfig) -> optax.GradientTransformation:
    """The optax optimiser of ``[calibration.optimizer]`` (Adam or L-BFGS)."""
    if config.method == "adam":
        return optax.adam(config.learning_rate)
    return optax.lbfgs(memory_size=config.memory_size)


def _checkpoint_arrays(fingerprint: str, theta, leaves, history, iteration: int) -> dict:
    arrays = {
        "fingerprint": np.asarray(fingerprint),
        "iteration": np.asarray(iteration, dtype=np.int64),
        "theta": np.asarray(theta),
        "loss_history": np.asarray(history, dtype=np.float64),
    }
    arrays.update({f"leaf_{i:04d}": np.asarray(leaf) for i, leaf in enumerate(leaves)})
    return arrays


def save_checkpoint(
    path: Path, fingerprint: str, theta, opt_state, history, iteration: int
) -> None:
    """Write ``theta``, the optimiser state and the loss history to ``path``: whole, under
    a temporary name flushed to the disk and renamed (:func:`~vivjax._io.files.durable_write`),
    with the SHA-256 of its contents (attribute ``digest``), so a killed fit leaves the
    previous checkpoint or this one and a damaged file is recognised."""
    arrays = _checkpoint_arrays(
        fingerprint, theta, jax.tree.leaves(opt_state), history, int(iteration)
    )

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            f.attrs["fingerprint"] = fingerprint
            f.attrs["iteration"] = iteration
            f["theta"] = arrays["theta"]
            f["loss_history"] = arrays["loss_history"]
            g = f.create_group("optimizer_state")
            for name, a in arrays.items():
                if name.startswith("leaf_"):
                    g[name] = a
            f.attrs["digest"] = array_digest(arrays)

    durable_write(path, write, fault="calibrate.checkpoint")


def _remove_stale_temporaries(path: Path) -> None:
    """Remove the temporary files of checkpoint writes whose process has ended."""
    for tmp in path.parent.glob(f".{path.name}.*.tmp"):
        pid = tmp.name[len(path.name) + 2 :].split(".")[0]
        if not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass


def load_checkpoint(
    path: Path, fingerprint: str, opt_state_template
) -> tuple[np.ndarray, Any, list[float], int]:
    """``(theta, optimiser state, loss history, iteration)`` of a checkpoint of the same fit.

    **Raises:** :class:`~vivjax.calibration._config.CalibrationConfigError` when the
    checkpoint belongs to another fit (its fingerprint differs), or does not read or its
    digest does not match (damaged).
    """
    _remove_stale_temporaries(path)

    def damaged(why):
        return CalibrationConfigError(
            f"{path}: the checkpoint is damaged ({why}); delete it or run without --resume",
            str(path),
        )

    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise damaged(str(err).splitlines()[0] if str(err) else "it does not open") from None
    with f:
        if f.attrs.get("fingerprint") != fingerprint:
            raise CalibrationConfigError(
                f"{path}: checkpoint of a different fit (records, parameters, loss or "
                "optimiser changed); delete it or run without resume",
                str(path),
            )
        leaves, treedef = jax.tree.flatten(opt_state_template)
        try:
            theta = np.asarray(f["theta"])
            history = np.asarray(f["loss_history"])
            g = f["optimizer_state"]
            stored = [np.asarray(g[f"leaf_{i:04d}"][()]) for i in range(len(leaves))]
            iteration = int(f.attrs["iteration"])
            digest = f.attrs["digest"]
        except (KeyError, OSError):
            raise damaged("an entry is missing or does not read") from None
    if digest != array_digest(_checkpoint_arrays(fingerprint, theta, stored, history, iteration)):
        raise damaged("its checksum does not match")
    new = [
        jnp.asarray(a, dtype=jnp.asarray(leaf).dtype)
        for a, leaf in zip(stored, leaves, strict=True)
    ]
    return theta, jax.tree.unflatten(treedef, new), list(history), iteration


def _step_functions(problem: CalibrationProblem):
    """L-BFGS and its jitted step (the zoom line search evaluates the loss inside it)
    and loss, built once and reused."""
    config = problem.config
    params, smooth = problem.parameters, config.smoothness

    def make():
        opt = make_optimizer(config)

        def loss_fn(th, arrays):
            return total_loss(th, arrays, params, smooth)

        @eqx.filter_jit
        def step(th, state, arrays):
            def f(x):
                return loss_fn(x, arrays)

            with jax.numpy_dtype_promotion("standard"):  # optax mixes int and float
                value, grad = optax.value_and_grad_from_state(f)(th, state=state)
                updates, state = opt.update(grad, state, th, value=value, grad=grad, value_fn=f)
            return optax.apply_updates(th, updates), state, value

        @eqx.filter_jit
        def evaluate(th, arrays):
            return loss_fn(th, arrays)

        return opt, step, evaluate

    return compiled(problem, "step", make)


def _adam_functions(problem: CalibrationProblem):
    """Adam's jitted update from the groups' per-run losses and gradients, and the loss
    from the per-run losses (the sums over runs in run order, then the smoothness
    penalty), built once and reused."""
    config = problem.config
    params, smooth = problem.parameters, config.smoothness

    def make():
        opt = make_optimizer(config)

        def penalty(th):
            return smooth * params.smoothness(params.values(th))

        def loss_of(th, losses):
            value = jnp.sum(losses)
            return value + penalty(th) if smooth > 0 else value

        @eqx.filter_jit
        def update(th, state, losses, grads):
            value, grad = loss_of(th, losses), jnp.sum(grads, axis=0)
            if smooth > 0:
                grad = grad + jax.grad(penalty)(th)
            with jax.numpy_dtype_promotion("standard"):  # optax mixes int and float
                updates, state = opt.update(grad, state, th)
            return optax.apply_updates(th, updates), state, value

        return opt, update, eqx.filter_jit(loss_of)

    return compiled(problem, "adam_update", make)


class _LeastSquares(eqx.Module):
    """The optimistix solver of a least-squares fit, its residual function and jitted
    step, and the static part of its state per shape of the problem's arrays (a state
    built by ``solver.init`` carries a traced function; reusing one keeps the step
    compiled once across fits of the same shapes).

    The residual function is the linear model ``r + J (x - x_eval)`` of the residuals
    ``r`` and Jacobian ``J`` that the groups evaluated at the point the solver asks for
    (``state.y_eval``): its value and Jacobian there are ``r`` and ``J`` exactly."""

    solver: optx.AbstractLeastSquaresSolver
    residuals: Callable = eqx.field(static=True)
    step: Callable = eqx.field(static=True)
    statics: dict = eqx.field(static=True)

    def init_state(self, theta, n_residuals: int) -> Any:
        """The solver's initial state at ``theta`` for ``n_residuals`` residuals (data
        and smoothness), its array leaves made concrete (strongly typed) and its static
        part the one cached for these shapes."""
        args = (jnp.zeros(n_residuals), jnp.zeros((n_residuals, theta.size)))
        f_struct, _ = eqx.filter_eval_shape(self.residuals, theta, args)
        state = self.solver.init(self.residuals, theta, args, {}, f_struct, None, frozenset())
        dynamic, static = eqx.partition(state, eqx.is_array)
        dynamic = jax.tree.map(lambda a: jnp.asarray(np.asarray(a)), dynamic)
        key = (n_residuals, theta.shape)
        static = self.statics.setdefault(key, static)
        return eqx.combine(dynamic, static)


def _least_squares_functions(problem: CalibrationProblem) -> _LeastSquares:
    """Levenberg-Marquardt (optimistix) on the groups' residuals and Jacobian, built once,
    reused."""
    params, smooth = problem.parameters, problem.config.smoothness

    def make():
        # convergence is decided in fit() by the relative change of the loss
        solver = optx.LevenbergMarquardt(rtol=0.0, atol=0.0)

        def residuals(th, args):
            r, jac = args
            return r + jac @ (th - jax.lax.stop_gradient(th)), None

        def rough(th):
            out = jnp.sqrt(smooth) * params.smoothness_residuals(params.values(th))
            return out, out

        @eqx.filter_jit
        def step(th, state, r, jac):
            if smooth > 0:  # the smoothness rows at the point evaluated
                jac_s, r_s = jax.jacfwd(rough, has_aux=True)(state.y_eval)
                r = jnp.concatenate([r, r_s.astype(r.dtype)])
                jac = jnp.concatenate([jac, jac_s.astype(jac.dtype)])
            with jax.numpy_dtype_promotion("standard"):  # optimistix mixes int and float
                th, state, _ = solver.step(residuals, th, (r, jac), {}, state, frozenset())
            loss = jnp.sum(state.f_info.residual**2)  # at the accepted parameters th
            return th, state, loss, state.num_accepted_steps, state.result

        return _LeastSquares(solver, residuals, step, {})

    return compiled(problem, "least_squares_groups", make)


def _n_residuals(problem: CalibrationProblem) -> int:
    """The length of the residual vector (data and smoothness) of the problem."""
    params, smooth = problem.parameters, problem.config.smoothness
    arrays = (problem.base_hydrodynamics, problem.batches)
    theta = jnp.asarray(params.initial_theta())
    shape = eqx.filter_eval_shape(theta_residuals, theta, arrays, params, smooth).shape
    return int(shape[0])


@contextlib.contextmanager
def _groups(problem: CalibrationProblem, kind: str, workers, scheduler, client):
    """The evaluator of the problem's groups for ``kind``: in this process, or on Dask
    (``client``, or a client of ``workers`` local processes or of ``scheduler``)."""
    if workers is None and scheduler is None and client is None:
        yield LocalGroups(problem, kind)
        return
    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(dask_client(workers, scheduler))
            if workers is not None:  # one group per worker: all of them up
                client.wait_for_workers(int(workers))
        config = problem.config
        groups = make_groups(
            make_chunks(run_counts(problem), config.runs_per_batch),
            n_groups=None if config.runs_per_task else worker_count(client),
            runs_per_task=config.runs_per_task,
        )
        evaluator = DaskGroups(client, [payload(problem, kind, g) for g in groups])
        try:
            yield evaluator
        finally:
            evaluator.close()


def _not_finite(problem: CalibrationProblem, theta, where: str) -> str:
    """The message of a loss that is not finite at ``theta``: the runs whose solves failed."""
    values = {k: np.asarray(v) for k, v in problem.parameters.values(jnp.asarray(theta)).items()}
    lines = solve_failures(problem, values)
    if not lines:
        return (
            f"the loss is not finite {where}; lower the learning rate or add bounds to "
            "the parameters"
        )
    return "\n".join([f"the loss is not finite {where}:", *lines])


def fit(
    problem: CalibrationProblem,
    *,
    checkpoint: str | os.PathLike | None = None,
    resume: bool = False,
    progress: bool | None = None,
    iterations: int | None = None,
    stop: Callable[[], bool] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
) -> FitResult:
    """Minimise the problem's loss with the configured optax optimiser.

    **Arguments:** `checkpoint`: HDF5 file written every ``checkpoint_every`` iterations and
    at the end (None: no checkpoints); `resume`: continue from `checkpoint` when it exists
    (the fingerprint of the config must match); `progress`: show a tqdm bar (None: when
    the output is a terminal); `iterations`: override the config's count (>= 0); `stop`:
    asked after each iteration; when it returns True the checkpoint is written and
    :class:`FitInterrupted` raised (see :class:`vivjax._interrupts.StopRequest`);
    `workers`, `scheduler`, `client`: evaluate the groups of runs
    (:mod:`vivjax.calibration._groups`) as Dask tasks on a local cluster of that many
    worker processes, on the cluster of that scheduler address, or on that client's
    (Adam and Levenberg-Marquardt; the result is the one of this process to the last bit).

    An iteration of ``levenberg_marquardt`` is one evaluation of the residuals and their
    Jacobian (a trial step the trust region rejects counts too); its loss history holds
    the loss at the accepted parameters after each iteration.

    Stops after the iterations, when the relative change of the loss falls below
    ``tolerance`` (Levenberg-Marquardt: on an accepted step, or after
    :data:`REJECTED_AT_MINIMUM` rejected trial steps in a row), or when the loss or the
    step is not finite (``failed``; the message names each run whose solve ran out of its
    step budget). Returns a :class:`FitResult`
    (no covariance; see :func:`~vivjax.calibration._covariance.gauss_newton_covariance`).
    """
    config = problem.config
    n_iter = config.iterations if iterations is None else iterations
    if n_iter < 0:
        raise CalibrationConfigError(f"iterations = {n_iter}: must be >= 0")
    ckpt = None if checkpoint is None else Path(checkpoint)
    on_dask = not (workers is None and scheduler is None and client is None)
    if on_dask and config.method not in DASK_METHODS:
        raise CalibrationConfigError(
            f"calibration.optimizer.method = {config.method!r}: a fit on Dask workers needs "
            f"one of {', '.join(DASK_METHODS)} (L-BFGS evaluates the loss inside its line "
            "search)"
        )
    if config.method == "lbfgs":
        return _fit_lbfgs(problem, ckpt, resume, progress, n_iter, stop)
    kind = "residuals_jacobian" if config.method in LEAST_SQUARES_METHODS else "loss_grad"
    with _groups(problem, kind, workers, scheduler, client) as groups:
        if config.method in LEAST_SQUARES_METHODS:
            return _fit_least_squares(problem, ckpt, resume, progress, n_iter, stop, groups)
        return _fit_adam(problem, ckpt, resume, progress, n_iter, stop, groups)


def _fit_adam(problem, ckpt, resume, progress, n_iter, stop, groups) -> FitResult:
    """:func:`fit` by Adam, the per-run losses and gradients from ``groups``."""
    opt, update, loss_of = _adam_functions(problem)

    def step(theta, state):
        return update(theta, state, *groups(theta))

    def final(theta):
        return loss_of(theta, groups(theta)[0])

    return _fit_optax(problem, ckpt, resume, progress, n_iter, stop, opt, step, final)


def _fit_lbfgs(problem, ckpt, resume, progress, n_iter, stop) -> FitResult:
    """:func:`fit` by L-BFGS (optax), its line search inside the jitted step."""
    arrays = (problem.base_hydrodynamics, problem.batches)
    opt, step, evaluate = _step_functions(problem)
    return _fit_optax(
        problem,
        ckpt,
        resume,
        progress,
        n_iter,
        stop,
        opt,
        lambda theta, state: step(theta, state, arrays),
        lambda theta: evaluate(theta, arrays),
    )


def _start(
    ckpt: Path | None, resume: bool, fingerprint: str, theta, state
) -> tuple[Any, Any, list[float], int]:
    """``(theta, state, history, done)`` a fit starts from: those of the checkpoint
    ``ckpt`` when resuming from one that exists (``state`` gives the structure of the
    optimiser state it holds), else ``theta`` and ``state`` with no iteration done."""
    if resume and ckpt is not None and ckpt.exists():
        theta_np, state, history, done = load_checkpoint(ckpt, fingerprint, state)
        return jnp.asarray(theta_np), state, history, done
    return theta, state, [], 0


def _fit_optax(problem, ckpt, resume, progress, n_iter, stop, opt, step, final) -> FitResult:
    """The iterations of an optax optimiser ``opt``: ``step(theta, state)`` gives the new
    parameters and state and the loss at ``theta``, ``final(theta)`` the loss."""
    config, params = problem.config, problem.parameters
    theta = jnp.asarray(params.initial_theta())
    with jax.numpy_dtype_promotion("standard"):
        opt_state = opt.init(theta)

    fingerprint = config.fingerprint()
    theta, opt_state, history, done = _start(ckpt, resume, fingerprint, theta, opt_state)
    converged, failed, message = False, False, f"stopped after {n_iter} iterations"
    bar = progress_bar(n_iter, "calibrate", "it", progress, initial=min(done, n_iter))
    while done < n_iter:
        new_theta, new_state, value = step(theta, opt_state)
        value = float(value)
        if not math.isfinite(value):
            failed, message = True, _not_finite(problem, theta, f"at iteration {done}")
            break
        history.append(value)
        if not bool(jnp.all(jnp.isfinite(new_theta))):
            failed = True
            message = (
                f"the optimiser step at iteration {done} is not finite (NaN "
                f"gradient); the parameters of iteration {done} are kept"
            )
            break
        theta, opt_state = new_theta, new_state
        done += 1
        bar.update(1)
        bar.set_postfix(loss=f"{value:.3e}")
        if ckpt is not None and done % config.checkpoint_every == 0:
            save_checkpoint(ckpt, fingerprint, theta, opt_state, history, done)
        if (
            config.tolerance > 0
            and len(history) >= 2
            and abs(history[-2] - history[-1]) <= config.tolerance * abs(history[-2])
        ):
            converged, message = True, f"converged after {done} iterations"
            break
        if stop is not None and done < n_iter and stop():
            bar.close()
            if ckpt is not None:
                save_checkpoint(ckpt, fingerprint, theta, opt_state, history, done)
            raise FitInterrupted.of_fit(ckpt, done, n_iter)
    bar.close()
    # after a failure theta is the one the last step evaluated: its loss is known
    last = value if failed else float(final(theta))
    if not math.isfinite(last) and not failed:
        failed, message = True, _not_finite(problem, theta, "at the final parameters")
    if ckpt is not None:
        save_checkpoint(ckpt, fingerprint, theta, opt_state, history, done)
    return _result(params, theta, history + [last], done, converged, message, failed)


def _result(params, theta, history, done, converged, message, failed) -> FitResult:
    """The :class:`FitResult` of a fit that ended at ``theta`` (no covariance)."""
    return FitResult(
        theta=np.asarray(theta),
        values={k: np.asarray(v) for k, v in params.values(theta).items()},
        loss_history=np.asarray(history),
        iterations=done,
        converged=converged,
        message=message,
        failed=failed,
    )


def _fit_least_squares(
    problem: CalibrationProblem,
    ckpt: Path | None,
    resume: bool,
    progress: bool | None,
    n_iter: int,
    stop: Callable[[], bool] | None,
    groups,
) -> FitResult:
    """:func:`fit` by Levenberg-Marquardt (optimistix), one step per iteration, the
    residuals and Jacobian from ``groups``."""
    config, params = problem.config, problem.parameters
    ls = _least_squares_functions(problem)
    theta = jnp.asarray(params.initial_theta())
    dynamic, static = eqx.partition(ls.init_state(theta, _n_residuals(problem)), eqx.is_array)
    fingerprint = config.fingerprint()
    theta, dynamic, history, done = _start(ckpt, resume, fingerprint, theta, dynamic)
    state = eqx.combine(dynamic, static)
    accepted, rejected = int(state.num_accepted_steps), int(state.num_steps_since_acceptance)
    converged, failed, message = False, False, f"stopped after {n_iter} iterations"

    def save():
        if ckpt is not None:
            save_checkpoint(
                ckpt, fingerprint, theta, eqx.filter(state, eqx.is_array), history, done
            )

    bar = progress_bar(n_iter, "calibrate", "it", progress, initial=min(done, n_iter))
    while done < n_iter:
        r, jac = groups(state.y_eval)
        new_theta, new_state, value, new_accepted, result = ls.step(theta, state, r, jac)
        value, new_accepted = float(value), int(new_accepted)
        if not math.isfinite(value):
            failed, message = True, _not_finite(problem, theta, f"at iteration {done}")
            break
        if result != optx.RESULTS.successful:
            failed = True
            why = optx.RESULTS[result]  # type: ignore[type-arg,valid-type]  # an Enumeration lookup by value, which mypy reads as a generic
            message = f"the Levenberg-Marquardt step at iteration {done} failed: {why}"
            break
        theta, state = new_theta, new_state
        history.append(value)
        done += 1
        bar.update(1)
        bar.set_postfix(loss=f"{value:.3e}")
        if ckpt is not None and done % config.checkpoint_every == 0:
            save()
        step_taken = new_accepted > accepted and len(history) >= 2
        rejected = 0 if new_accepted > accepted else rejected + 1
        accepted = new_accepted
        if config.tolerance > 0 and (
            (step_taken and abs(history[-2] - history[-1]) <= config.tolerance * abs(history[-2]))
            or (accepted >= 2 and rejected >= REJECTED_AT_MINIMUM)
        ):
            converged, message = True, f"converged after {done} iterations"
            break
        if stop is not None and done < n_iter and stop():
            bar.close()
            save()
            raise FitInterrupted.of_fit(ckpt, done, n_iter)
    bar.close()
    if history:
        final = history[-1]
    else:  # no iteration: the loss at the starting point
        final = float(ls.step(theta, state, *groups(state.y_eval))[2])
    save()
    return _result(params, theta, history + [final], done, converged, message, failed)
