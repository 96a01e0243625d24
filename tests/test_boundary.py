"""Prescribed end motion (harmonic and tabulated), current profiles and a clamped top end."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.current import DepthProfileCurrent
from vivjax._physics.dynamics import prescribed_motion

from cases import AIR, cantilever
from support import model_from, statics_from

MOTION_TOL = 1e-6  # a cubic spline through 2000 samples of a 12 s sine


def test_tabulated_motion_matches_harmonic(tmp_path):
    t = np.linspace(0.0, 60.0, 2001)
    amp, period = np.array([5.0, 0.0, 1.0]), 12.0
    xyz = amp * np.sin(2 * np.pi * t[:, None] / period)
    table = tmp_path / "motion.csv"
    table.write_text(
        "t,x,y,z\n"
        + "\n".join(
            ",".join(f"{v:.17g}" for v in (ti, *row)) for ti, row in zip(t, xyz, strict=True)
        )
    )
    base = (
        AIR.format(g=9.81)
        + """
[riser]
length = 100.0
segments = 4
outer_diameter = 0.2
[riser.bottom]
position = [0.0, 0.0, -200.0]
[riser.top]
position = [0.0, 0.0, -100.0]
"""
    )
    harmonic = base + "motion = { amplitude = [5.0, 0.0, 1.0], period = 12.0 }\n"
    tabulated = base + 'motion = { table = "motion.csv" }\n'
    from vivjax._io.build import build_model
    from vivjax._io.config import parse_config

    mh, _ = build_model(parse_config(harmonic))
    mt, _ = build_model(parse_config(tabulated, base_dir=tmp_path))
    for time in (3.0, 7.7, 31.4):
        for a, b in zip(prescribed_motion(mh, time), prescribed_motion(mt, time), strict=True):
            np.testing.assert_allclose(b, a, atol=MOTION_TOL * 50)
        r, v, acc = prescribed_motion(mh, time)
        w = 2 * np.pi / period
        np.testing.assert_allclose(r[-1], [0, 0, -100.0] + amp * np.sin(w * time), atol=1e-12)
        np.testing.assert_allclose(acc[-1], -(w**2) * amp * np.sin(w * time), atol=1e-10)
        assert float(jnp.abs(r[0] - jnp.asarray([0.0, 0.0, -200.0])).max()) == 0.0


def test_current_table_with_headings():
    text = AIR.replace("water_density = 0.0", "water_density = 1025.0").format(g=9.81)
    text = (
        text.replace(
            'profile = "none"',
            """profile = "table"
depths = [0.0, 100.0, 300.0]
speeds = [1.0, 0.5, 0.1]
headings_deg = [0.0, 90.0, 90.0]""",
        )
        + """
[riser]
length = 100.0
segments = 2
outer_diameter = 0.2
[riser.bottom]
position = [0.0, 0.0, -200.0]
[riser.top]
position = [0.0, 0.0, -100.0]
"""
    )
    _, model, _ = model_from(text)
    cur = model.environment.current
    pts = jnp.asarray([[0.0, 0.0, 5.0], [0.0, 0.0, -50.0], [0.0, 0.0, -200.0], [0.0, 0.0, -1000.0]])
    u = np.asarray(cur.velocity(10.0, pts))
    h50 = np.deg2rad(45.0)
    np.testing.assert_allclose(u[0], [1.0, 0.0, 0.0], atol=1e-15)  # above the surface: z = 0
    np.testing.assert_allclose(u[1], [0.75 * np.cos(h50), 0.75 * np.sin(h50), 0.0], atol=1e-15)
    np.testing.assert_allclose(u[2], [0.0, 0.3, 0.0], atol=1e-15)
    np.testing.assert_allclose(u[3], [0.0, 0.1, 0.0], atol=1e-15)


def test_uniform_current_with_ramp():
    """A one-level profile is uniform: the closed form s r(t) (cos h, sin h, 0) at every
    point, above and below the surface, with du/dt = s r'(t) (...) during the ramp, and
    the same as a two-level profile of equal levels."""
    speed, heading, ramp = 0.8, np.deg2rad(30.0), 4.0
    one = DepthProfileCurrent(
        depths=jnp.asarray([0.0]),
        speeds=jnp.asarray([speed]),
        headings=jnp.asarray([heading]),
        ramp=jnp.asarray(ramp),
    )
    two = DepthProfileCurrent(
        depths=jnp.asarray([0.0, 500.0]),
        speeds=jnp.asarray([speed, speed]),
        headings=jnp.asarray([heading, heading]),
        ramp=jnp.asarray(ramp),
    )
    pts = jnp.asarray([[0.0, 0.0, 3.0], [1.0, 2.0, -50.0], [0.0, 0.0, -900.0]])
    t = 1.5
    r = 0.5 * (1.0 - np.cos(np.pi * t / ramp))
    dr = 0.5 * np.pi / ramp * np.sin(np.pi * t / ramp)
    direction = np.array([np.cos(heading), np.sin(heading), 0.0])
    u, a = np.asarray(one.velocity(t, pts)), np.asarray(one.acceleration(t, pts))
    np.testing.assert_allclose(u, np.tile(speed * r * direction, (3, 1)), atol=1e-15)
    np.testing.assert_allclose(a, np.tile(speed * dr * direction, (3, 1)), atol=1e-15)
    np.testing.assert_allclose(u, np.asarray(two.velocity(t, pts)), atol=1e-15)
    np.testing.assert_allclose(a, np.asarray(two.acceleration(t, pts)), atol=1e-15)
    # vmappable over the speed, as a batched sweep does
    batch = jax.vmap(
        lambda s: DepthProfileCurrent(
            depths=one.depths, speeds=s[None], headings=one.headings, ramp=one.ramp
        ).velocity(t, pts)
    )(jnp.asarray([0.5, 1.0]))
    np.testing.assert_allclose(np.asarray(batch[1]), 2.0 * np.asarray(batch[0]), rtol=1e-15)


@pytest.mark.slow
def test_clamped_top_mirrors_clamped_bottom():
    """A cantilever clamped at its top end (the riser arriving along -direction) bends
    exactly as one clamped at the bottom."""
    alpha, length = 2.0, 3.0
    bottom = statics_from(cantilever(alpha, length=length, segments=20))
    text = cantilever(alpha, length=length, segments=20)
    text = text.replace(
        """[riser.bottom]
position = [0.0, 0.0, -10.0]
condition = "clamped"
direction = [1.0, 0.0, 0.0]
[riser.top]
position = [3.0, 0.0, -10.0]
condition = "free"
""",
        """[riser.bottom]
position = [-3.0, 0.0, -10.0]
condition = "free"
[riser.top]
position = [0.0, 0.0, -10.0]
condition = "clamped"
direction = [-1.0, 0.0, 0.0]
""",
    ).replace('node = "top"', 'node = "bottom"')
    top = statics_from(text)
    tip_b = bottom.results["position"][-1]
    tip_t = top.results["position"][0]
    assert tip_t[2] == pytest.approx(tip_b[2], rel=1e-9)
    assert tip_t[0] == pytest.approx(-tip_b[0], rel=1e-9)
