"""``vivjax sweep SWEEP.toml [-o OUT.sweep.h5] [--resume] [--workers N | --scheduler ADDR]``.

The command line's verb is :mod:`vivjax._cli.sweep`: its arguments are
:func:`add_sweep_arguments` and it calls :func:`sweep_command`, which reads
``args.config``, ``args.output`` (default ``<config stem>.sweep.h5`` in the current
folder), ``args.resume``, ``args.workers``, ``args.scheduler``, ``args.no_progress`` (and
``args.no_plots`` when present), runs the sweep, prints its summary and raises what goes
wrong: :class:`vivjax._errors.UserError` for a config or option problem (one line each,
nothing run), :class:`vivjax._errors.RunError` or ``OSError`` for a failed computation or
file, :class:`vivjax._interrupts.Interrupted` when SIGINT or SIGTERM stops it (the partial
file kept; ``resume`` holds the command that continues it). :func:`sweep_from_args` is the
same with the exit status of :func:`vivjax._exit.exit_status` (0, 1, 2, 130), for scripts.
``--workers`` is at most the machine's CPU count; ``--scheduler`` is ``tcp://HOST:PORT``
or ``HOST:PORT``. The output goes through :func:`vivjax._io.files.claim_output` (not the
sweep config, the base config or a table file it names). The caller turns float64 on
first. After the sweep it writes the response curves into ``<output stem>_plots/``.

May import :mod:`vivjax._errors`, :mod:`vivjax._workers`, :mod:`vivjax._io` and
:mod:`vivjax.sweep`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vivjax._workers import (  # noqa: F401  (option_problems: a name of this module too)
    add_worker_arguments,
    option_lines,
    option_problems,
)

SWEEP_HELP = "batched parameter sweep of one model (vmapped chunks, optionally on Dask)"


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``vivjax sweep``."""
    parser.add_argument("config", help="sweep config (TOML or YAML with a [sweep] table)")
    parser.add_argument(
        "-o", "--output", default=None, help="results (HDF5; default: CONFIG stem + .sweep.h5)"
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue an interrupted sweep from OUTPUT.partial.d"
    )
    add_worker_arguments(parser, "run the chunks")
    parser.add_argument("--no-progress", action="store_true", help="no progress output")
    parser.add_argument("--no-plots", action="store_true", help="do not write PNG plots")


def default_output(config: str | Path) -> Path:
    return Path(Path(config).stem + ".sweep.h5")


def plots_folder(output: Path) -> Path:
    return output.with_name(output.stem + "_plots")


def sweep_command(args: argparse.Namespace) -> int:
    """Run ``vivjax sweep`` from parsed arguments (module docstring); 0, or raises."""
    from vivjax._errors import UserError
    from vivjax._interrupts import Interrupted
    from vivjax._io.build import input_files
    from vivjax._io.files import claim_output
    from vivjax.sweep import _distributed as distributed
    from vivjax.sweep._config import load_sweep
    from vivjax.sweep._run import run_sweep

    problems = option_lines(args.workers, args.scheduler, distributed.dask_available)
    if problems:
        raise UserError("\n".join(problems))
    output = Path(args.output) if args.output else default_output(args.config)
    try:
        sweep = load_sweep(args.config)
        inputs = [args.config, sweep.base_file, *input_files(sweep.base)]
        if sweep.scatter is not None:
            inputs.append(sweep.scatter)
        with claim_output(output, inputs) as output:
            outcome = run_sweep(
                sweep,
                output,
                resume=args.resume,
                workers=args.workers,
                scheduler=args.scheduler,
                progress=False if args.no_progress else None,
            )
        if sweep.case_results:
            from vivjax.sweep._run import case_results_folder, run_case_results

            cases = run_case_results(
                sweep,
                case_results_folder(output),
                progress=False if args.no_progress else None,
            )
    except Interrupted as err:
        err.resume = f"vivjax sweep {args.config} -o {output} --resume"
        raise
    except KeyboardInterrupt:  # SIGINT or SIGTERM before the first chunk (vivjax.cli)
        raise Interrupted(
            f"interrupted while preparing the sweep, before its first chunk; {output} was "
            "not written (run the same command again)"
        ) from None
    rate = outcome.n_cases / outcome.wall if outcome.wall > 0 else float("nan")
    print(
        f"sweep: {outcome.n_cases} cases in {outcome.n_chunks} chunks of "
        f"{sweep.chunk_cases} ({outcome.ran_chunks} run now), {outcome.wall:.1f} s, "
        f"{rate:.3g} cases/s; {len(outcome.failed)} failed"
    )
    if outcome.failed:
        shown = ", ".join(f"{c} ({sweep.describe(c)})" for c in outcome.failed[:5])
        more = f" and {len(outcome.failed) - 5} more" if len(outcome.failed) > 5 else ""
        print(f"failed cases (statics or time integration; responses NaN): {shown}{more}")
    if outcome.natural_frequency == outcome.natural_frequency:
        print(f"base case: first cross-flow natural frequency {outcome.natural_frequency:.5g} Hz")
    print(f"results written to {output}")
    if sweep.case_results:
        print(f"case results written to {case_results_folder(output)}/ ({len(cases)} files)")
    if not getattr(args, "no_plots", False):
        from vivjax.sweep._plots import plot_sweep

        written = plot_sweep(output, plots_folder(output))
        print(f"plots written to {plots_folder(output)}/ ({len(written)} files)")
    return 0


def sweep_from_args(args: argparse.Namespace) -> int:
    """:func:`sweep_command` with its exit status (0 done, 1 a failed computation or
    file, 2 a config or option problem, 130 stopped), each problem one ``vivjax:`` line
    on stderr (:func:`vivjax._exit.exit_status`; ``args.debug`` raises instead)."""
    from vivjax._exit import exit_status

    return exit_status(lambda: sweep_command(args), debug=bool(getattr(args, "debug", False)))
