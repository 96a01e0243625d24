"""Write the example tank export of `vivjax record import`: one CSV per tow of a fixed
rigid cylinder, in the layout of an acquisition system (metadata lines above the header, a
units row, raw volts of the load cell, the carriage speed in mm/s).

The signals are SYNTHETIC, from closed forms: the carriage accelerates with a raised-cosine
ramp to its plateau U and back to rest; the drag is F = rho D L CD U |U| / 2 with CD = 1.2,
the lift rho D L CL U^2 / 2 sin(2 pi f t) with CL = 0.3 at f = St U / D, St = 0.2. The load
cell reads volts: (F in kN - offset) / scale, plus a zero offset at rest, a linear drift,
a 30 Hz tone and white noise; the speed has 0.5 mm/s of white noise.

    python calibration/record_import/make_tank_files.py      # writes tank/u0.30.csv, ...
"""

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RATE = 100.0  # Hz
REST, RAMP, PLATEAU = 3.0, 2.0, 10.0  # s
DIAMETER, LENGTH, RHO = 0.1, 1.5, 1000.0
CD, CL, STROUHAL = 1.2, 0.3, 0.2
SCALE, OFFSET = 0.02, -0.001  # kN/V and kN: the load cells' calibration
SPEEDS = (0.30, 0.50, 0.70)  # m/s


def carriage_speed(t, speed):
    """Raised-cosine ramps from rest to ``speed`` and back (m/s)."""
    up = np.clip((t - REST) / RAMP, 0.0, 1.0)
    down = np.clip((t - REST - RAMP - PLATEAU) / RAMP, 0.0, 1.0)
    return speed * 0.5 * ((1 - np.cos(np.pi * up)) - (1 - np.cos(np.pi * down)))


def tank_run(speed, seed):
    """(time s, speed mm/s, drag V, lift V) of one tow."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round((2 * REST + 2 * RAMP + PLATEAU) * RATE)) + 1) / RATE
    u = carriage_speed(t, speed)
    q = 0.5 * RHO * DIAMETER * LENGTH * u * np.abs(u)  # N per unit coefficient
    drag = CD * q
    lift = CL * q * np.sin(2 * np.pi * STROUHAL * speed / DIAMETER * t)

    def volts(force, zero, drift):
        kn = force / 1000.0
        return (
            (kn - OFFSET) / SCALE
            + zero
            + drift * t
            + 0.05 * np.sin(2 * np.pi * 30.0 * t)
            + 0.01 * rng.standard_normal(t.size)
        )

    mm_s = 1000.0 * u + 0.5 * rng.standard_normal(t.size)
    return t, mm_s, volts(drag, 0.35, 0.002), volts(lift, -0.12, -0.001)


def main(folder=HERE / "tank"):
    folder = Path(folder)
    folder.mkdir(exist_ok=True)
    for k, speed in enumerate(SPEEDS):
        t, mm_s, fx, fy = tank_run(speed, seed=100 + k)
        lines = [
            "Facility,Example towing tank",
            f"Run,u{speed:.2f}",
            f"Sample rate,{RATE:g} Hz",
            "Time,Carriage speed,Fx,Fy,Spare",
            "s,mm/s,V,V,V",
        ]
        lines += [
            f"{a:.2f},{b:.1f},{c:.5f},{d:.5f},0.0"
            for a, b, c, d in zip(t, mm_s, fx, fy, strict=True)
        ]
        path = folder / f"u{speed:.2f}.csv"
        path.write_text("\n".join(lines) + "\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
