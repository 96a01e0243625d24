"""Vessel motion from displacement RAOs (docs/vessel.md): closed forms for a regular wave,
independent numpy interpolation and sums, jvp kinematics, gradients by finite differences,
the RAO file, the config and a short riser run."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.irregular_waves import make_irregular_waves
from vivjax._physics.vessel import DOFS, VesselMotion, VesselRAOs, load_raos
from vivjax._physics.waves import AiryWaves, wavenumber

DEPTH, G = 200.0, 9.81


def flat_raos(values: dict, phases: dict | None = None) -> VesselRAOs:
    """RAOs constant in frequency and heading: {dof: amplitude}, {dof: phase rad}."""
    omega = np.array([0.2, 3.0])
    heading = np.array([0.0])
    amp = np.zeros((2, 1, 6))
    ph = np.zeros((2, 1, 6))
    for dof, v in values.items():
        amp[:, :, DOFS.index(dof)] = v
    for dof, v in (phases or {}).items():
        ph[:, :, DOFS.index(dof)] = v
    return VesselRAOs(omega=omega, heading=heading, amplitude=amp, phase=ph)


def airy(height=2.0, period=9.0, heading=0.0, phase=0.0):
    return AiryWaves(height, period, heading, DEPTH, G, phase)


TIMES = np.linspace(0.0, 20.0, 41)


@eqx.filter_jit
def _displacements(motion, times):
    return jax.vmap(motion.displacement)(times)


def displacements(motion, times=TIMES):
    return np.asarray(_displacements(motion, jnp.asarray(times)))


def test_heave_rao_gives_amplitude_and_phase_lead():
    """Heave |H| = 0.8 m/m leading the elevation at the reference point by 40 deg:
    z(t) = 0.8 a cos(omega t - k x_ref + 40 deg); no horizontal motion."""
    a, period, lead = 1.5, 9.0, np.deg2rad(40.0)
    ref = np.array([30.0, -5.0, 0.0])
    motion = VesselMotion(
        raos=flat_raos({"heave": 0.8}, {"heave": lead}),
        waves=airy(2 * a, period),
        reference=ref,
        heading=0.0,
        hang_off=[12.0, 3.0, -8.0],
        offset=[0.0, 0.0, 0.0],
    )
    omega = 2 * np.pi / period
    k = float(wavenumber(omega, DEPTH, G))
    d = displacements(motion)
    expected = 0.8 * a * np.cos(omega * TIMES - k * ref[0] + lead)
    np.testing.assert_allclose(d[:, 2], expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d[:, :2], 0.0, atol=1e-14)
    # a lead: over one period, the heave crest comes lead / omega before the crest of the
    # elevation at the reference point (from the wave model itself)
    fine = np.linspace(0.0, period, 36001)[:-1]
    eta = np.asarray(jax.vmap(lambda t: motion.waves.elevation(t, jnp.asarray(ref)))(fine))
    heave = displacements(motion, fine)[:, 2]
    shift = (fine[np.argmax(eta)] - fine[np.argmax(heave)]) % period
    assert shift == pytest.approx(lead / omega, abs=2 * period / fine.size)


def test_a_stokes_wave_moves_the_vessel_by_its_first_order_component():
    from vivjax._physics.waves import Stokes2Waves

    kw = dict(
        raos=random_raos(5),
        reference=[3.0, 4.0, 0.0],
        heading=0.7,
        hang_off=[5.0, 1.0, -2.0],
        offset=[0.0, 0.0, 0.0],
    )
    airy_m = VesselMotion(waves=airy(4.0, 7.0, 0.2, 0.1), **kw)
    stokes_m = VesselMotion(waves=Stokes2Waves(4.0, 7.0, 0.2, DEPTH, G, 0.1), **kw)
    np.testing.assert_allclose(displacements(stokes_m), displacements(airy_m), atol=1e-14)


def test_pitch_rao_with_lever_arm_is_theta_cross_r():
    """Pitch 0.02 rad/m, vessel heading 30 deg, waves along it (relative heading 0), lever
    arm r = (L, 0, h): d = R_z(30 deg) (theta h, 0, -theta L) with theta = P a cos(...)."""
    a, period, lead = 1.0, 11.0, np.deg2rad(-70.0)
    psi_v = np.deg2rad(30.0)
    length, h = 40.0, -6.0
    motion = VesselMotion(
        raos=flat_raos({"pitch": 0.02}, {"pitch": lead}),
        waves=airy(2 * a, period, heading=psi_v, phase=0.3),
        reference=[0.0, 0.0, 0.0],
        heading=psi_v,
        hang_off=[length, 0.0, h],
        offset=[0.0, 0.0, 0.0],
    )
    omega = 2 * np.pi / period
    theta = 0.02 * a * np.cos(omega * TIMES - 0.3 + lead)
    d = displacements(motion)
    np.testing.assert_allclose(d[:, 0], theta * h * np.cos(psi_v), atol=1e-12)
    np.testing.assert_allclose(d[:, 1], theta * h * np.sin(psi_v), atol=1e-12)
    np.testing.assert_allclose(d[:, 2], -theta * length, atol=1e-12)


def random_raos(seed=0, nf=4, nh=5):
    rng = np.random.default_rng(seed)
    omega = np.sort(rng.uniform(0.3, 2.0, nf))
    heading = np.sort(rng.uniform(0.0, 2 * np.pi, nh))
    amp = rng.uniform(0.0, 1.0, (nf, nh, 6))
    phase = rng.uniform(-np.pi, np.pi, (nf, nh, 6))
    return VesselRAOs(omega=omega, heading=heading, amplitude=amp, phase=phase)


def numpy_rao(r: VesselRAOs, w: float, b: float) -> np.ndarray:
    """Bilinear interpolation of the complex RAO, written out independently: (6,) complex."""
    om, hd = np.asarray(r.omega), np.asarray(r.heading)
    table = np.asarray(r.amplitude) * np.exp(1j * np.asarray(r.phase))
    wc = min(max(w, om[0]), om[-1])
    i = min(max(np.searchsorted(om, wc) - 1, 0), om.size - 2)
    s = (wc - om[i]) / (om[i + 1] - om[i])
    at_w = (1 - s) * table[i] + s * table[i + 1]  # (H, 6)
    b = b % (2 * np.pi)
    ext = np.concatenate([hd[-1:] - 2 * np.pi, hd, hd[:1] + 2 * np.pi])
    rows = np.concatenate([at_w[-1:], at_w, at_w[:1]])
    j = np.searchsorted(ext, b, side="right") - 1
    u = (b - ext[j]) / (ext[j + 1] - ext[j])
    return (1 - u) * rows[j] + u * rows[j + 1]


def test_interpolation_matches_numpy_bilinear():
    r = random_raos()
    rng = np.random.default_rng(1)
    om = np.asarray(r.omega)
    for w, b in zip(
        rng.uniform(0.1, 2.5, 12), rng.uniform(-7.0, 7.0, 12), strict=True
    ):  # includes frequencies outside the table (held) and headings past 2 pi
        re, im = r(w, b)
        ref = numpy_rao(r, w, b)
        np.testing.assert_allclose(np.asarray(re), ref.real, atol=1e-13)
        np.testing.assert_allclose(np.asarray(im), ref.imag, atol=1e-13)
    # between two tabulated frequencies at a tabulated heading: the plain linear blend
    hd = float(r.heading[2])
    w = 0.3 * om[1] + 0.7 * om[2]
    re, im = r(w, hd)
    table = np.asarray(r.amplitude) * np.exp(1j * np.asarray(r.phase))
    blend = 0.3 * table[1, 2] + 0.7 * table[2, 2]
    np.testing.assert_allclose(np.asarray(re) + 1j * np.asarray(im), blend, atol=1e-13)


def numpy_motion(motion, waves_c, t):
    """sum_k a_k Re[H(omega_k, beta_k - heading) e^{-i psi0_k}], then d in global axes."""
    omega, k, a, direction, phase = (np.asarray(v) for v in waves_c)
    x0 = np.asarray(motion.reference)
    psi_v = float(motion.heading)
    six = np.zeros(6)
    for i in range(omega.size):
        psi0 = k[i] * (x0[0] * np.cos(direction[i]) + x0[1] * np.sin(direction[i]))
        psi0 += -omega[i] * t + phase[i]
        h = numpy_rao(motion.raos, omega[i], direction[i] - psi_v)
        six += a[i] * np.real(h * np.exp(-1j * psi0))
    local = six[:3] + np.cross(six[3:], np.asarray(motion.hang_off))
    c, s = np.cos(psi_v), np.sin(psi_v)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return np.asarray(motion.offset) + rz @ local


@pytest.fixture(scope="module")
def irregular_motion():
    waves = make_irregular_waves(
        "jonswap", 3.0, 10.0, 20.0, DEPTH, G, spreading_exponent=4.0, components=5, seed=3
    )
    return VesselMotion(
        raos=random_raos(2),
        waves=waves,
        reference=[15.0, -25.0, 0.0],
        heading=np.deg2rad(200.0),
        hang_off=[-20.0, 4.0, -10.0],
        offset=[3.0, -1.0, 0.0],
    )


def test_irregular_sea_is_the_sum_over_components(irregular_motion):
    m = irregular_motion
    c = m.waves.components()
    assert np.asarray(c.omega).size == 5
    d = displacements(m, TIMES[:10])
    for t, dt in zip(TIMES[:10], d, strict=True):
        np.testing.assert_allclose(dt, numpy_motion(m, c, t), rtol=0, atol=1e-11)


def test_regular_wave_between_rao_frequencies_matches_numpy():
    r = random_raos(4)
    period = 2 * np.pi / (0.5 * (float(r.omega[1]) + float(r.omega[2])))
    waves = airy(3.0, period, heading=1.1, phase=0.4)
    m = VesselMotion(
        raos=r,
        waves=waves,
        reference=[5.0, 8.0, 0.0],
        heading=0.3,
        hang_off=[10.0, -2.0, 5.0],
        offset=[0.0, 0.0, 0.0],
    )
    omega = 2 * np.pi / period
    comps = (
        [omega],
        [float(wavenumber(omega, DEPTH, G))],
        [1.5],
        [1.1],
        [0.4],
    )
    for t, dt in zip(TIMES[:8], displacements(m, TIMES[:8]), strict=True):
        np.testing.assert_allclose(dt, numpy_motion(m, comps, t), rtol=0, atol=1e-12)


def test_velocity_and_acceleration_by_jvp_are_the_derivatives():
    """Heave z = H a cos(omega t + c): v = -H a omega sin(.), acc = -H a omega^2 cos(.)."""
    a, period, lead = 1.2, 8.0, 0.6
    m = VesselMotion(
        raos=flat_raos({"heave": 0.9}, {"heave": lead}),
        waves=airy(2 * a, period),
        reference=[0.0, 0.0, 0.0],
        heading=0.0,
        hang_off=[0.0, 0.0, 0.0],
        offset=[0.0, 0.0, 0.0],
    )
    omega = 2 * np.pi / period
    kin = eqx.filter_jit(lambda mm, t: mm.kinematics(t))
    for t in (0.3, 2.9, 7.1):
        d, v, acc = (np.asarray(x) for x in kin(m, t))
        arg = omega * t + lead
        assert d[2] == pytest.approx(0.9 * a * np.cos(arg), abs=1e-12)
        assert v[2] == pytest.approx(-0.9 * a * omega * np.sin(arg), abs=1e-12)
        assert acc[2] == pytest.approx(-0.9 * a * omega**2 * np.cos(arg), abs=1e-12)


def test_velocity_of_irregular_motion_matches_central_differences(irregular_motion):
    m = irregular_motion
    t, h = 4.3, 1e-4
    _, v, _ = m.kinematics(t)
    fd = (displacements(m, [t + h]) - displacements(m, [t - h]))[0] / (2 * h)
    np.testing.assert_allclose(np.asarray(v), fd, rtol=1e-7, atol=1e-9)


def test_gradient_wrt_rao_amplitude_and_sea_matches_finite_differences(irregular_motion):
    m = irregular_motion
    ts = jnp.asarray(TIMES[:6])

    @jax.jit
    def loss(amplitude, hs):
        raos = VesselRAOs(m.raos.omega, m.raos.heading, amplitude, m.raos.phase)
        waves = eqx.tree_at(lambda w: w.significant_height, m.waves, hs)
        mm = VesselMotion(raos, waves, m.reference, m.heading, m.hang_off, m.offset)
        d = jax.vmap(mm.displacement)(ts)
        return jnp.sum(d**2)

    amp = m.raos.amplitude
    g_amp, g_hs = jax.grad(loss, argnums=(0, 1))(amp, jnp.asarray(3.0))
    # the grid point of the largest sensitivity (a point no component's frequency and
    # heading fall next to has none)
    idx = np.unravel_index(int(np.argmax(np.abs(np.asarray(g_amp)))), amp.shape)
    h = 1e-6
    fd = (loss(amp.at[idx].add(h), 3.0) - loss(amp.at[idx].add(-h), 3.0)) / (2 * h)
    assert float(g_amp[idx]) == pytest.approx(float(fd), rel=1e-6)
    assert abs(float(g_amp[idx])) > 0
    fd_hs = (loss(amp, 3.0 + h) - loss(amp, 3.0 - h)) / (2 * h)
    assert float(g_hs) == pytest.approx(float(fd_hs), rel=1e-6)
    # d - offset is linear in H_s: dL/dHs = 2 sum d . (d - offset) / Hs
    d = displacements(m, np.asarray(ts))
    closed = 2 * np.sum(d * (d - np.asarray(m.offset))) / 3.0
    assert float(g_hs) == pytest.approx(closed, rel=1e-10)


def test_ramp_brings_offset_and_motion_in():
    m = VesselMotion(
        raos=flat_raos({"surge": 1.0}),
        waves=airy(2.0, 9.0),
        reference=[0.0, 0.0, 0.0],
        heading=0.0,
        hang_off=[0.0, 0.0, 0.0],
        offset=[5.0, 0.0, 0.0],
        ramp=10.0,
    )
    d0, v0, _ = eqx.filter_jit(lambda mm: mm.kinematics(0.0))(m)
    np.testing.assert_allclose(np.asarray(d0), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.asarray(v0), 0.0, atol=1e-14)
    omega = 2 * np.pi / 9.0
    t = 12.0
    assert float(m.displacement(t)[0]) == pytest.approx(5.0 + np.cos(omega * t), abs=1e-12)


# ---------------------------------------------------------------- the RAO file and config

HEADER = (
    "period_s,heading_deg,surge_amp,surge_phase_deg,sway_amp,sway_phase_deg,heave_amp,"
    "heave_phase_deg,roll_amp_deg,roll_phase_deg,pitch_amp_deg,pitch_phase_deg,"
    "yaw_amp_deg,yaw_phase_deg"
)


def rao_csv(rows) -> str:
    """rows of (period, heading_deg, heave_amp, heave_phase_deg, pitch_amp_deg)."""
    lines = ["# a test vessel", HEADER]
    for period, hd, ha, hp, pa in rows:
        lines.append(f"{period},{hd},0.1,90,0,0,{ha},{hp},0,0,{pa},-90,0,0")
    return "\n".join(lines) + "\n"


GRID = [(t, hd, 1.0 - 0.02 * t, -5.0 * t, 0.1 * t) for t in (4.0, 8.0, 16.0) for hd in (0.0, 180.0)]


def test_load_raos_converts_units_and_orders_the_grid(tmp_path):
    path = tmp_path / "v.csv"
    path.write_text(rao_csv(reversed(GRID)))
    r = load_raos(path)
    np.testing.assert_allclose(np.asarray(r.omega), 2 * np.pi / np.array([16.0, 8.0, 4.0]))
    np.testing.assert_allclose(np.asarray(r.heading), [0.0, np.pi])
    heave, pitch = DOFS.index("heave"), DOFS.index("pitch")
    np.testing.assert_allclose(np.asarray(r.amplitude[:, 0, heave]), [0.68, 0.84, 0.92])
    np.testing.assert_allclose(np.asarray(r.phase[:, 1, heave]), np.deg2rad([-80.0, -40, -20]))
    np.testing.assert_allclose(np.asarray(r.amplitude[:, 0, pitch]), np.deg2rad([1.6, 0.8, 0.4]))
    np.testing.assert_allclose(np.asarray(r.phase[:, 0, pitch]), -np.pi / 2)
    np.testing.assert_allclose(np.asarray(r.amplitude[:, :, 0]), 0.1)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,heading_deg\n1,0\n", "first column must be period_s or frequency_rad_s"),
        (HEADER.replace("roll_amp_deg", "roll_amp") + "\n", "roll_amp_deg or roll_amp_rad"),
        (rao_csv(GRID[:-1]), "full grid"),
        (rao_csv([*GRID, GRID[0]]), "is given twice"),
        (rao_csv(GRID).replace("16.0,0.0,0.1", "16.0,0.0,abc"), "is not a row of numbers"),
        (rao_csv(GRID).replace("4.0,0.0,", "-4.0,0.0,"), "period_s must be > 0"),
    ],
)
def test_load_raos_refuses_bad_files_in_one_line(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        load_raos(path)
    assert "\n" not in str(err.value)


def vessel_riser(motion: str, waves: str = 'theory = "airy"\nheight = 2.0\nperiod = 8.0') -> str:
    """A 6-segment riser hanging from a vessel in regular waves."""
    return f"""
