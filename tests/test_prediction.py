"""Forced -> free: the free-vibration response curve of a spring-mounted cylinder from
coefficient tables (vivjax.calibration._prediction).

The locked-in response is checked against the two balances it must satisfy (the power of
the excitation against the structural and drag damping over a cycle, and the frequency
of the spring against the mass with the table's added mass); the prediction from the
forced campaign's fitted tables against the one from its truth tables (peak A/D and
lock-in range within 5 %)."""

import math
from pathlib import Path

import jax
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import fsolve

jax.config.update("jax_enable_x64", True)

from vivjax._io.tables import load_table  # noqa: E402
from vivjax._physics.builtin_tables import excitation_table  # noqa: E402
from vivjax.calibration._prediction import (  # noqa: E402
    FreeResponseCurve,
    free_response_curve,
    lock_in_range,
)

CAMPAIGN = Path(__file__).resolve().parents[1] / "calibration" / "rigid_cylinder"
RHO, D, MASS_RATIO, ZETA, FN, CD = 1000.0, 0.325, 2.5, 0.005, 0.5, 1.2
BALANCE_RTOL = 0.005  # the estimator's ripple and the drag's higher harmonics (0.25 % seen)
PREDICTION_RTOL = 0.05
REFERENCE_FIT = "reference_fit_forced_response.h5"  # the campaign's fit, kept in the repository


def test_lock_in_range_is_the_half_peak_crossings():
    """A triangle peaking at 1.0 at U_r = 6 from 0.2 at 4 and 8: the half-peak crossings,
    interpolated linearly, are at 4.75 and 7.25; a curve still above half its peak at an
    end has no crossing there."""
    ur = np.arange(3.0, 9.01, 0.5)
    a = np.interp(ur, [3.0, 4.0, 6.0, 8.0, 9.0], [0.1, 0.2, 1.0, 0.2, 0.1])
    curve = FreeResponseCurve(ur, a, np.ones_like(a), np.ones_like(a, bool), FN)
    assert lock_in_range(curve) == pytest.approx((4.75, 7.25), rel=1e-12)
    rising = FreeResponseCurve(ur, ur / 9.0, np.ones_like(a), np.ones_like(a, bool), FN)
    start, end = lock_in_range(rising)
    assert start == pytest.approx(4.5, rel=1e-12) and math.isnan(end)


def balanced_response(ur: float) -> tuple[float, float]:
    """(A/D, f / f_n) of the steady locked-in response at U_r from the truth tables:
    f from k = (2 pi f)^2 (m + Ca m_d), and the power of Ce (1/2) rho D U^2 in phase with
    the velocity equal to the structural damping's plus the drag's on the relative velocity
    (U, y'), 0.5 rho CD D |u| y', over one cycle of y = A sin(2 pi f t)."""
    displaced = RHO * math.pi * D**2 / 4
    m = MASS_RATIO * displaced
    k = (2 * math.pi * FN) ** 2 * (m + displaced)
    c = 2 * ZETA * math.sqrt(k * (m + displaced))
    u = ur * FN * D
    ce = excitation_table("synthetic")
    ca = load_table(CAMPAIGN / "truth_ca_response.h5", "added_mass_normal")

    def residual(x):
        a, f = x
        f_hat = f * D / u
        at = dict(amplitude_ratio=np.array([a]), frequency_ratio=np.array([f_hat]))
        ce_v = float(ce(np.array([1e4]), **at)[0])
        ca_v = float(ca(np.array([1e4]), **at)[0])
        w, v = 2 * math.pi * f, a * D * 2 * math.pi * f  # velocity amplitude
        drag, _ = quad(
            lambda th: (
                0.5 * RHO * CD * D * math.hypot(u, v * math.cos(th)) * (v * math.cos(th)) ** 2
            ),
            0.0,
            2 * math.pi,
        )
        power = 0.5 * ce_v * 0.5 * RHO * D * u**2 * v - 0.5 * c * v**2 - drag / (2 * math.pi)
        return [power / (0.5 * RHO * D * u**3), w**2 * (m + ca_v * displaced) / k - 1.0]

    a, f = fsolve(residual, [0.45, FN], xtol=1e-12)
    return float(a), float(f / FN)


@pytest.mark.slow
def test_locked_in_response_is_the_power_and_frequency_balance():
    ur = np.array([5.0, 6.0, 7.0])
    curve = free_response_curve(
        ur,
        excitation="synthetic",
        added_mass="truth_ca_response.h5",
        drag=CD,
        diameter=D,
        mass_ratio=MASS_RATIO,
        damping_ratio=ZETA,
        natural_frequency=FN,
        base_dir=CAMPAIGN,
    )
    assert np.all(curve.ok)
    for i, u in enumerate(ur):
        a, f = balanced_response(float(u))
        print(
            f"U_r {u}: A/D {curve.amplitude_ratio[i]:.4f} (balance {a:.4f}), "
            f"f/f_n {curve.frequency_ratio[i]:.4f} (balance {f:.4f})"
        )
        assert curve.amplitude_ratio[i] == pytest.approx(a, rel=BALANCE_RTOL)
        assert curve.frequency_ratio[i] == pytest.approx(f, rel=BALANCE_RTOL)


@pytest.mark.slow
def test_forced_campaign_tables_predict_the_free_response_within_5_percent():
    """The shipped fit of the forced cross-flow campaign (reference_fit_forced_response.h5)
    predicts the response curve of the truth tables: peak A/D and both ends of the
    lock-in range (A/D at least half its peak) within 5 %."""
    ur = np.round(np.arange(3.5, 10.0 + 1e-9, 0.25), 10)
    kw = dict(
        drag=CD,
        diameter=D,
        mass_ratio=MASS_RATIO,
        damping_ratio=ZETA,
        natural_frequency=FN,
        base_dir=CAMPAIGN,
    )
    truth = free_response_curve(ur, excitation="synthetic", added_mass="truth_ca_response.h5", **kw)
    fitted = free_response_curve(ur, excitation=REFERENCE_FIT, added_mass=REFERENCE_FIT, **kw)
    peaks = [float(np.max(c.amplitude_ratio)) for c in (truth, fitted)]
    ranges = [lock_in_range(c) for c in (truth, fitted)]
    print(f"peak A/D: truth {peaks[0]:.4f}, fitted {peaks[1]:.4f}")
    print(f"lock-in U_r: truth {ranges[0]}, fitted {ranges[1]}")
    assert peaks[1] == pytest.approx(peaks[0], rel=PREDICTION_RTOL)
    assert np.all(np.isfinite(ranges))
    np.testing.assert_allclose(ranges[1], ranges[0], rtol=PREDICTION_RTOL)
