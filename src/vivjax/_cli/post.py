"""``vivjax post RESULT [--fatigue F] [-o OUT.post.h5] [--no-plots]``: stresses,
envelopes and fatigue of a result file (:func:`vivjax.post._command.post_from_args`; the
output is claimed with :func:`vivjax._io.files.claim_output`)."""

from __future__ import annotations

HELP = "stresses, envelopes and fatigue of a result file"


def add_arguments(parser) -> None:
    parser.add_argument("result", help="result file of vivjax run (HDF5)")
    parser.add_argument("--fatigue", help="fatigue config (TOML or YAML)")
    parser.add_argument(
        "-o", "--output", help="post-processing file (default: RESULT stem + .post.h5)"
    )
    parser.add_argument("--no-plots", action="store_true", help="write no PNG range graphs")


def post_from_args(args) -> int:
    from vivjax.post._command import post_from_args as post

    return post(args)