[environment]
water_depth = 60.0
[environment.waves]
{waves}
[riser]
length = 45.0
segments = 6
outer_diameter = 0.3
inner_diameter = 0.2
youngs_modulus = 2.0e9
[riser.bottom]
position = [0.0, 0.0, -55.0]
[riser.top]
position = [0.0, 0.0, -9.8]
motion = {{ {motion} }}
"""


VESSEL = 'raos = "v.csv", heading_deg = 30.0, hang_off = [10.0, 0.0, -9.8], ramp = 0.5'


def test_riser_on_a_vessel_runs_and_its_top_follows_the_motion(tmp_path):
    from vivjax._io.build import build_model, initial_positions, input_files
    from vivjax._io.config import parse_config
    from vivjax._physics.dynamics import apply_constraints
    from vivjax._solvers.simulate import initial_state, simulate

    (tmp_path / "v.csv").write_text(rao_csv(GRID))
    cfg = parse_config(vessel_riser(VESSEL), base_dir=tmp_path)
    assert tmp_path / "v.csv" in input_files(cfg)
    model, _ = build_model(cfg)
    motion = model.boundary.top_motion
    assert isinstance(motion, VesselMotion)
    # the reference point sits at the top end minus the rotated lever arm
    psi = np.deg2rad(30.0)
    np.testing.assert_allclose(
        np.asarray(motion.reference), [-10 * np.cos(psi), -10 * np.sin(psi), 0.0], atol=1e-12
    )
    # from the straight line between the ends (the statics would add a compile of its own)
    y0 = initial_state(model, jnp.asarray(initial_positions(cfg)))
    traj = simulate(model, y0, 1.0, 0.25, solver="verlet", chunk_outputs=4, progress=False)
    assert np.all(np.isfinite(traj.position)) and np.all(np.isfinite(traj.velocity))
    # the solver's states keep the prescribed entries stale; the model's constraint places
    # the end, as every result does
    constrain = eqx.filter_jit(
        lambda mm, t, x, u: jax.vmap(lambda a, b, c: apply_constraints(mm, a, b, c))(t, x, u)
    )
    r, _ = constrain(
        model, jnp.asarray(traj.time), jnp.asarray(traj.position), jnp.asarray(traj.velocity)
    )
    anchor = np.asarray(model.boundary.anchor)[-1]
    waves = model.environment.waves
    comps = ([2 * np.pi / 8.0], [float(wavenumber(2 * np.pi / 8.0, 60.0, G))], [1.0], [0.0], [0.0])
    assert float(waves.period) == 8.0 and float(waves.height) == 2.0
    for t, top in zip(traj.time, np.asarray(r[:, -1]), strict=True):
        ramp = 0.5 * (1 - np.cos(np.pi * min(t / 0.5, 1.0)))
        np.testing.assert_allclose(top, anchor + ramp * numpy_motion(motion, comps, t), atol=1e-9)
    assert np.max(np.abs(np.asarray(r[:, -1]) - anchor)) > 0.05  # the vessel moved the end


@pytest.mark.parametrize(
    ("motion", "waves", "message"),
    [
        (VESSEL, 'theory = "none"', "riser.top.motion.raos: vessel motion needs a sea"),
        (VESSEL.replace("v.csv", "missing.csv"), None, "missing.csv.*file not found"),
        (VESSEL + ", period = 3.0", None, "give one of amplitude and period, table or raos"),
        ("amplitude = [1.0, 0, 0], period = 3.0, offset = [1, 0, 0]", None, "motion.offset: only"),
        (VESSEL.replace("hang_off = [10.0, 0.0, -9.8]", "hang_off = [1, 2]"), None, "hang_off"),
        (VESSEL + ", rao = 1", None, "motion.rao: unknown key .did you mean .raos"),
    ],
)
def test_vessel_config_errors_are_one_line(tmp_path, motion, waves, message):
    from vivjax._io.build import build_model
    from vivjax._io.config import ConfigError, parse_config

    (tmp_path / "v.csv").write_text(rao_csv(GRID))
    text = vessel_riser(motion) if waves is None else vessel_riser(motion, waves)
    with pytest.raises(ConfigError, match=message) as err:
        build_model(parse_config(text, base_dir=tmp_path))
    assert "\n" not in str(err.value)
    print(err.value)


def test_the_example_table_of_the_docs_loads(tmp_path):
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "vessel.md").read_text()
    table = doc.split("```csv\n", 1)[1].split("```", 1)[0]
    (tmp_path / "example.csv").write_text(table)
    r = load_raos(tmp_path / "example.csv")
    assert r.amplitude.shape == (2, 4, 6)
    np.testing.assert_allclose(np.asarray(r.omega), 2 * np.pi / np.array([16.0, 8.0]))
    np.testing.assert_allclose(np.asarray(r.heading), np.deg2rad([0.0, 90.0, 180.0, 270.0]))
    roll = DOFS.index("roll")
    assert float(r.amplitude[0, 1, roll]) == pytest.approx(np.deg2rad(2.5))
    assert float(r.phase[0, 1, roll]) == pytest.approx(-np.pi / 2)


def test_vessel_motion_at_the_bottom_end_is_refused():
    from vivjax._io.config import ConfigError, parse_config

    text = vessel_riser(VESSEL).replace(
        "[riser.top]", '[riser.bottom.motion]\nraos = "v.csv"\n[riser.top]'
    )
    with pytest.raises(ConfigError, match="riser.bottom.motion.raos: vessel motion is for the top"):
        parse_config(text)
