"""``vivjax viv CONFIG [--fatigue F] [-o OUT.viv.h5] [--competition C] [--damping-ratio Z]``:
the frequency-domain VIV prediction (:mod:`vivjax.viv`), its file and its summary.

The modal structural damping ratio is ``--damping-ratio``, else ``riser.damping.modal``
where the config has it, else 0.005. With ``[[viv.profiles]]`` in the config the
prediction runs over the current profiles and their long-term damage.
"""

from __future__ import annotations

import math

from vivjax._cli._common import claim_model_output, load_model_config

HELP = "frequency-domain VIV prediction from the modes and the Ce table (power balance)"


def add_arguments(parser) -> None:
    parser.add_argument("config", help="TOML or YAML model config")
    parser.add_argument("--fatigue", help="fatigue config of vivjax post (TOML or YAML)")
    parser.add_argument("-o", "--output", help="prediction file (default: CONFIG stem + .viv.h5)")
    parser.add_argument(
        "--competition",
        choices=("dominant", "time_sharing"),
        default="dominant",
        help="mode competition rule (default dominant; docs/viv.md)",
    )
    parser.add_argument("--damping-ratio", type=float, help="modal structural damping ratio")


def _config_damping(config) -> float | None:
    damping = config.data.get("riser", {}).get("damping")
    value = damping.get("modal") if isinstance(damping, dict) else None
    return float(value) if isinstance(value, int | float) else None


def viv_from_args(args) -> int:
    """``vivjax viv CONFIG [--fatigue F] [-o OUT] [--competition C] [--damping-ratio Z]``."""
    from vivjax import _pipeline as pipeline
    from vivjax._io.config import ConfigError
    from vivjax.post._fatigue_config import load_fatigue_config
    from vivjax.post._stresses import WallChangesError
    from vivjax.viv._command import (
        config_profiles,
        profiles_summary_lines,
        summary_lines,
        write_viv,
        write_viv_profiles,
    )
    from vivjax.viv._predict import DEFAULT_DAMPING_RATIO, predict_viv

    _, config = load_model_config(args)
    fatigue = load_fatigue_config(args.fatigue) if args.fatigue else None
    zeta = args.damping_ratio
    if zeta is None:
        zeta = _config_damping(config)
    if zeta is None:
        zeta = DEFAULT_DAMPING_RATIO
    if not (math.isfinite(zeta) and 0 <= zeta < 1):
        raise ConfigError(f"--damping-ratio = {zeta:g}: must be at least 0 and below 1")
    with claim_model_output(args, config, "viv", [args.fatigue]) as out:
        outcome = pipeline.run_statics(config)
        if config.data["viv"]["profiles"]:
            from vivjax.viv._profiles import predict_viv_profiles

            currents, prob, names = config_profiles(config, outcome.model)
            try:
                sweep = predict_viv_profiles(
                    outcome.model,
                    outcome.solution.position,
                    currents,
                    prob,
                    names=names,
                    structural_damping_ratio=zeta,
                    fatigue=fatigue,
                    competition=args.competition,
                )
            except WallChangesError as err:
                raise ConfigError(f"riser.zones: {err}") from None
            cur = config.data["environment"]["current"]
            still = cur["profile"] == "none" or cur["ramp"] > 0
            sweep.settings["statics"] = (
                "still water (the current is ramped: the statics are at t = 0)"
                if still
                else "with the config's current (environment.current.ramp = 0)"
            )
            write_viv_profiles(out, sweep, config.text)
            print(
                f"static state and wet modes, shared by every profile: {sweep.settings['statics']}"
            )
            for line in profiles_summary_lines(sweep):
                print(line)
            print(f"prediction over {len(names)} current profile(s) written to {out}")
            return 0
        try:
            pred = predict_viv(
                outcome.model,
                outcome.solution.position,
                structural_damping_ratio=zeta,
                fatigue=fatigue,
                competition=args.competition,
            )
        except WallChangesError as err:
            raise ConfigError(f"riser.zones: {err}") from None
        write_viv(out, pred, config.text)
    for line in summary_lines(pred):
        print(line)
    print(f"prediction written to {out}")
    return 0
