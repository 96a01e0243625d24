"""Frequency-domain VIV prediction (docs/viv.md) against an independent power balance,
finite differences and the CLI's contract.

The case is a tensioned string in water (small EI, pinned ends, no gravity, no drag so the
static shape stays straight) in a uniform current, tuned so that its first mode sits at
f D / U = 0.16, inside the band of the synthetic Ce, and its second at 0.32, outside it:
f_n = n / (2 L) sqrt(T / m_total), phi_n = sin(n pi s / L).
"""

import math

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from vivjax._io.config import parse_config
from vivjax._physics.current import DepthProfileCurrent, NoCurrent
from vivjax._pipeline import run_statics
from vivjax.cli import main
from vivjax.post._fatigue import sn_curve
from vivjax.post._fatigue_config import parse_fatigue_config
from vivjax.viv._damage import rayleigh_damage_rate
from vivjax.viv._predict import predict_viv
from vivjax.viv._response import log10_critical_life, time_fractions

L, D, U, MS, RHO, CA, NU, ZETA = 20.0, 0.1, 1.0, 20.0, 1025.0, 1.0, 1.0e-6, 0.005
M_TOTAL = MS + CA * RHO * math.pi * D**2 / 4
F1 = 0.16 * U / D  # Hz
TENSION = (2 * L * F1) ** 2 * M_TOTAL
EA = 1.0e9
L0 = L / (1 + TENSION / EA)

CONFIG = f"""
[environment]
water_depth = 500.0
water_density = {RHO}
kinematic_viscosity = {NU}
gravity = 0.0
[environment.current]
profile = "uniform"
surface_speed = {U}
ramp = 0.0
[riser]
length = {L0!r}
segments = 40
outer_diameter = {D}
inner_diameter = 0.05
mass_per_length = {MS * L / L0!r}
axial_stiffness = {EA}
bending_stiffness = 1.0
[riser.bottom]
position = [0.0, 0.0, -100.0]
[riser.top]
position = [0.0, 0.0, {-100.0 + L}]
[hydrodynamics]
drag_normal = 0.0
added_mass_normal = {CA}
"""
FATIGUE = """
[fatigue]
curve = "D"
environment = "seawater_cp"
design_fatigue_factor = 10.0
scf = 1.2
"""


def synthetic_ce(a, f):
    """The closed form the built-in "synthetic" table tabulates (docs/lift_models.md)."""
    b = math.exp(-(((f - 0.17) / 0.05) ** 2))
    return b * 3.2 * (a + 0.1) * (0.9 - a) - (1.0 - b) * 0.5 * a


def string_amplitude():
    """A / D of mode 1 from its power balance on the continuous string (quad + brentq)."""
    omega = 2 * math.pi * F1
    fhat = F1 * D / U

    def p(s, amp):
        phi = math.sin(math.pi * s / L)
        a, v = amp * phi / D, omega * amp * phi
        return 0.25 * RHO * D * U**2 * synthetic_ce(a, fhat) * v  # U > 0 all along

    def g(amp):
        fluid = quad(p, 0, L, args=(amp,), limit=200, epsabs=0, epsrel=1e-10)[0]
        return (fluid - ZETA * omega**3 * amp**2 * M_TOTAL * L / 2) / amp

    return brentq(g, 1e-6 * D, 1.4 * D, xtol=1e-14) / D


@pytest.fixture(scope="module")
def string():
    out = run_statics(parse_config(CONFIG))
    fatigue = parse_fatigue_config(FATIGUE)
    pred = predict_viv(out.model, out.solution.position, fatigue=fatigue)
    return out, fatigue, pred


def test_string_amplitude_matches_the_power_balance(string):
    _, _, pred = string
    res = pred.response
    assert len(pred.modes) == 1 and pred.dominant == 0  # mode 2 is at f D / U = 0.32
    assert pred.frequency_rest[0] == pytest.approx(F1, rel=1e-3)
    assert res["omega"][0] / (2 * math.pi) == pytest.approx(pred.frequency_rest[0], rel=1e-12)
    assert res["status"][0] == 1
    ad = res["amplitude"][0] / D
    assert ad == pytest.approx(string_amplitude(), rel=1e-2)
    # the RMS A/D profile is the sine's, peak / sqrt(2)
    assert np.max(res["rms_ad"]) == pytest.approx(ad / math.sqrt(2), rel=1e-12)
    # critical at mid-span, on the cross-flow fibres; life = 1 / (DFF d)
    c = pred.critical
    assert c["arc_length"] == pytest.approx(L0 / 2, abs=L0 / 40)
    assert c["life"] == pytest.approx(1 / (10.0 * c["damage_per_year"]), rel=1e-12)


