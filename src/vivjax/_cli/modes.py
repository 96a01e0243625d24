"""``vivjax modes CONFIG [-o OUT.modes.h5] [--count N]``: the statics, then the natural
frequencies and mode shapes about them."""

from __future__ import annotations

from vivjax._cli._common import claim_model_output, load_model_config

HELP = "natural frequencies and mode shapes about the statics"


def add_arguments(parser) -> None:
    parser.add_argument("config", help="TOML or YAML config")
    parser.add_argument("-o", "--output", help="result file (default: CONFIG stem + .modes.h5)")
    parser.add_argument("--count", type=int, default=10, help="number of modes (default 10)")


def modes_from_args(args) -> int:
    from vivjax import _pipeline as pipeline
    from vivjax._io.config import ConfigError

    if args.count < 1:
        raise ConfigError(f"--count = {args.count}: must be at least 1")
    _, config = load_model_config(args)
    with claim_model_output(args, config, "modes") as out_path:
        out, modes = pipeline.run_modes(config, args.count)
        print(pipeline.statics_summary(out))
        print(pipeline.modes_summary(modes), flush=True)
        pipeline.write_statics(config, out_path, out, modes)
    print(f"statics and modes written to {out_path}")
    return 0
