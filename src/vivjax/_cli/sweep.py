"""``vivjax sweep SWEEP.toml [-o OUT.sweep.h5] [--resume] [--workers N | --scheduler ADDR]
[--no-progress] [--no-plots]``: a batched parameter sweep (:mod:`vivjax.sweep`).

The arguments are :func:`vivjax.sweep._command.add_sweep_arguments` (the public name for a
parser of another program) and the handler calls :func:`vivjax.sweep._command.sweep_command`.
"""

from __future__ import annotations

HELP = "a batched parameter sweep (vmapped chunks; Dask workers or a cluster)"


def add_arguments(parser) -> None:
    from vivjax.sweep._command import add_sweep_arguments

    add_sweep_arguments(parser)


def sweep_from_args(args) -> int:
    from vivjax.sweep._command import sweep_command

    return sweep_command(args)
