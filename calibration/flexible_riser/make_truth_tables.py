"""Synthetic truth table of the sheared flexible-riser twin, written as an HDF5 table.

    python calibration/flexible_riser/make_truth_tables.py

``truth_ca_sheared.h5``: a SYNTHETIC added-mass table Ca(A/D, f_hat) (axes reynolds with one
point, amplitude_ratio, frequency_ratio; f_hat = f D / U) for the ``response`` lift model,
on the grid A/D = 0, 0.3, 0.6, 1.2 x f_hat = 0.1, 0.2, 0.3 that ``calibrate_sheared.toml``
fits:

    Ca = 1 at A/D = 0, 0.6 and 1.2;   Ca(0.3, f_hat) = 0.95 + 2 (f_hat - 0.2)
                                       (0.75, 0.95, 1.15 at f_hat 0.1, 0.2, 0.3)

Ca = 1 (the potential-flow added mass of a circular cylinder) at rest, rising with f_hat
at amplitude: the qualitative trend of the effective added mass in forced cross-flow
tests (Gopalkrishnan, MIT PhD thesis 1993; docs/references.md
#gopalkrishnan-forced-vibration). Its numbers are a modelling choice, not data. Along A/D
the values at 0.3 are an extremum, so the PCHIP slope there is zero and the table below
A/D = 0.3 does not depend on the values at 0.6 and 1.2 (amplitudes the twin's runs do
not reach): a fit sees them as not identified. The truth is the table itself, so a fit on
the same grid can recover it exactly; the excitation's truth is the built-in
``synthetic`` table, the excitation curve family at its default parameters.
"""

from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from vivjax import CoefficientTable, save_tables  # noqa: E402

HERE = Path(__file__).parent
RE = 1.0e4  # the one Re point of the Re-independent table
AMPLITUDE = np.array([0.0, 0.3, 0.6, 1.2])
FREQUENCY = np.array([0.1, 0.2, 0.3])


def added_mass(amplitude_ratio, frequency_ratio) -> np.ndarray:
    """The synthetic Ca(A/D, f_hat) of the module docstring at grid points (broadcasting)."""
    a, f = np.broadcast_arrays(np.asarray(amplitude_ratio, float), frequency_ratio)
    return np.where(np.isclose(a, 0.3), 0.95 + 2.0 * (f - 0.2), 1.0)


def added_mass_table() -> CoefficientTable:
    values = added_mass(AMPLITUDE[:, None], FREQUENCY[None, :])
    source = (
        "SYNTHETIC: Ca = 1 at A/D = 0, 0.6, 1.2 and 0.95 + 2 (f_hat - 0.2) at A/D = 0.3, "
        "f_hat = f D / U; a modelling choice with the trend of forced cross-flow added mass "
        "(rising with f_hat, Gopalkrishnan, MIT PhD thesis 1993), not data"
    )
    return CoefficientTable(
        ("reynolds", "amplitude_ratio", "frequency_ratio"),
        (np.array([RE]), AMPLITUDE, FREQUENCY),
        values[None],
        source,
        "added_mass_normal",
    )


def main() -> int:
    save_tables(HERE / "truth_ca_sheared.h5", {"added_mass_normal": added_mass_table()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
