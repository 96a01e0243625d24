"""Modal and Rayleigh structural damping: Chopra's closed forms per mode, free decay against
the logarithmic decrement, the modes' damping ratios against the dissipation function, the
step bounds, and config errors."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from vivjax import rayleigh_coefficients, with_structural_damping
from vivjax._io.config import parse_config
from vivjax._physics.dynamics import external_forces
from vivjax._physics.structure import dissipation
from vivjax._pipeline import run_statics
from vivjax._solvers.modes import solve_modes
from vivjax._solvers.simulate import initial_state, simulate
from vivjax._solvers.verlet import damping_rate_bound, highest_frequency_bound, stable_time_step
from vivjax.cli import main

from cases import AIR

ZETA = 0.02


def string(extra: str = "", segments: int = 10) -> str:
    """A 13 m tensioned beam in air without gravity (T about 1000 N, EI 30 N m2, 2.5 kg/m,
    EA 2e5 N, stretched 0.5 %: a low axial frequency keeps Rayleigh's beta K affordable for
    Verlet)."""
    return (
        AIR.format(g=0.0)
        + f"""
[riser]
length = 13.0
segments = {segments}
outer_diameter = 0.05
mass_per_length = 2.5
axial_stiffness = 2.0e5
bending_stiffness = 30.0
{extra}
[riser.bottom]
position = [0.0, 0.0, -10.0]
[riser.top]
position = [13.065, 0.0, -10.0]
"""
    )


def _statics(extra: str):
    out = run_statics(parse_config(string(extra)))
    return out.model, jnp.asarray(out.solution.position)


def _mass(model, r):
    ls = model.lift_model.initial_state(model.n_segments)
    return external_forces(model, 0.0, r, jnp.zeros_like(r), ls)[1]


def _orthonormal(model, r, shapes):
    """Mode shapes (modes, nodes, 3) scaled to phi^T M phi = 1."""
    mass = _mass(model, r)
    norms = np.array([float(jnp.sum(p * mass.matvec(p))) for p in jnp.asarray(shapes)])
    return np.asarray(shapes) / np.sqrt(norms)[:, None, None]


@pytest.fixture(scope="module")
def undamped():
    return _statics("")


@pytest.fixture(scope="module")
def frequencies(undamped):
    model, r = undamped
    return solve_modes(model, r, count=4).frequency


def test_rayleigh_coefficients_closed_form():
    alpha, beta = rayleigh_coefficients(0.005, 0.2, 0.64)
    for f in (0.2, 0.64):
        w = 2 * math.pi * f
        assert alpha / (2 * w) + beta * w / 2 == pytest.approx(0.005, rel=1e-12)
    w_mid = 2 * math.pi * math.sqrt(0.2 * 0.64)  # the minimum of the ratio, between them
    assert alpha / (2 * w_mid) + beta * w_mid / 2 < 0.005
    with pytest.raises(ValueError, match="f2"):
        rayleigh_coefficients(0.005, 0.2, 0.0)


@pytest.mark.parametrize("kind", ["modal", "rayleigh"])
def test_modal_matrix_is_diagonal_in_the_modes(kind, frequencies):
    """Phi^T C Phi = diag(2 zeta_n w_n) over all modes, with zeta_n = ZETA (modal) or
    alpha / (2 w_n) + beta w_n / 2 (Rayleigh), Phi from solve_modes' own eigensolver."""
    alpha, beta = rayleigh_coefficients(ZETA, frequencies[0], frequencies[2])
    extra = {
        "modal": f"damping = {{modal = {ZETA}}}",
        "rayleigh": f"damping = {{alpha = {alpha!r}, beta = {beta!r}}}",
    }[kind]
    model, r = _statics(extra)
    n_free = int(np.sum(~np.asarray(model.boundary.fixed)))
    modes = solve_modes(model, r, count=n_free)
    filled = with_structural_damping(model, r)
    phi = _orthonormal(model, r, modes.shape).reshape(n_free, -1)
    modal_c = phi @ np.asarray(filled.structural_damping.matrix) @ phi.T
    w = 2 * np.pi * modes.frequency
    zeta = np.full_like(w, ZETA) if kind == "modal" else alpha / (2 * w) + beta * w / 2
    scale = np.max(np.abs(np.diag(modal_c)))
    assert np.max(np.abs(np.diag(modal_c) - 2 * zeta * w)) < 1e-8 * scale
    assert np.max(np.abs(modal_c - np.diag(np.diag(modal_c)))) < 1e-8 * scale
    # the ratios solve_modes reports (with or without the assembled matrix)
    np.testing.assert_allclose(modes.damping_ratio, zeta, rtol=1e-8)
    np.testing.assert_allclose(solve_modes(filled, r, count=4).damping_ratio, zeta[:4], rtol=1e-8)


