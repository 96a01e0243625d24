"""Stresses around the pipe section and the joint curvature helper (vivjax.post._stresses)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax.post import _stresses as st

jax.config.update("jax_enable_x64", True)

D_O, T_W = 0.5, 0.025  # m
E_STEEL = 207e9  # Pa


def test_section_and_corrosion_allowance():
    sec = st.pipe_section(D_O, T_W)
    assert float(sec.area) == pytest.approx(np.pi / 4 * (D_O**2 - (D_O - 2 * T_W) ** 2))
    assert float(sec.second_moment) == pytest.approx(np.pi / 64 * (D_O**4 - (D_O - 2 * T_W) ** 4))
    corr = st.pipe_section(D_O, T_W, corrosion_allowance=0.003)
    assert corr.outer_radius == pytest.approx(0.247) and corr.inner_radius == sec.inner_radius
    assert float(corr.wall_thickness) == pytest.approx(0.022)
    # the thinned wall carries the same tension at a higher stress
    tw = 2.0e6
    ratio = float(st.axial_stress(tw, corr) / st.axial_stress(tw, sec))
    assert ratio == pytest.approx(float(sec.area / corr.area))
    with pytest.raises(ValueError):
        st.pipe_section(D_O, T_W, corrosion_allowance=T_W)


def test_lame_closed_form_and_boundary_conditions():
    """Textbook forms (Timoshenko and Goodier sec. 28), internal and external pressure."""
    sec = st.pipe_section(D_O, T_W)
    ri, ro = sec.inner_radius, sec.outer_radius
    p_i, p_o = 35e6, 20e6
    r = np.linspace(ri, ro, 7)
    hoop, radial = st.lame_stresses(p_i, p_o, sec, r)
    k = ri**2 / (ro**2 - ri**2)
    hoop_i = p_i * k * (1 + ro**2 / r**2)
    radial_i = p_i * k * (1 - ro**2 / r**2)
    j = ro**2 / (ro**2 - ri**2)
    hoop_o = -p_o * j * (1 + ri**2 / r**2)
    radial_o = -p_o * j * (1 - ri**2 / r**2)
    np.testing.assert_allclose(hoop, hoop_i + hoop_o, rtol=1e-12)
    np.testing.assert_allclose(radial, radial_i + radial_o, rtol=1e-12, atol=1e-6)
    assert float(radial[0]) == pytest.approx(-p_i) and float(radial[-1]) == pytest.approx(-p_o)
    # hoop force over the wall balances the pressures on a half pipe: int sigma_h dr
    rr = np.linspace(ri, ro, 20001)
    h, _ = st.lame_stresses(p_i, p_o, sec, rr)
    assert np.trapezoid(np.asarray(h), rr) == pytest.approx(p_i * ri - p_o * ro, rel=1e-9)


def test_thin_wall_limit():
    """Hoop -> p r / t (Barlow) as t / r -> 0; at a surface it differs by p / 2 = O(t / 2r)."""
    p = 1.0e6
    errors = []
    for t in (0.001, 0.0001):
        sec = st.pipe_section(0.5, t)
        barlow = p * sec.inner_radius / t
        for radius in (sec.inner_radius, sec.outer_radius):
            hoop, radial = st.lame_stresses(p, 0.0, sec, radius)
            errors.append(abs(float(hoop) / barlow - 1))
            assert abs(float(hoop) / barlow - 1) <= 1.01 * t / (2 * sec.inner_radius)
            assert abs(float(radial)) <= p * (1 + 1e-12)
    assert errors[2] == pytest.approx(errors[0] / 10, rel=1e-2)  # first order in t / r


def test_von_mises():
    s = 123e6
    assert float(st.von_mises_stress(s, 0.0, 0.0)) == pytest.approx(s)
    assert float(st.von_mises_stress(-s, 0.0, 0.0)) == pytest.approx(s)
    s1, s2 = 200e6, -80e6
    assert float(st.von_mises_stress(s1, s2, 0.0)) == pytest.approx(
        np.sqrt(s1**2 - s1 * s2 + s2**2)
    )
    # a hydrostatic state has no equivalent stress
    assert float(st.von_mises_stress(-5e6, -5e6, -5e6)) == 0.0


def test_bending_textbook_signs():
    """Beam along t = x, e1 = y, e2 = z: sigma = M_y z / I and sigma = -M_z y / I."""
    sec = st.pipe_section(D_O, T_W)
    c, inertia = sec.outer_radius, float(sec.second_moment)
    m = 1.0e5
    theta = np.asarray(st.circumference_angles(16))
    y, z = c * np.cos(theta), c * np.sin(theta)
    about_y = st.bending_stress(jnp.array([m, 0.0]), sec)  # M along e1 = y
    about_z = st.bending_stress(jnp.array([0.0, m]), sec)  # M along e2 = z
    np.testing.assert_allclose(about_y, m * z / inertia, atol=1e-6)
    np.testing.assert_allclose(about_z, -m * y / inertia, atol=1e-6)


@pytest.mark.parametrize("k_max", [0, 3, 11])
def test_uniaxial_moment_cosine_and_maximum(k_max):
    """|M| c / I cos(theta - theta0), largest where t x M points; inner fibre scaled by r_i."""
    sec = st.pipe_section(D_O, T_W)
    n = 16
    theta = np.asarray(st.circumference_angles(n))
    theta0 = theta[k_max]
    # t x M points along theta0 when M points along theta0 - pi / 2
    m = 3.0e5 * np.array([np.cos(theta0 - np.pi / 2), np.sin(theta0 - np.pi / 2)])
    sb = np.asarray(st.bending_stress(m, sec, n))
    expected = 3.0e5 * sec.outer_radius / float(sec.second_moment) * np.cos(theta - theta0)
    np.testing.assert_allclose(sb, expected, rtol=1e-12, atol=1e-6)
    assert int(np.argmax(sb)) == k_max
    inner = np.asarray(st.bending_stress(m, sec, n, fibre="inner"))
    np.testing.assert_allclose(inner, sb * sec.inner_radius / sec.outer_radius, atol=1e-6)
    with pytest.raises(ValueError):
        st.bending_stress(m, sec, 4)


def arc_nodes(radius, dphi, n_seg, rotation=None):
    """Nodes on a circle through the origin, starting up (+z) and turning towards +x."""
    phi = dphi * np.arange(n_seg + 1)
    r = np.stack([radius * (1 - np.cos(phi)), 0 * phi, radius * np.sin(phi)], -1)
    return r if rotation is None else r @ rotation.T


def test_curvature_of_nodes_on_a_circle():
    """kappa = 1 / R to O(dphi^2); binormal +y; the outside of the bend in tension."""
    radius, dphi, n_seg = 80.0, 0.01, 40
    r = arc_nodes(radius, dphi, n_seg)
    chord = 2 * radius * np.sin(dphi / 2)
    ei = 5.0e7
    jb = st.joint_bending(r, chord, ei)
    assert jb.curvature.shape == (n_seg - 1,)
    np.testing.assert_allclose(jb.curvature, 1 / radius, rtol=dphi**2 / 8 * 1.01)
    b = np.asarray(jb.curvature_vector) * radius
    np.testing.assert_allclose(b, np.tile([0.0, 1.0, 0.0], (n_seg - 1, 1)), atol=2e-5)
    # e1 = +z made normal to the tangent: here it points away from the centre (R, 0, 0)
    phi = dphi * np.arange(1, n_seg)
    away = np.stack([-np.cos(phi), 0 * phi, np.sin(phi)], -1)
    np.testing.assert_allclose(jb.e1, away, atol=1e-12)
    np.testing.assert_allclose(jb.e2, np.tile([0.0, -1.0, 0.0], (n_seg - 1, 1)), atol=1e-12)
    np.testing.assert_allclose(np.asarray(jb.moment), ei * np.asarray(jb.curvature_section))
    # the fibre facing away from the centre carries sigma = E c / R at theta = 0
    sec = st.pipe_section(D_O, T_W)
    ei_steel = E_STEEL * float(sec.second_moment)
    jb = st.joint_bending(r, chord, ei_steel)
    sb = np.asarray(st.bending_stress(jb.moment, sec))
    assert np.all(np.argmax(sb, axis=-1) == 0)
    np.testing.assert_allclose(sb[:, 0], E_STEEL * sec.outer_radius / radius, rtol=2e-5)


def test_curvature_with_a_time_axis_and_rotations():
    """A rotated arc per time step: curvature unchanged, binormal rotated with it."""
    radius, dphi, n_seg = 30.0, 0.02, 12
    chord = 2 * radius * np.sin(dphi / 2)
    rots = []
    for a in (0.0, 0.4, 1.1):
        c, s = np.cos(a), np.sin(a)
        rots.append(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))
    r = np.stack([arc_nodes(radius, dphi, n_seg, q) for q in rots])
    jb = st.joint_bending(r, chord)
    assert jb.moment is None and jb.curvature_section.shape == (3, n_seg - 1, 2)
    np.testing.assert_allclose(jb.curvature, 1 / (radius * np.cos(dphi / 2)), rtol=1e-12)
    for q, kv in zip(rots, np.asarray(jb.curvature_vector), strict=True):
        np.testing.assert_allclose(kv * radius, np.tile(q @ [0, 1, 0], (n_seg - 1, 1)), atol=1e-3)
    # rotation about z keeps the section components
    np.testing.assert_allclose(jb.curvature_section[1], jb.curvature_section[0], atol=1e-12)


def test_vertical_joint_falls_back_to_x():
    r = np.stack([np.zeros(6), np.zeros(6), np.linspace(0.0, 10.0, 6)], -1)
    jb = st.joint_bending(r, 2.0)
    np.testing.assert_allclose(jb.e1, np.tile([1.0, 0, 0], (4, 1)))
    np.testing.assert_allclose(jb.e2, np.tile([0.0, 1.0, 0], (4, 1)))
    np.testing.assert_allclose(jb.curvature, 0.0)


def test_matches_the_model_curvature_binormal():
    """The helper agrees with vivjax._physics.structure on the joints of a pinned beam."""
    from vivjax._physics.structure import curvature_binormal, joint_length, joint_stiffness

    from cases import tensioned_beam
    from support import model_from

    _, model, _ = model_from(tensioned_beam(segments=12))
    s = np.linspace(0.0, 1.0, 13)
    r = np.stack([13.0 * s, 0.3 * np.sin(np.pi * s), 0.2 * np.sin(2 * np.pi * s) - 10.0], -1)
    kb = np.asarray(curvature_binormal(model, jnp.asarray(r)))
    lj = np.asarray(joint_length(model))
    jb = st.joint_bending(r, np.asarray(model.section.length), model.section.bending_stiffness)
    np.testing.assert_allclose(jb.curvature_vector, kb / lj[:, None], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        np.linalg.norm(np.asarray(jb.moment), axis=-1),
        np.asarray(joint_stiffness(model)) * np.linalg.norm(kb, axis=-1),
        rtol=1e-12,
    )


def test_scf_multiplies_the_dynamic_part():
    sec = st.pipe_section(D_O, T_W)
    t = np.linspace(0, 10, 201)
    tw = 1.5e6 + 2e5 * np.sin(2 * np.pi * t)
    mom = np.stack([4e4 * np.cos(2 * np.pi * t), 1e4 + 0 * t], -1)
    plain = np.asarray(st.longitudinal_stress(tw, mom, sec))
    scf = np.asarray(st.longitudinal_stress(tw, mom, sec, scf=1.3))
    np.testing.assert_allclose(scf.mean(0), plain.mean(0), rtol=1e-12)
    np.testing.assert_allclose(np.ptp(scf, 0), 1.3 * np.ptp(plain, 0), rtol=1e-12)


def test_pipe_stresses_combined():
    sec = st.pipe_section(D_O, T_W, corrosion_allowance=0.002)
    tw = np.array([1.0e6, 2.0e6])
    mom = np.array([[1e5, 0.0], [0.0, -2e5]])
    p_i, p_o = np.array([30e6, 31e6]), 15e6
    out = st.pipe_stresses(tw, mom, sec, p_i, p_o, n_points=8)
    assert out["von_mises_outer"].shape == (2, 8) and out["axial"].shape == (2,)
    hoop, radial = st.lame_stresses(p_i[1], p_o, sec, sec.inner_radius)
    sl = out["axial"][1] + out["bending_inner"][1]
    np.testing.assert_allclose(out["hoop_inner"][1], hoop)
    np.testing.assert_allclose(out["radial_inner"][1], -p_i[1])
    np.testing.assert_allclose(
        out["von_mises_inner"][1], st.von_mises_stress(sl, hoop, radial), rtol=1e-12
    )
    np.testing.assert_allclose(out["radial_outer"], -p_o)
    np.testing.assert_allclose(out["fatigue_outer"], out["axial"][:, None] + out["bending_outer"])


def whirling_pipe(n_seg=20, length=10.0, amplitude=0.05, n_t=64):
    """A vertical pipe bent in its first pinned-pinned shape whose plane turns once about z
    (a whirl): the bend's size is constant, its direction goes round the section."""
    s = np.linspace(0.0, length, n_seg + 1)
    wt = 2 * np.pi * np.arange(n_t) / n_t
    bump = amplitude * np.sin(np.pi * s / length)
    r = np.zeros((n_t, n_seg + 1, 3))
    r[..., 0] = np.cos(wt)[:, None] * bump
    r[..., 1] = np.sin(wt)[:, None] * bump
    r[..., 2] = s
    static = np.stack([0 * s, 0 * s, s], -1)
    return r, static, length / n_seg, wt


