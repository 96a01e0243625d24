"""In-line VIV in the frequency-domain prediction (docs/viv.md, "In-line VIV") against an
independent power balance.

The tensioned string of tests/test_viv.py in a slower current, U = 0.4 m/s: its first mode
(1.6 Hz) sits at f D / U = 0.4, above the cross-flow band of the synthetic Ce (no
cross-flow response) and at the centre of the in-line band of the closed-form Ce_IL below,
whose second mode (0.8) is outside it.
"""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from test_viv import CONFIG, F1, FATIGUE, L0, M_TOTAL, RHO, ZETA, D, L

from vivjax._io.config import parse_config
from vivjax._physics.builtin_tables import excitation_table
from vivjax._physics.current import DepthProfileCurrent
from vivjax._pipeline import run_statics
from vivjax.post._fatigue_config import parse_fatigue_config
from vivjax.viv._predict import predict_viv

U_IL = F1 * D / 0.4


def ce_il(a, f):
    """An in-line excitation family: positive for f D / U near 0.4 up to A/D = 0.15."""
    b = math.exp(-(((f - 0.4) / 0.1) ** 2))
    return b * 2.0 * (a + 0.02) * (0.15 - a) - (1.0 - b) * 0.5 * a


def ce_il_table():
    like = excitation_table("synthetic")
    a = np.linspace(0.0, 0.3, 31)
    f = np.linspace(0.1, 1.0, 91)
    values = np.array([[[ce_il(ai, fi) for fi in f] for ai in a]])
    grids = (like.grids[0], jnp.asarray(a), jnp.asarray(f))
    return type(like)(like.axes, grids, jnp.asarray(values), "test", "inline")


def string_inline_amplitude():
    """A / D of mode 1 in-line from its power balance on the continuous string."""
    omega = 2 * math.pi * F1
    fhat = F1 * D / U_IL

    def p(s, amp):
        phi = math.sin(math.pi * s / L)
        return 0.25 * RHO * D * U_IL**2 * ce_il(amp * phi / D, fhat) * omega * amp * phi

    def g(amp):
        fluid = quad(p, 0, L, args=(amp,), limit=200, epsabs=0, epsrel=1e-10)[0]
        return (fluid - ZETA * omega**3 * amp**2 * M_TOTAL * L / 2) / amp

    return brentq(g, 1e-6 * D, 0.3 * D, xtol=1e-14) / D


pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def slow_string():
    out = run_statics(parse_config(CONFIG))
    current = DepthProfileCurrent(
        jnp.array([0.0, 1.0]), jnp.array([U_IL, U_IL]), jnp.zeros(2), jnp.asarray(0.0)
    )
    model = eqx.tree_at(lambda m: m.environment.current, out.model, current)
    return model, out.solution.position, parse_fatigue_config(FATIGUE)


def test_the_in_line_mode_takes_its_power_balance_amplitude(slow_string):
    model, r, fatigue = slow_string
    pred = predict_viv(model, r, fatigue=fatigue, inline_excitation=ce_il_table())
    assert pred.dominant is None  # no cross-flow mode in the band of the synthetic Ce
    il = pred.inline
    assert il.direction == "in_line" and il.dominant is not None
    k = il.dominant
    assert il.frequency_rest[k] == pytest.approx(F1, rel=1e-3)
    # mostly in-line (the string's two planes are degenerate: the solver's eigenvector of
    # the pair may be turned; the prediction uses its in-line projection)
    assert il.cross_flow_share[k] > 0.5
    assert il.response["status"][k] == 1
    ad = il.response["amplitude"][k] / D
    assert ad == pytest.approx(string_inline_amplitude(), rel=1e-2)
    # the damage is the in-line one here; the life and its location come from the sum
    total = pred.damage_per_year
    np.testing.assert_array_equal(total, il.response["damage_per_year"])
    assert pred.critical["life"] == pytest.approx(1 / (10.0 * total.max()), rel=1e-12)
    assert pred.critical["arc_length"] == pytest.approx(L0 / 2, abs=L0 / 40)


def test_without_an_in_line_table_the_prediction_is_cross_flow_only(slow_string):
    model, r, fatigue = slow_string
    assert model.inline is None
    pred = predict_viv(model, r, fatigue=fatigue)
    assert pred.inline is None and pred.dominant is None
    assert math.isinf(pred.critical["life"])


def test_the_cli_writes_the_in_line_prediction_of_a_config_with_in_line_viv(tmp_path, capsys):
    """`[hydrodynamics.inline]` in the config: `vivjax viv` predicts both directions, writes
    `/inline` with units, and the fatigue life of the summed damage."""
    import h5py

    from vivjax import save_table_csv
    from vivjax.cli import main

    table = tmp_path / "ce_il.csv"
    save_table_csv(table, ce_il_table())
    config = tmp_path / "string.toml"
    config.write_text(
        CONFIG.replace("surface_speed = 1.0", f"surface_speed = {U_IL!r}")
        + f'[hydrodynamics.inline]\nmodel = "response"\nexcitation = "{table}"\n'
    )
    fatigue = tmp_path / "fatigue.toml"
    fatigue.write_text(FATIGUE)
    out = tmp_path / "string.viv.h5"
    assert main(["viv", str(config), "--fatigue", str(fatigue), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "in-line dominant mode: " in text and "cross-flow + in-line damage" in text
    with h5py.File(out) as f:
        k = int(f["inline"].attrs["dominant_mode"])
        assert k >= 0
        assert f["inline/modes/peak_ad"][k] > 0
        for name in ("frequency", "amplitude", "peak_ad", "cross_flow_share"):
            assert "units" in f[f"inline/modes/{name}"].attrs
        assert f["inline/response/rms_ad"].attrs["units"] == "1"
        dpy = f["fatigue/damage_per_year"][()]
        assert f["fatigue/critical_life"][()] == pytest.approx(1 / (10.0 * dpy.max()), rel=1e-12)
