"""``vivjax run [CONFIG] [-o OUT.h5] [--resume] [--no-progress]``: statics, then the time
integration streamed to the result file.

Ctrl-C or SIGTERM stops the run after the chunk being computed is written
(:class:`vivjax._interrupts.Interrupted`, with the command that resumes it); a time
integration that fails keeps the outputs up to the failure, marked ``incomplete``.
"""

from __future__ import annotations

import sys

from vivjax._cli._common import claim_model_output, load_model_config

HELP = "statics, then the time integration; no CONFIG runs the built-in example"


def add_arguments(parser) -> None:
    parser.add_argument("config", nargs="?", help="TOML or YAML config (default: built-in example)")
    parser.add_argument("-o", "--output", help="result file (default: CONFIG stem + .h5)")
    parser.add_argument(
        "--resume", action="store_true", help="continue an interrupted run from OUTPUT.partial.d"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar or lines")


def run_from_args(args) -> int:
    from vivjax import _pipeline as pipeline
    from vivjax._interrupts import Interrupted, StopRequest
    from vivjax._solvers.simulate import SimulationError

    config_path, config = load_model_config(args)

    def on_statics(out):
        print(pipeline.statics_summary(out), flush=True)

    claim = claim_model_output(args, config, "run")
    with claim as out_path, StopRequest("the current chunk") as stop:
        resume_hint = (
            f"vivjax run {config_path if args.config else ''} -o {out_path} --resume"
        ).replace("  ", " ")
        try:
            _, summary = pipeline.run_dynamics(
                config,
                out_path,
                progress=False if args.no_progress else None,
                resume=args.resume,
                on_statics=on_statics,
                stop=stop,
            )
        except Interrupted as err:
            err.resume = resume_hint
            raise
        except SimulationError:
            if out_path.is_file():
                print(
                    f"vivjax: the outputs up to the failure are in {out_path} (marked incomplete)",
                    file=sys.stderr,
                )
            raise
        except KeyboardInterrupt:
            from vivjax._io.results_file import partial_folder

            partial = partial_folder(out_path)
            if partial.is_dir():
                raise Interrupted(
                    f"interrupted; the partial result is {partial}",
                    partial=partial,
                    resume=resume_hint,
                ) from None
            raise
    print(summary)
    print(f"results written to {out_path}")
    return 0
