"""Natural frequencies against closed forms (docs/references.md, "Structural dynamics")."""

import numpy as np
import pytest

from vivjax._solvers.modes import solve_modes

from cases import tensioned_beam
from support import statics_from

FREQ_TOL = 1e-2  # the required accuracy at N = 50
# T = 1000 N, EI = 30 N m2, L = 13 m, m = 2.5 kg/m: omega_n^2 = [EI k^4 + T k^2] / m
T, EI, L, M = 1000.0, 30.0, 13.0, 2.5


def beam_frequencies(n):
    k = np.arange(1, n + 1) * np.pi / L
    return np.sqrt((EI * k**4 + T * k**2) / M) / (2 * np.pi)


@pytest.fixture(scope="module")
def beam_modes():
    out = statics_from(tensioned_beam(50))
    return out, solve_modes(out.model, out.solution.position, count=12)


def test_tensioned_beam_first_five(beam_modes):
    _, modes = beam_modes
    ref = np.repeat(beam_frequencies(5), 2)  # two lateral planes
    assert np.max(np.abs(modes.frequency[:10] / ref - 1)) < FREQ_TOL
    # the closed form quoted in docs/references.md#tensioned-beam-frequencies
    assert beam_frequencies(4) == pytest.approx([0.7699, 1.5438, 2.3258, 3.1198], abs=1e-4)


def test_mode_shapes_are_sines(beam_modes):
    out, modes = beam_modes
    s = out.arc["nodes"] / out.arc["nodes"][-1]
    for n in range(1, 4):
        for shape in modes.shape[2 * (n - 1) : 2 * n]:
            lateral = shape[:, 1] if np.abs(shape[:, 1]).max() > 0.5 else shape[:, 2]
            sine = np.sin(n * np.pi * s)
            corr = abs(np.dot(lateral, sine)) / (np.linalg.norm(lateral) * np.linalg.norm(sine))
            assert corr > 0.999
    # pinned ends do not move
    assert np.all(modes.shape[:, 0] == 0) and np.all(modes.shape[:, -1] == 0)


def test_stiffness_symmetric_without_current(beam_modes):
    _, modes = beam_modes
    assert modes.asymmetry < 1e-8


@pytest.mark.slow
def test_hanging_chain():
    """A chain hanging from a pin, free lower end, in air: omega_n = (j_0,n / 2) sqrt(g / L)
    (docs/references.md#hanging-chain-frequencies: L = 10 m gives 0.18954, 0.43508, 0.68207 Hz)."""
    from cases import AIR

    text = (
        AIR.format(g=9.81)
        + """
[riser]
length = 10.0
segments = 50
outer_diameter = 0.01
mass_per_length = 1.0
axial_stiffness = 1.0e9
bending_stiffness = 0.0
[riser.bottom]
position = [0.0, 0.0, -20.0]
condition = "free"
[riser.top]
position = [0.0, 0.0, -10.0]
"""
    )
    out = statics_from(text)
    modes = solve_modes(out.model, out.solution.position, count=6)
    ref = np.repeat([0.18954, 0.43508, 0.68207], 2)
    assert np.max(np.abs(modes.frequency / ref - 1)) < FREQ_TOL


def test_riser_with_linearly_growing_tension():
    """Vertical string pinned at both ends, tension T_b + w x growing upwards: Bessel modes
    (docs/references.md#linear-tension-string-frequencies: T_b = 1e5 N, w = 1e3 N/m,
    L = 1000 m, m = 300 kg/m gives omega_1..5 = 0.121726, 0.246410, 0.370570, 0.494560,
    0.618475 rad/s)."""
    from cases import AIR

    tb, w, length, m, ea = 1.0e5, 1.0e3, 1000.0, 300.0, 1.0e11
    # unstretched length l0 with l0 + (T_b l0 + w l0^2 / 2) / EA = L, w per unstretched m
    a, b, c = w / (2 * ea), 1 + tb / ea, -length
    l0 = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    text = (
        AIR.format(g=w / m)
        + f"""
[riser]
length = {float(l0)!r}
segments = 50
outer_diameter = 0.5
mass_per_length = {m}
axial_stiffness = {ea}
bending_stiffness = 0.0
[riser.bottom]
position = [0.0, 0.0, -1010.0]
[riser.top]
position = [0.0, 0.0, -10.0]
"""
    )
    out = statics_from(text)
    te = out.results["effective_tension"]
    assert te[0] == pytest.approx(tb + w * l0 / 100, rel=1e-3)  # first segment's midpoint
    modes = solve_modes(out.model, out.solution.position, count=10)
    omega = 2 * np.pi * modes.frequency
    ref = np.repeat([0.121726, 0.246410, 0.370570, 0.494560, 0.618475], 2)
    assert np.max(np.abs(omega / ref - 1)) < FREQ_TOL
