"""``vivjax post``: POST.h5 layout and units, envelopes against the result file, load-case
combination, the critical location, fatigue-config errors as one line, hot spots at clamps."""

import re

import h5py
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.structure import curvature_binormal, joint_stiffness
from vivjax.cli import main
from vivjax.post._command import ENVELOPES
from vivjax.post._fatigue_config import fatigue_markdown
from vivjax.post._hot_spots import hot_spot_bending
from vivjax.post._stresses import lame_stresses, pipe_section

from cases import cantilever, tensioned_beam
from support import model_from, straight

DYNAMIC = """
[riser.internal_fluid]
pressure_bottom = 2.0e6
pressure_top = 1.0e6
[hydrodynamics]
drag_normal = 1.2
lift = 0.6
strouhal = 0.2
[hydrodynamics.lift_model]
model = "strouhal"
seed = 1
[simulation]
solver = "verlet"
duration = 2.0
output_interval = 0.02
chunk_outputs = 50
"""

FATIGUE = """
[fatigue]
curve = "F1"
environment = "free_corrosion"
design_fatigue_factor = 3.0
scf = 1.3
corrosion_allowance = 0.001
n_points = 8
method = "both"
"""


def beam_in_current() -> str:
    """The 6-segment tensioned beam in water, a 1 m/s current across it (+y), Strouhal
    lift, a hollow section with internal pressure."""
    text = tensioned_beam(6, DYNAMIC)
    text = text.replace("water_density = 0.0", "water_density = 1025.0")
    text = text.replace(
        'profile = "none"', 'profile = "uniform"\nsurface_speed = 1.0\nheading_deg = 90.0'
    )
    return text.replace(
        "outer_diameter = 0.05\n", "outer_diameter = 0.05\ninner_diameter = 0.03\n", 1
    )


@pytest.fixture(scope="module")
def posted(tmp_path_factory):
    d = tmp_path_factory.mktemp("post")
    cfg = d / "beam.toml"
    cfg.write_text(beam_in_current())
    result = d / "beam.h5"
    assert main(["run", str(cfg), "-o", str(result), "--no-progress"]) == 0
    fcfg = d / "fatigue.toml"
    fcfg.write_text(FATIGUE)
    post = d / "beam.post.h5"
    return d, result, fcfg, post


@pytest.fixture(scope="module")
def post_file(posted):
    d, result, fcfg, post = posted
    assert main(["post", str(result), "--fatigue", str(fcfg), "-o", str(post)]) == 0
    return post


def _datasets(f):
    out = []
    f.visititems(lambda name, obj: out.append(name) if isinstance(obj, h5py.Dataset) else None)
    return out


def test_layout_units_and_scales(posted, post_file, capsys):
    d, result, _, post = posted
    with h5py.File(post) as f:
        for name in _datasets(f):
            assert f[name].attrs["units"] is not None and f[name].attrs["long_name"], name
        for key, (_, units, *_) in ENVELOPES.items():
            g = f[f"envelopes/{key}"]
            assert g["arc_length"].is_scale
            for stat in ("min", "mean", "max"):
                ds = g[stat]
                assert ds.attrs["units"] == units
                assert ds.dims[0][0] == g["arc_length"]
            assert np.all(g["min"][...] <= g["mean"][...] + 1e-9 * np.abs(g["mean"][...]))
            assert np.all(g["mean"][...] <= g["max"][...] + 1e-9 * np.abs(g["mean"][...]))
        fat = f["fatigue"]
        assert fat["arc_length"].is_scale and fat["theta"].is_scale
        assert fat["theta"].attrs["units"] == "rad" and fat["life"].attrs["units"] == "year"
        assert fat["damage_per_year"].shape == (5, 8)
        assert fat["damage_per_year"].dims[1][0] == fat["theta"]
        assert fat["life"].dims[0][0] == fat["arc_length"]
        assert fat.attrs["sn_curve"] == "F1" and fat.attrs["sn_environment"] == "free_corrosion"
        assert float(fat["dff"][()]) == 3.0 and float(fat["scf"][()]) == 1.3
        np.testing.assert_allclose(fat["thickness"][()], 0.01)  # the nominal wall
        assert np.all(fat["damage_per_year"][...] > 0)
        assert fat["dirlik/life"].shape == (5,) and np.all(np.isfinite(fat["dirlik/life"][...]))
        np.testing.assert_allclose(
            f["envelopes/ad/arc_length"][...], 13.0 / 1.0001 * np.arange(7) / 6, rtol=1e-9
        )
        assert np.nanmax(f["envelopes/ad/cross_flow"][...]) > 0
    plots = post.with_name("beam.post_plots")
    for name in ("tension", "bending_and_stress", "motion", "fatigue_life"):
        assert (plots / f"{name}.png").stat().st_size > 1000, name


