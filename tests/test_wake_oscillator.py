"""Wake oscillator lock-in of a rigid cylinder on springs (the rigid-cylinder set-up: one
segment on elastic supports), swept over reduced velocity in one vmapped run; the
constant-step solvers' implicit treatment of the wake's stiff part.

Facchinetti, de Langre and Biolley (2004), high mass ratio case: mu = 250, xi = 3.1e-3,
St = 0.2, eps = 0.3, A = 12, CL0 = 0.3, CD = 2 (gamma = 0.8).
docs/references.md#facchinetti-wake-oscillator quotes a reproduction with lock-in near
U_r = 4.9 to 5.3 and a peak A/D of about 0.06.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vivjax._physics.lift import lift_corrector, lift_predictor
from vivjax._solvers.fixed_step import integrate_fixed_step
from vivjax._solvers.imex import default_time_step
from vivjax._solvers.simulate import initial_state, solve_dynamics
from vivjax._solvers.statics import solve_statics
from vivjax._solvers.verlet import stable_time_step

from cases import WAKE, forced_riser
from support import model_from, straight

RHO, D, ST, MU, XI, FN = 1000.0, 0.1, 0.2, 250.0, 3.1e-3, 1.0
M_TOTAL = MU * RHO * D**2  # structure + potential added mass, kg/m
M_ADDED = RHO * np.pi * D**2 / 4
K = (2 * np.pi * FN) ** 2 * M_TOTAL  # N/m for a 1 m long cylinder
C = 2 * XI * np.sqrt(K * M_TOTAL)
REDUCED_VELOCITY = np.array([3.0, 4.0, 4.8, 5.0, 5.2, 6.0, 7.0])
FREQ_TOL = 0.05


def cylinder():
    return f"""
