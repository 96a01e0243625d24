"""``vivjax statics CONFIG [-o OUT.statics.h5]``: the static equilibrium and its file."""

from __future__ import annotations

from vivjax._cli._common import claim_model_output, load_model_config

HELP = "static equilibrium"


def add_arguments(parser) -> None:
    parser.add_argument("config", help="TOML or YAML config")
    parser.add_argument("-o", "--output", help="result file (default: CONFIG stem + .statics.h5)")


def statics_from_args(args) -> int:
    from vivjax import _pipeline as pipeline

    _, config = load_model_config(args)
    with claim_model_output(args, config, "statics") as out_path:
        out = pipeline.run_statics(config)
        print(pipeline.statics_summary(out), flush=True)
        pipeline.write_statics(config, out_path, out)
    print(f"statics written to {out_path}")
    return 0