def test_read_post_returns_what_the_file_holds(posted, post_file):
    from vivjax import read_post

    _, result, fcfg, post = posted
    p = read_post(post)
    with h5py.File(post) as f:
        for key in ENVELOPES:
            for stat in ("arc_length", "min", "mean", "max"):
                np.testing.assert_array_equal(
                    getattr(p.envelopes[key], stat), f[f"envelopes/{key}/{stat}"][...]
                )
                assert (
                    p.units[f"envelopes/{key}/{stat}"]
                    == f[f"envelopes/{key}/{stat}"].attrs["units"]
                )
            assert p.envelopes[key].units == ENVELOPES[key][1]
        np.testing.assert_array_equal(p.ad["cross_flow"], f["envelopes/ad/cross_flow"][...])
        fat = p.fatigue
        np.testing.assert_array_equal(fat.damage_per_year, f["fatigue/damage_per_year"][...])
        np.testing.assert_array_equal(fat.dirlik["life"], f["fatigue/dirlik/life"][...])
        assert fat.critical_life == float(f["fatigue/critical_life"][()])
        assert p.units["fatigue/life"] == "year" and p.units["fatigue/theta"] == "rad"
    assert fat.method == "rainflow" and fat.sn_curve == "F1"
    assert fat.parameters["dff"] == 3.0 and fat.parameters["scf"] == 1.3
    # the critical life is the shortest of the section lives (docs/post.md)
    assert fat.critical_life == np.min(fat.life)
    (case,) = p.load_cases
    assert case.result == str(result) and case.probability == 1.0 and not case.incomplete
    assert case.window_start == pytest.approx(0.4) and case.window_end == pytest.approx(2.0)
    assert p.results == [str(result)] and p.fatigue_config == fcfg.read_text()


def test_envelopes_are_those_of_the_result_over_the_window(posted, post_file):
    _, result, _, post = posted
    with h5py.File(result) as r, h5py.File(post) as p:
        t = r["time"][...]
        keep = t >= 0.2 * t[-1] - 1e-9
        assert p["load_cases/window_start"][0] == pytest.approx(0.4)
        assert p["load_cases/samples"][0] == keep.sum()
        for key, group in (
            ("effective_tension", "segments"),
            ("bending_moment", "joints"),
            ("curvature", "joints"),
        ):
            x = r[f"{group}/{key}"][...][keep]
            np.testing.assert_allclose(
                p[f"envelopes/{key}/arc_length"][...], r[f"{group}/arc_length"][...]
            )
            for stat, fn in (("min", np.min), ("mean", np.mean), ("max", np.max)):
                np.testing.assert_allclose(
                    p[f"envelopes/{key}/{stat}"][...],
                    fn(x, axis=0),
                    rtol=1e-12,
                    atol=0,
                    err_msg=f"{key} {stat}",
                )
        disp = np.linalg.norm(
            r["nodes/position"][...][keep] - r["static/nodes/position"][...], axis=-1
        )
        np.testing.assert_allclose(
            p["envelopes/displacement/max"][...], disp.max(axis=0), rtol=1e-12, atol=1e-15
        )


def test_critical_location_is_the_shortest_life(post_file, capsys):
    with h5py.File(post_file) as f:
        life = f["fatigue/life"][...]
        per_point = f["fatigue/life_per_point"][...]
        j = int(np.argmin(life))
        assert f["fatigue/critical_arc_length"][()] == f["fatigue/arc_length"][j]
        assert f["fatigue/critical_life"][()] == life[j] == per_point.min()
        k = int(np.argmin(per_point[j]))
        assert f["fatigue/critical_angle"][()] == f["fatigue/theta"][k]
        # L = 1 / (DFF D)
        np.testing.assert_allclose(per_point, 1.0 / (3.0 * f["fatigue/damage_per_year"][...]))


