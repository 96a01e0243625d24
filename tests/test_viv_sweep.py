"""The frequency-domain VIV prediction over current profiles (docs/viv.md, "Sweeps of
current profiles") against single predictions and an independent Miner sum.

The case is the tensioned string of tests/test_viv.py on 12 segments: mode 1 at
f D / U = 0.16 at U = 1 m/s, mode 2 at 0.32. Scaled by 1.2 the current brings mode 2 into
the band of the synthetic Ce (0.27) as well, so the profiles' candidate sets differ.
"""

import math

import equinox as eqx
import h5py
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._io.config import parse_config
from vivjax._physics.current import DepthProfileCurrent
from vivjax._pipeline import run_statics
from vivjax.cli import main
from vivjax.post._fatigue_config import parse_fatigue_config
from vivjax.viv._predict import predict_viv
from vivjax.viv._profiles import ScaledCurrent, predict_viv_profiles

L, D, U, MS, RHO, CA = 20.0, 0.1, 1.0, 20.0, 1025.0, 1.0
M_TOTAL = MS + CA * RHO * math.pi * D**2 / 4
TENSION = (2 * L * 0.16 * U / D) ** 2 * M_TOTAL
EA = 1.0e9
L0 = L / (1 + TENSION / EA)
SCALES = [0.0, 0.8, 1.0, 1.2]
PROB = [0.1, 0.2, 0.3, 0.4]

