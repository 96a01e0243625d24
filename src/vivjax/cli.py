"""The ``vivjax`` command: run, statics, modes, check, calibrate, synth.

The CLI turns on float64 (the library itself does not) and turns every user mistake
(config, files) into a one-line error without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _parser():
    p = argparse.ArgumentParser(prog="vivjax", description="Lumped-mass riser simulator (JAX).")
    sub = p.add_subparsers(dest="verb", required=True)
    r = sub.add_parser("run", help="statics then dynamics; no CONFIG runs the built-in example")
    r.add_argument("config", nargs="?", help="TOML or YAML config")
    r.add_argument("-o", "--output", help="result file (default: CONFIG stem + .h5)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--resume", action="store_true",
                   help="continue an interrupted run from OUT.h5.partial")
    s = sub.add_parser("statics", help="static equilibrium")
    s.add_argument("config")
    s.add_argument("-o", "--output")
    m = sub.add_parser("modes", help="natural frequencies and mode shapes about the statics")
    m.add_argument("config")
    m.add_argument("-o", "--output")
    m.add_argument("--count", type=int, default=10, help="number of modes (default 10)")
    c = sub.add_parser("check", help="validate a config and build the model")
    c.add_argument("config")
    from .calibration import commands

    cal = sub.add_parser("calibrate", help=commands.CALIBRATE_HELP)
    commands.add_calibrate_arguments(cal)
    cal.set_defaults(handler=commands.calibrate_from_args)
    syn = sub.add_parser("synth", help=commands.SYNTH_HELP)
    commands.add_synth_arguments(syn)
    syn.set_defaults(handler=commands.synth_from_args)
    return p


def _output(args, default_suffix=".h5"):
    if args.output:
        return Path(args.output)
    return Path(Path(args.config).stem + default_suffix) if args.config else Path("scr_3000m.h5")


def _enable_compilation_cache(jax) -> None:
    """JAX's persistent compilation cache, so a second run skips most compilation.

    The folder is ``$VIVJAX_CACHE_DIR`` (default ``~/.cache/vivjax/xla``); set it to an empty
    string to switch the cache off. The compiled code has no host callbacks (progress is
    reported between chunks), which the cache needs.
    """
    import os

    folder = os.environ.get("VIVJAX_CACHE_DIR", str(Path.home() / ".cache" / "vivjax" / "xla"))
    if folder:
        jax.config.update("jax_compilation_cache_dir", folder)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


#: XLA CPU flags the CLI sets unless XLA_FLAGS already names them, for the jaxlib
#: releases they were measured on (XLA aborts on a flag it does not know, and these are
#: experimental). YNNPACK fusions (XLA's experimental CPU fusion path, on by default in
#: jaxlib 0.10) run the riser's small element-wise kernels slower than XLA's own
#: emitters; turning them off took the IMEX batch of 64 on the benchmark riser from 0.65
#: to 0.49 ms per case, single cases unchanged (docs/benchmarks.md, "XLA flags").
XLA_CPU_FLAGS = {"--xla_cpu_experimental_ynn_fusion_type": ""}
XLA_CPU_FLAGS_JAXLIB = ("0.10.",)


def xla_flags(current: str, jaxlib_version: str) -> str:
    """``current`` (the XLA_FLAGS value) with :data:`XLA_CPU_FLAGS` appended where it does
    not set them itself, if ``jaxlib_version`` is one of :data:`XLA_CPU_FLAGS_JAXLIB`."""
    if not jaxlib_version.startswith(XLA_CPU_FLAGS_JAXLIB):
        return current
    given = {item.split("=", 1)[0] for item in current.split()}
    extra = [f"{name}={value}" for name, value in XLA_CPU_FLAGS.items() if name not in given]
    return " ".join([current.strip(), *extra]).strip()


def main(argv=None) -> int:
    import os
    from importlib import metadata

    # before JAX creates its CPU client, which reads XLA_FLAGS once
    os.environ["XLA_FLAGS"] = xla_flags(os.environ.get("XLA_FLAGS", ""),
                                        metadata.version("jaxlib"))
    args = _parser().parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)
    _enable_compilation_cache(jax)
    if getattr(args, "handler", None) is not None:
        return args.handler(args)
    from .build import build_model
    from .config import ConfigError, default_config_path, load_config
    from .io import ResumeError
    from .simulate import SimulationError
    from .statics import StaticsError

    try:
        path = args.config if args.config else str(default_config_path())
        config = load_config(path)
        if args.verb == "check":
            model, _ = build_model(config)
            print(f"{path}: ok ({model.n_segments} segments, {model.n_nodes} nodes)")
            return 0
        from . import pipeline

        out_path = _output(args)
        if args.verb == "statics":
            out = pipeline.run_statics(config)
            pipeline.write_statics(config, out_path, out)
            print(pipeline.statics_summary(out))
        elif args.verb == "modes":
            if args.count < 1:
                raise ConfigError(f"--count = {args.count}: must be at least 1")
            out, modes = pipeline.run_modes(config, args.count)
            pipeline.write_statics(config, out_path, out, modes)
            print(pipeline.statics_summary(out))
            print(pipeline.modes_summary(modes))
        else:
            _, summary = pipeline.run_dynamics(config, out_path,
                                               progress=False if args.no_progress else None,
                                               resume=args.resume)
            print(summary)
        print(f"results written to {out_path}")
        return 0
    except ConfigError as e:
        print(f"vivjax: config error: {e}", file=sys.stderr)
        return 2
    except (StaticsError, SimulationError, ResumeError) as e:
        print(f"vivjax: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"vivjax: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