def test_wall_fixed_frame_sees_the_full_range_of_a_whirling_bend():
    """A point fixed to the wall of a whirling pipe goes from the tension to the compression
    side of the bend once per turn: its bending stress ranges over 2 |M| c / I. The frame of
    the joint's tilt turns with the whirl, so its point theta = 0 stays on the outside."""
    r, static, chord, wt = whirling_pipe()
    sec = st.pipe_section(D_O, T_W)
    ei = E_STEEL * float(sec.second_moment)
    fixed = st.joint_bending(r, chord, ei, static=static)
    m = np.linalg.norm(np.asarray(fixed.moment), axis=-1)  # (t, J), constant in time
    np.testing.assert_allclose(m, np.broadcast_to(m[0], m.shape), rtol=1e-12)
    peak = m[0] * sec.outer_radius / float(sec.second_moment)
    sb = np.asarray(st.bending_stress(fixed.moment, sec))  # (t, J, 16)
    np.testing.assert_allclose(
        sb.max(axis=0) - sb.min(axis=0), 2 * np.broadcast_to(peak[:, None], sb.shape[1:]), rtol=1e-9
    )
    # the moment turns once round the wall-fixed frame, at the whirl's own rate
    ang = np.unwrap(np.arctan2(fixed.moment[:, 5, 1], fixed.moment[:, 5, 0]))
    np.testing.assert_allclose(ang - ang[0], wt, atol=1e-9)
    # the wall-fixed e1 stays the static frame's (+x at a vertical joint), up to the tilt,
    # at most a pi / L (1 - cos(tilt) <= tilt^2 / 2)
    tilt = 0.05 * np.pi / 10.0
    np.testing.assert_allclose(fixed.e1[..., 0], 1.0, atol=0.5 * tilt**2)
    np.testing.assert_allclose(np.sum(np.asarray(fixed.e1) * fixed.tangent, -1), 0.0, atol=1e-14)
    # the tilt frame: no range at all, except at mid-span (joint 9 of 19), where the pipe does
    # not tilt and e1 falls back to +x
    tilted = st.joint_bending(r, chord, ei)
    sb_tilt = np.asarray(st.bending_stress(tilted.moment, sec))
    span = sb_tilt.max(axis=0) - sb_tilt.min(axis=0)
    assert np.max(np.delete(span, 9, axis=0)) < 1e-6 * peak.max()


def test_wall_fixed_frame_in_planar_bending_is_the_static_frame():
    """Bending that stays in the static shape's plane turns the frame only about the plane's
    normal: e2 (the normal) is the static e2 at every joint and every time."""
    dphi, n_seg = 0.01, 30
    static = arc_nodes(80.0, dphi, n_seg)
    r = np.stack([arc_nodes(radius, dphi * 80.0 / radius, n_seg) for radius in (40.0, 160.0)])
    chord = 2 * 80.0 * np.sin(dphi / 2)
    base = st.joint_bending(static, chord)
    moved = st.joint_bending(r, chord, static=static)
    np.testing.assert_allclose(moved.e2, np.broadcast_to(base.e2, moved.e2.shape), atol=1e-12)
    # and the static shape itself is given its own frame
    same = st.joint_bending(static, chord, static=static)
    np.testing.assert_allclose(same.e1, base.e1, atol=1e-12)
