"""IMEX Newmark with the axial dashpot implicit: the free decay of a Kelvin-Voigt damped
bar in its first axial mode at the closed-form modal damping ratio, at a step several
times above the explicit stability limits of the damper (velocity Verlet's, and forward
Euler's 2 / gamma on the damper alone), and agreement with a tight Dopri5 run.

The bar: tensioned between fixed ends in air without gravity, straight along x, N equal
segments of length l0, node mass m l0, wall tension T = EA eps + C d(eps)/dt with
C = zeta_ax l0 sqrt(EA m) (``riser.axial_damping_ratio`` = zeta_ax). Along the axis the
motion is linear and K and C have the same stencil, so the modes are the chain's,
u_i = sin(k pi i / N), with omega_k = 2 sqrt(EA / m) / l0 sin(k pi / (2 N)) and the damping
ratio zeta_k = C omega_k / (2 EA) = zeta_ax sin(k pi / (2 N)) (zeta_ax is the ratio of the
highest mode of the chain)."""

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._solvers.imex import IMEXNewmark
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax._solvers.verlet import damping_rate_bound, stable_time_step

from cases import pendulum_beam
from support import model_from, straight

N = 30
EA = 1.0e5
M = 2.5  # kg/m
ZETA_AX = 1.0  # critical damping of the highest axial mode (MoorDyn's BA = -1)


def _bar():
    text = pendulum_beam(segments=N, ea=EA).replace(
        "bending_stiffness = 30.0", f"bending_stiffness = 30.0\naxial_damping_ratio = {ZETA_AX}"
    )
    _, model, _ = model_from(text)
    r0 = np.asarray(straight(text))  # straight, uniformly stretched: the static state
    return model, r0


@eqx.filter_jit
def _imex(model, y0, dt, ts):
    return diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, m: y),  # the solver reads the model from args
        IMEXNewmark(),
        t0=0.0,
        t1=ts[-1],
        dt0=dt,
        y0=y0,
        args=model,
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.ConstantStepSize(),
        max_steps=10_000,
    ).ys


@eqx.filter_jit
def _dopri5(model, y0, ts):
    return solve_dynamics(model, y0, 0.0, ts[-1], ts, rtol=1e-10, atol=1e-12).ys


def _decay_ratio(t, q):
    """Damping ratio from the logarithmic decrement of the peaks of q(t) (each peak
    refined by the parabola through its sample and the two beside it)."""
    i = np.flatnonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:])) + 1
    a, b, c = q[i - 1], q[i], q[i + 1]
    peak = b - 0.125 * (c - a) ** 2 / (a - 2 * b + c)
    delta = np.log(peak[:-1] / peak[1:])
    return delta / np.sqrt(4 * np.pi**2 + delta**2)


@pytest.mark.slow
def test_damped_bar_decays_at_the_modal_ratio_above_the_explicit_damper_limit():
    model, r0 = _bar()
    l0 = float(model.section.length[0])
    assert float(model.section.axial_damping[0]) == np.float64(ZETA_AX * l0 * np.sqrt(EA * M))
    w_max = 2.0 * np.sqrt(EA / M) / l0
    s1 = np.sin(np.pi / (2 * N))
    w1, zeta1 = w_max * s1, ZETA_AX * s1  # the first mode (module docstring)
    # the first axial mode, 1 mm at mid-length, at rest
    i = np.arange(N + 1)
    amp = 1e-3
    r = r0.copy()
    r[:, 0] += amp * np.sin(np.pi * i / N)
    y0 = initial_state(model, jnp.asarray(r))

    dt = 0.15 / w1  # omega_1 dt = 0.15
    verlet_limit = float(stable_time_step(model, safety=1.0))  # damped velocity Verlet
    gamma = float(damping_rate_bound(model))  # the damper's highest rate (Gershgorin)
    assert dt > 5.0 * verlet_limit
    assert dt > 2.5 * (2.0 / gamma)  # forward Euler on the damper alone: dt < 2 / gamma
    n = int(np.ceil(5 * 2 * np.pi / (w1 * np.sqrt(1 - zeta1**2)) / dt))  # five periods
    ts = jnp.asarray(dt * np.arange(1, n + 1))
    ys = _imex(model, y0, jnp.asarray(dt), ts)
    # the modal coordinate: projection on the first mode shape
    shape = np.sin(np.pi * i / N)
    q = (np.asarray(ys.position)[:, :, 0] - r0[:, 0]) @ shape / (shape @ shape)
    assert np.all(np.isfinite(q))
    zeta = _decay_ratio(np.asarray(ts), q)
    print(
        f"dt {dt * 1e3:.3g} ms = {dt / verlet_limit:.1f} x Verlet's limit, "
        f"{dt * gamma / 2:.1f} x 2 / gamma; decay ratio {zeta.min():.5f}..{zeta.max():.5f}, "
        f"closed form {zeta1:.5f}"
    )
    assert zeta.size >= 3
    np.testing.assert_allclose(zeta, zeta1, rtol=0.02)
    # the exact modal response (the mode is uncoupled from the others)
    wd = w1 * np.sqrt(1.0 - zeta1**2)
    tt = np.asarray(ts)
    exact = np.exp(-zeta1 * w1 * tt) * (np.cos(wd * tt) + zeta1 * w1 / wd * np.sin(wd * tt))
    assert np.max(np.abs(q / amp - exact)) < 0.02

    # against Dopri5 at tight tolerances, node by node
    ref = _dopri5(model, y0, ts)
    err = float(jnp.max(jnp.abs(ys.position - ref.position)))
    print(f"IMEX vs Dopri5: largest position difference {err / amp:.2e} of the amplitude")
    assert err < 0.02 * amp
