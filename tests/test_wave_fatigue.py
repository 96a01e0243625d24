"""Wave fatigue over a scatter diagram: ``vivjax sweep`` with ``sweep.scatter`` and
``sweep.execution.case_results`` runs one result file per cell, and ``vivjax post`` with
``fatigue.scatter`` weights each cell's damage by its probability. Checked against the
per-cell damages computed independently (each cell's result post-processed on its own),
a zero-probability cell, and bad scatter files (one line naming the file and the row)."""

import h5py
import numpy as np
import pytest

from vivjax._io.scatter import read_scatter
from vivjax._io.schema import ConfigError
from vivjax.cli import main

from cases import tensioned_beam

WAVES = """
[environment.waves]
theory = "jonswap"
significant_height = 1.0
peak_period = 3.0
heading_deg = 90.0
components = 16
seed = 3
[hydrodynamics]
drag_normal = 1.2
added_mass_normal = 1.0
[simulation]
solver = "verlet"
duration = 3.0
output_interval = 0.05
chunk_outputs = 60
"""

FATIGUE = """
[fatigue]
curve = "F1"
environment = "free_corrosion"
design_fatigue_factor = 3.0
n_points = 8
window = [1.0, 3.0]
method = "rainflow"
"""

SCATTER = """# Hs (m), Tp (s), probability
significant_height,peak_period,probability
0.5,3.0,0.6
1.5,4.0,0.4
2.5,5.0,0.0
"""


def beam_in_waves() -> str:
    """The 4-segment tensioned beam (1000 N, 13 m) 2 m below the surface of a long-crested
    JONSWAP sea, waves across it (+y), in gravity."""
    text = tensioned_beam(4, WAVES)
    text = text.replace("water_density = 0.0", "water_density = 1025.0")
    text = text.replace("gravity = 0.0", "gravity = 9.81")
    return text.replace("-10.0]", "-2.0]")


@pytest.fixture(scope="module")
def scatter_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("wavefat")
    (d / "beam.toml").write_text(beam_in_waves())
    (d / "scatter.csv").write_text(SCATTER)
    (d / "sweep.toml").write_text(
        '[sweep]\nbase = "beam.toml"\nscatter = "scatter.csv"\n'
        "[sweep.responses]\nkeep = ['rms_ad_il']\n"
        "[sweep.execution]\ncase_results = true\n"
    )
    out = d / "waves.sweep.h5"
    rc = main(["sweep", str(d / "sweep.toml"), "-o", str(out), "--no-progress", "--no-plots"])
    assert rc == 0
    (d / "fatigue.toml").write_text(
        FATIGUE + 'scatter = "scatter.csv"\nscatter_results = "waves.sweep_cases"\n'
    )
    return d


def _post(d, result, fatigue, name):
    out = d / f"{name}.post.h5"
    assert main(["post", str(result), "--fatigue", str(fatigue), "-o", str(out), "--no-plots"]) == 0
    with h5py.File(out, "r") as f:
        return {k: f[f"fatigue/{k}"][...] for k in ("damage_per_year", "case_damage_per_year")}


@pytest.mark.slow  # a sweep and three runs, about 80 s on a loaded 2-core machine
def test_scatter_damage_is_the_probability_weighted_sum(scatter_run):
    d = scatter_run
    cases = d / "waves.sweep_cases"
    files = sorted(cases.glob("case_*.h5"))
    assert [p.name for p in files] == ["case_0000.h5", "case_0001.h5", "case_0002.h5"]
    # each cell's result holds its own sea state
    for p, (hs, tp) in zip(files, [(0.5, 3.0), (1.5, 4.0), (2.5, 5.0)], strict=True):
        with h5py.File(p, "r") as f:
            text = f.attrs["config"]
        assert f"significant_height = {hs!r}" in text and f"peak_period = {tp!r}" in text
    combined = _post(d, files[0], d / "fatigue.toml", "scatter")
    # each cell on its own (a single load case, probability 1)
    (d / "single.toml").write_text(FATIGUE)
    single = [_post(d, p, d / "single.toml", p.stem)["damage_per_year"] for p in files]
    assert single[0].max() > 0 and single[1].max() > single[0].max()
    expected = 0.6 * single[0] + 0.4 * single[1] + 0.0 * single[2]
    np.testing.assert_allclose(combined["damage_per_year"], expected, rtol=1e-10, atol=0)
    for k in range(3):
        np.testing.assert_allclose(combined["case_damage_per_year"][k], single[k], rtol=1e-12)
    # the zero-probability cell adds nothing: its damage is not zero, its share is
    assert single[2].max() > 0
    two = 0.6 * single[0] + 0.4 * single[1]
    np.testing.assert_allclose(combined["damage_per_year"], two, rtol=1e-12, atol=0)