@pytest.mark.parametrize("speed", [0.0, 0.4])
def test_no_current_or_no_mode_in_the_band_gives_no_response(string, speed):
    """U = 0, or U = 0.4 m/s where f_1 D / U = 0.4 and every mode is above the band."""
    out, fatigue, _ = string
    current = (
        NoCurrent()
        if speed == 0
        else DepthProfileCurrent(
            jnp.array([0.0, 1.0]), jnp.array([speed, speed]), jnp.zeros(2), jnp.asarray(0.0)
        )
    )
    model = eqx.tree_at(lambda m: m.environment.current, out.model, current)
    pred = predict_viv(model, out.solution.position, fatigue=fatigue)
    assert pred.dominant is None and len(pred.modes) == 0
    assert np.all(pred.response["rms_ad"] == 0)
    assert math.isinf(pred.critical["life"])


@pytest.mark.slow
def test_gradient_of_log_life_against_central_differences(string):
    _, _, pred = string
    problem, coef = pred.problem, pred.coefficients

    def loss(values, cm, zeta, scale):
        c = eqx.tree_at(
            lambda c: (c.excitation.values, c.added_mass.value, c.damping_ratio, c.speed_scale),
            coef,
            (values, cm, zeta, scale),
        )
        return log10_critical_life(problem, c)

    # the synthetic Ce is symmetric in f D / U about 0.17: its values at 0.16 and 0.18 tie,
    # where the PCHIP slopes have a kink in the values (docs/tables.md); a skew breaks it
    f_grid = coef.excitation.grids[2]
    args = (
        coef.excitation.values * (1.0 + 0.2 * f_grid),
        coef.added_mass.value,
        jnp.asarray(ZETA),
        jnp.asarray(1.0),
    )
    grads = jax.jit(jax.grad(loss, argnums=(0, 1, 2, 3)))(*args)
    f = jax.jit(loss)
    g_ce = np.asarray(grads[0])
    picks = np.argsort(np.abs(g_ce).ravel())[-3:]  # the entries the answer depends on most
    for flat in picks:
        idx = np.unravel_index(flat, g_ce.shape)
        h = 1e-5
        up, dn = args[0].at[idx].add(h), args[0].at[idx].add(-h)
        fd = (f(up, *args[1:]) - f(dn, *args[1:])) / (2 * h)
        assert g_ce[idx] == pytest.approx(float(fd), rel=1e-4)
    for i in (1, 2, 3):
        h = 1e-6 * float(args[i])
        up = list(args)
        dn = list(args)
        up[i], dn[i] = args[i] + h, args[i] - h
        fd = (f(*up) - f(*dn)) / (2 * h)
        assert float(grads[i]) == pytest.approx(float(fd), rel=1e-4)
    assert float(grads[2]) > 0  # more damping, smaller amplitude, longer life


def test_rayleigh_damage_against_integrals_over_the_sn_curve():
    """d = f int p(S) / N(S) dS with the Rayleigh range density, by quad on SNCurve.cycles."""
    sigma, f = 20.0e6, 0.7
    for curve in (sn_curve("D", "free_corrosion"), sn_curve("D", "seawater_cp")):
        for thickness in (0.02, 0.04):

            def integrand(s, curve=curve, thickness=thickness):
                p = s / (4 * sigma**2) * math.exp(-(s**2) / (8 * sigma**2))
                return p / float(curve.cycles(s, thickness))

            knee = curve.switch_stress / float(curve.thickness_factor(thickness))
            ref = f * quad(integrand, 0, 60 * sigma, points=[knee], limit=400, epsrel=1e-12)[0]
            got = float(rayleigh_damage_rate(jnp.asarray(sigma), f, curve, thickness))
            assert got == pytest.approx(ref, rel=1e-8)
    assert float(rayleigh_damage_rate(jnp.asarray(0.0), f, curve)) == 0.0


def test_time_sharing_rule():
    amp = jnp.array([1.0, 1.0, 1.0, 0.0])
    p = jnp.array([1.0, 0.8, 0.5, 2.0])  # the last mode does not respond
    shared = np.asarray(time_fractions(amp, p, "time_sharing", 0.7))
    np.testing.assert_allclose(shared, [1 / 1.8, 0.8 / 1.8, 0.0, 0.0], rtol=1e-14)
    np.testing.assert_array_equal(np.asarray(time_fractions(amp, p, "dominant", 0.7)), [1, 0, 0, 0])
    none = np.asarray(time_fractions(jnp.zeros(4), p, "time_sharing", 0.7))
    np.testing.assert_array_equal(none, 0.0)


