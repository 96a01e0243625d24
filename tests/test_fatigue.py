"""Rainflow counting, DNV-RP-C203 S-N curves, Miner's sum, lives (vivjax.post._fatigue)."""

import math
from collections import defaultdict

import numpy as np
import pytest
import rainflow

from vivjax.post import _fatigue as fa

MPA = 1.0e6
CURVES = ["B1", "C", "D", "E", "F1"]

# Fatigue limits at 1e7 cycles (MPa) as DNV-RP-C203 (2016) Tables 2-1 and 2-2 print them, a
# column separate from the log a values.
FATIGUE_LIMIT_MPA = {"B1": 106.97, "C": 73.10, "D": 52.63, "E": 46.78, "F1": 36.84}


def by_range(ranges, counts):
    out = defaultdict(float)
    for r, c in zip(ranges, counts, strict=True):
        out[float(r)] += float(c)
    return dict(out)


def test_rainflow_astm_e1049_example():
    """ASTM E1049-85 sec. 5.4.4 and its Fig. 6 example: the published cycle counts."""
    history = [-2, 1, -3, 5, -1, 3, -4, 4, -2]
    counts = by_range(*fa.rainflow_cycles(history))
    assert counts == {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


def test_rainflow_reversal_prefilter_keeps_the_count():
    """Picking the reversals with numpy first gives the package's own count on raw data."""
    rng = np.random.default_rng(3)
    x = np.round(np.cumsum(rng.normal(size=3000)), 1)  # plateaus and repeated values
    x[100:110] = x[100]
    ours = sorted(zip(*fa.rainflow_cycles(x), strict=True))
    ref = sorted((r, c) for r, _, c, _, _ in rainflow.extract_cycles(x))
    np.testing.assert_allclose(np.array(ours), np.array(ref), rtol=0, atol=1e-12)


def constant_amplitude(stress_range, n):
    """Reversals 0, S, 0, S, ..., 0: n cycles of range S."""
    return np.array([0.0, stress_range] * n + [0.0])


@pytest.mark.parametrize("name", CURVES)
@pytest.mark.parametrize("environment", fa.ENVIRONMENTS)
def test_constant_amplitude_miner_closed_form(name, environment):
    """D = n S^m / a on each branch: S_MPa^m1 / a1 above the switch, S_MPa^m2 / a2 below."""
    curve = fa.sn_curve(name, environment)
    n = 40
    if curve.two_slope:
        cases = [
            (3.0 * curve.switch_stress, curve.m1, curve.log_a1),
            (0.5 * curve.switch_stress, curve.m2, curve.log_a2),
        ]
    else:
        cases = [(s * MPA, curve.m1, curve.log_a1) for s in (10.0, 200.0)]
    for s, m, log_a in cases:
        ranges, counts = fa.rainflow_cycles(constant_amplitude(s, n))
        assert np.sum(counts) == n and np.allclose(ranges, s)
        expected = n * (s / MPA) ** m / 10.0**log_a
        assert fa.miner_damage(ranges, counts, curve) == pytest.approx(expected, rel=1e-12)
        assert fa.history_damage(constant_amplitude(s, n), curve) == pytest.approx(
            expected, rel=1e-12
        )


@pytest.mark.parametrize("name", CURVES)
@pytest.mark.parametrize(("environment", "n_switch"), [("air", 1e7), ("seawater_cp", 1e6)])
def test_two_slope_switch_and_continuity(name, environment, n_switch):
    """Slope m1 above the switch stress, m2 = 5 below, the switch at 1e7 (air) or 1e6 (CP).

    Continuity at the switch holds to the tables' rounding: log a1 and log a2 are printed to
    3 decimals, so the two lines meet within (m2 / m1 + 1) 0.0005 <= 0.0014 in log10 N.
    """
    curve = fa.sn_curve(name, environment)
    assert curve.n_switch == n_switch and curve.m2 == 5.0
    assert curve.m1 == (4.0 if name == "B1" else 3.0)
    s_sw = curve.switch_stress / MPA
    assert curve.cycles(curve.switch_stress) == pytest.approx(n_switch, rel=1e-12)
    log_n2_at_switch = curve.log_a2 - curve.m2 * math.log10(s_sw)
    assert abs(log_n2_at_switch - math.log10(n_switch)) < 0.0014
    # local slopes on each side, d log N / d log S
    for factor, slope in ((1.5, curve.m1), (1 / 1.5, curve.m2)):
        s = factor * curve.switch_stress
        n1, n2 = curve.cycles(s), curve.cycles(s * 1.01)
        assert math.log10(n1 / n2) / math.log10(1.01) == pytest.approx(slope, rel=1e-9)
    # just either side of the switch the curve does not jump
    eps = 1e-9
    below, above = (
        curve.cycles(curve.switch_stress * (1 - eps)),
        curve.cycles(curve.switch_stress * (1 + eps)),
    )
    assert abs(math.log10(below / above)) < 0.0014


@pytest.mark.parametrize("name", CURVES)
def test_published_fatigue_limits(name):
    """S at 1e7 cycles from log a (air branch 1, CP branch 2) = the printed fatigue limit.

    Both are rounded (log a to 3 decimals, the limit to 2): they agree to 0.05 %.
    """
    air, cp = fa.sn_curve(name, "air"), fa.sn_curve(name, "seawater_cp")
    limit = FATIGUE_LIMIT_MPA[name]
    assert air.switch_stress / MPA == pytest.approx(limit, rel=5e-4)
    assert 10.0 ** ((cp.log_a2 - 7.0) / cp.m2) == pytest.approx(limit, rel=5e-4)
    np.testing.assert_allclose(air.cycles(limit * MPA), 1e7, rtol=5e-3)
    np.testing.assert_allclose(cp.cycles(limit * MPA), 1e7, rtol=5e-3)


@pytest.mark.parametrize("name", ["C", "D", "E", "F1"])
def test_free_corrosion_is_air_over_three(name):
    """For the m = 3 curves, Table 2-4 gives a third of the life in air (branch 1)."""
    air, fc = fa.sn_curve(name, "air"), fa.sn_curve(name, "free_corrosion")
    assert not fc.two_slope and fc.m1 == 3.0
    assert air.log_a1 - fc.log_a1 == pytest.approx(math.log10(3.0), abs=5e-4)
    for s in (5.0, 30.0, 300.0):  # one slope over the whole range
        assert fc.cycles(s * MPA) == pytest.approx(10.0 ** (fc.log_a1 - 3.0 * math.log10(s)))


def test_reference_values_of_the_tables():
    d_air, d_cp, d_fc = (fa.sn_curve("D", e) for e in fa.ENVIRONMENTS)
    assert (d_air.m1, d_air.log_a1, d_air.m2, d_air.log_a2, d_air.k) == (
        3.0,
        12.164,
        5.0,
        15.606,
        0.20,
    )
    assert (d_cp.log_a1, d_cp.log_a2) == (11.764, 15.606)
    assert (d_fc.m1, d_fc.log_a1) == (3.0, 11.687)
    c_air = fa.sn_curve("C", "air")
    assert (c_air.log_a1, c_air.log_a2, c_air.k) == (12.592, 16.320, 0.05)
    assert len(fa.SN_CURVES) == 3 * 14
    with pytest.raises(KeyError):
        fa.sn_curve("Z", "air")
    with pytest.raises(ValueError):
        fa.sn_curve("D", "mud")


@pytest.mark.parametrize(
    ("name", "environment", "k"),
    [
        ("B1", "air", 0.0),
        ("C", "air", 0.05),
        ("C1", "seawater_cp", 0.10),
        ("D", "air", 0.20),
        ("F1", "air", 0.25),
        ("C", "free_corrosion", 0.15),  # Table 2-4: larger than in air for C and C1
        ("C1", "free_corrosion", 0.15),
        ("E", "free_corrosion", 0.20),
        ("W3", "free_corrosion", 0.25),
    ],
)
def test_thickness_correction(name, environment, k):
    """N(S, t) = N(S (t / 25 mm)^k) for t > 25 mm, N(S) otherwise, with the exponent k
    of the curve's own table (DNVGL-RP-C203 April 2016, Tables 2-1, 2-2 and 2-4)."""
    curve = fa.sn_curve(name, environment)
    assert curve.k == k and curve.t_ref == 0.025
    # on branch 1 for every thickness below (free corrosion has one slope)
    s = 2.0 * curve.switch_stress if curve.two_slope else 100.0 * MPA
    n0 = curve.cycles(s)
    for t in (0.010, 0.020, 0.025):
        assert curve.cycles(s, thickness=t) == n0
    for t in (0.040, 0.075):
        ratio = curve.cycles(s, thickness=t) / n0
        assert ratio == pytest.approx((t / 0.025) ** (-k * curve.m1), rel=1e-12)


def test_damage_rates_lives_and_load_cases():
    curve = fa.sn_curve("D", "air")
    s = 2.0 * curve.switch_stress
    n = 25
    one = n * (s / MPA) ** 3 / 10.0**curve.log_a1
    # three points around one section, the second with twice the range
    hist = np.stack(
        [constant_amplitude(s, n), constant_amplitude(2 * s, n), 0.0 * constant_amplitude(s, n)], -1
    )
    d = fa.history_damage(hist[:, None, :], curve)
    assert d.shape == (1, 3)
    np.testing.assert_allclose(d[0], [one, 8 * one, 0.0], rtol=1e-12)
    duration = 3600.0
    rate = fa.damage_per_year(d, duration)
    np.testing.assert_allclose(rate, d * 8766.0, rtol=1e-12)  # 365.25 days of 24 h
    life = fa.fatigue_life(rate, dff=3.0)
    assert life[0, 2] == np.inf
    np.testing.assert_allclose(life[0, :2], 1.0 / (3.0 * rate[0, :2]), rtol=1e-12)
    np.testing.assert_allclose(fa.section_life(rate, dff=3.0), life[:, 1], rtol=1e-12)

    r1, r2 = np.array([1e-3, 4e-3]), np.array([2e-2, 1e-3])
    combined = fa.combined_life([(r1, 0.7), (r2, 0.3)], dff=10.0)
    np.testing.assert_allclose(combined, 1.0 / (10.0 * (0.7 * r1 + 0.3 * r2)), rtol=1e-12)
    with pytest.raises(ValueError):
        fa.combined_life([(r1, 0.7), (r2, 0.4)])
    with pytest.raises(ValueError):
        fa.damage_per_year(d, 0.0)


def test_fatigue_output_structure():
    curve = fa.sn_curve("F1", "seawater_cp")
    theta = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    rate = np.array([[1e-3] * 8, [0.0] * 8])
    rate[0, 5] = 5e-3
    out = fa.fatigue_output(np.array([10.0, 20.0]), theta, rate, curve, dff=3.0, scf=1.2)
    assert set(fa.FATIGUE_UNITS) <= set(out)
    for key, value in out.items():
        assert isinstance(value, np.ndarray | np.generic), key
    np.testing.assert_allclose(out["life"], [1.0 / (3.0 * 5e-3), np.inf])
    assert out["critical_theta"][0] == theta[5]
    assert out["sn_n_switch"] == 1e6 and out["sn_curve"] == b"F1"
    fc = fa.fatigue_output([1.0], theta, rate[:1], fa.sn_curve("D", "free_corrosion"))
    assert np.isnan(fc["sn_m2"]) and np.isnan(fc["thickness"])
