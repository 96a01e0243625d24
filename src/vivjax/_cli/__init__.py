"""The verbs of the ``vivjax`` command, one module each.

Each module ``vivjax._cli.<verb>`` holds the verb's ``HELP`` line, its arguments
(``add_arguments(parser)``) and its handler ``<verb>_from_args(args)``, which calls the
library and raises what the library raises: :class:`vivjax._errors.UserError` for bad
input, :class:`vivjax._errors.RunError` for a failed computation,
:class:`vivjax._interrupts.Interrupted` for a job stopped on request. No handler maps an
error to an exit status: :func:`vivjax.cli.main` does, in one place
(:func:`vivjax._exit.exit_status`), with the ``--debug`` switch. Every output goes through
:func:`vivjax._io.files.claim_output`.

The modules import nothing heavy at module level, so the whole parser is built without
JAX (``vivjax --help`` answers at once); each handler imports the library when it runs.
"""

from __future__ import annotations

import argparse
import importlib

#: the verbs, in the order of ``vivjax --help``
VERBS = (
    "run",
    "statics",
    "modes",
    "check",
    "plot",
    "post",
    "viv",
    "sweep",
    "calibrate",
    "synth",
    "record",
)


def verb_module(verb: str):
    """The module of ``verb`` (``vivjax._cli.<verb>``)."""
    return importlib.import_module(f"vivjax._cli.{verb}")


def add_debug(parser: argparse.ArgumentParser) -> None:
    """``--debug``, on every verb (and on the actions of ``vivjax record``)."""
    parser.add_argument(
        "--debug", action="store_true", help="show the Python traceback of an error"
    )


def build_parser(version: str) -> argparse.ArgumentParser:
    """The parser of ``vivjax``: one sub-parser per verb, its handler as ``handler``."""
    p = argparse.ArgumentParser(
        prog="vivjax",
        description="Differentiable lumped-mass simulator of flexible marine risers (JAX).",
    )
    p.add_argument("--version", action="version", version=f"vivjax {version}")
    sub = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    for verb in VERBS:
        module = verb_module(verb)
        parser = sub.add_parser(verb, help=module.HELP, description=module.HELP)
        add_debug(parser)
        module.add_arguments(parser)
        parser.set_defaults(handler=getattr(module, f"{verb}_from_args"))
    return p
