"""The seed example: its statics against an elastic catenary with a grounded part, and a
short run end to end from its config through the CLI."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from vivjax._io.config import default_config_path
from vivjax.cli import main

from support import seabed_catenary, statics_from

ROOT = Path(__file__).resolve().parents[1]
SEED = ROOT / "experiments" / "scr_3000m" / "riser.toml"
SEED_TOL = 5e-3  # the required accuracy of the seed riser's statics


def test_packaged_example_is_the_experiment():
    assert default_config_path().read_text() == SEED.read_text()


@pytest.mark.slow
def test_seed_statics_without_current_is_the_elastic_catenary():
    text = SEED.read_text().replace('profile = "linear"', 'profile = "none"')
    out = statics_from(text)
    od, idm, rho_s, rho_i, rho_w, g = 0.5, 0.4, 7850.0, 800.0, 1025.0, 9.81
    a_o, a_i = np.pi / 4 * od**2, np.pi / 4 * idm**2
    w = ((a_o - a_i) * rho_s + a_i * rho_i - a_o * rho_w) * g
    ea = 2.0e11 * (a_o - a_i)
    h, t_top = seabed_catenary(1300.0, 2500.0, 3000.0, w, ea)
    top = np.linalg.norm(out.results["reaction_top"])
    assert t_top == pytest.approx(13.46e6, rel=1e-2)  # docs/references.md#seabed-catenary: 13.46 MN
    assert top == pytest.approx(t_top, rel=SEED_TOL)
    assert abs(out.results["reaction_top"][0]) == pytest.approx(h, rel=SEED_TOL)


@pytest.mark.slow
def test_seed_runs_end_to_end(tmp_path, capsys):
    cfg = tmp_path / "riser.toml"
    cfg.write_text(SEED.read_text().replace("duration = 300.0", "duration = 4.0"))
    out = tmp_path / "seed.h5"
    assert main(["run", str(cfg), "-o", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "max tensile stress" in printed
    with h5py.File(out) as f:
        assert f["time"].shape == (8,)
        assert f["nodes/position"].shape == (8, 51, 3)
        te = f["segments/effective_tension"][...]
        # the ramped current barely moves the riser in 4 s: top tension near the static one
        static_top = f["static/segments/effective_tension"][-1]
        assert np.all(np.abs(te[:, -1] / static_top - 1) < 0.01)
        assert f.attrs["config"] == cfg.read_text()
