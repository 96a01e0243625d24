"""``vivjax calibrate`` and ``vivjax synth`` as functions.

:func:`calibrate_command` and :func:`synth_command` do the work and raise what goes wrong:
:class:`vivjax._errors.UserError` for a config, record or option problem (every problem at
once, nothing computed), :class:`vivjax._errors.RunError` for a failed computation (a fit
stopped on a non-finite loss, after its output is written; a synthetic run's solve ran
out of steps), :class:`vivjax._interrupts.Interrupted` for a fit stopped by Ctrl-C or
SIGTERM (after its iteration in progress; the checkpoint resumes it, ``resume`` holds the
command). The command line (:mod:`vivjax._cli.calibrate`, :mod:`vivjax._cli.synth`) calls
them; :func:`calibrate_main` and :func:`synth_main` are the same for scripts, with the exit
status of :func:`vivjax._exit.exit_status` (0, 1, 2, 130; each problem one ``vivjax:`` line
on stderr). The output goes through :func:`vivjax._io.files.claim_output` (not an input:
the config, the records, the table files it names; locked while the command runs).
Global JAX settings are left alone: the caller turns float64 on first.

Imports the rest of :mod:`vivjax.calibration` (it is the last module of the package).
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import numpy as np

from vivjax._errors import RunError, UserError
from vivjax._exit import exit_status
from vivjax._interrupts import Interrupted, StopRequest
from vivjax._io.files import (
    OutputError,
    check_output,
    check_output_folder,
    claim_output,
    named_files,
)
from vivjax._io.records import write_record
from vivjax._io.schema import ConfigError
from vivjax._workers import option_lines
from vivjax.calibration._bootstrap import bootstrap_uncertainty
from vivjax.calibration._config import CalibrationConfigError, load_calibration_config
from vivjax.calibration._covariance import fit_uncertainty, per_key
from vivjax.calibration._noise import WARNING, noise_check
from vivjax.calibration._optimise import DASK_METHODS, fit
from vivjax.calibration._output import plot_fit, plots_folder, write_fit
from vivjax.calibration._problem import build_problem
from vivjax.calibration._synth import load_synth_config, synthesize_record

__all__ = ["calibrate_command", "calibrate_main", "synth_command", "synth_main"]


def _shown(value: float, sd: float, uncertainty, identified: bool) -> str:
    """``value +- sd``, or ``value (no degrees of freedom)`` / ``value (not identified)``."""
    if uncertainty is not None and uncertainty.degrees_of_freedom <= 0:
        return f"{value:.4g} (no degrees of freedom)"
    if not identified:
        return f"{value:.4g} (not identified)"
    return f"{value:.4g} +- {sd:.2g}"


def _folder_problem(what: str, path: Path) -> list[str]:
    folder = path.parent
    if not folder.is_dir():
        return [f"{what} {str(path)!r}: the folder {str(folder)!r} does not exist"]
    return []


@contextlib.contextmanager
def _claim(
    output: Path,
    inputs: list,
    checkpoint: Path | None = None,
    plots: Path | None = None,
    plots_option: str = "--plots",
):
    """The output's claim (:func:`claim_output`), the checkpoint and the folder of the
    plots checked too (the folder is created with its parents when it is written)."""
    with claim_output(output, inputs) as out:
        if checkpoint is not None:
            if checkpoint.resolve() == output.resolve():
                raise OutputError(
                    f"--checkpoint {str(checkpoint)!r}: is the output file (-o); give another name"
                )
            check_output(checkpoint, inputs, "--checkpoint")
        if plots is not None and plots.parent.is_dir():
            written = [output] if checkpoint is None else [output, checkpoint]
            check_output_folder(plots, [*inputs, *written], plots_option)
        yield out


def calibrate_command(
    config: str | Path,
    output: str | Path,
    *,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    plots: str | Path | None = None,
    iterations: int | None = None,
    covariance: bool = True,
    progress: bool | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
) -> int:
    """``vivjax calibrate CONFIG -o OUTPUT``: fit, then write the fitted tables; 0 or raises.

    **Arguments:** `config` the calibration config (TOML or YAML); `output` the fitted-table
    HDF5 file (its folder must exist); `checkpoint` checkpoint file (default ``OUTPUT`` with
    suffix ``.checkpoint.h5``); `resume` continue from the checkpoint when present; `plots`
    folder for PNG plots (default: :func:`~vivjax.calibration._output.plots_folder`);
    `iterations` override of ``[calibration.optimizer] iterations``; `covariance` compute
    the Gauss-Newton covariance; `progress` show the progress bar (None: on a terminal);
    `workers` / `scheduler` evaluate the groups of runs on a local Dask cluster of that many
    worker processes or on the cluster of that scheduler address
    (:mod:`vivjax.calibration._distributed`; the fit is the same to the last bit).

    **Raises:** :class:`vivjax._errors.UserError` for a bad config, record or option (every
    problem at once, no fit started); :class:`vivjax._errors.RunError` for a fit stopped on
    a non-finite loss (its output written); :class:`vivjax._interrupts.Interrupted` when
    Ctrl-C or SIGTERM stops it after an iteration (the checkpoint written, no output).
    """
    output = Path(output)
    ckpt = Path(checkpoint) if checkpoint else output.with_suffix(".checkpoint.h5")
    problems = option_lines(workers, scheduler)
    if problems:  # before anything is read
        raise UserError("\n".join(problems))
    problems = _folder_problem("output", output)
    if ckpt.parent != output.parent:
        problems += _folder_problem("checkpoint", ckpt)
    if iterations is not None and iterations < 0:
        problems.append(f"--iterations = {iterations}: must be >= 0")
    try:
        cfg = load_calibration_config(config)
    except ConfigError as err:
        problems += err.problems
    else:
        if (workers is not None or scheduler is not None) and cfg.method not in DASK_METHODS:
            option = "--workers" if workers is not None else "--scheduler"
            problems.append(
                f"calibration.optimizer.method = {cfg.method!r}: {option} needs one of "
                f"{', '.join(DASK_METHODS)} (L-BFGS evaluates the loss inside its line search)"
            )
    if problems:
        raise CalibrationConfigError(problems, str(config))
    inputs = [config, *cfg.records, *named_files(cfg.hydrodynamics, cfg.base_dir)]
    where = {"workers": workers, "scheduler": scheduler}
    plots_option = "--plots" if plots is not None else "calibration.plots"
    with _claim(output, inputs, ckpt, plots_folder(cfg, output, plots), plots_option):
        return _calibrate(
            cfg,
            config,
            output,
            ckpt,
            checkpoint,
            resume,
            plots,
            iterations,
            covariance,
            progress,
            where,
        )


def _calibrate(
    cfg, config, output, ckpt, checkpoint, resume, plots, iterations, covariance, progress, where
) -> int:
    """The fit and its outputs, once the output is claimed."""
    problem = build_problem(cfg)
    try:
        with StopRequest("the current iteration") as stop:
            result = fit(
                problem,
                checkpoint=ckpt,
                resume=resume,
                progress=progress,
                iterations=iterations,
                stop=stop,
                **where,
            )
    except Interrupted as err:
        again = "".join(f" --{k} {v}" for k, v in where.items() if v is not None)
        err.resume = (
            f"vivjax calibrate {config} -o {output} --resume"
            + (f" --checkpoint {ckpt}" if checkpoint else "")
            + again
        )
        raise
    status = 1 if result.failed or not np.isfinite(result.loss_history[-1]) else 0
    uncertainty = None
    if covariance and status == 0:
        uncertainty = fit_uncertainty(problem, result.values)
        result.covariance = per_key(problem, uncertainty.covariance, 0.0)
        result.residual_variance = uncertainty.residual_variance
    boot = None
    if covariance and status == 0 and cfg.uncertainty == "bootstrap":
        boot = bootstrap_uncertainty(
            problem, result.values, samples=cfg.bootstrap_samples, seed=cfg.bootstrap_seed
        )
        result.covariance = per_key(problem, boot.covariance, 0.0)
    noise = noise_check(problem, result.values) if status == 0 else None
    write_fit(output, problem, result, uncertainty, noise, boot)
    folder = plots_folder(cfg, output, plots)
    if folder is not None:
        plot_fit(folder, problem, result)
    h = result.loss_history
    print(f"{result.message.splitlines()[0]}; loss {h[0]:.4e} -> {h[-1]:.4e}")
    if boot is not None:
        failed = f", {boot.failed} failed and left out" if boot.failed else ""
        print(f"error bars: bootstrap over the runs, {len(boot.values)} refits{failed}")
    if noise is not None and not noise.explained:
        print(
            f"vivjax: warning: {WARNING} (residual RMS / noise RMS = {noise.ratio:.3g}, "
            f"threshold {noise.factor:g})",
            file=sys.stderr,
        )
    if uncertainty is not None:
        for line in uncertainty.warnings:
            print(f"vivjax: warning: {line}", file=sys.stderr)
        identified = per_key(problem, uncertainty.identified, True)
    for key, values in result.values.items():
        sd = (
            np.sqrt(np.diag(result.covariance[key]))
            if result.covariance
            else np.full(values.size, np.nan)
        )
        shown = ", ".join(
            _shown(v, s, uncertainty, identified[key][i] if uncertainty else True)
            for i, (v, s) in enumerate(zip(values, sd, strict=True))
        )
        print(f"  {key}: {shown}")
    print(f"wrote {output}" + (f" and plots in {folder}" if folder is not None else ""))
    if status:
        raise RunError(result.message)
    return 0


def calibrate_main(config: str | Path, output: str | Path, **options) -> int:
    """:func:`calibrate_command` (the same arguments) with its exit status: 0 fitted, 1
    stopped on a non-finite loss (the output written), 2 bad config, record or option
    (every problem printed, no fit started), 130 stopped by Ctrl-C or SIGTERM after an
    iteration (the checkpoint written, no output); each problem one ``vivjax:`` line on
    stderr (:func:`vivjax._exit.exit_status`)."""
    return exit_status(lambda: calibrate_command(config, output, **options))


def synth_command(
    config: str | Path,
    output: str | Path,
    *,
    seed: int | None = None,
    noise: float | None = None,
) -> int:
    """``vivjax synth SYNTH.toml -o RECORD.h5 [--seed N] [--noise X]``; 0 or raises.

    Simulates the runs of the synth config (``[synth]``, see
    :mod:`vivjax.calibration._synth`) with its true coefficients, adds Gaussian noise of
    ``noise`` times each channel's RMS from the PRNG ``seed`` (both override the config),
    and writes a record. **Raises:** :class:`vivjax._errors.UserError` for a bad config or
    option (every problem at once); :class:`vivjax._errors.RunError` when a run's solve
    fails.
    """
    output = Path(output)
    problems = _folder_problem("output", output)
    try:
        synth, base_dir = load_synth_config(config)
    except ConfigError as err:
        problems += err.problems
    if problems:
        raise CalibrationConfigError(problems, str(config))
    with _claim(output, [config, *named_files(synth.get("hydrodynamics"), base_dir)]):
        record = synthesize_record(synth, base_dir, seed=seed, noise=noise)
        write_record(output, record)
    what = f"dof {record.model.dof}" if record.kind == "rigid_cylinder" else record.kind
    print(f"wrote {output}: {len(record.runs)} runs, {what}")
    return 0


def synth_main(config: str | Path, output: str | Path, **options) -> int:
    """:func:`synth_command` (the same arguments) with its exit status: 0 written; 1 when a
    run's solve fails; 2 for a bad config or option (every problem printed;
    :func:`vivjax._exit.exit_status`)."""
    return exit_status(lambda: synth_command(config, output, **options))