def _logarithmic_decrement_ratio(extra: str, solver: str):
    """Free decay from the first mode shape at 1 mm, measured on the modal coordinate
    q = phi^T M (r - r_static): zeta = delta / sqrt(4 pi^2 + delta^2) from its peaks."""
    model, r = _statics(extra)
    modes = solve_modes(model, r, count=1)
    model = with_structural_damping(model, r)
    phi = jnp.asarray(_orthonormal(model, r, modes.shape)[0])
    amplitude = 1e-3 / float(jnp.max(jnp.abs(phi)))
    period = 1.0 / modes.frequency[0]
    traj = simulate(
        model,
        initial_state(model, r + amplitude * phi),
        5.2 * period,
        period / 40,
        solver=solver,
        progress=False,
    )
    weight = np.asarray(_mass(model, r).matvec(phi))
    q = np.r_[amplitude, np.einsum("tnk,nk->t", traj.position - np.asarray(r), weight)]
    i = np.flatnonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:])) + 1
    a, b, c = q[i - 1], q[i], q[i + 1]
    peaks = b - 0.25 * (a - c) ** 2 / (a - 2 * b + c)  # parabola through three samples
    assert len(peaks) >= 4
    delta = np.log(peaks[0] / peaks[-1]) / (len(peaks) - 1)
    return delta / np.sqrt(4 * np.pi**2 + delta**2)


def test_free_decay_modal_imex():
    zeta = _logarithmic_decrement_ratio(f"damping = {{modal = {ZETA}}}", "imex")
    assert zeta == pytest.approx(ZETA, rel=0.05)


def test_free_decay_rayleigh_verlet(frequencies):
    alpha, beta = rayleigh_coefficients(ZETA, frequencies[0], frequencies[2])
    zeta = _logarithmic_decrement_ratio(
        f"damping = {{alpha = {alpha!r}, beta = {beta!r}}}", "verlet"
    )
    assert zeta == pytest.approx(ZETA, rel=0.05)


@pytest.mark.slow
def test_the_example_riser_decays_at_its_modal_ratio():
    """The example riser (`riser.damping.modal = 0.005` and its axial dampers) in still
    water without drag or lift, released from its static shape plus 0.1 m of its first
    mode (out of plane, 72 s): the logarithmic decrement of the modal coordinate over four
    periods gives 0.5 % of critical within 5 % (IMEX at its default step)."""
    from vivjax._io.config import default_config_path

    text = default_config_path().read_text()
    text = text.replace('drag_normal = "dnv_smooth"', "drag_normal = 0.0")
    text = text.replace('model = "strouhal"', 'model = "none"')
    text = text.replace('profile = "linear"', 'profile = "none"')
    out = run_statics(parse_config(text))
    model, r = out.model, jnp.asarray(out.solution.position)
    modes = solve_modes(model, r, count=1)
    model = with_structural_damping(model, r)
    phi = jnp.asarray(_orthonormal(model, r, modes.shape)[0])
    amplitude = 0.1 / float(jnp.max(jnp.abs(phi)))
    period = 1.0 / modes.frequency[0]
    traj = simulate(
        model,
        initial_state(model, r + amplitude * phi),
        4.2 * period,
        period / 40,
        solver="imex",
        progress=False,
    )
    weight = np.asarray(_mass(model, r).matvec(phi))
    q = np.r_[amplitude, np.einsum("tnk,nk->t", traj.position - np.asarray(r), weight)]
    i = np.flatnonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:])) + 1
    a, b, c = q[i - 1], q[i], q[i + 1]
    peaks = b - 0.25 * (a - c) ** 2 / (a - 2 * b + c)
    assert len(peaks) >= 3
    delta = np.log(peaks[0] / peaks[-1]) / (len(peaks) - 1)
    zeta = delta / np.sqrt(4 * np.pi**2 + delta**2)
    print(f"example riser, mode 1: zeta = {zeta:.6f} from {len(peaks)} peaks")
    assert zeta == pytest.approx(0.005, rel=0.05)


