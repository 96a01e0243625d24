"""Rigid-cylinder campaign: make the synthetic records (if missing) and fit them.

    python calibration/rigid_cylinder/run_campaign.py [--resynth] [--case CASE ...]

Writes fixed.h5 / forced.h5 (records, shipped) and fitted_fixed.h5 / fitted_forced.h5
(tables) next to this script, with PNG plots in the folder each calibration config names
(``[calibration.output] plots``, relative to the fitted tables; default
``fitted_<case>_plots``). The same steps from the shell:

    vivjax synth synth_fixed.toml -o fixed.h5
    vivjax calibrate calibrate_fixed.toml -o fitted_fixed.h5

Case ``fixed_rough``: the truth table (make_truth_tables.py) and one record per roughness
of :data:`ROUGH_RECORDS` from synth_fixed_rough.toml with ``[synth.model] roughness_kd``
and the seed set per record, then calibrate_fixed_rough.toml -> fitted_fixed_rough.h5.

Case ``forced_response``: the truth table truth_ca_response.h5 (make_truth_tables.py), the
record forced_response.h5 from synth_forced_response.toml (forced cross-flow runs of the
``response`` lift model on a grid of A/D and f D / U), then calibrate_forced_response.toml
-> fitted_forced_response.h5 (Ce and Ca on that grid).

Case ``fixed_inclined``: the truth table truth_cd_inclined.h5 (make_truth_tables.py), the
record fixed_inclined.h5 from synth_fixed_inclined.toml (fixed-cylinder runs at the
inclinations 0, 20 and 40 deg), then calibrate_fixed_inclined.toml ->
fitted_fixed_inclined.h5 (CD on the Re and inclination grid).
"""

import argparse
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

from vivjax.calibration import calibrate_main, synth_main  # noqa: E402

HERE = Path(__file__).parent
CASES = ("fixed", "forced", "fixed_rough", "forced_response", "fixed_inclined")
#: fixed_rough: record file -> (roughness_kd, noise seed).
ROUGH_RECORDS = {
    "fixed_rough_k0.h5": (0.0, 21),
    "fixed_rough_k0008.h5": (0.0008, 22),
    "fixed_rough_k0025.h5": (0.0025, 23),
}


def synth_rough(resynth: bool) -> None:
    """The truth table and the three fixed-cylinder records of case ``fixed_rough``."""
    import make_truth_tables

    from vivjax.calibration import load_synth_config, synthesize_record, write_record

    if resynth or not (HERE / "truth_cd_rough.h5").exists():
        make_truth_tables.write_rough()
    synth, base_dir = load_synth_config(HERE / "synth_fixed_rough.toml")
    for name, (k_over_d, seed) in ROUGH_RECORDS.items():
        if resynth or not (HERE / name).exists():
            table = {**synth, "model": {**synth["model"], "roughness_kd": k_over_d}}
            write_record(HERE / name, synthesize_record(table, base_dir, seed=seed))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resynth", action="store_true", help="remake the synthetic records")
    parser.add_argument("--case", nargs="*", choices=CASES, default=list(CASES))
    args = parser.parse_args()
    status = 0
    for case in args.case:
        record = HERE / f"{case}.h5"
        if case == "fixed_rough":
            synth_rough(args.resynth)
        elif case == "forced_response" and (
            args.resynth or not (HERE / "truth_ca_response.h5").exists()
        ):
            import make_truth_tables

            make_truth_tables.write_response()
        elif case == "fixed_inclined" and (
            args.resynth or not (HERE / "truth_cd_inclined.h5").exists()
        ):
            import make_truth_tables

            make_truth_tables.write_inclined()
        if case != "fixed_rough" and (args.resynth or not record.exists()):
            status |= synth_main(HERE / f"synth_{case}.toml", record)
        status |= calibrate_main(HERE / f"calibrate_{case}.toml", HERE / f"fitted_{case}.h5")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