[environment]
water_depth = 100.0
water_density = {RHO}
gravity = 0.0
[environment.current]
profile = "uniform"
surface_speed = 0.5
[riser]
length = 1.0
segments = 1
outer_diameter = {D}
mass_per_length = {float(M_TOTAL - M_ADDED)!r}
axial_stiffness = 1.0e8
bending_stiffness = 1.0
[riser.bottom]
position = [0.0, 0.0, -10.0]
condition = "free"
[riser.top]
position = [0.0, 1.0, -10.0]
condition = "free"
[[riser.supports]]
node = "bottom"
stiffness = [0.0, 0.0, {float(K / 2)!r}]
damping = [0.0, 0.0, {float(C / 2)!r}]
[[riser.supports]]
node = "top"
stiffness = [0.0, 0.0, {float(K / 2)!r}]
damping = [0.0, 0.0, {float(C / 2)!r}]
[hydrodynamics]
drag_normal = 2.0
added_mass_normal = 1.0
strouhal = {ST}
[hydrodynamics.lift_model]
model = "wake_oscillator"
a = 12.0
epsilon = 0.3
cl0 = 0.3
phases = "correlated"
seed = 1
"""


@pytest.fixture(scope="module")
def sweep():
    text = cylinder()
    _, model, _ = model_from(text)
    # cross-flow only: in-line (x) and axial (y) motion held, as a 1-DOF test rig
    fixed = model.boundary.fixed.at[:, :2].set(True)
    model = eqx.tree_at(lambda m: m.boundary.fixed, model, fixed)
    y0 = initial_state(model, straight(text))
    ts = jnp.linspace(200.0, 400.0, 4001)

    def run(speed):
        m = eqx.tree_at(lambda m: m.environment.current.speeds, model, jnp.full((1,), speed))
        sol = solve_dynamics(
            m, y0, 0.0, 400.0, ts, rtol=1e-7, atol=1e-9, max_steps=200_000, throw=False
        )
        return sol.ys.position[:, 0, 2] + 10.0

    speeds = jnp.asarray(REDUCED_VELOCITY * FN * D)
    z = np.asarray(eqx.filter_jit(jax.vmap(run))(speeds))
    return np.asarray(ts), z


def response(ts, z):
    amp = np.sqrt(2) * np.std(z) / D
    crossings = np.flatnonzero(np.diff(np.sign(z - z.mean())) > 0)
    freq = (len(crossings) - 1) / (ts[crossings[-1]] - ts[crossings[0]])
    return amp, freq


def test_lock_in(sweep):
    ts, z = sweep
    amps, freqs = np.transpose([response(ts, zi) for zi in z])
    shedding = ST * REDUCED_VELOCITY * FN
    locked = (REDUCED_VELOCITY >= 4.8) & (REDUCED_VELOCITY <= 5.2)
    # in the band the response follows the natural frequency ...
    assert np.all(np.abs(freqs[locked] / FN - 1) < FREQ_TOL)
    # ... outside it the shedding frequency, with a small amplitude
    assert freqs[0] == pytest.approx(shedding[0], rel=FREQ_TOL)
    assert freqs[-1] == pytest.approx(shedding[-1], rel=FREQ_TOL)
    peak = amps.max()
    assert 4.8 <= REDUCED_VELOCITY[np.argmax(amps)] <= 5.2
    # the order of the paper's high-mass-ratio peak (about 0.06 A/D)
    assert 0.03 < peak < 0.12
    assert amps[0] < 0.3 * peak and amps[-1] < 0.3 * peak
    print("U_r", REDUCED_VELOCITY, "A/D", np.round(amps, 4), "f/fn", np.round(freqs / FN, 3))


@pytest.mark.parametrize("ch", [0.5, 8.0, 100.0])
def test_stiff_lift_update_is_the_trapezoidal_rule(ch):
    """On w' = J w with J constant, predictor and corrector give one trapezoidal step,
    w1 = (I - h/2 J)^-1 (I + h/2 J) w, whatever the damping c h: at c h = 8 Heun's
    amplification (1 - 8 + 32 = 25 on the damped mode) would blow up."""
    h, omega = 0.01, 30.0
    jac = jnp.array([[[0.0, 1.0], [-(omega**2), -ch / h]]] * 3)
    w = jnp.array([[1.0, 0.0], [0.3, -2.0], [-1.5, 4.0]])
    g0 = jnp.einsum("sij,sj->si", jac, w)
    w_pred = lift_predictor(w, g0, jac, h)
    g1 = jnp.einsum("sij,sj->si", jac, w_pred)
    w1 = lift_corrector(w, w_pred, g0, g1, jac, h)
    eye = np.eye(2)
    step = np.linalg.solve(eye - 0.5 * h * np.asarray(jac[0]), eye + 0.5 * h * np.asarray(jac[0]))
    np.testing.assert_allclose(np.asarray(w1), np.asarray(w) @ step.T, rtol=1e-13, atol=1e-14)
    assert np.max(np.abs(np.linalg.eigvals(step))) <= 1.0
    # without a stiff part the same functions are Heun
    heun = lift_corrector(w, w + h * g0, g0, g1, None, h)
    np.testing.assert_allclose(np.asarray(heun), np.asarray(w + 0.5 * h * (g0 + g1)), rtol=1e-15)


@pytest.fixture(scope="module")
def forced_wake():
    """The forced riser with the wake oscillator, 10 s: Dopri5 at tight tolerances against
    the constant-step solvers. q reaches 9.2, where the van der Pol damping
    eps Omega_f (q^2 - 1) takes Heun past its stability limit at Verlet's default step
    (before the stiff part was implicit, that run went non-finite at t = 8 s)."""
    text = forced_riser() + WAKE
    _, model, _ = model_from(text)
    y0 = initial_state(model, jnp.asarray(solve_statics(model, straight(text)).position))
    n_out, dt_out = 20, 0.5
    ts = jnp.asarray(np.arange(1, n_out + 1) * dt_out)
    ref = solve_dynamics(
        model, y0, 0.0, ts[-1], ts, rtol=1e-8, atol=1e-10, max_steps=100_000, throw=False
    ).ys

    def run(solver, step):
        k = int(np.ceil(dt_out / step * (1 - 1e-12)))
        return integrate_fixed_step(model, y0, 0.0, dt_out / k, n_out, k, solver)

    return model, y0, ref, run


def _rms_q(ys):
    return float(np.sqrt(np.mean(np.asarray(ys.lift[..., 0]) ** 2)))


def test_verlet_with_wake_oscillator_converges_at_second_order(forced_wake):
    model, _, ref, run = forced_wake
    h = float(stable_time_step(model))
    errors = []
    for step in (h, h / 2):
        ys = run("verlet", step)
        assert np.all(np.isfinite(np.asarray(ys.position)))
        errors.append(float(np.max(np.abs(np.asarray(ys.position - ref.position)))))
        if step == h:
            assert _rms_q(ys) == pytest.approx(_rms_q(ref), rel=0.01)
    order = np.log2(errors[0] / errors[1])
    assert 1.6 < order < 2.7  # second order, not yet asymptotic at the default step
    print("verlet position errors (m) at h, h/2:", errors, "order", order)


def test_imex_with_wake_oscillator_at_its_default_step(forced_wake):
    """IMEX's default step here is its 50 ms cap, 4 x Verlet's: the wake's phase drifts
    (q is not resolved point by point), but the run stays bounded with the wake's rms."""
    model, y0, ref, run = forced_wake
    ys = run("imex", float(default_time_step(model, y0.position)))
    assert np.all(np.isfinite(np.asarray(ys.position)))
    assert _rms_q(ys) == pytest.approx(_rms_q(ref), rel=0.02)