CONFIG = f"""
[environment]
water_depth = 500.0
water_density = {RHO}
gravity = 0.0
[environment.current]
profile = "uniform"
surface_speed = {U}
ramp = 0.0
[riser]
length = {L0!r}
segments = 12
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
KEYS = ("damage_per_year", "rms_ad", "rms_curvature", "stress_rms")


def sheared(top, bottom):
    """A table current from ``top`` m/s at 80 m depth to ``bottom`` at 100 m (the string)."""
    return DepthProfileCurrent(
        jnp.array([80.0, 100.0]), jnp.array([top, bottom]), jnp.zeros(2), jnp.asarray(0.0)
    )


@pytest.fixture(scope="module")
def case():
    out = run_statics(parse_config(CONFIG))
    fatigue = parse_fatigue_config(FATIGUE)
    model, r = out.model, out.solution.position
    sweep = predict_viv_profiles(model, r, SCALES, PROB, fatigue=fatigue)
    return model, r, fatigue, sweep


@pytest.fixture(scope="module")
def singles(case):
    """predict_viv of the model with each scaled current, one call per profile."""
    model, r, fatigue, _ = case
    return [
        predict_viv(
            eqx.tree_at(
                lambda m: m.environment.current,
                model,
                ScaledCurrent(model.environment.current, jnp.asarray(s)),
            ),
            r,
            fatigue=fatigue,
        )
        for s in SCALES
    ]


def _same_as_single(sweep, i, single):
    for key in KEYS:
        a, b = sweep.response[key][i], single.response[key]
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * max(np.max(np.abs(b)), 1e-300))
    if single.dominant is None:
        assert sweep.dominant[i] == -1
    else:
        k = sweep.dominant[i]
        assert sweep.modes[k] == single.modes[single.dominant]
        f_sweep = sweep.response["omega"][i, k]
        assert f_sweep == pytest.approx(single.response["omega"][single.dominant], rel=1e-10)
        assert sweep.critical_life[i] == pytest.approx(single.critical["life"], rel=1e-10)
    # the profile's candidates are the single prediction's modes
    assert sorted(sweep.modes[sweep.active[i]]) == sorted(single.modes)


@pytest.mark.slow
def test_vmapped_scales_equal_single_predictions(case, singles):
    sweep = case[3]
    assert len(singles[1].modes) == 1 and len(singles[3].modes) == 2  # different candidates
    assert len(sweep.modes) == 2
    for i, single in enumerate(singles):
        _same_as_single(sweep, i, single)


@pytest.mark.slow
def test_vmapped_current_tables_equal_single_predictions(case):
    model, r, fatigue, _ = case
    step = DepthProfileCurrent(
        jnp.array([0.0, 80.0, 90.0]), jnp.array([1.0, 1.0, 0.8]), jnp.zeros(3), jnp.asarray(0.0)
    )
    currents = [sheared(1.1, 0.7), sheared(0.9, 1.0), step, sheared(1.2, 1.15)]
    sweep = predict_viv_profiles(model, r, currents, [0.4, 0.25, 0.25, 0.1], fatigue=fatigue)
    assert np.any(sweep.dominant >= 0)
    for i, cur in enumerate(currents):
        single = predict_viv(
            eqx.tree_at(lambda m: m.environment.current, model, cur), r, fatigue=fatigue
        )
        _same_as_single(sweep, i, single)


@pytest.mark.slow
def test_chunks_of_profiles_give_the_same_result(case):
    model, r, fatigue, sweep = case
    chunked = predict_viv_profiles(model, r, SCALES, PROB, fatigue=fatigue, chunk_profiles=3)
    for key in (*KEYS, "amplitude", "time_fraction"):
        np.testing.assert_allclose(chunked.response[key], sweep.response[key], rtol=1e-12)
    np.testing.assert_allclose(chunked.damage_per_year, sweep.damage_per_year, rtol=1e-12)


def _miner(probability, damage, arc, theta, dff):
    """Long-term damage sum_i p_i d_i, its critical joint and angle, and the life (numpy)."""
    d = np.zeros_like(np.asarray(damage[0]))
    for p, di in zip(probability, damage, strict=True):
        d += p * np.asarray(di)
    j, q = np.unravel_index(np.argmax(d), d.shape)
    return d, arc[j], theta[q], 1.0 / (dff * d.max())


def _check_miner(sweep, damage, fatigue):
    d, arc, theta, life = _miner(
        PROB, damage, sweep.arc_joints, sweep.theta, fatigue.design_fatigue_factor
    )
    np.testing.assert_allclose(sweep.damage_per_year, d, rtol=1e-10, atol=0)
    c = sweep.critical
    assert (c["arc_length"], c["theta"]) == (arc, theta)
    assert c["life"] == pytest.approx(life, rel=1e-10)


def test_long_term_damage_is_the_probability_weighted_sum(case):
    _, _, fatigue, sweep = case
    assert np.max(sweep.damage_per_year) > 0
    _check_miner(sweep, list(sweep.response["damage_per_year"]), fatigue)


@pytest.mark.slow
def test_long_term_damage_from_single_predictions(case, singles):
    _, _, fatigue, sweep = case
    _check_miner(sweep, [x.response["damage_per_year"] for x in singles], fatigue)


def test_zero_scale_gives_no_damage(case):
    sweep = case[3]
    assert SCALES[0] == 0.0
    assert sweep.dominant[0] == -1 and not sweep.active[0].any()
    assert np.all(sweep.response["damage_per_year"][0] == 0)
    assert np.all(sweep.response["rms_ad"][0] == 0)
    assert math.isinf(sweep.critical_life[0])


def test_probabilities_must_sum_to_one(case):
    model, r, _, _ = case
    with pytest.raises(ValueError, match="sum to 0.9") as err:
        predict_viv_profiles(model, r, [0.5, 1.0], [0.5, 0.4])
    assert "\n" not in str(err.value)


BLOCKS = """
[[viv.profiles]]
name = "calm"
scale = 0.0
probability = 0.1
[[viv.profiles]]
scale = 1.0
probability = 0.5
[[viv.profiles]]
name = "sheared"
depths = [80.0, 100.0]
speeds = [1.1, 0.7]
probability = 0.25
[[viv.profiles]]
scale = 1.2
probability = 0.15
"""


def _files(tmp_path, blocks):
    cfg = tmp_path / "string.toml"
    cfg.write_text(CONFIG + blocks)
    fat = tmp_path / "fatigue.toml"
    fat.write_text(FATIGUE)
    return cfg, fat, tmp_path / "string.viv.h5"


@pytest.mark.slow
def test_cli_profiles_file_and_summary(tmp_path, capsys):
    cfg, fat, out = _files(tmp_path, BLOCKS)
    assert main(["viv", str(cfg), "--fatigue", str(fat), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "4 current profile(s)" in text and "long-term (probability-weighted" in text
    assert "with the config's current" in text
    with h5py.File(out) as f:
        names = []
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        for n in names:
            assert "units" in f[n].attrs, n
        assert f["profiles/dominant_mode"][0] == -1
        assert f["profiles/damage_per_year"].shape[0] == 4
        d = np.tensordot(f["profiles/probability"][()], f["profiles/damage_per_year"][()], 1)
        np.testing.assert_allclose(f["long_term/damage_per_year"][()], d, rtol=1e-12)
        assert f["long_term/critical_life"][()] == pytest.approx(1.0 / (10.0 * d.max()), rel=1e-12)


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("probability = 0.5", "probability = 0.4", ("viv.profiles.probability", "sum to 0.9")),
        ("scale = 1.0\n", "scale = 1.0\ndepths = [0.0]\n", ("viv.profiles.1", "either scale")),
        ("speeds = [1.1, 0.7]", "speeds = [1.1]", ("viv.profiles.2.speeds", "as many")),
    ],
)
def test_cli_bad_profiles_one_line(tmp_path, capsys, old, new, words):
    cfg, fat, out = _files(tmp_path, BLOCKS.replace(old, new))
    assert main(["viv", str(cfg), "--fatigue", str(fat), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(w in err[0] for w in words), err
    assert not out.exists()