def test_cli_summary_file_and_bad_input(tmp_path, capsys):
    cfg = tmp_path / "string.toml"
    cfg.write_text(CONFIG)
    fat = tmp_path / "fatigue.toml"
    fat.write_text(FATIGUE)
    out = tmp_path / "string.viv.h5"
    before = (cfg.read_bytes(), fat.read_bytes())
    assert main(["viv", str(cfg), "--fatigue", str(fat), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "dominant mode: 1 of the modes" in text or "dominant mode: 2 of the modes" in text
    assert "critical location: arc length" in text and "fatigue life" in text
    assert f"prediction written to {out}" in text
    with h5py.File(out) as f:
        names = []
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert {"response/rms_ad", "fatigue/critical_life", "modes/frequency"} <= set(names)
        for n in names:
            assert "units" in f[n].attrs, n
        assert f["response/rms_ad"].dims[0][0].name == "/arc_length_segments"
    assert not list(tmp_path.glob(".*.tmp"))
    # bad input: one line naming the file or option, exit 2, inputs unchanged
    for argv, word in (
        (["viv", str(cfg), "--fatigue", str(tmp_path / "none.toml")], "none.toml"),
        (["viv", str(cfg), "-o", str(cfg)], "is an input"),
        (["viv", str(cfg), "--damping-ratio", "-1", "-o", str(out)], "--damping-ratio"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0] and "Traceback" not in err[0]
    assert (cfg.read_bytes(), fat.read_bytes()) == before


@pytest.mark.slow
def test_added_mass_table_at_the_response_amplitude(string):
    """Ca(A/D) rising from 1 at rest to 2 at A/D = 1 (two grid points: PCHIP with zero end
    slopes, Ca = 1 + 3 a^2 - 2 a^3) goes through the Ca-frequency iteration: at the
    predicted amplitude, omega^2 = K / M with K = (2 pi f_1)^2 m_total L / 2 and
    M = int (m + Ca(A sin / D) rho A_o) sin^2 ds (quad on the continuous string)."""
    from vivjax._physics.builtin_tables import excitation_table
    from vivjax._physics.coefficients import CoefficientTable
    from vivjax._physics.lift import ResponseLift

    out, fatigue, _ = string
    table = CoefficientTable(
        ("reynolds", "amplitude_ratio"), ([1e4], [0.0, 1.0]), [[1.0, 2.0]], "test", "ca"
    )
    # Ca tables with response axes come with the response lift model (docs/lift_models.md)
    lift = ResponseLift(
        excitation=excitation_table("synthetic"),
        filter_cycles=jnp.asarray(5.0),
        blend_amplitude=jnp.asarray(0.05),
        initial_phase=jnp.zeros(out.model.n_segments),
    )
    model = eqx.tree_at(
        lambda m: (m.hydrodynamics.added_mass_normal, m.lift_model), out.model, (table, lift)
    )
    pred = predict_viv(model, out.solution.position, fatigue=fatigue)
    assert pred.settings["ca_iterations"] == 10
    assert pred.frequency_rest[0] == pytest.approx(F1, rel=1e-3)
    ad = pred.response["amplitude"][0] / D
    area = math.pi * D**2 / 4

    def mass(s):
        a = min(ad * math.sin(math.pi * s / L), 1.0)
        ca = 1.0 + 3 * a**2 - 2 * a**3
        return (M_TOTAL - RHO * area + ca * RHO * area) * math.sin(math.pi * s / L) ** 2

    stiffness = (2 * math.pi * F1) ** 2 * M_TOTAL * L / 2
    omega = math.sqrt(stiffness / quad(mass, 0, L, epsrel=1e-12)[0])
    assert pred.response["omega"][0] < 2 * math.pi * pred.frequency_rest[0]
    assert pred.response["omega"][0] == pytest.approx(omega, rel=2e-3)


def string_amplitude_with_strakes(strake_end: float):
    """A / D of mode 1 when the string carries strakes over s < strake_end: no power in
    there, only the still-water damping (Venugopal, docs/viv.md) of its motion."""
    omega = 2 * math.pi * F1
    fhat = F1 * D / U
    re_w = omega * D**2 / NU

    def p(s, amp):
        phi = math.sin(math.pi * s / L)
        a, v = amp * phi / D, omega * amp * phi
        ce = synthetic_ce(a, fhat)
        if s < strake_end and ce > 0:
            r_sw = (
                0.5
                * omega
                * math.pi
                * RHO
                * D**2
                * (2 * math.sqrt(2) / math.sqrt(re_w) + 0.25 * a**2)
            )
            return -0.5 * r_sw * v**2
        return 0.25 * RHO * D * U**2 * ce * v

    def g(amp):
        fluid = sum(
            quad(p, lo, hi, args=(amp,), limit=200, epsabs=0, epsrel=1e-10)[0]
            for lo, hi in ((0, strake_end), (strake_end, L))
        )
        return (fluid - ZETA * omega**3 * amp**2 * M_TOTAL * L / 2) / amp

    return brentq(g, 1e-6 * D, 1.4 * D, xtol=1e-14) / D


@pytest.mark.slow
def test_strake_zone_takes_no_power_from_the_flow():
    """Strakes over the lower quarter of the string: the amplitude is the balance with no
    input there; strakes over all of it: no response."""
    quarter = CONFIG + f'[[riser.zones]]\nstart = 0.0\nend = {L0 / 4!r}\nlift_model = "none"\n'
    out = run_statics(parse_config(quarter))
    pred = predict_viv(out.model, out.solution.position)
    ad = pred.response["amplitude"][0] / D
    assert ad == pytest.approx(string_amplitude_with_strakes(L / 4), rel=1e-2)
    whole = CONFIG + f'[[riser.zones]]\nstart = 0.0\nend = {L0!r}\nlift_model = "none"\n'
    out = run_statics(parse_config(whole))
    assert len(predict_viv(out.model, out.solution.position).modes) == 0
