"""What the model verbs share (``run``, ``statics``, ``modes``, ``check``, ``viv``): the
config with its warnings, the default output name and the output's claim."""

from __future__ import annotations

import sys
from pathlib import Path

#: default output suffix per verb (after the config's stem)
DEFAULT_SUFFIX = {"run": ".h5", "statics": ".statics.h5", "modes": ".modes.h5", "viv": ".viv.h5"}


def load_model_config(args):
    """(path, config) of ``args.config`` (the built-in example when it is not given); the
    config's warnings printed as ``vivjax: warning: ...`` lines."""
    from vivjax._io.config import config_warnings, default_config_path, load_config

    path = args.config if getattr(args, "config", None) else str(default_config_path())
    config = load_config(path)
    for line in config_warnings(config.data):
        print(f"vivjax: warning: {line}", file=sys.stderr)
    return path, config


def default_output(config_path: str | None, verb: str) -> Path:
    """``<config stem><suffix>`` in the current folder (``scr_3000m`` for the example)."""
    stem = Path(config_path).stem if config_path else "scr_3000m"
    return Path(stem + DEFAULT_SUFFIX[verb])


def claim_model_output(args, config, verb: str, extra_inputs=()):
    """:func:`vivjax._io.files.claim_output` of the verb's output (``args.output`` or
    :func:`default_output`), the config, the files it names and ``extra_inputs`` being the
    inputs."""
    from vivjax._io.build import input_files
    from vivjax._io.files import claim_output

    out = Path(args.output) if args.output else default_output(args.config, verb)
    return claim_output(out, [config.source, *input_files(config), *extra_inputs])