ELEMENT = """axial_damping_ratio = 0.1
bending_damping_ratio = 0.05
damping = {modal = 0.005}
[[riser.supports]]
node = 4
damping = [0.0, 3.0, 1.0]"""


@pytest.fixture(scope="module")
def element_modes():
    model, r = _statics(ELEMENT)
    return model, r, solve_modes(model, r, count=6)


def test_element_damping_ratios_match_the_dissipation_function(element_modes):
    """Per-mode ratios of the element and support dampers against the energy dissipated per
    cycle over the modal energy: zeta_n = R(phi_n) / w_n for phi_n^T M phi_n = 1, with R
    the Rayleigh dissipation function of the structure (by jax.jvp of the curvature) plus
    the supports' 0.5 c v^2; the modal ratio 0.005 adds."""
    model, r, modes = element_modes
    phi = _orthonormal(model, r, modes.shape)
    c_sup = np.asarray(model.boundary.support_damping)
    energy = np.array(
        [float(dissipation(model, r, jnp.asarray(p))) + 0.5 * np.sum(c_sup * p**2) for p in phi]
    )
    element = energy / (2 * np.pi * modes.frequency)
    assert np.all(element > 1e-4)
    np.testing.assert_allclose(modes.damping_ratio, element + 0.005, rtol=1e-8)


def test_vivjax_modes_prints_and_writes_the_ratios(tmp_path, capsys, element_modes):
    import h5py

    cfg = tmp_path / "beam.toml"
    cfg.write_text(string(ELEMENT))
    assert main(["modes", str(cfg), "--count", "6", "-o", str(tmp_path / "m.h5")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "damping ratios" in x)
    with h5py.File(tmp_path / "m.h5") as f:
        written = f["modes/damping_ratio"][...]
        assert f["modes/damping_ratio"].attrs["units"] == "1"
    np.testing.assert_allclose(written, element_modes[2].damping_ratio, rtol=1e-8)
    assert line.endswith(": " + ", ".join(f"{x:.3g}" for x in written))


def test_unassembled_matrix_is_refused(undamped):
    model, r = _statics(f"damping = {{modal = {ZETA}}}")
    assert model.structural_damping.matrix is None
    with pytest.raises(ValueError, match="with_structural_damping"):
        simulate(model, initial_state(model, r), 0.1, 0.05, solver="verlet", progress=False)
    # without riser.damping the model has no such part (the right-hand side skips it)
    assert undamped[0].structural_damping is None


def test_step_bound_covers_the_damping_rates(frequencies):
    """The Verlet bound on the damping rates is above the largest eigenvalue of M^-1 C."""
    alpha, beta = rayleigh_coefficients(ZETA, frequencies[0], frequencies[2])
    model, r = _statics(f"damping = {{modal = 0.01, alpha = {alpha!r}, beta = {beta!r}}}")
    filled = with_structural_damping(model, r)
    free = np.flatnonzero(~np.asarray(model.boundary.fixed).ravel())
    c = np.asarray(filled.structural_damping.matrix)[np.ix_(free, free)]
    sec = model.section
    seg = np.asarray(sec.mass_per_length * sec.length)
    m = np.repeat(0.5 * (np.r_[seg, 0.0] + np.r_[0.0, seg]), 3)[free]
    rate = np.linalg.eigvalsh(c / np.sqrt(np.outer(m, m))).max()
    bound = float(damping_rate_bound(model))
    omega = float(highest_frequency_bound(model))
    assert rate <= bound == pytest.approx(alpha + 0.02 * omega + beta * omega**2, rel=1e-12)
    undamped = float(stable_time_step(run_statics(parse_config(string())).model))
    assert float(stable_time_step(model)) < undamped


@pytest.mark.parametrize(
    ("value", "expect"),
    [
        ("-0.01", "riser.damping.modal = -0.01: must be >= 0"),
        ("1.0", "riser.damping.modal = 1.0: must be < 1"),
        ('"half"', "riser.damping.modal = 'half': expected a number"),
    ],
)
def test_bad_modal_ratio_is_one_line(tmp_path, capsys, value, expect):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(string(f"damping = {{modal = {value}}}"))
    before = cfg.read_bytes()
    assert main(["check", str(cfg)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"vivjax: config error: {expect}"], err
    assert cfg.read_bytes() == before
