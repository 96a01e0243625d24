"""Flexible-riser campaigns: make the synthetic records (if missing) and fit CL.

    python calibration/flexible_riser/run_campaign.py [--resynth] [--only flexible,towed]

``flexible``: 8 accelerometers, 2 speeds, 4 s (Adam, seconds per iteration); ``towed``: a
campaign of realistic size, 16 accelerometers, 4 speeds, 35 s records, 24 segments
(Levenberg-Marquardt, a few minutes). Writes each record (``<case>.h5``, shipped), the
fitted CL (``fitted_<case>.h5``) and its plots (``fitted_<case>_plots/``) next to this
script. The same steps from the shell, for one case:

    vivjax synth synth_towed.toml -o towed.h5
    vivjax calibrate calibrate_towed.toml -o fitted_towed.h5
"""

import argparse
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

from vivjax.calibration import calibrate_main, synth_main  # noqa: E402

HERE = Path(__file__).parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resynth", action="store_true", help="remake the synthetic records")
    parser.add_argument("--only", default="flexible,towed", help="comma-separated campaigns")
    args = parser.parse_args()
    cases = [c for c in args.only.split(",") if c]
    unknown = sorted(set(cases) - {"flexible", "towed"})
    if unknown:
        parser.error(f"--only: unknown campaign(s) {unknown}; allowed: flexible, towed")
    status = 0
    for case in cases:
        record = HERE / f"{case}.h5"
        if args.resynth or not record.exists():
            status |= synth_main(HERE / f"synth_{case}.toml", record)
        status |= calibrate_main(HERE / f"calibrate_{case}.toml", HERE / f"fitted_{case}.h5")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
