"""``vivjax check CONFIG``: validate a config and build its model (writes nothing)."""

from __future__ import annotations

from vivjax._cli._common import load_model_config

HELP = "validate a config and build the model"


def add_arguments(parser) -> None:
    parser.add_argument("config", help="TOML or YAML config")


def check_from_args(args) -> int:
    from vivjax._io.build import build_model

    path, config = load_model_config(args)
    model, _ = build_model(config)
    print(f"{path}: ok ({model.n_segments} segments, {model.n_nodes} nodes)")
    return 0
