"""``vivjax plot RESULT [-o FOLDER] [--at S ...]``: PNG time series and envelopes of a
result file (:func:`vivjax.post._plots.plot_from_args`; the folder is claimed with
:func:`vivjax._io.files.claim_output`)."""

from __future__ import annotations

HELP = "time series at chosen arc lengths and envelopes along the riser of a result file"


def add_arguments(parser) -> None:
    parser.add_argument("result", help="result file of vivjax run (HDF5)")
    parser.add_argument(
        "-o",
        "--output",
        help="folder for the PNG files (default: RESULT stem + _plots next to the result)",
    )
    parser.add_argument(
        "--at",
        type=float,
        nargs="+",
        metavar="S",
        help="arc lengths [m] of the time series (default: bottom, middle, top)",
    )


def plot_from_args(args) -> int:
    from vivjax.post._plots import plot_from_args as plot

    return plot(args)
