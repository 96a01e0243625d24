"""Synthetic truth tables of the rigid-cylinder twin experiments, written as HDF5 tables.

    python calibration/rigid_cylinder/make_truth_tables.py

``truth_cd_rough.h5``: a SYNTHETIC drag table CD(Re, k/D) on k/D = 0, 0.0008, 0.0025. The
smooth column is the built-in ``dnv_smooth`` curve (DNV-RP-C205,
docs/references.md#dnv-smooth-drag) on a log-spaced Re grid. A rough column follows the
qualitative trend of Achenbach and Heinecke (J. Fluid Mech. 109, 1981;
docs/references.md#achenbach-heinecke-roughness): the crisis moves to lower Re and the
post-critical CD is higher. It is built as

    CD(Re, k/D) = max(CD_smooth(s Re), CD_post(k/D)),  s = 1 + (k/D) / 4e-4,

with CD_post = (29 + 4 log10(k/D)) / 20 (the post-critical level of the built-in
``dnv_rough``, docs/references.md#dnv-roughness-drag, marked unverified there). The shift
factor s is a modelling choice, not a measurement.

``truth_ca_response.h5``: a SYNTHETIC added-mass table Ca(A/D, f_hat) (axes reynolds with
one point, amplitude_ratio, frequency_ratio; f_hat = f D / U) for the forced cross-flow
campaign of the ``response`` lift model, on the grid of the built-in ``synthetic``
excitation table (A/D 0 to 1.4, f_hat 0.08 to 0.30):

    Ca(A/D, f_hat) = 1.2 + 0.8 tanh((f_hat - 0.16) / 0.05) - 0.25 A/D

It rises with f_hat through the lock-in band (smaller at low f_hat, i.e. high reduced
velocity) and falls weakly with A/D: the qualitative trend of the effective added mass in
forced cross-flow tests (Gopalkrishnan, MIT PhD thesis 1993; docs/references.md
#gopalkrishnan-forced-vibration). Its numbers are a modelling choice, not data; unlike the
measured maps it stays positive (0.33 to 2.0 on the grid), so a log transform may be used.

``truth_cd_inclined.h5``: a SYNTHETIC drag table CD(Re, theta) for the inclined
fixed-cylinder campaign, on the inclinations theta = 0, 20 and 40 deg from normal flow
(the table axis ``inclination_deg``, read at the run's inclination):

    CD(Re, theta) = CD_smooth(Re) (1 + 0.2 theta / 40)

By the independence principle (docs/references.md#independence-principle) CD based on the
normal velocity would not depend on theta; the factor (up to 1.2 at 40 deg) is a
departure from it that the campaign is to recover, a modelling choice, not a measurement.
"""

from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from vivjax import CoefficientTable, builtin_table, save_tables  # noqa: E402

HERE = Path(__file__).parent
ROUGHNESS = (0.0, 0.0008, 0.0025)
RE_GRID = np.geomspace(1.0e4, 5.0e6, 49)
RESPONSE_RE = 1.0e4  # the one Re point of the Re-independent Ca(A/D, f_hat) table
RESPONSE_AMPLITUDE = np.round(0.1 * np.arange(15), 12)  # A/D 0 to 1.4
RESPONSE_FREQUENCY = np.round(0.08 + 0.02 * np.arange(12), 12)  # f D / U 0.08 to 0.30
INCLINATIONS = (0.0, 20.0, 40.0)  # deg from normal flow, the runs' inclinations


def rough_drag(reynolds: np.ndarray, k_over_d: float) -> np.ndarray:
    """The synthetic CD of a cylinder of relative roughness ``k_over_d`` at ``reynolds``."""
    smooth = builtin_table("drag_normal", "dnv_smooth")
    if k_over_d <= 0.0:
        return np.asarray(smooth(reynolds))
    shifted = np.asarray(smooth(reynolds * (1.0 + k_over_d / 4.0e-4)))
    post = (29.0 + 4.0 * np.log10(k_over_d)) / 20.0
    return np.maximum(shifted, post)


def drag_table() -> CoefficientTable:
    values = np.stack([rough_drag(RE_GRID, k) for k in ROUGHNESS], axis=1)
    source = (
        "SYNTHETIC: dnv_smooth (DNV-RP-C205) for k/D = 0; rough columns max(CD_smooth(s Re), "
        "(29 + 4 log10 k/D)/20), s = 1 + (k/D)/4e-4, after the trend of Achenbach and "
        "Heinecke (J. Fluid Mech. 109, 1981)"
    )
    return CoefficientTable(
        ("reynolds", "roughness"), (RE_GRID, np.asarray(ROUGHNESS)), values, source, "drag_normal"
    )


def response_added_mass(amplitude_ratio, frequency_ratio) -> np.ndarray:
    """The synthetic Ca(A/D, f_hat) of the module docstring (broadcasting)."""
    a, f = np.asarray(amplitude_ratio, float), np.asarray(frequency_ratio, float)
    return 1.2 + 0.8 * np.tanh((f - 0.16) / 0.05) - 0.25 * a


def added_mass_table() -> CoefficientTable:
    values = response_added_mass(RESPONSE_AMPLITUDE[:, None], RESPONSE_FREQUENCY[None, :])
    source = (
        "SYNTHETIC: Ca = 1.2 + 0.8 tanh((f_hat - 0.16) / 0.05) - 0.25 A/D, f_hat = f D / U; "
        "a modelling choice with the trend of forced cross-flow added mass (rising with "
        "f_hat, Gopalkrishnan, MIT PhD thesis 1993), not data"
    )
    return CoefficientTable(
        ("reynolds", "amplitude_ratio", "frequency_ratio"),
        (np.array([RESPONSE_RE]), RESPONSE_AMPLITUDE, RESPONSE_FREQUENCY),
        values[None],
        source,
        "added_mass_normal",
    )


def inclined_drag_table() -> CoefficientTable:
    smooth = np.asarray(builtin_table("drag_normal", "dnv_smooth")(RE_GRID))
    factor = 1.0 + 0.2 * np.asarray(INCLINATIONS) / 40.0
    source = (
        "SYNTHETIC: dnv_smooth (DNV-RP-C205) times 1 + 0.2 theta / 40 (theta the inclination "
        "from normal flow, deg), a departure from the independence principle chosen for the "
        "twin, not data"
    )
    return CoefficientTable(
        ("reynolds", "inclination_deg"),
        (RE_GRID, np.asarray(INCLINATIONS)),
        smooth[:, None] * factor[None, :],
        source,
        "drag_normal",
    )


def write_rough() -> None:
    save_tables(HERE / "truth_cd_rough.h5", {"drag_normal": drag_table()})


def write_response() -> None:
    save_tables(HERE / "truth_ca_response.h5", {"added_mass_normal": added_mass_table()})


def write_inclined() -> None:
    save_tables(HERE / "truth_cd_inclined.h5", {"drag_normal": inclined_drag_table()})


def main() -> int:
    write_rough()
    write_response()
    write_inclined()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
