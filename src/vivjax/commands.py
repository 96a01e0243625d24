"""The model verbs of the command line: run, statics, modes, check.

Each handler takes the parsed arguments of :mod:`vivjax.cli`, prints a summary and every
file it wrote, and returns the exit status. Outputs are checked before any work: not a
folder, not an input of the command (the config or a file it names), in an existing
folder, and written by one process at a time (:func:`vivjax.io.files.claim_output`, the
rule of every verb).
``vivjax run`` stops cleanly on Ctrl-C or SIGTERM after the chunk being computed is
written, and says how to resume.
"""

from __future__ import annotations

import sys
from pathlib import Path

from vivjax.interrupts import StopRequest
from vivjax.io.config import ConfigError, config_warnings, default_config_path, load_config
from vivjax.io.files import claim_output

DEFAULT_SUFFIX = {"run": ".h5", "statics": ".statics.h5", "modes": ".modes.h5"}


def _config(args):
    path = args.config if getattr(args, "config", None) else str(default_config_path())
    config = load_config(path)
    for line in config_warnings(config.data):
        print(f"vivjax: warning: {line}", file=sys.stderr)
    return path, config


def default_output(config_path: str | None, verb: str) -> Path:
    """``<config stem><suffix>`` in the current folder (``scr_3000m`` for the example)."""
    stem = Path(config_path).stem if config_path else "scr_3000m"
    return Path(stem + DEFAULT_SUFFIX[verb])


def _output(args, config, verb: str):
    """:func:`claim_output` of the verb's output, the config and the files it names being
    the inputs."""
    from vivjax.io.build import input_files

    out = Path(args.output) if args.output else default_output(args.config, verb)
    return claim_output(out, [config.source, *input_files(config)])


def check_from_args(args) -> int:
    from vivjax.io.build import build_model

    path, config = _config(args)
    model, _ = build_model(config)
    print(f"{path}: ok ({model.n_segments} segments, {model.n_nodes} nodes)")
    return 0


def statics_from_args(args) -> int:
    from vivjax import pipeline

    _, config = _config(args)
    with _output(args, config, "statics") as out_path:
        out = pipeline.run_statics(config)
        print(pipeline.statics_summary(out), flush=True)
        pipeline.write_statics(config, out_path, out)
    print(f"statics written to {out_path}")
    return 0


def modes_from_args(args) -> int:
    from vivjax import pipeline

    if args.count < 1:
        raise ConfigError(f"--count = {args.count}: must be at least 1")
    _, config = _config(args)
    with _output(args, config, "modes") as out_path:
        out, modes = pipeline.run_modes(config, args.count)
        print(pipeline.statics_summary(out))
        print(pipeline.modes_summary(modes), flush=True)
        pipeline.write_statics(config, out_path, out, modes)
    print(f"statics and modes written to {out_path}")
    return 0


def run_from_args(args) -> int:
    from vivjax import pipeline
    from vivjax.solvers.simulate import SimulationError

    config_path, config = _config(args)

    def on_statics(out):
        print(pipeline.statics_summary(out), flush=True)

    with _output(args, config, "run") as out_path, StopRequest("the current chunk") as stop:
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
        except pipeline.RunInterrupted as err:
            print(f"vivjax: {err}; continue with: {resume_hint}", file=sys.stderr)
            return 130
        except SimulationError as err:
            if out_path.is_file():
                print(
                    f"vivjax: the outputs up to the failure are in {out_path} (marked incomplete)",
                    file=sys.stderr,
                )
            raise err
        except KeyboardInterrupt:
            from vivjax.io.results_file import partial_folder

            partial = partial_folder(out_path)
            if partial.is_dir():
                print(
                    f"vivjax: interrupted; the partial result is {partial}; continue with: "
                    f"{resume_hint}",
                    file=sys.stderr,
                )
            raise
    print(summary)
    print(f"results written to {out_path}")
    return 0