@pytest.mark.slow
def test_scatter_result_of_another_sea_is_refused(scatter_run, capsys):
    d = scatter_run
    (d / "swapped").mkdir(exist_ok=True)
    for i, j in ((0, 1), (1, 0), (2, 2)):
        src = d / "waves.sweep_cases" / f"case_{j:04d}.h5"
        (d / "swapped" / f"case_{i:04d}.h5").write_bytes(src.read_bytes())
    (d / "swapped.toml").write_text(
        FATIGUE + 'scatter = "scatter.csv"\nscatter_results = "swapped"\n'
    )
    rc = main(["post", str(d / "swapped" / "case_0000.h5"), "--fatigue", str(d / "swapped.toml")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "is not that of its scatter cell" in err[0] and "Hs 0.5 m" in err[0]


@pytest.mark.parametrize(
    "rows, words",
    [
        ("0.5,3.0,0.6\n1.5,4.0,0.3\n", ["add up to 0.9", "must add up to 1"]),
        ("0.5,3.0,0.6\n-1.5,4.0,0.4\n", ["row 2 (line 4)", "significant_height = '-1.5'", "> 0"]),
        ("0.5,3.0,0.6\n1.5,x,0.4\n", ["row 2 (line 4)", "peak_period = 'x'", "> 0 (s)"]),
        ("0.5,3.0,1.6\n", ["row 1 (line 3)", "probability = '1.6'", "from 0 to 1"]),
        ("0.5,3.0\n", ["row 1 (line 3)", "2 values; expected 3"]),
    ],
)
def test_bad_scatter_file_is_one_line(tmp_path, rows, words):
    path = tmp_path / "bad.csv"
    path.write_text("# cells\nsignificant_height,peak_period,probability\n" + rows)
    with pytest.raises(ConfigError) as err:
        read_scatter(path)
    assert len(err.value.problems) == 1
    line = err.value.problems[0]
    assert str(path) in line and "\n" not in line
    for w in words:
        assert w in line


def test_bad_scatter_through_the_cli_is_one_line(tmp_path, capsys):
    (tmp_path / "beam.toml").write_text(beam_in_waves())
    (tmp_path / "scatter.csv").write_text("hs,tp,p\n1,2,1\n")
    (tmp_path / "sweep.toml").write_text('[sweep]\nbase = "beam.toml"\nscatter = "scatter.csv"\n')
    rc = main(["sweep", str(tmp_path / "sweep.toml"), "-o", str(tmp_path / "s.h5")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "scatter.csv: line 1: header 'hs,tp,p'" in err[0]
    assert "significant_height, peak_period, probability" in err[0]


def test_good_scatter_reads(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text(SCATTER)
    s = read_scatter(path)
    assert s.significant_height == (0.5, 1.5, 2.5) and s.probability == (0.6, 0.4, 0.0)
    assert s.names[0] == "Hs 0.5 m, Tp 3 s"


def test_sweep_scatter_cells_are_a_case_list(tmp_path):
    from vivjax.sweep._config import load_sweep

    (tmp_path / "beam.toml").write_text(beam_in_waves())
    (tmp_path / "scatter.csv").write_text(SCATTER)
    (tmp_path / "sweep.toml").write_text('[sweep]\nbase = "beam.toml"\nscatter = "scatter.csv"\n')
    sweep = load_sweep(tmp_path / "sweep.toml")
    assert sweep.combine == "zip" and sweep.n_cases == 3
    assert [p.key for p in sweep.parameters] == [
        "environment.waves.significant_height",
        "environment.waves.peak_period",
    ]
    waves = sweep.case_config(2).data["environment"]["waves"]
    assert (waves["significant_height"], waves["peak_period"]) == (2.5, 5.0)


def test_fatigue_scatter_config_errors_are_one_line(tmp_path):
    from vivjax.post._fatigue_config import load_fatigue_config

    (tmp_path / "scatter.csv").write_text(SCATTER)
    (tmp_path / "cases").mkdir()
    (tmp_path / "f.toml").write_text(
        FATIGUE + 'scatter = "scatter.csv"\nscatter_results = "cases"\n'
    )
    with pytest.raises(ConfigError) as err:
        load_fatigue_config(tmp_path / "f.toml")
    lines = err.value.problems
    assert len(lines) == 3  # one per cell, each naming its row and file
    assert "row 2 of" in lines[1] and "case_0001.h5" in lines[1] and "Hs 1.5 m, Tp 4 s" in lines[1]
    (tmp_path / "g.toml").write_text(FATIGUE + 'scatter = "scatter.csv"\n')
    with pytest.raises(ConfigError) as err:
        load_fatigue_config(tmp_path / "g.toml")
    assert err.value.problems == [
        "fatigue.scatter and fatigue.scatter_results: give both (the scatter diagram and the "
        "folder of its cells' result files) or neither"
    ]