def test_output_lines(posted, capsys):
    d, result, fcfg, _ = posted
    out = d / "again.post.h5"
    assert main(["post", str(result), "--fatigue", str(fcfg), "-o", str(out), "--no-plots"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(
        line.startswith("critical location: arc length") and "years" in line for line in lines
    ), lines
    assert any(line.startswith("maximum von Mises stress") for line in lines)
    assert lines[-1] == f"post-processing written to {out}"
    assert not out.with_name("again.post_plots").exists()


def test_identical_load_cases_combine_to_the_single_case(posted, post_file):
    d, result, _, _ = posted
    two = d / "two.toml"
    two.write_text(
        FATIGUE
        + f"""
[[fatigue.load_cases]]
result = "{result.name}"
probability = 0.5
[[fatigue.load_cases]]
result = "{result.name}"
probability = 0.5
name = "again"
"""
    )
    out = d / "two.post.h5"
    assert main(["post", str(result), "--fatigue", str(two), "-o", str(out), "--no-plots"]) == 0
    with h5py.File(post_file) as a, h5py.File(out) as b:
        assert b["fatigue/case_damage_per_year"].shape == (2, 5, 8)
        np.testing.assert_allclose(b["load_cases/probability"][...], [0.5, 0.5])
        for key in (
            "fatigue/life",
            "fatigue/life_per_point",
            "fatigue/dirlik/life",
            "envelopes/von_mises_stress/mean",
            "envelopes/ad/cross_flow",
        ):
            np.testing.assert_allclose(b[key][...], a[key][...], rtol=1e-12, err_msg=key)
        assert b["fatigue/critical_life"][()] == a["fatigue/critical_life"][()]


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        (
            '[fatigue]\ncurve = "D"\ndesing_fatigue_factor = 3.0\n',
            "fatigue.desing_fatigue_factor: unknown key (did you mean 'design_fatigue_factor'?)",
        ),
        (
            '[fatigue]\ncurve = "D"\n'
            '[[fatigue.load_cases]]\nresult = "beam.h5"\nprobability = 0.5\n'
            '[[fatigue.load_cases]]\nresult = "beam.h5"\nprobability = 0.4\n',
            "the probabilities (0.5, 0.4) add up to 0.9",
        ),
        ('[fatigue]\ncurve = "Z9"\n', "fatigue.curve = 'Z9': allowed values are 'B1'"),
        ('[fatigue]\ncurve = "D"\nenvironment = "seawater"\n', "did you mean 'seawater_cp'?"),
    ],
)
def test_bad_fatigue_config_is_one_line(posted, capsys, text, expect):
    d, result, _, _ = posted
    bad = d / "bad.toml"
    bad.write_text(text)
    capsys.readouterr()
    assert main(["post", str(result), "--fatigue", str(bad), "-o", str(d / "x.h5")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("vivjax: config error: ") and expect in err[0], err
    assert not (d / "x.h5").exists()


def test_refuses_to_overwrite_an_input_and_warns_of_incomplete(posted, capsys):
    d, result, fcfg, _ = posted
    capsys.readouterr()
    assert main(["post", str(result), "--fatigue", str(fcfg), "-o", str(result)]) == 2
    assert "input" in capsys.readouterr().err
    cut = d / "cut.h5"
    cut.write_bytes(result.read_bytes())
    with h5py.File(cut, "r+") as f:
        f.attrs["incomplete"] = "the integration diverged at t = 2 s"
    assert main(["post", str(cut), "-o", str(d / "cut.post.h5"), "--no-plots"]) == 0
    out = capsys.readouterr()
    assert "vivjax: warning: " in out.err and "incomplete" in out.err
    assert "no fatigue config" in out.out
    with h5py.File(d / "cut.post.h5") as f:
        assert "fatigue" not in f and f["load_cases/incomplete"][0] == 1


@pytest.mark.parametrize("both_ends", [False, True])
def test_clamped_end_hot_spots_are_the_model_joints(both_ends):
    """Moments from positions (ghost segment at a clamp) equal the model's joint moments
    k |kappa_b| at every joint, clamp joints included."""
    text = cantilever(0.5, segments=8)
    if both_ends:
        text = text.replace(
            'condition = "free"', 'condition = "clamped"\ndirection = [-1.0, 0.0, 0.0]'
        )
    _, model, _ = model_from(text)
    r0 = np.asarray(straight(text))
    r = r0 + 0.02 * np.random.default_rng(0).standard_normal(r0.shape)
    moment, arc, _ = hot_spot_bending(model, r[None], r0)
    kb = np.linalg.norm(np.asarray(curvature_binormal(model, jnp.asarray(r))), axis=-1)
    n_joints = 9 if both_ends else 8  # 7 interior joints and the clamps
    assert moment.shape == (1, n_joints, 2)
    np.testing.assert_allclose(
        np.linalg.norm(moment[0], axis=-1), np.asarray(joint_stiffness(model)) * kb, rtol=1e-10
    )
    np.testing.assert_allclose(arc, 3.0 / 8 * np.arange(n_joints), atol=1e-12)


def test_hoop_stress_at_the_bore_of_the_seed_section():
    """Lame at the bore of the seed riser (D_o 0.5 m, D_i 0.4 m) at 80 MPa inside and none
    outside: (p (r_i^2 + r_o^2)) / (r_o^2 - r_i^2) = 364.4 MPa."""
    sec = pipe_section(0.5, 0.05)
    hoop, radial = lame_stresses(80e6, 0.0, sec, sec.inner_radius)
    assert float(hoop) == pytest.approx(80e6 * (0.04 + 0.0625) / 0.0225, rel=1e-12)
    assert float(hoop) / 1e6 == pytest.approx(364.44, abs=0.01)
    assert float(radial) == pytest.approx(-80e6)


def test_docs_hold_the_fatigue_reference():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "post.md").read_text()
    assert fatigue_markdown() in doc, "regenerate docs/post.md from fatigue_markdown()"


def _zoned(tmp_path, zone: str):
    """The beam in current with a zone over its middle two segments, run for 0.4 s."""
    text = beam_in_current().replace("duration = 2.0", "duration = 0.4")
    length = float(re.search(r"^length = (.+)$", text, re.M).group(1))
    zone = f"[[riser.zones]]\nstart = {length / 3!r}\nend = {2 * length / 3!r}\n{zone}"
    cfg = tmp_path / "zoned.toml"
    cfg.write_text(text + zone)
    result = tmp_path / "zoned.h5"
    assert main(["run", str(cfg), "-o", str(result), "--no-progress"]) == 0
    fcfg = tmp_path / "fatigue.toml"
    fcfg.write_text(FATIGUE)
    return result, fcfg


def test_buoyancy_zone_keeps_the_pipe_wall_in_the_stresses(tmp_path):
    """A buoyancy module (a larger hydrodynamic diameter) does not thicken the pipe wall
    that carries the stresses: the fatigue thickness is the pipe's (0.05 - 0.03) / 2."""
    result, fcfg = _zoned(tmp_path, "hydrodynamic_diameter = 0.12\nmass_per_length = 1.0\n")
    post = tmp_path / "zoned.post.h5"
    assert main(["post", str(result), "--fatigue", str(fcfg), "-o", str(post), "--no-plots"]) == 0
    with h5py.File(post) as f:
        np.testing.assert_allclose(f["fatigue/thickness"][()], 0.01, rtol=1e-12)


def test_a_zone_with_its_own_wall_carries_its_own_stresses(tmp_path):
    """A zone with a thicker wall (D_o 0.06 m, D_i 0.03 m) over the middle two of six
    segments: each joint's hoop stress at the bore is Lame's closed form
    (p_i (r_i^2 + r_o^2) - 2 p_o r_o^2) / (r_o^2 - r_i^2) with the wall of its segments
    (r_o less the 1 mm corrosion allowance), the thinner one at the zone's two boundary
    joints, and the S-N thickness per joint is that wall's."""
    result, fcfg = _zoned(tmp_path, "outer_diameter = 0.06\ninner_diameter = 0.03\n")
    post = tmp_path / "zoned.post.h5"
    assert main(["post", str(result), "--fatigue", str(fcfg), "-o", str(post), "--no-plots"]) == 0
    # joints 1..5 join segments (0, 1) .. (4, 5); the zone is segments 2 and 3
    od = np.array([0.05, 0.05, 0.06, 0.05, 0.05])  # joint 3 alone is inside the zone
    idm = np.array([0.03, 0.03, 0.03, 0.03, 0.03])
    with h5py.File(post) as f:
        hoop = f["envelopes/hoop_stress/max"][()]
        thickness = f["fatigue/thickness"][()]
    text = (tmp_path / "zoned.toml").read_text()
    with h5py.File(result) as f:
        z = f["nodes/position"][:, 1:-1, 2]
        s = f["joints/arc_length"][()]
    length, g = (
        float(re.search(rf"^{k} = (.+)$", text, re.M).group(1)) for k in ("length", "gravity")
    )
    p_i = 2.0e6 + (1.0e6 - 2.0e6) * s / length  # riser.internal_fluid, linear in arc length
    ro, ri = 0.5 * od - 0.001, 0.5 * idm
    p_o = 1025.0 * g * np.maximum(-z, 0.0)
    lame = (p_i * (ri**2 + ro**2) - 2.0 * p_o * ro**2) / (ro**2 - ri**2)
    np.testing.assert_allclose(hoop, lame.max(axis=0), rtol=1e-10)
    np.testing.assert_allclose(thickness, 0.5 * (od - idm), rtol=1e-12)
