"""``vivjax calibrate CONFIG -o FIT.h5 [--checkpoint C] [--resume] [--plots F]
[--iterations N] [--no-covariance] [--no-progress] [--workers N | --scheduler ADDR]``: fit
coefficient tables to towing-tank records (:func:`vivjax.calibration._commands.calibrate_command`;
the output is claimed with :func:`vivjax._io.files.claim_output`, never a record or table it
reads, and the checkpoint is checked the same way)."""

from __future__ import annotations

HELP = "fit coefficient tables to towing-tank records (calibration config)"


def add_arguments(parser) -> None:
    from vivjax._workers import add_worker_arguments

    parser.add_argument("config", help="calibration config (TOML or YAML)")
    parser.add_argument("-o", "--output", required=True, help="fitted tables (HDF5) to write")
    parser.add_argument(
        "--checkpoint",
        default=None,
        help="checkpoint file (default: OUTPUT with suffix .checkpoint.h5)",
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue from the checkpoint if it exists"
    )
    parser.add_argument("--plots", default=None, help="folder for PNG plots of the fit")
    parser.add_argument(
        "--iterations", type=int, default=None, help="override [calibration.optimizer] iterations"
    )
    parser.add_argument(
        "--no-covariance", action="store_true", help="skip the Gauss-Newton covariance"
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    add_worker_arguments(parser, "evaluate the groups of runs (Adam, Levenberg-Marquardt)")


def calibrate_from_args(args) -> int:
    from vivjax.calibration._commands import calibrate_command

    return calibrate_command(
        args.config,
        args.output,
        checkpoint=args.checkpoint,
        resume=args.resume,
        plots=args.plots,
        iterations=args.iterations,
        covariance=not args.no_covariance,
        progress=False if args.no_progress else None,
        workers=args.workers,
        scheduler=args.scheduler,
    )
