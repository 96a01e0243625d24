"""Frequency-domain VIV prediction (`vivjax.predict_viv`) of the Delta-flume tension riser
against the measurements of its nine blind-trial cases, and its still-water natural
frequencies against the measured ones.

The riser (Chaplin, Bearman, Huera-Huarte and Pattenden, J. Fluids Struct. 21 (2005) 3-24):
13.12 m between universal joints, D = 28 mm, EI = 29.9 N m^2, 1.847 kg/m with its internal
water (mass ratio 3.0), in fresh water; the lower 5.94 m in a uniform current U, the rest
in still water. The measured values (docs/references.md#delta-flume-riser) are those of the
experimenters' presentation of the blind trial as transcribed by a third party, not read
from the papers here.

    PYTHONPATH=src python experiments/delta_flume/compare.py

Writes results.json, cases.csv, frequencies.csv and delta_flume.png next to this script and
prints the tables of docs/viv.md "Against a flexible-riser experiment".
"""

import csv
import json
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from case import (  # noqa: E402
    CASES,
    DAMPING_RATIO,
    SEGMENTS,
    STILL_WATER,
    TOP_SPRING,
    predict_case,
    transverse_frequencies,
)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def still_water_frequencies():
    rows = []
    for tension, measured in STILL_WATER.items():
        found = transverse_frequencies(0.0, tension)
        for n, f_meas in enumerate(measured, start=1):
            rows.append(
                dict(top_tension=tension, mode=n, measured=f_meas, vivjax=found.get(n, np.nan))
            )
    return rows


def predictions():
    rows = []
    for speed, tension, mode_meas, ad_meas in CASES:
        row = dict(speed=speed, mode_measured=mode_meas, ad_measured=ad_meas)
        row.update(predict_case(speed, tension))
        rows.append(row)
        print(
            f"U {speed:.2f} m/s: mode {row['mode']} (measured {mode_meas}), "
            f"{row['frequency']:.3f} Hz, A/D {row['peak_ad']:.3f} (measured {ad_meas:.3f})"
        )
    return rows


def main() -> int:
    started = time.perf_counter()
    freq = still_water_frequencies()
    cases = predictions()
    with open(HERE / "frequencies.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(freq[0]))
        w.writeheader()
        w.writerows(freq)
    with open(HERE / "cases.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(cases[0]))
        w.writeheader()
        w.writerows(cases)
    err = [100 * (r["vivjax"] / r["measured"] - 1) for r in freq]
    summary = dict(
        frequency_error_percent=dict(min=min(err), max=max(err), mean_abs=np.mean(np.abs(err))),
        modes_right=sum(r["mode"] == r["mode_measured"] for r in cases),
        modes_within_one=sum(abs(r["mode"] - r["mode_measured"]) <= 1 for r in cases),
        ad_error_percent=[100 * (r["peak_ad"] / r["ad_measured"] - 1) for r in cases],
        damping_ratio=DAMPING_RATIO,
        top_spring=TOP_SPRING,
        segments=SEGMENTS,
        excitation="synthetic",
        wall_time_s=time.perf_counter() - started,
    )
    (HERE / "results.json").write_text(
        json.dumps(dict(summary=summary, cases=cases, still_water=freq), indent=1) + "\n"
    )

    print("\nstill-water natural frequencies (Hz), measured / vivjax:")
    for t in STILL_WATER:
        line = [f"{r['measured']:.3f}/{r['vivjax']:.3f}" for r in freq if r["top_tension"] == t]
        print(f"  {t:6.0f} N: " + "  ".join(line))
    print(
        f"  error {summary['frequency_error_percent']['min']:+.1f} % to "
        f"{summary['frequency_error_percent']['max']:+.1f} %"
    )
    print("\n| U (m/s) | top tension (N) | mode meas. / vivjax | f (Hz) | A/D meas. / vivjax |")
    for r in cases:
        print(
            f"| {r['speed']:.2f} | {r['top_tension']:.0f} | {r['mode_measured']} / "
            f"{r['mode']} | {r['frequency']:.3f} | {r['ad_measured']:.3f} / "
            f"{r['peak_ad']:.3f} |"
        )
    print(
        f"modes right {summary['modes_right']} of 9, within one {summary['modes_within_one']}; "
        f"wall {summary['wall_time_s']:.0f} s"
    )

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    u = [r["speed"] for r in cases]
    a1.plot(u, [r["mode_measured"] for r in cases], "ko", label="measured")
    a1.plot(u, [r["mode"] for r in cases], "r^", label="vivjax viv (synthetic Ce)")
    a1.set_xlabel("U (m/s)")
    a1.set_ylabel("dominant cross-flow mode")
    a1.legend()
    a2.plot(u, [r["ad_measured"] for r in cases], "ko", label="measured (largest)")
    a2.plot(u, [r["peak_ad"] for r in cases], "r^", label="vivjax viv (peak)")
    a2.set_xlabel("U (m/s)")
    a2.set_ylabel("cross-flow A/D")
    a2.set_ylim(0, 1.4)
    a2.legend()
    fig.suptitle("Delta-flume tension riser, lower 45 % in current")
    fig.savefig(HERE / "delta_flume.png", dpi=120)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
