"""``vivjax synth SYNTH.toml -o RECORD.h5 [--seed N] [--noise X]``: a synthetic record
from known coefficient tables plus noise (:func:`vivjax.calibration._commands.synth_command`;
the output is claimed with :func:`vivjax._io.files.claim_output`, never the config or a
table it names)."""

from __future__ import annotations

HELP = "make a synthetic record from known coefficient tables plus noise"


def add_arguments(parser) -> None:
    parser.add_argument("config", help="synth config (TOML with a [synth] table)")
    parser.add_argument("-o", "--output", required=True, help="record (HDF5) to write")
    parser.add_argument("--seed", type=int, default=None, help="noise seed (overrides synth.seed)")
    parser.add_argument(
        "--noise", type=float, default=None, help="noise std / channel RMS (overrides synth.noise)"
    )


def synth_from_args(args) -> int:
    from vivjax.calibration._commands import synth_command

    return synth_command(args.config, args.output, seed=args.seed, noise=args.noise)
