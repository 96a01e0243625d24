"""Envelopes, RMS A/D of the motion and range graphs (vivjax.post._envelopes)."""

import jax
import numpy as np
import pytest
from matplotlib.figure import Figure

from vivjax.post import _envelopes as en

jax.config.update("jax_enable_x64", True)


def test_envelope_by_hand():
    x = np.array([[1.0, 2.0], [3.0, -1.0], [2.0, 5.0]])
    env = en.envelope(x)
    np.testing.assert_allclose(env["min"], [1.0, -1.0])
    np.testing.assert_allclose(env["mean"], [2.0, 2.0])
    np.testing.assert_allclose(env["max"], [3.0, 5.0])
    # fluctuations (-1, 1, 0) and (0, -3, 3)
    np.testing.assert_allclose(env["rms"], [np.sqrt(2.0 / 3.0), np.sqrt(6.0)], rtol=1e-14)
    # the window t >= 1 keeps the last two rows
    win = en.envelope(x, times=[0.0, 1.0, 2.0], t_start=1.0)
    np.testing.assert_allclose(win["min"], [2.0, -1.0])
    np.testing.assert_allclose(win["mean"], [2.5, 2.0])
    np.testing.assert_allclose(win["rms"], [0.5, 3.0], rtol=1e-14)
    only_first = en.envelope(x, times=[0.0, 1.0, 2.0], t_end=0.5)
    np.testing.assert_allclose(only_first["max"], x[0])
    np.testing.assert_allclose(only_first["rms"], [0.0, 0.0])
    with pytest.raises(ValueError):
        en.envelope(x, times=[0.0, 1.0, 2.0], t_start=5.0)
    with pytest.raises(ValueError):
        en.envelope(x, t_start=1.0)


def test_envelope_of_a_three_dimensional_array():
    t = np.linspace(0.0, 1.0, 5)
    x = t[:, None, None] * np.arange(6.0).reshape(1, 2, 3)
    env = en.envelope(x)
    assert env["max"].shape == (2, 3)
    np.testing.assert_allclose(env["max"], np.arange(6.0).reshape(2, 3))
    np.testing.assert_allclose(env["min"], 0.0)
    # rms of the fluctuation of k t over t = 0, 1/4, ..., 1 is k sqrt(1/8)
    np.testing.assert_allclose(env["rms"], np.arange(6.0).reshape(2, 3) * np.sqrt(0.125))


def test_harmonic_cross_flow_and_in_line_motion():
    """A sin(w t) across the flow gives A / (sqrt 2 D); in-line motion likewise."""
    n_nodes, diameter = 11, 0.2
    z = np.linspace(-100.0, 0.0, n_nodes)
    shape = np.sin(np.pi * (z + 100.0) / 100.0)
    t = np.linspace(0.0, 10.0, 2000, endpoint=False)  # ten periods of 1 s
    a_cf, a_il = 0.15, 0.04
    r = np.zeros((t.size, n_nodes, 3))
    r[..., 0] = 3.0 + a_il * shape * np.cos(4 * np.pi * t)[:, None]  # in line, twice the freq.
    r[..., 1] = a_cf * shape * np.sin(2 * np.pi * t)[:, None]
    r[..., 2] = z
    out = en.motion_ad(r, [1.0, 0.0, 0.0], diameter)
    np.testing.assert_allclose(
        out["cross_flow"], a_cf * shape / (np.sqrt(2) * diameter), atol=1e-12
    )
    np.testing.assert_allclose(out["in_line"], a_il * shape / (np.sqrt(2) * diameter), atol=1e-12)
    np.testing.assert_allclose(out["mean_position"][:, 0], 3.0, atol=1e-12)
    # a vertical component of the flow is along the tangent and drops out
    tilted = en.motion_ad(r, [1.0, 0.0, 0.7], diameter)
    np.testing.assert_allclose(tilted["cross_flow"], out["cross_flow"], atol=1e-12)
    # the window keeps only the first five periods: the same RMS
    half = en.motion_ad(r, [1.0, 0.0, 0.0], diameter, times=t, t_end=4.9999)
    np.testing.assert_allclose(half["cross_flow"], out["cross_flow"], atol=1e-12)


def test_inclined_riser_directions():
    """Tangent (1, 0, 1)/sqrt 2, flow +x: in-line (1, 0, -1)/sqrt 2, cross-flow +y."""
    s = np.linspace(0.0, 50.0, 6)
    mean = np.stack([s, 0 * s, s], -1) / np.sqrt(2)
    e_il = np.array([1.0, 0.0, -1.0]) / np.sqrt(2)
    t = np.linspace(0.0, 4.0, 400, endpoint=False)
    r = mean[None] + 0.3 * np.sin(2 * np.pi * t)[:, None, None] * e_il
    out = en.motion_ad(r, [1.0, 0.0, 0.0], 0.5)
    np.testing.assert_allclose(out["in_line_direction"], np.tile(e_il, (6, 1)), atol=1e-12)
    np.testing.assert_allclose(
        out["cross_flow_direction"], np.tile([0, 1.0, 0], (6, 1)), atol=1e-12
    )
    np.testing.assert_allclose(out["in_line"], 0.3 / (np.sqrt(2) * 0.5), rtol=1e-12)
    np.testing.assert_allclose(out["cross_flow"], 0.0, atol=1e-12)
    # flow along the riser: no in-line direction
    along = en.motion_ad(r, [1.0, 0.0, 1.0], 0.5)
    assert np.all(np.isnan(along["in_line"]))


def test_range_graph_png(tmp_path):
    s = np.linspace(0.0, 1000.0, 51)
    t = np.linspace(0.0, 1.0, 20)[:, None]
    tension = 1.0e6 + 2e5 * np.sin(2 * np.pi * t) * (1 + s / 1000)
    stress = 50e6 * np.cos(2 * np.pi * t) * np.sin(np.pi * s / 1000)
    panels = [
        dict(label="Wall tension", unit="kN", scale=1e-3, **en.envelope(tension)),
        dict(label="Bending stress", unit="MPa", scale=1e-6, **en.envelope(stress)),
        dict(label="Cross-flow A/D", unit="-", mean=np.full(s.shape, 0.4)),
    ]
    path = tmp_path / "ranges.png"
    fig = en.plot_range_graph(s, panels, path, title="Range graphs")
    assert isinstance(fig, Figure)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    axes = fig.get_axes()
    assert [ax.get_ylabel() for ax in axes] == [
        "Wall tension (kN)",
        "Bending stress (MPa)",
        "Cross-flow A/D (-)",
    ]
    assert axes[-1].get_xlabel() == "Arc length from the bottom (m)"
    # the plotted max of the tension panel is the envelope in kN
    lines = {ln.get_label(): ln for ln in axes[0].get_lines()}
    np.testing.assert_allclose(lines["max"].get_ydata(), np.max(tension, 0) * 1e-3)
    with pytest.raises(ValueError):
        en.plot_range_graph(s, [])
